//! The paper's controllers (Fig. 2–4): forward model, VOR, OKR, virtual-linkage IK gaze
//! control, and their combinations.

pub mod samples;

pub use samples::{EncoderSample, GyroSample, SlipSample};
