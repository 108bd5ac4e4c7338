//! Rendered views and timings for inspection and profiling (formerly the ignored tests of
//! `tests/render_dump.rs`):
//!
//! `cargo run --release --example render_dump -- WHAT [DIR]`, with `WHAT` one of
//!
//! * `views`: the kitchen from the left wide camera at a few head poses and with the TV
//!   picture moved, as `DIR/view*.png`, and the ground-truth flow of a small yaw as
//!   `DIR/gt_yaw.png`;
//! * `flow-pairs`: raw frame pairs and their ground truth for an external optical-flow
//!   check: `DIR/pair_<name>_{0,1}.u8`, `gt_<name>.f32` (little-endian, `u, v` per pixel),
//!   `mask_<name>.u8` (640×480);
//! * `time`: milliseconds per frame, wall clock and CPU, three times 50 frames (nothing is
//!   written);
//! * `few`: two frames only, e.g. for instruction counts under
//!   `valgrind --tool=callgrind` (nothing is written).
//!
//! `DIR` defaults to `target/render_dump` in the workspace.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use gazestab::render::camera::{left_camera_position_zero_pose, optical_pose};
use gazestab::render::png::{save_flow_magnitude_png, save_gray_png};
use gazestab::render::{ground_truth_flow, PinholeCamera, Renderer, Scene, SceneState};
use nalgebra::UnitQuaternion;

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let dir = args.get(1).map_or_else(
        || PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("target/render_dump"),
        PathBuf::from,
    );
    let writes = |dir: &Path| {
        std::fs::create_dir_all(dir).unwrap();
        println!("writing into {}", dir.display());
    };
    match args.first().map(String::as_str) {
        Some("views") => {
            writes(&dir);
            views(&dir);
        }
        Some("flow-pairs") => {
            writes(&dir);
            flow_pairs(&dir);
        }
        Some("time") => time_frames(),
        Some("few") => render_few(),
        _ => {
            eprintln!("usage: render_dump views|flow-pairs|time|few [DIR]");
            return ExitCode::FAILURE;
        }
    }
    ExitCode::SUCCESS
}

/// The kitchen at a few poses (`view*.png`) and the ground truth of a small yaw (`gt_yaw.png`).
fn views(dir: &Path) {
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

/// Raw frames and ground truth for an external Farnebäck check:
/// `pair_<name>_{0,1}.u8`, `gt_<name>.f32`, `mask_<name>.u8`.
fn flow_pairs(dir: &Path) {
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

/// Milliseconds per frame, wall clock and CPU.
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

/// Two frames, for instruction-count profiling.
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
