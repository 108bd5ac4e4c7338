//! A short ring buffer of the forward model's predictions, so that late measurements (the
//! gyro one sample late, the slip a frame interval plus processing late) are compared with
//! the prediction for the instants they were measured at.

use super::rates::ImageRate;
use nalgebra::Vector3;

/// Capacity: 128 control steps (1.28 s at 100 Hz), far beyond any sensor latency.
pub const HISTORY_LEN: usize = 128;

#[derive(Debug, Clone, Copy, Default)]
struct Entry {
    t: f64,
    gyro: Vector3<f64>,
    slip: ImageRate,
}

/// Predictions indexed by encoder time; fixed capacity, no allocation.
#[derive(Debug, Clone)]
pub struct PredictionHistory {
    entries: [Entry; HISTORY_LEN],
    head: usize,
    len: usize,
}

impl Default for PredictionHistory {
    fn default() -> Self {
        PredictionHistory {
            entries: [Entry::default(); HISTORY_LEN],
            head: 0,
            len: 0,
        }
    }
}

impl PredictionHistory {
    /// Empties the buffer.
    pub fn clear(&mut self) {
        self.len = 0;
    }

    /// Appends the prediction for time `t`. A time not after the newest replaces nothing and
    /// is ignored (clocks never go back in the history).
    pub fn push(&mut self, t: f64, gyro: Vector3<f64>, slip: ImageRate) {
        if self.len > 0 && t <= self.at(self.len - 1).t {
            return;
        }
        self.entries[self.head] = Entry { t, gyro, slip };
        self.head = (self.head + 1) % HISTORY_LEN;
        self.len = (self.len + 1).min(HISTORY_LEN);
    }

    fn at(&self, i: usize) -> &Entry {
        // i = 0 is the oldest.
        let start = (self.head + HISTORY_LEN - self.len) % HISTORY_LEN;
        &self.entries[(start + i) % HISTORY_LEN]
    }

    /// Number of stored predictions.
    pub fn len(&self) -> usize {
        self.len
    }

    /// True when nothing is stored.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The times of the oldest and the newest prediction; `None` when empty.
    pub fn span(&self) -> Option<(f64, f64)> {
        (self.len > 0).then(|| (self.at(0).t, self.at(self.len - 1).t))
    }

    /// The gyro prediction at time `t`, linearly interpolated; clamped to the oldest or
    /// newest entry outside the stored span. `None` when empty.
    pub fn gyro_at(&self, t: f64) -> Option<Vector3<f64>> {
        if self.len == 0 {
            return None;
        }
        let first = self.at(0);
        if t <= first.t {
            return Some(first.gyro);
        }
        for i in 1..self.len {
            let (a, b) = (self.at(i - 1), self.at(i));
            if t <= b.t {
                let s = (t - a.t) / (b.t - a.t);
                return Some(a.gyro * (1.0 - s) + b.gyro * s);
            }
        }
        Some(self.at(self.len - 1).gyro)
    }

    /// The slip prediction averaged over `[t0, t1]`: the exact integral of the piecewise-
    /// linear prediction divided by the interval (what a flow between frames at `t0` and `t1`
    /// measures). Outside the stored span the end values are held. `None` when empty or for
    /// an empty interval.
    pub fn slip_mean(&self, t0: f64, t1: f64) -> Option<ImageRate> {
        if self.len == 0 || t1.is_nan() || t0.is_nan() || t1 <= t0 {
            return None;
        }
        let value = |t: f64| -> ImageRate {
            let first = self.at(0);
            if t <= first.t {
                return first.slip;
            }
            for i in 1..self.len {
                let (a, b) = (self.at(i - 1), self.at(i));
                if t <= b.t {
                    let s = (t - a.t) / (b.t - a.t);
                    return ImageRate {
                        u: a.slip.u * (1.0 - s) + b.slip.u * s,
                        v: a.slip.v * (1.0 - s) + b.slip.v * s,
                    };
                }
            }
            self.at(self.len - 1).slip
        };
        // Breakpoints: t0, every stored time inside (t0, t1), t1; trapezoids between them.
        let mut acc = ImageRate::default();
        let mut prev_t = t0;
        let mut prev_v = value(t0);
        for i in 0..=self.len {
            let (t, v) = if i < self.len {
                let e = self.at(i);
                if e.t <= t0 || e.t >= t1 {
                    continue;
                }
                (e.t, e.slip)
            } else {
                (t1, value(t1))
            };
            let dt = t - prev_t;
            acc.u += 0.5 * (prev_v.u + v.u) * dt;
            acc.v += 0.5 * (prev_v.v + v.v) * dt;
            prev_t = t;
            prev_v = v;
        }
        let span = t1 - t0;
        Some(ImageRate {
            u: acc.u / span,
            v: acc.v / span,
        })
    }
}

/// The gyro's exafference (rad/s, IMU frame) indexed by gyro sample time; fixed capacity,
/// no allocation. The fuller forward model of [`super::Method::ReafferenceFull`] averages it
/// over a slip's two frames, so that the body rotation it subtracts from the slip is the one
/// that happened while the slip was measured, not the one at the (≈ 35 ms later) gyro sample.
#[derive(Debug, Clone)]
pub struct GyroExafferenceHistory {
    entries: [(f64, Vector3<f64>); HISTORY_LEN],
    head: usize,
    len: usize,
}

impl Default for GyroExafferenceHistory {
    fn default() -> Self {
        GyroExafferenceHistory {
            entries: [(0.0, Vector3::zeros()); HISTORY_LEN],
            head: 0,
            len: 0,
        }
    }
}

impl GyroExafferenceHistory {
    /// Empties the buffer.
    pub fn clear(&mut self) {
        self.len = 0;
    }

    /// Number of stored samples.
    pub fn len(&self) -> usize {
        self.len
    }

    /// True when nothing is stored.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Appends the exafference `w` of the gyro sample taken at `t`. A time not after the
    /// newest (the same sample seen again at a later step) is ignored.
    pub fn push(&mut self, t: f64, w: Vector3<f64>) {
        if !t.is_finite() || (self.len > 0 && t <= self.at(self.len - 1).0) {
            return;
        }
        self.entries[self.head] = (t, w);
        self.head = (self.head + 1) % HISTORY_LEN;
        self.len = (self.len + 1).min(HISTORY_LEN);
    }

    fn at(&self, i: usize) -> (f64, Vector3<f64>) {
        // i = 0 is the oldest.
        let start = (self.head + HISTORY_LEN - self.len) % HISTORY_LEN;
        self.entries[(start + i) % HISTORY_LEN]
    }

    fn value(&self, t: f64) -> Vector3<f64> {
        let first = self.at(0);
        if t <= first.0 {
            return first.1;
        }
        for i in 1..self.len {
            let (a, b) = (self.at(i - 1), self.at(i));
            if t <= b.0 {
                let s = (t - a.0) / (b.0 - a.0);
                return a.1 * (1.0 - s) + b.1 * s;
            }
        }
        self.at(self.len - 1).1
    }

    /// The exafference averaged over `[t0, t1]`: the exact integral of the piecewise-linear
    /// history divided by the interval; outside the stored span the end values are held.
    /// `None` when empty or for an empty (or NaN) interval.
    pub fn mean(&self, t0: f64, t1: f64) -> Option<Vector3<f64>> {
        if self.len == 0 || t1.is_nan() || t0.is_nan() || t1 <= t0 {
            return None;
        }
        let mut acc = Vector3::zeros();
        let (mut prev_t, mut prev_v) = (t0, self.value(t0));
        for i in 0..=self.len {
            let (t, v) = if i < self.len {
                let e = self.at(i);
                if e.0 <= t0 || e.0 >= t1 {
                    continue;
                }
                e
            } else {
                (t1, self.value(t1))
            };
            acc += (prev_v + v) * (0.5 * (t - prev_t));
            prev_t = t;
            prev_v = v;
        }
        Some(acc / (t1 - t0))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interpolates_and_averages_exactly_for_linear_signals() {
        let mut h = PredictionHistory::default();
        for k in 0..300 {
            let t = k as f64 * 0.01;
            h.push(t, Vector3::new(t, 0.0, 0.0), ImageRate::new(2.0 * t, -t));
        }
        assert_eq!(h.len(), HISTORY_LEN);
        let g = h.gyro_at(2.555).unwrap();
        assert!((g.x - 2.555).abs() < 1e-12);
        // Mean of 2t over [2.5, 2.6] is 2·2.55.
        let s = h.slip_mean(2.5, 2.6).unwrap();
        assert!(
            (s.u - 5.1).abs() < 1e-12 && (s.v + 2.55).abs() < 1e-12,
            "{s:?}"
        );
        // A sub-sample interval too.
        let s = h.slip_mean(2.503, 2.507).unwrap();
        assert!((s.u - 2.0 * 2.505).abs() < 1e-12);
        assert!(h.slip_mean(2.6, 2.5).is_none());
        // Older than the buffer: held at the oldest.
        assert!((h.gyro_at(0.0).unwrap().x - (300 - HISTORY_LEN) as f64 * 0.01).abs() < 1e-12);
    }

    #[test]
    fn gyro_exafference_is_averaged_over_the_interval() {
        let mut h = GyroExafferenceHistory::default();
        assert!(h.is_empty() && h.mean(0.0, 1.0).is_none());
        for k in 0..300 {
            let t = k as f64 * 0.01;
            h.push(t, Vector3::new(0.0, 0.0, 3.0 * t));
            h.push(t, Vector3::new(9.0, 9.0, 9.0)); // the same sample again: ignored
        }
        assert_eq!(h.len(), HISTORY_LEN);
        let m = h.mean(2.5, 2.6).unwrap();
        assert!((m.z - 3.0 * 2.55).abs() < 1e-12 && m.x == 0.0, "{m:?}");
        let m = h.mean(2.503, 2.507).unwrap();
        assert!((m.z - 3.0 * 2.505).abs() < 1e-12);
        // Beyond the newest sample the newest value is held.
        let m = h.mean(2.99, 3.09).unwrap();
        assert!((m.z - 3.0 * 2.99).abs() < 1e-12);
        assert!(h.mean(2.6, 2.5).is_none() && h.mean(f64::NAN, 2.5).is_none());
        h.clear();
        assert!(h.mean(2.5, 2.6).is_none());
    }
}
