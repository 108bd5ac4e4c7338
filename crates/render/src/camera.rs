//! Pinhole camera model and camera poses.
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

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};

use super::RenderError;

/// Smallest depth (m) at which a point is considered in front of the camera.
///
/// 1 mm: far below any surface distance of the scene (≥ 0.5 m), large enough
/// to keep `1 / z` finite.
pub const MIN_DEPTH_M: f64 = 1e-3;

/// An ideal pinhole camera without distortion (SPEC §3: the wide camera is
/// modelled as a pinhole, no distortion).
///
/// Pixel convention: OpenCV (integer coordinates at pixel centres), see the
/// [module documentation](self).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PinholeCamera {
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

impl PinholeCamera {
    /// Default image width (pixels) of the simulated wide camera (SPEC §3: 640×480).
    pub const DEFAULT_WIDTH: usize = 640;
    /// Default image height (pixels) of the simulated wide camera (SPEC §3: 640×480).
    pub const DEFAULT_HEIGHT: usize = 480;
    /// Default horizontal field of view (degrees) of the simulated wide camera
    /// (SPEC §3: ≈ 70°, our choice; the real ARMAR-III wide camera is not published).
    pub const DEFAULT_HFOV_DEG: f64 = 70.0;

    /// Builds a camera with square pixels (`fy = fx`) from its size and
    /// horizontal field of view `hfov_deg` (degrees, in `(0, 180)`), with the
    /// principal point at the image centre (`cx = (width − 1) / 2`).
    ///
    /// The field of view is measured between the outer edges of the border
    /// pixels: `fx = (width / 2) / tan(hfov / 2)`.
    ///
    /// # Errors
    /// [`RenderError::InvalidCamera`] if a size is zero or above 16384, or the
    /// field of view is not finite or outside `(0°, 180°)`.
    pub fn from_hfov(width: usize, height: usize, hfov_deg: f64) -> Result<Self, RenderError> {
        if width == 0 || height == 0 || width > 16384 || height > 16384 {
            return Err(RenderError::InvalidCamera(
                "image size must be in 1..=16384",
            ));
        }
        if !(hfov_deg.is_finite() && hfov_deg > 0.0 && hfov_deg < 180.0) {
            return Err(RenderError::InvalidCamera(
                "horizontal field of view must be in (0, 180) degrees",
            ));
        }
        let fx = (width as f64 / 2.0) / (hfov_deg.to_radians() / 2.0).tan();
        Ok(Self {
            width,
            height,
            fx,
            fy: fx,
            cx: (width as f64 - 1.0) / 2.0,
            cy: (height as f64 - 1.0) / 2.0,
        })
    }

    /// The default simulated wide camera: 640×480, 70° horizontal field of view
    /// (fx = fy ≈ 457.0 px).
    pub fn wide_default() -> Self {
        let fx =
            (Self::DEFAULT_WIDTH as f64 / 2.0) / (Self::DEFAULT_HFOV_DEG.to_radians() / 2.0).tan();
        Self {
            width: Self::DEFAULT_WIDTH,
            height: Self::DEFAULT_HEIGHT,
            fx,
            fy: fx,
            cx: (Self::DEFAULT_WIDTH as f64 - 1.0) / 2.0,
            cy: (Self::DEFAULT_HEIGHT as f64 - 1.0) / 2.0,
        }
    }

    /// Number of pixels, `width × height`.
    pub fn pixel_count(&self) -> usize {
        self.width * self.height
    }

    /// Checks that the intrinsics are usable (sizes in `1..=16384`, focal
    /// lengths finite and positive, principal point finite).
    ///
    /// # Errors
    /// [`RenderError::InvalidCamera`] describing the first problem found.
    pub fn validate(&self) -> Result<(), RenderError> {
        if self.width == 0 || self.height == 0 || self.width > 16384 || self.height > 16384 {
            return Err(RenderError::InvalidCamera(
                "image size must be in 1..=16384",
            ));
        }
        if !(self.fx.is_finite() && self.fy.is_finite() && self.fx > 0.0 && self.fy > 0.0) {
            return Err(RenderError::InvalidCamera(
                "focal lengths must be finite and positive",
            ));
        }
        if !(self.cx.is_finite() && self.cy.is_finite()) {
            return Err(RenderError::InvalidCamera("principal point must be finite"));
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

impl Default for PinholeCamera {
    fn default() -> Self {
        Self::wide_default()
    }
}

/// Rotation from the ROS optical frame (z forward, x right, y down) to the ROS
/// body/link frame (x forward, y left, z up): `link_from_optical`.
///
/// Its columns are the optical axes expressed in the link frame:
/// optical x (right) = −y_link, optical y (down) = −z_link, optical z = x_link.
pub fn link_from_optical() -> UnitQuaternion<f64> {
    let m = nalgebra::Matrix3::new(0.0, 0.0, 1.0, -1.0, 0.0, 0.0, 0.0, -1.0, 0.0);
    UnitQuaternion::from_matrix(&m)
}

/// Pose of a camera's optical frame for a camera at `position` (world, metres)
/// whose link frame has orientation `world_from_link` (ROS convention: the
/// camera looks along the link's +x).
pub fn optical_pose(position: Point3<f64>, world_from_link: UnitQuaternion<f64>) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::from(position.coords),
        world_from_link * link_from_optical(),
    )
}

/// Position (world, metres) of the left wide camera of ARMAR-III at zero pose,
/// from the kinematic chain of SPEC §3: x = 0.158 − 0.035 + 0.100 + 0.020,
/// y = +0.0465, z = 0.890 + 0.603 + 0.120 + 0.0545.
pub fn left_camera_position_zero_pose() -> Point3<f64> {
    Point3::new(
        0.158 - 0.035 + 0.100 + 0.020,
        0.0465,
        0.890 + 0.603 + 0.120 + 0.0545,
    )
}

/// Optical-frame pose of the left wide camera at zero pose (looking along +x).
pub fn left_camera_zero_pose() -> Isometry3<f64> {
    optical_pose(left_camera_position_zero_pose(), UnitQuaternion::identity())
}

/// `true` if every component of the pose is finite (NaN/∞ poses are rejected by
/// the renderer, which then returns a black frame and an error).
pub fn pose_is_finite(pose: &Isometry3<f64>) -> bool {
    pose.translation.vector.iter().all(|c| c.is_finite())
        && pose.rotation.coords.iter().all(|c| c.is_finite())
}

impl From<gazestab_core::robot::Intrinsics> for PinholeCamera {
    /// The renderer's camera for a robot's evaluation-camera intrinsics.
    fn from(k: gazestab_core::robot::Intrinsics) -> Self {
        PinholeCamera {
            width: k.width as usize,
            height: k.height as usize,
            fx: k.fx,
            fy: k.fy,
            cx: k.cx,
            cy: k.cy,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_intrinsics() {
        let c = PinholeCamera::wide_default();
        assert_eq!((c.width, c.height), (640, 480));
        assert!((c.fx - 320.0 / 35f64.to_radians().tan()).abs() < 1e-9);
        assert_eq!(c.cx, 319.5);
        assert_eq!(c.cy, 239.5);
        assert_eq!(PinholeCamera::from_hfov(640, 480, 70.0).unwrap(), c);
    }

    #[test]
    fn invalid_intrinsics_are_errors() {
        assert!(PinholeCamera::from_hfov(0, 480, 70.0).is_err());
        assert!(PinholeCamera::from_hfov(640, 480, f64::NAN).is_err());
        assert!(PinholeCamera::from_hfov(640, 480, 180.0).is_err());
        let mut c = PinholeCamera::wide_default();
        c.fx = -1.0;
        assert!(c.validate().is_err());
    }

    #[test]
    fn optical_axes_in_world() {
        let pose = left_camera_zero_pose();
        let z = pose.rotation * Vector3::z();
        let x = pose.rotation * Vector3::x();
        let y = pose.rotation * Vector3::y();
        assert!((z - Vector3::x()).norm() < 1e-12, "optical z is world +x");
        assert!(
            (x + Vector3::y()).norm() < 1e-12,
            "optical x is world -y (right)"
        );
        assert!(
            (y + Vector3::z()).norm() < 1e-12,
            "optical y is world -z (down)"
        );
    }

    /// A point on the front wall, at a known angle, projects where the
    /// trigonometry says (independent of the matrix code path).
    #[test]
    fn point_at_known_angles_projects_by_trigonometry() {
        let c = PinholeCamera::wide_default();
        let pose = left_camera_zero_pose();
        let o = left_camera_position_zero_pose();
        let dist = 2.757; // to a wall at x = 3.0
        let (az, el) = (0.2_f64, -0.1_f64); // 0.2 rad to the left, 0.1 rad down
        let p = Point3::new(o.x + dist, o.y + dist * az.tan(), o.z + dist * el.tan());
        let (u, v, d) = c.project(&pose, &p).unwrap();
        assert!((u - (c.cx - c.fx * az.tan())).abs() < 1e-9);
        assert!((v - (c.cy - c.fy * el.tan())).abs() < 1e-9);
        assert!((d - dist).abs() < 1e-12);
    }

    /// A point on the ray through a pixel projects back to that pixel.
    #[test]
    fn ray_and_projection_are_inverse() {
        let c = PinholeCamera::wide_default();
        let pose = optical_pose(
            Point3::new(0.3, -0.2, 1.5),
            UnitQuaternion::from_euler_angles(0.05, -0.1, 0.4),
        );
        for &(u, v) in &[(0.0, 0.0), (319.5, 239.5), (639.0, 479.0), (12.25, 400.75)] {
            let p = pose * Point3::from(c.ray_camera(u, v) * 2.5);
            let (pu, pv, d) = c.project(&pose, &p).unwrap();
            assert!((pu - u).abs() < 1e-9 && (pv - v).abs() < 1e-9 && (d - 2.5).abs() < 1e-12);
        }
    }

    #[test]
    fn behind_and_nan_points_do_not_project() {
        let c = PinholeCamera::wide_default();
        assert!(c.project_camera(&Point3::new(0.0, 0.0, -1.0)).is_none());
        assert!(c.project_camera(&Point3::new(f64::NAN, 0.0, 1.0)).is_none());
        assert!(c.project_camera(&Point3::new(0.0, 0.0, f64::NAN)).is_none());
    }
}
