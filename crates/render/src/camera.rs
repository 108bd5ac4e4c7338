//! The renderer's camera: the pinhole model of gazestab-core ([`PinholeCamera`], the robot's
//! [`Intrinsics`](gazestab_core::robot::Intrinsics); its conventions are documented there)
//! and camera poses.
//!
//! Camera poses are `world_from_camera` isometries of the **optical frame**: z forward
//! (along the optical axis), x right, y down (the ROS optical-frame convention,
//! `*_optical_frame`).

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion};

pub use gazestab_core::robot::{Intrinsics as PinholeCamera, MIN_DEPTH_M};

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

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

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
}
