//! PVTrack on a bare-metal Cortex-M7: replays a recorded sequence (scans,
//! odometry, camera frames and calibration, embedded in flash) through the
//! tracker and prints every box over semihosting, with the cost of each
//! `update` in SysTick ticks. No heap: every buffer is a static sized at
//! compile time. With the `pvtrack` feature the tracker is `PvTracker` over
//! the weights in `PVTRACK_WEIGHTS`; without it, the classical baseline.
//!
//! Output lines (parsed by `cargo xtask firmware`):
//! `tracker NAME WEIGHT_BYTES`, then per frame
//! `frame I STATE CONF X Y Z W L H YAW TICKS PREP NET CONC` (the stages'
//! ticks, `-` when the tracker is not split in stages) and `link HEX` (the
//! encoded target-state frame for the robot), then `mem ...` with the
//! statics and the peak stack, then `done`.
#![no_std]
#![no_main]

use core::ptr::{addr_of, addr_of_mut};
use core::sync::atomic::{AtomicU32, Ordering};

use cortex_m::peripheral::syst::SystClkSource;
use cortex_m_rt::{entry, exception, ExceptionFrame};
use cortex_m_semihosting::{debug, hprint, hprintln};
use pvtrack_geometry::{Box3, Point};
use pvtrack_link::{encode_wire, WIRE_CAPACITY};
use pvtrack_tracker::recording::camera::CameraFrames;
use pvtrack_tracker::recording::Recording;
use pvtrack_tracker::reporter::TargetReporter;
use pvtrack_tracker::{Frame, Odometry, TrackError, TrackOutput, TrackState};

#[cfg(feature = "pvtrack")]
mod network;

/// The recorded sequence, written by `cargo xtask firmware`.
static RECORDING: &[u8] = include_bytes!(env!("PVTRACK_RECORDING"));
/// The camera frame nearest each recorded scan, and the calibration.
static CAMERA: &[u8] = include_bytes!(env!("PVTRACK_CAMERA"));

/// Most points one recorded scan may carry (the recorder crops to this, per
/// tracker: `xtask/src/scene.rs`). With PvTracker the 512 KiB RAM budget
/// holds the tracker's 443 KiB storage (network arena and buffers) and this scan.
#[cfg(feature = "pvtrack")]
const MAX_POINTS: usize = 2800;
#[cfg(not(feature = "pvtrack"))]
const MAX_POINTS: usize = 6000;
/// SysTick reload: the counter's full 24 bits.
const RELOAD: u32 = 0x00FF_FFFF;
/// Written over the unused stack at start, to find the peak afterwards.
const STACK_PAINT: u32 = 0xA5A5_5A5A;

#[cfg(not(feature = "pvtrack"))]
static mut TRACKER: pvtrack_tracker::baseline::BaselineTracker =
    pvtrack_tracker::baseline::BaselineTracker::new(
        pvtrack_tracker::baseline::BaselineConfig::DEFAULT,
    );
static mut POINTS: [Point; MAX_POINTS] = [Point::new(0.0, 0.0, 0.0, 0.0); MAX_POINTS];
static SYSTICK_WRAPS: AtomicU32 = AtomicU32::new(0);

extern "C" {
    // From cortex-m-rt's link.x (with flip-link the stack sits at the start of RAM).
    static _stack_start: u32;
    static __sdata: u32;
    static __edata: u32;
    static __sbss: u32;
    static __ebss: u32;
}

#[panic_handler]
fn panic(info: &core::panic::PanicInfo) -> ! {
    hprintln!("error panic: {}", info);
    debug::exit(debug::EXIT_FAILURE);
    loop {
        cortex_m::asm::wfi();
    }
}

#[exception]
unsafe fn HardFault(frame: &ExceptionFrame) -> ! {
    // A stack overflow locks up before this runs (flip-link puts the stack below RAM's start,
    // so the fault's own stacking fails): QEMU then hangs and the xtask's timeout reports it.
    fail(format_args!("hardfault pc {:#010x}", frame.pc()))
}

#[exception]
fn SysTick() {
    SYSTICK_WRAPS.fetch_add(1, Ordering::Relaxed);
}

/// Ticks of an update's stages (prepare, network, conclude), if it has them.
pub(crate) type Stages = Option<[u64; 3]>;

/// What the replay needs of a tracker.
pub(crate) trait Tracker {
    /// `SingleTracker::start`.
    fn begin(&mut self, frame: &Frame<'_>, init: Box3) -> Result<TrackOutput, TrackError>;
    /// `SingleTracker::update`, with its stages' ticks when it is split in stages.
    fn step(&mut self, frame: &Frame<'_>, odometry: Option<&Odometry>) -> (TrackOutput, Stages);
}

#[cfg(not(feature = "pvtrack"))]
impl Tracker for pvtrack_tracker::baseline::BaselineTracker {
    fn begin(&mut self, frame: &Frame<'_>, init: Box3) -> Result<TrackOutput, TrackError> {
        pvtrack_tracker::SingleTracker::start(self, frame, init)
    }

    fn step(&mut self, frame: &Frame<'_>, odometry: Option<&Odometry>) -> (TrackOutput, Stages) {
        (
            pvtrack_tracker::SingleTracker::update(self, frame, odometry),
            None,
        )
    }
}

/// Prints `error WHAT` and stops QEMU with a failure.
fn fail(what: impl core::fmt::Display) -> ! {
    hprintln!("error {}", what);
    debug::exit(debug::EXIT_FAILURE);
    loop {
        cortex_m::asm::wfi();
    }
}

/// Ticks since SysTick started, wrap-safe.
pub(crate) fn ticks() -> u64 {
    loop {
        let before = SYSTICK_WRAPS.load(Ordering::Relaxed);
        let current = cortex_m::peripheral::SYST::get_current();
        if SYSTICK_WRAPS.load(Ordering::Relaxed) == before {
            return before as u64 * (RELOAD as u64 + 1) + (RELOAD - current) as u64;
        }
    }
}

fn state_name(s: TrackState) -> &'static str {
    match s {
        TrackState::Tracking => "tracking",
        TrackState::Compensating => "compensating",
        TrackState::Lost => "lost",
    }
}

/// Bottom of RAM: with flip-link, the lowest address the stack can reach.
const RAM_START: usize = 0x2000_0000;

/// Paints the stack from its lowest address up to a little below the
/// current stack pointer.
fn paint_stack() {
    let sp = cortex_m::register::msp::read() as usize;
    let mut a = RAM_START;
    while a + 256 < sp {
        // SAFETY: [RAM_START, sp - 256) is stack that no frame uses yet
        // (flip-link places the stack at the bottom of RAM, growing down
        // from _stack_start); writing it is invisible to Rust objects.
        unsafe { core::ptr::write_volatile(a as *mut u32, STACK_PAINT) };
        a += 4;
    }
}

/// Bytes of stack ever used: from the top down to the lowest overwritten word.
fn peak_stack() -> usize {
    let top = addr_of!(_stack_start) as usize;
    let mut a = RAM_START;
    // SAFETY: reads words of the stack region painted above.
    while a < top && unsafe { core::ptr::read_volatile(a as *const u32) } == STACK_PAINT {
        a += 4;
    }
    top - a
}

/// Every recorded frame through `tracker`: prints the box, the cost and the link frame.
fn replay(tracker: &mut impl Tracker, points: &mut [Point]) {
    let recording = Recording::parse(RECORDING).unwrap_or_else(|e| fail(e));
    let camera = CameraFrames::parse(CAMERA).unwrap_or_else(|e| fail(e));
    let init = recording.header().init_box();
    let mut reporter = TargetReporter::new();
    for (i, frame) in recording.enumerate() {
        let frame = frame.unwrap_or_else(|e| fail(e));
        let n = frame.points_into(points);
        // The baseline reads no image (and so links no camera data).
        let image = camera.image(i).filter(|_| cfg!(feature = "pvtrack"));
        let input = Frame {
            points: &points[..n],
            image,
            calib: image.map(|_| &camera.calib),
            timestamp_us: frame.timestamp_us,
        };
        let start = ticks();
        let (out, stages) = if i == 0 {
            (
                tracker.begin(&input, init).unwrap_or_else(|e| fail(e)),
                None,
            )
        } else {
            tracker.step(&input, frame.odometry().as_ref())
        };
        let cost = ticks() - start;
        let b = out.bbox;
        hprint!(
            "frame {} {} {:.6} {:.6} {:.6} {:.6} {:.6} {:.6} {:.6} {:.6} {}",
            i,
            state_name(out.state),
            out.confidence,
            b.center[0],
            b.center[1],
            b.center[2],
            b.w,
            b.l,
            b.h,
            b.yaw,
            cost
        );
        match stages {
            Some([p, n, c]) => hprintln!(" {} {} {}", p, n, c),
            None => hprintln!(" - - -"),
        }
        let mut wire = [0u8; WIRE_CAPACITY + 2];
        match encode_wire(&reporter.report(frame.timestamp_us, &out), &mut wire) {
            Ok(n) => {
                hprint!("link ");
                for b in &wire[..n] {
                    hprint!("{:02x}", b);
                }
                hprintln!();
            }
            Err(e) => hprintln!("error link {}", e),
        }
    }
}

#[entry]
fn main() -> ! {
    paint_stack();
    let mut core = cortex_m::Peripherals::take().unwrap();
    core.SYST.set_clock_source(SystClkSource::Core);
    core.SYST.set_reload(RELOAD);
    core.SYST.clear_current();
    core.SYST.enable_interrupt();
    core.SYST.enable_counter();

    // Before the scan buffer is borrowed: the loading runs on its memory.
    #[cfg(feature = "pvtrack")]
    let tracker = match network::load() {
        Ok(t) => {
            hprintln!("tracker pvtrack {}", network::weights_len());
            t
        }
        Err(e) => fail(e),
    };
    // SAFETY: main runs once and is the only code touching these statics
    // (the SysTick handler uses only the atomic).
    let points = unsafe { &mut *addr_of_mut!(POINTS) };
    #[cfg(not(feature = "pvtrack"))]
    let tracker = {
        hprintln!("tracker baseline 0");
        // SAFETY: as above.
        unsafe { &mut *addr_of_mut!(TRACKER) }
    };
    replay(tracker, points);
    let data = addr_of!(__edata) as usize - addr_of!(__sdata) as usize;
    let bss = addr_of!(__ebss) as usize - addr_of!(__sbss) as usize;
    hprintln!("mem data {} bss {} stack {}", data, bss, peak_stack());
    hprintln!("done");
    debug::exit(debug::EXIT_SUCCESS);
    loop {
        cortex_m::asm::wfi();
    }
}
