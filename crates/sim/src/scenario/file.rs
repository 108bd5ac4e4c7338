//! The scenario file's schema as written (serde), before any check: unknown keys are
//! refused here, values are checked by [`super::check`].

use crate::faults::FaultFile;
use crate::sensors::SensorParams;
use crate::servo::DEFAULT_TAU_S;
use gazestab_core::control::ControllerConfig;
use serde::Deserialize;
use std::collections::BTreeMap;

/// A scenario file.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct ScenarioFile {
    pub(super) name: String,
    #[serde(default)]
    pub(super) description: String,
    #[serde(default = "default_robot")]
    pub(super) robot: String,
    #[serde(default = "default_duration")]
    pub(super) duration_s: f64,
    #[serde(default)]
    pub(super) seed: u64,
    #[serde(default)]
    pub(super) fixation_point: Option<[f64; 3]>,
    #[serde(default)]
    pub(super) scene: SceneFile,
    #[serde(default = "default_control_rate")]
    pub(super) control_rate_hz: f64,
    #[serde(default = "default_tau")]
    pub(super) servo_tau_s: f64,
    #[serde(default = "default_true")]
    pub(super) aim_eyes: bool,
    #[serde(default)]
    pub(super) initial_q: BTreeMap<String, f64>,
    #[serde(default)]
    pub(super) joint_perturbation: Vec<JointPerturbationFile>,
    #[serde(default)]
    pub(super) target_perturbation: TargetPerturbationFile,
    #[serde(default)]
    pub(super) gaze_shift: Vec<GazeShiftFile>,
    #[serde(default)]
    pub(super) fault: Vec<FaultFile>,
    #[serde(default)]
    pub(super) sensors: SensorParams,
    #[serde(default)]
    pub(super) controller: ControllerConfig,
    #[serde(default)]
    pub(super) miscalibration: Option<gazestab_core::calibration::SensorErrorsFile>,
    #[serde(default)]
    pub(super) self_motion: Option<String>,
}

fn default_robot() -> String {
    "armar3".into()
}
fn default_duration() -> f64 {
    30.0
}
fn default_control_rate() -> f64 {
    100.0
}
fn default_tau() -> f64 {
    DEFAULT_TAU_S
}
fn default_true() -> bool {
    true
}

/// A `sinusoid = { … }` signal.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct SinusoidFile {
    pub(super) amplitude: f64,
    pub(super) frequency_hz: f64,
    #[serde(default)]
    pub(super) phase_rad: f64,
    #[serde(default)]
    pub(super) offset: f64,
}

/// A signal: a sinusoid or a CSV trajectory.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct SignalFile {
    pub(super) sinusoid: Option<SinusoidFile>,
    pub(super) csv: Option<String>,
}

/// A `[[joint_perturbation]]` table.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct JointPerturbationFile {
    pub(super) joint: String,
    #[serde(default)]
    pub(super) about: super::About,
    pub(super) sinusoid: Option<SinusoidFile>,
    pub(super) csv: Option<String>,
}

/// The `[target_perturbation]` table.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct TargetPerturbationFile {
    pub(super) horizontal: Option<SignalFile>,
    pub(super) vertical: Option<SignalFile>,
}

/// A `[[gaze_shift]]` table.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct GazeShiftFile {
    pub(super) t_s: f64,
    pub(super) point: Option<[f64; 3]>,
    pub(super) tv_offset_m: Option<[f64; 2]>,
}

/// The `[scene]` table.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct SceneFile {
    #[serde(default)]
    pub(super) placement: super::Placement,
    pub(super) tv_distance_m: Option<f64>,
    pub(super) chessboard_square_m: Option<f64>,
}
