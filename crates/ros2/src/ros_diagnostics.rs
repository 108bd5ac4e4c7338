//! `/diagnostics` (`diagnostic_msgs/DiagnosticArray`): one [`DiagnosticStatus`] per
//! pathway — encoders, gyro / VOR, slip / OKR, gaze / IK — at a low rate (1 Hz by default),
//! for `rqt_robot_monitor`, `diagnostic_aggregator` and the like.
//!
//! [`DiagnosticsAggregator::on_tick`] runs inside every control tick and only adds plain
//! numbers (no allocation): fault bits seen, ticks each pathway was off, sums of squares of
//! the exafferences, sample ages. [`DiagnosticsAggregator::build`] makes the statuses (text,
//! so it allocates) once per period, outside the tick.
//!
//! Levels, per pathway: **ERROR** while it is off (one of its faults at the last tick, or
//! the encoders off, which turns every pathway off); **WARN** while it waits its recovery
//! time, when it was off at some time during the period, or when it was limited (saturated,
//! position-limited, frames dropped, malformed messages dropped); **OK** otherwise, and for a
//! pathway the method does not use.

use crate::core::{NodeCounters, NodeFaults};
use crate::msg::{DiagnosticArray, DiagnosticStatus, Header, KeyValue, Time};
use gazestab_core::control::{
    CalibrationEstimate, ControllerConfig, Diagnostics, Faults, Method, ReflexInput,
};

/// The statuses' names, in the order of [`DiagnosticArray::status`].
pub const STATUS_NAMES: [&str; 4] = [
    "gazestab: encoders",
    "gazestab: gyro / VOR",
    "gazestab: slip / OKR",
    "gazestab: gaze / IK",
];

/// What each pathway is called in a status message ("… off").
const WHAT: [&str; 4] = ["all pathways", "VOR", "OKR", "IK"];

/// The faults that belong to one pathway.
#[derive(Debug, Clone, Copy)]
struct Masks {
    /// Controller faults that turn the pathway off.
    off: Faults,
    /// Controller faults that only limit it.
    warn: Faults,
    /// Node faults that turn it off.
    node_off: NodeFaults,
    /// Node faults that only degrade it.
    node_warn: NodeFaults,
}

const ENCODERS: usize = 0;
const GYRO: usize = 1;
const SLIP: usize = 2;
const GAZE: usize = 3;

const MASKS: [Masks; 4] = [
    Masks {
        off: Faults(Faults::ENCODER_STALE.0 | Faults::ENCODER_INVALID.0 | Faults::ENCODER_JUMP.0),
        warn: Faults::TIME_BACKWARDS,
        node_off: NodeFaults::JOINT_MISSING,
        node_warn: NodeFaults(NodeFaults::JOINT_STATE_MALFORMED.0 | NodeFaults::CLOCK_RESET.0),
    },
    Masks {
        off: Faults(
            Faults::GYRO_STALE.0
                | Faults::GYRO_INVALID.0
                | Faults::GYRO_FROZEN.0
                | Faults::GYRO_SPIKE.0,
        ),
        warn: Faults::NONE,
        node_off: NodeFaults::NONE,
        node_warn: NodeFaults::IMU_MALFORMED,
    },
    Masks {
        off: Faults(
            Faults::SLIP_STALE.0
                | Faults::SLIP_INVALID.0
                | Faults::SLIP_LOW_CONFIDENCE.0
                | Faults::SLIP_LATE.0,
        ),
        warn: Faults::FRAMES_DROPPED,
        node_off: NodeFaults::IMAGE_ENCODING,
        node_warn: NodeFaults(NodeFaults::IMAGE_MALFORMED.0 | NodeFaults::FLOW_FAILED.0),
    },
    Masks {
        off: Faults(Faults::IK_FAILED.0 | Faults::EYES_SINGULAR.0),
        warn: Faults(Faults::SATURATED.0 | Faults::POSITION_LIMITED.0),
        node_off: NodeFaults::NONE,
        node_warn: NodeFaults(
            NodeFaults::BAD_METHOD.0
                | NodeFaults::BAD_TARGET.0
                | NodeFaults::OUT_OF_ORDER.0
                | NodeFaults::UNDECODABLE.0,
        ),
    },
];

/// Per-pathway sums over the period.
#[derive(Debug, Clone, Copy, Default)]
struct PathAcc {
    /// Controller faults seen at some tick of the period (this pathway's only).
    faults: Faults,
    /// Node faults seen at some tick of the period (this pathway's only).
    node_faults: NodeFaults,
    /// Ticks the pathway was off.
    off_ticks: u64,
}

/// Running sum of squares of a signal's norm.
#[derive(Debug, Clone, Copy, Default)]
struct Rms {
    sum_sq: f64,
    n: u64,
}

impl Rms {
    fn add(&mut self, norm_sq: f64) {
        if norm_sq.is_finite() {
            self.sum_sq += norm_sq;
            self.n += 1;
        }
    }

    fn value(self) -> Option<f64> {
        (self.n > 0).then(|| (self.sum_sq / self.n as f64).sqrt())
    }
}

/// Mean and maximum age (s) of a sensor's newest sample at the ticks.
#[derive(Debug, Clone, Copy)]
struct Age {
    sum: f64,
    max: f64,
    n: u64,
}

impl Default for Age {
    fn default() -> Self {
        Age {
            sum: 0.0,
            max: f64::NEG_INFINITY,
            n: 0,
        }
    }
}

impl Age {
    fn add(&mut self, age: f64) {
        if age.is_finite() {
            self.sum += age;
            self.max = self.max.max(age);
            self.n += 1;
        }
    }
}

/// The newest accepted stamps (s, node clock) of the sensors at a tick, `-∞` when none.
#[derive(Debug, Clone, Copy)]
pub struct SensorStamps {
    /// Newest joint state.
    pub joint_state: f64,
    /// Newest IMU sample.
    pub imu: f64,
    /// Newest image.
    pub image: f64,
}

/// Everything summed over one period; reset at each [`DiagnosticsAggregator::build`].
#[derive(Debug, Clone, Copy, Default)]
struct Period {
    ticks: u64,
    paths: [PathAcc; 4],
    gyro_afference: Rms,
    gyro_exafference: Rms,
    slip_exafference: Rms,
    encoder_age: Age,
    imu_age: Age,
    image_age: Age,
    saturated_ticks: u64,
    min_saturation_scale: Option<f64>,
}

/// Counts and accumulates per control tick (allocation-free) and makes the `/diagnostics`
/// statuses once per period. See the module documentation.
#[derive(Debug, Clone)]
pub struct DiagnosticsAggregator {
    period_s: f64,
    hardware_id: String,
    /// Start of the period (s, node clock) and the counters then; `None` before the first
    /// tick.
    start: Option<(f64, NodeCounters)>,
    /// When the next array is due.
    due: f64,
    acc: Period,
    /// The last tick: time, counters, faults.
    last_t: f64,
    last_counters: NodeCounters,
    last_faults: Faults,
    last_node_faults: NodeFaults,
    /// Last tick each pathway was off (for attributing `recovering`).
    last_off_t: [f64; 4],
    /// The online calibration's estimates at the last tick.
    last_calibration: CalibrationEstimate,
}

impl DiagnosticsAggregator {
    /// An aggregator publishing at `rate_hz` (clamped to 0.1–100 Hz; the configuration
    /// allows 1–10) with `hardware_id` (the robot's name) in every status.
    pub fn new(rate_hz: f64, hardware_id: &str) -> DiagnosticsAggregator {
        let rate = if rate_hz.is_finite() {
            rate_hz.clamp(0.1, 100.0)
        } else {
            1.0
        };
        DiagnosticsAggregator {
            period_s: 1.0 / rate,
            hardware_id: hardware_id.to_string(),
            start: None,
            due: f64::INFINITY,
            acc: Period::default(),
            last_t: f64::NEG_INFINITY,
            last_counters: NodeCounters::default(),
            last_faults: Faults::NONE,
            last_node_faults: NodeFaults::NONE,
            last_off_t: [f64::NEG_INFINITY; 4],
            last_calibration: CalibrationEstimate::default(),
        }
    }

    /// The period (s).
    pub fn period_s(&self) -> f64 {
        self.period_s
    }

    /// Adds one control tick at node time `t`: the controller's diagnostics, the node faults
    /// of the tick, the counters after it and the sensors' newest stamps. Allocation-free.
    pub fn on_tick(
        &mut self,
        t: f64,
        d: &Diagnostics,
        node_faults: NodeFaults,
        counters: NodeCounters,
        stamps: SensorStamps,
    ) {
        if !t.is_finite() {
            return;
        }
        match self.start {
            Some((t0, _)) if t >= t0 && t >= self.last_t => {}
            _ => {
                // First tick, or the clock went back: a new period from here.
                self.start = Some((t, counters));
                self.due = t + self.period_s;
                self.acc = Period::default();
                self.last_off_t = [f64::NEG_INFINITY; 4];
            }
        }
        let faults = d.faults;
        let enc_off = faults.intersects(MASKS[ENCODERS].off)
            || node_faults.intersects(MASKS[ENCODERS].node_off);
        let a = &mut self.acc;
        a.ticks += 1;
        for (k, (p, m)) in a.paths.iter_mut().zip(&MASKS).enumerate() {
            p.faults.insert(Faults(faults.0 & (m.off.0 | m.warn.0)));
            p.node_faults
                .insert(NodeFaults(node_faults.0 & (m.node_off.0 | m.node_warn.0)));
            if enc_off || faults.intersects(m.off) || node_faults.intersects(m.node_off) {
                p.off_ticks += 1;
                self.last_off_t[k] = t;
            }
        }
        if !enc_off {
            if !faults.intersects(MASKS[GYRO].off) {
                a.gyro_afference.add(d.gyro.afference.norm_squared());
                a.gyro_exafference.add(d.gyro.exafference.norm_squared());
            }
            if !faults.intersects(MASKS[SLIP].off) {
                let [u, v] = d.slip.exafference.to_array();
                a.slip_exafference.add(u * u + v * v);
            }
            let s = d.saturation_scale;
            if s.is_finite() {
                if s < 1.0 {
                    a.saturated_ticks += 1;
                }
                a.min_saturation_scale = Some(a.min_saturation_scale.map_or(s, |m| m.min(s)));
            }
        }
        a.encoder_age.add(t - stamps.joint_state);
        a.imu_age.add(t - stamps.imu);
        a.image_age.add(t - stamps.image);
        self.last_t = t;
        self.last_counters = counters;
        self.last_faults = faults;
        self.last_node_faults = node_faults;
        self.last_calibration = d.calibration;
    }

    /// The statuses if a period has passed since the last ones (at node time `now`, with
    /// the method and parameters in force and the node clock's origin for the stamp), and
    /// starts the next period; `None` otherwise (and before the first tick).
    pub fn build(
        &mut self,
        now: f64,
        method: Method,
        config: &ControllerConfig,
        origin_sec: i64,
    ) -> Option<DiagnosticArray> {
        let (t0, c0) = self.start?;
        if !(now.is_finite() && now >= self.due - 1e-6) {
            return None;
        }
        let elapsed = (self.last_t - t0).max(0.0);
        let array = self.statuses(elapsed, c0, method, config);
        self.due += self.period_s;
        if self.due <= now {
            self.due = now + self.period_s;
        }
        self.start = Some((self.last_t, self.last_counters));
        self.acc = Period::default();
        let stamp = Time::from_secs(origin_sec as f64 + now).unwrap_or_default();
        Some(DiagnosticArray {
            header: Header {
                stamp,
                frame_id: String::new(),
            },
            status: array,
        })
    }

    /// Which pathway the controller's `recovering` flag belongs to: those off within the
    /// recovery time (plus a margin), or else the one off last.
    fn recovering(&self, config: &ControllerConfig) -> [bool; 4] {
        let mut r = [false; 4];
        if !self.last_faults.contains(Faults::RECOVERING) {
            return r;
        }
        let window = config.recovery_time + 2.0 * config.dt + 1e-6;
        for (k, &t) in self.last_off_t.iter().enumerate() {
            r[k] = t.is_finite() && self.last_t - t <= window;
        }
        if !r.iter().any(|&x| x) {
            let newest = (0..4).max_by(|&a, &b| self.last_off_t[a].total_cmp(&self.last_off_t[b]));
            if let Some(k) = newest.filter(|&k| self.last_off_t[k].is_finite()) {
                r[k] = true;
            }
        }
        r
    }

    fn statuses(
        &self,
        elapsed: f64,
        c0: NodeCounters,
        method: Method,
        config: &ControllerConfig,
    ) -> Vec<DiagnosticStatus> {
        let a = &self.acc;
        let c = self.last_counters;
        let rate = |n1: u64, n0: u64| {
            if elapsed > 0.0 {
                fmt(n1.saturating_sub(n0) as f64 / elapsed, 1)
            } else {
                "unknown".to_string()
            }
        };
        let combination = method.combination();
        let used = [
            true,
            combination.vor != ReflexInput::Off && config.vor_enabled,
            combination.okr != ReflexInput::Off && config.okr_enabled,
            combination.ik,
        ];
        let recovering = self.recovering(config);
        let enc_now = Faults(self.last_faults.0 & MASKS[ENCODERS].off.0);
        let enc_node_now = NodeFaults(self.last_node_faults.0 & MASKS[ENCODERS].node_off.0);
        let enc_off = !(enc_now.is_empty() && enc_node_now.is_empty());
        let mut out = Vec::with_capacity(4);
        for k in 0..4 {
            let m = &MASKS[k];
            let p = &a.paths[k];
            let now_f = Faults(self.last_faults.0 & (m.off.0 | m.warn.0));
            let now_n = NodeFaults(self.last_node_faults.0 & (m.node_off.0 | m.node_warn.0));
            let off_f = Faults(now_f.0 & m.off.0);
            let off_n = NodeFaults(now_n.0 & m.node_off.0);
            let mut now_names = names(now_f, now_n);
            if recovering[k] {
                now_names.push("recovering");
            }
            let period_names = names(p.faults, p.node_faults);
            let (level, message) = if !used[k] {
                (
                    DiagnosticStatus::OK,
                    format!("not used by the method {method}"),
                )
            } else if !(off_f.is_empty() && off_n.is_empty()) {
                (
                    DiagnosticStatus::ERROR,
                    format!("{}: {} off", names(off_f, off_n).join(", "), WHAT[k]),
                )
            } else if enc_off {
                (
                    DiagnosticStatus::ERROR,
                    format!(
                        "{}: {} off",
                        names(enc_now, enc_node_now).join(", "),
                        WHAT[k]
                    ),
                )
            } else if recovering[k] {
                (
                    DiagnosticStatus::WARN,
                    format!(
                        "recovering: {} waits {} s before it is trusted",
                        WHAT[k], config.recovery_time
                    ),
                )
            } else if p.off_ticks > 0 {
                let off = names(
                    Faults(p.faults.0 & m.off.0),
                    NodeFaults(p.node_faults.0 & m.node_off.0),
                );
                let cause = if off.is_empty() {
                    "encoders off".to_string()
                } else {
                    off.join(", ")
                };
                (
                    DiagnosticStatus::WARN,
                    format!(
                        "{cause}: {} off {} of {} ticks in the last {} s",
                        WHAT[k],
                        p.off_ticks,
                        a.ticks,
                        fmt(elapsed, 1)
                    ),
                )
            } else if !period_names.is_empty() {
                (DiagnosticStatus::WARN, period_names.join(", "))
            } else {
                (DiagnosticStatus::OK, "ok".to_string())
            };
            let mut values = vec![
                kv("faults", join(&now_names)),
                kv("faults_in_period", join(&period_names)),
                kv("off_ticks", p.off_ticks.to_string()),
                kv("ticks", a.ticks.to_string()),
                kv("period_s", fmt(elapsed, 3)),
            ];
            match k {
                ENCODERS => {
                    values.push(kv("rate_hz", rate(c.joint_states, c0.joint_states)));
                    push_age(&mut values, "age", a.encoder_age);
                }
                GYRO => {
                    values.push(kv("rate_hz", rate(c.imu, c0.imu)));
                    push_age(&mut values, "age", a.imu_age);
                    values.push(kv("afference_rms_rad_s", rms(a.gyro_afference)));
                    values.push(kv("exafference_rms_rad_s", rms(a.gyro_exafference)));
                    let cal = &self.last_calibration;
                    values.push(kv("calibration", cal.status.as_str().to_string()));
                    for (axis, b) in ["x", "y", "z"].iter().zip(cal.gyro_bias.iter()) {
                        values.push(kv(&format!("gyro_bias_{axis}_rad_s"), fmt(*b, 6)));
                    }
                    values.push(kv("gyro_time_offset_s", fmt(cal.gyro_time_offset, 4)));
                    values.push(kv(
                        "gyro_offset_observable",
                        cal.gyro_offset_observable.to_string(),
                    ));
                    values.push(kv("gyro_rate_mismatch", fmt(cal.rate_mismatch, 3)));
                }
                SLIP => {
                    values.push(kv("rate_hz", rate(c.slips, c0.slips)));
                    values.push(kv("image_rate_hz", rate(c.images, c0.images)));
                    push_age(&mut values, "image_age", a.image_age);
                    values.push(kv("exafference_rms_rad_s", rms(a.slip_exafference)));
                    let cal = &self.last_calibration;
                    values.push(kv("camera_time_offset_s", fmt(cal.camera_time_offset, 4)));
                    values.push(kv(
                        "camera_offset_observable",
                        cal.camera_offset_observable.to_string(),
                    ));
                }
                GAZE => {
                    values.push(kv("control_rate_hz", rate(c.ticks, c0.ticks)));
                    values.push(kv("method", method.to_string()));
                    values.push(kv("saturated_ticks", a.saturated_ticks.to_string()));
                    values.push(kv(
                        "min_saturation_scale",
                        a.min_saturation_scale
                            .map_or("unknown".to_string(), |s| fmt(s, 3)),
                    ));
                }
                _ => {}
            }
            out.push(DiagnosticStatus {
                level,
                name: STATUS_NAMES[k].to_string(),
                message,
                hardware_id: self.hardware_id.clone(),
                values,
            });
        }
        out
    }
}

fn names(f: Faults, n: NodeFaults) -> Vec<&'static str> {
    f.names().chain(n.names()).collect()
}

fn join(names: &[&str]) -> String {
    if names.is_empty() {
        "none".to_string()
    } else {
        names.join("|")
    }
}

fn kv(key: &str, value: String) -> KeyValue {
    KeyValue {
        key: key.to_string(),
        value,
    }
}

fn fmt(x: f64, digits: usize) -> String {
    if x.is_finite() {
        format!("{x:.digits$}")
    } else {
        "unknown".to_string()
    }
}

fn rms(r: Rms) -> String {
    r.value().map_or("unknown".to_string(), |v| fmt(v, 4))
}

fn push_age(values: &mut Vec<KeyValue>, key: &str, a: Age) {
    let (mean, max) = if a.n > 0 {
        (fmt(1e3 * a.sum / a.n as f64, 1), fmt(1e3 * a.max, 1))
    } else {
        ("unknown".to_string(), "unknown".to_string())
    };
    values.push(kv(&format!("{key}_mean_ms"), mean));
    values.push(kv(&format!("{key}_max_ms"), max));
}
