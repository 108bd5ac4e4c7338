//! Debug dump of rendered views (ignored by default):
//! `cargo test --release --test render_dump -- --ignored` writes
//! `target/render_dump/*.png`.

use std::path::PathBuf;

use gazestab::render::camera::{left_camera_position_zero_pose, optical_pose};
use gazestab::render::png::{save_flow_magnitude_png, save_gray_png};
use gazestab::render::{ground_truth_flow, PinholeCamera, Renderer, Scene, SceneState};
use nalgebra::UnitQuaternion;

#[test]
#[ignore = "writes PNG files for visual inspection"]
fn dump_views() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("target/render_dump");
    std::fs::create_dir_all(&dir).unwrap();
    let scene = Scene::kitchen();
    let cam = PinholeCamera::wide_default();
    let mut r = Renderer::new();
    let mut img = vec![0u8; cam.pixel_count()];
    for (name, yaw, pitch, az) in [
        ("view", 0.0, 0.0, 0.0),
        ("view_yaw_left", 0.48, 0.0, 0.0),
        ("view_yaw_right", -0.48, 0.0, 0.0),
        ("view_down", 0.0, 0.35, 0.0),
        ("view_target_moved", 0.0, 0.0, 0.1),
    ] {
        let pose = optical_pose(
            left_camera_position_zero_pose(),
            UnitQuaternion::from_euler_angles(0.0, pitch, yaw),
        );
        let state = SceneState {
            tv_azimuth_rad: az,
            ..Default::default()
        };
        let stats = r.render(&scene, &state, &cam, &pose, &mut img).unwrap();
        println!("{name}: {stats:?}");
        save_gray_png(
            &dir.join(format!("{name}.png")),
            cam.width,
            cam.height,
            &img,
        )
        .unwrap();
    }
    let p0 = optical_pose(left_camera_position_zero_pose(), UnitQuaternion::identity());
    let p1 = optical_pose(
        left_camera_position_zero_pose(),
        UnitQuaternion::from_euler_angles(0.0, 0.0, 0.01),
    );
    let mut flow = vec![0f32; 2 * cam.pixel_count()];
    let mut valid = vec![0u8; cam.pixel_count()];
    let s = SceneState::default();
    let st = ground_truth_flow(&scene, &s, &p0, &s, &p1, &cam, &mut flow, &mut valid).unwrap();
    println!("gt valid {}", st.valid);
    save_flow_magnitude_png(
        &dir.join("gt_yaw.png"),
        cam.width,
        cam.height,
        &flow,
        &valid,
        40.0,
    )
    .unwrap();
}

#[test]
#[ignore = "timing, for development"]
fn time_frames() {
    let scene = Scene::kitchen();
    let cam = PinholeCamera::wide_default();
    let mut r = Renderer::new();
    let mut img = vec![0u8; cam.pixel_count()];
    let pose = optical_pose(left_camera_position_zero_pose(), UnitQuaternion::identity());
    let s = SceneState::default();
    r.render(&scene, &s, &cam, &pose, &mut img).unwrap();
    let cpu = || {
        let st = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
        let f: Vec<&str> = st
            .rsplit(')')
            .next()
            .unwrap_or("")
            .split_whitespace()
            .collect();
        let t = |i: usize| f.get(i).and_then(|x| x.parse::<f64>().ok()).unwrap_or(0.0);
        (t(11) + t(12)) * 10.0 // utime + stime, ms (100 Hz ticks)
    };
    for _ in 0..3 {
        let t = std::time::Instant::now();
        let c0 = cpu();
        for _ in 0..50 {
            r.render(&scene, &s, &cam, &pose, &mut img).unwrap();
        }
        println!(
            "ms/frame wall {:.2} cpu {:.2}",
            t.elapsed().as_secs_f64() * 1000.0 / 50.0,
            (cpu() - c0) / 50.0
        );
    }
}

#[test]
#[ignore = "for instruction-count profiling (valgrind)"]
fn render_few() {
    let scene = Scene::kitchen();
    let cam = PinholeCamera::wide_default();
    let mut r = Renderer::new();
    let mut img = vec![0u8; cam.pixel_count()];
    let pose = optical_pose(left_camera_position_zero_pose(), UnitQuaternion::identity());
    for _ in 0..2 {
        r.render(&scene, &SceneState::default(), &cam, &pose, &mut img)
            .unwrap();
    }
}

/// Writes raw frames and ground truth for an external Farnebäck check:
/// `target/render_dump/pair_<name>_{0,1}.u8`, `gt_<name>.f32`, `mask_<name>.u8`.
#[test]
#[ignore = "writes raw files for an external optical-flow check"]
fn dump_flow_pairs() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("target/render_dump");
    std::fs::create_dir_all(&dir).unwrap();
    let scene = Scene::kitchen();
    let cam = PinholeCamera::wide_default();
    let mut r = Renderer::new();
    let n = cam.pixel_count();
    let mut img = vec![0u8; n];
    let mut flow = vec![0f32; 2 * n];
    let mut valid = vec![0u8; n];
    let pos = left_camera_position_zero_pose();
    let cases: [(&str, f64, f64, f64, f64, f64); 4] = [
        ("yaw_small", 0.1, 0.105, 0.0, 0.0, 0.0),
        ("yaw_big", -0.2, -0.2126, 0.0, 0.0, 0.0),
        ("pitch", 0.0, 0.004, 0.02, 0.028, 0.0),
        ("target", 0.0, 0.0, 0.0, 0.0, 0.01),
    ];
    for (name, y0, y1, p0, p1, az) in cases {
        let pose0 = optical_pose(pos, UnitQuaternion::from_euler_angles(0.0, p0, y0));
        let pose1 = optical_pose(pos, UnitQuaternion::from_euler_angles(0.0, p1, y1));
        let s0 = SceneState::default();
        let s1 = SceneState {
            tv_azimuth_rad: az,
            ..Default::default()
        };
        r.render(&scene, &s0, &cam, &pose0, &mut img).unwrap();
        std::fs::write(dir.join(format!("pair_{name}_0.u8")), &img).unwrap();
        r.render(&scene, &s1, &cam, &pose1, &mut img).unwrap();
        std::fs::write(dir.join(format!("pair_{name}_1.u8")), &img).unwrap();
        ground_truth_flow(
            &scene, &s0, &pose0, &s1, &pose1, &cam, &mut flow, &mut valid,
        )
        .unwrap();
        let bytes: Vec<u8> = flow.iter().flat_map(|f| f.to_le_bytes()).collect();
        std::fs::write(dir.join(format!("gt_{name}.f32")), bytes).unwrap();
        std::fs::write(dir.join(format!("mask_{name}.u8")), &valid).unwrap();
    }
}
