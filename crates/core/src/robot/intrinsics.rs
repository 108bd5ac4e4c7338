//! The pinhole model of a camera without distortion: its intrinsics and its projection.
//!
//! One type serves the robot's evaluation camera (from its head configuration) and the
//! renderer (`gazestab_render`, which calls it `PinholeCamera`).
//!
//! # Conventions
//!
//! * **Optical frame**: z forward (along the optical axis), x right, y down
//!   (the ROS optical-frame convention, `*_optical_frame`).
//! * **Pixel coordinates** follow OpenCV: the *centre* of pixel column `i` and
//!   row `j` is at the continuous coordinate `(u, v) = (i, j)`; the image covers
//!   `u ∈ [-0.5, width - 0.5]`, `v ∈ [-0.5, height - 0.5]`, and the default
//!   principal point is the image centre `cx = (width - 1) / 2`,
//!   `cy = (height - 1) / 2`.
//! * A point `p_c = (x, y, z)` in the optical frame with `z > 0` projects to
//!   `u = fx · x / z + cx`, `v = fy · y / z + cy`; its *depth* is `z` (metres).

use nalgebra::{Isometry3, Point3, Vector3};
use std::fmt;

/// Smallest depth (m) at which a point is considered in front of the camera.
///
/// 1 mm: far below any surface distance of the scene (≥ 0.5 m), large enough
/// to keep `1 / z` finite.
pub const MIN_DEPTH_M: f64 = 1e-3;

/// Unusable intrinsics; the text says why.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct IntrinsicsError(pub &'static str);

impl fmt::Display for IntrinsicsError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "invalid camera: {}", self.0)
    }
}

impl std::error::Error for IntrinsicsError {}

/// Pinhole intrinsics of an ideal camera without distortion (SPEC §3: the wide camera is
/// modelled as a pinhole, no distortion).
///
/// Pixel convention: OpenCV (integer coordinates at pixel centres, principal point
/// `(cx, cy)`), see the [module documentation](self).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Intrinsics {
    /// Image width (pixels).
    pub width: usize,
    /// Image height (pixels).
    pub height: usize,
    /// Horizontal focal length (pixels).
    pub fx: f64,
    /// Vertical focal length (pixels).
    pub fy: f64,
    /// Principal point, horizontal coordinate (pixels, OpenCV convention).
    pub cx: f64,
    /// Principal point, vertical coordinate (pixels, OpenCV convention).
    pub cy: f64,
}

impl Intrinsics {
    /// Default image width (pixels) of the simulated wide camera (SPEC §3: 640×480).
    pub const DEFAULT_WIDTH: usize = 640;
    /// Default image height (pixels) of the simulated wide camera (SPEC §3: 640×480).
    pub const DEFAULT_HEIGHT: usize = 480;
    /// Default horizontal field of view (degrees) of the simulated wide camera
    /// (SPEC §3: ≈ 70°, our choice; the real ARMAR-III wide camera is not published).
    pub const DEFAULT_HFOV_DEG: f64 = 70.0;

    /// Square pixels (`fy = fx`) of focal length `fx` (pixels), the principal point at the
    /// image centre (`cx = (width − 1) / 2`).
    pub fn centred(width: usize, height: usize, fx: f64) -> Intrinsics {
        Intrinsics {
            width,
            height,
            fx,
            fy: fx,
            cx: (width as f64 - 1.0) / 2.0,
            cy: (height as f64 - 1.0) / 2.0,
        }
    }

    /// Builds a camera with square pixels (`fy = fx`) from its size and
    /// horizontal field of view `hfov_deg` (degrees, in `(0, 180)`), with the
    /// principal point at the image centre (`cx = (width − 1) / 2`).
    ///
    /// The field of view is measured between the outer edges of the border
    /// pixels: `fx = (width / 2) / tan(hfov / 2)`.
    ///
    /// # Errors
    /// If a size is zero or above 16384, or the field of view is not finite or
    /// outside `(0°, 180°)`.
    pub fn from_hfov(
        width: usize,
        height: usize,
        hfov_deg: f64,
    ) -> Result<Intrinsics, IntrinsicsError> {
        if width == 0 || height == 0 || width > 16384 || height > 16384 {
            return Err(IntrinsicsError("image size must be in 1..=16384"));
        }
        if !(hfov_deg.is_finite() && hfov_deg > 0.0 && hfov_deg < 180.0) {
            return Err(IntrinsicsError(
                "horizontal field of view must be in (0, 180) degrees",
            ));
        }
        Ok(Self::centred(width, height, focal_of_hfov(width, hfov_deg)))
    }

    /// The default simulated wide camera: 640×480, 70° horizontal field of view
    /// (fx = fy ≈ 457.0 px).
    pub fn wide_default() -> Intrinsics {
        Self::centred(
            Self::DEFAULT_WIDTH,
            Self::DEFAULT_HEIGHT,
            focal_of_hfov(Self::DEFAULT_WIDTH, Self::DEFAULT_HFOV_DEG),
        )
    }

    /// The same camera (same field of view and principal point) at `width × height` pixels:
    /// the focal lengths scale with the image, the principal point keeps its place on the
    /// sensor (pixel centres at integers). The size must keep the aspect ratio and be 32 to
    /// 16384 px a side; otherwise the error says why.
    pub fn resized(&self, width: usize, height: usize) -> Result<Intrinsics, String> {
        let (w0, h0) = (self.width, self.height);
        if !(32..=16384).contains(&width) || !(32..=16384).contains(&height) {
            return Err(format!(
                "{width}×{height} is impossible (32 to 16384 px a side)"
            ));
        }
        if width as u64 * h0 as u64 != height as u64 * w0 as u64 {
            return Err(format!(
                "{width}×{height} changes the camera's aspect ratio ({w0}×{h0}); keep it, e.g. {}×{}",
                w0 / 2,
                h0 / 2
            ));
        }
        let s = width as f64 / w0 as f64;
        Ok(Intrinsics {
            width,
            height,
            fx: self.fx * s,
            fy: self.fy * s,
            cx: (self.cx + 0.5) * s - 0.5,
            cy: (self.cy + 0.5) * s - 0.5,
        })
    }

    /// Number of pixels, `width × height`.
    pub fn pixel_count(&self) -> usize {
        self.width * self.height
    }

    /// Checks that the intrinsics are usable (sizes in `1..=16384`, focal
    /// lengths finite and positive, principal point finite).
    ///
    /// # Errors
    /// The first problem found.
    pub fn validate(&self) -> Result<(), IntrinsicsError> {
        if self.width == 0 || self.height == 0 || self.width > 16384 || self.height > 16384 {
            return Err(IntrinsicsError("image size must be in 1..=16384"));
        }
        if !(self.fx.is_finite() && self.fy.is_finite() && self.fx > 0.0 && self.fy > 0.0) {
            return Err(IntrinsicsError("focal lengths must be finite and positive"));
        }
        if !(self.cx.is_finite() && self.cy.is_finite()) {
            return Err(IntrinsicsError("principal point must be finite"));
        }
        Ok(())
    }

    /// Projects a point given in the optical frame. Returns `(u, v, depth)`
    /// (pixels, pixels, metres) for points at depth ≥ [`MIN_DEPTH_M`], whether or
    /// not they fall inside the image (see [`Self::contains`]); `None` otherwise
    /// (behind the camera, or not finite).
    pub fn project_camera(&self, p_camera: &Point3<f64>) -> Option<(f64, f64, f64)> {
        let z = p_camera.z;
        let finite = p_camera.x.is_finite() && p_camera.y.is_finite() && z.is_finite();
        if !finite || z < MIN_DEPTH_M {
            return None;
        }
        Some((
            self.fx * p_camera.x / z + self.cx,
            self.fy * p_camera.y / z + self.cy,
            z,
        ))
    }

    /// Projects a world point seen by a camera at pose `world_from_camera`
    /// (pose of the optical frame in the world). Same result convention as
    /// [`Self::project_camera`].
    pub fn project(
        &self,
        world_from_camera: &Isometry3<f64>,
        p_world: &Point3<f64>,
    ) -> Option<(f64, f64, f64)> {
        self.project_camera(&world_from_camera.inverse_transform_point(p_world))
    }

    /// Direction, in the optical frame, of the ray through the continuous
    /// pixel coordinate `(u, v)`, scaled so that its z component is 1: a point
    /// at depth `z` on the ray is `z · ray_camera(u, v)`.
    pub fn ray_camera(&self, u: f64, v: f64) -> Vector3<f64> {
        Vector3::new((u - self.cx) / self.fx, (v - self.cy) / self.fy, 1.0)
    }

    /// `true` if the continuous pixel coordinate `(u, v)` lies inside the image
    /// area `[-0.5, width - 0.5] × [-0.5, height - 0.5]`.
    pub fn contains(&self, u: f64, v: f64) -> bool {
        u >= -0.5 && v >= -0.5 && u <= self.width as f64 - 0.5 && v <= self.height as f64 - 0.5
    }
}

impl Default for Intrinsics {
    fn default() -> Self {
        Self::wide_default()
    }
}

/// The focal length (pixels) that gives `width` pixels a horizontal field of view of
/// `hfov_deg` degrees (between the outer edges of the border pixels).
fn focal_of_hfov(width: usize, hfov_deg: f64) -> f64 {
    (width as f64 / 2.0) / (hfov_deg.to_radians() / 2.0).tan()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_intrinsics() {
        let c = Intrinsics::wide_default();
        assert_eq!((c.width, c.height), (640, 480));
        assert!((c.fx - 320.0 / 35f64.to_radians().tan()).abs() < 1e-9);
        assert_eq!(c.cx, 319.5);
        assert_eq!(c.cy, 239.5);
        assert_eq!(Intrinsics::from_hfov(640, 480, 70.0).unwrap(), c);
    }

    #[test]
    fn invalid_intrinsics_are_errors() {
        assert!(Intrinsics::from_hfov(0, 480, 70.0).is_err());
        assert!(Intrinsics::from_hfov(640, 480, f64::NAN).is_err());
        assert!(Intrinsics::from_hfov(640, 480, 180.0).is_err());
        let mut c = Intrinsics::wide_default();
        c.fx = -1.0;
        assert!(c.validate().is_err());
    }

    #[test]
    fn behind_and_nan_points_do_not_project() {
        let c = Intrinsics::wide_default();
        assert!(c.project_camera(&Point3::new(0.0, 0.0, -1.0)).is_none());
        assert!(c.project_camera(&Point3::new(f64::NAN, 0.0, 1.0)).is_none());
        assert!(c.project_camera(&Point3::new(0.0, 0.0, f64::NAN)).is_none());
    }
}
