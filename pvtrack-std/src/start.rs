//! How `pvtrack replay` and `pvtrack live` start: on a typed box (`--init x,y,z,w,l,h,yaw`),
//! or on the person ahead (`--init ahead[:RANGE_M[:BEARING_DEG]]`), looked for scan after scan
//! by [`pvtrack_tracker::latch`] until found or given up.

use std::str::FromStr;

use pvtrack_geometry::{Box3, Point};
use pvtrack_tracker::config::LATCH_SEEK_SCANS;
use pvtrack_tracker::latch::{Aim, Latch, Seek, Seeking};

/// What `--init` names: the person's box, or where to look for them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Init {
    /// The box, `x,y,z,w,l,h,yaw` (LiDAR frame, metres, radians).
    Box(Box3),
    /// The person nearest this bearing within this range: `ahead` (5 m, 0°), `ahead:RANGE_M`
    /// or `ahead:RANGE_M:BEARING_DEG` (degrees, left positive).
    Ahead(Aim),
}

impl FromStr for Init {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        match s.trim().strip_prefix("ahead") {
            Some(rest) => parse_ahead(s, rest).map(Self::Ahead),
            None => parse_box(s).map(Self::Box),
        }
    }
}

/// `ahead`'s tail: empty, `:RANGE_M` or `:RANGE_M:BEARING_DEG`.
fn parse_ahead(s: &str, rest: &str) -> Result<Aim, String> {
    let number = |t: &str| {
        t.trim()
            .parse::<f32>()
            .map_err(|_| format!("--init {s:?}: {t:?} is not a number"))
    };
    let (range, bearing_deg) = match rest.strip_prefix(':') {
        None if rest.is_empty() => (Aim::AHEAD.range_m(), 0.0),
        None => {
            return Err(format!(
                "--init {s:?}: expected ahead[:RANGE_M[:BEARING_DEG]]"
            ))
        }
        Some(tail) => match tail.split_once(':') {
            None => (number(tail)?, 0.0),
            Some((r, b)) => (number(r)?, number(b)?),
        },
    };
    Aim::new(range, bearing_deg.to_radians()).map_err(|e| {
        format!("--init {s:?}: {e} (range above 0.5 m and at most 60 m, bearing finite)")
    })
}

/// `x,y,z,w,l,h,yaw`.
fn parse_box(s: &str) -> Result<Box3, String> {
    let v: Vec<f32> = s
        .split(',')
        .map(|t| {
            t.trim()
                .parse::<f32>()
                .map_err(|_| format!("--init {s:?}: {t:?} is not a number"))
        })
        .collect::<Result<_, _>>()?;
    let [x, y, z, w, l, h, yaw] = v[..] else {
        return Err(format!(
            "--init {s:?}: expected 7 numbers x,y,z,w,l,h,yaw or ahead[:RANGE_M[:BEARING_DEG]], found {}",
            v.len()
        ));
    };
    let b = Box3::new([x, y, z], w, l, h, yaw);
    b.validate().map_err(|e| format!("--init {s:?}: {e}"))?;
    Ok(b)
}

/// The start box, scan by scan: the typed box at once, or the person ahead once found.
pub enum Starter {
    /// `--init x,y,z,w,l,h,yaw`.
    Given(Box3),
    /// `--init ahead…`: looking.
    Ahead(Seek, Box<Latch>),
}

impl Starter {
    /// Starts per `init`; `ahead` looks for at most [`LATCH_SEEK_SCANS`] scans.
    pub fn new(init: &Init) -> Self {
        match *init {
            Init::Box(b) => Self::Given(b),
            Init::Ahead(aim) => {
                Self::Ahead(Seek::new(aim, LATCH_SEEK_SCANS), Box::new(Latch::new()))
            }
        }
    }

    /// The box to start on in `scan`, or why there is none yet ([`Seeking::GaveUp`] ends it).
    pub fn box_in(&mut self, scan: &[Point]) -> Result<Box3, Seeking> {
        match self {
            Self::Given(b) => Ok(*b),
            Self::Ahead(seek, latch) => seek.look(latch, scan),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn init_reads_a_box_or_ahead_with_its_range_and_bearing() {
        let b: Init = "4,0,-0.5,0.5,0.6,1.7,0".parse().unwrap();
        assert_eq!(
            b,
            Init::Box(Box3::new([4.0, 0.0, -0.5], 0.5, 0.6, 1.7, 0.0))
        );
        assert_eq!("ahead".parse::<Init>(), Ok(Init::Ahead(Aim::AHEAD)));
        assert_eq!(
            "ahead:8".parse::<Init>(),
            Ok(Init::Ahead(Aim::new(8.0, 0.0).unwrap()))
        );
        assert_eq!(
            "ahead:3.5:-20".parse::<Init>(),
            Ok(Init::Ahead(Aim::new(3.5, (-20f32).to_radians()).unwrap()))
        );
        for bad in [
            "ahead:",
            "ahead:x",
            "ahead:0.1",
            "ahead:5:left",
            "aheadx",
            "ahead:5:1:2",
            "4,0,1",
        ] {
            assert!(bad.parse::<Init>().is_err(), "{bad}");
        }
    }
}
