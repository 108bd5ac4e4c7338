//! The head configuration file (TOML): which URDF, and the role of each of its parts.

use serde::Deserialize;
use std::collections::BTreeMap;

/// The head configuration as written in the TOML file (see `robots/armar3/head.toml`).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HeadFile {
    /// Robot name shown in reports.
    pub name: String,
    /// Path of the URDF, relative to the configuration file.
    pub urdf: String,
    /// Roles of the joints.
    pub joints: JointsSection,
    /// The evaluation (stabilized) camera.
    pub camera: CameraSection,
    /// The inertial measurement unit.
    pub imu: ImuSection,
    /// Servo limits beyond the URDF's.
    #[serde(default)]
    pub limits: LimitsSection,
    /// The sensors' calibration (`gazestab calibrate` writes it; see
    /// [`crate::calibration::SensorErrorsFile`] for the keys).
    pub calibration: Option<crate::calibration::SensorErrorsFile>,
}

/// `[joints]`: joint names by role.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointsSection {
    /// Joints moved by perturbations the controllers never measure (e.g. a pushed base).
    #[serde(default)]
    pub unknown_perturbation: Vec<String>,
    /// Joints moved by the robot's own, measured motion (encoders), not driven by the head.
    #[serde(default)]
    pub known_perturbation: Vec<String>,
    /// Neck joints, base to head.
    pub neck: Vec<String>,
    /// Common eye tilt of the stabilized eye.
    pub eye_tilt: String,
    /// Pan of the stabilized (evaluation) eye.
    pub eye_pan: String,
    /// Pans driven with the stabilized eye's pan velocity (version).
    #[serde(default)]
    pub eye_pan_follower: Vec<String>,
    /// Joints the controllers drive; every other neck or eye joint is held still.
    pub controlled: Vec<String>,
}

/// `[camera]`: the evaluation camera's optical frame and pinhole intrinsics.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraSection {
    /// Link of the optical frame (z forward, x right, y down).
    pub link: String,
    /// Image width (px).
    pub width: u32,
    /// Image height (px).
    pub height: u32,
    /// Horizontal field of view (degrees); used when `fx` is not given.
    pub hfov_deg: Option<f64>,
    /// Focal lengths and principal point (px); default square pixels, centred.
    pub fx: Option<f64>,
    /// Vertical focal length (px); defaults to `fx`.
    pub fy: Option<f64>,
    /// Principal point x (px); defaults to `(width − 1)/2`.
    pub cx: Option<f64>,
    /// Principal point y (px); defaults to `(height − 1)/2`.
    pub cy: Option<f64>,
    /// Frame rate (Hz).
    pub rate_hz: f64,
}

/// `[imu]`: the gyroscope's link and rate.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ImuSection {
    /// Link whose frame the gyro reads in.
    pub link: String,
    /// Sample rate (Hz).
    pub rate_hz: f64,
}

/// `[limits]`: acceleration limits (and optional velocity overrides) per joint.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LimitsSection {
    /// Acceleration limit of joints not listed (rad/s² or m/s²).
    #[serde(default = "default_acceleration")]
    pub acceleration_default: f64,
    /// Per-joint acceleration limits.
    #[serde(default)]
    pub acceleration: BTreeMap<String, f64>,
    /// Per-joint velocity limits replacing the URDF's.
    #[serde(default)]
    pub velocity: BTreeMap<String, f64>,
}

impl Default for LimitsSection {
    fn default() -> Self {
        LimitsSection {
            acceleration_default: default_acceleration(),
            acceleration: BTreeMap::new(),
            velocity: BTreeMap::new(),
        }
    }
}

fn default_acceleration() -> f64 {
    20.0
}
