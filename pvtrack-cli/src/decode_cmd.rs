//! `pvtrack decode`: every assembled scan of a capture as a binary PCD file.

use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use pvtrack_std::lidar::scan::{Scan, ScanConfig};
use pvtrack_std::lidar::source::LidarSource;
use pvtrack_std::lidar::Decoder;
use pvtrack_std::pcd::{write_binary, PcdField, PcdType};

use crate::lidar_args::{LidarArg, ReturnsArg};

/// Arguments of `pvtrack decode`.
#[derive(Debug, clap::Args)]
pub struct DecodeArgs {
    /// The capture (pcap or pcapng).
    #[arg(long)]
    pub pcap: PathBuf,
    /// The sensor that sent the packets.
    #[arg(long, value_enum)]
    pub lidar: LidarArg,
    /// Calibration file (VLP-16 YAML, RS-16 angle.csv, QT64 CSV); the
    /// nominal table when omitted (required for qt64).
    #[arg(long)]
    pub calib: Option<PathBuf>,
    /// Where the PCD files go (created if missing).
    #[arg(long)]
    pub out_dir: PathBuf,
    /// UDP destination port to keep; the sensor's default when omitted.
    #[arg(long)]
    pub port: Option<u16>,
    /// Azimuth where scans are cut, degrees.
    #[arg(long, default_value_t = 0.0)]
    pub cut_azimuth: f32,
    /// Nearest range kept, metres.
    #[arg(long, default_value_t = 0.3)]
    pub min_range: f32,
    /// Farthest range kept, metres.
    #[arg(long, default_value_t = 300.0)]
    pub max_range: f32,
    /// Echoes kept from dual-return packets.
    #[arg(long, value_enum, default_value_t = ReturnsArg::All)]
    pub returns: ReturnsArg,
}

/// What a decode run produced.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct DecodeSummary {
    /// PCD files written, in order.
    pub files: Vec<PathBuf>,
    /// How many of them cover a whole turn.
    pub full_turns: usize,
    /// Points written, all files.
    pub points: usize,
    /// Packet counters.
    pub stats: pvtrack_std::lidar::SkipStats,
}

/// Run `pvtrack decode`: write the scans, print a summary.
pub fn run(args: &DecodeArgs) -> Result<(), Box<dyn std::error::Error>> {
    let summary = decode_to_dir(args)?;
    println!(
        "{} scans ({} full turns), {} points -> {}",
        summary.files.len(),
        summary.full_turns,
        summary.points,
        args.out_dir.display()
    );
    println!("{}", summary.stats);
    Ok(())
}

/// Decode `args.pcap` into `args.out_dir/scan_NNNNNN.pcd`.
pub fn decode_to_dir(args: &DecodeArgs) -> Result<DecodeSummary, Box<dyn std::error::Error>> {
    if !(args.cut_azimuth.is_finite() && (0.0..360.0).contains(&args.cut_azimuth)) {
        return Err(format!("--cut-azimuth {} must be in [0, 360)", args.cut_azimuth).into());
    }
    if !(args.min_range >= 0.0 && args.max_range > args.min_range) {
        return Err(format!(
            "need 0 <= --min-range < --max-range, got {} and {}",
            args.min_range, args.max_range
        )
        .into());
    }
    let decoder = Decoder::new(args.lidar.model(), args.calib.as_deref())?;
    let config = ScanConfig {
        cut_cdeg: (args.cut_azimuth * 100.0).round() as u16 % pvtrack_std::lidar::FULL_TURN_CDEG,
        min_range_m: args.min_range,
        max_range_m: args.max_range,
        returns: args.returns.into(),
        azimuth_window: None,
    };
    let port = args.port.unwrap_or(args.lidar.model().default_port());
    std::fs::create_dir_all(&args.out_dir)
        .map_err(|e| format!("{}: {e}", args.out_dir.display()))?;
    let mut source = LidarSource::from_pcap(&args.pcap, Some(port), decoder, config)?;
    let mut summary = DecodeSummary {
        files: Vec::new(),
        full_turns: 0,
        points: 0,
        stats: Default::default(),
    };
    for scan in source.by_ref() {
        let scan = scan?;
        let path = args
            .out_dir
            .join(format!("scan_{:06}.pcd", summary.files.len()));
        write_scan_pcd(&path, &scan)?;
        summary.full_turns += scan.is_full_turn() as usize;
        summary.points += scan.points.len();
        summary.files.push(path);
    }
    summary.stats = *source.stats();
    Ok(summary)
}

/// The fields of a scan PCD: x y z intensity ring time (seconds since the
/// scan's stamp), then return_type (nebula's codes) and azimuth (degrees).
pub fn scan_pcd_fields() -> [PcdField; 8] {
    [
        PcdField::new("x", PcdType::Float, 4),
        PcdField::new("y", PcdType::Float, 4),
        PcdField::new("z", PcdType::Float, 4),
        PcdField::new("intensity", PcdType::Float, 4),
        PcdField::new("ring", PcdType::Unsigned, 2),
        PcdField::new("time", PcdType::Float, 4),
        PcdField::new("return_type", PcdType::Unsigned, 1),
        PcdField::new("azimuth", PcdType::Float, 4),
    ]
}

/// Write one scan as a binary PCD with [`scan_pcd_fields`].
pub fn write_scan_pcd(path: &Path, scan: &Scan) -> Result<(), Box<dyn std::error::Error>> {
    let file = File::create(path).map_err(|e| format!("{}: {e}", path.display()))?;
    write_binary(
        BufWriter::new(file),
        &scan_pcd_fields(),
        scan.points.len(),
        |i, b| {
            let p = &scan.points[i];
            for v in [p.x, p.y, p.z, p.intensity as f32] {
                b.extend_from_slice(&v.to_le_bytes());
            }
            b.extend_from_slice(&p.ring.to_le_bytes());
            b.extend_from_slice(&(p.time_ns as f32 * 1e-9).to_le_bytes());
            b.push(p.return_type.nebula_code());
            b.extend_from_slice(&(p.azimuth_cdeg as f32 / 100.0).to_le_bytes());
        },
    )
    .map_err(|e| format!("{}: {e}", path.display()))?;
    Ok(())
}
