//! Scenarios (paper Section IV-B, SPEC §5, and two of ours) as TOML files: built in from
//! `scenarios/*.toml`, or loaded from a path.
//!
//! ```toml
//! name = "self-robot"
//! description = "Hip yaw sinusoid, known to the controllers (paper: Self Robot)"
//! robot = "armar3"                  # built-in name or path (relative to this file)
//! duration_s = 30.0                 # default 30
//! seed = 1                          # default 0
//! # fixation_point = [2.2, 0.0, 1.6] # world (m); default: the TV's centre
//! control_rate_hz = 100.0           # default 100; a whole number of 1 kHz world steps
//! servo_tau_s = 0.025               # default 25 ms
//! aim_eyes = true                   # default: eyes start aimed at the fixation point
//!
//! [scene]                           # where the kitchen and its TV stand (see crate::layout)
//! placement = "robot"               # default: in front of the robot's eye; or "world"
//! tv_distance_m = 1.957             # eye to TV screen along the gaze (default 1.957 m)
//! chessboard_square_m = 0.08        # side of the TV picture's squares (default 8 cm)
//!
//! [initial_q]                       # optional start positions (rad), default 0
//! Neck_1_Pitch = 0.0
//!
//! [[joint_perturbation]]            # drives a perturbation joint's position
//! joint = "known_perturbation"      # a joint name, or a role of the head configuration
//! about = "world_vertical"          # default "joint": the signal is the joint angle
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
//!
//! # self_motion = "motion.csv"       # the robot moves its own joints (see below)
//! [miscalibration]                  # the true robot's sensor errors (crate::miscalibration)
//! camera_time_offset_s = 0.040
//! ```
//!
//! **Self-motion.** `self_motion` names a trajectory file (`gazestab calibration-motion`
//! writes one; format in [`gazestab_core::calibration::motion`]): each column drives its
//! joint (any joint, neck and eyes included) to its start position plus the column's
//! displacement, exactly as a perturbation drives its joint: the controllers' commands to
//! it are ignored and its encoder measures it. This is how the robot moves itself for a
//! calibration recording.
//!
//! **Joints by role.** `joint` is a joint's URDF name or a perturbation role of the robot's
//! head configuration, `"known_perturbation"` (e.g. the hip, measured by the controllers) or
//! `"unknown_perturbation"` (e.g. the platform, never measured); a role means the first joint
//! (in `q` order) the configuration gives that role. A role name always means the role. A
//! scenario whose roles or joint names a robot lacks cannot run on it
//! ([`Scenario::skip_reason`]; `gazestab paper` skips it and says why).
//!
//! **Rotations about the world's vertical.** With `about = "world_vertical"` the signal is a
//! rotation of the robot about the world's vertical (rad, + = counter-clockwise seen from
//! above, i.e. to the robot's left), and the joint angle is the signal times the sign of the
//! joint axis's world z at the initial configuration (`initial_q`, perturbed joints at 0): on
//! a robot whose hip yaw axis points down (URDF `axis = 0 0 -1`) the hip turns the same way
//! as the platform, so `combined`'s rotations add up. A joint whose axis is horizontal there,
//! or a prismatic one, is an error. The built-in scenarios use it; on ARMAR-III, whose
//! `Platform_Yaw` and `Hip_Yaw` axes point up, the joint angle is the signal itself.
//!
//! **The scene.** The kitchen and its TV are placed from the robot's eye (see
//! [`crate::layout`]), so a scenario runs on a robot whatever its root pose; the fixation
//! point defaults to the TV's centre, and one given off the TV is a warning
//! ([`crate::layout::Layout::warnings`]).
//!
//! Unknown keys and impossible values are errors naming the file, the key and the problem.

mod check;
mod file;

use super::perturbation::{GazeShift, Signal};
use super::sensors::SensorParams;
use check::Checker;
use gazestab_core::kinematics::{forward_kinematics, Data};
use gazestab_core::robot::{Robot, Role};
use std::fmt;
use std::path::Path;

/// The built-in scenarios: name and TOML text.
const BUILTIN: &[(&str, &str)] = &[
    (
        "self-robot",
        include_str!("../../../../scenarios/self-robot.toml"),
    ),
    (
        "external-robot",
        include_str!("../../../../scenarios/external-robot.toml"),
    ),
    (
        "external-target",
        include_str!("../../../../scenarios/external-target.toml"),
    ),
    (
        "gaze-shift",
        include_str!("../../../../scenarios/gaze-shift.toml"),
    ),
    (
        "combined",
        include_str!("../../../../scenarios/combined.toml"),
    ),
    (
        "miscalibrated",
        include_str!("../../../../scenarios/miscalibrated.toml"),
    ),
];

/// Largest visual-target angle (rad): beyond ~57° the chessboard would leave any TV.
pub const MAX_TARGET_ANGLE_RAD: f64 = 1.0;

/// Longest duration (s) a scenario may have: a day.
pub const MAX_DURATION_S: f64 = 86_400.0;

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

/// The joint roles a scenario may name instead of a joint (`joint = "known_perturbation"`).
pub const PERTURBATION_ROLES: [Role; 2] = [Role::KnownPerturbation, Role::UnknownPerturbation];

/// What a joint perturbation's signal is (`about` key).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum About {
    /// The joint's own position (rad or m), as the URDF defines it (default).
    #[default]
    Joint,
    /// A rotation of the robot about the world's vertical (rad, + = to the robot's left):
    /// the joint angle is the signal times the sign of the joint axis's world z at the
    /// initial configuration.
    WorldVertical,
}

/// Where the kitchen and its TV stand (`[scene] placement`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Placement {
    /// In front of the robot's eye at its initial configuration (default).
    #[default]
    Robot,
    /// At the kitchen's own world coordinates (TV centre at (2.2, 0, 1.6) m).
    World,
}

/// The `[scene]` table.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SceneSpec {
    /// Where the kitchen stands.
    pub placement: Placement,
    /// Distance (m) from the eye to the TV screen along the robot's heading (robot
    /// placement only); `None`: the kitchen's reference, 1.957 m.
    pub tv_distance_m: Option<f64>,
    /// Side (m) of the TV picture's chessboard squares; `None`: the kitchen's 8 cm. Smaller
    /// squares keep a near TV's squares within the optical flow's window (see
    /// [`crate::layout::flat_patch_limit_px`]); the board still covers the whole screen.
    pub chessboard_square_m: Option<f64>,
}

/// A perturbation of a joint's position (platform or hip yaw).
#[derive(Debug, Clone, PartialEq)]
pub struct JointPerturbation {
    /// Joint name in the robot's URDF, or a perturbation role (see [`PERTURBATION_ROLES`]);
    /// the joint's role must be a perturbation.
    pub joint: String,
    /// What the signal is: the joint position or a rotation about the world's vertical.
    pub about: About,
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
    /// Initial fixation point, world coordinates (m); `None`: the TV's centre.
    pub fixation_point: Option<[f64; 3]>,
    /// Where the kitchen and its TV stand.
    pub scene: SceneSpec,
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
    /// The true robot's sensor errors against its head configuration (`[miscalibration]`;
    /// identity by default).
    pub miscalibration: gazestab_core::calibration::HeadCalibration,
    /// The robot's own motion of any joints (`self_motion` file), if any.
    pub self_motion: Option<SelfMotion>,
}

/// A scenario's `self_motion`: displacements of joints from their start positions.
#[derive(Debug, Clone, PartialEq)]
pub struct SelfMotion {
    /// The file it was read from (or what made it).
    pub source: String,
    /// The trajectory.
    pub motion: gazestab_core::calibration::motion::Motion,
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
        let check = Checker { source, base_dir };
        let file = check.toml(text)?;
        check.top_level(&file)?;
        let joint_perturbations = check.joint_perturbations(file.joint_perturbation)?;
        let target = check.target_perturbation(file.target_perturbation)?;
        let gaze_shifts = check.gaze_shifts(&file.gaze_shift)?;
        let scene = check.scene(&file.scene)?;
        check.sensors(&file.sensors)?;
        let faults = check.faults(&file.fault)?;
        check.controller(&file.controller)?;
        let miscalibration = check.miscalibration(&file.miscalibration)?;
        let self_motion = check.self_motion(&file.self_motion)?;
        let robot = check.robot(file.robot);
        Ok(Scenario {
            name: file.name,
            description: file.description,
            source: source.to_string(),
            robot,
            duration_s: file.duration_s,
            seed: file.seed,
            fixation_point: file.fixation_point,
            scene,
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
            miscalibration,
            self_motion,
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

    /// Why this scenario cannot run on `robot`, if it names a role the robot's head
    /// configuration does not give or a joint its URDF does not have (`None`: it can, as far
    /// as names go; [`Scenario::resolve_joints`] checks the rest).
    pub fn skip_reason(&self, robot: &Robot) -> Option<String> {
        for jp in &self.joint_perturbations {
            match role_named(&jp.joint) {
                Some(role)
                    if PERTURBATION_ROLES.contains(&role) && role_joint(robot, role).is_none() =>
                {
                    return Some(format!(
                        "it perturbs the {} joint, a role robot '{}' has no joint for",
                        role.as_str(),
                        robot.name
                    ));
                }
                Some(_) => {}
                None if robot.model.q_index(&jp.joint).is_none() => {
                    return Some(format!(
                        "it perturbs joint '{}', which robot '{}' does not have",
                        jp.joint, robot.name
                    ));
                }
                None => {}
            }
        }
        self.initial_q
            .iter()
            .find(|(name, _)| robot.model.q_index(name).is_none())
            .map(|(name, _)| {
                format!(
                    "it starts joint '{name}', which robot '{}' does not have",
                    robot.name
                )
            })
    }

    /// The `q` index of joint perturbation `i` on `robot`: by role or by name.
    fn perturbation_index(&self, i: usize, robot: &Robot) -> Result<usize, ScenarioError> {
        let jp = &self.joint_perturbations[i];
        let key = format!("joint_perturbation[{i}].joint");
        let roles = || {
            PERTURBATION_ROLES
                .iter()
                .map(|r| r.as_str())
                .collect::<Vec<_>>()
                .join(", ")
        };
        let qi = match role_named(&jp.joint) {
            Some(role) if !PERTURBATION_ROLES.contains(&role) => {
                return Err(self.error(
                    &key,
                    format!(
                        "role '{}' is not a perturbation role (roles a scenario may name: {})",
                        jp.joint,
                        roles()
                    ),
                ))
            }
            Some(role) => role_joint(robot, role).ok_or_else(|| {
                let given: Vec<String> = PERTURBATION_ROLES
                    .iter()
                    .filter_map(|&r| role_joint(robot, r).map(|q| (r, q)))
                    .map(|(r, q)| format!("{} = {}", r.as_str(), robot.joint_name(q)))
                    .collect();
                self.error(
                    &key,
                    format!(
                        "robot '{}' has no joint with role {} (its head configuration gives: {})",
                        robot.name,
                        role.as_str(),
                        if given.is_empty() {
                            "no perturbation joint".to_string()
                        } else {
                            given.join(", ")
                        }
                    ),
                )
            })?,
            None => robot.model.q_index(&jp.joint).ok_or_else(|| {
                self.error(
                    &key,
                    format!(
                        "robot '{}' has no movable joint '{}' (its joints: {}; or a role: {})",
                        robot.name,
                        jp.joint,
                        robot.model.q_names().collect::<Vec<_>>().join(", "),
                        roles()
                    ),
                )
            })?,
        };
        Ok(qi)
    }

    /// Checks the joints named by the scenario against `robot`: every perturbed joint (by
    /// name or role) exists, has a perturbation role, and its signal stays within its
    /// position and velocity limits; every `initial_q` joint exists, is not perturbed and
    /// starts within its limits. Returns the `q` index of each joint perturbation, in order.
    pub fn check_joints(&self, robot: &Robot) -> Result<Vec<usize>, ScenarioError> {
        Ok(self
            .resolve_joints(robot)?
            .into_iter()
            .map(|p| p.qi)
            .collect())
    }

    /// [`Scenario::check_joints`], returning each perturbation's joint and the signal of its
    /// position (a `world_vertical` rotation turned into the joint angle).
    pub fn resolve_joints(
        &self,
        robot: &Robot,
    ) -> Result<Vec<ResolvedPerturbation>, ScenarioError> {
        let model = &robot.model;
        let movable = || -> String { model.q_names().collect::<Vec<_>>().join(", ") };
        // The initial configuration without the perturbations, for the world-vertical signs.
        let mut q0 = vec![0.0; model.nq()];
        for (name, v) in &self.initial_q {
            if let Some(qi) = model.q_index(name) {
                q0[qi] = *v;
            }
        }
        let mut data = Data::new(model);
        // Cannot fail: q0 has the model's length.
        let _ = forward_kinematics(model, &mut data, &q0);
        let mut resolved: Vec<ResolvedPerturbation> =
            Vec::with_capacity(self.joint_perturbations.len());
        for (i, jp) in self.joint_perturbations.iter().enumerate() {
            let key = format!("joint_perturbation[{i}].joint");
            let qi = self.perturbation_index(i, robot)?;
            let name = robot.joint_name(qi);
            if let Some(k) = resolved.iter().position(|p| p.qi == qi) {
                return Err(self.error(
                    &key,
                    format!(
                        "'{}' is joint '{name}', already perturbed by joint_perturbation[{k}]",
                        jp.joint
                    ),
                ));
            }
            let role = robot.joints[qi].role;
            if !PERTURBATION_ROLES.contains(&role) {
                let perturbable: Vec<&str> = (0..robot.nq())
                    .filter(|&q| PERTURBATION_ROLES.contains(&robot.joints[q].role))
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
            let signal = match jp.about {
                About::Joint => jp.signal.clone(),
                About::WorldVertical => {
                    let joint = &model.joints[model.q_joints[qi]];
                    let z = data.joint_axis[model.q_joints[qi]].z;
                    let about_key = format!("joint_perturbation[{i}].about");
                    if !joint.kind.is_rotational() {
                        return Err(self.error(
                            &about_key,
                            format!("joint '{name}' is not rotational; it cannot turn the robot about the vertical"),
                        ));
                    }
                    if z.abs() < WORLD_VERTICAL_MIN_Z {
                        let a = data.joint_axis[model.q_joints[qi]];
                        return Err(self.error(
                            &about_key,
                            format!(
                                "joint '{name}''s axis [{:.3}, {:.3}, {:.3}] (world, at the initial configuration) is horizontal; it cannot turn the robot about the vertical",
                                a.x, a.y, a.z
                            ),
                        ));
                    }
                    if z > 0.0 {
                        jp.signal.clone()
                    } else {
                        jp.signal.negated()
                    }
                }
            };
            let (lo, hi) = model.q_limits(qi);
            let (vmin, vmax) = signal.value_range();
            if vmin < lo || vmax > hi {
                return Err(self.error(
                    &format!("joint_perturbation[{i}]"),
                    format!(
                        "joint '{name}' would move over [{vmin:.4}, {vmax:.4}], outside its limits [{lo}, {hi}]"
                    ),
                ));
            }
            let vel = signal.max_abs_rate();
            let vlim = robot.joints[qi].velocity_limit;
            if vel > vlim * (1.0 + 1e-9) {
                return Err(self.error(
                    &format!("joint_perturbation[{i}]"),
                    format!(
                        "joint '{name}' would move at {vel:.4} rad/s (or m/s), above its velocity limit {vlim}"
                    ),
                ));
            }
            resolved.push(ResolvedPerturbation { qi, signal });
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
            if resolved.iter().any(|p| p.qi == qi) {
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
        Ok(resolved)
    }

    /// The configuration at t = 0 before the eyes are aimed: `initial_q` (others 0), the
    /// perturbed joints at their signal's value at 0 (`q` order).
    pub fn initial_configuration(
        &self,
        robot: &Robot,
        perturbations: &[ResolvedPerturbation],
    ) -> Vec<f64> {
        let mut q = vec![0.0; robot.nq()];
        for (name, v) in &self.initial_q {
            if let Some(qi) = robot.model.q_index(name) {
                q[qi] = *v;
            }
        }
        for p in perturbations {
            q[p.qi] = p.signal.value(0.0);
        }
        q
    }
}

/// Smallest |world z| of a joint axis that `about = "world_vertical"` accepts.
pub const WORLD_VERTICAL_MIN_Z: f64 = 1e-6;

/// A joint perturbation resolved on a robot.
#[derive(Debug, Clone, PartialEq)]
pub struct ResolvedPerturbation {
    /// The joint's `q` index.
    pub qi: usize,
    /// The joint's position (rad or m) as a function of time.
    pub signal: Signal,
}

/// Every role, for reading role names.
const ALL_ROLES: [Role; 7] = [
    Role::UnknownPerturbation,
    Role::KnownPerturbation,
    Role::Neck,
    Role::EyeTilt,
    Role::EyePan,
    Role::EyePanFollower,
    Role::Other,
];

/// The role called `name` (snake case, as in head configurations), if any.
fn role_named(name: &str) -> Option<Role> {
    ALL_ROLES.into_iter().find(|r| r.as_str() == name)
}

/// The first joint (in `q` order) with `role`.
fn role_joint(robot: &Robot, role: Role) -> Option<usize> {
    (0..robot.nq()).find(|&q| robot.joints[q].role == role)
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
        assert_eq!(Scenario::builtin_names().count(), 6);
    }
}
