//! `pvtrack kitti-info`: tracklets and frames per category of a tracking folder.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::str::FromStr;

use super::layout::{KittiDir, TrackingDir};
use super::tracklets::{count_by_category, read_tracklets, TrackletCount};

/// Scene numbers written as `0-16`, `17`, or a comma list of both (`0-3,5,7-9`).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SceneList(pub Vec<u32>);

impl FromStr for SceneList {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        let number = |t: &str| {
            t.trim()
                .parse::<u32>()
                .map_err(|_| format!("scene list {s:?}: {t:?} is not a scene number"))
        };
        let mut scenes = Vec::new();
        for part in s.split(',') {
            match part.split_once('-') {
                Some((first, last)) => {
                    let (first, last) = (number(first)?, number(last)?);
                    if first > last {
                        return Err(format!("scene list {s:?}: range {part:?} runs backwards"));
                    }
                    scenes.extend(first..=last);
                }
                None => scenes.push(number(part)?),
            }
        }
        Ok(Self(scenes))
    }
}

/// Arguments of `pvtrack kitti-info`.
#[derive(Clone, Debug, clap::Args)]
pub struct KittiInfoArgs {
    /// A KITTI tracking folder (needs only `label_02/`), e.g. `…/kitti/tracking/training`.
    pub dir: PathBuf,
    /// Scenes to count, e.g. `0-16` or `17,18`; default: every scene with a label file.
    #[arg(long)]
    pub scenes: Option<SceneList>,
    /// Print JSON: `{"Pedestrian": {"tracklets": 96, "frames": 4600}, …}`.
    #[arg(long)]
    pub json: bool,
}

/// Per category, the tracklets and frames of `scenes` (all scenes when `None`),
/// reading label files only.
pub fn kitti_info(
    dir: &TrackingDir,
    scenes: Option<&[u32]>,
) -> Result<BTreeMap<String, TrackletCount>, super::KittiError> {
    let all;
    let scenes = match scenes {
        Some(s) => s,
        None => {
            all = dir.scenes()?;
            &all
        }
    };
    Ok(count_by_category(&read_tracklets(dir, scenes)?))
}

/// Runs `pvtrack kitti-info`, printing to stdout.
pub fn run_kitti_info(args: &KittiInfoArgs) -> Result<(), Box<dyn std::error::Error>> {
    let dir = match KittiDir::open(&args.dir)? {
        KittiDir::Tracking(dir) => dir,
        KittiDir::Object(_) => {
            return Err(format!(
                "{}: an object-detection folder has no tracklets; kitti-info needs a tracking folder (label_02/)",
                args.dir.display()
            )
            .into())
        }
    };
    let counts = kitti_info(&dir, args.scenes.as_ref().map(|s| s.0.as_slice()))?;
    if args.json {
        println!("{}", serde_json::to_string(&counts)?);
        return Ok(());
    }
    println!("{:<16} {:>9} {:>7}", "category", "tracklets", "frames");
    for (category, count) in &counts {
        println!("{category:<16} {:>9} {:>7}", count.tracklets, count.frames);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scene_lists_parse() {
        assert_eq!("0-3".parse(), Ok(SceneList(vec![0, 1, 2, 3])));
        assert_eq!("17,18".parse(), Ok(SceneList(vec![17, 18])));
        assert_eq!("0-1,5, 7-8".parse(), Ok(SceneList(vec![0, 1, 5, 7, 8])));
        assert!("3-1".parse::<SceneList>().is_err());
        assert!("a".parse::<SceneList>().is_err());
        assert!("".parse::<SceneList>().is_err());
    }
}
