//! The paper's controllers (Fig. 2–4): forward model, VOR, OKR, virtual-linkage IK gaze
//! control, and their combinations, behind one [`Controller`] interface for every backend.
//!
//! [`Controller::step`] is Fig. 4 as a sequence of stages, each in its own module and
//! testable alone: the sensors' [`pathway`]s, the [`forward_model`], the [`comparison`],
//! the [`gaze_ik`], the [`reflexes`] ([`vor`], [`okr`] through the [`eyes`]), the
//! [`combination`] and the [`limits`]; the [`online_calibration`] corrects the sensors'
//! samples before the comparison.

pub mod combination;
pub mod comparison;
pub mod config;
pub mod controller;
pub mod error;
pub mod eyes;
pub mod faults;
pub mod forward_model;
pub mod gaze_ik;
pub mod health;
pub mod history;
pub mod limits;
pub mod okr;
pub mod online_calibration;
pub mod pathway;
pub mod rates;
pub mod reflexes;
pub mod reliability;
pub mod samples;
pub mod version;
pub mod vor;

pub use combination::{Combination, Method, ReflexInput};
pub use comparison::{Afferences, Comparison};
pub use config::ControllerConfig;
pub use controller::{Controller, Diagnostics};
pub use error::ControlError;
pub use faults::Faults;
pub use forward_model::{ForwardModel, Reafference};
pub use gaze_ik::{GazeIk, GazeIkOutput, GazeIkParams};
pub use health::{FaultEvent, FaultLog, Pathway};
pub use online_calibration::{
    CalibrationConfig, CalibrationEstimate, CalibrationStatus, OnlineCalibration,
};
pub use pathway::{EncoderPathway, GyroPathway, Reading, SlipPathway};
pub use rates::{CameraRate, EyeRates, ImageRate};
pub use reflexes::Reflexes;
pub use reliability::Reliability;
pub use samples::{EncoderSample, GyroSample, SlipSample};

#[cfg(test)]
mod tests;
