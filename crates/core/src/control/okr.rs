//! The optokinetic reflex (Section II-B, eq. 2, Fig. 2B).

use super::rates::{CameraRate, ImageRate};

/// Eq. (2): rotate the eyes with the retinal slip, `q̇_eye = k_okr·[u̇, v̇]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Okr {
    /// Gain `k_okr` (paper: 0.8).
    pub gain: f64,
}

impl Okr {
    /// Desired camera angular velocity `(ω_x, ω_y)` in the camera frame (rad/s) for a slip
    /// `(u̇, v̇)` (rad/s, scene motion in the image). A camera rate `ω_y` moves the scene by
    /// `u̇ = −ω_y` and `ω_x` by `v̇ = +ω_x` (see [`super::forward_model::image_centre_slip`]),
    /// so following the scene means `ω_y = k·u̇`, `ω_x = −k·v̇`: a scene moving right turns
    /// the eye right.
    pub fn camera_rate(&self, slip: ImageRate) -> CameraRate {
        CameraRate {
            x: -self.gain * slip.v,
            y: self.gain * slip.u,
        }
    }
}
