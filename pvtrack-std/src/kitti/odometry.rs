//! The robot's odometry beside a KITTI tracking folder: `odometry/SSSS.txt`,
//! one line per LiDAR frame, as `pvtrack sim robot` writes it (its header
//! documents the columns: frame time_s dropped vx vy yaw_rate roll pitch,
//! then the world pose, which the tracker is not given).

use std::collections::BTreeMap;
use std::path::Path;

use pvtrack_tracker::Odometry;

use super::KittiError;

/// The columns the tracker uses, as the file's header names them.
const COLUMNS: [&str; 8] = [
    "frame",
    "time_s",
    "dropped",
    "vx_mps",
    "vy_mps",
    "yaw_rate_rps",
    "roll_rad",
    "pitch_rad",
];

/// Per frame index, the odometry the robot reported at that scan.
pub type OdometryLog = BTreeMap<u32, Odometry>;

/// Reads `path`; a missing file is an empty log (KITTI itself has no odometry here).
pub fn read_odometry(path: &Path) -> Result<OdometryLog, KittiError> {
    let text = match std::fs::read_to_string(path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(OdometryLog::new()),
        Err(e) => return Err(KittiError::io(path, e)),
    };
    parse_odometry(&text, path)
}

/// Parses an odometry log's text; `path` names it in errors.
pub fn parse_odometry(text: &str, path: &Path) -> Result<OdometryLog, KittiError> {
    let mut log = OdometryLog::new();
    for (i, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let f: Vec<&str> = line.split_whitespace().collect();
        if f.len() < COLUMNS.len() {
            return Err(KittiError::FieldCount {
                path: path.to_path_buf(),
                line: i + 1,
                expected: "8 or more",
                found: f.len(),
            });
        }
        let bad = |k: usize| KittiError::BadNumber {
            path: path.to_path_buf(),
            line: i + 1,
            field: COLUMNS[k],
            text: f[k].to_string(),
        };
        let frame: u32 = f[0].parse().map_err(|_| bad(0))?;
        let num = |k: usize| {
            f[k].parse::<f32>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| bad(k))
        };
        log.insert(
            frame,
            Odometry {
                vx: num(3)?,
                vy: num(4)?,
                yaw_rate: num(5)?,
                roll: num(6)?,
                pitch: num(7)?,
            },
        );
    }
    Ok(log)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_the_simulators_layout_and_names_bad_lines() {
        let text = "# header\n0 0.0000 0 1.2000 0.0000 0.1000 0.02000 -0.03000 0 0 0.6 0\n1 0.1 1 1.1 0.05 0.0 0.01 0.0 0 0 0 0\n";
        let log = parse_odometry(text, Path::new("o.txt")).unwrap();
        assert_eq!(log.len(), 2);
        assert_eq!(log[&0].vx, 1.2);
        assert_eq!(log[&0].pitch, -0.03);
        assert_eq!(log[&1].vy, 0.05);
        let err = parse_odometry("0 0 0 1 x 0 0 0\n", Path::new("o.txt"))
            .unwrap_err()
            .to_string();
        assert!(err.contains("o.txt:1") && err.contains("vy_mps"), "{err}");
        assert!(parse_odometry("0 0 0\n", Path::new("o.txt")).is_err());
        assert!(read_odometry(Path::new("/nonexistent/odometry/0000.txt"))
            .unwrap()
            .is_empty());
    }
}
