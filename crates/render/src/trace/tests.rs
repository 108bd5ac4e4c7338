//! Unit tests of the ray caster's arithmetic and of its SIMD copies.

use super::lanes::{fast_log2, fmax, fmin, to_u8};
use super::shading::square_filtered;
use super::*;

/// The AVX2 / AVX-512 copies of the inner loops give the same bytes as the
/// portable one (no FMA contraction; lane-wise IEEE operations).
#[test]
fn simd_paths_are_bit_identical() {
    use crate::camera::{left_camera_position_zero_pose, optical_pose};
    let scene = Scene::kitchen();
    let cam = PinholeCamera::wide_default();
    let pose = optical_pose(
        left_camera_position_zero_pose(),
        nalgebra::UnitQuaternion::from_euler_angles(0.03, 0.12, 0.35),
    );
    let state = SceneState {
        tv_azimuth_rad: 0.05,
        tv_elevation_rad: -0.02,
        tv_roll_rad: 0.1,
    };
    let mut reference = vec![0u8; cam.pixel_count()];
    Renderer::with_simd(Simd::Portable)
        .render(&scene, &state, &cam, &pose, &mut reference)
        .unwrap();
    let mut levels = vec![];
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx2") {
            levels.push(Simd::Avx2);
        }
        if std::arch::is_x86_feature_detected!("avx512f")
            && std::arch::is_x86_feature_detected!("avx512vl")
            && std::arch::is_x86_feature_detected!("avx512bw")
            && std::arch::is_x86_feature_detected!("avx512dq")
        {
            levels.push(Simd::Avx512);
        }
    }
    for simd in levels {
        let mut img = vec![0u8; cam.pixel_count()];
        Renderer::with_simd(simd)
            .render(&scene, &state, &cam, &pose, &mut img)
            .unwrap();
        assert!(img == reference, "{simd:?} differs from the portable path");
    }
}

#[test]
fn fast_log2_is_close_and_continuous() {
    for &x in &[1.0f32, 1.5, 2.0, 3.0, 0.1, 1000.0, 1.0e-6] {
        assert!((fast_log2(x) - x.log2()).abs() < 0.01, "{x}");
    }
    assert!((fast_log2(2.0 - 1e-6) - fast_log2(2.0)).abs() < 1e-4);
}

#[test]
fn filtered_square_wave() {
    assert_eq!(fmin(1.0, 2.0), 1.0);
    assert_eq!(
        (to_u8(f32::NAN), to_u8(-1.0), to_u8(2.0), to_u8(0.5)),
        (0, 0, 255, 128)
    );
    assert_eq!(fmax(1.0, 2.0), 2.0);
    let q = 0.07;
    assert!((square_filtered(0.035, 1e-4, q) - 1.0).abs() < 1e-3);
    assert!((square_filtered(0.105, 1e-4, q) + 1.0).abs() < 1e-3);
    assert!(
        square_filtered(0.07, 0.01, q).abs() < 1e-3,
        "edge centre is mid-grey"
    );
    assert!((square_filtered(-0.035, 1e-4, q) + 1.0).abs() < 1e-3);
}
