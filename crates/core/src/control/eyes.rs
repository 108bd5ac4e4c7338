//! From a desired camera angular velocity to the two eye joints (tilt, pan).
//!
//! Eqs. (1) and (2) of the paper write the reflexes directly in eye-joint coordinates, with
//! sign conventions of ARMAR-III. To work for any head, we express both reflexes as a
//! desired angular velocity of the camera in its own frame and solve for the tilt and pan
//! velocities that produce its horizontal (about camera y) and vertical (about camera x)
//! components, from the joints' current axes. At ARMAR-III's zero pose this is exactly
//! eqs. (1)–(2) up to the joints' signs.

use super::rates::{CameraRate, EyeRates};
use crate::kinematics::Data;
use crate::robot::Robot;
use nalgebra::{Matrix2, Vector2, Vector3};

/// The 2×2 map from `[q̇_tilt, q̇_pan]` to the camera's `[ω_x, ω_y]` (camera frame).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EyeMap {
    a: Matrix2<f64>,
    inv: Option<Matrix2<f64>>,
}

impl EyeMap {
    /// Builds the map from the joint axes in `data` (a forward pass at the current state).
    pub fn new(robot: &Robot, data: &Data) -> EyeMap {
        let r = data.link_pose[robot.camera_link].rotation;
        let axis = |qi: usize| -> Vector3<f64> {
            let ji = robot.model.q_joints[qi];
            r.inverse_transform_vector(&data.joint_axis[ji])
        };
        let t = axis(robot.eye_tilt);
        let p = axis(robot.eye_pan);
        let a = Matrix2::new(t.x, p.x, t.y, p.y);
        let inv = if a.determinant().abs() > 1e-6 {
            a.try_inverse()
        } else {
            None
        };
        EyeMap { a, inv }
    }

    /// Tilt and pan velocities giving the camera rates `(ω_x, ω_y)` (rad/s); `None` when the
    /// eye joints cannot produce them (gimbal lock).
    pub fn solve(&self, omega: CameraRate) -> Option<EyeRates> {
        let x = self.inv? * Vector2::new(omega.x, omega.y);
        Some(EyeRates {
            tilt: x[0],
            pan: x[1],
        })
    }

    /// Camera rates `(ω_x, ω_y)` produced by the eye joints' velocities.
    pub fn apply(&self, eyes: EyeRates) -> CameraRate {
        let w = self.a * Vector2::new(eyes.tilt, eyes.pan);
        CameraRate { x: w[0], y: w[1] }
    }
}
