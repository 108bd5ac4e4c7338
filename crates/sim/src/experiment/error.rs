//! What can stop a closed-loop run, and what can keep an evaluation camera from being built.

use crate::backend::BackendError;
use crate::scenario::ScenarioError;
use gazestab_core::control::ControlError;
use gazestab_flow::FlowError;
use gazestab_render::RenderError;
use std::fmt;

/// A run that could not start or stopped early.
#[derive(Debug, Clone, PartialEq)]
pub enum ExperimentError {
    /// The scenario cannot be simulated on the robot (the key at fault is named).
    Scenario(ScenarioError),
    /// The controller refused its configuration.
    Controller(ControlError),
    /// The backend refused a command at control time `t` (s).
    Backend {
        /// Control time of the refused command (s).
        t: f64,
        /// What the backend reported.
        error: BackendError,
    },
}

impl fmt::Display for ExperimentError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ExperimentError::Scenario(e) => e.fmt(f),
            ExperimentError::Controller(e) => write!(f, "controller: {e}"),
            ExperimentError::Backend { t, error } => write!(f, "at t = {t:.3} s: {error}"),
        }
    }
}

impl std::error::Error for ExperimentError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            ExperimentError::Scenario(e) => Some(e),
            ExperimentError::Controller(e) => Some(e),
            ExperimentError::Backend { error, .. } => Some(error),
        }
    }
}

impl From<ScenarioError> for ExperimentError {
    fn from(e: ScenarioError) -> Self {
        ExperimentError::Scenario(e)
    }
}

/// An evaluation camera that cannot be built for the robot's intrinsics.
#[derive(Debug)]
pub enum CameraError {
    /// The renderer refused the camera.
    Render(RenderError),
    /// The optical flow or the slip estimator refused their settings or the image size.
    Flow(FlowError),
}

impl fmt::Display for CameraError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CameraError::Render(e) => write!(f, "rendered camera: {e}"),
            CameraError::Flow(e) => write!(f, "rendered camera's optical flow: {e}"),
        }
    }
}

impl std::error::Error for CameraError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            CameraError::Render(e) => Some(e),
            CameraError::Flow(e) => Some(e),
        }
    }
}

impl From<RenderError> for CameraError {
    fn from(e: RenderError) -> Self {
        CameraError::Render(e)
    }
}

impl From<FlowError> for CameraError {
    fn from(e: FlowError) -> Self {
        CameraError::Flow(e)
    }
}

impl From<gazestab_core::robot::IntrinsicsError> for CameraError {
    fn from(e: gazestab_core::robot::IntrinsicsError) -> Self {
        CameraError::Render(e.into())
    }
}
