//! How much of a reflex's input is signal (ours, [`super::Method::ReafferenceFull`] only): a
//! Wiener-like weight per component, from online estimates of the input's noise variance and
//! of its mean square.
//!
//! The exafference a reflex is fed is what the robot did not cause itself *plus* the sensor's
//! noise. When the body is still (External Target for the VOR) or the forward model explains
//! everything (Self Robot), the exafference is little more than noise, and a reflex with gain
//! 1 (VOR) or 0.8 (OKR) writes that noise into the eyes. For an input `x = s + n` with white
//! noise `n` of variance `N` and a signal of power `S`, the least-squares gain is
//! `S / (S + N) = 1 − N / E[x²]`. Both are estimated per component with exponential moving
//! averages over [`ControllerConfig::reliability_time`] s:
//!
//! - the mean square `E[x²]`;
//! - the noise variance from second differences, `N ≈ E[(x_k − 2x_{k−1} + x_{k−2})²] / 6`
//!   (exact for white noise; a signal slow against the sample rate, as every body or target
//!   motion here, contributes almost nothing, and a constant or linearly changing one not at
//!   all).
//!
//! The weight is `clamp(1 − N / E[x²], 0, 1)`; 1 (the paper's reflex) until three samples
//! have been seen. Only new samples update the estimates (a slip is used for several control
//! steps); a missing sample breaks the chain of differences, so that a gap is not taken for
//! noise. Fixed size, no allocation, no panic: non-finite inputs are not used.
//!
//! [`ControllerConfig::reliability_time`]: super::ControllerConfig::reliability_time

/// The estimator for an input of `N` components.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reliability<const N: usize> {
    /// Time of the newest sample used (s).
    last_t: f64,
    /// The two previous samples, newest first, and how many of them are valid (0–2).
    prev: [[f64; N]; 2],
    chain: usize,
    /// Moving averages of `x²` and of the squared second difference / 6.
    mean_square: [f64; N],
    noise: [f64; N],
    /// Whether `noise` holds at least one second difference.
    estimated: bool,
    weight: [f64; N],
}

impl<const N: usize> Default for Reliability<N> {
    fn default() -> Self {
        Reliability {
            last_t: f64::NEG_INFINITY,
            prev: [[0.0; N]; 2],
            chain: 0,
            mean_square: [0.0; N],
            noise: [0.0; N],
            estimated: false,
            weight: [1.0; N],
        }
    }
}

impl<const N: usize> Reliability<N> {
    /// The weights in force, one per component, each in [0, 1].
    pub fn weight(&self) -> [f64; N] {
        self.weight
    }

    /// No sample this step: the next one starts a new chain of differences (the averages
    /// are kept).
    pub fn gap(&mut self) {
        self.chain = 0;
    }

    /// Feeds the sample `x` taken at `t` (s) — ignored unless newer than the last one and
    /// finite — with averaging time `tau` (s), and returns the weights in force.
    pub fn update(&mut self, t: f64, x: [f64; N], tau: f64) -> [f64; N] {
        if !t.is_finite() || t <= self.last_t || x.iter().any(|v| !v.is_finite()) {
            return self.weight;
        }
        let dt = t - self.last_t;
        self.last_t = t;
        // The weight of the new sample, 1 − e^(−Δt/τ): 1 for the first sample ever (Δt = ∞),
        // which starts the average; the noise's starts at its first second difference.
        let a = 1.0 - (-dt / tau).exp();
        let a = if a.is_finite() {
            a.clamp(0.0, 1.0)
        } else {
            1.0
        };
        for (m, &v) in self.mean_square.iter_mut().zip(&x) {
            *m += a * (v * v - *m);
        }
        if self.chain == 2 {
            let [p1, p2] = &self.prev;
            for (((noise, &v), &v1), &v2) in self.noise.iter_mut().zip(&x).zip(p1).zip(p2) {
                let d2 = v - 2.0 * v1 + v2;
                let n = d2 * d2 / 6.0;
                *noise = if self.estimated {
                    *noise + a * (n - *noise)
                } else {
                    n
                };
            }
            self.estimated = true;
        }
        self.prev[1] = self.prev[0];
        self.prev[0] = x;
        self.chain = (self.chain + 1).min(2);
        if self.estimated {
            for i in 0..N {
                let (m, n) = (self.mean_square[i], self.noise[i]);
                let w = if m > 0.0 { 1.0 - n / m } else { 1.0 };
                self.weight[i] = if w.is_finite() {
                    w.clamp(0.0, 1.0)
                } else {
                    0.0
                };
            }
        }
        self.weight
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A deterministic white-ish sequence of unit variance (a 64-bit LCG, uniform × √3).
    fn noise(k: &mut u64) -> f64 {
        *k = k
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((*k >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 12f64.sqrt()
    }

    #[test]
    fn noise_alone_weighs_little_and_a_slow_signal_nearly_one() {
        let mut seed = 7;
        let (mut pure, mut mixed) = (Reliability::<2>::default(), Reliability::<2>::default());
        assert_eq!(pure.weight(), [1.0, 1.0]);
        let mut w = [0.0; 2];
        let mut wm = [0.0; 2];
        for k in 0..3000 {
            let t = k as f64 * 0.01;
            let n = [0.1 * noise(&mut seed), 0.1 * noise(&mut seed)];
            w = pure.update(t, n, 1.0);
            // Component 0: a 0.125 Hz sinusoid of amplitude 1 plus the noise; 1: a constant
            // 0.1 (a bias: signal, the slip will show what it does) plus the noise.
            let s = (std::f64::consts::TAU * 0.125 * t).sin();
            wm = mixed.update(t, [s + n[0], 0.1 + n[1]], 1.0);
        }
        assert!(w[0] < 0.2 && w[1] < 0.2, "{w:?}");
        assert!(wm[0] > 0.97, "{wm:?}");
        assert!((0.3..0.7).contains(&wm[1]), "{wm:?}");
    }

    #[test]
    fn repeated_stale_or_non_finite_samples_change_nothing() {
        let mut r = Reliability::<1>::default();
        for k in 0..10 {
            r.update(k as f64 * 0.01, [(k % 2) as f64], 1.0);
        }
        let before = r;
        r.update(0.09, [5.0], 1.0); // not newer
        r.update(0.2, [f64::NAN], 1.0);
        r.update(f64::INFINITY, [1.0], 1.0);
        assert_eq!(r, before);
        // A gap restarts the differences: a jump across it is not taken for noise.
        let w = r.weight();
        r.gap();
        r.update(1.0, [100.0], 1.0);
        r.update(1.01, [100.0], 1.0);
        assert!(r.weight()[0] >= w[0]);
        // Zero input: weight 1 (nothing to weigh).
        let mut z = Reliability::<1>::default();
        for k in 0..5 {
            z.update(k as f64, [0.0], 1.0);
        }
        assert_eq!(z.weight(), [1.0]);
    }
}
