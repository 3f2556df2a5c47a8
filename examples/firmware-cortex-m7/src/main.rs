//! PVTrack on a bare-metal Cortex-M7: replays a recorded sequence (embedded
//! in flash) through the tracker and prints every box over semihosting,
//! with the cost of each `update` in SysTick ticks. No heap: every buffer is
//! a static sized at compile time.
//!
//! Output lines (parsed by `cargo xtask firmware`):
//! `frame I STATE CONF X Y Z W L H YAW TICKS` and `link HEX` (the encoded
//! target-state frame for the robot) per frame, then `mem ...` with the
//! statics and the peak stack, then `done`.
#![no_std]
#![no_main]

use core::ptr::{addr_of, addr_of_mut};
use core::sync::atomic::{AtomicU32, Ordering};

use cortex_m::peripheral::syst::SystClkSource;
use cortex_m_rt::{entry, exception};
use cortex_m_semihosting::{debug, hprint, hprintln};
use pvtrack_geometry::Point;
use pvtrack_tracker::baseline::{BaselineConfig, BaselineTracker};
use pvtrack_tracker::link::{encode_wire, WIRE_CAPACITY};
use pvtrack_tracker::recording::Recording;
use pvtrack_tracker::reporter::TargetReporter;
use pvtrack_tracker::{Frame, SingleTracker, TrackState};

/// The recorded sequence, written by `cargo xtask firmware`.
static RECORDING: &[u8] = include_bytes!(env!("PVTRACK_RECORDING"));

/// Most points one recorded scan may carry (the recorder crops to this).
const MAX_POINTS: usize = 16_384;
/// SysTick reload: the counter's full 24 bits.
const RELOAD: u32 = 0x00FF_FFFF;
/// Written over the unused stack at start, to find the peak afterwards.
const STACK_PAINT: u32 = 0xA5A5_5A5A;

static mut TRACKER: BaselineTracker = BaselineTracker::new(BaselineConfig::DEFAULT);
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
    loop {}
}

#[exception]
fn SysTick() {
    SYSTICK_WRAPS.fetch_add(1, Ordering::Relaxed);
}

/// Ticks since SysTick started, wrap-safe.
fn ticks() -> u64 {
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

#[entry]
fn main() -> ! {
    paint_stack();
    let mut core = cortex_m::Peripherals::take().unwrap();
    core.SYST.set_clock_source(SystClkSource::Core);
    core.SYST.set_reload(RELOAD);
    core.SYST.clear_current();
    core.SYST.enable_interrupt();
    core.SYST.enable_counter();

    // SAFETY: main runs once and is the only code touching these statics
    // (the SysTick handler uses only the atomic).
    let tracker = unsafe { &mut *addr_of_mut!(TRACKER) };
    let points = unsafe { &mut *addr_of_mut!(POINTS) };

    let recording = match Recording::parse(RECORDING) {
        Ok(r) => r,
        Err(e) => {
            hprintln!("error {}", e);
            debug::exit(debug::EXIT_FAILURE);
            loop {}
        }
    };
    let init = recording.header().init_box();
    let mut reporter = TargetReporter::new();
    for (i, frame) in recording.enumerate() {
        let frame = match frame {
            Ok(f) => f,
            Err(e) => {
                hprintln!("error {}", e);
                debug::exit(debug::EXIT_FAILURE);
                loop {}
            }
        };
        let n = frame.points_into(points);
        let input = Frame {
            points: &points[..n],
            image: None,
            calib: None,
            timestamp_us: frame.timestamp_us,
        };
        let start = ticks();
        let out = if i == 0 {
            match tracker.start(&input, init) {
                Ok(out) => out,
                Err(e) => {
                    hprintln!("error {}", e);
                    debug::exit(debug::EXIT_FAILURE);
                    loop {}
                }
            }
        } else {
            tracker.update(&input, frame.odometry().as_ref())
        };
        let cost = ticks() - start;
        let b = out.bbox;
        hprintln!(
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
    let data = addr_of!(__edata) as usize - addr_of!(__sdata) as usize;
    let bss = addr_of!(__ebss) as usize - addr_of!(__sbss) as usize;
    hprintln!("mem data {} bss {} stack {}", data, bss, peak_stack());
    hprintln!("done");
    debug::exit(debug::EXIT_SUCCESS);
    loop {}
}
