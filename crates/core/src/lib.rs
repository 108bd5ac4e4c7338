//! # gazestab-core
//!
//! The robot model and the paper's controller, with nothing for images, plots, threads, ROS
//! or the terminal: URDF → kinematic tree ([`model`]), forward kinematics and Jacobians
//! ([`kinematics`]), the head configuration ([`robot`]) and the controllers of Habra et al.,
//! *Multimodal Gaze Stabilization of a Humanoid Robot based on Reafferences* ([`control`]).

pub mod control;
pub mod flags;
pub mod kinematics;
pub mod model;
pub mod rng;
pub mod robot;
