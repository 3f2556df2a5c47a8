//! The host's run of the same recording through the same tracker as the firmware: the
//! reference every firmware box and link frame is compared with.

use std::path::{Path, PathBuf};

use pvtrack_geometry::Point;
use pvtrack_link::{encode_wire, WIRE_CAPACITY};
use pvtrack_nn::Weights;
use pvtrack_tracker::baseline::{BaselineConfig, BaselineTracker};
use pvtrack_tracker::network::{ModelConfig, Network};
use pvtrack_tracker::pvtrack::{PvStorage, PvTracker, PvTrackerConfig};
use pvtrack_tracker::recording::camera::CameraFrames;
use pvtrack_tracker::recording::Recording;
use pvtrack_tracker::reporter::TargetReporter;
use pvtrack_tracker::{Frame, SingleTracker, TrackOutput, TrackState};

use crate::scene::{Selection, BASELINE, PVTRACK};

/// Which tracker runs, on both sides.
#[derive(Clone, Debug)]
pub enum TrackerKind {
    /// The classical baseline (no model).
    Baseline,
    /// PvTracker over this weights container.
    PvTrack(PathBuf),
}

impl TrackerKind {
    /// The points recorded for this tracker (the firmware's scan buffer differs).
    pub fn selection(&self) -> Selection {
        match self {
            Self::Baseline => BASELINE,
            Self::PvTrack(_) => PVTRACK,
        }
    }
}

/// One frame's result, from either side.
#[derive(Clone, Debug)]
pub struct Row {
    pub state: TrackState,
    pub output: TrackOutput,
    pub ticks: u64,
    /// Ticks of prepare / network / conclude, when the tracker is split in stages.
    pub stages: Option<[u64; 3]>,
    /// The encoded target-state frame, hex.
    pub link: String,
}

/// A model file's bytes, 4-byte aligned (as `Weights::open` needs).
pub struct AlignedModel {
    buf: Vec<u8>,
    start: usize,
    len: usize,
}

impl AlignedModel {
    pub fn read(path: &Path) -> Result<Self, String> {
        let bytes = std::fs::read(path).map_err(|e| format!("model {}: {e}", path.display()))?;
        let mut buf = vec![0u8; bytes.len() + 3];
        let start = buf.as_ptr().align_offset(4);
        buf[start..start + bytes.len()].copy_from_slice(&bytes);
        Ok(Self {
            buf,
            start,
            len: bytes.len(),
        })
    }

    pub fn bytes(&self) -> &[u8] {
        &self.buf[self.start..self.start + self.len]
    }
}

/// Runs `recording` with `camera` through `kind` on the host.
pub fn run_host(
    recording: &[u8],
    camera: &CameraFrames<'_>,
    kind: &TrackerKind,
) -> Result<Vec<Row>, String> {
    match kind {
        TrackerKind::Baseline => {
            let mut tracker = Box::new(BaselineTracker::new(BaselineConfig::DEFAULT));
            replay(recording, None, BASELINE.max_points, &mut *tracker)
        }
        TrackerKind::PvTrack(path) => {
            let model = AlignedModel::read(path)?;
            let weights = Weights::<ModelConfig>::open(model.bytes())
                .map_err(|e| format!("model {}: {e}", path.display()))?;
            let network =
                Network::load(&weights).map_err(|e| format!("model {}: {e}", path.display()))?;
            let mut storage = Box::new(PvStorage::new());
            let mut tracker = Box::new(PvTracker::new(
                network,
                &mut storage,
                PvTrackerConfig::DEFAULT,
            ));
            replay(recording, Some(camera), PVTRACK.max_points, &mut *tracker)
        }
    }
}

/// Every frame of `bytes` through `tracker`, with the camera's images when given (the
/// baseline reads none); `max_points` is the firmware's scan buffer.
fn replay(
    bytes: &[u8],
    camera: Option<&CameraFrames<'_>>,
    max_points: usize,
    tracker: &mut dyn SingleTracker,
) -> Result<Vec<Row>, String> {
    let recording = Recording::parse(bytes).map_err(|e| e.to_string())?;
    let init = recording.header().init_box();
    let mut points = vec![Point::default(); max_points];
    let mut rows = Vec::new();
    let mut reporter = TargetReporter::new();
    for (i, frame) in recording.enumerate() {
        let frame = frame.map_err(|e| e.to_string())?;
        if frame.point_count() > max_points {
            return Err(format!(
                "frame {i} has {} points, the firmware holds {max_points}",
                frame.point_count()
            ));
        }
        let n = frame.points_into(&mut points);
        let image = camera.and_then(|c| c.image(i));
        let input = Frame {
            points: &points[..n],
            image,
            calib: camera.filter(|_| image.is_some()).map(|c| &c.calib),
            timestamp_us: frame.timestamp_us,
        };
        let output = if i == 0 {
            tracker.start(&input, init).map_err(|e| e.to_string())?
        } else {
            tracker.update(&input, frame.odometry().as_ref())
        };
        let mut wire = [0u8; WIRE_CAPACITY + 2];
        let n = encode_wire(&reporter.report(frame.timestamp_us, &output), &mut wire)
            .map_err(|e| e.to_string())?;
        let link = wire[..n].iter().map(|b| format!("{b:02x}")).collect();
        rows.push(Row {
            state: output.state,
            output,
            ticks: 0,
            stages: None,
            link,
        });
    }
    Ok(rows)
}
