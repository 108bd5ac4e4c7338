//! MuJoCo as a simulator backend of gazestab (issue 19).
//!
//! Always built (pure Rust, no library needed):
//! - [`mjcf`]: the experiment's world in MJCF, written from our robot model and a scenario
//!   (`gazestab export-mjcf`).
//! - [`inertia`]: the links' documented mass estimates and the joint inertias the actuator
//!   gains follow from.
//!
//! With the `engine` feature (mujoco-rs, linking `libmujoco.so` 3.17.0 from
//! `scripts/setup-mujoco.sh`):
//! - `backend`: `MujocoBackend`, a [`gazestab_sim::Backend`] + [`gazestab_sim::Simulated`]
//!   stepping MuJoCo at 1 kHz, its sensors through our noise and latency models.
//!
//! Every physical parameter and its origin: docs/mujoco.md.

pub mod inertia;
pub mod mjcf;
pub mod mjcf_model;

#[cfg(feature = "engine")]
pub mod backend;
#[cfg(feature = "engine")]
pub mod camera;

pub use mjcf::{world_mjcf, Drive, Names, WorldMjcf};
