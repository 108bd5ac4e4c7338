//! The errors of the DDS helpers ([`super::dds`]), of the node's configuration and start-up
//! ([`super::config`], [`super::node`]) and of the simulator as a ROS 2 robot ([`super::sim`]).

use gazestab_core::control::ControlError;
use gazestab_flow::FlowError;
use gazestab_sim::experiment::CameraError;
use gazestab_sim::{BackendError, ScenarioError};
use std::fmt;
use std::path::PathBuf;

/// A DDS entity that could not be created.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct DdsError {
    /// What was being created (`"DDS participant on domain 3"`, `"topic /imu/data"`, …).
    pub what: String,
    /// Why it failed (the DDS library's report).
    pub detail: String,
}

impl DdsError {
    /// `what` failed because of `detail`.
    pub fn new(what: impl Into<String>, detail: impl fmt::Debug) -> DdsError {
        DdsError {
            what: what.into(),
            detail: format!("{detail:?}"),
        }
    }
}

impl fmt::Display for DdsError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}", self.what, self.detail)
    }
}

impl std::error::Error for DdsError {}

/// Why the simulated ROS 2 robot could not run to its end.
#[derive(Debug)]
pub enum SimError {
    /// The scenario cannot be simulated on the robot.
    Scenario(ScenarioError),
    /// The image source cannot draw the robot's camera.
    Camera(CameraError),
    /// A joint of `command_joints` the robot does not have.
    UnknownJoint {
        /// The joint named.
        joint: String,
        /// The robot.
        robot: String,
    },
    /// A publisher, subscription or the participant could not be created.
    Dds(DdsError),
    /// The controller sent no command within the wait.
    NoController {
        /// The command topic.
        topic: String,
        /// The wait (s).
        wait_s: f64,
        /// The DDS domain.
        domain_id: u16,
    },
    /// The simulator backend could not be set up (e.g. MuJoCo's model).
    Simulator(String),
    /// Asked to stop before the controller answered.
    Stopped,
    /// A rate factor (simulated seconds per wall second) that is not a positive number.
    RateFactor(f64),
    /// The simulated world refused a command at simulated time `t` (s).
    Backend {
        /// Simulated time of the refused command (s).
        t: f64,
        /// What the backend reported.
        error: BackendError,
    },
}

impl fmt::Display for SimError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SimError::Scenario(e) => e.fmt(f),
            SimError::Camera(e) => e.fmt(f),
            SimError::UnknownJoint { joint, robot } => {
                write!(f, "command_joints: no joint '{joint}' in robot '{robot}'")
            }
            SimError::Dds(e) => e.fmt(f),
            SimError::NoController {
                topic,
                wait_s,
                domain_id,
            } => write!(
                f,
                "no command from the controller on {topic} within {wait_s} s (is `gazestab ros2` running on domain {domain_id}?)"
            ),
            SimError::Simulator(m) => write!(f, "the simulator could not be set up: {m}"),
            SimError::Stopped => f.write_str("stopped before the controller answered"),
            SimError::RateFactor(x) => write!(
                f,
                "rate factor {x}: must be a positive number of simulated seconds per wall second"
            ),
            SimError::Backend { t, error } => write!(f, "at t = {t:.3} s: {error}"),
        }
    }
}

impl std::error::Error for SimError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            SimError::Scenario(e) => Some(e),
            SimError::Camera(e) => Some(e),
            SimError::Dds(e) => Some(e),
            SimError::Backend { error, .. } => Some(error),
            SimError::UnknownJoint { .. }
            | SimError::NoController { .. }
            | SimError::Simulator(_)
            | SimError::Stopped
            | SimError::RateFactor(_) => None,
        }
    }
}

impl From<ScenarioError> for SimError {
    fn from(e: ScenarioError) -> Self {
        SimError::Scenario(e)
    }
}

impl From<CameraError> for SimError {
    fn from(e: CameraError) -> Self {
        SimError::Camera(e)
    }
}

impl From<DdsError> for SimError {
    fn from(e: DdsError) -> Self {
        SimError::Dds(e)
    }
}

/// A `node.toml` that cannot be used; every variant names the file (when there is one) and
/// the key.
#[derive(Debug, Clone, PartialEq)]
pub enum ConfigError {
    /// The file could not be read.
    Io {
        /// The file.
        path: PathBuf,
        /// What the OS said.
        message: String,
    },
    /// The text is not valid TOML for the schema (unknown key, wrong type).
    Parse {
        /// The file, if the text came from one.
        path: Option<PathBuf>,
        /// What the parser said (with the line).
        message: String,
    },
    /// The `[controller]` table (with the `[timeouts]` applied) is refused by the controller.
    Controller {
        /// The file, if the text came from one.
        path: Option<PathBuf>,
        /// The controller's error (it names the key).
        error: ControlError,
    },
    /// A value is out of its range.
    Invalid {
        /// The file, if the text came from one.
        path: Option<PathBuf>,
        /// The key, e.g. `qos.depth`.
        key: String,
        /// The value and what is required, e.g. `= 0: must be 1 to 1000`.
        problem: String,
    },
}

impl ConfigError {
    /// An out-of-range value of `key` (no file yet: [`ConfigError::in_file`] adds it).
    pub fn invalid(key: impl Into<String>, problem: impl Into<String>) -> ConfigError {
        ConfigError::Invalid {
            path: None,
            key: key.into(),
            problem: problem.into(),
        }
    }

    /// The same error, naming the file it came from.
    pub fn in_file(self, file: PathBuf) -> ConfigError {
        match self {
            ConfigError::Parse { message, .. } => ConfigError::Parse {
                path: Some(file),
                message,
            },
            ConfigError::Invalid { key, problem, .. } => ConfigError::Invalid {
                path: Some(file),
                key,
                problem,
            },
            ConfigError::Controller { error, .. } => ConfigError::Controller {
                path: Some(file),
                error,
            },
            io => io,
        }
    }
}

impl fmt::Display for ConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let file = |p: &Option<PathBuf>| p.as_ref().map(|p| format!("{}: ", p.display()));
        match self {
            ConfigError::Io { path, message } => {
                write!(f, "{}: cannot read: {message}", path.display())
            }
            ConfigError::Parse { path, message } => {
                write!(f, "{}{message}", file(path).unwrap_or_default())
            }
            ConfigError::Invalid { path, key, problem } => {
                write!(f, "{}{key} {problem}", file(path).unwrap_or_default())
            }
            ConfigError::Controller { path, error } => write!(
                f,
                "{}{error} (or the [timeouts] table)",
                file(path).unwrap_or_default()
            ),
        }
    }
}

impl std::error::Error for ConfigError {}

/// Why the node could not start, or stopped.
#[derive(Debug)]
pub enum NodeError {
    /// The node configuration.
    Config(ConfigError),
    /// The controller refused its parameters or the robot.
    Controller(ControlError),
    /// `command_joints` names a joint the robot does not have.
    CommandJoint {
        /// The name given.
        name: String,
        /// The robot's name.
        robot: String,
        /// The robot's joints.
        joints: Vec<String>,
    },
    /// The slip estimator refused its settings.
    Slip(FlowError),
    /// A DDS participant, topic, reader or writer could not be made.
    Dds(DdsError),
    /// The receive thread's socket polling failed, or the thread panicked.
    Receive(String),
    /// The MCAP recording (`--record`) could not be created or finished.
    Record(String),
}

impl fmt::Display for NodeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            NodeError::Config(e) => e.fmt(f),
            NodeError::Controller(e) => write!(f, "controller: {e}"),
            NodeError::CommandJoint {
                name,
                robot,
                joints,
            } => write!(
                f,
                "command_joints: no joint '{name}' in robot '{robot}' (its joints: {})",
                joints.join(", ")
            ),
            NodeError::Slip(e) => write!(f, "slip: {e}"),
            NodeError::Dds(e) => e.fmt(f),
            NodeError::Receive(m) => write!(f, "receive thread: {m}"),
            NodeError::Record(m) => write!(f, "--record: {m}"),
        }
    }
}

impl std::error::Error for NodeError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            NodeError::Config(e) => Some(e),
            NodeError::Controller(e) => Some(e),
            NodeError::Slip(e) => Some(e),
            NodeError::Dds(e) => Some(e),
            NodeError::CommandJoint { .. } | NodeError::Receive(_) | NodeError::Record(_) => None,
        }
    }
}

impl From<ConfigError> for NodeError {
    fn from(e: ConfigError) -> Self {
        NodeError::Config(e)
    }
}

impl From<ControlError> for NodeError {
    fn from(e: ControlError) -> Self {
        NodeError::Controller(e)
    }
}

impl From<DdsError> for NodeError {
    fn from(e: DdsError) -> Self {
        NodeError::Dds(e)
    }
}
