//! Sensor models of the simulated robot: joint encoders, the head gyroscope and the camera's
//! timing (SPEC §4). Every parameter has a documented default, the same for every method,
//! and can be overridden in a scenario's `[sensors]` table:
//!
//! ```toml
//! [sensors.encoder]
//! resolution_rad = 1.534e-5        # 4096 counts/rev before a 100:1 gear
//! velocity = "difference"          # or "servo"
//! [sensors.gyro]
//! rate_hz = 100.0                  # default: the robot's imu.rate_hz
//! noise_density = 1.745e-4         # rad/s/√Hz (0.01 °/s/√Hz)
//! bias_random_walk = 4.0e-5        # rad/s/√s
//! initial_bias_std = 8.73e-4       # rad/s (0.05 °/s)
//! delay_s = 0.01
//! range = 7.85                     # rad/s (±450 °/s)
//! [sensors.camera]
//! rate_hz = 30.0                   # default: the robot's camera.rate_hz
//! exposure_s = 0.008
//! subframes = 1
//! processing_latency_s = 0.025
//! noise_std = 0.0                  # grey levels of read noise on rendered frames
//! ```
//!
//! No noise is added to the retinal slip: the optical flow's own errors are its noise (and,
//! with `noise_std`, the frames' read noise that the flow sees; [`image_noise`]).

pub mod camera;
pub mod encoder;
pub mod gyro;
pub mod image_noise;

pub use camera::{
    CameraClock, CameraParams, CaptureRequest, FrameInfo, GeometricSlip, NearestView, NoSlip,
    SlipEstimate, SlipPipeline, SlipSource,
};
pub use encoder::{EncoderParams, EncoderVelocity, Encoders};
pub use gyro::{Gyro, GyroParams};
pub use image_noise::ImageNoise;

use serde::Deserialize;

/// The `[sensors]` table of a scenario: every sensor's parameters.
#[derive(Debug, Clone, Copy, PartialEq, Default, Deserialize, serde::Serialize)]
#[serde(default, deny_unknown_fields)]
pub struct SensorParams {
    /// Joint encoders.
    pub encoder: EncoderParams,
    /// Head gyroscope.
    pub gyro: GyroParams,
    /// Evaluation camera timing.
    pub camera: CameraParams,
}

impl SensorParams {
    /// The first impossible value, as `(key under [sensors], problem)`.
    pub fn check(&self) -> Result<(), (String, String)> {
        self.encoder
            .check()
            .map_err(|(k, p)| (format!("encoder.{k}"), p))?;
        self.gyro
            .check()
            .map_err(|(k, p)| (format!("gyro.{k}"), p))?;
        self.camera
            .check()
            .map_err(|(k, p)| (format!("camera.{k}"), p))
    }
}

/// `Err((key, problem))` unless `v` is finite and ≥ 0.
pub(crate) fn non_negative(key: &str, v: f64, unit: &str) -> Result<(), (String, String)> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err((key.into(), format!("{v} {unit} must be finite and ≥ 0")))
    }
}

/// `Err((key, problem))` unless `v` is finite and > 0.
pub(crate) fn positive(key: &str, v: f64, unit: &str) -> Result<(), (String, String)> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err((key.into(), format!("{v} {unit} must be finite and > 0")))
    }
}
