//! The PVTrack tracker over weights embedded in flash (feature `pvtrack`): the container is
//! `include_bytes!`'d 4-byte aligned (as `Weights::open` reads f32 in place), the tracker's
//! storage (activation arena and buffers) is a zeroed static.

use core::mem::MaybeUninit;
use core::ptr::addr_of_mut;

use pvtrack_nn::Weights;
use pvtrack_tracker::network::{ModelConfig, Network, NetworkError};
use pvtrack_tracker::pvtrack::{PvStorage, PvTracker, PvTrackerConfig};
use pvtrack_tracker::{Frame, Odometry, SingleTracker, TrackError, TrackOutput, TrackState};

use crate::{ticks, Stages, Tracker};

/// The bytes of `T`, aligned to 4 (an unsized `Aligned<[u8]>` keeps the alignment).
#[repr(C, align(4))]
struct Aligned<T: ?Sized>(T);

/// The weights container, written by training and named by `cargo xtask firmware --model`.
static WEIGHTS: &Aligned<[u8]> = &Aligned(*include_bytes!(env!("PVTRACK_WEIGHTS")));

static mut STORAGE: PvStorage = PvStorage::new();
static mut TRACKER: MaybeUninit<PvTracker<'static, 'static>> = MaybeUninit::uninit();

/// Bytes of weights in flash.
pub fn weights_len() -> usize {
    WEIGHTS.0.len()
}

/// Opens the container, checks it against this build's model and builds the tracker: its
/// buffers and arena are the zeroed `STORAGE`, the few KiB of layer views go into `TRACKER`.
/// Call before anything uses the scan buffer `POINTS`.
pub fn load() -> Result<&'static mut PvTracker<'static, 'static>, NetworkError> {
    // The weights' 12 KiB tensor table, the layer views and the moves of both need about
    // 30 KiB of stack, more than the ~27 KiB the RAM budget leaves. So the loading runs on a
    // stack borrowed from the scan buffer, which holds nothing yet (the first scan is decoded
    // into it after this returns).
    let top = (addr_of_mut!(crate::POINTS) as usize
        + core::mem::size_of_val(unsafe {
            // SAFETY: only the size is read, no reference outlives this expression.
            &*addr_of_mut!(crate::POINTS)
        }))
        & !7;
    let mut result = Err(NetworkError::UnknownLayer);
    // SAFETY: `top` is the 8-aligned end of the scan buffer, unused so far and not borrowed by
    // anything while `construct` runs on it; `construct` returns normally (panics abort).
    unsafe { call_on_stack(top, construct, &mut result) };
    result?;
    // SAFETY: `construct` answered Ok, so it initialised the tracker.
    Ok(unsafe { (*addr_of_mut!(TRACKER)).assume_init_mut() })
}

/// Loads the network and builds the tracker into `TRACKER` (on the borrowed stack); answers
/// in `result`.
extern "C" fn construct(result: &mut Result<(), NetworkError>) {
    let network = Weights::<ModelConfig>::open(&WEIGHTS.0)
        .map_err(NetworkError::from)
        .and_then(|weights| Network::load(&weights));
    *result = network.map(|network| {
        // SAFETY: runs once, before anything else touches the statics; the tracker holds the
        // only reference to `STORAGE` from now on.
        unsafe {
            let storage = &mut *addr_of_mut!(STORAGE);
            (*addr_of_mut!(TRACKER)).write(PvTracker::new(
                network,
                storage,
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
