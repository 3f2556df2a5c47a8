//! The `pvtrack` command line. Each subcommand's arguments and code live in
//! the library module that owns the job; this file only lists them.

use std::process::ExitCode;

use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(
    name = "pvtrack",
    version,
    about = "3D person tracking from LiDAR + camera"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result: Result<(), Box<dyn std::error::Error>> = match cli.command {};
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("pvtrack: {e}");
            ExitCode::FAILURE
        }
    }
}
