//! Ground-truth (geometric) optical flow between two instants.
//!
//! For each pixel centre `(i, j)` at instant 0, the surface point seen there is
//! found by ray casting (f64), moved with the scene (points on the TV screen
//! move with the picture, everything else is static), and reprojected in the
//! camera at instant 1. The flow follows OpenCV's convention,
//! `prev(y, x) ≈ next(y + v, x + u)`, stored interleaved `[u0, v0, u1, v1, …]`
//! row-major, in pixels.

use nalgebra::{Isometry3, Point3};
use rayon::prelude::*;

use super::camera::{pose_is_finite, PinholeCamera};
use super::scene::{RayHit, Scene, SceneState};
use super::RenderError;

/// Summary of a ground-truth flow field.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct FlowStats {
    /// Number of pixels whose flow is valid (mask = 1).
    pub valid: usize,
}

/// Minimum ray parameter of a hit (m along unit-depth rays): 1 mm.
const T_MIN: f64 = 1e-3;

/// Tolerance of the visibility test at instant 1 (m): 1 mm plus 1e-4 of the
/// distance, far above the f64 rounding, far below the smallest scene feature
/// (the 5 mm thick screen slab).
fn visibility_tolerance(dist: f64) -> f64 {
    1e-3 + 1e-4 * dist
}

/// Computes the geometric optical flow from instant 0 (`state0`, camera pose
/// `pose0`) to instant 1 (`state1`, `pose1`), for the same `camera`.
///
/// * `flow`: `2 × width × height` values, `(u, v)` interleaved per pixel (px).
/// * `valid`: `width × height` bytes, 1 where the flow is valid: the point seen
///   at instant 0 is, at instant 1, in front of the camera, inside the image,
///   not occluded, and (for TV points) still on the screen. Invalid pixels get
///   the flow of the geometric reprojection when it exists, else `(0, 0)`.
///
/// # Errors
/// [`RenderError::BufferSize`] for wrong buffer lengths, `InvalidCamera`,
/// `InvalidPose` or `InvalidState` for unusable inputs; for non-finite inputs
/// the buffers are zero-filled.
#[allow(clippy::too_many_arguments)] // two instants × (state, pose), the camera, two outputs
pub fn ground_truth_flow(
    scene: &Scene,
    state0: &SceneState,
    pose0: &Isometry3<f64>,
    state1: &SceneState,
    pose1: &Isometry3<f64>,
    camera: &PinholeCamera,
    flow: &mut [f32],
    valid: &mut [u8],
) -> Result<FlowStats, RenderError> {
    camera.validate()?;
    let (w, h) = (camera.width, camera.height);
    if flow.len() != 2 * w * h {
        return Err(RenderError::BufferSize {
            expected: 2 * w * h,
            got: flow.len(),
        });
    }
    if valid.len() != w * h {
        return Err(RenderError::BufferSize {
            expected: w * h,
            got: valid.len(),
        });
    }
    let finite_state = |s: &SceneState| {
        [s.tv_azimuth_rad, s.tv_elevation_rad, s.tv_roll_rad]
            .iter()
            .all(|a| a.is_finite())
    };
    if !pose_is_finite(pose0) || !pose_is_finite(pose1) {
        flow.fill(0.0);
        valid.fill(0);
        return Err(RenderError::InvalidPose);
    }
    if !finite_state(state0) || !finite_state(state1) {
        flow.fill(0.0);
        valid.fill(0);
        return Err(RenderError::InvalidState);
    }
    let count: usize = flow
        .par_chunks_mut(2 * w)
        .zip(valid.par_chunks_mut(w))
        .enumerate()
        .map(|(j, (frow, vrow))| {
            let mut n = 0;
            for i in 0..w {
                let (f, ok) = pixel_flow(scene, state0, pose0, state1, pose1, camera, i, j);
                frow[2 * i] = f[0] as f32;
                frow[2 * i + 1] = f[1] as f32;
                vrow[i] = u8::from(ok);
                n += usize::from(ok);
            }
            n
        })
        .sum();
    Ok(FlowStats { valid: count })
}

/// Where the surface point seen at pixel centre `(i, j)` at instant 0 is at
/// instant 1 (m, world), with the hit at instant 0; `None` if no surface is
/// seen or the point leaves the TV screen.
pub fn tracked_point(
    scene: &Scene,
    state0: &SceneState,
    pose0: &Isometry3<f64>,
    state1: &SceneState,
    camera: &PinholeCamera,
    i: f64,
    j: f64,
) -> Option<(RayHit, Point3<f64>, bool)> {
    let dir = pose0.rotation * camera.ray_camera(i, j);
    let origin = Point3::from(pose0.translation.vector);
    let hit = scene.cast_ray(&origin, &dir, T_MIN)?;
    if scene.is_screen(&hit) {
        let tv = &scene.tv;
        let s0 = tv.screen_coords(&hit.point);
        let c = tv.screen_to_picture(state0, &s0);
        let s1 = tv.picture_to_screen(state1, &c);
        Some((hit, tv.world_point(&s1), tv.on_screen(&s1)))
    } else {
        Some((hit, hit.point, true))
    }
}

#[allow(clippy::too_many_arguments)]
fn pixel_flow(
    scene: &Scene,
    state0: &SceneState,
    pose0: &Isometry3<f64>,
    state1: &SceneState,
    pose1: &Isometry3<f64>,
    camera: &PinholeCamera,
    i: usize,
    j: usize,
) -> ([f64; 2], bool) {
    let (u0, v0) = (i as f64, j as f64);
    let Some((hit0, p1, on_screen)) = tracked_point(scene, state0, pose0, state1, camera, u0, v0)
    else {
        return ([0.0, 0.0], false);
    };
    let Some((u1, v1, _)) = camera.project(pose1, &p1) else {
        return ([0.0, 0.0], false);
    };
    let f = [u1 - u0, v1 - v0];
    if !(on_screen && camera.contains(u1, v1)) {
        return (f, false);
    }
    // Visibility at instant 1: the first hit along the ray towards p1 is p1
    // (within the tolerance; at a crease either face will do), and a TV point
    // is still seen on the screen.
    let o1 = Point3::from(pose1.translation.vector);
    let dir1 = p1 - o1;
    let dist = dir1.norm();
    let on_tv = scene.is_screen(&hit0);
    let visible = scene
        .cast_ray(&o1, &dir1, T_MIN / dist.max(1e-9))
        .is_some_and(|h1| {
            (h1.t - 1.0).abs() * dist <= visibility_tolerance(dist)
                && (!on_tv || scene.is_screen(&h1))
        });
    (f, visible)
}
