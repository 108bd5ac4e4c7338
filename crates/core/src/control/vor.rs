//! The vestibulo-ocular reflex (Section II-A, eq. 1, Fig. 2A).

use super::rates::CameraRate;
use nalgebra::{UnitQuaternion, Vector3};

/// Eq. (1): counter-rotate the eyes against the head rotation, `q̇_eye = −k_vor·ω_head`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Vor {
    /// Gain `k_vor` (paper: 1).
    pub gain: f64,
}

impl Vor {
    /// Desired camera angular velocity `(ω_x, ω_y)` in the camera frame (rad/s) for a head
    /// rate `omega_imu` measured in the IMU frame; `camera_from_imu` rotates IMU-frame vectors
    /// into the camera frame. Yaw (about the IMU's z) maps to the camera's horizontal rotation
    /// and pitch to its vertical one, as eq. (1) pairs `[ω_z, ω_y]` with `[q̇_yaw, q̇_pitch]`.
    pub fn camera_rate(
        &self,
        omega_imu: &Vector3<f64>,
        camera_from_imu: &UnitQuaternion<f64>,
    ) -> CameraRate {
        let w = camera_from_imu * omega_imu * (-self.gain);
        CameraRate { x: w.x, y: w.y }
    }
}
