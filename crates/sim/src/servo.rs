//! A joint servo tracking a velocity reference (SPEC §4).
//!
//! Model: the joint velocity `v` follows the reference `v_ref` through a first-order lag,
//! `τ·v̇ = v_ref − v`, with the reference saturated at the velocity limit and the acceleration
//! `|v̇|` saturated at the acceleration limit; the position stops at the URDF limits (a hard
//! stop: velocity set to zero there). Within one step the reference is constant (zero-order
//! hold), and [`Servo::step`] integrates this piecewise-smooth model *exactly*: an
//! acceleration-saturated arc (constant `±a_max`) while `|v_ref − v| > a_max·τ`, then the
//! exponential approach. The lag stands for the current loop and motor inertia of a
//! velocity-controlled joint; τ ≈ 20–30 ms is typical of small geared DC head motors.

/// Default servo time constant (s): 25 ms, the middle of SPEC §4's 20–30 ms.
pub const DEFAULT_TAU_S: f64 = 0.025;

/// Parameters of one joint servo.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ServoParams {
    /// Velocity-lag time constant τ (s), ≥ 0 (0: the velocity follows the reference at once,
    /// up to the acceleration limit).
    pub tau_s: f64,
    /// Velocity limit (rad/s or m/s), > 0 (may be `inf`).
    pub velocity_limit: f64,
    /// Acceleration limit (rad/s² or m/s²), > 0 (may be `inf`).
    pub acceleration_limit: f64,
    /// Lower position limit (rad or m), may be `-inf`.
    pub lower: f64,
    /// Upper position limit (rad or m), may be `+inf`.
    pub upper: f64,
}

/// A servo discretised at a fixed step; holds no joint state (the world does).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Servo {
    params: ServoParams,
    dt: f64,
    /// `a_max·τ`: velocity error above which the acceleration saturates.
    saturation_error: f64,
}

impl Servo {
    /// A servo stepped every `dt` seconds. Returns a description of the first impossible
    /// parameter (negative or NaN τ, non-positive limits, `lower > upper`, `dt ≤ 0`).
    pub fn new(params: ServoParams, dt: f64) -> Result<Servo, String> {
        let p = &params;
        if !(p.tau_s.is_finite() && p.tau_s >= 0.0) {
            return Err(format!(
                "servo time constant {} s must be finite and ≥ 0",
                p.tau_s
            ));
        }
        if p.velocity_limit.is_nan() || p.velocity_limit <= 0.0 {
            return Err(format!(
                "velocity limit {} must be positive",
                p.velocity_limit
            ));
        }
        if p.acceleration_limit.is_nan() || p.acceleration_limit <= 0.0 {
            return Err(format!(
                "acceleration limit {} must be positive",
                p.acceleration_limit
            ));
        }
        if p.lower.is_nan() || p.upper.is_nan() || p.lower > p.upper {
            return Err(format!(
                "position limits [{}, {}] are empty",
                p.lower, p.upper
            ));
        }
        if !(dt.is_finite() && dt > 0.0) {
            return Err(format!("step {dt} s must be positive and finite"));
        }
        let saturation_error = if p.acceleration_limit.is_infinite() {
            f64::INFINITY
        } else {
            p.acceleration_limit * p.tau_s
        };
        Ok(Servo {
            params,
            dt,
            saturation_error,
        })
    }

    /// The parameters.
    pub fn params(&self) -> &ServoParams {
        &self.params
    }

    /// The step (s).
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// Advances position `q` and velocity `qd` by one step under velocity reference
    /// `reference` (held constant over the step). A non-finite reference counts as 0.
    pub fn step(&self, q: &mut f64, qd: &mut f64, reference: f64) {
        let p = &self.params;
        let reference = if reference.is_finite() {
            reference
        } else {
            0.0
        };
        let vr = reference.clamp(-p.velocity_limit, p.velocity_limit);
        let (mut x, mut v) = (*q, *qd);
        let mut rest = self.dt;
        let error = vr - v;
        if error.abs() > self.saturation_error {
            // Constant acceleration until the lag's own acceleration drops to a_max.
            let a = p.acceleration_limit.copysign(error);
            let t_sat = ((error.abs() - self.saturation_error) / p.acceleration_limit).min(rest);
            x += v * t_sat + 0.5 * a * t_sat * t_sat;
            v += a * t_sat;
            rest -= t_sat;
        }
        if rest > 0.0 {
            // Exact solution of τ·v̇ = v_ref − v over `rest`.
            let (decay, integral) = if p.tau_s > 0.0 {
                let d = (-rest / p.tau_s).exp();
                (d, p.tau_s * (1.0 - d))
            } else {
                (0.0, 0.0)
            };
            x += vr * rest + (v - vr) * integral;
            v = vr + (v - vr) * decay;
        }
        if x >= p.upper {
            x = p.upper;
            v = v.min(0.0);
        } else if x <= p.lower {
            x = p.lower;
            v = v.max(0.0);
        }
        *q = x;
        *qd = v;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn servo(tau: f64, vmax: f64, amax: f64, lo: f64, hi: f64) -> Servo {
        Servo::new(
            ServoParams {
                tau_s: tau,
                velocity_limit: vmax,
                acceleration_limit: amax,
                lower: lo,
                upper: hi,
            },
            1e-3,
        )
        .unwrap()
    }

    #[test]
    fn step_response_reaches_63_percent_at_tau() {
        let s = servo(0.025, 3.0, f64::INFINITY, -10.0, 10.0);
        let (mut q, mut v) = (0.0, 0.0);
        for _ in 0..25 {
            s.step(&mut q, &mut v, 1.0);
        }
        assert!((v - (1.0 - (-1.0f64).exp())).abs() < 1e-12, "v(τ) = {v}");
        // Position = ∫ v = t − τ(1 − e^{−t/τ}) at t = τ.
        let expected = 0.025 - 0.025 * (1.0 - (-1.0f64).exp());
        assert!((q - expected).abs() < 1e-12, "q(τ) = {q}");
    }

    #[test]
    fn velocity_and_acceleration_limits_hold() {
        let (vmax, amax) = (1.5, 20.0);
        let s = servo(0.025, vmax, amax, -10.0, 10.0);
        let (mut q, mut v) = (0.0, 0.0);
        let mut prev = v;
        let mut reached_limit = false;
        for k in 0..400 {
            let reference = if k < 200 { 100.0 } else { -100.0 };
            s.step(&mut q, &mut v, reference);
            assert!(v.abs() <= vmax + 1e-12, "v = {v}");
            assert!(
                ((v - prev) / 1e-3).abs() <= amax * (1.0 + 1e-9),
                "a too large"
            );
            reached_limit |= (v - vmax).abs() < 5e-3;
            prev = v;
        }
        assert!(reached_limit);
        // Acceleration-limited start is a parabola: after 10 ms, v = 0.2 rad/s, q = 1 mm.
        let (mut q, mut v) = (0.0, 0.0);
        for _ in 0..10 {
            s.step(&mut q, &mut v, 100.0);
        }
        assert!((v - 0.2).abs() < 1e-12 && (q - 0.001).abs() < 1e-12);
    }

    #[test]
    fn exact_discretisation_does_not_depend_on_the_step_split() {
        // Saturated-then-exponential within one step equals the same motion in small steps.
        let p = ServoParams {
            tau_s: 0.02,
            velocity_limit: 5.0,
            acceleration_limit: 30.0,
            lower: -10.0,
            upper: 10.0,
        };
        let big = Servo::new(p, 0.05).unwrap();
        let small = Servo::new(p, 0.05 / 1000.0).unwrap();
        let (mut q1, mut v1) = (0.0, 0.0);
        big.step(&mut q1, &mut v1, 1.0);
        let (mut q2, mut v2) = (0.0, 0.0);
        for _ in 0..1000 {
            small.step(&mut q2, &mut v2, 1.0);
        }
        assert!(
            (v1 - v2).abs() < 1e-9 && (q1 - q2).abs() < 1e-9,
            "{v1} {v2} {q1} {q2}"
        );
    }

    #[test]
    fn position_limit_stops_the_joint() {
        let s = servo(0.025, 3.0, 60.0, -0.524, 0.524);
        let (mut q, mut v) = (0.0, 0.0);
        for _ in 0..2000 {
            s.step(&mut q, &mut v, 3.0);
            assert!(q <= 0.524);
        }
        assert_eq!(q, 0.524);
        assert_eq!(v, 0.0);
        // It leaves the stop when commanded back.
        for _ in 0..100 {
            s.step(&mut q, &mut v, -1.0);
        }
        assert!(q < 0.524 && v < 0.0);
        assert!(servo(0.025, 1.0, 1.0, 0.0, 0.0).params().lower == 0.0);
        assert!(Servo::new(
            ServoParams {
                tau_s: -1.0,
                ..*s.params()
            },
            1e-3
        )
        .is_err());
    }
}
