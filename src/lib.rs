//! # gazestab
//!
//! Multimodal gaze stabilization of a humanoid robot head based on reafferences
//! (Habra, Grotz, Sippel, Asfour, Ronsse). See `README.md`.
//!
//! This crate is the command-line tool's library: the paper's experiment matrix ([`paper`]),
//! its report ([`report`]) and the fault matrix ([`fault_matrix`]). It re-exports the
//! workspace's crates under their module names, so `gazestab::control` is
//! [`gazestab_core::control`], `gazestab::flow` is [`gazestab_flow`], and so on. A team that
//! embeds only the controller depends on `gazestab-core` alone.

pub use gazestab_core::{control, kinematics, model, rng, robot};
pub use gazestab_flow as flow;
pub use gazestab_render as render;
pub use gazestab_ros2 as ros2;
pub use gazestab_sim as sim;
pub use gazestab_sim::experiment;

pub mod backend;
pub mod calibration;
pub mod fault_matrix;
pub mod paper;
pub mod report;
