//! # gazestab
//!
//! Multimodal gaze stabilization of a humanoid robot head based on reafferences
//! (Habra, Grotz, Sippel, Asfour, Ronsse). See `README.md`.

pub mod render;
