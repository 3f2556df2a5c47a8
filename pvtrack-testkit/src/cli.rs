//! Running a program under test: its output, checked for success or for failure, with both
//! streams in the panic message when the check fails.

use std::ffi::OsStr;
use std::path::PathBuf;
use std::process::{Command, Output};

/// A program to run, e.g. `Program::new(env!("CARGO_BIN_EXE_pvtrack-e2e"))`.
#[derive(Clone, Debug)]
pub struct Program {
    path: PathBuf,
}

impl Program {
    /// The program at `path`.
    pub fn new(path: impl Into<PathBuf>) -> Self {
        Self { path: path.into() }
    }

    /// A command for it, to add arguments, a folder or pipes to.
    pub fn command(&self) -> Command {
        Command::new(&self.path)
    }

    /// Runs it with `args` to completion (panics only when it cannot be started).
    pub fn output<I, S>(&self, args: I) -> Output
    where
        I: IntoIterator<Item = S>,
        S: AsRef<OsStr>,
    {
        let mut command = self.command();
        command.args(args);
        run(&mut command)
    }

    /// Runs it with `args`; its standard output, which must have ended in success.
    pub fn stdout_of<I, S>(&self, args: I) -> String
    where
        I: IntoIterator<Item = S>,
        S: AsRef<OsStr>,
    {
        succeeded(&self.output(args))
    }

    /// Runs it with `args`; its standard error, which must have ended in failure.
    pub fn stderr_of_failure<I, S>(&self, args: I) -> String
    where
        I: IntoIterator<Item = S>,
        S: AsRef<OsStr>,
    {
        failed(&self.output(args))
    }
}

/// Runs `command` to completion (panics only when it cannot be started).
pub fn run(command: &mut Command) -> Output {
    command
        .output()
        .unwrap_or_else(|e| panic!("cannot run {command:?}: {e}"))
}

/// The standard output of a run that must have succeeded (else panics with both streams).
pub fn succeeded(out: &Output) -> String {
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(
        out.status.success(),
        "the run failed ({}):\nstdout: {stdout}\nstderr: {}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    stdout
}

/// The standard error of a run that must have failed (else panics with both streams).
pub fn failed(out: &Output) -> String {
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(
        !out.status.success(),
        "the run succeeded, a failure was expected:\nstdout: {}\nstderr: {stderr}",
        String::from_utf8_lossy(&out.stdout)
    );
    stderr
}
