//! The simulator: a deterministic [`World`] stepped at 1 kHz from a scenario, sensor models
//! sampling it, and the [`Backend`] boundary the controller talks to (SPEC §4–5).
//!
//! - [`servo`]: joint servos (first-order velocity lag, velocity/acceleration/position limits).
//! - [`perturbation`]: sinusoid and CSV perturbation signals, voluntary gaze shifts.
//! - [`layout`]: where the kitchen and its TV stand, from the robot's eye.
//! - [`world`]: the world state, its step, the TV plane and camera views.
//! - [`sensors`]: encoders, gyroscope, camera clock and the retinal-slip pipeline.
//! - [`backend`]: the controller/robot boundary and its simulated implementation.
//! - [`miscalibration`]: the true robot's sensor errors against the head configuration.
//! - [`faults`]: sensor faults scheduled by a scenario, injected around any backend.
//! - [`scenario`]: the scenario TOML files (built in and from paths).

pub mod backend;
pub mod experiment;
pub mod faults;
pub mod layout;
pub mod miscalibration;
pub mod perturbation;
pub mod scenario;
pub mod sensors;
pub mod servo;
pub mod world;

pub use backend::{Backend, BackendError, SimBackend, Simulated};
pub use perturbation::{CsvError, GazeShift, GazeTarget, Signal, Sinusoid, Trajectory};
pub use scenario::{Scenario, ScenarioError};
pub use sensors::SensorParams;
pub use servo::{Servo, ServoParams};
pub use world::{CameraView, TvPlane, World, WorldError, WORLD_DT, WORLD_RATE_HZ};
