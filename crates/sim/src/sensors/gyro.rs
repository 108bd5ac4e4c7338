//! The head gyroscope (SPEC §4; the paper's XSens IMU, Section IV-A).
//!
//! Measurement at sample `k` (time `t_k = k / rate`):
//! `ω_meas = clamp(R_imuᵀ·ω_imu + b_k + σ_w·n_k, ±range)`, with `ω_imu` the true world angular
//! velocity of the IMU link, `n_k` standard normal per axis, `σ_w = noise_density·√rate`
//! (white noise of one-sided density `noise_density` sampled at `rate`), and the bias
//! `b_{k+1} = b_k + bias_random_walk·√(1/rate)·m_k`, `b_0 ~ N(0, initial_bias_std²)` per
//! axis, all drawn from the scenario's seed. The sample reaches the controller `delay_s`
//! later (rounded to the world step), carrying its measurement time.

use super::{non_negative, positive};
use gazestab_core::control::GyroSample;
use gazestab_core::rng::Rng;
use nalgebra::Vector3;
use serde::Deserialize;
use std::collections::VecDeque;

/// Stream label of the gyro's random numbers within a seed (see [`Rng::fork`]).
pub const GYRO_RNG_STREAM: u64 = 0x6779_726f; // "gyro"

/// Default white-noise density (rad/s/√Hz): 0.01 °/s/√Hz, the XSens MTi-100-series datasheet
/// value (and that of other tactical-grade MEMS units such as the ADIS16448: 1.7e-4
/// rad/s/√Hz). At 100 Hz this gives σ ≈ 1.7e-3 rad/s (0.1 °/s) per sample.
pub const DEFAULT_NOISE_DENSITY: f64 = 0.01 * std::f64::consts::PI / 180.0;

/// Default bias random walk (rad/s/√s = rad/s²/√Hz): 4e-5, the order of the ADIS16448's
/// Allan-variance rate random walk (3.9e-5) used in common visual-inertial calibrations;
/// the bias wanders by ≈ 2e-4 rad/s (0.013 °/s) over a 30 s run.
pub const DEFAULT_BIAS_RANDOM_WALK: f64 = 4.0e-5;

/// Default standard deviation of the constant turn-on bias (rad/s): 0.05 °/s, the residual
/// of an at-rest bias calibration at start-up (the raw XSens MTi-100 bias repeatability is
/// 0.2 °/s). Uncorrected, it makes a pure VOR drift by ≈ 1.5° over 30 s.
pub const DEFAULT_INITIAL_BIAS_STD: f64 = 0.05 * std::f64::consts::PI / 180.0;

/// Default delivery delay (s): one 100 Hz sample (SPEC §4), standing for the unit's internal
/// filtering and the bus transfer.
pub const DEFAULT_DELAY_S: f64 = 0.01;

/// Default measurement range (rad/s): ±450 °/s, the XSens MTi's standard range.
pub const DEFAULT_RANGE: f64 = 450.0 * std::f64::consts::PI / 180.0;

/// `[sensors.gyro]`.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, serde::Serialize)]
#[serde(default, deny_unknown_fields)]
pub struct GyroParams {
    /// Sample rate (Hz); `None` = the robot's `imu.rate_hz` (100 Hz for ARMAR-III). Must be a
    /// whole number of world steps (1 kHz / rate integer).
    pub rate_hz: Option<f64>,
    /// White-noise density (rad/s/√Hz), default [`DEFAULT_NOISE_DENSITY`].
    pub noise_density: f64,
    /// Bias random walk (rad/s/√s), default [`DEFAULT_BIAS_RANDOM_WALK`].
    pub bias_random_walk: f64,
    /// Standard deviation of the constant initial bias (rad/s), default
    /// [`DEFAULT_INITIAL_BIAS_STD`].
    pub initial_bias_std: f64,
    /// Delivery delay (s), default [`DEFAULT_DELAY_S`].
    pub delay_s: f64,
    /// Saturation (rad/s), default [`DEFAULT_RANGE`].
    pub range: f64,
}

impl Default for GyroParams {
    fn default() -> Self {
        GyroParams {
            rate_hz: None,
            noise_density: DEFAULT_NOISE_DENSITY,
            bias_random_walk: DEFAULT_BIAS_RANDOM_WALK,
            initial_bias_std: DEFAULT_INITIAL_BIAS_STD,
            delay_s: DEFAULT_DELAY_S,
            range: DEFAULT_RANGE,
        }
    }
}

impl GyroParams {
    /// Noise-free, bias-free, delay-free parameters (for tests and ablations).
    pub fn ideal() -> GyroParams {
        GyroParams {
            noise_density: 0.0,
            bias_random_walk: 0.0,
            initial_bias_std: 0.0,
            delay_s: 0.0,
            ..GyroParams::default()
        }
    }

    /// The first impossible value, as `(key, problem)`.
    pub fn check(&self) -> Result<(), (String, String)> {
        if let Some(r) = self.rate_hz {
            positive("rate_hz", r, "Hz")?;
        }
        non_negative("noise_density", self.noise_density, "rad/s/√Hz")?;
        non_negative("bias_random_walk", self.bias_random_walk, "rad/s/√s")?;
        non_negative("initial_bias_std", self.initial_bias_std, "rad/s")?;
        non_negative("delay_s", self.delay_s, "s")?;
        positive("range", self.range, "rad/s")
    }
}

/// A simulated gyroscope sampled on the world's step clock.
#[derive(Debug, Clone)]
pub struct Gyro {
    params: GyroParams,
    world_rate_hz: f64,
    period_steps: u64,
    delay_steps: u64,
    sigma_white: f64,
    sigma_walk: f64,
    bias: Vector3<f64>,
    rng: Rng,
    pending: VecDeque<(u64, GyroSample)>,
    stamp_offset: f64,
    extra_delay_steps: u64,
}

impl Gyro {
    /// A gyro sampling at `rate_hz` on a world clock of `world_rate_hz` steps per second, its
    /// randomness drawn from `seed`. Errors name the parameter: a rate that is not a whole number of
    /// world steps, or an impossible value.
    pub fn new(
        params: GyroParams,
        rate_hz: f64,
        world_rate_hz: f64,
        seed: u64,
    ) -> Result<Gyro, (String, String)> {
        params.check()?;
        positive("rate_hz", rate_hz, "Hz")?;
        let period_steps = whole_steps(world_rate_hz, rate_hz).ok_or_else(|| {
            (
                "rate_hz".to_string(),
                format!("{rate_hz} Hz is not a whole number of {world_rate_hz} Hz world steps"),
            )
        })?;
        let delay_steps = (params.delay_s * world_rate_hz).round() as u64;
        let mut rng = Rng::fork(seed, GYRO_RNG_STREAM);
        let s0 = params.initial_bias_std;
        let bias = Vector3::new(s0 * rng.normal(), s0 * rng.normal(), s0 * rng.normal());
        let capacity = (delay_steps / period_steps) as usize + 64;
        Ok(Gyro {
            params,
            world_rate_hz,
            period_steps,
            delay_steps,
            sigma_white: params.noise_density * rate_hz.sqrt(),
            sigma_walk: params.bias_random_walk * (1.0 / rate_hz).sqrt(),
            bias,
            rng,
            pending: VecDeque::with_capacity(capacity),
            stamp_offset: 0.0,
            extra_delay_steps: 0,
        })
    }

    /// Miscalibration: stamps each sample `offset_s` after its measurement and, for a
    /// positive offset, delivers it that much later too (rounded to the world step).
    pub fn set_time_offset(&mut self, offset_s: f64) {
        if offset_s.is_finite() {
            self.stamp_offset = offset_s;
            self.extra_delay_steps = (offset_s.max(0.0) * self.world_rate_hz).round() as u64;
            let extra = (self.extra_delay_steps / self.period_steps) as usize;
            self.pending.reserve(extra);
        }
    }

    /// The parameters.
    pub fn params(&self) -> &GyroParams {
        &self.params
    }

    /// World steps between samples.
    pub fn period_steps(&self) -> u64 {
        self.period_steps
    }

    /// World steps between measurement and delivery.
    pub fn delay_steps(&self) -> u64 {
        self.delay_steps
    }

    /// Per-sample white-noise standard deviation (rad/s).
    pub fn sigma_white(&self) -> f64 {
        self.sigma_white
    }

    /// Current bias (rad/s), IMU frame.
    pub fn bias(&self) -> Vector3<f64> {
        self.bias
    }

    /// Called at every world step `step` with the true angular velocity of the IMU link in
    /// the IMU frame (rad/s); measures when `step` is a sample instant. Allocates nothing
    /// while fewer than ~64 samples wait undelivered.
    pub fn update(&mut self, step: u64, omega_imu: &Vector3<f64>) {
        if !step.is_multiple_of(self.period_steps) {
            return;
        }
        let r = self.params.range;
        let mut omega = Vector3::zeros();
        for i in 0..3 {
            let noisy = omega_imu[i] + self.bias[i] + self.sigma_white * self.rng.normal();
            omega[i] = noisy.clamp(-r, r);
        }
        for i in 0..3 {
            self.bias[i] += self.sigma_walk * self.rng.normal();
        }
        let sample = GyroSample {
            t: step as f64 / self.world_rate_hz + self.stamp_offset,
            omega,
        };
        self.pending
            .push_back((step + self.delay_steps + self.extra_delay_steps, sample));
    }

    /// Appends to `out` every sample delivered by world step `step`, oldest first.
    pub fn drain_due(&mut self, step: u64, out: &mut Vec<GyroSample>) {
        while let Some(&(due, sample)) = self.pending.front() {
            if due > step {
                break;
            }
            out.push(sample);
            self.pending.pop_front();
        }
    }
}

/// `world_rate_hz / rate_hz` (world steps per period) if it is a whole number ≥ 1 (to 1e-6
/// relative).
pub(crate) fn whole_steps(world_rate_hz: f64, rate_hz: f64) -> Option<u64> {
    let n = world_rate_hz / rate_hz;
    let r = n.round();
    if n.is_finite() && r >= 1.0 && (n - r).abs() <= 1e-6 * r {
        Some(r as u64)
    } else {
        None
    }
}
