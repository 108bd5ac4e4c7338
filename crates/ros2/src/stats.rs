//! End-to-end latency of the node: for every command, and for each sensor whose sample
//! arrived since the previous command, the time from the sample's **arrival** in the node
//! (or, for the camera, the image's arrival, so the optical flow is included) to the command
//! being published, and from the sample's **stamp** (acquisition time on the system clock)
//! to the command — the latter includes the publisher's and the transport's delays.

use super::core::NodeCounters;
use super::msg::Time;
use std::fmt::Write;
use std::time::Instant;

/// The sensors whose latency is measured.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Sensor {
    /// sensor_msgs/JointState.
    JointStates = 0,
    /// sensor_msgs/Imu.
    Imu = 1,
    /// sensor_msgs/Image (through the slip computation).
    Image = 2,
}

const NAMES: [&str; 3] = ["joint_states", "imu", "image"];
const MAX_SAMPLES: usize = 1 << 20;

/// Summary of one latency series (ms).
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct Summary {
    /// Samples.
    pub n: usize,
    /// Mean (ms).
    pub mean_ms: f64,
    /// Median (ms).
    pub p50_ms: f64,
    /// 95th percentile (ms).
    pub p95_ms: f64,
    /// Largest (ms).
    pub max_ms: f64,
}

impl Summary {
    fn of(v: &[f32]) -> Summary {
        if v.is_empty() {
            return Summary::default();
        }
        let mut s = v.to_vec();
        s.sort_by(f32::total_cmp);
        let q = |p: f64| s[((s.len() - 1) as f64 * p).round() as usize] as f64;
        Summary {
            n: s.len(),
            mean_ms: s.iter().map(|&x| x as f64).sum::<f64>() / s.len() as f64,
            p50_ms: q(0.5),
            p95_ms: q(0.95),
            max_ms: q(1.0),
        }
    }
}

/// See the module documentation.
#[derive(Debug, Clone, Default)]
pub struct LatencyStats {
    pending: [Option<(Instant, f64)>; 3],
    arrival: [Vec<f32>; 3],
    stamp: [Vec<f32>; 3],
    encoder_age: Vec<f32>,
    /// Commands published.
    pub commands: u64,
    /// Commands the writer refused (e.g. a full reliable window).
    pub publish_failed: u64,
    /// The node's counters, filled at the end of a run.
    pub counters: NodeCounters,
}

impl LatencyStats {
    /// A sample of `sensor` stamped `stamp` was accepted now.
    pub fn received(&mut self, sensor: Sensor, stamp: Time) {
        if let Some(s) = stamp.to_secs() {
            self.received_at(sensor, Instant::now(), s);
        }
    }

    /// A sample of `sensor` stamped `stamp_unix_s` (s since the epoch) arrived at `rx`.
    pub fn received_at(&mut self, sensor: Sensor, rx: Instant, stamp_unix_s: f64) {
        self.pending[sensor as usize] = Some((rx, stamp_unix_s));
    }

    /// A command was published at `now` (`now_unix_s` on the system clock).
    pub fn command_sent(&mut self, now: Instant, now_unix_s: f64) {
        self.commands += 1;
        for k in 0..3 {
            if let Some((rx, stamp)) = self.pending[k].take() {
                if self.arrival[k].len() < MAX_SAMPLES {
                    self.arrival[k].push((now - rx).as_secs_f64() as f32 * 1e3);
                    self.stamp[k].push(((now_unix_s - stamp) * 1e3) as f32);
                }
            }
        }
    }

    /// The age (s) of the joint state a tick at node time `t` used.
    pub fn encoder_age(&mut self, age_s: f64) {
        if self.encoder_age.len() < MAX_SAMPLES && age_s.is_finite() {
            self.encoder_age.push((age_s * 1e3) as f32);
        }
    }

    /// Age of the joint state each command was computed from (ms).
    pub fn encoder_age_summary(&self) -> Summary {
        Summary::of(&self.encoder_age)
    }

    /// `(sensor, arrival → command, stamp → command)` for each sensor.
    pub fn summaries(&self) -> Vec<(&'static str, Summary, Summary)> {
        (0..3)
            .map(|k| {
                (
                    NAMES[k],
                    Summary::of(&self.arrival[k]),
                    Summary::of(&self.stamp[k]),
                )
            })
            .collect()
    }

    /// A printable table.
    pub fn report(&self) -> String {
        let mut s = format!(
            "latency to the command ({} commands; ms: mean / p50 / p95 / max)\n",
            self.commands
        );
        for (name, a, b) in self.summaries() {
            let _ = writeln!(
                s,
                "  {name:<13} arrival→command {:6.2} / {:6.2} / {:6.2} / {:6.2}   stamp→command {:6.2} / {:6.2} / {:6.2} / {:6.2}   (n = {})",
                a.mean_ms, a.p50_ms, a.p95_ms, a.max_ms, b.mean_ms, b.p50_ms, b.p95_ms, b.max_ms, a.n
            );
        }
        let a = self.encoder_age_summary();
        let _ = writeln!(
            s,
            "  joint-state age at the tick (stamp → tick) {:6.2} / {:6.2} / {:6.2} / {:6.2}",
            a.mean_ms, a.p50_ms, a.p95_ms, a.max_ms
        );
        let c = &self.counters;
        let _ = write!(
            s,
            "  received: {} joint states, {} imu, {} images, {} slips; dropped {} late/duplicate, {} malformed",
            c.joint_states, c.imu, c.images, c.slips, c.out_of_order, c.malformed
        );
        s
    }

    /// The summaries as JSON.
    pub fn to_json(&self) -> serde_json::Value {
        let mut m = serde_json::Map::new();
        for (name, a, b) in self.summaries() {
            m.insert(
                name.to_string(),
                serde_json::json!({"arrival_to_command": a, "stamp_to_command": b}),
            );
        }
        serde_json::json!({
            "commands": self.commands,
            "latency_ms": m,
            "joint_state_age_at_tick_ms": self.encoder_age_summary(),
        })
    }
}
