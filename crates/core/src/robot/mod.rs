//! A robot head ready for gaze stabilization: the kinematic [`Model`] from its URDF plus the
//! head configuration naming the role of each joint, the evaluation camera and the IMU.
//!
//! `Robot::load("armar3")` gives the built-in ARMAR-III; any other argument is a path to a
//! head configuration TOML whose `urdf` key is resolved relative to that file.

mod config;
mod intrinsics;
mod propose;

pub use config::{CameraSection, HeadFile, ImuSection, JointsSection, LimitsSection};
pub use intrinsics::{Intrinsics, IntrinsicsError, MIN_DEPTH_M};
pub use propose::{propose_head, Finding, HeadProposal, TODO};

use crate::model::{JointType, Model, ModelError};
use std::fmt;
use std::path::Path;

/// The built-in robots: name, head configuration, URDF.
const BUILTIN: &[(&str, &str, &str)] = &[(
    "armar3",
    include_str!("../../../../robots/armar3/head.toml"),
    include_str!("../../../../robots/armar3/armar3.urdf"),
)];

/// Names of the robots built into the binary.
pub fn builtin_names() -> impl Iterator<Item = &'static str> {
    BUILTIN.iter().map(|b| b.0)
}

/// What a joint is for, in gaze stabilization.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    /// Moved by a perturbation the controllers never see (e.g. the platform).
    UnknownPerturbation,
    /// Moved by the robot's own measured motion (e.g. the hip), not driven by the head.
    KnownPerturbation,
    /// A neck joint.
    Neck,
    /// The common eye tilt.
    EyeTilt,
    /// The stabilized eye's pan.
    EyePan,
    /// A pan that follows the stabilized eye's pan (version).
    EyePanFollower,
    /// Any other joint: held at its position, measured by its encoder.
    Other,
}

impl Role {
    /// Snake-case name, as used in JSON and tables.
    pub fn as_str(self) -> &'static str {
        match self {
            Role::UnknownPerturbation => "unknown_perturbation",
            Role::KnownPerturbation => "known_perturbation",
            Role::Neck => "neck",
            Role::EyeTilt => "eye_tilt",
            Role::EyePan => "eye_pan",
            Role::EyePanFollower => "eye_pan_follower",
            Role::Other => "other",
        }
    }

    /// True if the controllers may read this joint's encoder.
    pub fn is_known(self) -> bool {
        self != Role::UnknownPerturbation
    }
}

/// Per-joint facts beyond the URDF, in `q` order.
#[derive(Debug, Clone)]
pub struct JointInfo {
    /// Role in gaze stabilization.
    pub role: Role,
    /// True if the head controllers drive this joint.
    pub controlled: bool,
    /// Velocity limit (rad/s or m/s).
    pub velocity_limit: f64,
    /// Acceleration limit (rad/s² or m/s²).
    pub acceleration_limit: f64,
}

/// A robot head: model plus roles. Indices below are into `q` unless named `*_link`.
#[derive(Debug, Clone)]
pub struct Robot {
    /// Robot name.
    pub name: String,
    /// The kinematic tree.
    pub model: Model,
    /// One entry per configuration variable.
    pub joints: Vec<JointInfo>,
    /// Neck joints, base to head.
    pub neck: Vec<usize>,
    /// Common eye tilt.
    pub eye_tilt: usize,
    /// Stabilized eye's pan.
    pub eye_pan: usize,
    /// Pans following `eye_pan`.
    pub eye_pan_followers: Vec<usize>,
    /// Joints the controllers drive, in configuration order.
    pub controlled: Vec<usize>,
    /// Link of the evaluation camera's optical frame.
    pub camera_link: usize,
    /// Evaluation camera intrinsics.
    pub intrinsics: Intrinsics,
    /// Camera frame rate (Hz).
    pub camera_rate_hz: f64,
    /// Link whose frame the gyro reads in.
    pub imu_link: usize,
    /// Gyro sample rate (Hz).
    pub imu_rate_hz: f64,
    /// What loading found suspicious but usable, one line per joint and problem (see
    /// [`load_warnings`]); a command line prints them once.
    pub warnings: Vec<String>,
    /// The sensors' calibration from the `[calibration]` table (identity without one):
    /// applied to raw samples by [`crate::calibration::SensorCorrection`] before they reach
    /// the controller.
    pub calibration: crate::calibration::HeadCalibration,
}

/// The texts of a built-in robot: its head configuration and its URDF.
pub fn builtin_files(name: &str) -> Option<(&'static str, &'static str)> {
    BUILTIN.iter().find(|b| b.0 == name).map(|b| (b.1, b.2))
}

/// The fastest joint velocity a real servo reaches (rad/s, or m/s for a prismatic joint);
/// above it a URDF's `<limit velocity>` is taken for a placeholder. Human saccades peak near
/// 12 rad/s (700°/s); fast robot eye servos stay below 20 rad/s.
pub const MAX_PLAUSIBLE_VELOCITY: f64 = 50.0;

/// Warnings about a loaded head: velocity limits beyond [`MAX_PLAUSIBLE_VELOCITY`], zero
/// positions outside a joint's limits, eye pans whose ranges differ (mirrored limits).
pub fn load_warnings(
    model: &Model,
    joints: &[JointInfo],
    eye_pan: usize,
    followers: &[usize],
) -> Vec<String> {
    let name = |qi: usize| model.joints[model.q_joints[qi]].name.as_str();
    let mut w = Vec::new();
    for (qi, info) in joints.iter().enumerate() {
        let v = info.velocity_limit;
        if v.is_finite() && v > MAX_PLAUSIBLE_VELOCITY {
            w.push(format!(
                "joint '{}': velocity limit {v} is beyond any real servo (a placeholder?); the \
                 controller saturates its commands at it: set limits.velocity.{} to the servo's",
                name(qi),
                name(qi)
            ));
        }
    }
    for qi in 0..joints.len() {
        let (lo, hi) = model.q_limits(qi);
        if lo > 0.0 || hi < 0.0 {
            let start = if lo > 0.0 { lo } else { hi };
            w.push(format!(
                "joint '{}': its zero position lies outside its limits [{lo}, {hi}]; the \
                 simulator starts it at {start}, the nearest limit: set it in a scenario's \
                 [initial_q] (e.g. {} = {start})",
                name(qi),
                name(qi)
            ));
        }
    }
    let pan = model.q_limits(eye_pan);
    for &f in followers {
        let fl = model.q_limits(f);
        if fl != pan {
            w.push(format!(
                "joints '{}' [{}, {}] and '{}' [{}, {}]: the eye pans' ranges differ; the eyes \
                 keep their version (when either reaches its limit, both stop)",
                name(eye_pan),
                pan.0,
                pan.1,
                name(f),
                fl.0,
                fl.1
            ));
        }
    }
    w
}

/// A head configuration that cannot be used; the message names file, key and problem.
#[derive(Debug, Clone, PartialEq)]
pub enum RobotError {
    /// The URDF is wrong.
    Model(ModelError),
    /// The configuration is wrong or unreadable.
    Config(String),
}

impl fmt::Display for RobotError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            RobotError::Model(e) => e.fmt(f),
            RobotError::Config(m) => f.write_str(m),
        }
    }
}

impl std::error::Error for RobotError {}

impl From<ModelError> for RobotError {
    fn from(e: ModelError) -> Self {
        RobotError::Model(e)
    }
}

impl Robot {
    /// Loads a built-in robot by name (`armar3`) or a head configuration TOML by path.
    pub fn load(name_or_path: &str) -> Result<Robot, RobotError> {
        if let Some((name, toml, urdf)) = BUILTIN.iter().find(|b| b.0 == name_or_path) {
            let source = format!("<built-in {name}>/head.toml");
            return Robot::from_strs(
                toml,
                &source,
                urdf,
                &format!("<built-in {name}>/{name}.urdf"),
            );
        }
        let path = Path::new(name_or_path);
        if !path.exists() {
            let names: Vec<&str> = builtin_names().collect();
            return Err(RobotError::Config(format!(
                "robot '{name_or_path}' is neither a built-in robot ({}) nor an existing file",
                names.join(", ")
            )));
        }
        Robot::from_file(path)
    }

    /// Loads a head configuration TOML and the URDF it names.
    pub fn from_file(path: &Path) -> Result<Robot, RobotError> {
        let source = path.display().to_string();
        let toml = std::fs::read_to_string(path)
            .map_err(|e| RobotError::Config(format!("{source}: cannot read: {e}")))?;
        let is_urdf_name = path
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("urdf") || e.eq_ignore_ascii_case("xml"));
        if is_urdf_name || toml.trim_start().starts_with('<') {
            return Err(RobotError::Config(format!(
                "{source}: this is a URDF, but a head configuration (TOML) was expected: it \
                 names the URDF and the role of its parts (camera, IMU, eye, neck and \
                 perturbation joints; see robots/armar3/head.toml). `gazestab init-head \
                 {source} --out head.toml` proposes one"
            )));
        }
        let file = parse_head(&toml, &source)?;
        let urdf_path = path.parent().unwrap_or(Path::new(".")).join(&file.urdf);
        let model = Model::from_urdf_file(&urdf_path)?;
        Robot::from_parts(file, &source, model, &urdf_path.display().to_string())
    }

    /// Builds a robot from the texts of its head configuration and URDF; the source names are
    /// used in error messages. The configuration's `urdf` key is ignored.
    pub fn from_strs(
        head_toml: &str,
        head_source: &str,
        urdf: &str,
        urdf_source: &str,
    ) -> Result<Robot, RobotError> {
        let file = parse_head(head_toml, head_source)?;
        let model = Model::from_urdf_str(urdf, urdf_source)?;
        Robot::from_parts(file, head_source, model, urdf_source)
    }

    /// Validates a parsed configuration against its model.
    pub fn from_parts(
        file: HeadFile,
        source: &str,
        model: Model,
        urdf_source: &str,
    ) -> Result<Robot, RobotError> {
        let err =
            |key: &str, problem: String| RobotError::Config(format!("{source}: {key}: {problem}"));
        let all_joints = || -> String {
            model
                .joints
                .iter()
                .filter(|j| j.kind != JointType::Fixed)
                .map(|j| j.name.as_str())
                .collect::<Vec<_>>()
                .join(", ")
        };
        let find_joint = |key: &str, name: &str, rotational: bool| -> Result<usize, RobotError> {
            let Some(ji) = model.joint_index(name) else {
                return Err(err(
                    key,
                    format!(
                        "joint '{name}' is not in {urdf_source} (its movable joints: {})",
                        all_joints()
                    ),
                ));
            };
            let joint = &model.joints[ji];
            match joint.q_index {
                None => Err(err(
                    key,
                    format!("joint '{name}' is fixed in {urdf_source}; this role needs a movable joint"),
                )),
                Some(_) if rotational && !joint.kind.is_rotational() => Err(err(
                    key,
                    format!(
                        "joint '{name}' is {} in {urdf_source}; this role needs a revolute or continuous joint",
                        joint.kind.as_str()
                    ),
                )),
                Some(qi) => Ok(qi),
            }
        };
        let find_link = |key: &str, name: &str| -> Result<usize, RobotError> {
            model.link_index(name).ok_or_else(|| {
                let names: Vec<&str> = model.links.iter().map(|l| l.name.as_str()).collect();
                err(
                    key,
                    format!(
                        "link '{name}' is not in {urdf_source} (its links: {})",
                        names.join(", ")
                    ),
                )
            })
        };

        let nq = model.nq();
        let mut roles: Vec<Option<Role>> = vec![None; nq];
        let mut assign = |key: &str, qi: usize, role: Role| -> Result<(), RobotError> {
            if let Some(prev) = roles[qi] {
                return Err(err(
                    key,
                    format!(
                        "joint '{}' already has role {}; a joint has one role",
                        model.joints[model.q_joints[qi]].name,
                        prev.as_str()
                    ),
                ));
            }
            roles[qi] = Some(role);
            Ok(())
        };
        let j = &file.joints;
        for name in &j.unknown_perturbation {
            let qi = find_joint("joints.unknown_perturbation", name, false)?;
            assign("joints.unknown_perturbation", qi, Role::UnknownPerturbation)?;
        }
        for name in &j.known_perturbation {
            let qi = find_joint("joints.known_perturbation", name, false)?;
            assign("joints.known_perturbation", qi, Role::KnownPerturbation)?;
        }
        let mut neck = Vec::new();
        for name in &j.neck {
            let qi = find_joint("joints.neck", name, true)?;
            assign("joints.neck", qi, Role::Neck)?;
            neck.push(qi);
        }
        let eye_tilt = find_joint("joints.eye_tilt", &j.eye_tilt, true)?;
        assign("joints.eye_tilt", eye_tilt, Role::EyeTilt)?;
        let eye_pan = find_joint("joints.eye_pan", &j.eye_pan, true)?;
        assign("joints.eye_pan", eye_pan, Role::EyePan)?;
        let mut eye_pan_followers = Vec::new();
        for name in &j.eye_pan_follower {
            let qi = find_joint("joints.eye_pan_follower", name, true)?;
            assign("joints.eye_pan_follower", qi, Role::EyePanFollower)?;
            eye_pan_followers.push(qi);
        }
        let mut controlled = Vec::new();
        for name in &j.controlled {
            let qi = find_joint("joints.controlled", name, false)?;
            match roles[qi] {
                Some(Role::Neck | Role::EyeTilt | Role::EyePan | Role::EyePanFollower) => {}
                other => {
                    return Err(err(
                        "joints.controlled",
                        format!(
                        "joint '{name}' has role {}; only neck and eye joints can be controlled",
                        other.unwrap_or(Role::Other).as_str()
                    ),
                    ))
                }
            }
            if controlled.contains(&qi) {
                return Err(err(
                    "joints.controlled",
                    format!("joint '{name}' is listed twice"),
                ));
            }
            controlled.push(qi);
        }
        controlled.sort_unstable();
        for (key, qi) in [("joints.eye_tilt", eye_tilt), ("joints.eye_pan", eye_pan)] {
            if !controlled.contains(&qi) {
                return Err(err(
                    key,
                    format!(
                        "joint '{}' must be in joints.controlled: the reflexes drive it",
                        model.joints[model.q_joints[qi]].name
                    ),
                ));
            }
        }

        let c = &file.camera;
        let camera_link = find_link("camera.link", &c.link)?;
        for (key, qi) in [("joints.eye_tilt", eye_tilt), ("joints.eye_pan", eye_pan)] {
            if !model.moves_link(qi, camera_link) {
                return Err(err(
                    key,
                    format!(
                        "joint '{}' does not move the camera link '{}'",
                        model.joints[model.q_joints[qi]].name, c.link
                    ),
                ));
            }
        }
        if c.width < 32 || c.height < 32 || c.width > 16384 || c.height > 16384 {
            return Err(err(
                "camera",
                format!(
                    "image size {}×{} is impossible (32 to 16384 px a side)",
                    c.width, c.height
                ),
            ));
        }
        let mut intrinsics = match (c.hfov_deg, c.fx) {
            (_, Some(fx)) => Intrinsics::centred(c.width as usize, c.height as usize, fx),
            (Some(hfov), None) => {
                if !(hfov.is_finite() && hfov > 0.0 && hfov < 180.0) {
                    return Err(err(
                        "camera.hfov_deg",
                        format!(
                            "{hfov} is impossible: a pinhole field of view is in (0, 180) degrees"
                        ),
                    ));
                }
                Intrinsics::from_hfov(c.width as usize, c.height as usize, hfov)
                    .map_err(|e| err("camera.hfov_deg", e.to_string()))?
            }
            (None, None) => {
                return Err(err(
                    "camera",
                    "give hfov_deg or fx (focal length in px)".into(),
                ))
            }
        };
        if let Some(fy) = c.fy {
            intrinsics.fy = fy;
        }
        if let Some(cx) = c.cx {
            intrinsics.cx = cx;
        }
        if let Some(cy) = c.cy {
            intrinsics.cy = cy;
        }
        for (key, v) in [("camera.fx", intrinsics.fx), ("camera.fy", intrinsics.fy)] {
            if !(v.is_finite() && v > 0.0) {
                return Err(err(
                    key,
                    format!("focal length {v} px must be positive and finite"),
                ));
            }
        }
        for (key, v, size) in [
            ("camera.cx", intrinsics.cx, c.width),
            ("camera.cy", intrinsics.cy, c.height),
        ] {
            if !(v.is_finite() && v >= 0.0 && v <= size as f64 - 1.0) {
                return Err(err(
                    key,
                    format!(
                        "principal point {v} px lies outside the image (0 to {})",
                        size - 1
                    ),
                ));
            }
        }
        positive(&err, "camera.rate_hz", "rate (Hz)", c.rate_hz)?;
        let imu_link = find_link("imu.link", &file.imu.link)?;
        positive(&err, "imu.rate_hz", "rate (Hz)", file.imu.rate_hz)?;
        for (qi, role) in roles.iter().enumerate() {
            if matches!(
                role,
                Some(Role::EyeTilt | Role::EyePan | Role::EyePanFollower)
            ) && model.moves_link(qi, imu_link)
            {
                return Err(err(
                    "imu.link",
                    format!(
                        "link '{}' is moved by eye joint '{}': the IMU must sit on the head, not an eye",
                        file.imu.link,
                        model.joints[model.q_joints[qi]].name
                    ),
                ));
            }
        }

        let lim = &file.limits;
        positive(
            &err,
            "limits.acceleration_default",
            "limit",
            lim.acceleration_default,
        )?;
        let mut joints: Vec<JointInfo> = (0..nq)
            .map(|qi| JointInfo {
                role: roles[qi].unwrap_or(Role::Other),
                controlled: controlled.contains(&qi),
                velocity_limit: model.joints[model.q_joints[qi]].velocity_limit,
                acceleration_limit: lim.acceleration_default,
            })
            .collect();
        for (name, &a) in &lim.acceleration {
            let key = format!("limits.acceleration.{name}");
            let qi = find_joint(&key, name, false)?;
            positive(&err, &key, "limit", a)?;
            joints[qi].acceleration_limit = a;
        }
        for (name, &v) in &lim.velocity {
            let key = format!("limits.velocity.{name}");
            let qi = find_joint(&key, name, false)?;
            positive(&err, &key, "limit", v)?;
            joints[qi].velocity_limit = v;
        }
        for &qi in &controlled {
            if !joints[qi].velocity_limit.is_finite() {
                return Err(err(
                    "limits.velocity",
                    format!(
                        "controlled joint '{}' has no velocity limit: give <limit velocity> in the URDF or limits.velocity",
                        model.joints[model.q_joints[qi]].name
                    ),
                ));
            }
        }

        let calibration = match &file.calibration {
            None => crate::calibration::HeadCalibration::default(),
            Some(c) => {
                if c.focal_length_factor.is_some() {
                    return Err(err(
                        "calibration.focal_length_factor",
                        "a head configuration gives the focal length itself: set camera.fx (and camera.fy)".into(),
                    ));
                }
                let cal = crate::calibration::HeadCalibration::from_file(c)
                    .map_err(|(k, p)| err(&format!("calibration.{k}"), p))?;
                for (name, _) in &cal.encoder_offsets {
                    find_joint(&format!("calibration.encoder_offset.{name}"), name, false)?;
                }
                cal
            }
        };
        let warnings = load_warnings(&model, &joints, eye_pan, &eye_pan_followers);
        Ok(Robot {
            calibration,
            warnings,
            name: file.name,
            model,
            joints,
            neck,
            eye_tilt,
            eye_pan,
            eye_pan_followers,
            controlled,
            camera_link,
            intrinsics,
            camera_rate_hz: c.rate_hz,
            imu_link,
            imu_rate_hz: file.imu.rate_hz,
        })
    }

    /// Number of configuration variables.
    pub fn nq(&self) -> usize {
        self.model.nq()
    }

    /// Name of configuration variable `qi`.
    pub fn joint_name(&self, qi: usize) -> &str {
        &self.model.joints[self.model.q_joints[qi]].name
    }

    /// The correction of raw samples by this head's `[calibration]` (encoder offsets in `q`
    /// order).
    pub fn sensor_correction(&self) -> crate::calibration::SensorCorrection {
        let mut offsets = vec![0.0; self.nq()];
        for (name, o) in &self.calibration.encoder_offsets {
            if let Some(qi) = self.model.q_index(name) {
                offsets[qi] = *o;
            }
        }
        crate::calibration::SensorCorrection::new(&self.calibration, offsets)
    }
}

fn parse_head(text: &str, source: &str) -> Result<HeadFile, RobotError> {
    toml::from_str(text)
        .map_err(|e| RobotError::Config(format!("{source}: {}", e.to_string().trim_end())))
}

/// `Ok` if `v` is positive and finite; else an error naming `key` and what `v` is (`what`).
fn positive(
    err: &dyn Fn(&str, String) -> RobotError,
    key: &str,
    what: &str,
    v: f64,
) -> Result<(), RobotError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(err(key, format!("{what} {v} must be positive and finite")))
    }
}

#[cfg(test)]
mod tests;
