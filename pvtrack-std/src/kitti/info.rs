//! Tracklets and frames per category of a tracking folder, and the scene lists that select them.

use std::collections::BTreeMap;
use std::str::FromStr;

use super::layout::TrackingDir;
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
