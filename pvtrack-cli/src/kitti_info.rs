//! `pvtrack kitti-info`: tracklets and frames per category of a tracking folder.

use std::path::PathBuf;

use pvtrack_std::kitti::{kitti_info, KittiDir, SceneList};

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
