//! The paper's controllers (Fig. 2–4): forward model, VOR, OKR, virtual-linkage IK gaze
//! control, and their combinations, behind one [`Controller`] interface for every backend.

pub mod combination;
pub mod config;
pub mod controller;
pub mod eyes;
pub mod faults;
pub mod forward_model;
pub mod gaze_ik;
pub mod health;
pub mod history;
pub mod okr;
pub mod samples;
pub mod vor;

pub use combination::{Combination, Method, ReflexInput};
pub use config::ControllerConfig;
pub use controller::{Afferences, Controller, Diagnostics};
pub use faults::Faults;
pub use forward_model::{ForwardModel, Reafference};
pub use gaze_ik::GazeIk;
pub use health::{FaultEvent, FaultLog, Pathway};
pub use samples::{EncoderSample, GyroSample, SlipSample};

#[cfg(test)]
mod tests;
