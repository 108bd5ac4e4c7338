//! The errors of the DDS helpers ([`super::dds`]) and of the simulator as a ROS 2 robot
//! ([`super::sim`]).

use gazestab_sim::experiment::CameraError;
use gazestab_sim::{BackendError, ScenarioError};
use std::fmt;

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

/// For callers that report errors as text (the node's run loop).
impl From<DdsError> for String {
    fn from(e: DdsError) -> String {
        e.to_string()
    }
}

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
    /// Asked to stop before the controller answered.
    Stopped,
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
            SimError::Stopped => f.write_str("stopped before the controller answered"),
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
            SimError::UnknownJoint { .. } | SimError::NoController { .. } | SimError::Stopped => {
                None
            }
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
