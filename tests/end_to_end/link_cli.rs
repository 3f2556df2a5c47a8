//! End to end: the `pvtrack link-test` binary on a pty it makes itself.

use crate::pvtrack;

#[test]
fn link_test_pty_runs_and_reports() {
    let stdout = pvtrack().stdout_of(["link-test", "--link", "pty", "--count", "200"]);
    assert!(
        stdout.contains("sent 200, received 200, lost 0, mismatched 0, frames rejected 0"),
        "{stdout}"
    );
    assert!(stdout.contains("round trip (us): min "), "{stdout}");
}

#[test]
fn link_test_with_a_bad_link_fails_with_a_message() {
    let stderr = pvtrack().stderr_of_failure(["link-test", "--link", "udp:nowhere"]);
    assert!(stderr.contains("bad link"), "{stderr}");
}
