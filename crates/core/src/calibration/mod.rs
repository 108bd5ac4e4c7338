//! Offline calibration of the forward model from the robot's own motion (issue #20): the
//! IMU's mounting rotation, the gyro's bias and per-axis scale, the gyro's and the camera's
//! time offsets, the camera's focal length and its roll about the optical axis.
//!
//! Each estimator is a pure function on samples (nalgebra only), in its own module:
//! [`rotation`] (Wahba's problem by SVD, the Kabsch solution), [`bias_scale`] (linear least
//! squares of the gyro afference on the forward model's gyro reafference), [`time_offset`]
//! (a scan of the fit's residual over the offset, refined below one step by a parabola,
//! i.e. one Gauss–Newton step on the offset), [`camera`] (least squares of measured against
//! predicted slip: a 2-D similarity, scale = focal-length factor, angle = roll) and
//! [`observability`] (the information each parameter got from the motion). [`pipeline`]
//! chains them on a recording; [`motion`] makes a self-motion that excites every axis.
//!
//! The models, with `r` the forward model's reafference computed from the encoders with the
//! head configuration, `a` what the sensor reports at its stamp `t`:
//!
//! - gyro: `a(t) = S·R_mᵀ·r(t − δ_g) + b + n`, with `R_m` the IMU sensor frame's rotation
//!   in the configured IMU link (the mounting error), `S = diag(s)` the per-axis scale,
//!   `b` the bias, `δ_g` the stamp's offset (stamp = true measurement time + `δ_g`);
//! - slip: `m = k·Rot(−ρ)·p̄`, with `p̄` the predicted slip averaged over the frame interval
//!   `[t_prev − δ_c, t_next − δ_c]`, `k = f_true / f_configured` and `ρ` the camera's roll
//!   about its optical axis (`Rot(θ)` the 2-D rotation by `θ`);
//! - encoders: `q_measured = q_true + o` (offsets; simulated, not estimated here).
//!
//! A head configuration's `[calibration]` table ([`HeadCalibration`]) holds the estimates;
//! [`SensorCorrection`] applies them to raw samples before they reach the controller.

pub mod bias_scale;
pub mod camera;
pub mod motion;
pub mod observability;
pub mod pipeline;
pub mod rotation;
pub mod time_offset;

use crate::control::{GyroSample, ImageRate, SlipSample};
use nalgebra::{Unit, UnitQuaternion, Vector3};
use serde::Deserialize;
use std::collections::BTreeMap;

/// An estimate with its standard deviation (1σ, from the fit's residual and information).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimate {
    /// The estimated value.
    pub value: f64,
    /// Its standard deviation; `f64::INFINITY` when the data carry no information on it.
    pub std: f64,
}

impl Estimate {
    /// An estimate of `value` with standard deviation `std`.
    pub fn new(value: f64, std: f64) -> Estimate {
        Estimate { value, std }
    }

    /// True if the standard deviation is finite and at most `tolerance`.
    pub fn is_confident(&self, tolerance: f64) -> bool {
        self.value.is_finite() && self.std.is_finite() && self.std <= tolerance
    }
}

/// The sensor errors of a head, as written in a head configuration's `[calibration]` table
/// and a scenario's `[miscalibration]` table (see [`HeadCalibration`] for the meaning):
///
/// ```toml
/// imu_rotation_axis = [1.0, 1.0, 0.5]   # any non-zero vector (IMU link frame)
/// imu_rotation_deg = 10.0
/// gyro_bias = [0.01, -0.005, 0.003]     # rad/s, sensor frame
/// gyro_scale = [1.03, 0.98, 1.0]        # per sensor axis
/// gyro_time_offset_s = 0.0              # stamp − true measurement time
/// camera_time_offset_s = 0.040
/// camera_roll_deg = 2.0                 # about the optical axis (z forward)
/// focal_length_factor = 1.15            # scenario only: true focal length / configured
/// [encoder_offset]                      # rad (or m), measured − true, by joint name
/// Neck_1_Pitch = 0.01
/// ```
#[derive(Debug, Clone, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SensorErrorsFile {
    /// Axis of the IMU mounting rotation (IMU link frame); needs `imu_rotation_deg`.
    pub imu_rotation_axis: Option<[f64; 3]>,
    /// Angle of the IMU mounting rotation (degrees).
    pub imu_rotation_deg: Option<f64>,
    /// Gyro bias (rad/s, sensor frame).
    pub gyro_bias: Option<[f64; 3]>,
    /// Gyro scale per sensor axis.
    pub gyro_scale: Option<[f64; 3]>,
    /// Gyro stamp minus true measurement time (s).
    pub gyro_time_offset_s: Option<f64>,
    /// Camera frame stamp minus true capture time (s).
    pub camera_time_offset_s: Option<f64>,
    /// Camera roll about its optical axis (degrees).
    pub camera_roll_deg: Option<f64>,
    /// True focal length over the configured one (scenarios only).
    pub focal_length_factor: Option<f64>,
    /// Encoder offsets (measured − true) by joint name (rad or m).
    #[serde(default)]
    pub encoder_offset: BTreeMap<String, f64>,
}

/// Largest time offset (s) accepted in a configuration: half a second.
pub const MAX_TIME_OFFSET_S: f64 = 0.5;

/// The sensor errors of a head (a head configuration's `[calibration]`: what calibration
/// found; a scenario's `[miscalibration]`: the simulated truth). Identity by default.
#[derive(Debug, Clone, PartialEq)]
pub struct HeadCalibration {
    /// Rotation of the gyro's sensor frame in the configured IMU link frame (`R_m`):
    /// a vector `v` of the link frame reads `R_mᵀ·v` in the sensor frame.
    pub imu_rotation: UnitQuaternion<f64>,
    /// Gyro bias `b` (rad/s, sensor frame).
    pub gyro_bias: Vector3<f64>,
    /// Gyro scale `s` per sensor axis.
    pub gyro_scale: Vector3<f64>,
    /// Gyro stamp − true measurement time `δ_g` (s).
    pub gyro_time_offset_s: f64,
    /// Camera frame stamp − true capture time `δ_c` (s).
    pub camera_time_offset_s: f64,
    /// Camera roll about its optical axis `ρ` (rad).
    pub camera_roll_rad: f64,
    /// True focal length / configured focal length `k` (1 in a head configuration, whose
    /// `camera.fx` is the focal length itself).
    pub focal_length_factor: f64,
    /// Encoder offsets (measured − true) by joint name (rad or m), as written.
    pub encoder_offsets: Vec<(String, f64)>,
}

impl Default for HeadCalibration {
    fn default() -> Self {
        HeadCalibration {
            imu_rotation: UnitQuaternion::identity(),
            gyro_bias: Vector3::zeros(),
            gyro_scale: Vector3::repeat(1.0),
            gyro_time_offset_s: 0.0,
            camera_time_offset_s: 0.0,
            camera_roll_rad: 0.0,
            focal_length_factor: 1.0,
            encoder_offsets: Vec::new(),
        }
    }
}

impl HeadCalibration {
    /// True if every parameter is the identity.
    pub fn is_identity(&self) -> bool {
        *self == HeadCalibration::default()
    }

    /// One line naming every parameter that is not the identity (for logs), or `identity`.
    pub fn summary(&self) -> String {
        let d = HeadCalibration::default();
        let v = |x: &Vector3<f64>| format!("({:.3e}, {:.3e}, {:.3e})", x.x, x.y, x.z);
        let mut parts = Vec::new();
        if self.imu_rotation != d.imu_rotation {
            parts.push(format!(
                "IMU rotation {:.3}°",
                self.imu_rotation.angle().to_degrees()
            ));
        }
        if self.gyro_bias != d.gyro_bias {
            parts.push(format!("gyro bias {} rad/s", v(&self.gyro_bias)));
        }
        if self.gyro_scale != d.gyro_scale {
            parts.push(format!("gyro scale {}", v(&self.gyro_scale)));
        }
        if self.gyro_time_offset_s != 0.0 {
            parts.push(format!(
                "gyro time offset {:.2} ms",
                1e3 * self.gyro_time_offset_s
            ));
        }
        if self.camera_time_offset_s != 0.0 {
            parts.push(format!(
                "camera time offset {:.2} ms",
                1e3 * self.camera_time_offset_s
            ));
        }
        if self.camera_roll_rad != 0.0 {
            parts.push(format!(
                "camera roll {:.3}°",
                self.camera_roll_rad.to_degrees()
            ));
        }
        if self.focal_length_factor != 1.0 {
            parts.push(format!(
                "focal-length factor {} (the head's camera.fx is used as it is)",
                self.focal_length_factor
            ));
        }
        for (name, o) in &self.encoder_offsets {
            parts.push(format!("encoder offset {name} {o}"));
        }
        if parts.is_empty() {
            "identity".to_string()
        } else {
            parts.join(", ")
        }
    }

    /// Checks a `[calibration]`/`[miscalibration]` table: every value finite and plausible
    /// (rotation below 90°, scales in (0.5, 2), focal-length factor in (0.5, 2), time
    /// offsets within ±[`MAX_TIME_OFFSET_S`], roll below 45°, biases below 1 rad/s, encoder
    /// offsets below 0.5 rad). Errors are `(key, problem)`; joint names are not checked here.
    pub fn from_file(f: &SensorErrorsFile) -> Result<HeadCalibration, (String, String)> {
        let finite = |key: &str, v: f64| -> Result<f64, (String, String)> {
            if v.is_finite() {
                Ok(v)
            } else {
                Err((key.to_string(), format!("{v} is not a finite number")))
            }
        };
        let within = |key: &str, v: f64, lo: f64, hi: f64, what: &str| {
            let v = finite(key, v)?;
            if v > lo && v < hi {
                Ok(v)
            } else {
                Err((
                    key.to_string(),
                    format!("{v} is implausible: {what} must lie in ({lo}, {hi})"),
                ))
            }
        };
        let mut c = HeadCalibration::default();
        match (f.imu_rotation_axis, f.imu_rotation_deg) {
            (None, None) => {}
            (Some(_), None) => {
                return Err((
                    "imu_rotation_deg".into(),
                    "missing: imu_rotation_axis needs an angle".into(),
                ))
            }
            (axis, Some(deg)) => {
                let deg = within("imu_rotation_deg", deg, -90.0, 90.0, "the angle (degrees)")?;
                let a = axis.unwrap_or([0.0, 0.0, 1.0]);
                let v = Vector3::new(
                    finite("imu_rotation_axis", a[0])?,
                    finite("imu_rotation_axis", a[1])?,
                    finite("imu_rotation_axis", a[2])?,
                );
                if deg != 0.0 {
                    let Some(axis) = Unit::try_new(v, 1e-12) else {
                        return Err((
                            "imu_rotation_axis".into(),
                            format!("{a:?} has no direction (zero length)"),
                        ));
                    };
                    c.imu_rotation = UnitQuaternion::from_axis_angle(&axis, deg.to_radians());
                }
            }
        }
        if let Some(b) = f.gyro_bias {
            for (i, v) in b.iter().enumerate() {
                c.gyro_bias[i] =
                    within(&format!("gyro_bias[{i}]"), *v, -1.0, 1.0, "a bias (rad/s)")?;
            }
        }
        if let Some(s) = f.gyro_scale {
            for (i, v) in s.iter().enumerate() {
                c.gyro_scale[i] = within(&format!("gyro_scale[{i}]"), *v, 0.5, 2.0, "a scale")?;
            }
        }
        let m = MAX_TIME_OFFSET_S;
        if let Some(v) = f.gyro_time_offset_s {
            c.gyro_time_offset_s = within("gyro_time_offset_s", v, -m, m, "an offset (s)")?;
        }
        if let Some(v) = f.camera_time_offset_s {
            c.camera_time_offset_s = within("camera_time_offset_s", v, -m, m, "an offset (s)")?;
        }
        if let Some(v) = f.camera_roll_deg {
            c.camera_roll_rad =
                within("camera_roll_deg", v, -45.0, 45.0, "a roll (degrees)")?.to_radians();
        }
        if let Some(v) = f.focal_length_factor {
            c.focal_length_factor = within("focal_length_factor", v, 0.5, 2.0, "the factor")?;
        }
        for (name, v) in &f.encoder_offset {
            let key = format!("encoder_offset.{name}");
            c.encoder_offsets.push((
                name.clone(),
                within(&key, *v, -0.5, 0.5, "an offset (rad)")?,
            ));
        }
        Ok(c)
    }

    /// The table as TOML text (the keys of [`SensorErrorsFile`], without a header); the
    /// focal-length factor is left out when it is 1.
    pub fn to_toml(&self) -> String {
        let (axis, angle) = match self.imu_rotation.axis_angle() {
            Some((a, angle)) => (a.into_inner(), angle.to_degrees()),
            None => (Vector3::z(), 0.0),
        };
        let v3 = |v: &Vector3<f64>| format!("[{:.9}, {:.9}, {:.9}]", v.x, v.y, v.z);
        let mut s = format!(
            "imu_rotation_axis = {}\nimu_rotation_deg = {angle:.6}\ngyro_bias = {}\ngyro_scale = {}\n\
             gyro_time_offset_s = {:.6}\ncamera_time_offset_s = {:.6}\ncamera_roll_deg = {:.6}\n",
            v3(&axis),
            v3(&self.gyro_bias),
            v3(&self.gyro_scale),
            self.gyro_time_offset_s,
            self.camera_time_offset_s,
            self.camera_roll_rad.to_degrees(),
        );
        if self.focal_length_factor != 1.0 {
            s.push_str(&format!(
                "focal_length_factor = {:.6}\n",
                self.focal_length_factor
            ));
        }
        if !self.encoder_offsets.is_empty() {
            s.push_str("[encoder_offset]\n");
            for (n, v) in &self.encoder_offsets {
                s.push_str(&format!("{n} = {v:.9}\n"));
            }
        }
        s
    }
}

/// 2-D rotation of an image-centre rate by `angle` (rad): `Rot(angle)·(u, v)`.
pub fn rotate_rate(r: ImageRate, angle: f64) -> ImageRate {
    let (s, c) = angle.sin_cos();
    ImageRate {
        u: c * r.u - s * r.v,
        v: s * r.u + c * r.v,
    }
}

/// A head's [`HeadCalibration`] applied to raw samples, in `q` order for the encoders:
/// the inverse of the error model of the module documentation. Allocation-free after
/// construction; non-finite input stays non-finite (the controller flags it).
#[derive(Debug, Clone)]
pub struct SensorCorrection {
    rotation: UnitQuaternion<f64>,
    bias: Vector3<f64>,
    inv_scale: Vector3<f64>,
    gyro_offset: f64,
    camera_offset: f64,
    roll: f64,
    encoder_offsets: Vec<f64>,
    identity: bool,
}

impl SensorCorrection {
    /// The correction for a head whose encoders' offsets are `encoder_offsets` (`q` order).
    pub fn new(c: &HeadCalibration, encoder_offsets: Vec<f64>) -> SensorCorrection {
        SensorCorrection {
            rotation: c.imu_rotation,
            bias: c.gyro_bias,
            inv_scale: c.gyro_scale.map(|s| 1.0 / s),
            gyro_offset: c.gyro_time_offset_s,
            camera_offset: c.camera_time_offset_s,
            roll: c.camera_roll_rad,
            identity: c.is_identity(),
            encoder_offsets,
        }
    }

    /// True if it changes nothing.
    pub fn is_identity(&self) -> bool {
        self.identity
    }

    /// `ω = R_m·S⁻¹·(a − b)`, stamped `t − δ_g`.
    pub fn gyro(&self, g: GyroSample) -> GyroSample {
        GyroSample {
            t: g.t - self.gyro_offset,
            omega: self.rotation * (g.omega - self.bias).component_mul(&self.inv_scale),
        }
    }

    /// `rate = Rot(ρ)·m`, frame times shifted by `−δ_c`.
    pub fn slip(&self, s: SlipSample) -> SlipSample {
        SlipSample {
            t_prev: s.t_prev - self.camera_offset,
            t_next: s.t_next - self.camera_offset,
            rate: rotate_rate(s.rate, self.roll),
            confidence: s.confidence,
            window_mean: s.window_mean.map(|m| rotate_rate(m, self.roll)),
        }
    }

    /// `q ← q − o` in place (extra entries on either side are left alone).
    pub fn encoders(&self, q: &mut [f64]) {
        for (x, o) in q.iter_mut().zip(&self.encoder_offsets) {
            *x -= o;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_round_trips_and_bad_values_name_their_key() {
        let text = "imu_rotation_axis = [1.0, 1.0, 0.5]\nimu_rotation_deg = 10.0\n\
                    gyro_bias = [0.01, -0.005, 0.003]\ngyro_scale = [1.03, 0.98, 1.0]\n\
                    camera_time_offset_s = 0.04\ncamera_roll_deg = 2.0\n\
                    focal_length_factor = 1.15\n[encoder_offset]\nNeck = 0.01\n";
        let f: SensorErrorsFile = toml::from_str(text).unwrap();
        let c = HeadCalibration::from_file(&f).unwrap();
        assert!((c.imu_rotation.angle().to_degrees() - 10.0).abs() < 1e-9);
        let back: SensorErrorsFile = toml::from_str(&c.to_toml()).unwrap();
        let c2 = HeadCalibration::from_file(&back).unwrap();
        assert!(c.imu_rotation.angle_to(&c2.imu_rotation) < 1e-8);
        assert!((c2.focal_length_factor - 1.15).abs() < 1e-9);
        assert_eq!(c2.encoder_offsets, vec![("Neck".to_string(), 0.01)]);
        for (bad, key) in [
            ("gyro_scale = [1.0, 3.0, 1.0]", "gyro_scale[1]"),
            ("camera_time_offset_s = nan", "camera_time_offset_s"),
            (
                "imu_rotation_axis = [0.0, 0.0, 0.0]\nimu_rotation_deg = 5.0",
                "imu_rotation_axis",
            ),
            ("imu_rotation_axis = [0.0, 0.0, 1.0]", "imu_rotation_deg"),
            ("[encoder_offset]\nx = 2.0", "encoder_offset.x"),
        ] {
            let f: SensorErrorsFile = toml::from_str(bad).unwrap();
            assert_eq!(HeadCalibration::from_file(&f).unwrap_err().0, key, "{bad}");
        }
    }

    #[test]
    fn correction_inverts_the_error_model() {
        let c = HeadCalibration {
            imu_rotation: UnitQuaternion::from_euler_angles(0.1, -0.05, 0.2),
            gyro_bias: Vector3::new(0.01, -0.02, 0.003),
            gyro_scale: Vector3::new(1.05, 0.97, 1.0),
            gyro_time_offset_s: 0.007,
            camera_time_offset_s: 0.04,
            camera_roll_rad: 0.03,
            ..HeadCalibration::default()
        };
        let corr = SensorCorrection::new(&c, vec![0.01, 0.0]);
        let w = Vector3::new(0.3, -0.2, 0.5);
        let raw = (c.imu_rotation.inverse() * w).component_mul(&c.gyro_scale) + c.gyro_bias;
        let g = corr.gyro(GyroSample {
            t: 1.007,
            omega: raw,
        });
        assert!((g.omega - w).norm() < 1e-12 && (g.t - 1.0).abs() < 1e-12);
        let p = ImageRate::new(0.2, -0.1);
        let m = rotate_rate(p, -c.camera_roll_rad);
        let s = corr.slip(SlipSample {
            t_prev: 1.04,
            t_next: 1.07,
            rate: m,
            confidence: 1.0,
            window_mean: None,
        });
        assert!((s.rate.u - p.u).abs() < 1e-12 && (s.rate.v - p.v).abs() < 1e-12);
        assert!((s.t_prev - 1.0).abs() < 1e-12);
        let mut q = [0.51, 0.2, 0.3];
        corr.encoders(&mut q);
        assert!((q[0] - 0.5).abs() < 1e-12 && q[2] == 0.3);
    }
}
