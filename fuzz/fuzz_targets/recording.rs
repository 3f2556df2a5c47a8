//! Arbitrary bytes into the firmware recording's two readers, the scan recording and the
//! camera file: neither may panic, every frame they hand out must be readable, and every
//! image must have the size the header promises.
#![no_main]

use libfuzzer_sys::fuzz_target;
use pvtrack_geometry::Point;
use pvtrack_tracker::recording::camera::CameraFrames;
use pvtrack_tracker::recording::Recording;

fuzz_target!(|data: &[u8]| {
    if let Ok(recording) = Recording::parse(data) {
        let _ = recording.header().init_box();
        let mut points = [Point::new(0.0, 0.0, 0.0, 0.0); 64];
        for frame in recording {
            let Ok(frame) = frame else { break };
            let n = frame.points_into(&mut points);
            assert!(n <= points.len() && n <= frame.point_count());
            let _ = frame.odometry();
        }
    }
    if let Ok(camera) = CameraFrames::parse(data) {
        let side = camera.width as usize * camera.height as usize * 3;
        let mut i = 0;
        while let Some(image) = camera.image(i) {
            assert_eq!(image.bytes().len(), side);
            i += 1;
        }
    }
});
