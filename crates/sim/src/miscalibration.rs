//! Miscalibration: the simulated (true) robot differs from the head configuration the
//! controller is given, by a scenario's `[miscalibration]` table (issue #20). The keys are
//! those of a head configuration's `[calibration]` table
//! ([`gazestab_core::calibration::SensorErrorsFile`]) plus `focal_length_factor`:
//!
//! ```toml
//! [miscalibration]
//! imu_rotation_axis = [1.0, 1.0, 0.5]   # IMU link frame; the sensor frame is rotated
//! imu_rotation_deg = 10.0
//! gyro_bias = [0.01, -0.005, 0.003]     # rad/s, sensor frame (added to the gyro's own)
//! gyro_scale = [1.03, 0.98, 1.01]
//! gyro_time_offset_s = 0.008            # stamp − true measurement time (s)
//! camera_time_offset_s = 0.040          # frame stamp − true capture time (s)
//! focal_length_factor = 1.15            # true focal length / configured
//! camera_roll_deg = 2.0                 # about the optical axis
//! [miscalibration.encoder_offset]       # measured − true (rad), by joint name
//! Neck_1_Pitch = 0.01
//! ```
//!
//! How the world and sensors apply them (the controller keeps its head configuration):
//! - gyro: the true IMU rate `ω` (link frame) is read as `S·R_mᵀ·ω + b` before the gyro
//!   model's own noise, bias and saturation; its samples are stamped `δ_g` after the
//!   measurement and, for `δ_g > 0`, delivered `δ_g` later too (a stamp never precedes the
//!   arrival by more than it did without the error);
//! - camera: the slip source's true image-centre rate `p` reaches the controller as
//!   `k·(f_world/f_controller)·Rot(−ρ)·p` (the flow is measured in pixels of the true focal
//!   length `k·f_world` and converted with the controller's focal length), its frame times
//!   shifted by `δ_c` (and, for `δ_c > 0`, delivered `δ_c` later); the evaluation (eq. 9)
//!   still sees the true camera. The rendered image keeps the configured field of view: the
//!   focal-length error acts on the slip's conversion only, and the roll on the slip's
//!   axes only (the index's φ_rmse does not depend on the image axes);
//! - encoders: each reads `q + o` (before quantisation).

use gazestab_core::calibration::{rotate_rate, HeadCalibration};
use gazestab_core::control::{ImageRate, SlipSample};
use nalgebra::Vector3;

/// The sensor errors of a simulated robot, ready to apply.
#[derive(Debug, Clone, PartialEq)]
pub struct Miscalibration {
    /// The errors as the scenario gives them.
    pub errors: HeadCalibration,
    /// Encoder offsets in `q` order.
    pub encoder_offsets: Vec<f64>,
    /// `k·f_world/f_controller`: the slip's scale.
    pub slip_scale: f64,
}

impl Miscalibration {
    /// The errors `errors` on a robot of `nq` joints whose offsets are already in `q` order.
    pub fn new(errors: HeadCalibration, encoder_offsets: Vec<f64>) -> Miscalibration {
        let slip_scale = errors.focal_length_factor;
        Miscalibration {
            errors,
            encoder_offsets,
            slip_scale,
        }
    }

    /// Sets the controller's focal length against the world's (the slip is converted with
    /// the controller's).
    pub fn set_focal_lengths(&mut self, f_world: f64, f_controller: f64) {
        let ratio = f_world / f_controller;
        self.slip_scale = self.errors.focal_length_factor
            * if ratio.is_finite() && ratio > 0.0 {
                ratio
            } else {
                1.0
            };
    }

    /// The gyro's reading of the true rate `omega` (IMU link frame), before its own noise.
    pub fn gyro(&self, omega: &Vector3<f64>) -> Vector3<f64> {
        let e = &self.errors;
        (e.imu_rotation.inverse() * omega).component_mul(&e.gyro_scale) + e.gyro_bias
    }

    /// The slip the controller receives for the true `rate`.
    pub fn slip_rate(&self, rate: ImageRate) -> ImageRate {
        let r = rotate_rate(rate, -self.errors.camera_roll_rad);
        ImageRate::new(self.slip_scale * r.u, self.slip_scale * r.v)
    }

    /// A slip sample with its stamps shifted by the camera offset.
    pub fn slip_stamps(&self, s: SlipSample) -> SlipSample {
        let d = self.errors.camera_time_offset_s;
        SlipSample {
            t_prev: s.t_prev + d,
            t_next: s.t_next + d,
            ..s
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use gazestab_core::calibration::SensorCorrection;
    use nalgebra::{Unit, UnitQuaternion};

    #[test]
    fn the_head_calibration_of_the_truth_undoes_it() {
        let errors = HeadCalibration {
            imu_rotation: UnitQuaternion::from_axis_angle(
                &Unit::new_normalize(Vector3::new(1.0, 1.0, 0.5)),
                0.17,
            ),
            gyro_bias: Vector3::new(0.01, 0.0, -0.02),
            gyro_scale: Vector3::new(1.1, 1.0, 0.9),
            camera_roll_rad: 0.05,
            camera_time_offset_s: 0.04,
            focal_length_factor: 1.15,
            ..HeadCalibration::default()
        };
        let mut m = Miscalibration::new(errors.clone(), vec![]);
        // The controller given the true focal length: the scale is 1.
        m.set_focal_lengths(500.0, 575.0);
        assert!((m.slip_scale - 1.0).abs() < 1e-12);
        let corr = SensorCorrection::new(&errors, vec![]);
        let w = Vector3::new(0.2, -0.4, 0.1);
        let g = corr.gyro(gazestab_core::control::GyroSample {
            t: 0.0,
            omega: m.gyro(&w),
        });
        assert!((g.omega - w).norm() < 1e-12);
        let p = ImageRate::new(0.3, 0.1);
        let s = SlipSample {
            t_prev: 0.0,
            t_next: 0.033,
            rate: m.slip_rate(p),
            confidence: 1.0,
            window_mean: None,
        };
        let c = corr.slip(m.slip_stamps(s));
        assert!((c.rate.u - p.u).abs() < 1e-12 && (c.t_next - 0.033).abs() < 1e-12);
    }
}
