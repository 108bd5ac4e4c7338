//! Bit-identity guard of the renderer: FNV-1a hashes of the kitchen rendered
//! at a set of poses and scene states, recorded from the reference
//! implementation. Any optimization of the ray caster must keep every byte
//! of these images (they feed the published optical-flow tables).

use super::*;
use crate::camera::{left_camera_position_zero_pose, optical_pose};
use nalgebra::{Point3, UnitQuaternion};

/// FNV-1a, 64 bits.
fn fnv1a64(bytes: &[u8]) -> u64 {
    let mut h = 0xcbf2_9ce4_8422_2325u64;
    for &b in bytes {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// A named case: camera, pose (position, link roll/pitch/yaw), scene state.
struct Case {
    name: &'static str,
    camera: PinholeCamera,
    position: Point3<f64>,
    rpy: (f64, f64, f64),
    state: SceneState,
}

fn cases() -> Vec<Case> {
    let wide = PinholeCamera::wide_default();
    let eye = left_camera_position_zero_pose();
    let rest = SceneState::default();
    let moved = SceneState {
        tv_azimuth_rad: 0.07,
        tv_elevation_rad: -0.03,
        tv_roll_rad: 0.2,
    };
    let case = |name, camera, position, rpy, state| Case {
        name,
        camera,
        position,
        rpy,
        state,
    };
    vec![
        case("zero", wide, eye, (0.0, 0.0, 0.0), rest),
        case("bench_turned", wide, eye, (0.05, 0.1, 0.4), rest),
        case("yaw_left", wide, eye, (0.0, 0.0, 0.9), rest),
        case("yaw_right", wide, eye, (0.0, 0.0, -0.8), rest),
        case("pitch_down", wide, eye, (0.0, 0.45, 0.0), rest),
        case("pitch_up", wide, eye, (0.0, -0.5, 0.1), rest),
        case("rolled", wide, eye, (0.35, 0.02, -0.05), rest),
        case("tv_displaced", wide, eye, (0.0, 0.01, 0.02), moved),
        case(
            "near_left_wall",
            wide,
            Point3::new(0.5, 2.3, 1.4),
            (0.0, 0.1, 1.5),
            rest,
        ),
        case(
            "near_front_wall",
            wide,
            Point3::new(2.85, 0.3, 1.2),
            (0.1, 0.2, 0.3),
            rest,
        ),
        case(
            "ceiling_corner",
            wide,
            Point3::new(2.0, 1.6, 2.2),
            (0.2, -0.4, 0.7),
            rest,
        ),
        case(
            "many_edges",
            wide,
            Point3::new(0.6, 0.1, 1.9),
            (0.0, 0.55, -0.45),
            moved,
        ),
        case(
            "island_straddles",
            wide,
            Point3::new(1.45, 1.0, 1.05),
            (0.0, 0.3, 0.2),
            rest,
        ),
        case(
            "backwards",
            wide,
            eye,
            (0.1, -0.1, std::f64::consts::PI - 0.2),
            rest,
        ),
        case(
            "odd_size",
            PinholeCamera::from_hfov(203, 117, 65.0).unwrap(),
            eye,
            (0.05, 0.1, 0.4),
            moved,
        ),
    ]
}

/// (name, FNV-1a 64 of the image, edge-pixel count) of the reference code.
const GOLDEN: &[(&str, u64, usize)] = &[
    ("zero", 0x28e0435d2d90f5d9, 12689),
    ("bench_turned", 0x828a90e756d76542, 12246),
    ("yaw_left", 0x61ca5beef757434b, 9042),
    ("yaw_right", 0xd88c44e7c7e905e3, 9479),
    ("pitch_down", 0x26cea1f91adfb3a3, 12865),
    ("pitch_up", 0x616c0825a5c29d3f, 5968),
    ("rolled", 0xb5d454d7847b887d, 12736),
    ("tv_displaced", 0x391b35d7ae1cc20f, 12846),
    ("near_left_wall", 0xa49d728d3682b307, 938),
    ("near_front_wall", 0x1f8df802cc94f94f, 0),
    ("ceiling_corner", 0x646c42797a6c5aed, 2344),
    ("many_edges", 0xf6cdf5df7a1834a9, 11849),
    ("island_straddles", 0xec29b7e83e6337b0, 3124),
    ("backwards", 0xf7c889afc7426928, 1812),
    ("odd_size", 0xcbb9b48171374021, 2869),
];

fn levels() -> Vec<Simd> {
    #[allow(unused_mut)]
    let mut levels = vec![Simd::Portable];
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::is_x86_feature_detected as has;
        if has!("avx2") {
            levels.push(Simd::Avx2);
        }
        if has!("avx512f") && has!("avx512vl") && has!("avx512bw") && has!("avx512dq") {
            levels.push(Simd::Avx512);
        }
    }
    levels
}

/// Renders every case with the run-time choice of instruction set (capped
/// by `GAZESTAB_RENDER_SIMD`) and with every level this CPU supports, twice
/// with the same renderer (buffer reuse), and compares with the golden
/// hashes. With `GAZESTAB_GOLDEN_DUMP=<dir>` the images are also written
/// there as PNG files (to look at a failing case).
#[test]
fn kitchen_images_match_golden_hashes() {
    let scene = Scene::kitchen();
    let mut found = vec![];
    let mut renderers: Vec<(String, Renderer)> = vec![("detected".into(), Renderer::new())];
    for simd in levels() {
        renderers.push((format!("{simd:?}"), Renderer::with_simd(simd)));
    }
    let mut failures = vec![];
    for pass in 0..2 {
        for c in cases() {
            let pose = optical_pose(
                c.position,
                UnitQuaternion::from_euler_angles(c.rpy.0, c.rpy.1, c.rpy.2),
            );
            for (label, r) in renderers.iter_mut() {
                let mut img = vec![0u8; c.camera.pixel_count()];
                let stats = r
                    .render(&scene, &c.state, &c.camera, &pose, &mut img)
                    .unwrap();
                let got = (fnv1a64(&img), stats.edge_pixels);
                if let Ok(dir) = std::env::var("GAZESTAB_GOLDEN_DUMP") {
                    crate::png::save_gray_png(
                        std::path::Path::new(&format!("{dir}/{}.png", c.name)),
                        c.camera.width,
                        c.camera.height,
                        &img,
                    )
                    .unwrap();
                }
                if pass == 0 && label == "detected" {
                    found.push(format!(
                        "    (\"{}\", 0x{:016x}, {}),",
                        c.name, got.0, got.1
                    ));
                }
                let want = GOLDEN.iter().find(|g| g.0 == c.name).map(|g| (g.1, g.2));
                if want != Some(got) {
                    failures.push(format!("{} [{label}, pass {pass}]", c.name));
                }
            }
        }
    }
    assert!(
        failures.is_empty(),
        "images differ from the golden hashes: {failures:?}\nfound:\n{}",
        found.join("\n")
    );
}
