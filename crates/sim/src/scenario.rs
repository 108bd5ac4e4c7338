//! Scenarios (paper Section IV-B, SPEC §5, and two of ours) as TOML files: built in from
//! `scenarios/*.toml`, or loaded from a path.
//!
//! ```toml
//! name = "self-robot"
//! description = "Hip yaw sinusoid, known to the controllers (paper: Self Robot)"
//! robot = "armar3"                  # built-in name or path (relative to this file)
//! duration_s = 30.0                 # default 30
//! seed = 1                          # default 0
//! fixation_point = [2.2, 0.0, 1.6]  # TV centre, world coordinates (m)
//! control_rate_hz = 100.0           # default 100; a whole number of 1 kHz world steps
//! servo_tau_s = 0.025               # default 25 ms
//! aim_eyes = true                   # default: eyes start aimed at the fixation point
//!
//! [initial_q]                       # optional start positions (rad), default 0
//! Neck_1_Pitch = 0.0
//!
//! [[joint_perturbation]]            # drives a perturbation joint's position
//! joint = "Hip_Yaw"
//! sinusoid = { amplitude = 0.48, frequency_hz = 0.125, phase_rad = 0.0, offset = 0.0 }
//! # or: csv = "hip.csv"             # time (s), value lines; relative to this file
//!
//! [target_perturbation]             # TV chessboard displacement (rad, seen from the robot)
//! horizontal = { sinusoid = { amplitude = 0.1, frequency_hz = 0.066 } }   # + = right
//! # vertical = { csv = "up.csv" }                                         # + = up
//!
//! [[gaze_shift]]                    # voluntary fixation-target change
//! t_s = 2.0
//! tv_offset_m = [0.15, 0.0]         # [right, up] on the TV plane; or point = [x, y, z]
//!
//! [sensors.gyro]                    # overrides of the sensor defaults (see sensors.rs)
//! noise_density = 1.745e-4
//! ```
//!
//! Unknown keys and impossible values are errors naming the file, the key and the problem.

use super::perturbation::{GazeShift, GazeTarget, Signal, Sinusoid, Trajectory};
use super::sensors::SensorParams;
use super::servo::DEFAULT_TAU_S;
use gazestab_core::robot::{Robot, Role};
use serde::Deserialize;
use std::collections::BTreeMap;
use std::fmt;
use std::path::{Path, PathBuf};

/// The built-in scenarios: name and TOML text.
const BUILTIN: &[(&str, &str)] = &[
    (
        "self-robot",
        include_str!("../../../scenarios/self-robot.toml"),
    ),
    (
        "external-robot",
        include_str!("../../../scenarios/external-robot.toml"),
    ),
    (
        "external-target",
        include_str!("../../../scenarios/external-target.toml"),
    ),
    (
        "gaze-shift",
        include_str!("../../../scenarios/gaze-shift.toml"),
    ),
    ("combined", include_str!("../../../scenarios/combined.toml")),
];

/// Largest visual-target angle (rad): beyond ~57° the chessboard would leave any TV.
pub const MAX_TARGET_ANGLE_RAD: f64 = 1.0;

/// A scenario that cannot be used: the file, the key (dotted path, arrays 0-based) and the
/// problem.
#[derive(Debug, Clone, PartialEq)]
pub struct ScenarioError {
    /// File name, or `<built-in NAME>`.
    pub source: String,
    /// Offending key, e.g. `joint_perturbation[0].sinusoid.frequency_hz`; empty for
    /// problems of the whole file.
    pub key: String,
    /// What is wrong.
    pub problem: String,
}

impl fmt::Display for ScenarioError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.key.is_empty() {
            write!(f, "{}: {}", self.source, self.problem)
        } else {
            write!(f, "{}: {}: {}", self.source, self.key, self.problem)
        }
    }
}

impl std::error::Error for ScenarioError {}

/// A perturbation of a joint's position (platform or hip yaw).
#[derive(Debug, Clone, PartialEq)]
pub struct JointPerturbation {
    /// Joint name in the robot's URDF; its role must be a perturbation.
    pub joint: String,
    /// Position (rad or m) as a function of time.
    pub signal: Signal,
}

/// The visual target's (TV chessboard's) displacement, as angles seen from the robot.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TargetPerturbation {
    /// Horizontal angle (rad), + = to the robot's right.
    pub horizontal: Option<Signal>,
    /// Vertical angle (rad), + = up.
    pub vertical: Option<Signal>,
}

/// A validated scenario.
#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    /// Short name.
    pub name: String,
    /// One-line description.
    pub description: String,
    /// Where it came from (file name or `<built-in NAME>`), for error messages and reports.
    pub source: String,
    /// Robot: built-in name, or path resolved against the scenario file's directory.
    pub robot: String,
    /// Duration (s), > 0.
    pub duration_s: f64,
    /// Seed of every random draw (sensor noise and bias).
    pub seed: u64,
    /// TV centre = initial fixation point, world coordinates (m).
    pub fixation_point: [f64; 3],
    /// Control (and encoder) rate (Hz).
    pub control_rate_hz: f64,
    /// Servo velocity-lag time constant τ (s).
    pub servo_tau_s: f64,
    /// Start with the evaluation eye aimed at the fixation point.
    pub aim_eyes: bool,
    /// Start positions by joint name (rad or m); others start at 0.
    pub initial_q: Vec<(String, f64)>,
    /// Joint-position perturbations.
    pub joint_perturbations: Vec<JointPerturbation>,
    /// Visual-target motion.
    pub target: TargetPerturbation,
    /// Voluntary fixation-target changes, in time order.
    pub gaze_shifts: Vec<GazeShift>,
    /// Sensor faults injected between robot and controller (`[[fault]]` tables).
    pub faults: Vec<super::faults::ScheduledFault>,
    /// Sensor parameters.
    pub sensors: SensorParams,
    /// Controller parameters for this scenario (`[controller]` table; the paper's values by
    /// default), the same for every method.
    pub controller: gazestab_core::control::ControllerConfig,
}

// ---- the file as written -------------------------------------------------------------

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ScenarioFile {
    name: String,
    #[serde(default)]
    description: String,
    #[serde(default = "default_robot")]
    robot: String,
    #[serde(default = "default_duration")]
    duration_s: f64,
    #[serde(default)]
    seed: u64,
    fixation_point: [f64; 3],
    #[serde(default = "default_control_rate")]
    control_rate_hz: f64,
    #[serde(default = "default_tau")]
    servo_tau_s: f64,
    #[serde(default = "default_true")]
    aim_eyes: bool,
    #[serde(default)]
    initial_q: BTreeMap<String, f64>,
    #[serde(default)]
    joint_perturbation: Vec<JointPerturbationFile>,
    #[serde(default)]
    target_perturbation: TargetPerturbationFile,
    #[serde(default)]
    gaze_shift: Vec<GazeShiftFile>,
    #[serde(default)]
    fault: Vec<super::faults::FaultFile>,
    #[serde(default)]
    sensors: SensorParams,
    #[serde(default)]
    controller: gazestab_core::control::ControllerConfig,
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

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct SinusoidFile {
    amplitude: f64,
    frequency_hz: f64,
    #[serde(default)]
    phase_rad: f64,
    #[serde(default)]
    offset: f64,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct SignalFile {
    sinusoid: Option<SinusoidFile>,
    csv: Option<String>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct JointPerturbationFile {
    joint: String,
    sinusoid: Option<SinusoidFile>,
    csv: Option<String>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct TargetPerturbationFile {
    horizontal: Option<SignalFile>,
    vertical: Option<SignalFile>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct GazeShiftFile {
    t_s: f64,
    point: Option<[f64; 3]>,
    tv_offset_m: Option<[f64; 2]>,
}

// ---- loading -------------------------------------------------------------------------

/// Names of the built-in scenarios.
pub fn builtin_names() -> impl Iterator<Item = &'static str> {
    BUILTIN.iter().map(|b| b.0)
}

impl Scenario {
    /// Names of the built-in scenarios.
    pub fn builtin_names() -> impl Iterator<Item = &'static str> {
        builtin_names()
    }

    /// Loads a built-in scenario by name (see [`Scenario::builtin_names`]) or a TOML file by
    /// path.
    pub fn load(name_or_path: &str) -> Result<Scenario, ScenarioError> {
        if let Some((name, text)) = BUILTIN.iter().find(|b| b.0 == name_or_path) {
            return Scenario::parse(text, &format!("<built-in {name}>"), None);
        }
        let path = Path::new(name_or_path);
        if !path.is_file() {
            let names: Vec<&str> = builtin_names().collect();
            return Err(ScenarioError {
                source: name_or_path.into(),
                key: String::new(),
                problem: format!(
                    "neither a built-in scenario ({}) nor an existing file",
                    names.join(", ")
                ),
            });
        }
        Scenario::from_file(path)
    }

    /// Reads a scenario TOML file; relative paths in it are resolved against its directory.
    pub fn from_file(path: &Path) -> Result<Scenario, ScenarioError> {
        let source = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| ScenarioError {
            source: source.clone(),
            key: String::new(),
            problem: format!("cannot read: {e}"),
        })?;
        let dir = path.parent().unwrap_or(Path::new("."));
        Scenario::parse(&text, &source, Some(dir))
    }

    /// Parses and validates scenario TOML text. `source` names it in errors; `base_dir`
    /// resolves relative CSV and robot paths (`None`: the working directory).
    pub fn parse(
        text: &str,
        source: &str,
        base_dir: Option<&Path>,
    ) -> Result<Scenario, ScenarioError> {
        let err = |key: &str, problem: String| ScenarioError {
            source: source.to_string(),
            key: key.to_string(),
            problem,
        };
        let file: ScenarioFile = toml::from_str(text).map_err(|e| {
            let line = e
                .span()
                .map(|span| text[..span.start.min(text.len())].matches('\n').count() + 1);
            match line {
                Some(l) => err("", format!("line {l}: {}", e.message().trim_end())),
                None => err("", e.message().trim_end().to_string()),
            }
        })?;
        let resolve = |p: &str| -> PathBuf {
            match base_dir {
                Some(d) if Path::new(p).is_relative() => d.join(p),
                _ => PathBuf::from(p),
            }
        };

        if file.name.trim().is_empty() {
            return Err(err("name", "must not be empty".into()));
        }
        if !(file.duration_s.is_finite() && file.duration_s > 0.0) {
            return Err(err(
                "duration_s",
                format!("{} s must be positive and finite", file.duration_s),
            ));
        }
        if file.duration_s > 86_400.0 {
            return Err(err(
                "duration_s",
                format!("{} s is more than a day", file.duration_s),
            ));
        }
        if !file.fixation_point.iter().all(|v| v.is_finite()) {
            return Err(err(
                "fixation_point",
                format!("{:?} must be finite (m)", file.fixation_point),
            ));
        }
        if !(file.control_rate_hz.is_finite() && file.control_rate_hz > 0.0) {
            return Err(err(
                "control_rate_hz",
                format!("{} Hz must be positive and finite", file.control_rate_hz),
            ));
        }
        if !(file.servo_tau_s.is_finite() && file.servo_tau_s >= 0.0) {
            return Err(err(
                "servo_tau_s",
                format!("{} s must be finite and ≥ 0", file.servo_tau_s),
            ));
        }
        for (name, &v) in &file.initial_q {
            if !v.is_finite() {
                return Err(err(
                    &format!("initial_q.{name}"),
                    format!("{v} is not finite"),
                ));
            }
        }

        let signal = |key: &str,
                      sinusoid: Option<SinusoidFile>,
                      csv: Option<String>|
         -> Result<Signal, ScenarioError> {
            match (sinusoid, csv) {
                (Some(s), None) => {
                    for (k, v) in [
                        ("amplitude", s.amplitude),
                        ("phase_rad", s.phase_rad),
                        ("offset", s.offset),
                    ] {
                        if !v.is_finite() {
                            return Err(err(
                                &format!("{key}.sinusoid.{k}"),
                                format!("{v} is not finite"),
                            ));
                        }
                    }
                    if !(s.frequency_hz.is_finite() && s.frequency_hz > 0.0) {
                        return Err(err(
                            &format!("{key}.sinusoid.frequency_hz"),
                            format!("{} Hz must be positive and finite", s.frequency_hz),
                        ));
                    }
                    Ok(Signal::Sinusoid(Sinusoid {
                        amplitude: s.amplitude,
                        frequency_hz: s.frequency_hz,
                        phase_rad: s.phase_rad,
                        offset: s.offset,
                    }))
                }
                (None, Some(path)) => Trajectory::from_csv_file(&resolve(&path))
                    .map(Signal::Trajectory)
                    .map_err(|e| err(&format!("{key}.csv"), e.to_string())),
                (Some(_), Some(_)) => Err(err(key, "give either sinusoid or csv, not both".into())),
                (None, None) => Err(err(key, "give a sinusoid or a csv trajectory".into())),
            }
        };

        let mut joint_perturbations = Vec::new();
        for (i, jp) in file.joint_perturbation.into_iter().enumerate() {
            let key = format!("joint_perturbation[{i}]");
            if joint_perturbations
                .iter()
                .any(|p: &JointPerturbation| p.joint == jp.joint)
            {
                return Err(err(
                    &format!("{key}.joint"),
                    format!("joint '{}' is perturbed twice", jp.joint),
                ));
            }
            let signal = signal(&key, jp.sinusoid, jp.csv)?;
            joint_perturbations.push(JointPerturbation {
                joint: jp.joint,
                signal,
            });
        }

        let mut target = TargetPerturbation::default();
        let tp = file.target_perturbation;
        for (axis, spec, slot) in [
            ("horizontal", tp.horizontal, &mut target.horizontal),
            ("vertical", tp.vertical, &mut target.vertical),
        ] {
            if let Some(s) = spec {
                let key = format!("target_perturbation.{axis}");
                let sig = signal(&key, s.sinusoid, s.csv)?;
                if sig.max_abs_value() >= MAX_TARGET_ANGLE_RAD {
                    return Err(err(
                        &key,
                        format!(
                            "the target angle reaches {:.3} rad; it must stay below {MAX_TARGET_ANGLE_RAD} rad",
                            sig.max_abs_value()
                        ),
                    ));
                }
                *slot = Some(sig);
            }
        }

        let mut gaze_shifts: Vec<GazeShift> = Vec::new();
        for (i, g) in file.gaze_shift.iter().enumerate() {
            let key = format!("gaze_shift[{i}]");
            if !(g.t_s.is_finite() && g.t_s >= 0.0) {
                return Err(err(
                    &format!("{key}.t_s"),
                    format!("{} s must be finite and ≥ 0", g.t_s),
                ));
            }
            if let Some(prev) = gaze_shifts.last() {
                if g.t_s <= prev.t_s {
                    return Err(err(
                        &format!("{key}.t_s"),
                        format!(
                            "{} s does not come after the previous shift ({} s)",
                            g.t_s, prev.t_s
                        ),
                    ));
                }
            }
            let target = match (g.point, g.tv_offset_m) {
                (Some(p), None) if p.iter().all(|v| v.is_finite()) => GazeTarget::Point(p),
                (None, Some(o)) if o.iter().all(|v| v.is_finite()) => GazeTarget::TvOffset(o),
                (Some(p), None) => {
                    return Err(err(
                        &format!("{key}.point"),
                        format!("{p:?} must be finite (m)"),
                    ))
                }
                (None, Some(o)) => {
                    return Err(err(
                        &format!("{key}.tv_offset_m"),
                        format!("{o:?} must be finite (m)"),
                    ))
                }
                _ => return Err(err(&key, "give exactly one of point or tv_offset_m".into())),
            };
            gaze_shifts.push(GazeShift { t_s: g.t_s, target });
        }

        file.sensors
            .check()
            .map_err(|(k, p)| err(&format!("sensors.{k}"), p))?;
        let mut faults = Vec::new();
        for (i, f) in file.fault.iter().enumerate() {
            let fault = super::faults::ScheduledFault::from_file(f)
                .map_err(|(k, p)| err(&format!("fault[{i}].{k}"), p))?;
            faults.push(fault);
        }
        file.controller.validate().map_err(|e| {
            let m = e.to_string();
            let (key, problem) = m.split_once(": ").unwrap_or(("controller", m.as_str()));
            err(key.split(" = ").next().unwrap_or(key), problem.to_string())
        })?;

        let robot = if gazestab_core::robot::builtin_names().any(|n| n == file.robot) {
            file.robot
        } else {
            resolve(&file.robot).display().to_string()
        };

        Ok(Scenario {
            name: file.name,
            description: file.description,
            source: source.to_string(),
            robot,
            duration_s: file.duration_s,
            seed: file.seed,
            fixation_point: file.fixation_point,
            control_rate_hz: file.control_rate_hz,
            servo_tau_s: file.servo_tau_s,
            aim_eyes: file.aim_eyes,
            initial_q: file.initial_q.into_iter().collect(),
            joint_perturbations,
            target,
            gaze_shifts,
            faults,
            sensors: file.sensors,
            controller: file.controller,
        })
    }

    /// An error about this scenario's `key`.
    pub fn error(&self, key: &str, problem: String) -> ScenarioError {
        ScenarioError {
            source: self.source.clone(),
            key: key.to_string(),
            problem,
        }
    }

    /// Checks the joints named by the scenario against `robot`: every perturbed joint exists,
    /// has a perturbation role, and its signal stays within its position and velocity limits;
    /// every `initial_q` joint exists, is not perturbed and starts within its limits. Returns
    /// the `q` index of each joint perturbation, in order.
    pub fn check_joints(&self, robot: &Robot) -> Result<Vec<usize>, ScenarioError> {
        let model = &robot.model;
        let movable = || -> String { model.q_names().collect::<Vec<_>>().join(", ") };
        let mut indices = Vec::with_capacity(self.joint_perturbations.len());
        for (i, jp) in self.joint_perturbations.iter().enumerate() {
            let key = format!("joint_perturbation[{i}].joint");
            let Some(qi) = model.q_index(&jp.joint) else {
                return Err(self.error(
                    &key,
                    format!(
                        "robot '{}' has no movable joint '{}' (its joints: {})",
                        robot.name,
                        jp.joint,
                        movable()
                    ),
                ));
            };
            let role = robot.joints[qi].role;
            if !matches!(role, Role::UnknownPerturbation | Role::KnownPerturbation) {
                let perturbable: Vec<&str> = (0..robot.nq())
                    .filter(|&q| {
                        matches!(
                            robot.joints[q].role,
                            Role::UnknownPerturbation | Role::KnownPerturbation
                        )
                    })
                    .map(|q| robot.joint_name(q))
                    .collect();
                return Err(self.error(
                    &key,
                    format!(
                        "joint '{}' has role {}, not a perturbation role (perturbation joints: {})",
                        jp.joint,
                        role.as_str(),
                        perturbable.join(", ")
                    ),
                ));
            }
            let (lo, hi) = model.q_limits(qi);
            let (vmin, vmax) = jp.signal.value_range();
            if vmin < lo || vmax > hi {
                return Err(self.error(
                    &format!("joint_perturbation[{i}]"),
                    format!(
                        "joint '{}' would move over [{vmin:.4}, {vmax:.4}], outside its limits [{lo}, {hi}]",
                        jp.joint
                    ),
                ));
            }
            let vel = jp.signal.max_abs_rate();
            let vlim = robot.joints[qi].velocity_limit;
            if vel > vlim * (1.0 + 1e-9) {
                return Err(self.error(
                    &format!("joint_perturbation[{i}]"),
                    format!(
                        "joint '{}' would move at {vel:.4} rad/s (or m/s), above its velocity limit {vlim}",
                        jp.joint
                    ),
                ));
            }
            indices.push(qi);
        }
        for (name, v) in &self.initial_q {
            let key = format!("initial_q.{name}");
            let Some(qi) = model.q_index(name) else {
                return Err(self.error(
                    &key,
                    format!(
                        "robot '{}' has no movable joint '{name}' (its joints: {})",
                        robot.name,
                        movable()
                    ),
                ));
            };
            if indices.contains(&qi) {
                return Err(self.error(
                    &key,
                    format!(
                        "joint '{name}' is driven by a joint_perturbation, which sets its position"
                    ),
                ));
            }
            let (lo, hi) = model.q_limits(qi);
            if *v < lo || *v > hi {
                return Err(self.error(
                    &key,
                    format!("{v} is outside the joint's limits [{lo}, {hi}]"),
                ));
            }
        }
        Ok(indices)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn builtins_parse() {
        for name in Scenario::builtin_names() {
            let s = Scenario::load(name).unwrap_or_else(|e| panic!("{e}"));
            assert_eq!(s.name, name);
            assert!(!s.description.is_empty());
        }
        assert_eq!(Scenario::builtin_names().count(), 5);
    }
}
