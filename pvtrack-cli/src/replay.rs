//! `pvtrack replay` and `pvtrack live`: LiDAR scans (from a capture or the
//! network) paired with camera frames, tracked, and reported to the robot
//! controller over the link, scan by scan.
//!
//! With `--model` the PVTrack network tracks; without, the classical
//! baseline (until a trained model ships, that is the default).

use std::io::Write as _;
use std::net::{IpAddr, SocketAddr};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use pvtrack_geometry::{Calib, Point};
use pvtrack_link::{FrameDecoder, Message};
use pvtrack_tracker::baseline::{BaselineConfig, BaselineTracker};
use pvtrack_tracker::latch::Seeking;
use pvtrack_tracker::pvtrack::{PvStorage, PvTracker, PvTrackerConfig};
use pvtrack_tracker::reporter::TargetReporter;
use pvtrack_tracker::{Frame, ImageView, SingleTracker, TrackState};

use pvtrack_std::camera::ImageFolder;
use pvtrack_std::kitti::read_calib;
use pvtrack_std::lidar::scan::{Scan, ScanConfig};
use pvtrack_std::lidar::source::LidarSource;
use pvtrack_std::lidar::{Decoder, LidarError};
use pvtrack_std::link::serial::{link_over, open_serial, pty_pair, StdSerialLink};
use pvtrack_std::link::LinkSpec;
use pvtrack_std::model::ModelFile;
use pvtrack_std::start::{Init, Starter};
use pvtrack_std::sync::{Pairing, Synchronizer};

use crate::lidar_args::LidarArg;

/// What both commands share: the target, the tracker, the camera, the link.
#[derive(Clone, Debug, clap::Args)]
pub struct TrackArgs {
    /// The person's box in the first scan, `x,y,z,w,l,h,yaw` (LiDAR frame), or `ahead`,
    /// `ahead:RANGE_M` or `ahead:RANGE_M:BEARING_DEG` (5 m and 0° unless given): the person
    /// nearest that bearing within that range, looked for scan after scan until found.
    #[arg(long, allow_hyphen_values = true)]
    pub init: Init,
    /// A PVTrack weights container; without it the classical baseline tracks.
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// Where target states go: `serial:/dev/ttyX[@BAUD]`, `can:IFACE`, `canfd:IFACE`, or `pty`
    /// (a pseudo-terminal whose far end is read back and counted, for trying it out).
    #[arg(long)]
    pub link: Option<LinkSpec>,
    /// A folder of camera frames with `timestamps.txt` (same clock as the scans).
    #[arg(long)]
    pub images: Option<PathBuf>,
    /// KITTI-style calibration (P2, R0_rect, Tr_velo_to_cam) relating the camera to the LiDAR.
    #[arg(long)]
    pub camera_calib: Option<PathBuf>,
    /// Largest scan–frame time difference that still pairs them, milliseconds.
    #[arg(long, default_value_t = 20.0)]
    pub sync_tolerance_ms: f64,
    /// Write one CSV line per scan (time, state, confidence, box) to this file; while
    /// `--init ahead` looks for the person, the state is `Seeking` and the box fields empty.
    #[arg(long)]
    pub results: Option<PathBuf>,
}

/// Which LiDAR sent the packets, and its calibration.
#[derive(Clone, Debug, clap::Args)]
pub struct SensorArgs {
    /// The sensor.
    #[arg(long, value_enum)]
    pub lidar: LidarArg,
    /// The sensor's calibration file (required for qt64).
    #[arg(long)]
    pub calib: Option<PathBuf>,
}

impl SensorArgs {
    /// The decoder for this sensor and calibration.
    pub fn decoder(&self) -> Result<Decoder, LidarError> {
        Decoder::new(self.lidar.model(), self.calib.as_deref())
    }
}

/// Arguments of `pvtrack replay`.
#[derive(Clone, Debug, clap::Args)]
pub struct ReplayArgs {
    /// The capture (pcap or pcapng).
    #[arg(long)]
    pub pcap: PathBuf,
    /// The sensor and its calibration.
    #[command(flatten)]
    pub sensor: SensorArgs,
    /// UDP destination port to keep; the sensor's default when omitted.
    #[arg(long)]
    pub port: Option<u16>,
    /// Target, tracker, camera and link.
    #[command(flatten)]
    pub track: TrackArgs,
}

/// Arguments of `pvtrack live`.
#[derive(Clone, Debug, clap::Args)]
pub struct LiveArgs {
    /// UDP port the LiDAR sends to; the sensor's default when omitted.
    #[arg(long)]
    pub lidar_port: Option<u16>,
    /// Address to listen on.
    #[arg(long, default_value = "0.0.0.0")]
    pub bind: IpAddr,
    /// The sensor and its calibration.
    #[command(flatten)]
    pub sensor: SensorArgs,
    /// Stop after this many seconds without a packet (never, if omitted).
    #[arg(long)]
    pub idle_timeout_s: Option<f64>,
    /// Stop after this many scans.
    #[arg(long)]
    pub max_scans: Option<usize>,
    /// Target, tracker, camera and link.
    #[command(flatten)]
    pub track: TrackArgs,
}

/// What a run did.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TrackSummary {
    /// Scans tracked (the first one initialises), the scans looked at for the person first
    /// not counted.
    pub scans: usize,
    /// Scans looked at for the person before they were found (`--init ahead`).
    pub seeking: usize,
    /// Scans per state.
    pub tracking: usize,
    /// See `tracking`.
    pub compensating: usize,
    /// See `tracking`.
    pub lost: usize,
    /// Scans paired with a camera frame / without one.
    pub paired: usize,
    /// See `paired`.
    pub unpaired: usize,
    /// Target states sent on the link.
    pub sent: usize,
    /// With `--link pty`: target states the far end decoded.
    pub received: Option<usize>,
    /// Seconds spent inside the tracker.
    pub tracker_seconds: f64,
}

/// Sends one message on a CAN link (classic or FD, whichever was opened).
type CanSend = Box<dyn FnMut(&Message) -> Result<(), String>>;

/// The link to the robot controller, as far as reporting needs it.
enum RobotLink {
    Serial(StdSerialLink),
    /// A pty whose far end a thread reads, counting the decoded messages.
    Pty {
        link: StdSerialLink,
        stop: Arc<AtomicBool>,
        reader: JoinHandle<usize>,
    },
    Can(CanSend),
}

impl RobotLink {
    fn open(spec: &LinkSpec) -> Result<Self, Box<dyn std::error::Error>> {
        let timeout = Duration::from_millis(100);
        Ok(match spec {
            LinkSpec::Serial { path, baud } => Self::Serial(open_serial(path, *baud, timeout)?),
            LinkSpec::Pty => {
                let (near, far) = pty_pair(Duration::from_millis(20))?;
                let stop = Arc::new(AtomicBool::new(false));
                let reader = spawn_counter(far, stop.clone());
                Self::Pty {
                    link: link_over(near),
                    stop,
                    reader,
                }
            }
            LinkSpec::Can { iface } => {
                use pvtrack_std::link::can::{open_can, standard_id, ROBOT_TX_ID, TRACKER_TX_ID};
                let mut can = open_can(
                    iface,
                    standard_id(TRACKER_TX_ID),
                    standard_id(ROBOT_TX_ID),
                    timeout,
                )?;
                Self::Can(Box::new(move |m| can.send(m).map_err(|e| format!("{e:?}"))))
            }
            LinkSpec::CanFd { iface } => {
                use pvtrack_std::link::can::{
                    open_can_fd, standard_id, ROBOT_TX_ID, TRACKER_TX_ID,
                };
                let mut can = open_can_fd(
                    iface,
                    standard_id(TRACKER_TX_ID),
                    standard_id(ROBOT_TX_ID),
                    timeout,
                )?;
                Self::Can(Box::new(move |m| can.send(m).map_err(|e| format!("{e:?}"))))
            }
        })
    }

    fn send(&mut self, msg: &Message) -> Result<(), String> {
        match self {
            Self::Serial(link) | Self::Pty { link, .. } => {
                link.send(msg).map_err(|e| format!("{e:?}"))
            }
            Self::Can(send) => send(msg),
        }
    }

    /// Closes the link; for a pty, answers how many messages its far end decoded.
    fn finish(self) -> Option<usize> {
        match self {
            Self::Pty { stop, reader, .. } => {
                // Give the reader time to drain what is in flight.
                std::thread::sleep(Duration::from_millis(200));
                stop.store(true, Ordering::Relaxed);
                reader.join().ok()
            }
            _ => None,
        }
    }
}

/// Reads the far end of a pty and counts the target states it decodes.
fn spawn_counter(mut port: serialport::TTYPort, stop: Arc<AtomicBool>) -> JoinHandle<usize> {
    use std::io::Read;
    std::thread::spawn(move || {
        let mut decoder = FrameDecoder::new();
        let (mut count, mut buf) = (0, [0u8; 256]);
        while !stop.load(Ordering::Relaxed) {
            match port.read(&mut buf) {
                Ok(n) => {
                    for &b in &buf[..n] {
                        if let Some(Ok(Message::Target(_))) = decoder.push(b) {
                            count += 1;
                        }
                    }
                }
                Err(e)
                    if matches!(
                        e.kind(),
                        std::io::ErrorKind::TimedOut | std::io::ErrorKind::Interrupted
                    ) => {}
                Err(_) => break,
            }
        }
        count
    })
}

fn to_points(scan: &Scan) -> Vec<Point> {
    scan.points
        .iter()
        .map(|p| Point::new(p.x, p.y, p.z, p.intensity as f32 / 255.0))
        .collect()
}

/// Tracks every scan of `scans` per `args`, reporting each answer on the
/// link. `bar` shows progress (hidden in tests).
pub fn track_scans(
    scans: impl Iterator<Item = Result<Scan, LidarError>>,
    args: &TrackArgs,
    bar: &indicatif::ProgressBar,
) -> Result<TrackSummary, Box<dyn std::error::Error>> {
    let calib: Option<Calib> = args.camera_calib.as_deref().map(read_calib).transpose()?;
    let images = match (&args.images, &calib) {
        (Some(dir), Some(_)) => Some(ImageFolder::open(dir)?),
        (Some(_), None) => {
            return Err("--images needs --camera-calib to relate the camera to the LiDAR".into())
        }
        _ => None,
    };
    let frame_times = images.as_ref().map(|f| f.times()).unwrap_or_default();
    let mut sync = Synchronizer::new(args.sync_tolerance_ms * 1e-3)?;
    let mut next_frame = 0;

    let model = args.model.as_deref().map(ModelFile::read).transpose()?;
    let mut storage = Box::new(PvStorage::new());
    let mut tracker: Box<dyn SingleTracker + '_> = match &model {
        Some(m) => Box::new(PvTracker::new(
            m.network()?,
            &mut storage,
            PvTrackerConfig::DEFAULT,
        )),
        None => Box::new(BaselineTracker::new(BaselineConfig::default())),
    };
    let mut link = args.link.as_ref().map(RobotLink::open).transpose()?;
    let mut results = match &args.results {
        Some(p) => {
            let mut f = std::io::BufWriter::new(
                std::fs::File::create(p).map_err(|e| format!("{}: {e}", p.display()))?,
            );
            writeln!(f, "scan,time_s,state,confidence,x,y,z,w,l,h,yaw")?;
            Some(f)
        }
        None => None,
    };

    let mut summary = TrackSummary::default();
    let mut starter = Starter::new(&args.init);
    let mut reporter = TargetReporter::new();
    let mut tracker_time = Duration::ZERO;
    for scan in scans {
        let scan = scan?;
        let t = scan.stamp_ns as f64 * 1e-9;
        while next_frame < frame_times.len()
            && frame_times[next_frame] <= t + args.sync_tolerance_ms * 1e-3
        {
            sync.push_frame(frame_times[next_frame], next_frame)?;
            next_frame += 1;
        }
        let image = match (&images, sync.pair(t, true)?) {
            (Some(folder), Pairing::Paired(i)) => folder.frame(i).transpose()?,
            _ => None,
        };
        let view = image.as_ref().and_then(|f| {
            let (w, h) = (
                u16::try_from(f.image.width()).ok()?,
                u16::try_from(f.image.height()).ok()?,
            );
            ImageView::new(w, h, f.image.as_raw()).ok()
        });
        summary.paired += usize::from(view.is_some());
        summary.unpaired += usize::from(view.is_none());
        let points = to_points(&scan);
        let frame = Frame {
            points: &points,
            image: view,
            calib: calib.as_ref(),
            timestamp_us: scan.stamp_ns / 1000,
        };
        let start = Instant::now();
        let out = if summary.scans == 0 {
            match starter.box_in(&points) {
                Ok(b) => tracker.start(&frame, b)?,
                Err(e @ Seeking::GaveUp { .. }) => return Err(e.into()),
                Err(looking) => {
                    bar.suspend(|| println!("{looking}"));
                    if let Some(f) = &mut results {
                        writeln!(f, "{},{t:.6},Seeking,0.0000,,,,,,,", summary.seeking)?;
                    }
                    summary.seeking += 1;
                    bar.inc(1);
                    continue;
                }
            }
        } else {
            tracker.update(&frame, None)
        };
        tracker_time += start.elapsed();
        summary.scans += 1;
        match out.state {
            TrackState::Tracking => summary.tracking += 1,
            TrackState::Compensating => summary.compensating += 1,
            TrackState::Lost => summary.lost += 1,
        }
        if let Some(link) = &mut link {
            link.send(&reporter.report(frame.timestamp_us, &out))?;
            summary.sent += 1;
        }
        if let Some(f) = &mut results {
            let b = out.bbox;
            writeln!(
                f,
                "{},{t:.6},{:?},{:.4},{:.4},{:.4},{:.4},{:.3},{:.3},{:.3},{:.4}",
                summary.seeking + summary.scans - 1,
                out.state,
                out.confidence,
                b.center[0],
                b.center[1],
                b.center[2],
                b.w,
                b.l,
                b.h,
                b.yaw
            )?;
        }
        bar.inc(1);
    }
    if summary.scans == 0 && summary.seeking > 0 {
        if let Starter::Ahead(seek, _) = &starter {
            return Err(format!(
                "the scans ended after {} while looking for the person (within {:.1} m, bearing {:.0}°)",
                summary.seeking,
                seek.aim().range_m(),
                seek.aim().bearing_rad().to_degrees()
            )
            .into());
        }
    }
    summary.received = link.and_then(RobotLink::finish);
    summary.tracker_seconds = tracker_time.as_secs_f64();
    Ok(summary)
}

fn print_summary(s: &TrackSummary) {
    if s.seeking > 0 {
        println!(
            "looked for the person for {} scans, then tracked",
            s.seeking
        );
    }
    println!(
        "{} scans: {} tracking, {} compensating, {} lost; camera paired {} / unpaired {}",
        s.scans, s.tracking, s.compensating, s.lost, s.paired, s.unpaired
    );
    let fps = s.scans as f64 / s.tracker_seconds.max(1e-9);
    println!(
        "tracker {:.1} ms per scan ({fps:.0} scans/s)",
        1e3 * s.tracker_seconds / s.scans.max(1) as f64
    );
    if s.sent > 0 {
        match s.received {
            Some(r) => println!(
                "link: sent {} target states, the far end decoded {r}",
                s.sent
            ),
            None => println!("link: sent {} target states", s.sent),
        }
    }
}

fn spinner(what: &str) -> indicatif::ProgressBar {
    let bar = indicatif::ProgressBar::new_spinner();
    if let Ok(style) =
        indicatif::ProgressStyle::with_template("{spinner} {prefix}: {pos} scans, {per_sec}")
    {
        bar.set_style(style);
    }
    bar.set_prefix(what.to_string());
    bar
}

/// Runs `pvtrack replay`.
pub fn run_replay(args: &ReplayArgs) -> Result<(), Box<dyn std::error::Error>> {
    let port = args
        .port
        .unwrap_or(args.sensor.lidar.model().default_port());
    let source = LidarSource::from_pcap(
        &args.pcap,
        Some(port),
        args.sensor.decoder()?,
        ScanConfig::default(),
    )?;
    let bar = spinner("replay");
    let summary = track_scans(source, &args.track, &bar)?;
    bar.finish_and_clear();
    print_summary(&summary);
    Ok(())
}

/// Runs `pvtrack live`.
pub fn run_live(args: &LiveArgs) -> Result<(), Box<dyn std::error::Error>> {
    let port = args
        .lidar_port
        .unwrap_or(args.sensor.lidar.model().default_port());
    let idle = args.idle_timeout_s.map(Duration::from_secs_f64);
    let source = LidarSource::from_udp(
        SocketAddr::new(args.bind, port),
        idle,
        args.sensor.decoder()?,
        ScanConfig::default(),
    )?;
    let bar = spinner("live");
    let limit = args.max_scans.unwrap_or(usize::MAX);
    let summary = track_scans(source.take(limit), &args.track, &bar)?;
    bar.finish_and_clear();
    print_summary(&summary);
    Ok(())
}
