//! Tracklets as Open3DSOT builds them: within one scene, the frames of one
//! track id and one category, in frame order.

use std::collections::BTreeMap;

use super::error::KittiError;
use super::label::{Category, TrackLabel};
use super::layout::TrackingDir;

/// One object followed through one scene.
#[derive(Clone, Debug, PartialEq)]
pub struct Tracklet {
    /// Scene number.
    pub scene: u32,
    /// Track id within the scene.
    pub track_id: i32,
    /// Object class.
    pub category: Category,
    /// The object's labels, sorted by frame.
    pub frames: Vec<TrackLabel>,
}

/// The tracklets of one scene's labels, in the order their track ids first
/// appear (Open3DSOT's `df.track_id.unique()` order). A track id labelled
/// with two categories gives one tracklet per category, as Open3DSOT's
/// filter-by-category-then-group does.
pub fn scene_tracklets(scene: u32, labels: &[TrackLabel]) -> Vec<Tracklet> {
    let mut out: Vec<Tracklet> = Vec::new();
    let mut index: BTreeMap<(i32, &Category), usize> = BTreeMap::new();
    for t in labels {
        let slot = *index
            .entry((t.track_id, &t.label.category))
            .or_insert_with(|| {
                out.push(Tracklet {
                    scene,
                    track_id: t.track_id,
                    category: t.label.category.clone(),
                    frames: Vec::new(),
                });
                out.len() - 1
            });
        out[slot].frames.push(t.clone());
    }
    for tracklet in &mut out {
        // KITTI files are already in frame order; a stable sort keeps it so.
        tracklet.frames.sort_by_key(|t| t.frame);
    }
    out
}

/// The tracklets of `scenes` (in the order given), read from their label files.
pub fn read_tracklets(dir: &TrackingDir, scenes: &[u32]) -> Result<Vec<Tracklet>, KittiError> {
    let mut out = Vec::new();
    for &scene in scenes {
        out.extend(scene_tracklets(scene, &dir.labels(scene)?));
    }
    Ok(out)
}

/// How many tracklets and labelled frames one category has.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct TrackletCount {
    /// Number of tracklets.
    pub tracklets: usize,
    /// Labelled frames, summed over the tracklets.
    pub frames: usize,
}

/// Per category, the number of tracklets and frames, sorted by category name.
pub fn count_by_category(tracklets: &[Tracklet]) -> BTreeMap<String, TrackletCount> {
    let mut out: BTreeMap<String, TrackletCount> = BTreeMap::new();
    for t in tracklets {
        let count = out.entry(t.category.name().to_string()).or_default();
        count.tracklets += 1;
        count.frames += t.frames.len();
    }
    out
}
