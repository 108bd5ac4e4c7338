//! MuJoCo as a simulator backend of gazestab (issue 19).
//!
//! Always built (pure Rust, no library needed):
//! - [`mjcf`]: the experiment's world in MJCF, written from our robot model and a scenario
//!   (`gazestab export-mjcf`).
//! - [`inertia`]: the links' documented mass estimates and the joint inertias the actuator
//!   gains follow from.
//! - [`mjcf_model`]: our kinematic model (and a [`gazestab_core::robot::Robot`]) from an MJCF
//!   robot, for robots described only in MJCF.
//!
//! With the `engine` feature (mujoco-rs, linking `libmujoco.so` 3.17.0 from
//! `scripts/setup-mujoco.sh`):
//! - `backend`: `MujocoBackend`, a [`gazestab_sim::Backend`] + [`gazestab_sim::Simulated`]
//!   stepping MuJoCo at 1 kHz, its sensors through our noise and latency models.
//! - `camera`: `MujocoFrames`, MuJoCo's offscreen renderer (EGL) as the rendered evaluation
//!   camera's image source.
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
