//! One closed-loop run of a method in a scenario: a simulated robot ([`Simulated`], the
//! simulator's [`SimBackend`] by default) under the scenario's faults ([`Faulty`]), the
//! [`Controller`], and a camera model that produces both the OKR's slip and the per-frame
//! image-motion metric. The same loop serves `gazestab run` and `gazestab paper`, for any
//! backend ([`run_backend`]).

mod error;
mod geometric;
mod log;
mod rendered;

pub use error::{CameraError, ExperimentError};
pub use geometric::GeometricCamera;
pub use log::{RunLog, RunSummary, RunTiming, Split, TickRow};
pub use rendered::{scene_state, FrameRecorder, FrameSource, RenderedCamera};

use crate::backend::{SimBackend, Simulated};
use crate::faults::Faulty;
use crate::scenario::Scenario;
use crate::sensors::SlipSource;
use gazestab_core::control::{
    Controller, ControllerConfig, EncoderSample, GyroSample, Method, SlipSample,
};
use gazestab_core::robot::Robot;
use nalgebra::Vector3;
use std::time::Instant;

/// A camera model for a run: a [`SlipSource`] for the OKR that also measures the image
/// motion of each frame pair (φ_rmse of eq. 9, deg/s) for the evaluation.
pub trait EvaluationCamera: SlipSource {
    /// φ_rmse of the frame pairs completed since the last call, `(t, deg/s)`, oldest first.
    fn drain_frame_metrics(&mut self, out: &mut Vec<(f64, f64)>);
    /// What this camera computes the metric with, for the report.
    fn metric_name(&self) -> String;
    /// The settings of its image processing (eq. 9's flow, the OKR's slip), for the run's
    /// parameters and the report.
    fn vision_parameters(&self) -> serde_json::Value {
        serde_json::Value::Null
    }
    /// Time spent so far in its image processing (0 for a camera that renders nothing).
    fn stage_times(&self) -> StageTimes {
        StageTimes::default()
    }
}

/// Time spent in a camera's stages over a run (s of wall time of the thread that ran it).
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize)]
pub struct StageTimes {
    /// Rendering the frames (with the motion-blur sub-frames).
    pub render_s: f64,
    /// Eq. 9's Farnebäck flow and the slip read from it.
    pub flow_s: f64,
}

impl<C: EvaluationCamera + ?Sized> EvaluationCamera for &mut C {
    fn drain_frame_metrics(&mut self, out: &mut Vec<(f64, f64)>) {
        (**self).drain_frame_metrics(out)
    }
    fn metric_name(&self) -> String {
        (**self).metric_name()
    }
    fn vision_parameters(&self) -> serde_json::Value {
        (**self).vision_parameters()
    }
    fn stage_times(&self) -> StageTimes {
        (**self).stage_times()
    }
}

/// Runs `method` in `scenario` on `robot` to the scenario's end, in the simulator seen
/// through `camera` and under the scenario's faults, and returns the time series and the
/// summary. `on_tick(t, duration)` is called every control tick (progress bars).
pub fn run<C: EvaluationCamera>(
    robot: &Robot,
    scenario: &Scenario,
    method: Method,
    config: ControllerConfig,
    camera: C,
    on_tick: impl FnMut(f64, f64),
) -> Result<RunLog, ExperimentError> {
    run_with_controller_head(robot, robot, scenario, method, config, camera, on_tick)
}

/// [`run`] with the controller given another head configuration, `controller_head` (e.g. a
/// calibrated one), while the world stays `robot` with the scenario's `[miscalibration]`:
/// the controller's raw samples pass through `controller_head`'s `[calibration]`
/// ([`gazestab_core::calibration::SensorCorrection`]) and the slip is converted with its
/// focal length. The two must be the same kinematic robot (same joints in the same order;
/// the caller checks and says what else differs).
pub fn run_with_controller_head<C: EvaluationCamera>(
    robot: &Robot,
    controller_head: &Robot,
    scenario: &Scenario,
    method: Method,
    config: ControllerConfig,
    camera: C,
    on_tick: impl FnMut(f64, f64),
) -> Result<RunLog, ExperimentError> {
    let start = Instant::now();
    let mut sim = SimBackend::new(robot, scenario, camera)?;
    sim.set_controller_focal_length(controller_head.intrinsics.fx);
    let backend = Faulty::new(sim, &scenario.faults, robot.eye_pan);
    closed_loop(
        robot,
        controller_head,
        scenario,
        method,
        config,
        backend,
        start,
        on_tick,
    )
}

/// Runs `method` on `backend` (a simulation of `scenario` on `robot`, its faults already
/// applied, e.g. by [`Faulty`]) to its end: the loop of [`run`] for any simulated robot.
pub fn run_backend<B>(
    robot: &Robot,
    scenario: &Scenario,
    method: Method,
    config: ControllerConfig,
    backend: B,
    on_tick: impl FnMut(f64, f64),
) -> Result<RunLog, ExperimentError>
where
    B: Simulated,
    B::Source: EvaluationCamera,
{
    closed_loop(
        robot,
        robot,
        scenario,
        method,
        config,
        backend,
        Instant::now(),
        on_tick,
    )
}

/// The closed loop; `start` is when building the run began (for its timing). The
/// controller runs on `controller_head` and gets the raw samples through its correction;
/// the log records the raw samples.
#[allow(clippy::too_many_arguments)]
fn closed_loop<B>(
    robot: &Robot,
    controller_head: &Robot,
    scenario: &Scenario,
    method: Method,
    config: ControllerConfig,
    mut backend: B,
    start: Instant,
    mut on_tick: impl FnMut(f64, f64),
) -> Result<RunLog, ExperimentError>
where
    B: Simulated,
    B::Source: EvaluationCamera,
{
    let mut ctl =
        Controller::new(controller_head, config, method).map_err(ExperimentError::Controller)?;
    let correction = controller_head.sensor_correction();
    let mut q_corrected = vec![0.0; robot.nq()];
    let metric_name = backend.source().metric_name();
    let vision = backend.source().vision_parameters();
    let mut gyro: Vec<GyroSample> = Vec::with_capacity(16);
    let mut slip: Vec<SlipSample> = Vec::with_capacity(16);
    let mut frames: Vec<(f64, f64)> = Vec::with_capacity(16);
    let mut log = RunLog::new(robot, scenario, method, config, &metric_name, vision);
    log.set_controller_head(controller_head);
    let mut cmd = vec![0.0; robot.nq()];
    let mut last_target: Option<Vector3<f64>> = None;
    while !backend.is_finished() {
        let t = backend.time();
        let target = backend.gaze_target().coords;
        if last_target != Some(target) {
            ctl.set_target(target);
            last_target = Some(target);
        }
        let enc = backend.encoders();
        log.push_encoders(enc.q);
        if correction.is_identity() || enc.q.len() != q_corrected.len() {
            ctl.set_encoders(enc);
        } else {
            q_corrected.copy_from_slice(enc.q);
            correction.encoders(&mut q_corrected);
            ctl.set_encoders(EncoderSample {
                t: enc.t,
                q: &q_corrected,
                qd: enc.qd,
            });
        }
        backend.drain_gyro(&mut gyro);
        for g in gyro.drain(..) {
            log.gyro_samples.push(g);
            ctl.push_gyro(if correction.is_identity() {
                g
            } else {
                correction.gyro(g)
            });
        }
        backend.drain_slip(&mut slip);
        for s in slip.drain(..) {
            log.slip_samples.push(s);
            ctl.push_slip(if correction.is_identity() {
                s
            } else {
                correction.slip(s)
            });
        }
        cmd.copy_from_slice(ctl.step(t));
        log.push_tick(backend.true_q(), &cmd, ctl.diagnostics());
        backend
            .command(&cmd)
            .map_err(|error| ExperimentError::Backend { t, error })?;
        backend.source_mut().drain_frame_metrics(&mut frames);
        for (tf, phi) in frames.drain(..) {
            log.push_frame(tf, phi);
        }
        on_tick(t, scenario.duration_s);
    }
    log.fault_events.extend(ctl.fault_log().iter().copied());
    log.timing = RunTiming {
        wall_s: start.elapsed().as_secs_f64(),
        stages: backend.source().stage_times(),
    };
    log.finish();
    Ok(log)
}
