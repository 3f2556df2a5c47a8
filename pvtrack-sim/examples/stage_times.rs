//! CPU time per stage of one simulated KITTI frame (synthetic street scene),
//! read from /proc so that other processes on the machine do not distort it.
use nalgebra::{Matrix3, Matrix3x4};
use pvtrack_geometry::{Box3, Calib};
use pvtrack_sim::{camera, lidar, Exposure, KittiResim, LabelledObject, ObjectClass, SceneInput};

fn cpu_seconds() -> f64 {
    let stat = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    let fields: Vec<&str> = stat
        .rsplit(')')
        .next()
        .unwrap_or("")
        .split_whitespace()
        .collect();
    let ticks = |i: usize| {
        fields
            .get(i)
            .and_then(|f| f.parse::<f64>().ok())
            .unwrap_or(0.0)
    };
    (ticks(11) + ticks(12)) / 100.0
}

fn main() {
    let calib = Calib {
        p2: Matrix3x4::new(
            707.05, 0.0, 604.08, 45.76, 0.0, 707.05, 180.5, -0.345, 0.0, 0.0, 1.0, 0.005,
        ),
        r0_rect: Matrix3::identity(),
        tr_velo_to_cam: Matrix3x4::new(
            0.0, -1.0, 0.0, 0.0, 0.0, 0.0, -1.0, -0.08, 1.0, 0.0, 0.0, -0.27,
        ),
    };
    let frames = (0..40)
        .map(|k| {
            let ego = k as f32;
            (0..12)
                .map(|i| LabelledObject {
                    track_id: i,
                    class: if i % 3 == 0 {
                        ObjectClass::Car
                    } else {
                        ObjectClass::Pedestrian
                    },
                    bbox: if i % 3 == 0 {
                        Box3::new(
                            [10.0 + 6.0 * i as f32 - ego, -4.0, -0.98],
                            1.7,
                            4.2,
                            1.5,
                            0.0,
                        )
                    } else {
                        Box3::new(
                            [
                                8.0 + 3.0 * i as f32 - ego,
                                3.0 + 0.1 * k as f32 * (i % 2) as f32,
                                -0.85,
                            ],
                            0.6,
                            0.9,
                            1.76,
                            1.5,
                        )
                    },
                })
                .collect()
        })
        .collect();
    let sim = KittiResim::new(SceneInput { calib, frames }, 3).unwrap();
    let n = 10;
    let (mut t_scene, mut t_lidar, mut t_cam, mut t_png) = (0.0, 0.0, 0.0, 0.0);
    let model = lidar::LidarModel::hdl64e();
    for k in 20..20 + n {
        let t0 = cpu_seconds();
        let scene = sim.frame_scene(k);
        let t1 = cpu_seconds();
        let scan = lidar::scan(&model, &scene, &lidar::Mount::default(), &[k as u64]);
        let t2 = cpu_seconds();
        let img = camera::render(sim.camera(), &scene, &Exposure::DAY, &[k as u64]);
        let t3 = cpu_seconds();
        let mut png = Vec::new();
        img.write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)
            .unwrap();
        let t4 = cpu_seconds();
        t_scene += t1 - t0;
        t_lidar += t2 - t1;
        t_cam += t3 - t2;
        t_png += t4 - t3;
        if k == 20 {
            println!(
                "groups {} primitives {} points {} png {} KiB",
                scene.groups.len(),
                scene.primitives.len(),
                scan.points.len(),
                png.len() / 1024
            );
        }
    }
    let per = |t: f64| t / n as f64 * 1000.0;
    println!(
        "CPU ms per frame: scene {:.0}, lidar {:.0}, camera {:.0}, png {:.0}",
        per(t_scene),
        per(t_lidar),
        per(t_cam),
        per(t_png)
    );
}
