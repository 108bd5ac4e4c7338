//! The record of one run: a time series at the control rate, φ_rmse per frame, and a
//! summary with the stabilization index and every parameter.

use crate::scenario::Scenario;
use gazestab_core::control::{
    CalibrationEstimate, CalibrationStatus, ControllerConfig, Diagnostics, GyroSample, ImageRate,
    Method, SlipSample,
};
use gazestab_core::robot::Robot;
use nalgebra::Vector3;
use serde_json::{json, Value};
use std::fmt::Write as _;

/// One control tick.
#[derive(Debug, Clone)]
pub struct TickRow {
    /// Time (s).
    pub t: f64,
    /// True joint positions (model order).
    pub q: Vec<f64>,
    /// Commanded velocities (model order).
    pub command: Vec<f64>,
    /// Gyro rates (IMU frame, rad/s; `z` is the yaw rate).
    pub gyro: Split<Vector3<f64>>,
    /// Retinal-slip rates (rad/s).
    pub slip: Split<ImageRate>,
    /// Fault flags.
    pub faults: u32,
    /// The controller's online calibration after the tick (status `off` for methods that
    /// do not calibrate online).
    pub calibration: CalibrationEstimate,
}

/// A sensor signal split by the reafference principle: the afference (what the sensor
/// measured) is the reafference (what the robot's own motion explains) plus the exafference
/// (the rest).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Split<T> {
    /// What the sensor measured.
    pub afference: T,
    /// What the forward model predicted from the robot's own motion.
    pub reafference: T,
    /// The afference minus the reafference.
    pub exafference: T,
}

impl<T> Split<T> {
    /// Afference, reafference, exafference (the CSV's order).
    pub fn parts(&self) -> [&T; 3] {
        [&self.afference, &self.reafference, &self.exafference]
    }
}

/// Summary of one run.
#[derive(Debug, Clone, PartialEq)]
pub struct RunSummary {
    /// Scenario name.
    pub scenario: String,
    /// Method.
    pub method: Method,
    /// Mean φ_rmse over the run (deg/s): the stabilization index of eq. (9).
    pub stabilization_index_deg_s: f64,
    /// Number of frame pairs averaged.
    pub frames: usize,
    /// Control ticks with any fault other than saturation/position limiting.
    pub fault_ticks: usize,
    /// Largest excursion past a position limit (rad), 0 if none.
    pub worst_limit_violation: f64,
}

/// Everything recorded in one run.
#[derive(Debug, Clone)]
pub struct RunLog {
    /// Joint names, model order.
    pub joint_names: Vec<String>,
    /// Per control tick.
    pub ticks: Vec<TickRow>,
    /// φ_rmse per frame pair, `(t, deg/s)`.
    pub frames: Vec<(f64, f64)>,
    /// The summary (valid after the run).
    pub summary: RunSummary,
    /// Parameters of the run as JSON (scenario, sensors, controller, robot).
    pub parameters: Value,
    /// Every pathway change the controller logged (faults raised and cleared).
    pub fault_events: Vec<gazestab_core::control::FaultEvent>,
    /// Control ticks whose command had a NaN or infinite entry.
    pub non_finite_commands: usize,
    /// Where the run's time went (machine-dependent; not part of the results).
    pub timing: RunTiming,
    /// Warnings about the scenario on this robot (e.g. a fixation point off the TV, see
    /// [`crate::layout::Layout::warnings`]), each naming the scenario file and key.
    pub warnings: Vec<String>,
    /// Every gyro sample the controller received, raw (before its head's correction), with
    /// its stamp, in arrival order.
    pub gyro_samples: Vec<GyroSample>,
    /// Every slip sample the controller received, raw, with its frame times.
    pub slip_samples: Vec<SlipSample>,
    /// The encoder positions the controller received at each tick, raw (`ticks` order).
    pub encoder_q: Vec<Vec<f64>>,
    limits: Vec<(f64, f64)>,
}

/// Where a run's time went: the whole run and the evaluation camera's stages (s of wall time
/// of the thread that ran it; everything else is simulation, control and logging).
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize)]
pub struct RunTiming {
    /// The whole run, from building the simulation to its last tick.
    pub wall_s: f64,
    /// The camera's rendering and image processing.
    #[serde(flatten)]
    pub stages: super::StageTimes,
}

impl RunLog {
    pub(super) fn new(
        robot: &Robot,
        scenario: &Scenario,
        method: Method,
        config: ControllerConfig,
        metric: &str,
        vision: Value,
    ) -> RunLog {
        let layout = crate::layout::Layout::of(robot, scenario).ok();
        let fixation_point = layout
            .as_ref()
            .map(|l| [l.fixation_point.x, l.fixation_point.y, l.fixation_point.z]);
        let parameters = json!({
            "robot": robot.name,
            "scenario": {
                "name": scenario.name,
                "description": scenario.description,
                "source": scenario.source,
                "duration_s": scenario.duration_s,
                "seed": scenario.seed,
                "fixation_point": fixation_point,
                "control_rate_hz": scenario.control_rate_hz,
                "servo_tau_s": scenario.servo_tau_s,
                "perturbations": format!("{:?}", scenario.joint_perturbations),
                "target": format!("{:?}", scenario.target),
                "gaze_shifts": format!("{:?}", scenario.gaze_shifts),
                "faults": format!("{:?}", scenario.faults),
                "miscalibration": (!scenario.miscalibration.is_identity())
                    .then(|| scenario.miscalibration.to_toml()),
                "self_motion": scenario.self_motion.as_ref().map(|m| m.source.clone()),
            },
            "sensors": serde_json::to_value(scenario.sensors).unwrap_or(Value::Null),
            "controller": serde_json::to_value(config).unwrap_or(Value::Null),
            "method": method.as_str(),
            "metric": metric,
            "vision": vision,
            "camera": {
                "width": robot.intrinsics.width,
                "height": robot.intrinsics.height,
                "fx_px": robot.intrinsics.fx,
                "rate_hz": robot.camera_rate_hz,
            },
            "version": env!("CARGO_PKG_VERSION"),
        });
        RunLog {
            warnings: layout.map(|l| l.warnings).unwrap_or_default(),
            joint_names: (0..robot.nq())
                .map(|i| robot.joint_name(i).to_string())
                .collect(),
            ticks: Vec::with_capacity(
                (scenario.duration_s * scenario.control_rate_hz) as usize + 2,
            ),
            frames: Vec::new(),
            summary: RunSummary {
                scenario: scenario.name.clone(),
                method,
                stabilization_index_deg_s: f64::NAN,
                frames: 0,
                fault_ticks: 0,
                worst_limit_violation: 0.0,
            },
            parameters,
            fault_events: Vec::new(),
            non_finite_commands: 0,
            timing: RunTiming::default(),
            gyro_samples: Vec::new(),
            slip_samples: Vec::new(),
            encoder_q: Vec::new(),
            limits: (0..robot.nq()).map(|i| robot.model.q_limits(i)).collect(),
        }
    }

    /// Records a tick: the true joint positions `q`, the command and the controller's
    /// diagnostics.
    pub(super) fn push_tick(&mut self, q: &[f64], command: &[f64], d: &Diagnostics) {
        if !command.iter().all(|v| v.is_finite()) {
            self.non_finite_commands += 1;
        }
        let q = q.to_vec();
        for (i, &x) in q.iter().enumerate() {
            let (lo, hi) = self.limits[i];
            let over = (x - hi).max(lo - x).max(0.0);
            self.summary.worst_limit_violation = self.summary.worst_limit_violation.max(over);
        }
        self.ticks.push(TickRow {
            t: d.t,
            q,
            command: command.to_vec(),
            gyro: Split {
                afference: d.gyro.afference,
                reafference: d.gyro.reafference,
                exafference: d.gyro.exafference,
            },
            slip: Split {
                afference: d.slip.afference,
                reafference: d.slip.reafference,
                exafference: d.slip.exafference,
            },
            faults: d.faults.0,
            calibration: d.calibration,
        });
    }

    /// Records the controller's head in the parameters (`controller_head`) and the
    /// scenario's sensor errors (`miscalibration`, TOML text).
    pub(super) fn set_controller_head(&mut self, head: &Robot) {
        if let Value::Object(p) = &mut self.parameters {
            p.insert(
                "controller_head".into(),
                json!({
                    "name": head.name,
                    "fx_px": head.intrinsics.fx,
                    "fy_px": head.intrinsics.fy,
                    "calibration": (!head.calibration.is_identity())
                        .then(|| head.calibration.to_toml()),
                }),
            );
        }
    }

    /// Records the encoder positions the controller received this tick (raw).
    pub(super) fn push_encoders(&mut self, q: &[f64]) {
        self.encoder_q.push(q.to_vec());
    }

    pub(super) fn push_frame(&mut self, t: f64, phi: f64) {
        self.frames.push((t, phi));
    }

    pub(super) fn finish(&mut self) {
        let n = self.frames.len();
        self.summary.frames = n;
        self.summary.stabilization_index_deg_s = if n == 0 {
            f64::NAN
        } else {
            self.frames.iter().map(|f| f.1).sum::<f64>() / n as f64
        };
        let info = gazestab_core::control::Faults::SATURATED.0
            | gazestab_core::control::Faults::POSITION_LIMITED.0;
        self.summary.fault_ticks = self.ticks.iter().filter(|r| r.faults & !info != 0).count();
    }

    /// The time series as CSV: time, joint positions and commands, gyro and slip afference /
    /// reafference / exafference, φ_rmse of the latest frame pair (empty before the first).
    pub fn to_csv(&self) -> String {
        let mut s = String::from("t_s");
        for n in &self.joint_names {
            let _ = write!(s, ",q_{n}");
        }
        for n in &self.joint_names {
            let _ = write!(s, ",cmd_{n}");
        }
        for kind in ["afference", "reafference", "exafference"] {
            for axis in ["x", "y", "z"] {
                let _ = write!(s, ",gyro_{kind}_{axis}");
            }
        }
        for kind in ["afference", "reafference", "exafference"] {
            for axis in ["u", "v"] {
                let _ = write!(s, ",slip_{kind}_{axis}");
            }
        }
        s.push_str(",phi_rmse_deg_s,faults");
        for n in &self.joint_names {
            let _ = write!(s, ",enc_q_{n}");
        }
        s.push_str(
            ",cal_status,cal_gyro_bias_x,cal_gyro_bias_y,cal_gyro_bias_z,\
             cal_gyro_time_offset_s,cal_camera_time_offset_s,cal_rate_mismatch",
        );
        s.push('\n');
        let mut f = 0;
        let mut phi: Option<f64> = None;
        for (k, r) in self.ticks.iter().enumerate() {
            while f < self.frames.len() && self.frames[f].0 <= r.t + 1e-9 {
                phi = Some(self.frames[f].1);
                f += 1;
            }
            let _ = write!(s, "{:.4}", r.t);
            for v in r.q.iter().chain(&r.command) {
                let _ = write!(s, ",{v:.7}");
            }
            for g in r.gyro.parts() {
                for v in [g.x, g.y, g.z] {
                    let _ = write!(s, ",{v:.7}");
                }
            }
            for p in r.slip.parts() {
                for v in [p.u, p.v] {
                    let _ = write!(s, ",{v:.7}");
                }
            }
            match phi {
                Some(p) => {
                    let _ = write!(s, ",{p:.5}");
                }
                None => s.push(','),
            }
            let _ = write!(s, ",{}", r.faults);
            match self.encoder_q.get(k) {
                Some(q) => {
                    for v in q {
                        let _ = write!(s, ",{v:.9}");
                    }
                }
                None => s.push_str(&",".repeat(self.joint_names.len())),
            }
            let c = &r.calibration;
            // A number like every column (0 off, 1 frozen, 2 exafference, 3 learning,
            // 4 model mismatch).
            let status = match c.status {
                CalibrationStatus::Off => 0,
                CalibrationStatus::Frozen => 1,
                CalibrationStatus::Exafference => 2,
                CalibrationStatus::Learning => 3,
                CalibrationStatus::ModelMismatch => 4,
            };
            let _ = write!(s, ",{status}");
            for v in [
                c.gyro_bias.x,
                c.gyro_bias.y,
                c.gyro_bias.z,
                c.gyro_time_offset,
                c.camera_time_offset,
            ] {
                let _ = write!(s, ",{v:.7}");
            }
            let _ = write!(s, ",{:.4}", c.rate_mismatch);
            s.push('\n');
        }
        s
    }

    /// The raw gyro samples as CSV: `t_s` (stamp) and the rate per sensor axis (rad/s).
    pub fn gyro_csv(&self) -> String {
        let mut s = String::from("t_s,gyro_x,gyro_y,gyro_z\n");
        for g in &self.gyro_samples {
            let _ = writeln!(
                s,
                "{:.6},{:.9},{:.9},{:.9}",
                g.t, g.omega.x, g.omega.y, g.omega.z
            );
        }
        s
    }

    /// The raw slip samples as CSV: the two frames' times (s), the rate (rad/s), confidence.
    pub fn slip_csv(&self) -> String {
        let mut s = String::from("t_prev_s,t_next_s,slip_u,slip_v,confidence\n");
        for x in &self.slip_samples {
            let _ = writeln!(
                s,
                "{:.6},{:.6},{:.9},{:.9},{:.4}",
                x.t_prev, x.t_next, x.rate.u, x.rate.v, x.confidence
            );
        }
        s
    }

    /// The summary as JSON, with every parameter.
    pub fn summary_json(&self) -> Value {
        let s = &self.summary;
        json!({
            "scenario": s.scenario,
            "method": s.method.as_str(),
            "stabilization_index_deg_s": if s.stabilization_index_deg_s.is_finite() { json!(s.stabilization_index_deg_s) } else { Value::Null },
            "frames": s.frames,
            "fault_ticks": s.fault_ticks,
            "worst_limit_violation_rad": s.worst_limit_violation,
            "parameters": self.parameters,
            "timing": self.timing,
        })
    }
}
