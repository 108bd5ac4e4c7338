//! Timestamped sensor samples: what every backend (our simulator, ROS 2, a real robot) feeds
//! the controller. Times are seconds on the robot's clock; all angular rates are rad/s.

use super::rates::ImageRate;
use nalgebra::Vector3;

/// Joint encoders at the control rate: positions (rad or m) and velocities of every joint, in
/// the robot model's `q` order. Joints whose role is unknown to the controllers (e.g. the
/// platform) are ignored whatever their value.
#[derive(Debug, Clone, Copy)]
pub struct EncoderSample<'a> {
    /// Measurement time (s).
    pub t: f64,
    /// Joint positions.
    pub q: &'a [f64],
    /// Joint velocities.
    pub qd: &'a [f64],
}

/// One gyroscope reading: angular velocity of the IMU link in the IMU frame (rad/s).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GyroSample {
    /// Time the rate was measured (s), not the time it arrived.
    pub t: f64,
    /// Angular velocity (rad/s) in the IMU frame.
    pub omega: Vector3<f64>,
}

/// One retinal-slip measurement from two camera frames: the image-centre velocity of the
/// scene, `(u̇, v̇)` in rad/s (u̇ > 0: the scene moves right in the image; v̇ > 0: down).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SlipSample {
    /// Capture time of the first frame (s).
    pub t_prev: f64,
    /// Capture time of the second frame (s).
    pub t_next: f64,
    /// Scene velocity at the image centre (rad/s).
    pub rate: ImageRate,
    /// Trust in the estimate, 0 (none) to 1.
    pub confidence: f64,
    /// The **mean** image motion over the measurement window (rad/s, the same convention as
    /// `rate`), when the source measures a window: the uniform motion whose removal leaves the
    /// least RMS flow there, the quantity eq. 9 penalises. `rate` is the robust (median or
    /// centre) estimate. `None`: the source gives `rate` only, which then stands for both.
    /// [`super::Method::ReafferenceFull`] feeds its comparison with this; the paper's methods
    /// use `rate`.
    pub window_mean: Option<ImageRate>,
}
