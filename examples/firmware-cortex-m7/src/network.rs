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
/// The opened container: its tensor table (~12 KiB) lives here, not on the stack.
static mut TABLE: Option<Weights<'static, ModelConfig>> = None;
static mut TRACKER: MaybeUninit<PvTracker<'static, 'static>> = MaybeUninit::uninit();

/// Bytes of weights in flash.
pub fn weights_len() -> usize {
    WEIGHTS.0.len()
}

/// Opens the container, checks it against this build's model and builds the tracker: its
/// buffers and arena are the zeroed `STORAGE`, the tensor table goes into `TABLE`, the few
/// KiB of layer views into `TRACKER`. Nothing large passes through the stack.
pub fn load() -> Result<&'static mut PvTracker<'static, 'static>, NetworkError> {
    // SAFETY: runs once, before anything else touches these statics; from now on the
    // tracker holds the only references to `TABLE`'s tensors and to `STORAGE`.
    unsafe {
        let weights = Weights::<ModelConfig>::open_into(&WEIGHTS.0, &mut *addr_of_mut!(TABLE))?;
        let network = Network::load(weights)?;
        let storage = &mut *addr_of_mut!(STORAGE);
        let tracker = (*addr_of_mut!(TRACKER)).write(PvTracker::new(
            network,
            storage,
            PvTrackerConfig::DEFAULT,
        ));
        Ok(tracker)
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
