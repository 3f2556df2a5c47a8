//! `pvtrack link-test`: a loopback self-test of a link.

use std::time::Duration;

use pvtrack_std::link::self_test::self_test;
use pvtrack_std::link::LinkSpec;

/// Arguments of `pvtrack link-test`.
#[derive(clap::Args, Debug, Clone)]
pub struct LinkTestArgs {
    /// `serial:/dev/ttyX[@BAUD]` (with a TX–RX loopback plug), `can:IFACE`, `canfd:IFACE`, or
    /// `pty`.
    #[arg(long)]
    pub link: LinkSpec,
    /// Target states to send.
    #[arg(long, default_value_t = 1000)]
    pub count: u32,
    /// How long to wait for each echo before counting it lost, milliseconds.
    #[arg(long, default_value_t = 500)]
    pub timeout_ms: u64,
}

/// `pvtrack link-test`: runs the self-test and prints what it measured.
/// Fails when any echo was lost or wrong.
pub fn run(args: &LinkTestArgs) -> Result<(), Box<dyn std::error::Error>> {
    let report = self_test(
        &args.link,
        args.count,
        Duration::from_millis(args.timeout_ms),
    )?;
    println!("link-test {}: {report}", args.link);
    if report.received != report.sent {
        return Err(format!(
            "{} of {} target states did not come back intact",
            report.sent - report.received,
            report.sent
        )
        .into());
    }
    Ok(())
}
