//! The controller interface shared by every backend: timestamped samples in, a velocity
//! command and a diagnostics record out (Fig. 4 wired by a [`Combination`]).
//!
//! Inputs arrive at different rates; each sensor's [pathway](super::pathway) holds the
//! latest. Each [`Controller::step`] runs Fig. 4 as a sequence of stages, each a value in,
//! a value out:
//!
//! 1. the encoder gate ([`EncoderPathway::check`]): no block runs without fresh encoders;
//! 2. the forward model ([`ForwardModel::predict`], eqs. 5–8) at the encoder state, into a
//!    short history of predictions;
//! 3. the gyro's and the slip's readings ([`GyroPathway::check`], [`SlipPathway::check`]);
//! 4. the comparison ([`Comparison`]): each late measurement against the prediction for the
//!    instants it was measured at (the gyro at its sample time, the slip averaged over its
//!    two frames' capture times);
//! 5. the gaze IK (eqs. 3–4, [`GazeIk::solve`]);
//! 6. the reflexes ([`Reflexes`], eqs. 1–2) on the inputs the [`Combination`] selects;
//! 7. their combination ([`Combination::combine`]);
//! 8. the limits ([`limits::apply`]).
//!
//! What persists between steps is the controller's state (pathways, history, target, the
//! last gaze geometry); the [`Diagnostics`] are only written from the stages' values.
//!
//! The step allocates nothing and never panics: non-finite, stale or inconsistent input
//! disables only the pathway it feeds and is reported in [`Diagnostics::faults`].

use super::combination::{Combination, Method};
use super::comparison::{Afferences, BodyRotation, Comparison};
use super::error::ControlError;
use super::eyes::EyeMap;
use super::faults::Faults;
use super::forward_model::{ForwardModel, Reafference};
use super::gaze_ik::{GazeIk, GazeIkOutput};
use super::health::FaultLog;
use super::history::{GyroExafferenceHistory, PredictionHistory};
use super::limits;
use super::okr::Okr;
use super::online_calibration::{
    CalibrationEstimate, CalibrationInput, CalibrationStatus, OnlineCalibration,
};
use super::pathway::{EncoderPathway, GyroPathway, SlipPathway};
use super::rates::{EyeRates, ImageRate};
use super::reflexes::Reflexes;
use super::reliability::Reliability;
use super::samples::{EncoderSample, GyroSample, SlipSample};
use super::version::Version;
use super::vor::Vor;
use super::ControllerConfig;
use crate::robot::Robot;
use nalgebra::Vector3;

/// Everything one step computed, for logs, plots and fault handling.
#[derive(Debug, Clone)]
pub struct Diagnostics {
    /// Time of the step (s).
    pub t: f64,
    /// The method in force.
    pub method: Method,
    /// Gyro signals (rad/s, IMU frame). Zero when the gyro is unavailable. With the online
    /// calibration running, the afference is the reading corrected by its estimates.
    pub gyro: Afferences<Vector3<f64>>,
    /// Slip signals `(u̇, v̇)` (rad/s). Zero when the slip is unavailable.
    pub slip: Afferences<ImageRate>,
    /// The forward model's prediction at this step's encoder time.
    pub reafference_now: Reafference,
    /// IK contribution per joint (model order, rad/s), before the combination's scale.
    pub ik: Vec<f64>,
    /// VOR contribution (rad/s).
    pub vor: EyeRates,
    /// OKR contribution (rad/s).
    pub okr: EyeRates,
    /// The IK's fixation point, λ and task velocities.
    pub gaze: GazeIkOutput,
    /// The target fixation point (controller's frame, m).
    pub target: Vector3<f64>,
    /// Factor by which the command was scaled to respect velocity limits (1 = none).
    pub saturation_scale: f64,
    /// What went wrong or was limited.
    pub faults: Faults,
    /// The online calibration's estimates and what it did this step
    /// ([`super::online_calibration`]; status `off` when it does not run).
    pub calibration: CalibrationEstimate,
}

impl Diagnostics {
    /// A step that commanded nothing (no usable encoders): the contributions zero; the
    /// prediction, gaze and target those of the last full step.
    fn record_idle(&mut self, t: f64, method: Method, faults: Faults) {
        if self.calibration.status != CalibrationStatus::Off {
            self.calibration.status = CalibrationStatus::Frozen;
        }
        self.t = t;
        self.method = method;
        self.gyro = Afferences::default();
        self.slip = Afferences::default();
        self.ik.fill(0.0);
        self.vor = EyeRates::default();
        self.okr = EyeRates::default();
        self.saturation_scale = 1.0;
        self.faults = faults;
    }
}

/// The gaze stabilization controller of one robot head.
///
/// Feed it the latest samples as they arrive, call [`Controller::step`] at the control
/// rate, send the command to the joints:
///
/// ```
/// use gazestab_core::{Controller, ControllerConfig, EncoderSample, GyroSample, Method, Robot};
/// use nalgebra::Vector3;
///
/// let robot = Robot::load("armar3").unwrap();
/// let mut ctl = Controller::new(&robot, ControllerConfig::default(), Method::Vor).unwrap();
/// let (q, qd) = (vec![0.0; robot.nq()], vec![0.0; robot.nq()]);
/// for k in 0..30 {
///     let t = 0.01 * k as f64;
///     ctl.set_encoders(EncoderSample { t, q: &q, qd: &qd });
///     // The head turns left at 0.2 rad/s, which the encoders do not see (with the noise
///     // of a real gyro: a reading repeated for 0.1 s is a frozen gyro).
///     let yaw = 0.2 + 1e-3 * (k % 2) as f64;
///     ctl.push_gyro(GyroSample { t, omega: Vector3::new(0.0, 0.0, yaw) });
///     ctl.step(t);
/// }
/// // The VOR turns the eyes right (eq. 1), against the head.
/// assert!(ctl.command()[robot.eye_pan] > 0.1);
/// assert!(ctl.diagnostics().vor.pan > 0.1);
/// ```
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
    /// The gyro's exafference by sample time, for the fuller slip prediction.
    gyro_exafference: GyroExafferenceHistory,
    /// The VOR's and the OKR's input weights (`reafference-full`).
    vor_reliability: Reliability<3>,
    okr_reliability: Reliability<2>,
    /// The gyro's bias and the time offsets, tracked online.
    calibration: OnlineCalibration,
    encoders: EncoderPathway,
    gyro: GyroPathway,
    slip: SlipPathway,
    fault_log: FaultLog,
    target: Option<Vector3<f64>>,
    /// The last gaze geometry: its λ is the forward model's depth (eq. 7) at the next step.
    gaze: GazeIkOutput,
    /// The IK stage's output buffer (model order); swapped into the diagnostics after a step.
    ik_rates: Vec<f64>,
    /// The follower eyes' vergence offsets (they track the leader's angle).
    version: Version,
    command: Vec<f64>,
    diag: Diagnostics,
}

impl Controller {
    /// A controller for `robot` running `method`; fails on an invalid `config` or a robot
    /// the IK cannot drive.
    pub fn new(
        robot: &Robot,
        config: ControllerConfig,
        method: Method,
    ) -> Result<Controller, ControlError> {
        config.validate()?;
        let ik = GazeIk::new(robot, config.ik)?;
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
            gyro_exafference: GyroExafferenceHistory::default(),
            vor_reliability: Reliability::default(),
            okr_reliability: Reliability::default(),
            calibration: OnlineCalibration::default(),
            encoders: EncoderPathway::new(nq),
            gyro: GyroPathway::default(),
            slip: SlipPathway::default(),
            fault_log: FaultLog::default(),
            target: None,
            gaze: GazeIkOutput::default(),
            ik_rates: vec![0.0; nq],
            version: Version::new(robot),
            command: vec![0.0; nq],
            diag: Diagnostics {
                t: 0.0,
                method,
                gyro: Afferences::default(),
                slip: Afferences::default(),
                reafference_now: Reafference::default(),
                ik: vec![0.0; nq],
                vor: EyeRates::default(),
                okr: EyeRates::default(),
                gaze: GazeIkOutput::default(),
                target: Vector3::zeros(),
                saturation_scale: 1.0,
                faults: Faults::ENCODER_STALE,
                calibration: CalibrationEstimate::default(),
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
        self.encoders.receive(s, &self.robot, &self.config);
    }

    /// Latest gyro sample.
    pub fn push_gyro(&mut self, s: GyroSample) {
        self.gyro.receive(s, &self.config);
    }

    /// Latest retinal-slip sample.
    pub fn push_slip(&mut self, s: SlipSample) {
        self.slip.receive(s);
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
        let robot = &self.robot;
        let config = &self.config;
        let c = self.combination;

        // 1. Encoders: without them nothing is safe to do.
        let enc = self.encoders.check(t, config, &mut self.fault_log);
        let mut faults = enc.faults;
        let Some(enc) = enc.sample else {
            self.diag.record_idle(t, self.method, faults);
            return &self.command;
        };

        // 2. Forward model at the encoder state (eqs. 5–8), into the history.
        let depth = if self.target.is_some() {
            self.gaze.lambda.max(0.05)
        } else {
            config.fixation_distance
        };
        let Some(now) = self.forward.predict(robot, enc.q, enc.qd, depth) else {
            faults.insert(Faults::ENCODER_INVALID);
            self.diag.record_idle(t, self.method, faults);
            return &self.command;
        };
        self.history.push(enc.t, now.gyro, now.slip);
        let data = self.forward.data();
        let cam_pose = data.link_pose[robot.camera_link];
        let camera_from_imu = cam_pose.rotation.inverse() * data.link_pose[robot.imu_link].rotation;
        let target = *self.target.get_or_insert_with(|| {
            cam_pose.translation.vector
                + cam_pose.rotation * Vector3::z() * config.fixation_distance
        });

        // 3. The gyro's and the slip's readings.
        let gyro = self.gyro.check(t, config, &mut self.fault_log);
        faults.insert(gyro.faults);
        let slip = self
            .slip
            .check(t, config, robot.camera_rate_hz, &mut self.fault_log);
        faults.insert(slip.faults);

        // The online calibration's estimates (from earlier steps) correct the samples.
        let calibrating = config.calibration.enabled(c.calibrates_online);
        let (gyro_sample, slip_sample) = if calibrating {
            (
                gyro.sample
                    .map(|g| self.calibration.correct_gyro(g, &config.calibration)),
                slip.sample
                    .map(|s| self.calibration.correct_slip(s, &config.calibration)),
            )
        } else {
            (gyro.sample, slip.sample)
        };
        // The slip statistic the method compares: the window's mean where it has one.
        let slip_sample = match slip_sample {
            Some(s) if c.slip_uses_window_mean => Some(SlipSample {
                rate: s.window_mean.unwrap_or(s.rate),
                ..s
            }),
            s => s,
        };

        // 4. Afference − reafference = exafference, per modality.
        let compared = Comparison::new(
            &self.history,
            &now,
            gyro_sample,
            slip_sample,
            c.slip_prediction_uses_gyro.then_some(BodyRotation {
                camera_from_imu: &camera_from_imu,
                gyro_exafference: &mut self.gyro_exafference,
                weight: c
                    .weigh_reflex_inputs
                    .then_some((&mut self.vor_reliability, config.reliability_time)),
            }),
        );

        // The calibration learns from this step's raw samples (when quiet; module docs).
        let calibration = if calibrating {
            let input = CalibrationInput {
                history: &self.history,
                gyro: gyro.sample,
                slip: slip.sample,
                slip_healthy: slip.healthy,
                faults,
            };
            self.calibration.update(t, input, &config.calibration)
        } else {
            self.calibration.set_off();
            self.calibration.estimate()
        };

        // 5. IK (eqs. 3–4); without it, λ and the fixation point still follow the target.
        self.ik_rates.fill(0.0);
        let gaze = if c.ik {
            let out = self
                .ik
                .solve(robot, data, enc.q, enc.qd, &target, &mut self.ik_rates);
            if out.is_none() {
                self.ik_rates.fill(0.0);
                faults.insert(Faults::IK_FAILED);
            }
            out
        } else {
            Some(GazeIkOutput::along_line_of_sight(&cam_pose, &target))
        };
        if let Some(g) = gaze {
            self.gaze = g;
        }

        // 6. Reflexes (eqs. 1–2) on what the combination feeds them.
        let vor_input = compared
            .gyro
            .and_then(|a| c.vor.select(&a))
            .filter(|_| config.vor_enabled);
        let okr_input = compared
            .slip
            .filter(|_| slip.healthy)
            .and_then(|a| c.okr.select(&a))
            .filter(|_| config.okr_enabled);
        // Each input weighed by its share of signal over noise (reafference-full only).
        let (vor_input, okr_input) = if c.weigh_reflex_inputs {
            let tau = config.reliability_time;
            // The gyro's weights come from the comparison, whose slip prediction used them.
            let vor_input =
                vor_input.map(|w| compared.gyro_weight.map_or(w, |k| w.component_mul(&k)));
            let okr_input = match (okr_input, slip_sample) {
                (Some(s), Some(sample)) => {
                    let [ku, kv] = self
                        .okr_reliability
                        .update(sample.t_next, s.to_array(), tau);
                    Some(ImageRate::new(ku * s.u, kv * s.v))
                }
                _ => {
                    self.okr_reliability.gap();
                    None
                }
            };
            (vor_input, okr_input)
        } else {
            (vor_input, okr_input)
        };
        let reflexes = if vor_input.is_some() || okr_input.is_some() {
            Reflexes::new(
                &EyeMap::new(robot, data),
                &self.vor,
                &self.okr,
                vor_input,
                okr_input,
                &camera_from_imu,
            )
        } else {
            Reflexes::default() // what they give without input, without the eye map's cost
        };
        faults.insert(reflexes.faults);

        // 7. Combination: one code path for every method.
        c.combine(
            robot,
            &self.ik_rates,
            reflexes.vor,
            reflexes.okr,
            &mut self.command,
        );

        // 8. Limits.
        let version = (self.method != Method::None).then_some(&mut self.version);
        let limited = limits::apply(robot, enc.q, config.dt, version, &mut self.command);
        faults.insert(limited.faults);

        let d = &mut self.diag;
        d.t = t;
        d.method = self.method;
        d.gyro = compared.gyro.unwrap_or_default();
        d.slip = compared.slip.unwrap_or_default();
        d.reafference_now = now;
        // The IK's rates become the diagnostics' (a swap, not a copy); the stage refills its
        // buffer next step.
        std::mem::swap(&mut d.ik, &mut self.ik_rates);
        d.vor = reflexes.vor;
        d.okr = reflexes.okr;
        d.gaze = self.gaze;
        d.target = target;
        d.saturation_scale = limited.saturation_scale;
        d.faults = faults;
        d.calibration = calibration;
        &self.command
    }
}
