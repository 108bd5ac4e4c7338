//! The boundary between the controller and a robot: sensor samples out, velocity commands
//! in, one control tick at a time. The simulator implements it ([`SimBackend`]); a ROS 2
//! robot will too, without touching the controller. A simulated backend also lets the
//! evaluation read its true state and its camera ([`Simulated`]); fault injection wraps any
//! backend ([`crate::faults::Faulty`]).
//!
//! The control loop, for any backend:
//!
//! ```
//! use gazestab_core::control::Controller;
//! use gazestab_sim::backend::{Backend, BackendError};
//!
//! fn control_loop(backend: &mut impl Backend, ctl: &mut Controller) -> Result<(), BackendError> {
//!     let mut gyro = Vec::with_capacity(16);
//!     let mut slip = Vec::with_capacity(16);
//!     while !backend.is_finished() {
//!         ctl.set_encoders(backend.encoders()); // sampled at this tick, t = backend.time()
//!         backend.drain_gyro(&mut gyro); // arrived since the last tick
//!         gyro.drain(..).for_each(|g| ctl.push_gyro(g));
//!         backend.drain_slip(&mut slip); // arrived since the last tick
//!         slip.drain(..).for_each(|s| ctl.push_slip(s));
//!         let qd = ctl.step(backend.time()); // one velocity per joint, q order
//!         backend.command(qd)?; // applied over the next control period
//!     }
//!     Ok(())
//! }
//! ```

use super::scenario::{Scenario, ScenarioError};
use super::sensors::gyro::whole_steps;
use super::sensors::{CameraClock, Encoders, Gyro, SlipPipeline, SlipSource};
use super::world::{World, WorldError, WORLD_RATE_HZ};
use crate::miscalibration::Miscalibration;
use gazestab_core::control::{EncoderSample, GyroSample, SlipSample};
use gazestab_core::robot::Robot;
use nalgebra::Point3;
use std::fmt;

/// A command the backend could not carry out.
#[derive(Debug, Clone, PartialEq)]
pub enum BackendError {
    /// The simulated world refused the command.
    World(WorldError),
    /// The run is over; no more commands are accepted.
    Finished,
    /// Anything else a backend reports (e.g. a lost connection).
    Other(String),
}

impl fmt::Display for BackendError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            BackendError::World(e) => e.fmt(f),
            BackendError::Finished => f.write_str("the run is finished"),
            BackendError::Other(m) => f.write_str(m),
        }
    }
}

impl std::error::Error for BackendError {}

impl From<WorldError> for BackendError {
    fn from(e: WorldError) -> Self {
        BackendError::World(e)
    }
}

/// A robot as the controller sees it, at the control rate.
pub trait Backend {
    /// Joints (length of encoder and command vectors), in the robot model's `q` order.
    fn nq(&self) -> usize;
    /// Time of the current control tick (s, robot clock).
    fn time(&self) -> f64;
    /// Control period (s).
    fn control_period_s(&self) -> f64;
    /// Encoders sampled at the current tick.
    fn encoders(&self) -> EncoderSample<'_>;
    /// Appends the gyro samples delivered since the last call, oldest first.
    fn drain_gyro(&mut self, out: &mut Vec<GyroSample>);
    /// Appends the retinal-slip samples delivered since the last call, oldest first.
    fn drain_slip(&mut self, out: &mut Vec<SlipSample>);
    /// Sends one velocity reference per joint (rad/s or m/s; zero for held joints; ignored
    /// for joints the robot does not let the head drive) and returns at the next tick.
    fn command(&mut self, velocities: &[f64]) -> Result<(), BackendError>;
    /// True when the run is over.
    fn is_finished(&self) -> bool;
}

/// A simulated robot: a [`Backend`] whose true state and camera the evaluation reads (the
/// controller never does).
pub trait Simulated: Backend {
    /// What the camera's capture requests are served to (renderer + optical flow, or an
    /// exact model).
    type Source: SlipSource;
    /// True joint positions at the current tick (model order).
    fn true_q(&self) -> &[f64];
    /// The scenario's gaze target at the current tick (world frame, m).
    fn gaze_target(&self) -> Point3<f64>;
    /// The slip source.
    fn source(&self) -> &Self::Source;
    /// The slip source, mutably.
    fn source_mut(&mut self) -> &mut Self::Source;
}

/// The sensors a simulated backend measures its world with, built from a scenario's
/// `[sensors]` and the robot's rates: the same for every simulated world (built-in, MuJoCo),
/// so that only the world differs between backends.
pub struct SensorSet {
    /// World steps (1 kHz) per control tick.
    pub steps_per_tick: u64,
    /// The encoders, sampled at every control tick.
    pub encoders: Encoders,
    /// The gyro.
    pub gyro: Gyro,
    /// The camera's capture instants.
    pub clock: CameraClock,
    /// The camera's processing latency and delivery.
    pub pipeline: SlipPipeline,
}

impl SensorSet {
    /// Tells `source` what `scenario` asks of the frames it draws: the camera's read noise
    /// (`[sensors.camera] noise_std`, seeded by the scenario) and the TV picture's chessboard
    /// squares (`chessboard_square_m`, the layout's). Every backend calls it once, before the
    /// first capture.
    pub fn configure_frames<S: SlipSource>(
        source: &mut S,
        scenario: &Scenario,
        chessboard_square_m: f64,
    ) {
        source.set_image_noise(scenario.sensors.camera.noise_std, scenario.seed);
        source.set_chessboard_square(chessboard_square_m);
    }

    /// The sensors of `scenario` on `robot`. Errors name the scenario key at fault.
    pub fn new(robot: &Robot, scenario: &Scenario) -> Result<SensorSet, ScenarioError> {
        let steps_per_tick =
            whole_steps(WORLD_RATE_HZ, scenario.control_rate_hz).ok_or_else(|| {
                scenario.error(
                    "control_rate_hz",
                    format!(
                        "{} Hz is not a whole number of {WORLD_RATE_HZ} Hz world steps",
                        scenario.control_rate_hz
                    ),
                )
            })?;
        let sensors = &scenario.sensors;
        let (gyro_rate, gyro_key) = match sensors.gyro.rate_hz {
            Some(r) => (r, "sensors.gyro.rate_hz".to_string()),
            None => (
                robot.imu_rate_hz,
                format!(
                    "sensors.gyro.rate_hz (from robot '{}' imu.rate_hz)",
                    robot.name
                ),
            ),
        };
        let gyro = Gyro::new(sensors.gyro, gyro_rate, WORLD_RATE_HZ, scenario.seed).map_err(
            |(k, p)| {
                let key = if k == "rate_hz" {
                    gyro_key.clone()
                } else {
                    format!("sensors.gyro.{k}")
                };
                scenario.error(&key, p)
            },
        )?;
        let camera_rate = sensors.camera.rate_hz.unwrap_or(robot.camera_rate_hz);
        let clock = CameraClock::new(camera_rate, &sensors.camera)
            .map_err(|(k, p)| scenario.error(&format!("sensors.camera.{k}"), p))?;
        let pipeline = SlipPipeline::new(
            sensors.camera.processing_latency_s,
            sensors.camera.exposure_s,
            clock.period(),
        );
        Ok(SensorSet {
            steps_per_tick,
            encoders: Encoders::new(robot.nq(), sensors.encoder),
            gyro,
            clock,
            pipeline,
        })
    }
}

/// The simulator as a [`Backend`]: a [`World`] stepped at 1 kHz, encoders at the control
/// rate, the gyro at its rate, and the camera's capture requests served to a caller-supplied
/// [`SlipSource`] (renderer + optical flow) whose results reach the controller through a
/// [`SlipPipeline`].
///
/// Within [`Backend::command`], at every world step: the world advances 1 ms under the
/// command (zero-order hold); the gyro measures if it is a gyro instant; every capture
/// request whose instant has been reached is served (`SlipSource::capture` with
/// [`World::view_at`]), and a frame's last one triggers `SlipSource::frame_complete`. After
/// the control period the encoders are sampled. Gyro and slip samples are released by their
/// delivery times when drained.
pub struct SimBackend<S: SlipSource> {
    world: World,
    encoders: Encoders,
    gyro: Gyro,
    clock: CameraClock,
    pipeline: SlipPipeline,
    source: S,
    steps_per_tick: u64,
    control_period_s: f64,
    miscalibration: Option<Miscalibration>,
}

impl<S: SlipSource> SimBackend<S> {
    /// Builds the world of `scenario` for `robot`, its sensors, and the camera pipeline
    /// feeding `source`. Errors name the scenario key at fault.
    pub fn new(
        robot: &Robot,
        scenario: &Scenario,
        source: S,
    ) -> Result<SimBackend<S>, ScenarioError> {
        let world = World::new(robot, scenario)?;
        let SensorSet {
            steps_per_tick,
            encoders,
            gyro,
            clock,
            pipeline,
        } = SensorSet::new(robot, scenario)?;
        let miscalibration = if scenario.miscalibration.is_identity() {
            None
        } else {
            let mut offsets = vec![0.0; robot.nq()];
            for (name, o) in &scenario.miscalibration.encoder_offsets {
                let qi = encoder_offset_joint(robot, name).ok_or_else(|| {
                    scenario.error(
                        &format!("miscalibration.encoder_offset.{name}"),
                        format!(
                            "robot '{}' has no movable joint or role '{name}' (its joints: {})",
                            robot.name,
                            robot.model.q_names().collect::<Vec<_>>().join(", ")
                        ),
                    )
                })?;
                offsets[qi] = *o;
            }
            Some(Miscalibration::new(
                scenario.miscalibration.clone(),
                offsets,
            ))
        };
        let mut source = source;
        SensorSet::configure_frames(&mut source, scenario, world.layout().chessboard_square_m);
        let mut sim = SimBackend {
            encoders,
            world,
            gyro,
            clock,
            pipeline,
            source,
            steps_per_tick,
            control_period_s: steps_per_tick as f64 / WORLD_RATE_HZ,
            miscalibration: None,
        };
        if let Some(m) = miscalibration {
            sim.set_miscalibration(m);
        }
        sim.sense_step();
        sim.encoders
            .sample(sim.world.time(), sim.world.q(), sim.world.qd());
        Ok(sim)
    }

    /// The world (true state, poses, TV, gaze target).
    pub fn world(&self) -> &World {
        &self.world
    }

    /// The slip source.
    pub fn source(&self) -> &S {
        &self.source
    }

    /// The slip source, mutably.
    pub fn source_mut(&mut self) -> &mut S {
        &mut self.source
    }

    /// The gyro model (bias, noise level).
    pub fn gyro(&self) -> &Gyro {
        &self.gyro
    }

    /// The camera clock.
    pub fn camera_clock(&self) -> &CameraClock {
        &self.clock
    }

    /// Slip estimates dropped for a non-finite rate.
    pub fn dropped_slip(&self) -> u64 {
        self.pipeline.dropped()
    }

    /// Applies sensor errors ([`crate::miscalibration`]) from now on.
    pub fn set_miscalibration(&mut self, m: Miscalibration) {
        self.encoders.set_offsets(&m.encoder_offsets);
        self.gyro.set_time_offset(m.errors.gyro_time_offset_s);
        self.pipeline.set_miscalibration(m.clone());
        self.miscalibration = Some(m);
    }

    /// The sensor errors applied, if any.
    pub fn miscalibration(&self) -> Option<&Miscalibration> {
        self.miscalibration.as_ref()
    }

    /// The controller converts the slip with focal length `f_controller` (px), the world's
    /// camera has its robot's: the slip is scaled by their ratio (times any focal-length
    /// error). Without a miscalibration and with equal focal lengths nothing changes.
    pub fn set_controller_focal_length(&mut self, f_controller: f64) {
        let f_world = self.world.robot().intrinsics.fx;
        if self.miscalibration.is_none() && f_world == f_controller {
            return;
        }
        let mut m = self.miscalibration.clone().unwrap_or_else(|| {
            Miscalibration::new(Default::default(), vec![0.0; self.world.q().len()])
        });
        m.set_focal_lengths(f_world, f_controller);
        self.set_miscalibration(m);
    }

    /// Gyro measurement and camera captures due at the current world step.
    fn sense_step(&mut self) {
        let step = self.world.step_count();
        let mut omega = self.world.imu_angular_velocity();
        if let Some(m) = &self.miscalibration {
            omega = m.gyro(&omega);
        }
        self.gyro.update(step, &omega);
        let now = self.world.time();
        loop {
            let request = self.clock.peek();
            if request.t > now + 1e-9 {
                break;
            }
            // Cannot fail: every instant up to `now` not yet served lies in the last step,
            // because this runs after every step.
            if let Ok(view) = self.world.view_at(request.t) {
                self.source.capture(&request, &view);
            }
            if let Some(frame) = self.clock.advance() {
                let estimate = self.source.frame_complete(&frame);
                self.pipeline.frame_done(&frame, estimate);
            }
        }
    }
}

impl<S: SlipSource> Backend for SimBackend<S> {
    fn nq(&self) -> usize {
        self.world.q().len()
    }

    fn time(&self) -> f64 {
        self.world.time()
    }

    fn control_period_s(&self) -> f64 {
        self.control_period_s
    }

    fn encoders(&self) -> EncoderSample<'_> {
        self.encoders.reading()
    }

    fn drain_gyro(&mut self, out: &mut Vec<GyroSample>) {
        self.gyro.drain_due(self.world.step_count(), out);
    }

    fn drain_slip(&mut self, out: &mut Vec<SlipSample>) {
        self.pipeline.drain_due(self.world.time(), out);
    }

    fn command(&mut self, velocities: &[f64]) -> Result<(), BackendError> {
        if self.world.is_finished() {
            return Err(BackendError::Finished);
        }
        for _ in 0..self.steps_per_tick {
            self.world.step(velocities)?;
            self.sense_step();
        }
        self.encoders
            .sample(self.world.time(), self.world.q(), self.world.qd());
        Ok(())
    }

    fn is_finished(&self) -> bool {
        self.world.is_finished()
    }
}

impl<S: SlipSource> Simulated for SimBackend<S> {
    type Source = S;

    fn true_q(&self) -> &[f64] {
        self.world.q()
    }

    fn gaze_target(&self) -> Point3<f64> {
        self.world.gaze_target()
    }

    fn source(&self) -> &S {
        &self.source
    }

    fn source_mut(&mut self) -> &mut S {
        &mut self.source
    }
}

/// The joint an `encoder_offset` key names: a joint name, or a role of the head
/// configuration (`neck`, `eye_tilt`, `eye_pan`, …: its first joint in `q` order).
pub fn encoder_offset_joint(robot: &Robot, name: &str) -> Option<usize> {
    robot
        .model
        .q_index(name)
        .or_else(|| (0..robot.nq()).find(|&qi| robot.joints[qi].role.as_str() == name))
}
