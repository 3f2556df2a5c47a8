//! Prints how the simulated KITTI pedestrian of object frame 000000 is sensed
//! (point count in its box, height quantiles), for tuning against the real scan.
use pvtrack_geometry::{Box3, Vec3};
use pvtrack_sim::{actors, lidar, Appearance, FrameScene, Gait, Ground, Material, Owner, Pose2};

fn main() {
    let b = Box3::new(
        [8.754, -1.802, -0.601],
        0.48,
        1.20,
        1.89,
        -0.01 - core::f32::consts::FRAC_PI_2,
    );
    let ground = Ground {
        z0: -1.546,
        gx: 0.0,
        gy: 0.0,
        sensor_to_world: Pose2::default(),
        roughness: 0.02,
        seed: 1,
        material: Material::rgb(80, 80, 80, 0.25),
    };
    for phase in [0.0f32, 0.8, 1.6, 2.4, 3.2] {
        let mut scene = FrameScene::new(ground, Vec3::z());
        let swing = Gait::max_swing_for(&b).min(Gait::swing_for_speed(1.3));
        scene.push_group(
            Owner::Track(0),
            &actors::walking_person(&b, Gait { phase, swing }, &Appearance::for_track(1, 0)),
        );
        let s = lidar::scan(
            &lidar::LidarModel::hdl64e(),
            &scene,
            &lidar::Mount::default(),
            &[1],
        );
        let inside: Vec<_> = s
            .points
            .iter()
            .filter(|p| b.contains(p, 1.0, 0.0))
            .collect();
        let mut z: Vec<f32> = inside
            .iter()
            .map(|p| p.z - (b.center[2] - b.h / 2.0))
            .collect();
        z.sort_by(f32::total_cmp);
        let q = |f: f32| z[((z.len() - 1) as f32 * f) as usize];
        let target = s.owners.iter().filter(|o| **o == Owner::Track(0)).count();
        let mut bins = [0usize; 19];
        for v in &z {
            bins[((v / 0.1) as usize).min(18)] += 1;
        }
        println!("{bins:?}");
        println!("phase {phase}: target {target}, in box {} z q {:.2} {:.2} {:.2} {:.2} {:.2} {:.2} {:.2}", inside.len(), q(0.0), q(0.1), q(0.25), q(0.5), q(0.75), q(0.9), q(1.0));
    }
}
