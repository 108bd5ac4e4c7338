//! Joint encoders, read at the control rate, essentially delay-free (SPEC §4; the paper,
//! Section III-C: "encoder measurements are almost delay-free and accurate").

use super::non_negative;
use gazestab_core::control::EncoderSample;
use serde::Deserialize;

/// Default encoder resolution (rad): a 4096-count/rev (12-bit) magnetic encoder on the motor
/// shaft before a 100:1 harmonic/planetary gear, i.e. 2π / 409 600 ≈ 1.534e-5 rad at the
/// joint — the order of magnitude of the motor-side encoders of small humanoid head joints.
pub const DEFAULT_RESOLUTION_RAD: f64 = std::f64::consts::TAU / 409_600.0;

/// How the encoder velocity is obtained.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum EncoderVelocity {
    /// Backward difference of the quantised positions over one control period (default). A
    /// position encoder measures positions only; this is what a controller reading them at
    /// 100 Hz gets: a 1.5e-3 rad/s quantisation step and a half-period (5 ms) lag, both small
    /// next to the camera's 50–70 ms, and part of the forward model's honest error.
    #[default]
    Difference,
    /// The servo's true velocity (what a motor board estimating velocity at kHz from the
    /// motor encoder would report), unquantised.
    Servo,
}

/// `[sensors.encoder]`.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, serde::Serialize)]
#[serde(default, deny_unknown_fields)]
pub struct EncoderParams {
    /// Position quantum (rad, or m for prismatic joints); 0 = no quantisation.
    /// Default [`DEFAULT_RESOLUTION_RAD`].
    pub resolution_rad: f64,
    /// Velocity source; default [`EncoderVelocity::Difference`].
    pub velocity: EncoderVelocity,
}

impl Default for EncoderParams {
    fn default() -> Self {
        EncoderParams {
            resolution_rad: DEFAULT_RESOLUTION_RAD,
            velocity: EncoderVelocity::Difference,
        }
    }
}

impl EncoderParams {
    /// The first impossible value, as `(key, problem)`.
    pub fn check(&self) -> Result<(), (String, String)> {
        non_negative("resolution_rad", self.resolution_rad, "rad")
    }
}

/// The encoders of every joint, in the model's `q` order; holds the latest reading.
#[derive(Debug, Clone)]
pub struct Encoders {
    params: EncoderParams,
    t: f64,
    q: Vec<f64>,
    qd: Vec<f64>,
    has_previous: bool,
    offsets: Vec<f64>,
}

impl Encoders {
    /// Encoders for `nq` joints; no reading until the first [`Encoders::sample`].
    pub fn new(nq: usize, params: EncoderParams) -> Encoders {
        Encoders {
            params,
            t: 0.0,
            q: vec![0.0; nq],
            qd: vec![0.0; nq],
            has_previous: false,
            offsets: vec![0.0; nq],
        }
    }

    /// Miscalibration: each encoder reads its joint's position plus its offset (`q` order;
    /// missing entries are 0).
    pub fn set_offsets(&mut self, offsets: &[f64]) {
        for (o, v) in self.offsets.iter_mut().zip(offsets) {
            *o = if v.is_finite() { *v } else { 0.0 };
        }
    }

    /// The parameters.
    pub fn params(&self) -> &EncoderParams {
        &self.params
    }

    fn quantise(&self, x: f64) -> f64 {
        let r = self.params.resolution_rad;
        if r > 0.0 {
            r * (x / r).round()
        } else {
            x
        }
    }

    /// Reads the true state `q`, `qd` at time `t` (s). In `Difference` mode the velocity is
    /// `(q_k − q_{k−1}) / (t_k − t_{k−1})` of quantised positions; the first reading, having
    /// no predecessor, reports the true velocity. Allocates nothing. Slices shorter than the
    /// encoder count leave the remaining joints unchanged.
    pub fn sample(&mut self, t: f64, q: &[f64], qd: &[f64]) {
        let dt = t - self.t;
        let differencing =
            self.params.velocity == EncoderVelocity::Difference && self.has_previous && dt > 0.0;
        for i in 0..self.q.len().min(q.len()).min(qd.len()) {
            let qm = self.quantise(q[i] + self.offsets[i]);
            self.qd[i] = if differencing {
                (qm - self.q[i]) / dt
            } else {
                qd[i]
            };
            self.q[i] = qm;
        }
        self.t = t;
        self.has_previous = true;
    }

    /// The latest reading.
    pub fn reading(&self) -> EncoderSample<'_> {
        EncoderSample {
            t: self.t,
            q: &self.q,
            qd: &self.qd,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantises_and_differences() {
        let mut e = Encoders::new(
            1,
            EncoderParams {
                resolution_rad: 0.01,
                velocity: EncoderVelocity::Difference,
            },
        );
        e.sample(0.0, &[0.123], &[5.0]);
        assert!((e.reading().q[0] - 0.12).abs() < 1e-12);
        assert_eq!(e.reading().qd[0], 5.0);
        e.sample(0.01, &[0.1461], &[5.0]);
        assert!((e.reading().q[0] - 0.15).abs() < 1e-12);
        assert!((e.reading().qd[0] - 3.0).abs() < 1e-9);
        assert_eq!(e.reading().t, 0.01);
        assert!((DEFAULT_RESOLUTION_RAD - 1.534e-5).abs() < 1e-8);
    }
}
