//! The PVTrack tracker over weights embedded in flash (feature `pvtrack`): the container is
//! `include_bytes!`'d 4-byte aligned (as `Weights::open` reads f32 in place), the activation
//! arena and the tracker's inline buffers are statics.

use core::mem::MaybeUninit;
use core::ptr::addr_of_mut;

use pvtrack_nn::Weights;
use pvtrack_tracker::network::{ModelConfig, Network, NetworkArena, NetworkError};
use pvtrack_tracker::pvtrack::{PvTracker, PvTrackerConfig};
use pvtrack_tracker::{Frame, Odometry, SingleTracker, TrackError, TrackOutput, TrackState};

use crate::{ticks, Stages, Tracker};

/// The bytes of `T`, aligned to 4 (an unsized `Aligned<[u8]>` keeps the alignment).
#[repr(C, align(4))]
struct Aligned<T: ?Sized>(T);

/// The weights container, written by training and named by `cargo xtask firmware --model`.
static WEIGHTS: &Aligned<[u8]> = &Aligned(*include_bytes!(env!("PVTRACK_WEIGHTS")));

static mut ARENA: NetworkArena = NetworkArena::new();
static mut TRACKER: MaybeUninit<PvTracker<'static, 'static>> = MaybeUninit::uninit();

/// Bytes of weights in flash.
pub fn weights_len() -> usize {
    WEIGHTS.0.len()
}

/// Opens the container, checks it against this build's model and builds the tracker in its
/// static.
pub fn load() -> Result<&'static mut PvTracker<'static, 'static>, NetworkError> {
    // `PvTracker::new` assembles the whole 187 KiB tracker in its own frame and then copies it
    // out (rustc/LLVM do not build it in place), and the weights' tensor table and the layer
    // views take another ~30 KiB: far more than the ~27 KiB of stack the budget leaves. So the
    // loading runs on a stack borrowed from the arena's memory, which nothing has used yet,
    // and writes into the static. What the frames leave in the arena is never read: the
    // forward pass writes every activation before reading it (the host, on a zeroed arena,
    // answers the same boxes and link frames: `cargo xtask firmware` checks it).
    let top = (addr_of_mut!(ARENA) as usize + core::mem::size_of::<NetworkArena>()) & !7;
    let mut result = Err(NetworkError::UnknownLayer);
    // SAFETY: `top` is the 8-aligned end of the 256 KiB arena, unused so far and not borrowed
    // by anything while `construct` runs on it; `construct` returns normally (panics abort).
    unsafe { call_on_stack(top, construct, &mut result) };
    result?;
    // SAFETY: `construct` answered Ok, so it initialised the tracker.
    Ok(unsafe { (*addr_of_mut!(TRACKER)).assume_init_mut() })
}

/// Loads the network and builds the tracker into `TRACKER`, over the arena (whose memory is
/// this call's stack); answers in `result`.
extern "C" fn construct(result: &mut Result<(), NetworkError>) {
    let network = Weights::<ModelConfig>::open(&WEIGHTS.0)
        .map_err(NetworkError::from)
        .and_then(|weights| Network::load(&weights));
    *result = network.map(|network| {
        // SAFETY: runs once, before anything else touches the statics.
        unsafe {
            let arena = &mut *addr_of_mut!(ARENA);
            (*addr_of_mut!(TRACKER)).write(PvTracker::new(
                network,
                arena,
                PvTrackerConfig::DEFAULT,
            ));
        }
    });
}

/// Calls `f(arg)` with the stack pointer at `top`, then restores it.
///
/// # Safety
/// `top` must be 8-aligned, with enough memory below it that nothing else uses meanwhile.
unsafe fn call_on_stack<T>(top: usize, f: extern "C" fn(&mut T), arg: &mut T) {
    // SAFETY: r4 is callee-saved, so it holds the old stack pointer across the call; the
    // outputs name every register the AAPCS lets `f` change (this FPU has d0–d15 only, so
    // not `clobber_abi("C")`, which names d16–d31 too).
    unsafe {
        core::arch::asm!(
            "mov r4, sp",
            "mov sp, {top}",
            "blx {f}",
            "mov sp, r4",
            top = in(reg) top,
            f = in(reg) f,
            inout("r0") arg as *mut T => _,
            out("r1") _, out("r2") _, out("r3") _, out("r4") _, out("r12") _, out("lr") _,
            out("d0") _, out("d1") _, out("d2") _, out("d3") _,
            out("d4") _, out("d5") _, out("d6") _, out("d7") _,
        );
    }
}

impl Tracker for PvTracker<'static, 'static> {
    fn begin(
        &mut self,
        frame: &Frame<'_>,
        init: pvtrack_geometry::Box3,
    ) -> Result<TrackOutput, TrackError> {
        self.start(frame, init)
    }

    /// `SingleTracker::update` as its three stages, each timed.
    fn step(&mut self, frame: &Frame<'_>, odometry: Option<&Odometry>) -> (TrackOutput, Stages) {
        let t0 = ticks();
        let prepared = self.prepare(frame, odometry);
        let t1 = ticks();
        let Some(prepared) = prepared else {
            let lost = TrackOutput {
                bbox: pvtrack_geometry::Box3::new([0.0; 3], 0.1, 0.1, 0.1, 0.0),
                confidence: 0.0,
                state: TrackState::Lost,
            };
            return (lost, Some([t1 - t0, 0, 0]));
        };
        let proposals = self.infer();
        let t2 = ticks();
        let out = self.conclude(frame, &prepared, &proposals);
        let t3 = ticks();
        (out, Some([t1 - t0, t2 - t1, t3 - t2]))
    }
}
