//! Perturbation generators: the signals the world imposes (Section IV-B of the paper).
//!
//! A [`Signal`] is a scalar function of time with an exact derivative: a [`Sinusoid`] or a
//! [`Trajectory`] read from a CSV file. What a signal drives is said by the scenario: a
//! perturbation joint's position (platform yaw, hip yaw: "driven" joints, whose position and
//! velocity the world sets directly), the visual target's displacement (an angle in rad as
//! seen from the robot), or, through [`GazeShift`], the voluntary fixation target.

use std::fmt;
use std::path::Path;

/// `offset + amplitude · sin(2π · frequency_hz · t + phase_rad)`.
///
/// The paper's perturbations are sinusoids: hip or platform yaw of 0.48 rad at 0.125 Hz,
/// target motion of 0.1 rad at 0.066 Hz.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sinusoid {
    /// Amplitude (unit of the driven quantity: rad for a revolute joint or a target angle).
    pub amplitude: f64,
    /// Frequency (Hz), > 0.
    pub frequency_hz: f64,
    /// Phase at t = 0 (rad).
    pub phase_rad: f64,
    /// Constant added to the sine (same unit as `amplitude`).
    pub offset: f64,
}

impl Sinusoid {
    /// Value at time `t` (s).
    pub fn value(&self, t: f64) -> f64 {
        let w = std::f64::consts::TAU * self.frequency_hz;
        self.offset + self.amplitude * (w * t + self.phase_rad).sin()
    }

    /// Time derivative at `t` (unit per second).
    pub fn rate(&self, t: f64) -> f64 {
        let w = std::f64::consts::TAU * self.frequency_hz;
        self.amplitude * w * (w * t + self.phase_rad).cos()
    }

    /// Largest |value| reached.
    pub fn max_abs_value(&self) -> f64 {
        self.offset.abs() + self.amplitude.abs()
    }

    /// Largest |rate| reached.
    pub fn max_abs_rate(&self) -> f64 {
        (self.amplitude * std::f64::consts::TAU * self.frequency_hz).abs()
    }
}

/// A bad trajectory file: names the file, the line (1-based) when there is one, and the
/// problem.
#[derive(Debug, Clone, PartialEq)]
pub struct CsvError {
    /// File name (or the name given to [`Trajectory::from_csv_str`]).
    pub file: String,
    /// 1-based line number, `None` for problems of the whole file.
    pub line: Option<usize>,
    /// What is wrong.
    pub problem: String,
}

impl fmt::Display for CsvError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.line {
            Some(l) => write!(f, "{}:{}: {}", self.file, l, self.problem),
            None => write!(f, "{}: {}", self.file, self.problem),
        }
    }
}

impl std::error::Error for CsvError {}

/// A piecewise-linear trajectory through `(time, value)` knots with strictly increasing
/// times. Before the first knot it holds the first value, after the last the last value
/// (rate 0 outside the knots). Its rate is the slope of the current segment.
#[derive(Debug, Clone, PartialEq)]
pub struct Trajectory {
    source: String,
    times: Vec<f64>,
    values: Vec<f64>,
}

impl Trajectory {
    /// Reads a CSV file of `time, value` lines (s, unit of the driven quantity). Blank lines
    /// and lines starting with `#` are skipped; the first remaining line may be a header
    /// whose fields are not numbers (e.g. `t,value`).
    pub fn from_csv_file(path: &Path) -> Result<Trajectory, CsvError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| CsvError {
            file: file.clone(),
            line: None,
            problem: format!("cannot read: {e}"),
        })?;
        Trajectory::from_csv_str(&text, &file)
    }

    /// Parses CSV text (see [`Trajectory::from_csv_file`]); `source` names it in errors.
    pub fn from_csv_str(text: &str, source: &str) -> Result<Trajectory, CsvError> {
        let err = |line: usize, problem: String| CsvError {
            file: source.to_string(),
            line: Some(line),
            problem,
        };
        let mut times = Vec::new();
        let mut values = Vec::new();
        let mut first_content = true;
        for (i, raw) in text.lines().enumerate() {
            let line_no = i + 1;
            let line = raw.trim();
            if line.is_empty() || line.starts_with('#') {
                continue;
            }
            let fields: Vec<&str> = line.split(',').map(str::trim).collect();
            let is_first = first_content;
            first_content = false;
            if is_first && fields.iter().all(|f| f.parse::<f64>().is_err()) {
                continue; // header
            }
            if fields.len() != 2 {
                return Err(err(
                    line_no,
                    format!(
                        "expected 2 comma-separated fields (time, value), found {}",
                        fields.len()
                    ),
                ));
            }
            let parse = |what: &str, s: &str| -> Result<f64, CsvError> {
                match s.parse::<f64>() {
                    Ok(v) if v.is_finite() => Ok(v),
                    Ok(v) => Err(err(line_no, format!("{what} {v} is not finite"))),
                    Err(_) => Err(err(line_no, format!("{what} '{s}' is not a number"))),
                }
            };
            let t = parse("time", fields[0])?;
            let v = parse("value", fields[1])?;
            if let Some(&prev) = times.last() {
                if t <= prev {
                    return Err(err(
                        line_no,
                        format!("time {t} s does not increase (previous line has {prev} s)"),
                    ));
                }
            }
            times.push(t);
            values.push(v);
        }
        if times.is_empty() {
            return Err(CsvError {
                file: source.to_string(),
                line: None,
                problem: "no (time, value) lines".into(),
            });
        }
        Ok(Trajectory {
            source: source.to_string(),
            times,
            values,
        })
    }

    /// A trajectory through the knots `(times[k], offset + values[k])`; `None` unless the
    /// times are finite and strictly increasing, the values finite, and there is a knot.
    pub fn from_knots(
        source: &str,
        times: &[f64],
        values: &[f64],
        offset: f64,
    ) -> Option<Trajectory> {
        let ok = !times.is_empty()
            && times.len() == values.len()
            && times.iter().chain(values).all(|v| v.is_finite())
            && offset.is_finite()
            && times.windows(2).all(|w| w[1] > w[0]);
        ok.then(|| Trajectory {
            source: source.to_string(),
            times: times.to_vec(),
            values: values.iter().map(|v| v + offset).collect(),
        })
    }

    /// The file the trajectory came from.
    pub fn source(&self) -> &str {
        &self.source
    }

    /// Knot times (s), strictly increasing.
    pub fn times(&self) -> &[f64] {
        &self.times
    }

    /// Knot values.
    pub fn values(&self) -> &[f64] {
        &self.values
    }

    /// Index `i` of the segment `[times[i], times[i+1])` containing `t`, or `None` outside.
    fn segment(&self, t: f64) -> Option<usize> {
        let n = self.times.len();
        if n < 2 || !(t >= self.times[0] && t < self.times[n - 1]) {
            return None;
        }
        // First knot strictly after t, minus one.
        Some(self.times.partition_point(|&x| x <= t) - 1)
    }

    /// Linearly interpolated value at `t` (s).
    pub fn value(&self, t: f64) -> f64 {
        match self.segment(t) {
            Some(i) => {
                let (t0, t1) = (self.times[i], self.times[i + 1]);
                let (v0, v1) = (self.values[i], self.values[i + 1]);
                v0 + (v1 - v0) * (t - t0) / (t1 - t0)
            }
            None if t < self.times[0] => self.values[0],
            None => self.values[self.values.len() - 1],
        }
    }

    /// Slope of the segment containing `t` (unit per second); 0 outside the knots.
    pub fn rate(&self, t: f64) -> f64 {
        match self.segment(t) {
            Some(i) => (self.values[i + 1] - self.values[i]) / (self.times[i + 1] - self.times[i]),
            None => 0.0,
        }
    }

    /// Largest |value| reached.
    pub fn max_abs_value(&self) -> f64 {
        self.values.iter().fold(0.0, |m, v| m.max(v.abs()))
    }

    /// Smallest and largest value reached.
    pub fn value_range(&self) -> (f64, f64) {
        self.values
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| {
                (lo.min(v), hi.max(v))
            })
    }

    /// Largest |slope| of any segment.
    pub fn max_abs_rate(&self) -> f64 {
        self.times
            .windows(2)
            .zip(self.values.windows(2))
            .fold(0.0, |m, (t, v)| {
                m.max(((v[1] - v[0]) / (t[1] - t[0])).abs())
            })
    }
}

/// A C¹ cubic (Catmull–Rom) interpolation of a trajectory's knots: the slope at each knot
/// is the central difference of its neighbours (one-sided at the ends), so the rate at a
/// knot is that of the smooth motion sampled there, not of the next segment (a
/// piecewise-linear rate read at the knots leads the motion by half a segment, which a
/// gyro sampled at the knots would show as a time offset). Used for self-motions.
#[derive(Debug, Clone, PartialEq)]
pub struct Spline {
    knots: Trajectory,
    slopes: Vec<f64>,
}

impl Spline {
    /// The spline through a trajectory's knots.
    pub fn new(knots: Trajectory) -> Spline {
        let (t, v) = (&knots.times, &knots.values);
        let n = t.len();
        let slopes = (0..n)
            .map(|k| {
                if n < 2 {
                    0.0
                } else if k == 0 {
                    (v[1] - v[0]) / (t[1] - t[0])
                } else if k == n - 1 {
                    (v[n - 1] - v[n - 2]) / (t[n - 1] - t[n - 2])
                } else {
                    (v[k + 1] - v[k - 1]) / (t[k + 1] - t[k - 1])
                }
            })
            .collect();
        Spline { knots, slopes }
    }

    /// Value and rate at `t` (held outside the knots, rate 0 there).
    fn eval(&self, t: f64) -> (f64, f64) {
        let (ts, vs) = (&self.knots.times, &self.knots.values);
        let n = ts.len();
        if n == 0 {
            return (0.0, 0.0);
        }
        if t.is_nan() || t <= ts[0] {
            return (vs[0], 0.0);
        }
        if t >= ts[n - 1] {
            return (vs[n - 1], 0.0);
        }
        let j = ts.partition_point(|&x| x <= t).clamp(1, n - 1);
        let (t0, t1) = (ts[j - 1], ts[j]);
        let h = t1 - t0;
        let s = (t - t0) / h;
        let (p0, p1, m0, m1) = (vs[j - 1], vs[j], self.slopes[j - 1] * h, self.slopes[j] * h);
        let (s2, s3) = (s * s, s * s * s);
        let value = (2.0 * s3 - 3.0 * s2 + 1.0) * p0
            + (s3 - 2.0 * s2 + s) * m0
            + (-2.0 * s3 + 3.0 * s2) * p1
            + (s3 - s2) * m1;
        let d = (6.0 * s2 - 6.0 * s) * p0
            + (3.0 * s2 - 4.0 * s + 1.0) * m0
            + (-6.0 * s2 + 6.0 * s) * p1
            + (3.0 * s2 - 2.0 * s) * m1;
        (value, d / h)
    }
}

/// `((min, max) value, max |rate|)` of a spline, sampled at 8 points per segment.
fn spline_extremes(s: &Spline) -> ((f64, f64), f64) {
    let ts = &s.knots.times;
    let (mut lo, mut hi, mut rate) = (f64::INFINITY, f64::NEG_INFINITY, 0.0f64);
    for w in ts.windows(2) {
        for i in 0..=8 {
            let (v, r) = s.eval(w[0] + (w[1] - w[0]) * i as f64 / 8.0);
            lo = lo.min(v);
            hi = hi.max(v);
            rate = rate.max(r.abs());
        }
    }
    if ts.len() == 1 {
        lo = s.knots.values[0];
        hi = lo;
    }
    ((lo, hi), rate)
}

/// A scalar perturbation signal of time.
#[derive(Debug, Clone, PartialEq)]
pub enum Signal {
    /// An analytic sinusoid.
    Sinusoid(Sinusoid),
    /// A piecewise-linear trajectory from a CSV file.
    Trajectory(Trajectory),
    /// A smooth interpolation of a trajectory (self-motions).
    Spline(Spline),
}

impl Signal {
    /// Value at `t` (s).
    pub fn value(&self, t: f64) -> f64 {
        match self {
            Signal::Sinusoid(s) => s.value(t),
            Signal::Trajectory(s) => s.value(t),
            Signal::Spline(s) => s.eval(t).0,
        }
    }

    /// Time derivative at `t`.
    pub fn rate(&self, t: f64) -> f64 {
        match self {
            Signal::Sinusoid(s) => s.rate(t),
            Signal::Trajectory(s) => s.rate(t),
            Signal::Spline(s) => s.eval(t).1,
        }
    }

    /// Smallest and largest value reached.
    pub fn value_range(&self) -> (f64, f64) {
        match self {
            Signal::Sinusoid(s) => (s.offset - s.amplitude.abs(), s.offset + s.amplitude.abs()),
            Signal::Trajectory(s) => s.value_range(),
            Signal::Spline(s) => spline_extremes(s).0,
        }
    }

    /// Largest |value| reached.
    pub fn max_abs_value(&self) -> f64 {
        match self {
            Signal::Sinusoid(s) => s.max_abs_value(),
            Signal::Trajectory(s) => s.max_abs_value(),
            Signal::Spline(s) => {
                let (lo, hi) = spline_extremes(s).0;
                lo.abs().max(hi.abs())
            }
        }
    }

    /// Largest |rate| reached.
    pub fn max_abs_rate(&self) -> f64 {
        match self {
            Signal::Sinusoid(s) => s.max_abs_rate(),
            Signal::Trajectory(s) => s.max_abs_rate(),
            Signal::Spline(s) => spline_extremes(s).1,
        }
    }

    /// The signal with the opposite sign (exactly `−value(t)`, `−rate(t)`).
    pub fn negated(&self) -> Signal {
        match self {
            Signal::Sinusoid(s) => Signal::Sinusoid(Sinusoid {
                amplitude: -s.amplitude,
                offset: -s.offset,
                ..*s
            }),
            Signal::Trajectory(s) => {
                let mut s = s.clone();
                for v in &mut s.values {
                    *v = -*v;
                }
                Signal::Trajectory(s)
            }
            Signal::Spline(s) => {
                let mut s = s.clone();
                for v in s.knots.values.iter_mut().chain(s.slopes.iter_mut()) {
                    *v = -*v;
                }
                Signal::Spline(s)
            }
        }
    }
}

/// Where a voluntary gaze shift sends the fixation point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum GazeTarget {
    /// A point in world coordinates (m).
    Point([f64; 3]),
    /// An offset `[right, up]` (m) on the TV plane from the TV centre, "right" as seen from
    /// the robot (see [`crate::world::TvPlane`]).
    TvOffset([f64; 2]),
}

/// A voluntary change of the fixation target at time `t_s`: the desired fixation point
/// (the IK's `x_des`, eq. 3) jumps to `target` and stays there until the next shift.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GazeShift {
    /// Time of the shift (s).
    pub t_s: f64,
    /// New fixation target.
    pub target: GazeTarget,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sinusoid_value_and_rate() {
        let s = Sinusoid {
            amplitude: 0.48,
            frequency_hz: 0.125,
            phase_rad: 0.3,
            offset: 0.1,
        };
        let w = std::f64::consts::TAU * 0.125;
        for &t in &[0.0, 1.0, 2.7, 13.0] {
            assert!((s.value(t) - (0.1 + 0.48 * (w * t + 0.3).sin())).abs() < 1e-15);
            let h = 1e-6;
            let fd = (s.value(t + h) - s.value(t - h)) / (2.0 * h);
            assert!((s.rate(t) - fd).abs() < 1e-8);
        }
        assert!((s.max_abs_rate() - 0.48 * w).abs() < 1e-15);
    }

    #[test]
    fn trajectory_interpolates_and_holds() {
        let tr = Trajectory::from_csv_str("t,value\n0,0\n1,2\n# c\n\n3,0\n", "x.csv").unwrap();
        assert_eq!(tr.value(-1.0), 0.0);
        assert_eq!(tr.value(0.5), 1.0);
        assert_eq!(tr.value(1.0), 2.0);
        assert_eq!(tr.value(2.0), 1.0);
        assert_eq!(tr.value(10.0), 0.0);
        assert_eq!(tr.rate(0.5), 2.0);
        assert_eq!(tr.rate(2.0), -1.0);
        assert_eq!(tr.rate(5.0), 0.0);
        assert_eq!(tr.max_abs_rate(), 2.0);
        assert_eq!(tr.value_range(), (0.0, 2.0));
    }

    #[test]
    fn bad_csv_names_file_line_and_problem() {
        let cases: &[(&str, &str)] = &[
            ("0,0\n1,1,1\n", "f.csv:2: expected 2 comma-separated fields"),
            ("0,0\n1,abc\n", "f.csv:2: value 'abc' is not a number"),
            ("0,0\n2,1\n1,3\n", "f.csv:3: time 1 s does not increase"),
            ("0,0\n0,1\n", "f.csv:2: time 0 s does not increase"),
            ("0,0\nNaN,1\n", "f.csv:2: time NaN is not finite"),
            ("# only a comment\n", "f.csv: no (time, value) lines"),
            ("t,v\n0,1\nx,2\n", "f.csv:3: time 'x' is not a number"),
        ];
        for (text, expected) in cases {
            let e = Trajectory::from_csv_str(text, "f.csv")
                .unwrap_err()
                .to_string();
            assert!(
                e.starts_with(expected),
                "'{e}' should start with '{expected}'"
            );
        }
    }
}
