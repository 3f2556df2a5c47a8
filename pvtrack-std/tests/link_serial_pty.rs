//! The serial transport over a real pseudo-terminal pair (kernel tty layer,
//! raw mode): both directions, many messages, and a self-test run.

use std::thread;
use std::time::Duration;

use pvtrack_link::{Heartbeat, Message, Node};
use pvtrack_std::link::self_test::{self_test, test_target};
use pvtrack_std::link::serial::{link_over, pty_pair};
use pvtrack_std::link::LinkSpec;

#[test]
fn messages_cross_a_pty_pair_both_ways() {
    let (a, b) = pty_pair(Duration::from_secs(5)).expect("openpty");
    let mut tracker = link_over(a);
    let mut robot = link_over(b);
    const N: u32 = 2_000;
    // The robot answers each target state with a heartbeat carrying its seq.
    let robot_side = thread::spawn(move || {
        for i in 0..N {
            let got = robot.receive().expect("robot receive");
            assert_eq!(got, test_target(i));
            robot
                .send(&Message::Heartbeat(Heartbeat {
                    node: Node::Robot,
                    seq: i,
                    time_us: u64::from(i),
                }))
                .expect("robot send");
        }
        robot // kept open until the tracker has read everything (see below)
    });
    for i in 0..N {
        tracker.send(&test_target(i)).expect("tracker send");
        match tracker.receive().expect("tracker receive") {
            Message::Heartbeat(h) => assert_eq!((h.node, h.seq), (Node::Robot, i)),
            other => panic!("expected a heartbeat, got {other:?}"),
        }
    }
    let robot = robot_side.join().expect("robot thread");
    let robot_stats = robot.stats();
    assert_eq!(robot_stats.accepted, N);
    assert_eq!(robot_stats.rejected(), 0);
    assert_eq!(tracker.stats().accepted, N);
}

#[test]
fn a_burst_of_back_to_back_frames_is_not_lost() {
    // 500 frames written before the reader starts: the pty buffers them and
    // reads return several frames per call.
    let (a, b) = pty_pair(Duration::from_secs(5)).expect("openpty");
    let mut tx = link_over(a);
    let mut rx = link_over(b);
    let writer = thread::spawn(move || {
        for i in 0..500 {
            tx.send(&test_target(i)).expect("send");
        }
        // Handed back so the end stays open: closing a pty hangs up the other
        // side, and unread bytes go with it.
        tx
    });
    for i in 0..500 {
        assert_eq!(rx.receive().expect("receive"), test_target(i));
    }
    let _tx = writer.join().expect("writer");
}

#[test]
fn pty_self_test_gets_every_echo_back() {
    let report = self_test(&LinkSpec::Pty, 300, Duration::from_secs(2)).expect("self test");
    assert_eq!((report.sent, report.received, report.lost), (300, 300, 0));
    assert_eq!(report.mismatched, 0);
    assert_eq!(report.rtt_us.len(), 300);
    assert!(report.rtt_quantile(0.5).is_some());
}

#[test]
fn link_specs_parse_and_bad_ones_are_refused() {
    assert_eq!("pty".parse::<LinkSpec>().unwrap(), LinkSpec::Pty);
    assert_eq!(
        "serial:/dev/ttyUSB0@921600".parse::<LinkSpec>().unwrap(),
        LinkSpec::Serial {
            path: "/dev/ttyUSB0".into(),
            baud: 921_600
        }
    );
    assert_eq!(
        "serial:/dev/ttyS1".parse::<LinkSpec>().unwrap().to_string(),
        "serial:/dev/ttyS1@115200"
    );
    assert_eq!(
        "can:vcan0".parse::<LinkSpec>().unwrap(),
        LinkSpec::Can {
            iface: "vcan0".into()
        }
    );
    for bad in ["", "serial:", "udp:1.2.3.4", "serial:/dev/x@fast", "can"] {
        let err = bad.parse::<LinkSpec>().unwrap_err();
        assert!(err.to_string().contains("bad link"), "{bad}: {err}");
    }
}

#[test]
fn a_missing_serial_device_is_a_clear_error() {
    let spec: LinkSpec = "serial:/dev/does-not-exist-pvtrack".parse().unwrap();
    let err = self_test(&spec, 1, Duration::from_millis(10)).unwrap_err();
    assert!(
        err.to_string().contains("/dev/does-not-exist-pvtrack"),
        "{err}"
    );
}
