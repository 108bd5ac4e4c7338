//! The controller interface shared by every backend: timestamped samples in, a velocity
//! command and a diagnostics record out (Fig. 4 wired by a [`Combination`]).
//!
//! Inputs arrive at different rates; the controller holds the latest of each. Each
//! [`Controller::step`] runs the forward model on the latest encoders, stores its prediction
//! in a short history, and compares each late measurement with the prediction for the
//! instants it was measured at: the gyro with the prediction at its sample time, the slip
//! with the prediction averaged over its two frames' capture times.
//!
//! The step allocates nothing and never panics: non-finite, stale or inconsistent input
//! disables only the pathway it feeds and is reported in [`Diagnostics::faults`].

use super::combination::{Combination, Method, ReflexInput};
use super::eyes::EyeMap;
use super::faults::Faults;
use super::forward_model::{ForwardModel, Reafference};
use super::gaze_ik::{GazeIk, GazeIkOutput, GazeIkParams};
use super::health::{FaultLog, Health, Pathway};
use super::history::PredictionHistory;
use super::okr::Okr;
use super::samples::{EncoderSample, GyroSample, SlipSample};
use super::vor::Vor;
use super::ControllerConfig;
use crate::robot::Robot;
use nalgebra::Vector3;

/// A measured signal, its prediction and their difference.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Afferences<T> {
    /// The measurement (afference).
    pub afference: T,
    /// The forward model's prediction (reafference).
    pub reafference: T,
    /// Measurement minus prediction (exafference).
    pub exafference: T,
}

/// Everything one step computed, for logs, plots and fault handling.
#[derive(Debug, Clone)]
pub struct Diagnostics {
    /// Time of the step (s).
    pub t: f64,
    /// The method in force.
    pub method: Method,
    /// Gyro signals (rad/s, IMU frame). Zero when the gyro is unavailable.
    pub gyro: Afferences<Vector3<f64>>,
    /// Slip signals `[u̇, v̇]` (rad/s). Zero when the slip is unavailable.
    pub slip: Afferences<[f64; 2]>,
    /// The forward model's prediction at this step's encoder time.
    pub reafference_now: Reafference,
    /// IK contribution per joint (model order, rad/s), before the combination's scale.
    pub ik: Vec<f64>,
    /// VOR contribution `[q̇_tilt, q̇_pan]` (rad/s).
    pub vor: [f64; 2],
    /// OKR contribution `[q̇_tilt, q̇_pan]` (rad/s).
    pub okr: [f64; 2],
    /// The IK's fixation point, λ and task velocities.
    pub gaze: GazeIkOutput,
    /// The target fixation point (controller's frame, m).
    pub target: Vector3<f64>,
    /// Factor by which the command was scaled to respect velocity limits (1 = none).
    pub saturation_scale: f64,
    /// What went wrong or was limited.
    pub faults: Faults,
}

/// The gaze stabilization controller of one robot head.
#[derive(Debug, Clone)]
pub struct Controller {
    robot: Robot,
    config: ControllerConfig,
    method: Method,
    combination: Combination,
    forward: ForwardModel,
    vor: Vor,
    okr: Okr,
    ik: GazeIk,
    history: PredictionHistory,
    enc_t: f64,
    enc_q: Vec<f64>,
    enc_qd: Vec<f64>,
    enc_valid: bool,
    enc_detect: Faults,
    gyro: Option<GyroSample>,
    gyro_detect: Faults,
    gyro_last_raw: Option<GyroSample>,
    gyro_frozen_since: Option<f64>,
    slip: Option<SlipSample>,
    slip_detect: Faults,
    slip_new: bool,
    enc_health: Health,
    gyro_health: Health,
    slip_health: Health,
    fault_log: FaultLog,
    target: Option<Vector3<f64>>,
    command: Vec<f64>,
    diag: Diagnostics,
}

fn finite(v: &[f64]) -> bool {
    v.iter().all(|x| x.is_finite())
}

impl Controller {
    /// A controller for `robot` running `method`.
    pub fn new(
        robot: &Robot,
        config: ControllerConfig,
        method: Method,
    ) -> Result<Controller, String> {
        config.validate()?;
        let ik = GazeIk::new(
            robot,
            GazeIkParams {
                kp: config.kp,
                w_camera: config.w_camera,
                w_neck: config.w_neck,
                w_eye: config.w_eye,
                w_virtual: config.w_virtual,
                damping: config.damping,
                k_joint_limits: config.k_joint_limits,
            },
        )?;
        let nq = robot.nq();
        Ok(Controller {
            robot: robot.clone(),
            config,
            method,
            combination: method.combination(),
            forward: ForwardModel::new(robot),
            vor: Vor { gain: config.k_vor },
            okr: Okr { gain: config.k_okr },
            ik,
            history: PredictionHistory::default(),
            enc_t: f64::NEG_INFINITY,
            enc_q: vec![0.0; nq],
            enc_qd: vec![0.0; nq],
            enc_valid: false,
            enc_detect: Faults::NONE,
            gyro: None,
            gyro_detect: Faults::NONE,
            gyro_last_raw: None,
            gyro_frozen_since: None,
            slip: None,
            slip_detect: Faults::NONE,
            slip_new: false,
            enc_health: Health::new(Pathway::Encoders),
            gyro_health: Health::new(Pathway::Gyro),
            slip_health: Health::new(Pathway::Slip),
            fault_log: FaultLog::default(),
            target: None,
            command: vec![0.0; nq],
            diag: Diagnostics {
                t: 0.0,
                method,
                gyro: Afferences::default(),
                slip: Afferences::default(),
                reafference_now: Reafference::default(),
                ik: vec![0.0; nq],
                vor: [0.0; 2],
                okr: [0.0; 2],
                gaze: GazeIkOutput::default(),
                target: Vector3::zeros(),
                saturation_scale: 1.0,
                faults: Faults::ENCODER_STALE,
            },
        })
    }

    /// The robot this controller drives.
    pub fn robot(&self) -> &Robot {
        &self.robot
    }

    /// The parameters in force.
    pub fn config(&self) -> &ControllerConfig {
        &self.config
    }

    /// The method in force.
    pub fn method(&self) -> Method {
        self.method
    }

    /// Changes the method at run time.
    pub fn set_method(&mut self, method: Method) {
        self.method = method;
        self.combination = method.combination();
    }

    /// Sets the target fixation point (controller's frame: the robot's base with unknown
    /// joints at zero; m). With `kp > 0` the IK shifts the gaze to it (eq. 3). Non-finite
    /// targets are ignored and `false` returned.
    pub fn set_target(&mut self, target: Vector3<f64>) -> bool {
        if target.iter().all(|x| x.is_finite()) {
            self.target = Some(target);
            true
        } else {
            false
        }
    }

    /// The target fixation point, once known.
    pub fn target(&self) -> Option<Vector3<f64>> {
        self.target
    }

    /// Latest encoder sample. Wrong lengths or non-finite values are held as a fault.
    pub fn set_encoders(&mut self, s: EncoderSample<'_>) {
        if s.q.len() != self.enc_q.len()
            || s.qd.len() != self.enc_qd.len()
            || !finite(s.q)
            || !finite(s.qd)
            || !s.t.is_finite()
        {
            self.enc_detect.insert(Faults::ENCODER_INVALID);
            return;
        }
        if s.t < self.enc_t {
            self.enc_detect.insert(Faults::TIME_BACKWARDS);
            return;
        }
        if self.enc_valid {
            let dt = s.t - self.enc_t;
            for (qi, info) in self.robot.joints.iter().enumerate() {
                let lim = info.velocity_limit;
                if info.role.is_known()
                    && lim.is_finite()
                    && (s.q[qi] - self.enc_q[qi]).abs()
                        > self.config.encoder_jump_factor * lim * dt + 0.01
                {
                    // Accepted (it may be the new truth), but every block waits out the
                    // recovery time.
                    self.enc_detect.insert(Faults::ENCODER_JUMP);
                }
            }
        }
        self.enc_t = s.t;
        self.enc_q.copy_from_slice(s.q);
        self.enc_qd.copy_from_slice(s.qd);
        self.enc_valid = true;
    }

    /// Latest gyro sample.
    pub fn push_gyro(&mut self, s: GyroSample) {
        if !(s.t.is_finite() && s.omega.iter().all(|x| x.is_finite())) {
            self.gyro_detect.insert(Faults::GYRO_INVALID);
            return;
        }
        if self.gyro_last_raw.is_some_and(|g| s.t < g.t) {
            self.gyro_detect.insert(Faults::TIME_BACKWARDS);
            return;
        }
        let previous = self.gyro_last_raw.replace(s);
        let spike = s.omega.amax() > self.config.gyro_max_rate
            || previous.is_some_and(|p| {
                s.t - p.t < 0.05 && (s.omega - p.omega).amax() > self.config.gyro_max_jump
            });
        if spike {
            self.gyro_detect.insert(Faults::GYRO_SPIKE);
            return;
        }
        // Identical readings: real MEMS output always carries noise.
        match (previous, self.gyro_frozen_since) {
            (Some(p), None) if p.omega == s.omega => self.gyro_frozen_since = Some(p.t),
            (Some(p), Some(_)) if p.omega == s.omega => {}
            _ => self.gyro_frozen_since = None,
        }
        self.gyro = Some(s);
    }

    /// Latest retinal-slip sample.
    pub fn push_slip(&mut self, s: SlipSample) {
        let ok = s.t_prev.is_finite()
            && s.t_next.is_finite()
            && s.t_next > s.t_prev
            && s.rate.iter().all(|x| x.is_finite())
            && s.confidence.is_finite();
        if !ok {
            self.slip_detect.insert(Faults::SLIP_INVALID);
            return;
        }
        if self.slip.is_some_and(|p| s.t_next < p.t_next) {
            self.slip_detect.insert(Faults::TIME_BACKWARDS);
            return;
        }
        self.slip = Some(s);
        self.slip_new = true;
    }

    /// Every pathway change (fault raised or cleared) so far, oldest first.
    pub fn fault_log(&self) -> &FaultLog {
        &self.fault_log
    }

    /// The last command (model order, rad/s): zero for joints not controlled.
    pub fn command(&self) -> &[f64] {
        &self.command
    }

    /// The last diagnostics.
    pub fn diagnostics(&self) -> &Diagnostics {
        &self.diag
    }

    /// One control step at time `t` (s): returns the velocity command for every joint (model
    /// order; zero for joints not controlled) and fills the diagnostics.
    pub fn step(&mut self, t: f64) -> &[f64] {
        self.command.fill(0.0);
        let d = &mut self.diag;
        d.t = t;
        d.method = self.method;
        d.ik.fill(0.0);
        d.vor = [0.0; 2];
        d.okr = [0.0; 2];
        d.gyro = Afferences::default();
        d.slip = Afferences::default();
        d.saturation_scale = 1.0;
        d.faults = Faults::NONE;

        // Encoders: without them nothing is safe to do.
        let recovery = self.config.recovery_time;
        let mut faults = std::mem::take(&mut self.enc_detect);
        let age = t - self.enc_t;
        if !self.enc_valid || !t.is_finite() || age.is_nan() || age > self.config.encoder_timeout {
            faults.insert(Faults::ENCODER_STALE);
        }
        let t_log = if t.is_finite() { t } else { self.enc_t };
        if !self
            .enc_health
            .update(t_log, faults, &mut self.fault_log, recovery)
        {
            if faults.without(Faults::INFORMATION).is_empty() {
                faults.insert(Faults::RECOVERING);
            }
            self.diag.faults = faults;
            return &self.command;
        }

        // Forward model at the encoder state, into the history.
        let fixation_distance = self.diag.gaze.lambda.max(0.05);
        let z = if self.target.is_some() {
            fixation_distance
        } else {
            self.config.fixation_distance
        };
        let Some(pred) = self
            .forward
            .predict(&self.robot, &self.enc_q, &self.enc_qd, z)
        else {
            faults.insert(Faults::ENCODER_INVALID);
            self.diag.faults = faults;
            return &self.command;
        };
        self.history.push(self.enc_t, pred.gyro, pred.slip);
        self.diag.reafference_now = pred;
        let data = self.forward.data();
        let cam_pose = data.link_pose[self.robot.camera_link];
        let camera_from_imu =
            cam_pose.rotation.inverse() * data.link_pose[self.robot.imu_link].rotation;
        let target = *self.target.get_or_insert_with(|| {
            cam_pose.translation.vector
                + cam_pose.rotation * Vector3::z() * self.config.fixation_distance
        });
        self.diag.target = target;
        let c = self.combination;

        // Gyro pathway.
        let mut vor_input: Option<Vector3<f64>> = None;
        let mut gyro_faults = std::mem::take(&mut self.gyro_detect);
        match self.gyro {
            Some(g) if t - g.t <= self.config.gyro_timeout => {
                if self
                    .gyro_frozen_since
                    .is_some_and(|f| g.t - f > self.config.gyro_frozen_time)
                {
                    gyro_faults.insert(Faults::GYRO_FROZEN);
                }
            }
            _ => gyro_faults.insert(Faults::GYRO_STALE),
        }
        let gyro_ok = self
            .gyro_health
            .update(t, gyro_faults, &mut self.fault_log, recovery);
        if !gyro_ok && gyro_faults.is_empty() {
            gyro_faults.insert(Faults::RECOVERING);
        }
        faults.insert(gyro_faults);
        match self.gyro {
            Some(g) if gyro_ok => {
                let pred_g = self.history.gyro_at(g.t).unwrap_or(pred.gyro);
                let a = Afferences {
                    afference: g.omega,
                    reafference: pred_g,
                    exafference: g.omega - pred_g,
                };
                self.diag.gyro = a;
                vor_input = match c.vor {
                    ReflexInput::Off => None,
                    ReflexInput::Afference => Some(a.afference),
                    ReflexInput::Exafference => Some(a.exafference),
                };
            }
            _ => {}
        }

        // Slip pathway.
        let mut okr_input: Option<[f64; 2]> = None;
        let mut slip_faults = std::mem::take(&mut self.slip_detect);
        if let Some(s) = self.slip {
            if std::mem::take(&mut self.slip_new) && t - s.t_next > self.config.slip_max_latency {
                slip_faults.insert(Faults::SLIP_LATE);
                self.slip = None;
            }
        }
        match self.slip {
            Some(s) if t - s.t_next <= self.config.slip_timeout => {
                if s.confidence < self.config.min_slip_confidence {
                    slip_faults.insert(Faults::SLIP_LOW_CONFIDENCE);
                }
                if s.t_next - s.t_prev > 1.5 / self.robot.camera_rate_hz {
                    slip_faults.insert(Faults::FRAMES_DROPPED);
                }
            }
            _ => slip_faults.insert(Faults::SLIP_STALE),
        }
        let slip_ok = self
            .slip_health
            .update(t, slip_faults, &mut self.fault_log, recovery);
        if !slip_ok && slip_faults.without(Faults::INFORMATION).is_empty() {
            slip_faults.insert(Faults::RECOVERING);
        }
        faults.insert(slip_faults);
        match self.slip {
            Some(s) if t - s.t_next <= self.config.slip_timeout => {
                let mut pred_s = self
                    .history
                    .slip_mean(s.t_prev, s.t_next)
                    .unwrap_or(pred.slip);
                if c.slip_prediction_uses_gyro {
                    // Image motion explained by the gyro's exafference (a rotation of the body
                    // the kinematics cannot see): u̇ = −ω_y, v̇ = +ω_x in the camera frame.
                    let w = camera_from_imu * self.diag.gyro.exafference;
                    pred_s[0] -= w.y;
                    pred_s[1] += w.x;
                }
                let ex = [s.rate[0] - pred_s[0], s.rate[1] - pred_s[1]];
                self.diag.slip = Afferences {
                    afference: s.rate,
                    reafference: pred_s,
                    exafference: ex,
                };
                if slip_ok {
                    okr_input = match c.okr {
                        ReflexInput::Off => None,
                        ReflexInput::Afference => Some(s.rate),
                        ReflexInput::Exafference => Some(ex),
                    };
                }
            }
            _ => {}
        }

        // IK (eqs. 3–4).
        let robot = &self.robot;
        if c.ik {
            match self.ik.solve(
                robot,
                data,
                &self.enc_q,
                &self.enc_qd,
                &target,
                &mut self.diag.ik,
            ) {
                Some(out) => self.diag.gaze = out,
                None => {
                    self.diag.ik.fill(0.0);
                    faults.insert(Faults::IK_FAILED);
                }
            }
        } else {
            // Keep λ and the fixation point current for the forward model and the logs.
            let p = cam_pose.translation.vector;
            let zc = cam_pose.rotation * Vector3::z();
            let lambda = (target - p).dot(&zc).max(0.05);
            self.diag.gaze = GazeIkOutput {
                fixation_point: p + zc * lambda,
                lambda,
                ..GazeIkOutput::default()
            };
        }

        // Reflexes (eqs. 1–2), as camera rates mapped onto tilt and pan.
        let eyes = EyeMap::new(robot, data);
        let reflex_rate = |rate: [f64; 2], faults: &mut Faults| -> [f64; 2] {
            match eyes.solve(rate) {
                Some(v) => v,
                None => {
                    faults.insert(Faults::EYES_SINGULAR);
                    [0.0; 2]
                }
            }
        };
        if !self.config.vor_enabled {
            vor_input = None;
        }
        if !self.config.okr_enabled {
            okr_input = None;
        }
        if let Some(w) = vor_input {
            self.diag.vor = reflex_rate(self.vor.camera_rate(&w, &camera_from_imu), &mut faults);
        }
        if let Some(s) = okr_input {
            self.diag.okr = reflex_rate(self.okr.camera_rate(s), &mut faults);
        }

        // Combination: one code path for every method.
        for (qi, v) in self.command.iter_mut().enumerate() {
            *v = self.diag.ik[qi];
        }
        for k in 0..2 {
            let qi = [robot.eye_tilt, robot.eye_pan][k];
            self.command[qi] += self.diag.vor[k] + self.diag.okr[k];
        }
        for &f in &robot.eye_pan_followers {
            self.command[f] = self.command[robot.eye_pan];
        }
        for (qi, v) in self.command.iter_mut().enumerate() {
            *v = if robot.joints[qi].controlled {
                *v * c.scale
            } else {
                0.0
            };
        }

        // Safety: no non-finite command, velocity limits by scaling the whole vector,
        // and no joint pushed past its position limit.
        if !finite(&self.command) {
            self.command.fill(0.0);
            faults.insert(Faults::IK_FAILED);
        }
        let mut ratio: f64 = 1.0;
        for (qi, v) in self.command.iter().enumerate() {
            let lim = robot.joints[qi].velocity_limit;
            if v.abs() > lim {
                ratio = ratio.max(v.abs() / lim);
            }
        }
        if ratio > 1.0 {
            let s = 1.0 / ratio;
            self.command.iter_mut().for_each(|v| *v *= s);
            self.diag.saturation_scale = s;
            faults.insert(Faults::SATURATED);
        }
        let dt = self.config.dt;
        for (qi, v) in self.command.iter_mut().enumerate() {
            let (lo, hi) = robot.model.q_limits(qi);
            let q = self.enc_q[qi];
            let max_v = ((hi - q) / dt).max(0.0);
            let min_v = ((lo - q) / dt).min(0.0);
            if *v > max_v || *v < min_v {
                *v = v.clamp(min_v, max_v);
                faults.insert(Faults::POSITION_LIMITED);
            }
        }
        self.diag.faults = faults;
        &self.command
    }
}
