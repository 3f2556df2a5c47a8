//! End to end: the `pvtrack link-test` binary on a pty it makes itself.

use std::process::Command;

#[test]
fn link_test_pty_runs_and_reports() {
    let out = Command::new(env!("CARGO_BIN_EXE_pvtrack-e2e"))
        .args(["link-test", "--link", "pty", "--count", "200"])
        .output()
        .expect("run pvtrack");
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "stdout: {stdout}\nstderr: {stderr}");
    assert!(
        stdout.contains("sent 200, received 200, lost 0, mismatched 0, frames rejected 0"),
        "{stdout}"
    );
    assert!(stdout.contains("round trip (us): min "), "{stdout}");
}

#[test]
fn link_test_with_a_bad_link_fails_with_a_message() {
    let out = Command::new(env!("CARGO_BIN_EXE_pvtrack-e2e"))
        .args(["link-test", "--link", "udp:nowhere"])
        .output()
        .expect("run pvtrack");
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("bad link"), "{stderr}");
}
