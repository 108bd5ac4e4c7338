//! `node.toml`: topic names, QoS, timeouts and controller parameters of the ROS 2 node.
//! Every table and key is optional; unknown keys are errors, and every error names the file
//! and the key.
//!
//! ```toml
//! domain_id = 0                 # ROS_DOMAIN_ID
//! control_rate_hz = 100.0
//! diagnostics_rate_hz = 1.0     # /diagnostics, 1 to 10 Hz
//! use_sim_time = false          # true: follow /clock (stamps, timer and timeouts on it)
//! # command_joints = ["Neck_1_Pitch", "Neck_2_Roll", "Neck_3_Yaw", "Cameras", "Eye_Left", "Eye_Right"]
//! [topics]
//! joint_states = "/joint_states"
//! imu = "/imu/data"
//! image = "/camera/image_raw"
//! camera_info = "/camera/camera_info"  # replaces the robot's intrinsics when published
//! command = "/head_velocity_controller/commands"
//! method = "/gazestab/method"
//! target = "/gazestab/target"
//! diagnostics = "/gazestab/diagnostics"
//! faults = "/gazestab/faults"
//! ros_diagnostics = "/diagnostics"  # diagnostic_msgs/DiagnosticArray, diagnostics_rate_hz
//! clock = "/clock"              # rosgraph_msgs/Clock in, with use_sim_time
//! [qos]
//! sensors = "best_effort"       # joint_states, imu, image, camera_info
//! commands = "reliable"         # command, method, target, diagnostics, faults
//! depth = 10
//! [timeouts]
//! encoder_s = 0.05
//! imu_s = 0.04                  # as iCub's iKinGazeCtrl
//! slip_s = 0.2
//! [timing]
//! phase_lock = true             # align the 100 Hz timer's phase to the joint states
//! phase_offset_s = 0.001
//! [controller]                  # any key of gazestab::control::ControllerConfig
//! k_okr = 0.8
//! [slip]
//! downscale = 2                 # Farnebäck working resolution: full / downscale
//! [point_head]                  # the control_msgs/action/PointHead server
//! action = "/head_controller/point_head_action"
//! tolerance_rad = 0.01          # success: pointing error within this
//! timeout_s = 10.0              # abort when not within it this long after min_duration
//! service_mapping = "enhanced"  # RPC over DDS as the clients' RMW: enhanced (Fast DDS), cyclone, basic
//! ```

use crate::error::ConfigError;
use gazestab_core::control::ControllerConfig;
use serde::Deserialize;
use std::path::Path;

/// Reliability of a topic's QoS.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Reliability {
    /// Best effort: the newest sample matters, a lost one is not resent.
    BestEffort,
    /// Reliable: every sample is delivered (resent when lost).
    Reliable,
}

/// `[topics]`: ROS topic names.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Topics {
    /// sensor_msgs/JointState in.
    pub joint_states: String,
    /// sensor_msgs/Imu in.
    pub imu: String,
    /// sensor_msgs/Image in.
    pub image: String,
    /// sensor_msgs/CameraInfo in: when published, its K and size replace the robot's
    /// intrinsics for the slip.
    pub camera_info: String,
    /// std_msgs/Float64MultiArray out: joint velocities (rad/s), `command_joints` order.
    pub command: String,
    /// std_msgs/String in: the method (`none`, `ik`, `vor`, `okr`, `sum`, `mean`,
    /// `reafference`, `reafference-full`).
    pub method: String,
    /// geometry_msgs/Point in: the gaze target (m, robot base frame).
    pub target: String,
    /// std_msgs/Float64MultiArray out: see [`crate::DIAGNOSTICS_LAYOUT`].
    pub diagnostics: String,
    /// std_msgs/String out: `|`-separated fault names, `none` when there are none.
    pub faults: String,
    /// diagnostic_msgs/DiagnosticArray out: one status per pathway at
    /// `diagnostics_rate_hz` (see [`crate::ros_diagnostics`]).
    pub ros_diagnostics: String,
    /// rosgraph_msgs/Clock in (best effort), read only with `use_sim_time`: the simulated
    /// time that the control timer, the timeouts and the stamps run on.
    pub clock: String,
}

impl Default for Topics {
    fn default() -> Self {
        Topics {
            joint_states: "/joint_states".into(),
            imu: "/imu/data".into(),
            image: "/camera/image_raw".into(),
            camera_info: "/camera/camera_info".into(),
            command: "/head_velocity_controller/commands".into(),
            method: "/gazestab/method".into(),
            target: "/gazestab/target".into(),
            diagnostics: "/gazestab/diagnostics".into(),
            faults: "/gazestab/faults".into(),
            ros_diagnostics: "/diagnostics".into(),
            clock: "/clock".into(),
        }
    }
}

/// `[qos]`.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Qos {
    /// Sensor topics (joint states, IMU, image, camera info). Default best effort.
    pub sensors: Reliability,
    /// Command, method, target, diagnostics, faults. Default reliable.
    pub commands: Reliability,
    /// History depth (keep last) of every topic but the image (2). Default 10.
    pub depth: u32,
}

impl Default for Qos {
    fn default() -> Self {
        Qos {
            sensors: Reliability::BestEffort,
            commands: Reliability::Reliable,
            depth: 10,
        }
    }
}

/// `[timeouts]` (s): a sensor older than its timeout stops only its pathway. Each defaults
/// to the `[controller]` table's value (`encoder_timeout`, `gyro_timeout`, `slip_timeout`).
#[derive(Debug, Clone, Copy, PartialEq, Default, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Timeouts {
    /// Joint states older than this stop every pathway (default 0.05 s).
    pub encoder_s: Option<f64>,
    /// IMU older than this stops the VOR (default 0.04 s, as iCub's iKinGazeCtrl).
    pub imu_s: Option<f64>,
    /// Slip whose second frame is older than this stops the OKR (default 0.2 s).
    pub slip_s: Option<f64>,
}

/// `[timing]`: the control timer.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Timing {
    /// Slew the timer's phase (never its rate) so that it fires `phase_offset_s` after the
    /// joint states arrive: each command then uses the newest joint state, one transport
    /// delay old, instead of one up to a period older. Without joint states it keeps its
    /// phase. Default true.
    pub phase_lock: bool,
    /// Delay from a joint state's arrival to the tick (s), 0 ≤ offset < period. Default
    /// 0.001 (the IMU sample of the same instant usually arrives within it).
    pub phase_offset_s: f64,
}

impl Default for Timing {
    fn default() -> Self {
        Timing {
            phase_lock: true,
            phase_offset_s: 0.001,
        }
    }
}

/// `[slip]`: the retinal-slip estimator.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SlipSection {
    /// Farnebäck working resolution = full / downscale (1, 2 or 4). Default 2.
    pub downscale: usize,
}

impl Default for SlipSection {
    fn default() -> Self {
        SlipSection { downscale: 2 }
    }
}

/// `[point_head]`: the `control_msgs/action/PointHead` server ([`crate::point_head`]).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PointHeadSection {
    /// The action's name. Default `/head_controller/point_head_action` (TIAGo's).
    pub action: String,
    /// A goal succeeds when the angle between the optical axis and the direction to the
    /// target is within this (rad), after its `min_duration`. Default 0.01 (0.57°).
    pub tolerance_rad: f64,
    /// A goal not within the tolerance this long (s, node time) after its `min_duration`
    /// is aborted. Default 10.
    pub timeout_s: f64,
    /// How the action's services map onto DDS, which must be the clients' RMW's: ROS 2's
    /// default `rmw_fastrtps_cpp` (Humble, Jazzy) uses `enhanced` (default), `rmw_cyclonedds_cpp`
    /// uses `cyclone`, RTI Connext's basic mapping `basic`.
    pub service_mapping: ServiceMappingKey,
}

/// `[point_head] service_mapping`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ServiceMappingKey {
    /// RPC over DDS "Enhanced": the request id in the sample identity (Fast DDS).
    Enhanced,
    /// rmw_cyclonedds_cpp's: the request id in the payload.
    Cyclone,
    /// RPC over DDS "Basic".
    Basic,
}

impl Default for PointHeadSection {
    fn default() -> Self {
        PointHeadSection {
            action: "/head_controller/point_head_action".into(),
            tolerance_rad: 0.01,
            timeout_s: 10.0,
            service_mapping: ServiceMappingKey::Enhanced,
        }
    }
}

impl PointHeadSection {
    /// A goal whose best reachable pointing error ([`crate::point_head::Aim::best_error`])
    /// is above this (rad) is unreachable: five tolerances, at least 0.02 rad (the search
    /// is not exact).
    pub fn reach_rad(&self) -> f64 {
        (5.0 * self.tolerance_rad).max(0.02)
    }
}

/// The whole `node.toml`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct NodeConfig {
    /// DDS domain (ROS_DOMAIN_ID), 0 ..= 232. Default 0.
    pub domain_id: u16,
    /// Rate of the control loop (Hz). Default 100.
    pub control_rate_hz: f64,
    /// Rate of `/diagnostics` (Hz), 1 to 10. Default 1.
    pub diagnostics_rate_hz: f64,
    /// Follow the simulated time on `/clock` (`topics.clock`) instead of the system clock:
    /// a control tick each time it passes the next period, stamps and timeouts on it (see
    /// [`crate::clock`]). Default false.
    pub use_sim_time: bool,
    /// Joint order of the command array; default the robot's controlled joints.
    pub command_joints: Option<Vec<String>>,
    /// Topic names.
    pub topics: Topics,
    /// QoS.
    pub qos: Qos,
    /// Sensor timeouts.
    pub timeouts: Timeouts,
    /// The control timer.
    pub timing: Timing,
    /// Controller parameters.
    pub controller: ControllerConfig,
    /// Slip estimator.
    pub slip: SlipSection,
    /// The PointHead action server.
    pub point_head: PointHeadSection,
}

impl Default for NodeConfig {
    fn default() -> Self {
        NodeConfig {
            domain_id: 0,
            control_rate_hz: 100.0,
            diagnostics_rate_hz: 1.0,
            use_sim_time: false,
            command_joints: None,
            topics: Topics::default(),
            qos: Qos::default(),
            timeouts: Timeouts::default(),
            timing: Timing::default(),
            controller: ControllerConfig::default(),
            slip: SlipSection::default(),
            point_head: PointHeadSection::default(),
        }
    }
}

impl NodeConfig {
    /// Reads and checks `path`. Errors start with the path and name the key.
    pub fn load(path: &Path) -> Result<NodeConfig, ConfigError> {
        let text = std::fs::read_to_string(path).map_err(|e| ConfigError::Io {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
        NodeConfig::parse(&text).map_err(|e| e.in_file(path.to_path_buf()))
    }

    /// Parses and checks a `node.toml` text; the error names the key.
    pub fn parse(text: &str) -> Result<NodeConfig, ConfigError> {
        let c: NodeConfig = toml::from_str(text).map_err(|e| ConfigError::Parse {
            path: None,
            message: e.to_string(),
        })?;
        c.check()?;
        Ok(c)
    }

    /// The controller parameters with the timeouts and the control period applied.
    pub fn controller_config(&self) -> ControllerConfig {
        let mut c = self.controller;
        if let Some(v) = self.timeouts.encoder_s {
            c.encoder_timeout = v;
        }
        if let Some(v) = self.timeouts.imu_s {
            c.gyro_timeout = v;
        }
        if let Some(v) = self.timeouts.slip_s {
            c.slip_timeout = v;
        }
        c.dt = 1.0 / self.control_rate_hz;
        c
    }

    /// Checks every value; the message names the key.
    pub fn check(&self) -> Result<(), ConfigError> {
        if self.domain_id > 232 {
            return Err(ConfigError::invalid(
                "domain_id",
                format!(
                    "= {}: must be 0 to 232 (the RTPS port mapping)",
                    self.domain_id
                ),
            ));
        }
        let r = self.control_rate_hz;
        if !(r.is_finite() && (1.0..=10_000.0).contains(&r)) {
            return Err(ConfigError::invalid(
                "control_rate_hz",
                format!("= {r}: must be a number of Hz from 1 to 10000"),
            ));
        }
        let d = self.diagnostics_rate_hz;
        if !(d.is_finite() && (1.0..=10.0).contains(&d)) {
            return Err(ConfigError::invalid(
                "diagnostics_rate_hz",
                format!("= {d}: must be a number of Hz from 1 to 10"),
            ));
        }
        for (k, v) in [
            ("timeouts.encoder_s", self.timeouts.encoder_s),
            ("timeouts.imu_s", self.timeouts.imu_s),
            ("timeouts.slip_s", self.timeouts.slip_s),
        ] {
            if let Some(v) = v {
                if !(v.is_finite() && v > 0.0) {
                    return Err(ConfigError::invalid(
                        k,
                        format!("= {v}: must be a finite number of seconds > 0"),
                    ));
                }
            }
        }
        let o = self.timing.phase_offset_s;
        if !(o.is_finite() && o >= 0.0 && o < 1.0 / r) {
            return Err(ConfigError::invalid(
                "timing.phase_offset_s",
                format!(
                    "= {o}: must be ≥ 0 and shorter than the control period {} s",
                    1.0 / r
                ),
            ));
        }
        if self.qos.depth == 0 || self.qos.depth > 1000 {
            return Err(ConfigError::invalid(
                "qos.depth",
                format!("= {}: must be 1 to 1000", self.qos.depth),
            ));
        }
        if ![1, 2, 4].contains(&self.slip.downscale) {
            return Err(ConfigError::invalid(
                "slip.downscale",
                format!("= {}: must be 1, 2 or 4", self.slip.downscale),
            ));
        }
        let ph = &self.point_head;
        if !(ph.tolerance_rad.is_finite() && ph.tolerance_rad > 0.0 && ph.tolerance_rad < 1.0) {
            return Err(ConfigError::invalid(
                "point_head.tolerance_rad",
                format!(
                    "= {}: must be a number of radians > 0 and < 1",
                    ph.tolerance_rad
                ),
            ));
        }
        if !(ph.timeout_s.is_finite() && ph.timeout_s > 0.0) {
            return Err(ConfigError::invalid(
                "point_head.timeout_s",
                format!("= {}: must be a finite number of seconds > 0", ph.timeout_s),
            ));
        }
        split_topic(&ph.action).map_err(|e| {
            ConfigError::invalid("point_head.action", format!("= {:?}: {e}", ph.action))
        })?;
        let t = &self.topics;
        for (k, v) in [
            ("topics.joint_states", &t.joint_states),
            ("topics.imu", &t.imu),
            ("topics.image", &t.image),
            ("topics.camera_info", &t.camera_info),
            ("topics.command", &t.command),
            ("topics.method", &t.method),
            ("topics.target", &t.target),
            ("topics.diagnostics", &t.diagnostics),
            ("topics.faults", &t.faults),
            ("topics.ros_diagnostics", &t.ros_diagnostics),
            ("topics.clock", &t.clock),
        ] {
            split_topic(v).map_err(|e| ConfigError::invalid(k, format!("= {v:?}: {e}")))?;
        }
        if let Some(j) = &self.command_joints {
            if j.is_empty() {
                return Err(ConfigError::invalid(
                    "command_joints",
                    "= []: must name at least one joint",
                ));
            }
        }
        self.controller_config()
            .validate()
            .map_err(|error| ConfigError::Controller { path: None, error })
    }
}

/// Splits an absolute ROS topic name `/a/b/c` into namespace `/a/b` and base name `c`.
pub fn split_topic(name: &str) -> Result<(String, String), String> {
    if !name.starts_with('/') {
        return Err("must be an absolute ROS name starting with '/'".into());
    }
    let ok = |s: &str| {
        !s.is_empty()
            && !s.starts_with(|c: char| c.is_ascii_digit())
            && s.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
    };
    let parts: Vec<&str> = name[1..].split('/').collect();
    if !parts.iter().all(|p| ok(p)) {
        return Err(
            "each part must be non-empty letters, digits and '_', not starting with a digit".into(),
        );
    }
    let (base, ns) = parts.split_last().ok_or("empty name")?;
    Ok((format!("/{}", ns.join("/")), base.to_string()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_and_overrides() {
        let c = NodeConfig::parse("").unwrap();
        assert_eq!(c, NodeConfig::default());
        assert_eq!(c.controller_config().gyro_timeout, 0.04);
        assert_eq!(c.topics.camera_info, "/camera/camera_info");
        let c =
            NodeConfig::parse("[timeouts]\nimu_s = 0.08\n[qos]\nsensors = \"reliable\"").unwrap();
        assert_eq!(c.controller_config().gyro_timeout, 0.08);
        assert_eq!(c.qos.sensors, Reliability::Reliable);
        assert!(!c.use_sim_time);
        assert_eq!(c.topics.clock, "/clock");
        let c = NodeConfig::parse("use_sim_time = true\n[topics]\nclock = \"/sim/clock\"").unwrap();
        assert!(c.use_sim_time);
        assert_eq!(c.topics.clock, "/sim/clock");
        assert_eq!(c.point_head.action, "/head_controller/point_head_action");
        assert_eq!(c.point_head.tolerance_rad, 0.01);
        assert_eq!(c.point_head.service_mapping, ServiceMappingKey::Enhanced);
        let c = NodeConfig::parse("[point_head]\nservice_mapping = \"cyclone\"").unwrap();
        assert_eq!(c.point_head.service_mapping, ServiceMappingKey::Cyclone);
        let e = NodeConfig::parse("[point_head]\nservice_mapping = \"fast\"")
            .unwrap_err()
            .to_string();
        assert!(e.contains("fast"), "{e}");
        let e = NodeConfig::parse("[point_head]\ntolerance_rad = 0.0")
            .unwrap_err()
            .to_string();
        assert!(e.contains("point_head.tolerance_rad"), "{e}");
        let e = NodeConfig::parse("[point_head]\naction = \"point\"")
            .unwrap_err()
            .to_string();
        assert!(e.contains("point_head.action"), "{e}");
        let e = NodeConfig::parse("use_sim_time = 1")
            .unwrap_err()
            .to_string();
        assert!(e.contains("use_sim_time"), "{e}");
    }

    #[test]
    fn errors_name_the_key() {
        let e = NodeConfig::parse("[timeouts]\nimu = 0.08")
            .unwrap_err()
            .to_string();
        assert!(e.contains("imu"), "{e}");
        let e = NodeConfig::parse("[timeouts]\nimu_s = -1.0")
            .unwrap_err()
            .to_string();
        assert!(e.contains("timeouts.imu_s"), "{e}");
        let e = NodeConfig::parse("[topics]\nimu = \"imu\"")
            .unwrap_err()
            .to_string();
        assert!(e.contains("topics.imu"), "{e}");
        let e = NodeConfig::parse("[topics]\ncamera_info = \"camera_info\"")
            .unwrap_err()
            .to_string();
        assert!(e.contains("topics.camera_info"), "{e}");
        let e = NodeConfig::parse("[qos]\nsensors = \"sometimes\"")
            .unwrap_err()
            .to_string();
        assert!(e.contains("sometimes"), "{e}");
        let e = NodeConfig::parse("[controller]\nk_vor = -2.0")
            .unwrap_err()
            .to_string();
        assert!(e.contains("controller.k_vor"), "{e}");
    }

    #[test]
    fn topic_names_split() {
        assert_eq!(
            split_topic("/head_velocity_controller/commands").unwrap(),
            ("/head_velocity_controller".into(), "commands".into())
        );
        assert_eq!(
            split_topic("/joint_states").unwrap(),
            ("/".into(), "joint_states".into())
        );
        assert!(split_topic("/a//b").is_err());
    }
}
