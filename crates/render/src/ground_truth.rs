//! Ground-truth (geometric) optical flow between two instants.
//!
//! For each pixel centre `(i, j)` at instant 0, the surface point seen there is
//! found by ray casting (f64), moved with the scene (points on the TV screen
//! move with the picture, everything else is static), and reprojected in the
//! camera at instant 1. The flow follows OpenCV's convention,
//! `prev(y, x) ≈ next(y + v, x + u)`, stored interleaved `[u0, v0, u1, v1, …]`
//! row-major, in pixels.

use nalgebra::{Isometry3, IsometryMatrix3, Point3};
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
    let rects0 = BoxRects::new(scene, camera, pose0);
    let rects1 = BoxRects::new(scene, camera, pose1);
    // Rotation matrices once, instead of quaternion rotations per pixel.
    let m0 = to_matrix(pose0);
    let m1 = to_matrix(pose1);
    let (pose0, pose1) = (&m0, &m1);
    let count: usize = flow
        .par_chunks_mut(2 * w)
        .zip(valid.par_chunks_mut(w))
        .enumerate()
        .map(|(j, (frow, vrow))| {
            let mut n = 0;
            for i in 0..w {
                let (f, ok) = pixel_flow(
                    scene,
                    state0,
                    pose0,
                    state1,
                    pose1,
                    camera,
                    (&rects0, &rects1),
                    i,
                    j,
                );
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

fn to_matrix(pose: &Isometry3<f64>) -> IsometryMatrix3<f64> {
    IsometryMatrix3::from_parts(pose.translation, pose.rotation.to_rotation_matrix())
}

/// Conservative image-space bounds of each scene box in one camera, to skip
/// the boxes a pixel's ray cannot hit (a culling step only: results are those
/// of testing every box).
struct BoxRects {
    /// `[u_min, u_max, v_min, v_max]` (px, with a 2 px margin); infinite for
    /// boxes crossing the camera plane, empty for boxes behind it.
    rects: Vec<[f64; 4]>,
}

impl BoxRects {
    fn new(scene: &Scene, camera: &PinholeCamera, pose: &Isometry3<f64>) -> Self {
        let cam_from_world = pose.inverse();
        let rects = scene
            .boxes
            .iter()
            .map(|b| {
                let mut r = [
                    f64::INFINITY,
                    f64::NEG_INFINITY,
                    f64::INFINITY,
                    f64::NEG_INFINITY,
                ];
                let (mut front, mut behind) = (false, false);
                for c in b.aabb.corners() {
                    let pc = cam_from_world * c;
                    if pc.z > 1e-6 {
                        front = true;
                        let (u, v) = (
                            camera.fx * pc.x / pc.z + camera.cx,
                            camera.fy * pc.y / pc.z + camera.cy,
                        );
                        r = [r[0].min(u), r[1].max(u), r[2].min(v), r[3].max(v)];
                    } else {
                        behind = true;
                    }
                }
                match (front, behind) {
                    (true, true) => [
                        f64::NEG_INFINITY,
                        f64::INFINITY,
                        f64::NEG_INFINITY,
                        f64::INFINITY,
                    ],
                    (true, false) => [r[0] - 2.0, r[1] + 2.0, r[2] - 2.0, r[3] + 2.0],
                    _ => r, // empty: min > max
                }
            })
            .collect();
        Self { rects }
    }

    /// `true` if box `i` may be hit by the ray through pixel `(u, v)`.
    fn may_hit(&self, i: usize, u: f64, v: f64) -> bool {
        // NaN pixel coordinates keep every box (comparisons are false).
        self.rects
            .get(i)
            .is_none_or(|r| !(u < r[0] || u > r[1] || v < r[2] || v > r[3]))
    }
}

/// Where the surface point seen at pixel centre `(i, j)` at instant 0 is at
/// instant 1 (m, world), with the hit at instant 0 and whether it is still
/// on the scene (always, except TV points whose picture point left the
/// screen); `None` if no surface is seen.
pub fn tracked_point(
    scene: &Scene,
    state0: &SceneState,
    pose0: &Isometry3<f64>,
    state1: &SceneState,
    camera: &PinholeCamera,
    i: f64,
    j: f64,
) -> Option<(RayHit, Point3<f64>, bool)> {
    tracked_point_where(
        scene,
        state0,
        &to_matrix(pose0),
        state1,
        camera,
        i,
        j,
        |_| true,
    )
}

#[allow(clippy::too_many_arguments)]
fn tracked_point_where(
    scene: &Scene,
    state0: &SceneState,
    pose0: &IsometryMatrix3<f64>,
    state1: &SceneState,
    camera: &PinholeCamera,
    i: f64,
    j: f64,
    keep: impl Fn(usize) -> bool,
) -> Option<(RayHit, Point3<f64>, bool)> {
    let dir = pose0.rotation * camera.ray_camera(i, j);
    let origin = Point3::from(pose0.translation.vector);
    let hit = scene.cast_ray_where(&origin, &dir, T_MIN, keep)?;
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
    pose0: &IsometryMatrix3<f64>,
    state1: &SceneState,
    pose1: &IsometryMatrix3<f64>,
    camera: &PinholeCamera,
    (rects0, rects1): (&BoxRects, &BoxRects),
    i: usize,
    j: usize,
) -> ([f64; 2], bool) {
    let (u0, v0) = (i as f64, j as f64);
    let keep0 = |b: usize| rects0.may_hit(b, u0, v0);
    let Some((hit0, p1, on_screen)) =
        tracked_point_where(scene, state0, pose0, state1, camera, u0, v0, keep0)
    else {
        return ([0.0, 0.0], false);
    };
    let Some((u1, v1, _)) = camera.project_camera(&pose1.inverse_transform_point(&p1)) else {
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
    let keep1 = |b: usize| rects1.may_hit(b, u1, v1);
    let visible = scene
        .cast_ray_where(&o1, &dir1, T_MIN / dist.max(1e-9), keep1)
        .is_some_and(|h1| {
            (h1.t - 1.0).abs() * dist <= visibility_tolerance(dist)
                && (!on_tv || scene.is_screen(&h1))
        });
    (f, visible)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::{left_camera_position_zero_pose, optical_pose};
    use nalgebra::UnitQuaternion;

    /// Box culling by projected bounds changes nothing.
    #[test]
    fn culling_gives_the_same_flow_as_testing_every_box() {
        let scene = Scene::kitchen();
        let cam = PinholeCamera::from_hfov(160, 120, 70.0).unwrap();
        let p0 = optical_pose(
            left_camera_position_zero_pose(),
            UnitQuaternion::from_euler_angles(0.0, 0.2, 0.4),
        );
        let mut p1 = optical_pose(
            left_camera_position_zero_pose(),
            UnitQuaternion::from_euler_angles(0.02, 0.25, 0.3),
        );
        p1.translation.vector.y -= 0.2;
        let (s0, s1) = (
            SceneState::default(),
            SceneState {
                tv_azimuth_rad: 0.05,
                ..Default::default()
            },
        );
        let culled = (
            BoxRects::new(&scene, &cam, &p0),
            BoxRects::new(&scene, &cam, &p1),
        );
        let (p0, p1) = (to_matrix(&p0), to_matrix(&p1));
        let all = BoxRects {
            rects: vec![
                [
                    f64::NEG_INFINITY,
                    f64::INFINITY,
                    f64::NEG_INFINITY,
                    f64::INFINITY
                ];
                scene.boxes.len()
            ],
        };
        for j in 0..cam.height {
            for i in 0..cam.width {
                let a = pixel_flow(
                    &scene,
                    &s0,
                    &p0,
                    &s1,
                    &p1,
                    &cam,
                    (&culled.0, &culled.1),
                    i,
                    j,
                );
                let b = pixel_flow(&scene, &s0, &p0, &s1, &p1, &cam, (&all, &all), i, j);
                assert_eq!(a, b, "pixel ({i}, {j})");
            }
        }
    }
}
