//! Frames from files: a plain image folder or a KITTI scene folder.

use std::fs;
use std::path::{Path, PathBuf};

use super::{CameraError, CameraFrame, CameraSource};

/// Name of the times file in a folder.
pub const TIMESTAMPS_FILE: &str = "timestamps.txt";

/// Frames stored as image files, each with its capture time.
#[derive(Clone, Debug)]
pub struct ImageFolder {
    frames: Vec<(f64, PathBuf)>,
    next: usize,
}

impl ImageFolder {
    /// A folder whose `timestamps.txt` lists `<file> <time>` per line.
    pub fn open(dir: &Path) -> Result<Self, CameraError> {
        let list = dir.join(TIMESTAMPS_FILE);
        let mut frames = Vec::new();
        for (line, text) in read_lines(&list)? {
            let bad = |reason: String| CameraError::Timestamps {
                path: list.clone(),
                line,
                reason,
            };
            let (name, time) = text
                .split_once(char::is_whitespace)
                .ok_or_else(|| bad("expected `<file> <time>`".into()))?;
            let time = parse_time(time.trim()).map_err(bad)?;
            frames.push((time, dir.join(name)));
        }
        Self::checked(frames, &list)
    }

    /// Scene `scene` of a KITTI tracking folder: `image_02/SSSS/NNNNNN.png`,
    /// times in `image_02/SSSS/timestamps.txt`, one per frame in order.
    pub fn kitti(root: &Path, scene: u32) -> Result<Self, CameraError> {
        let dir = root.join("image_02").join(format!("{scene:04}"));
        let list = dir.join(TIMESTAMPS_FILE);
        let mut frames = Vec::new();
        for (line, text) in read_lines(&list)? {
            let time = parse_time(&text).map_err(|reason| CameraError::Timestamps {
                path: list.clone(),
                line,
                reason,
            })?;
            frames.push((time, dir.join(format!("{:06}.png", frames.len()))));
        }
        Self::checked(frames, &list)
    }

    /// A KITTI scene with no times file (the real KITTI tracking release
    /// has none): frame k is taken at `k / rate_hz` seconds.
    pub fn kitti_at_rate(root: &Path, scene: u32, rate_hz: f64) -> Result<Self, CameraError> {
        let dir = root.join("image_02").join(format!("{scene:04}"));
        let mut names: Vec<PathBuf> = fs::read_dir(&dir)
            .map_err(|source| CameraError::Io {
                path: dir.clone(),
                source,
            })?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|x| x == "png"))
            .collect();
        names.sort();
        if !(rate_hz.is_finite() && rate_hz > 0.0) {
            return Err(CameraError::Device {
                path: dir,
                reason: format!("frame rate {rate_hz} Hz is not positive"),
            });
        }
        let frames = names
            .into_iter()
            .enumerate()
            .map(|(k, p)| (k as f64 / rate_hz, p))
            .collect();
        Ok(Self { frames, next: 0 })
    }

    fn checked(frames: Vec<(f64, PathBuf)>, list: &Path) -> Result<Self, CameraError> {
        for (i, (time, path)) in frames.iter().enumerate() {
            if !path.is_file() {
                return Err(CameraError::MissingImage(path.clone()));
            }
            if i > 0 && *time < frames[i - 1].0 {
                return Err(CameraError::Timestamps {
                    path: list.to_path_buf(),
                    line: i + 1,
                    reason: format!("time {time} is earlier than the frame before"),
                });
            }
        }
        Ok(Self { frames, next: 0 })
    }

    /// Number of frames.
    pub fn len(&self) -> usize {
        self.frames.len()
    }

    /// True when the folder lists no frame.
    pub fn is_empty(&self) -> bool {
        self.frames.is_empty()
    }

    /// Capture times of all frames, seconds (for [`crate::sync::pair_nearest`]).
    pub fn times(&self) -> Vec<f64> {
        self.frames.iter().map(|(t, _)| *t).collect()
    }

    /// Loads frame `index` (out of range: `None`).
    pub fn frame(&self, index: usize) -> Option<Result<CameraFrame, CameraError>> {
        let (time_s, path) = self.frames.get(index)?;
        Some(
            image::open(path)
                .map(|img| CameraFrame {
                    index,
                    time_s: *time_s,
                    image: img.to_rgb8(),
                })
                .map_err(|source| CameraError::Image {
                    path: path.clone(),
                    source,
                }),
        )
    }
}

impl CameraSource for ImageFolder {
    fn next_frame(&mut self) -> Option<Result<CameraFrame, CameraError>> {
        let frame = self.frame(self.next)?;
        self.next += 1;
        Some(frame)
    }
}

/// The non-blank, non-comment lines of `path`, trimmed, with line numbers.
fn read_lines(path: &Path) -> Result<Vec<(usize, String)>, CameraError> {
    let text = fs::read_to_string(path).map_err(|source| CameraError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    Ok(text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim()))
        .filter(|(_, l)| !l.is_empty() && !l.starts_with('#'))
        .map(|(i, l)| (i, l.to_string()))
        .collect())
}

/// Parses a time: decimal seconds, or a KITTI-raw UTC date-time
/// `YYYY-MM-DD HH:MM:SS[.fraction]` as seconds since 1970-01-01.
pub fn parse_time(text: &str) -> Result<f64, String> {
    let text = text.trim();
    if let Ok(s) = text.parse::<f64>() {
        return if s.is_finite() {
            Ok(s)
        } else {
            Err(format!("time {text:?} is not finite"))
        };
    }
    let bad = || format!("{text:?} is neither seconds nor YYYY-MM-DD HH:MM:SS.fff");
    let (date, clock) = text.split_once(' ').ok_or_else(bad)?;
    let num = |s: &str| s.parse::<i64>().map_err(|_| bad());
    let mut d = date.splitn(3, '-');
    let (y, mo, da) = (
        num(d.next().ok_or_else(bad)?)?,
        num(d.next().ok_or_else(bad)?)?,
        num(d.next().ok_or_else(bad)?)?,
    );
    let mut c = clock.trim().splitn(3, ':');
    let (h, mi) = (
        num(c.next().ok_or_else(bad)?)?,
        num(c.next().ok_or_else(bad)?)?,
    );
    let sec: f64 = c.next().ok_or_else(bad)?.parse().map_err(|_| bad())?;
    // Four-digit years, as KITTI raw writes them: a longer one would overflow the seconds.
    let valid = (0..=9999).contains(&y)
        && (1..=12).contains(&mo)
        && (1..=31).contains(&da)
        && (0..24).contains(&h)
        && (0..60).contains(&mi)
        && (0.0..61.0).contains(&sec);
    if !valid {
        return Err(bad());
    }
    Ok((days_from_civil(y, mo, da) * 86_400 + h * 3600 + mi * 60) as f64 + sec)
}

/// Days since 1970-01-01 of a proleptic Gregorian date (H. Hinnant's
/// `days_from_civil`).
fn days_from_civil(y: i64, m: i64, d: i64) -> i64 {
    let y = if m <= 2 { y - 1 } else { y };
    let era = y.div_euclid(400);
    let yoe = y - era * 400;
    let mp = (m + 9) % 12;
    let doy = (153 * mp + 2) / 5 + d - 1;
    let doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
    era * 146_097 + doe - 719_468
}
