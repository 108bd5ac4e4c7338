//! A renderer-free camera image for the ROS 2 simulator: the TV plane of
//! [`gazestab_sim::experiment::GeometricCamera`] (the whole scene is that plane, its content moving
//! with the External Target perturbation) covered by a procedural texture, drawn by casting
//! one ray per pixel from the camera pose. It stands in for `gazestab::render` until that
//! lands; the slip the node computes from it with Farnebäck is checked against the exact
//! geometric slip in this module's tests.
//!
//! The texture: a 512 × 512 tile of uniform noise smoothed by three box blurs (radius 3
//! texels, ≈ a Gaussian of σ ≈ 3.5 texels), stretched to 25–230 grey levels, 5 mm per texel
//! (≈ 1.1 px at 2 m with ARMAR-III's 457 px focal length), bilinearly sampled, repeating
//! every 2.56 m. Rays that miss the plane see mid grey.

use gazestab_core::rng::Rng;
use gazestab_core::robot::Intrinsics;
use gazestab_sim::world::CameraView;
use nalgebra::Vector3;

const TILE: usize = 512;
const TEXEL_M: f64 = 0.005;

/// See the module documentation.
#[derive(Debug, Clone)]
pub struct TextureCamera {
    intrinsics: Intrinsics,
    tile: Vec<u8>,
}

impl TextureCamera {
    /// A camera with `intrinsics`; the texture is made from `seed`.
    pub fn new(intrinsics: Intrinsics, seed: u64) -> TextureCamera {
        let mut rng = Rng::new(seed);
        let mut a: Vec<f64> = (0..TILE * TILE).map(|_| rng.uniform()).collect();
        let mut b = vec![0.0; TILE * TILE];
        for _ in 0..3 {
            blur(&a, &mut b, 1, TILE);
            blur(&b, &mut a, TILE, 1);
        }
        let (lo, hi) = a
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &v| {
                (l.min(v), h.max(v))
            });
        let span = (hi - lo).max(1e-12);
        let tile = a
            .iter()
            .map(|&v| (25.0 + 205.0 * (v - lo) / span).round() as u8)
            .collect();
        TextureCamera { intrinsics, tile }
    }

    /// The intrinsics.
    pub fn intrinsics(&self) -> &Intrinsics {
        &self.intrinsics
    }

    /// Grey level of the texture at plane coordinates `(x, y)` (m, right and up).
    fn sample(&self, x: f64, y: f64) -> f64 {
        let (u, v) = (x / TEXEL_M, -y / TEXEL_M);
        let (fu, fv) = (u.floor(), v.floor());
        let (du, dv) = (u - fu, v - fv);
        let m = TILE as i64;
        let iu = (fu as i64).rem_euclid(m) as usize;
        let iv = (fv as i64).rem_euclid(m) as usize;
        let (iu1, iv1) = ((iu + 1) % TILE, (iv + 1) % TILE);
        let t = |x: usize, y: usize| self.tile[y * TILE + x] as f64;
        let top = t(iu, iv) * (1.0 - du) + t(iu1, iv) * du;
        let bottom = t(iu, iv1) * (1.0 - du) + t(iu1, iv1) * du;
        top * (1.0 - dv) + bottom * dv
    }

    /// Draws `view` into `out` (mono8, `width × height`, resized).
    pub fn render(&self, view: &CameraView, out: &mut Vec<u8>) {
        let k = &self.intrinsics;
        let (w, h) = (k.width, k.height);
        out.resize(w * h, 128);
        let tv = &view.tv;
        let r = view.world_from_camera.rotation.to_rotation_matrix();
        let origin = view.world_from_camera.translation.vector;
        // Content origin on the plane: the TV centre moved by the target offset.
        let centre =
            tv.centre.coords + tv.right * view.target_offset_m[0] + tv.up * view.target_offset_m[1];
        let dist = (tv.centre.coords - origin).dot(&tv.normal);
        let rel = origin - centre;
        for j in 0..h {
            let yc = (j as f64 - k.cy) / k.fy;
            let row = &mut out[j * w..(j + 1) * w];
            for (i, px) in row.iter_mut().enumerate() {
                let ray_cam = Vector3::new((i as f64 - k.cx) / k.fx, yc, 1.0);
                let ray = r * ray_cam;
                let denom = ray.dot(&tv.normal);
                *px = if denom < -1e-12 && dist / denom > 0.0 {
                    let p = rel + ray * (dist / denom);
                    self.sample(p.dot(&tv.right), p.dot(&tv.up)).round() as u8
                } else {
                    128
                };
            }
        }
    }
}

/// One pass of a box blur of radius 3 along one axis (`step` between neighbours, `stride`
/// between lines), wrapping at the tile's edges.
fn blur(src: &[f64], dst: &mut [f64], step: usize, stride: usize) {
    const R: i64 = 3;
    let n = TILE as i64;
    for line in 0..TILE {
        for i in 0..TILE {
            let mut s = 0.0;
            for d in -R..=R {
                let k = (i as i64 + d).rem_euclid(n) as usize;
                s += src[line * stride + k * step];
            }
            dst[line * stride + i * step] = s / (2 * R + 1) as f64;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use gazestab_flow::{GrayView, SlipConfig, SlipEstimator};
    use gazestab_sim::world::TvPlane;
    use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion};

    fn view(yaw: f64, t: f64) -> CameraView {
        // Camera at the origin looking along +x (optical z), TV 2 m ahead.
        let base = UnitQuaternion::from_matrix(&nalgebra::Matrix3::new(
            0.0, 0.0, 1.0, -1.0, 0.0, 0.0, 0.0, -1.0, 0.0,
        ));
        let rot = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw) * base;
        let tv = TvPlane::facing(Point3::new(2.0, 0.0, 0.0), Point3::origin()).unwrap();
        CameraView {
            t,
            world_from_camera: Isometry3::from_parts(Translation3::identity(), rot),
            target_displacement: [0.0; 2],
            target_offset_m: [0.0; 2],
            target_centre: tv.centre,
            tv,
            scene_from_world: None,
        }
    }

    #[test]
    fn farneback_on_the_texture_measures_the_rotation() {
        let k = Intrinsics::from_hfov(640, 480, 70.0).unwrap();
        let cam = TextureCamera::new(k, 7);
        let (mut a, mut b) = (Vec::new(), Vec::new());
        // Yaw to the left (+z) by 0.2 deg/frame: the scene moves right in the image.
        let dt = 1.0 / 30.0;
        let rate = 6.0_f64.to_radians();
        cam.render(&view(0.0, 0.0), &mut a);
        cam.render(&view(rate * dt, dt), &mut b);
        let mut est = SlipEstimator::new(SlipConfig::default()).unwrap();
        let e = est
            .estimate(
                GrayView::new(640, 480, &a).unwrap(),
                GrayView::new(640, 480, &b).unwrap(),
                k.fx,
                dt,
            )
            .unwrap();
        assert!(
            (e.rate_rad_s[0] - rate).abs() < 0.05 * rate,
            "{:?} vs {rate}",
            e.rate_rad_s
        );
        assert!(e.rate_rad_s[1].abs() < 0.05 * rate, "{:?}", e.rate_rad_s);
        assert!(e.confidence > 0.5, "{}", e.confidence);
    }
}
