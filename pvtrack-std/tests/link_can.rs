//! The CAN transport: the segmentation layer over an in-memory bus (always),
//! and over SocketCAN on `vcan0` when the kernel offers one (otherwise this
//! says loudly that it skipped).

use std::collections::VecDeque;
use std::convert::Infallible;
use std::time::Duration;

use embedded_can::{blocking::Can, Frame, Id, StandardId};
use pvtrack_link::{CanLink, LinkError};
use pvtrack_std::link::self_test::{self_test, test_target};
use pvtrack_std::link::LinkSpec;
use pvtrack_testkit::rng::SplitMix64;

/// A CAN (or CAN FD) frame held in memory.
#[derive(Clone, Debug)]
struct MemFrame {
    id: Id,
    data: Vec<u8>,
}

impl Frame for MemFrame {
    fn new(id: impl Into<Id>, data: &[u8]) -> Option<Self> {
        (data.len() <= 64).then(|| Self {
            id: id.into(),
            data: data.to_vec(),
        })
    }
    fn new_remote(_id: impl Into<Id>, _dlc: usize) -> Option<Self> {
        None
    }
    fn is_extended(&self) -> bool {
        matches!(self.id, Id::Extended(_))
    }
    fn is_remote_frame(&self) -> bool {
        false
    }
    fn id(&self) -> Id {
        self.id
    }
    fn dlc(&self) -> usize {
        self.data.len()
    }
    fn data(&self) -> &[u8] {
        &self.data
    }
}

/// A bus that delivers what it is given, after an optional drop/reorder
/// step applied by the test.
#[derive(Default)]
struct MemBus {
    wire: VecDeque<MemFrame>,
}

#[derive(Debug)]
struct Empty;

impl embedded_can::Error for Empty {
    fn kind(&self) -> embedded_can::ErrorKind {
        embedded_can::ErrorKind::Other
    }
}

impl Can for MemBus {
    type Frame = MemFrame;
    type Error = Empty;
    fn transmit(&mut self, frame: &MemFrame) -> Result<(), Empty> {
        self.wire.push_back(frame.clone());
        Ok(())
    }
    fn receive(&mut self) -> Result<MemFrame, Empty> {
        self.wire.pop_front().ok_or(Empty)
    }
}

/// A bus that only ever holds classic 8-byte frames.
struct ClassicOnly;

impl Can for ClassicOnly {
    type Frame = ClassicFrame;
    type Error = Infallible;
    fn transmit(&mut self, _: &ClassicFrame) -> Result<(), Infallible> {
        Ok(())
    }
    fn receive(&mut self) -> Result<ClassicFrame, Infallible> {
        unreachable!("not used")
    }
}

struct ClassicFrame;

impl Frame for ClassicFrame {
    fn new(_id: impl Into<Id>, data: &[u8]) -> Option<Self> {
        (data.len() <= 8).then_some(ClassicFrame)
    }
    fn new_remote(_id: impl Into<Id>, _dlc: usize) -> Option<Self> {
        None
    }
    fn is_extended(&self) -> bool {
        false
    }
    fn is_remote_frame(&self) -> bool {
        false
    }
    fn id(&self) -> Id {
        Id::Standard(StandardId::ZERO)
    }
    fn dlc(&self) -> usize {
        0
    }
    fn data(&self) -> &[u8] {
        &[]
    }
}

fn id(raw: u16) -> Id {
    Id::Standard(StandardId::new(raw).unwrap())
}

fn link(fd: bool) -> CanLink<MemBus, impl FnMut() -> u32> {
    let mut t = 0u32;
    let clock = move || {
        t += 1;
        t
    };
    if fd {
        CanLink::new_fd(MemBus::default(), clock, id(0x110), id(0x110), 50)
    } else {
        CanLink::new_classic(MemBus::default(), clock, id(0x110), id(0x110), 50)
    }
}

#[test]
fn classic_and_fd_links_round_trip_over_memory() {
    for fd in [false, true] {
        let mut l = link(fd);
        for i in 0..1000 {
            l.send(&test_target(i)).unwrap();
        }
        let per_message = l.bus_mut().wire.len() / 1000;
        assert!(
            if fd {
                per_message == 1
            } else {
                per_message >= 8
            },
            "{per_message}"
        );
        assert!(l
            .bus_mut()
            .wire
            .iter()
            .all(|f| f.data.len() <= if fd { 64 } else { 8 }));
        for i in 0..1000 {
            assert_eq!(l.receive().unwrap(), test_target(i));
        }
        assert_eq!(l.stats().accepted, 1000);
        assert!(matches!(l.receive(), Err(LinkError::Io(Empty))));
    }
}

#[test]
fn lost_and_foreign_frames_drop_only_their_transfer() {
    let mut l = link(false);
    let mut rng = SplitMix64::new(7);
    const N: u32 = 20_000;
    for i in 0..N {
        l.send(&test_target(i)).unwrap();
    }
    // Lose 0.5 % of CAN frames and slip in frames of another id.
    let wire: Vec<MemFrame> = l.bus_mut().wire.drain(..).collect();
    let mut hit = vec![false; N as usize];
    let mut transfer = 0usize;
    for f in wire {
        // Segments belong to the current transfer until its last one.
        let seq = transfer;
        if f.data[0] & 0x40 != 0 {
            transfer += 1;
        }
        if rng.next_f64() < 0.005 {
            hit[seq] = true;
            continue;
        }
        if rng.next_f64() < 0.01 {
            l.bus_mut().wire.push_back(MemFrame {
                id: id(0x7ff),
                data: vec![0xc0, 1, 2],
            });
        }
        l.bus_mut().wire.push_back(f);
    }
    let mut got = Vec::new();
    while let Ok(m) = l.receive() {
        got.push(m);
    }
    let expected: Vec<_> = (0..N)
        .filter(|&i| !hit[i as usize])
        .map(test_target)
        .collect();
    assert_eq!(got.len(), expected.len());
    assert!(got == expected);
    let dropped = N as usize - expected.len();
    assert!(
        dropped > 100,
        "the test must actually drop frames: {dropped}"
    );
    assert!(l.stats().foreign > 1000);
    eprintln!(
        "CAN: {N} transfers, {dropped} hit by a lost frame and dropped, {:?}",
        l.stats()
    );
}

#[test]
fn fd_segments_on_a_classic_only_driver_are_refused() {
    let mut l = CanLink::new_fd(ClassicOnly, || 0u32, id(1), id(1), 50);
    assert!(matches!(
        l.send(&test_target(0)),
        Err(LinkError::Frame(pvtrack_link::FrameError::BufferTooSmall))
    ));
    let mut l = CanLink::new_classic(ClassicOnly, || 0u32, id(1), id(1), 50);
    assert!(l.send(&test_target(0)).is_ok());
}

#[test]
fn socketcan_on_vcan0_round_trips_or_says_why_not() {
    let spec = LinkSpec::Can {
        iface: "vcan0".into(),
    };
    match self_test(&spec, 200, Duration::from_secs(1)) {
        Ok(report) => {
            eprintln!("SocketCAN vcan0: {report}");
            assert_eq!((report.sent, report.received), (200, 200));
        }
        Err(e) => {
            eprintln!(
                "\n*** SKIPPED: SocketCAN test on vcan0 could not run: {e}\n\
                 *** (create it with `ip link add dev vcan0 type vcan && ip link set up vcan0`;\n\
                 *** this kernel may lack the vcan module). The segmentation layer was tested\n\
                 *** over the in-memory bus above instead.\n"
            );
            assert!(std::env::var_os("PVTRACK_REQUIRE_VCAN").is_none(), "{e}");
        }
    }
}
