//! # gazestab
//!
//! Multimodal gaze stabilization of a humanoid robot head based on reafferences
//! (Habra, Grotz, Sippel, Asfour, Ronsse). See `README.md`.

pub mod control;
pub mod experiment;
pub mod fault_matrix;
pub mod flow;
pub mod kinematics;
pub mod model;
pub mod paper;
pub mod render;
pub mod report;
pub mod rng;
pub mod robot;
pub mod ros2;
pub mod sim;
