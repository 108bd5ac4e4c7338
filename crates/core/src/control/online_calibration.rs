//! Online calibration of the forward model's sensor errors (ours; issue #20 item 4): the
//! gyro's bias (3 axes) and the gyro's and the camera's time offsets, tracked during
//! operation from the afference − reafference residual.
//!
//! **Model.** Against the forward model's encoder-only prediction `ω̂(t)` (eq. 5), a gyro
//! sample stamped `t` reads `ω(t) = ω̂(t + δ_g) + b + n` when the body has no exafference:
//! its residual is `r = ω − ω̂(t) ≈ b + δ_g·dω̂/dt + n`, a linear regression per axis with a
//! shared slope. Over the weighted moments of `r` and `a = dω̂/dt` (exponential averages over
//! [`CalibrationConfig::averaging_time`], a running mean until that much data is in):
//! `δ_g = Σᵢ cov(aᵢ, rᵢ) / Σᵢ var(aᵢ)` and `bᵢ = E[rᵢ] − δ_g·E[aᵢ]`. Likewise a slip over
//! `[t₀, t₁]` reads the mean prediction over `[t₀ + δ_c, t₁ + δ_c]` (eq. 7, the prediction
//! averaged over the two frames): its residual `≈ c + δ_c·ds̄/dt`, whose intercept `c` (a
//! prediction error such as a depth error) is estimated and not applied. A time offset is
//! *observable* only while the robot's own motion excites it: its standard error
//! `√(σ² / (N·Σ var(a)))` (σ² the residual's measured noise variance, `N` the effective number
//! of samples) must be below [`MAX_OFFSET_STD_ERROR_S`]; until then it is held (at 0 at the
//! start) and the bias is estimated with it.
//!
//! **Use.** The estimates correct the samples before the comparison: the gyro reads
//! `ω − b̂`; with [`CalibrationConfig::apply_time_offsets`] it is also taken at `t + δ̂_g` and
//! the slip's frames at `t + δ̂_c`. The regressions use the raw samples, so the corrections
//! do not feed back into the estimates.
//!
//! **Why the time offsets are estimated but not applied by default.** The offset the
//! residual shows is the gyro's relative to the *encoders'*: it also holds the encoders' own
//! lag (a velocity from position differences lags by half a sample, ≈ 5 ms at 100 Hz). That
//! part is real: the IK, fed the same encoders, lags the body by as much, and the VOR fed the
//! residual `δ·dω̂/dt` corrects exactly that lag. Shifting the comparison would take it from
//! the VOR: on ARMAR-III's Self Robot (geometric camera, 30 s) the 2–4 ms offset measured
//! there, applied, makes `reafference-full` 0.4941 deg/s against 0.4905 with the bias alone.
//! A gyro (or camera) whose stamps are late by tens of milliseconds is another matter: set
//! `apply_time_offsets = true` once the reported offset is clearly beyond the encoders'
//! half sample.
//!
//! **When it learns** (the *quiet* test: the robot moves only itself). External motion —
//! the body turned by something the encoders do not measure, or a moving scene — would be
//! learned as a bias, so each learning sample must pass, in order:
//!
//! 1. *no fault*: no failure flag (anything but [`Faults::INFORMATION`]) this step, the
//!    encoders, the gyro and the slip all healthy; learning resumes [`QUIET_TIME_S`] after the
//!    last fault (the short averages below start again);
//! 2. *the slip sees no exafference*: the encoder-only slip residual averaged over
//!    [`QUIET_TIME_S`] is, per component, within `quiet_threshold × σ_s` (its measured
//!    per-sample noise from second differences, at least [`MIN_SLIP_NOISE`]) plus what a camera
//!    offset within its bound explains (`max_time_offset × |ds̄/dt|`). An unmeasured body
//!    rotation moves the image against the prediction, whatever the VOR does (the eyes'
//!    motion is measured by the encoders and predicted);
//! 3. *the gyro residual is small and slowly varying*: averaged over [`QUIET_TIME_S`], within
//!    what the bounded parameters explain, `max_gyro_bias + max_time_offset × |dω̂/dt|`, plus
//!    `quiet_threshold × σ_g` (σ_g its measured per-sample noise).
//!
//! A body rotation slower than the slip's noise threshold and than `max_gyro_bias` cannot be
//! told from a bias: it is learned as one (the VOR then leaves it, the OKR still sees it in
//! the slip). Each estimate moves by at most its rate limit per second
//! ([`CalibrationConfig::gyro_bias_rate`], [`CalibrationConfig::time_offset_rate`]) and stays
//! within its absolute bound ([`CalibrationConfig::max_gyro_bias`],
//! [`CalibrationConfig::max_time_offset`]).
//!
//! **The model-mismatch guard** (status [`CalibrationStatus::ModelMismatch`]). The model
//! above is a bias and a time offset. A rotated or mis-scaled IMU (the controller's head
//! wrong, not the sensor's timing) gives instead `r ≈ A·ω̂ + b + n` with a 3×3 `A ≠ 0`, which
//! the bias and the offset can only explain wrongly (the bias then moves with the motion, the
//! offset goes wherever the samples that pass the quiet test put it). The three signatures
//! are separable: a bias is a constant, an offset is proportional to the *acceleration*
//! `dω̂/dt`, and over any window the rate and its own derivative are nearly uncorrelated
//! (`E[ω̂ᵢ·dω̂ᵢ/dt] = Δ(ω̂ᵢ²)/2T`; in quadrature for a sinusoid). So every quiet gyro sample
//! also feeds exponentially weighted moments (over `averaging_time`, a running mean while
//! filling) of `[ω̂, dω̂/dt, r]`, and per residual axis `i` a least-squares fit of `rᵢ` on
//! `[1, ω̂ₓ, ω̂ᵧ, ω̂_z, dω̂ᵢ/dt]` (centred moments; all three rates because a rotation mixes the
//! axes; the axis's own acceleration with its own slope, so that any time offset is
//! explained first) gives `Vᵢ`, the residual variance the rates explain *beyond* what the
//! acceleration alone explains (`cᵀC⁻¹c − c_a²/C_aa`, with a 1e-6 relative ridge so that a
//! motion exciting fewer than three axes leaves it defined). A pure bias (removed by the
//! centring) and a pure offset (explained by `dω̂ᵢ/dt`) give `Vᵢ ≈ 0`; noise gives
//! `Vᵢ ≈ σᵢ²·χ²₃/N`. The statistic is `m = maxᵢ √(Vᵢ/σᵢ²)` (σᵢ the axis's measured noise, at
//! least [`MIN_GYRO_NOISE`]), the RMS of the rate-proportional part in units of the noise.
//! The guard fires when `m > max(mismatch_threshold, √(MISMATCH_CHI2/N))`: large (above the
//! noise, default 1) *and* significant (`N·Vᵢ/σᵢ² > 30`, which pure noise exceeds with a
//! probability of about 1e-6); it clears below half of that (hysteresis). Where it does not
//! fire it changes nothing: the learning is exactly as without it. The moments take the
//! quiet samples only (those the estimates would learn from): the quiet test passes a rate
//! error only near low rates, but selecting samples by a regressor does not bias a fit that
//! includes it. The statistic is reported as [`CalibrationEstimate::rate_mismatch`].
//!
//! While it holds: the time offsets (gyro and camera) are held, and the bias only moves,
//! at its rate limit, toward the intercept of the guard's own fit, which includes the rate
//! term and so is not biased by it (`bᵢ = E[rᵢ] − βᵀE[z]`; the rate term itself is not
//! applied: the head model is the offline `calibrate`'s job). A rate error is learned as a
//! bias before the guard sees it if the rate has barely varied yet (it is then a constant);
//! the fit's intercept takes it back once the guard fires. The second-order term of a large
//! time offset (`δ²/2·d²ω̂/dt²`, ∝ ω̂ for a sinusoid) is a rate-proportional residual too; at
//! 0.125 Hz and 60 ms it is 0.1 % of the rate, far below the threshold, but a fast motion
//! with a large offset can fire the guard.
//!
//! Fixed size, no allocation, no panic: non-finite samples, predictions or intermediate
//! values are never used, and every estimate stays finite and bounded.

use super::error::ControlError;
use super::faults::Faults;
use super::history::PredictionHistory;
use super::rates::ImageRate;
use super::samples::{GyroSample, SlipSample};
use nalgebra::{Matrix4, SMatrix, SVector, Vector3, Vector4};
use serde::Deserialize;

/// Averaging time (s) of the quiet test's short averages, and the wait after a fault.
pub const QUIET_TIME_S: f64 = 0.5;

/// Largest standard error (s) at which a time offset counts as observable (excited by the
/// robot's own motion).
pub const MAX_OFFSET_STD_ERROR_S: f64 = 0.002;

/// Floor of the slip's per-sample noise (rad/s) in the quiet test: 0.06 °/s, below the
/// resolution of any real optical flow (a simulated, exact slip would otherwise make the test
/// impossible to pass).
pub const MIN_SLIP_NOISE: f64 = 1e-3;

/// Floor of the gyro residual's per-sample noise (rad/s) in the model-mismatch test:
/// 0.006 °/s, below any MEMS gyro's noise (an exact simulated gyro would otherwise make any
/// rate-proportional residual, however small, a mismatch).
pub const MIN_GYRO_NOISE: f64 = 1e-4;

/// Significance of the model-mismatch test: the rate-explained variance times the effective
/// number of samples over the noise variance must exceed this (χ² with 3 degrees of freedom:
/// 30 is exceeded by pure noise with a probability of about 1e-6).
pub const MISMATCH_CHI2: f64 = 30.0;

/// Relative ridge on the diagonal of the mismatch regression's covariance (keeps it
/// invertible when the motion excites fewer than three axes).
const MISMATCH_RIDGE: f64 = 1e-6;

/// Absolute ridge ((rad/s)² or (rad/s²)²): a regressor varying by less than 1e-6 is left out.
const MISMATCH_RIDGE_FLOOR: f64 = 1e-12;

/// Half-span (s) of the central difference of the prediction (its time derivative).
const DERIVATIVE_SPAN_S: f64 = 0.02;

/// The largest time step (s) one learning sample may advance the rate limits by (so that
/// learning after a long pause does not jump).
const MAX_LEARNING_STEP_S: f64 = 0.05;

/// `[calibration]` of a controller configuration (in a scenario's or `node.toml`'s
/// `[controller]` table: `[controller.calibration]`).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct CalibrationConfig {
    /// Online calibration: `true` for every method, `false` for none; absent, the method's
    /// default ([`super::Combination::calibrates_online`]: on for `reafference-full`, off for
    /// the paper's seven).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub online: Option<bool>,
    /// Averaging time (s) of the regressions. Default 10 s: the bias's std from 100 Hz noise
    /// of 1.7e-3 rad/s is then ≈ 5e-5 rad/s, and the bias random walk (≈ 2e-4 rad/s in 30 s)
    /// is followed.
    pub averaging_time: f64,
    /// Absolute bound of each bias component (rad/s). Default 0.02 (1.15 °/s, beyond a raw
    /// MEMS turn-on bias of 0.2–1 °/s).
    pub max_gyro_bias: f64,
    /// Rate limit of each bias component (rad/s per s). Default 1e-3: a typical residual bias
    /// (0.05 °/s = 8.7e-4 rad/s) in about 1 s, the whole bound in 20 s.
    pub gyro_bias_rate: f64,
    /// Absolute bound of each time offset (s). Default 0.1: beyond it the comparison is
    /// meaningless (the history holds 1.28 s).
    pub max_time_offset: f64,
    /// Rate limit of each time offset (s per s). Default 0.01: 40 ms in 4 s.
    pub time_offset_rate: f64,
    /// Multiple of each residual's measured noise allowed in the quiet test. Default 1 (the
    /// 0.5 s averages of pure noise are 5–10 times smaller).
    pub quiet_threshold: f64,
    /// Also apply the estimated time offsets to the samples (they are always estimated and
    /// reported). Default false: see the module's documentation.
    pub apply_time_offsets: bool,
    /// The model-mismatch guard's threshold: learning stops when, on some axis, the part of
    /// the gyro residual that the predicted rotation rate explains (beyond a bias and a time
    /// offset) has an RMS above this multiple of the residual's measured noise (and is
    /// significant). Default 1; a huge value switches the guard off. See the module's
    /// documentation.
    pub mismatch_threshold: f64,
}

impl Default for CalibrationConfig {
    fn default() -> Self {
        CalibrationConfig {
            online: None,
            averaging_time: 10.0,
            max_gyro_bias: 0.02,
            gyro_bias_rate: 1e-3,
            max_time_offset: 0.1,
            time_offset_rate: 0.01,
            quiet_threshold: 1.0,
            apply_time_offsets: false,
            mismatch_threshold: 1.0,
        }
    }
}

impl CalibrationConfig {
    /// Whether online calibration runs, given the method's default.
    pub fn enabled(&self, method_default: bool) -> bool {
        self.online.unwrap_or(method_default)
    }

    /// Checks every value; the error names the key (`calibration.…`).
    pub fn validate(&self) -> Result<(), ControlError> {
        let positive = [
            ("calibration.averaging_time", self.averaging_time),
            ("calibration.quiet_threshold", self.quiet_threshold),
            ("calibration.mismatch_threshold", self.mismatch_threshold),
        ];
        for (key, value) in positive {
            if !(value.is_finite() && value > 0.0) {
                return Err(ControlError::InvalidParameter {
                    key,
                    value,
                    requirement: "a finite number > 0",
                });
            }
        }
        let nonneg = [
            ("calibration.max_gyro_bias", self.max_gyro_bias),
            ("calibration.gyro_bias_rate", self.gyro_bias_rate),
            ("calibration.time_offset_rate", self.time_offset_rate),
        ];
        for (key, value) in nonneg {
            if !(value.is_finite() && value >= 0.0) {
                return Err(ControlError::InvalidParameter {
                    key,
                    value,
                    requirement: "a finite number ≥ 0",
                });
            }
        }
        let m = self.max_time_offset;
        if !(m.is_finite() && (0.0..=0.5).contains(&m)) {
            return Err(ControlError::InvalidParameter {
                key: "calibration.max_time_offset",
                value: m,
                requirement: "a number from 0 to 0.5 s",
            });
        }
        Ok(())
    }
}

/// What the online calibration did at a step.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum CalibrationStatus {
    /// Not enabled for this method and configuration.
    #[default]
    Off,
    /// A fault (or the wait after one): estimates held.
    Frozen,
    /// An exafference was detected (or no sample to learn from): estimates held.
    Exafference,
    /// A quiet sample updated the estimates.
    Learning,
    /// The samples were quiet, but the gyro residual follows the predicted rotation rate (a
    /// rotation or scale error of the IMU, which a bias and a time offset cannot explain):
    /// the time offsets held, the bias moving only toward the fit that includes the rate
    /// term (module docs).
    ModelMismatch,
}

impl CalibrationStatus {
    /// The name printed in logs and diagnostics.
    pub fn as_str(self) -> &'static str {
        match self {
            CalibrationStatus::Off => "off",
            CalibrationStatus::Frozen => "frozen",
            CalibrationStatus::Exafference => "exafference",
            CalibrationStatus::Learning => "learning",
            CalibrationStatus::ModelMismatch => "model_mismatch",
        }
    }
}

/// The online calibration's estimates, as the controller uses them (in the diagnostics).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct CalibrationEstimate {
    /// What the calibration did at this step.
    pub status: CalibrationStatus,
    /// Gyro bias (rad/s, IMU frame), subtracted from every reading.
    pub gyro_bias: Vector3<f64>,
    /// Gyro time offset (s): a reading stamped `t` was measured at `t + offset`.
    pub gyro_time_offset: f64,
    /// Camera time offset (s): a frame stamped `t` was captured at `t + offset`.
    pub camera_time_offset: f64,
    /// Whether the robot's motion has excited the gyro's time offset (its estimate moves).
    pub gyro_offset_observable: bool,
    /// Whether the robot's motion has excited the camera's time offset.
    pub camera_offset_observable: bool,
    /// Quiet gyro samples learned from so far.
    pub gyro_samples: u64,
    /// Quiet slip samples learned from so far.
    pub slip_samples: u64,
    /// The model-mismatch guard's statistic: the largest, over the axes, RMS of the gyro
    /// residual's rate-proportional part divided by the residual's noise (0 until measured).
    pub rate_mismatch: f64,
}

/// Exponentially weighted moments of a regression `r = c + δ·a` with `N` components sharing
/// the slope; a running mean until the averaging time is filled.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Regression<const N: usize> {
    n: f64,
    r: [f64; N],
    a: [f64; N],
    ar: [f64; N],
    aa: [f64; N],
}

impl<const N: usize> Default for Regression<N> {
    fn default() -> Self {
        Regression {
            n: 0.0,
            r: [0.0; N],
            a: [0.0; N],
            ar: [0.0; N],
            aa: [0.0; N],
        }
    }
}

impl<const N: usize> Regression<N> {
    /// Adds a sample (finite, checked by the caller) taken `dt` s after the previous one.
    fn add(&mut self, r: [f64; N], a: [f64; N], dt: f64, tau: f64) {
        self.n += 1.0;
        let w = (1.0 - (-dt / tau).exp()).max(1.0 / self.n).clamp(0.0, 1.0);
        for i in 0..N {
            self.r[i] += w * (r[i] - self.r[i]);
            self.a[i] += w * (a[i] - self.a[i]);
            self.ar[i] += w * (a[i] * r[i] - self.ar[i]);
            self.aa[i] += w * (a[i] * a[i] - self.aa[i]);
        }
        let moments = self.r.iter().chain(&self.a).chain(&self.ar).chain(&self.aa);
        if moments.copied().any(|m| !m.is_finite()) {
            *self = Regression::default(); // overflowed on absurd input: start again
        }
    }

    /// Effective number of samples ([`effective_samples`]).
    fn effective(&self, dt: f64, tau: f64) -> f64 {
        effective_samples(self.n, dt, tau)
    }

    /// The slope if its standard error (noise variance `noise` per sample) is below
    /// [`MAX_OFFSET_STD_ERROR_S`].
    fn slope(&self, noise: f64, n_eff: f64) -> Option<f64> {
        let mut cov = 0.0;
        let mut var = 0.0;
        for i in 0..N {
            cov += self.ar[i] - self.a[i] * self.r[i];
            var += self.aa[i] - self.a[i] * self.a[i];
        }
        if !(var > 0.0 && n_eff > 10.0) {
            return None;
        }
        let se = (noise.max(0.0) / (n_eff * var)).sqrt();
        let slope = cov / var;
        (se.is_finite() && se <= MAX_OFFSET_STD_ERROR_S && slope.is_finite()).then_some(slope)
    }

    /// The intercepts for a given slope.
    fn intercepts(&self, slope: f64) -> [f64; N] {
        std::array::from_fn(|i| self.r[i] - slope * self.a[i])
    }
}

/// Dimension of the guard's sample `[ω̂ (3), dω̂/dt (3), r (3)]`.
const GUARD_DIM: usize = 9;

/// Exponentially weighted mean and covariance of the gyro's quiet samples
/// `[ω̂, dω̂/dt, r]`, and the model-mismatch test on them (module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
struct MismatchGuard {
    n: f64,
    mean: SVector<f64, GUARD_DIM>,
    cov: SMatrix<f64, GUARD_DIM, GUARD_DIM>,
    /// Whether the guard holds the learning (with hysteresis).
    fired: bool,
}

impl Default for MismatchGuard {
    fn default() -> Self {
        MismatchGuard {
            n: 0.0,
            mean: SVector::zeros(),
            cov: SMatrix::zeros(),
            fired: false,
        }
    }
}

impl MismatchGuard {
    /// Adds a quiet sample (finite, checked by the caller): prediction `p`, its derivative
    /// `a`, residual `r`, `dt` s after the previous one.
    fn add(&mut self, p: [f64; 3], a: [f64; 3], r: [f64; 3], dt: f64, tau: f64) {
        self.n += 1.0;
        let w = (1.0 - (-dt / tau).exp()).max(1.0 / self.n).clamp(0.0, 1.0);
        let x = SVector::<f64, GUARD_DIM>::from_fn(|i, _| match i {
            0..=2 => p[i],
            3..=5 => a[i - 3],
            _ => r[i - 6],
        });
        let d = x - self.mean;
        self.mean += w * d;
        self.cov = (1.0 - w) * (self.cov + w * d * d.transpose());
        let state = self.mean.iter().chain(self.cov.iter());
        if state.copied().any(|m| !m.is_finite()) {
            *self = MismatchGuard::default(); // overflowed on absurd input: start again
        }
    }

    /// Effective number of samples ([`effective_samples`]).
    fn effective(&self, dt: f64, tau: f64) -> f64 {
        effective_samples(self.n, dt, tau)
    }

    /// Variance of residual axis `i` explained by the predicted rate `ω̂` (all three axes)
    /// beyond what its own `dω̂ᵢ/dt` explains: `cᵀC⁻¹c − c_a²/C_aa` over the regressors
    /// `[ω̂, dω̂ᵢ/dt]` (centred: the intercept, a bias, is left out). A small ridge keeps
    /// it defined when the motion excites fewer than three axes.
    fn rate_explained(&self, i: usize) -> f64 {
        self.fit(i).map_or(0.0, |(v, _)| v)
    }

    /// The fit of residual axis `i` on `[1, ω̂, dω̂ᵢ/dt]`: the rate-explained variance (as
    /// [`Self::rate_explained`]) and the intercept, the bias that a rate error does not bias.
    fn fit(&self, i: usize) -> Option<(f64, f64)> {
        let idx = [0, 1, 2, 3 + i];
        let ridge = |v: f64| MISMATCH_RIDGE * v.max(0.0) + MISMATCH_RIDGE_FLOOR;
        let c_zz = Matrix4::from_fn(|j, k| {
            let v = self.cov[(idx[j], idx[k])];
            if j == k {
                v + ridge(v)
            } else {
                v
            }
        });
        let c_zr = Vector4::from_fn(|j, _| self.cov[(idx[j], 6 + i)]);
        let beta = c_zz.cholesky()?.solve(&c_zr);
        let offset_only = c_zr[3] * c_zr[3] / c_zz[(3, 3)];
        let v = (c_zr.dot(&beta) - offset_only).max(0.0);
        let means = Vector4::from_fn(|j, _| self.mean[idx[j]]);
        let intercept = self.mean[6 + i] - beta.dot(&means);
        (v.is_finite() && intercept.is_finite()).then_some((v, intercept))
    }

    /// The intercepts of the three axes' fits (module docs), where defined.
    fn intercepts(&self) -> [Option<f64>; 3] {
        std::array::from_fn(|i| self.fit(i).map(|(_, b)| b))
    }

    /// The statistic (largest over the axes of `√(rate-explained variance / σᵢ²)`, σᵢ² the
    /// axis's noise variance, at least [`MIN_GYRO_NOISE`]²) and whether the guard holds the
    /// learning after this test: it fires when the statistic exceeds
    /// `max(threshold, √(MISMATCH_CHI2 / n_eff))` (large and significant) and clears below
    /// half of that.
    fn test(&mut self, noise: [f64; 3], n_eff: f64, threshold: f64) -> (f64, bool) {
        let ratio = (0..3)
            .map(|i| {
                let sigma2 = noise[i].max(MIN_GYRO_NOISE * MIN_GYRO_NOISE);
                (self.rate_explained(i) / sigma2).sqrt()
            })
            .filter(|x| x.is_finite())
            .fold(0.0, f64::max);
        let significance = (MISMATCH_CHI2 / n_eff.max(1.0)).sqrt();
        let limit = threshold.max(significance);
        self.fired = if self.fired {
            ratio >= 0.5 * limit
        } else {
            ratio > limit
        };
        (ratio, self.fired)
    }
}

/// A short exponential average and a noise estimate from second differences, per component.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Quiet<const N: usize> {
    mean: [f64; N],
    derivative: [f64; N],
    /// Samples in the current run of the mean (0 after a reset).
    run: f64,
    prev: [[f64; N]; 2],
    chain: usize,
    noise: [f64; N],
    noise_n: f64,
}

impl<const N: usize> Default for Quiet<N> {
    fn default() -> Self {
        Quiet {
            mean: [0.0; N],
            derivative: [0.0; N],
            run: 0.0,
            prev: [[0.0; N]; 2],
            chain: 0,
            noise: [0.0; N],
            noise_n: 0.0,
        }
    }
}

impl<const N: usize> Quiet<N> {
    /// Restarts the averages (after a fault); the noise estimate is kept.
    fn reset(&mut self) {
        self.run = 0.0;
        self.chain = 0;
    }

    /// Adds a residual `r` and the prediction's derivative `a`, `dt` s after the last.
    fn add(&mut self, r: [f64; N], a: [f64; N], dt: f64, noise_tau: f64) {
        self.run += 1.0;
        let w = (1.0 - (-dt / QUIET_TIME_S).exp())
            .max(1.0 / self.run)
            .clamp(0.0, 1.0);
        for i in 0..N {
            self.mean[i] += w * (r[i] - self.mean[i]);
            self.derivative[i] += w * (a[i] - self.derivative[i]);
        }
        if self.chain == 2 {
            self.noise_n += 1.0;
            let wn = (1.0 - (-dt / noise_tau).exp())
                .max(1.0 / self.noise_n)
                .clamp(0.0, 1.0);
            let [p1, p2] = &self.prev;
            for (((noise, &x), &x1), &x2) in self.noise.iter_mut().zip(&r).zip(p1).zip(p2) {
                let d2 = x - 2.0 * x1 + x2;
                *noise += wn * (d2 * d2 / 6.0 - *noise);
            }
        }
        self.prev[1] = self.prev[0];
        self.prev[0] = r;
        self.chain = (self.chain + 1).min(2);
        let state = self.mean.iter().chain(&self.derivative).chain(&self.noise);
        if state.copied().any(|m| !m.is_finite()) {
            *self = Quiet::default(); // overflowed on absurd input: start again
        }
    }

    /// Whether the short average has filled and every component is within
    /// `k·max(σ, floor) + allowance(|derivative|)`, and the newest residual within three times
    /// the noise term of that (a short average lags: it can cross zero while the signal does
    /// not).
    fn quiet(&self, k: f64, floor: f64, allowance: impl Fn(f64) -> f64) -> bool {
        if self.run < 3.0 || self.noise_n < 1.0 {
            return false;
        }
        (0..N).all(|i| {
            let sigma = self.noise[i].max(0.0).sqrt().max(floor);
            let allowed = allowance(self.derivative[i].abs());
            self.mean[i].abs() <= k * sigma + allowed
                && self.prev[0][i].abs() <= 3.0 * k * sigma + allowed
        })
    }

    /// Mean noise variance over the components.
    fn noise_variance(&self) -> f64 {
        self.noise.iter().sum::<f64>() / N as f64
    }
}

/// Moves `x` toward `target` by at most `step`, then bounds it to `±bound`.
fn approach(x: f64, target: f64, step: f64, bound: f64) -> f64 {
    let next = x + (target - x).clamp(-step, step);
    if next.is_finite() {
        next.clamp(-bound, bound)
    } else {
        x
    }
}

/// The prediction's time derivative at `t` by a central difference over
/// [`DERIVATIVE_SPAN_S`] each side, within the stored span.
fn gyro_derivative(history: &PredictionHistory, t: f64) -> Option<Vector3<f64>> {
    let (t0, t1) = history.span()?;
    let lo = (t - DERIVATIVE_SPAN_S).max(t0);
    let hi = (t + DERIVATIVE_SPAN_S).min(t1);
    if hi - lo < DERIVATIVE_SPAN_S || hi.is_nan() || lo.is_nan() {
        return None;
    }
    let d = (history.gyro_at(hi)? - history.gyro_at(lo)?) / (hi - lo);
    d.iter().all(|x| x.is_finite()).then_some(d)
}

/// The derivative of the slip prediction's mean over `[t_prev + s, t_next + s]` at `s = 0`.
fn slip_derivative(history: &PredictionHistory, s: &SlipSample) -> Option<ImageRate> {
    let (t0, t1) = history.span()?;
    let lo = (-DERIVATIVE_SPAN_S).max(t0 - s.t_prev);
    let hi = DERIVATIVE_SPAN_S.min(t1 - s.t_next);
    if hi - lo < DERIVATIVE_SPAN_S || hi.is_nan() || lo.is_nan() {
        return None;
    }
    let a = history.slip_mean(s.t_prev + lo, s.t_next + lo)?;
    let b = history.slip_mean(s.t_prev + hi, s.t_next + hi)?;
    let d = ImageRate::new((b.u - a.u) / (hi - lo), (b.v - a.v) / (hi - lo));
    d.is_finite().then_some(d)
}

/// What one control step offers the calibration.
#[derive(Debug, Clone, Copy)]
pub struct CalibrationInput<'a> {
    /// The forward model's encoder-only predictions by time.
    pub history: &'a PredictionHistory,
    /// The gyro's raw sample, when the pathway is healthy.
    pub gyro: Option<GyroSample>,
    /// The slip's raw sample, when fresh.
    pub slip: Option<SlipSample>,
    /// Whether the slip pathway may drive the OKR.
    pub slip_healthy: bool,
    /// Every flag raised by the pathways this step.
    pub faults: Faults,
}

/// The online estimator (see the module's documentation).
#[derive(Debug, Clone, PartialEq)]
pub struct OnlineCalibration {
    estimate: CalibrationEstimate,
    gyro: Regression<3>,
    slip: Regression<2>,
    gyro_quiet: Quiet<3>,
    slip_quiet: Quiet<2>,
    guard: MismatchGuard,
    /// Raw time of the last gyro / slip sample seen (`t`, `t_next`).
    last_gyro_t: f64,
    last_slip_t: f64,
    /// Time of the last learning sample of each (for the rate limits).
    learned_gyro_t: f64,
    learned_slip_t: f64,
    /// No learning before this time (a fault's wait).
    frozen_until: f64,
    /// The last corrected samples, keyed by their raw times, so that a sample seen at
    /// several steps is corrected the same way each time.
    corrected_gyro: Option<(GyroSample, GyroSample)>,
    corrected_slip: Option<(SlipSample, SlipSample)>,
}

impl Default for OnlineCalibration {
    fn default() -> Self {
        OnlineCalibration {
            estimate: CalibrationEstimate::default(),
            gyro: Regression::default(),
            slip: Regression::default(),
            gyro_quiet: Quiet::default(),
            slip_quiet: Quiet::default(),
            guard: MismatchGuard::default(),
            last_gyro_t: f64::NEG_INFINITY,
            last_slip_t: f64::NEG_INFINITY,
            learned_gyro_t: f64::NEG_INFINITY,
            learned_slip_t: f64::NEG_INFINITY,
            frozen_until: f64::NEG_INFINITY,
            corrected_gyro: None,
            corrected_slip: None,
        }
    }
}

impl OnlineCalibration {
    /// The estimates in force.
    pub fn estimate(&self) -> CalibrationEstimate {
        self.estimate
    }

    /// Marks the calibration as not running this step (the estimates are kept).
    pub fn set_off(&mut self) {
        self.estimate.status = CalibrationStatus::Off;
    }

    /// The gyro sample corrected by the estimates: `ω − b̂`, at `t + δ̂_g` with
    /// `config.apply_time_offsets`. A sample seen again gets the same correction as the
    /// first time.
    pub fn correct_gyro(&mut self, g: GyroSample, config: &CalibrationConfig) -> GyroSample {
        if let Some((raw, corrected)) = self.corrected_gyro {
            if raw == g {
                return corrected;
            }
        }
        let e = &self.estimate;
        let offset = if config.apply_time_offsets {
            e.gyro_time_offset
        } else {
            0.0
        };
        let c = GyroSample {
            t: g.t + offset,
            omega: g.omega - e.gyro_bias,
        };
        self.corrected_gyro = Some((g, c));
        c
    }

    /// The slip sample with its frames' times corrected by `δ̂_c` with
    /// `config.apply_time_offsets` (else as it is); the same for a sample seen again.
    pub fn correct_slip(&mut self, s: SlipSample, config: &CalibrationConfig) -> SlipSample {
        if !config.apply_time_offsets {
            return s;
        }
        if let Some((raw, corrected)) = self.corrected_slip {
            if raw == s {
                return corrected;
            }
        }
        let d = self.estimate.camera_time_offset;
        let c = SlipSample {
            t_prev: s.t_prev + d,
            t_next: s.t_next + d,
            ..s
        };
        self.corrected_slip = Some((s, c));
        c
    }

    /// Learns from the step's raw samples when they pass the quiet test (module docs);
    /// returns the estimates in force afterwards.
    pub fn update(
        &mut self,
        t: f64,
        input: CalibrationInput<'_>,
        config: &CalibrationConfig,
    ) -> CalibrationEstimate {
        let faulty = !input.faults.without(Faults::INFORMATION).is_empty()
            || input.gyro.is_none()
            || !input.slip_healthy;
        if faulty || !t.is_finite() {
            if t.is_finite() {
                self.frozen_until = t + QUIET_TIME_S;
            }
            self.gyro_quiet.reset();
            self.slip_quiet.reset();
            self.estimate.status = CalibrationStatus::Frozen;
            return self.estimate;
        }
        let tau = config.averaging_time;
        let k = config.quiet_threshold;
        let max_dt = config.max_time_offset;
        let mut status = if t < self.frozen_until {
            CalibrationStatus::Frozen
        } else {
            CalibrationStatus::Exafference
        };

        // The slip first: the quiet test needs its newest average.
        let mut slip_quiet = false;
        if let Some(s) = input.slip.filter(|s| s.t_next > self.last_slip_t) {
            let dt = (s.t_next - self.last_slip_t).min(MAX_LEARNING_STEP_S);
            self.last_slip_t = s.t_next;
            let predicted = input.history.slip_mean(s.t_prev, s.t_next);
            let derivative = slip_derivative(input.history, &s);
            if let (Some(p), Some(d)) = (predicted, derivative) {
                let r = s.rate - p;
                if r.is_finite() {
                    let (r, a) = (r.to_array(), d.to_array());
                    self.slip_quiet.add(r, a, dt, tau);
                    slip_quiet = self.slip_quiet.quiet(k, MIN_SLIP_NOISE, |da| max_dt * da);
                    // Held too while the gyro's guard holds (the head's model is in doubt).
                    if slip_quiet && status != CalibrationStatus::Frozen && !self.guard.fired {
                        let step = (s.t_next - self.learned_slip_t).min(MAX_LEARNING_STEP_S);
                        self.learned_slip_t = s.t_next;
                        self.slip.add(r, a, dt, tau);
                        self.estimate.slip_samples += 1;
                        let n = self.slip.effective(dt, tau);
                        let noise = self.slip_quiet.noise_variance();
                        if let Some(d) = self.slip.slope(noise, n) {
                            self.estimate.camera_offset_observable = true;
                            self.estimate.camera_time_offset = approach(
                                self.estimate.camera_time_offset,
                                d,
                                config.time_offset_rate * step,
                                max_dt,
                            );
                        }
                    }
                }
            }
        } else {
            slip_quiet = self.slip_quiet.quiet(k, MIN_SLIP_NOISE, |da| max_dt * da);
        }

        if let Some(g) = input.gyro.filter(|g| g.t > self.last_gyro_t) {
            let dt = (g.t - self.last_gyro_t).min(MAX_LEARNING_STEP_S);
            self.last_gyro_t = g.t;
            let predicted = input.history.gyro_at(g.t);
            let derivative = gyro_derivative(input.history, g.t);
            if let (Some(p), Some(a)) = (predicted, derivative) {
                let r = g.omega - p;
                if r.iter().all(|x| x.is_finite()) {
                    let (r, a): ([f64; 3], [f64; 3]) = (r.into(), a.into());
                    self.gyro_quiet.add(r, a, dt, tau);
                    let bound = config.max_gyro_bias;
                    let gyro_quiet = self.gyro_quiet.quiet(k, 0.0, |da| bound + max_dt * da);
                    if gyro_quiet && slip_quiet && status != CalibrationStatus::Frozen {
                        if self.mismatch(p.into(), a, r, dt, config) {
                            status = CalibrationStatus::ModelMismatch;
                        } else {
                            status = CalibrationStatus::Learning;
                            self.learn_gyro(g.t, r, a, dt, config);
                        }
                    }
                }
            }
        }
        self.estimate.status = status;
        self.estimate
    }

    /// Adds a quiet gyro sample to the model-mismatch guard; whether it holds the learning.
    /// While it has fired, the bias moves (rate-limited) toward the guard's own intercepts.
    fn mismatch(
        &mut self,
        p: [f64; 3],
        a: [f64; 3],
        r: [f64; 3],
        dt: f64,
        config: &CalibrationConfig,
    ) -> bool {
        let tau = config.averaging_time;
        self.guard.add(p, a, r, dt, tau);
        let n = self.guard.effective(dt, tau);
        let noise = self.gyro_quiet.noise;
        let (ratio, holds) = self.guard.test(noise, n, config.mismatch_threshold);
        self.estimate.rate_mismatch = ratio;
        if self.guard.fired {
            // The bias the fuller model gives, a rate error included (and not applied).
            let step = config.gyro_bias_rate * dt.min(MAX_LEARNING_STEP_S);
            let e = &mut self.estimate;
            for (i, b) in self.guard.intercepts().into_iter().enumerate() {
                if let Some(b) = b {
                    e.gyro_bias[i] = approach(e.gyro_bias[i], b, step, config.max_gyro_bias);
                }
            }
        }
        holds
    }

    /// Updates the gyro's regression and its estimates from a quiet sample at `t`.
    fn learn_gyro(
        &mut self,
        t: f64,
        r: [f64; 3],
        a: [f64; 3],
        dt: f64,
        config: &CalibrationConfig,
    ) {
        let tau = config.averaging_time;
        let bound = config.max_gyro_bias;
        let max_dt = config.max_time_offset;
        let step = (t - self.learned_gyro_t).min(MAX_LEARNING_STEP_S);
        self.learned_gyro_t = t;
        self.gyro.add(r, a, dt, tau);
        self.estimate.gyro_samples += 1;
        let n = self.gyro.effective(dt, tau);
        let noise = self.gyro_quiet.noise_variance();
        let e = &mut self.estimate;
        let slope = self.gyro.slope(noise, n);
        if let Some(d) = slope {
            e.gyro_offset_observable = true;
            e.gyro_time_offset = approach(
                e.gyro_time_offset,
                d,
                config.time_offset_rate * step,
                max_dt,
            );
        }
        // The bias for the offset in force (the target's while it moves).
        let b = self.gyro.intercepts(slope.unwrap_or(e.gyro_time_offset));
        for (i, bi) in b.into_iter().enumerate() {
            e.gyro_bias[i] = approach(e.gyro_bias[i], bi, config.gyro_bias_rate * step, bound);
        }
    }
}

/// Effective number of samples of an exponential average fed `n` samples `dt` apart with
/// averaging time `tau`: `n` while filling, then `(2 − w)/w` with `w = 1 − e^(−dt/τ)`.
fn effective_samples(n: f64, dt: f64, tau: f64) -> f64 {
    let w = 1.0 - (-dt / tau).exp();
    if w > 0.0 {
        n.min((2.0 - w) / w)
    } else {
        n
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Matrix3, Rotation3, Unit};
    use std::f64::consts::TAU;

    /// A deterministic white-ish sequence of unit variance (a 64-bit LCG, uniform × √3).
    fn noise(k: &mut u64) -> f64 {
        *k = k
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((*k >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 12f64.sqrt()
    }

    /// A self-motion: the predicted gyro a 0.125 Hz yaw of 0.38 rad/s amplitude and a slower
    /// pitch, the predicted slip of the same order (the image moves, as under the VOR alone
    /// or during gaze shifts: a stabilized image would not excite the camera's offset).
    fn predicted(t: f64) -> (Vector3<f64>, ImageRate) {
        let w = TAU * 0.125;
        (
            Vector3::new(0.0, 0.1 * (0.7 * w * t).sin(), 0.38 * (w * t).cos()),
            ImageRate::new(0.3 * (w * t).sin(), 0.1 * (w * t).cos()),
        )
    }

    /// The scene of a test: a true bias and offsets, an external rotation (gyro and slip, from
    /// `external(t)`), faults from `fault(t)`; 100 Hz gyro and control, 30 Hz slip.
    struct Run {
        bias: Vector3<f64>,
        gyro_offset: f64,
        camera_offset: f64,
        gyro_noise: f64,
        slip_noise: f64,
        /// A rotation or scale error of the IMU: the gyro reads `(I + rate_error)·ω`.
        rate_error: Matrix3<f64>,
    }

    impl Run {
        fn go(
            &self,
            seconds: f64,
            config: &CalibrationConfig,
            external: impl Fn(f64) -> f64,
            fault: impl Fn(f64) -> bool,
        ) -> (OnlineCalibration, Vec<CalibrationEstimate>) {
            let mut cal = OnlineCalibration::default();
            let mut history = PredictionHistory::default();
            let mut seed = 11;
            let mut out = Vec::new();
            let mut slip = None;
            let steps = (seconds * 100.0) as usize;
            for k in 0..steps {
                let t = k as f64 * 0.01;
                let (g, s) = predicted(t);
                history.push(t, g, s);
                // The gyro sample of the previous step, measured at t − 0.01 + offset.
                let tg = t - 0.01;
                let ext = external(tg + self.gyro_offset);
                let truth = predicted(tg + self.gyro_offset).0;
                let omega = truth
                    + self.rate_error * truth
                    + self.bias
                    + Vector3::new(0.0, 0.0, ext)
                    + Vector3::from_fn(|_, _| self.gyro_noise * noise(&mut seed));
                let gyro = GyroSample { t: tg, omega };
                // A slip every third step over the frames 90 and 57 ms ago (mean over the
                // frames approximated by the midpoint value).
                if k % 3 == 0 && t > 0.1 {
                    let (t0, t1) = (t - 0.09, t - 0.057);
                    let mid = 0.5 * (t0 + t1) + self.camera_offset;
                    let s = predicted(mid).1;
                    let ext = external(mid);
                    slip = Some(SlipSample {
                        t_prev: t0,
                        t_next: t1,
                        rate: ImageRate::new(
                            s.u - ext + self.slip_noise * noise(&mut seed),
                            s.v + self.slip_noise * noise(&mut seed),
                        ),
                        confidence: 1.0,
                        window_mean: None,
                    });
                }
                let faults = if fault(t) {
                    Faults::GYRO_SPIKE
                } else {
                    Faults::NONE
                };
                let input = CalibrationInput {
                    history: &history,
                    gyro: Some(gyro),
                    slip,
                    slip_healthy: true,
                    faults,
                };
                out.push(cal.update(t, input, config));
            }
            (cal, out)
        }
    }

    const QUIET: fn(f64) -> f64 = |_| 0.0;
    const NO_FAULT: fn(f64) -> bool = |_| false;

    fn run(bias: Vector3<f64>, gyro_offset: f64, camera_offset: f64) -> Run {
        Run {
            bias,
            gyro_offset,
            camera_offset,
            gyro_noise: 1.7e-3,
            slip_noise: 3e-3,
            rate_error: Matrix3::zeros(),
        }
    }

    #[test]
    fn a_constant_bias_is_learned_within_5_percent_in_10_s() {
        let b = Vector3::new(1e-3, -2e-3, 3e-3);
        let (cal, _) = run(b, 0.0, 0.0).go(10.0, &CalibrationConfig::default(), QUIET, NO_FAULT);
        let e = cal.estimate();
        assert_eq!(e.status, CalibrationStatus::Learning);
        let err = (e.gyro_bias - b).amax();
        assert!(err < 0.05 * b.amax(), "{:?} vs {b:?}", e.gyro_bias);
        assert!(
            e.gyro_offset_observable && e.gyro_time_offset.abs() < 1e-3,
            "{e:?}"
        );
    }

    #[test]
    fn time_offsets_are_learned_within_2_ms_in_10_s() {
        let b = Vector3::new(0.0, 1e-3, 0.0);
        let (cal, _) =
            run(b, 0.025, -0.04).go(10.0, &CalibrationConfig::default(), QUIET, NO_FAULT);
        let e = cal.estimate();
        assert!(
            (e.gyro_time_offset - 0.025).abs() < 2e-3,
            "gyro offset {}",
            e.gyro_time_offset
        );
        assert!(
            (e.camera_time_offset + 0.04).abs() < 2e-3,
            "camera offset {}",
            e.camera_time_offset
        );
        assert!((e.gyro_bias - b).amax() < 2e-4, "{:?}", e.gyro_bias);
        // The corrections: the bias always, the offsets when asked (the same each time a
        // sample is seen again).
        let mut cal = cal;
        let g = GyroSample {
            t: 10.0,
            omega: Vector3::new(0.1, 0.2, 0.3),
        };
        let s = SlipSample {
            t_prev: 9.9,
            t_next: 9.95,
            rate: ImageRate::new(0.1, 0.0),
            confidence: 1.0,
            window_mean: None,
        };
        let mut config = CalibrationConfig::default();
        let c = cal.correct_gyro(g, &config);
        assert_eq!((c.t, c.omega), (g.t, g.omega - e.gyro_bias));
        assert_eq!(cal.correct_slip(s, &config), s);
        config.apply_time_offsets = true;
        let g = GyroSample { t: 10.01, ..g };
        let c = cal.correct_gyro(g, &config);
        assert_eq!(c.t, g.t + e.gyro_time_offset);
        assert_eq!(cal.correct_gyro(g, &config), c);
        let c = cal.correct_slip(s, &config);
        assert!((c.t_next - s.t_next - e.camera_time_offset).abs() < 1e-12);
    }

    #[test]
    fn steps_are_rate_limited_and_bounded() {
        let config = CalibrationConfig {
            max_gyro_bias: 2e-3,
            ..CalibrationConfig::default()
        };
        let b = Vector3::new(0.0, 0.0, 5e-3);
        let (_, trace) = run(b, 0.0, 0.0).go(10.0, &config, QUIET, NO_FAULT);
        for w in trace.windows(2) {
            let d = (w[1].gyro_bias - w[0].gyro_bias).amax();
            assert!(
                d <= config.gyro_bias_rate * MAX_LEARNING_STEP_S + 1e-15,
                "{d}"
            );
            let d = (w[1].gyro_time_offset - w[0].gyro_time_offset).abs();
            assert!(
                d <= config.time_offset_rate * MAX_LEARNING_STEP_S + 1e-15,
                "{d}"
            );
        }
        let last = trace.last().unwrap();
        assert!((last.gyro_bias.z - 2e-3).abs() < 1e-12, "{last:?}");
    }

    #[test]
    fn an_external_rotation_freezes_the_learning() {
        let b = Vector3::new(0.0, 0.0, 1e-3);
        // The platform turns the body about yaw at 0.125 Hz, 0.3 rad/s: seen by the gyro and
        // (against the prediction) by the slip.
        let ext = |t: f64| 0.3 * (TAU * 0.125 * t).sin();
        let (cal, trace) = run(b, 0.0, 0.0).go(16.0, &CalibrationConfig::default(), ext, NO_FAULT);
        let learning = trace
            .iter()
            .filter(|e| e.status == CalibrationStatus::Learning)
            .count();
        assert!(learning < trace.len() / 20, "{learning} of {}", trace.len());
        let e = cal.estimate();
        // Nothing of the rotation (0.3 rad/s) was learned as a bias.
        assert!(e.gyro_bias.amax() <= b.amax(), "{:?}", e.gyro_bias);
        // Without the rotation, the same run learns all the time.
        let (_, quiet) = run(b, 0.0, 0.0).go(16.0, &CalibrationConfig::default(), QUIET, NO_FAULT);
        let learning = quiet
            .iter()
            .filter(|e| e.status == CalibrationStatus::Learning)
            .count();
        assert!(learning > quiet.len() * 9 / 10, "{learning}");
    }

    #[test]
    fn a_fault_freezes_the_learning() {
        let b = Vector3::new(0.0, 0.0, 2e-3);
        let fault = |t: f64| (2.0..6.0).contains(&t);
        let (_, trace) = run(b, 0.0, 0.0).go(8.0, &CalibrationConfig::default(), QUIET, fault);
        let at = |t: f64| trace[(t * 100.0) as usize];
        let before = at(1.99);
        let end = (100.0 * (6.0 + QUIET_TIME_S)) as usize - 1;
        for (k, e) in trace.iter().enumerate().take(end).skip(200) {
            assert_eq!(
                e.status,
                CalibrationStatus::Frozen,
                "at {} s",
                k as f64 * 0.01
            );
            assert_eq!(e.gyro_bias, before.gyro_bias);
        }
        assert_eq!(at(7.5).status, CalibrationStatus::Learning);
    }

    /// How many steps of a trace have `status`, from `from_s` seconds on.
    fn count(trace: &[CalibrationEstimate], status: CalibrationStatus, from_s: f64) -> usize {
        let skip = (from_s * 100.0) as usize;
        trace
            .iter()
            .skip(skip)
            .filter(|e| e.status == status)
            .count()
    }

    /// The guard switched off (a threshold no statistic reaches).
    fn unguarded() -> CalibrationConfig {
        CalibrationConfig {
            mismatch_threshold: 1e9,
            ..CalibrationConfig::default()
        }
    }

    /// The IMU 10° off about an oblique axis with 1–3 % scale errors (the `miscalibrated`
    /// scenario's), as `(I + E)`: E = R·S − I.
    fn imu_error() -> Matrix3<f64> {
        let axis = Unit::new_normalize(Vector3::new(1.0, 1.0, 0.5));
        let r = Rotation3::from_axis_angle(&axis, 10f64.to_radians());
        let s = Matrix3::from_diagonal(&Vector3::new(1.03, 0.98, 1.01));
        r.matrix() * s - Matrix3::identity()
    }

    #[test]
    fn a_rotation_error_fires_the_guard_and_only_the_fuller_fits_bias_is_learned() {
        let b = Vector3::new(0.0, 0.0, 1e-3);
        let scene = Run {
            rate_error: imu_error(),
            ..run(b, 0.0, 0.0)
        };
        let (cal, trace) = scene.go(20.0, &CalibrationConfig::default(), QUIET, NO_FAULT);
        let e = cal.estimate();
        // Past the first few quiet samples (the test not yet significant), the guard holds
        // every sample quiet enough to learn from.
        assert!(
            count(&trace, CalibrationStatus::Learning, 0.0) < 30,
            "{e:?}"
        );
        let fired = trace
            .iter()
            .position(|e| e.status == CalibrationStatus::ModelMismatch);
        let fired = fired.expect("the guard fires") as f64 * 0.01;
        assert_eq!(
            count(&trace, CalibrationStatus::Learning, fired),
            0,
            "{e:?}"
        );
        assert!(count(&trace, CalibrationStatus::ModelMismatch, 0.0) > 100);
        assert!(e.rate_mismatch > 2.0, "{e:?}");
        // The offsets are held; the bias follows the fit that includes the rate error.
        assert_eq!((e.gyro_time_offset, e.camera_time_offset), (0.0, 0.0));
        assert!((e.gyro_bias - b).amax() < 3e-4, "{e:?}");
        // Without the guard the same run learns, and the estimates wander off the truth.
        let (cal, trace) = scene.go(20.0, &unguarded(), QUIET, NO_FAULT);
        let e = cal.estimate();
        assert!(count(&trace, CalibrationStatus::Learning, 0.0) > 100);
        let off = (e.gyro_bias - b).amax().max(e.gyro_time_offset.abs() * 0.1);
        assert!(off > 1e-3, "{e:?}");
    }

    #[test]
    fn a_scale_error_alone_fires_the_guard() {
        // 3 % on yaw: a residual of 0.011 rad/s at the peak rate, within the quiet test.
        let mut rate_error = Matrix3::zeros();
        rate_error[(2, 2)] = 0.03;
        let scene = Run {
            rate_error,
            ..run(Vector3::zeros(), 0.0, 0.0)
        };
        let (cal, trace) = scene.go(16.0, &CalibrationConfig::default(), QUIET, NO_FAULT);
        let e = cal.estimate();
        // The run starts at the yaw's peak rate, where 3 % of it looks like a bias: it is
        // learned (at the rate limit) until the rate has varied enough, then held.
        let fired = trace
            .iter()
            .position(|e| e.status == CalibrationStatus::ModelMismatch && e.gyro_samples > 0);
        let fired = fired.expect("the guard fires");
        assert!(fired < 300, "fired at step {fired}");
        assert_eq!(count(&trace, CalibrationStatus::Learning, 3.0), 0, "{e:?}");
        // Held from then on: the offset where it was, the bias back to the truth (0) at its
        // rate limit, as the fit that includes the rate error gives it.
        assert_eq!(e.gyro_time_offset, trace[fired].gyro_time_offset);
        assert!(trace[fired].gyro_bias.amax() > 1e-3, "{:?}", trace[fired]);
        assert!(e.gyro_bias.amax() < 2e-4, "{e:?}");
        assert!(e.rate_mismatch > 3.0, "{e:?}");
        // Unguarded, it learns throughout, the yaw rate's error taken for a bias and an offset.
        let (cal, trace) = scene.go(16.0, &unguarded(), QUIET, NO_FAULT);
        assert!(
            count(&trace, CalibrationStatus::Learning, 3.0) > 1200,
            "{:?}",
            cal.estimate()
        );
    }

    #[test]
    fn a_bias_a_time_offset_or_noise_alone_does_not_fire_the_guard() {
        let config = CalibrationConfig::default();
        let b = Vector3::new(1e-3, -2e-3, 3e-3);
        let cases = [
            ("bias", run(b, 0.0, 0.0)),
            ("gyro offset 60 ms", run(Vector3::zeros(), 0.06, -0.04)),
            ("noise", run(Vector3::zeros(), 0.0, 0.0)),
        ];
        for (name, scene) in cases {
            let (cal, trace) = scene.go(16.0, &config, QUIET, NO_FAULT);
            let e = cal.estimate();
            let held = count(&trace, CalibrationStatus::ModelMismatch, 0.0);
            assert_eq!(held, 0, "{name}: {e:?}");
            assert!(
                count(&trace, CalibrationStatus::Learning, 1.5) > 1400,
                "{name}"
            );
            assert!(e.rate_mismatch < 0.5, "{name}: {e:?}");
            assert!((e.gyro_bias - scene.bias).amax() < 2e-4, "{name}: {e:?}");
            let d = e.gyro_time_offset - scene.gyro_offset;
            assert!(d.abs() < 2e-3, "{name}: {e:?}");
        }
    }

    #[test]
    fn where_the_guard_does_not_fire_it_changes_nothing() {
        let scene = run(Vector3::new(1e-3, -2e-3, 3e-3), 0.02, -0.03);
        let (_, guarded) = scene.go(12.0, &CalibrationConfig::default(), QUIET, NO_FAULT);
        let (_, unguarded) = scene.go(12.0, &unguarded(), QUIET, NO_FAULT);
        assert_eq!(guarded.len(), unguarded.len());
        for (k, (g, u)) in guarded.iter().zip(&unguarded).enumerate() {
            // The same to the bit, but for the statistic it reports.
            let g = CalibrationEstimate {
                rate_mismatch: u.rate_mismatch,
                ..*g
            };
            assert_eq!(g, *u, "step {k}");
        }
        assert_eq!(count(&guarded, CalibrationStatus::ModelMismatch, 0.0), 0);
    }

    #[test]
    fn non_finite_input_leaves_the_estimates_finite() {
        let mut cal = OnlineCalibration::default();
        let mut history = PredictionHistory::default();
        let config = CalibrationConfig {
            online: Some(true),
            apply_time_offsets: true,
            ..CalibrationConfig::default()
        };
        let bad = [
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            1e308,
            -1e308,
            0.0,
        ];
        for k in 0..2000 {
            let t = k as f64 * 0.01;
            let x = bad[k % bad.len()];
            let y = bad[(k / 7) % bad.len()];
            history.push(t, Vector3::new(x, 0.1, y), ImageRate::new(y, x));
            let input = CalibrationInput {
                history: &history,
                gyro: Some(GyroSample {
                    t: if k % 13 == 0 { y } else { t },
                    omega: Vector3::new(y, x, 0.01),
                }),
                slip: Some(SlipSample {
                    t_prev: t - 0.05,
                    t_next: if k % 11 == 0 { x } else { t - 0.02 },
                    rate: ImageRate::new(x, 1e-3),
                    confidence: 1.0,
                    window_mean: None,
                }),
                slip_healthy: true,
                faults: Faults::NONE,
            };
            let e = cal.update(if k % 17 == 0 { x } else { t }, input, &config);
            assert!(e.gyro_bias.iter().all(|b| b.is_finite() && b.abs() <= 0.02));
            assert!(e.gyro_time_offset.is_finite() && e.gyro_time_offset.abs() <= 0.1);
            assert!(e.camera_time_offset.is_finite() && e.camera_time_offset.abs() <= 0.1);
            let g = cal.correct_gyro(
                GyroSample {
                    t,
                    omega: Vector3::new(0.1, 0.2, 0.3),
                },
                &config,
            );
            assert!(g.t.is_finite() && g.omega.iter().all(|x| x.is_finite()));
        }
    }

    #[test]
    fn validate_names_the_key() {
        assert!(CalibrationConfig::default().validate().is_ok());
        let c = CalibrationConfig {
            gyro_bias_rate: -1.0,
            ..CalibrationConfig::default()
        };
        let e = c.validate().unwrap_err().to_string();
        assert!(e.contains("controller.calibration.gyro_bias_rate"), "{e}");
        let c = CalibrationConfig {
            max_time_offset: 2.0,
            ..CalibrationConfig::default()
        };
        assert!(c.validate().is_err());
        for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            let c = CalibrationConfig {
                mismatch_threshold: bad,
                ..CalibrationConfig::default()
            };
            let e = c.validate().unwrap_err().to_string();
            assert!(
                e.contains("controller.calibration.mismatch_threshold"),
                "{e}"
            );
        }
    }
}
