//! The two-component rates the controller passes between its stages: the scene's velocity
//! in the image, the camera rotation the reflexes ask for, and the eye joints' velocities.

use std::ops::Sub;

/// Scene velocity at the image centre, `(u̇, v̇)` in rad/s (pixels/s divided by the focal
/// length; u̇ > 0: the scene moves right in the image, v̇ > 0: down): retinal slip and its
/// prediction (eq. 7).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ImageRate {
    /// Horizontal rate u̇ (rad/s).
    pub u: f64,
    /// Vertical rate v̇ (rad/s).
    pub v: f64,
}

impl ImageRate {
    /// `(u̇, v̇)`.
    pub fn new(u: f64, v: f64) -> ImageRate {
        ImageRate { u, v }
    }

    /// True if both components are finite.
    pub fn is_finite(self) -> bool {
        self.u.is_finite() && self.v.is_finite()
    }

    /// `[u̇, v̇]`, the order of logs and messages.
    pub fn to_array(self) -> [f64; 2] {
        [self.u, self.v]
    }
}

impl From<[f64; 2]> for ImageRate {
    fn from([u, v]: [f64; 2]) -> ImageRate {
        ImageRate { u, v }
    }
}

impl From<ImageRate> for [f64; 2] {
    fn from(r: ImageRate) -> [f64; 2] {
        r.to_array()
    }
}

impl Sub for ImageRate {
    type Output = ImageRate;
    /// Component-wise difference: afference − reafference is the exafference.
    fn sub(self, other: ImageRate) -> ImageRate {
        ImageRate {
            u: self.u - other.u,
            v: self.v - other.v,
        }
    }
}

/// Camera angular velocity across the line of sight, `(ω_x, ω_y)` in the camera frame
/// (rad/s): what a reflex asks the eyes to produce (eqs. 1–2 before the eye map).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct CameraRate {
    /// About the camera's x axis (vertical gaze motion).
    pub x: f64,
    /// About the camera's y axis (horizontal gaze motion).
    pub y: f64,
}

/// Velocities of the two eye joints, `(q̇_tilt, q̇_pan)` (rad/s).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct EyeRates {
    /// Eye tilt velocity.
    pub tilt: f64,
    /// Eye pan velocity (followers copy it).
    pub pan: f64,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn image_rate_converts_and_subtracts_by_component() {
        let a = ImageRate::from([0.3, -0.1]);
        assert_eq!(a, ImageRate::new(0.3, -0.1));
        assert_eq!(
            <[f64; 2]>::from(a - ImageRate::new(0.1, 0.1)),
            [0.3 - 0.1, -0.1 - 0.1]
        );
    }
}
