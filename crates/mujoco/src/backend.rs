//! [`MujocoBackend`]: the experiment's world stepped by MuJoCo at 1 kHz — rigid-body
//! dynamics of the robot with the documented masses, position loops driving the perturbed
//! joints along the scenario, velocity loops with force limits on the head — and the same
//! sensor models as the built-in [`SimBackend`](gazestab_sim::SimBackend): encoders from
//! `qpos`/`qvel`, the gyro from MuJoCo's `gyro` sensor at the IMU site, the camera's capture
//! requests served with views whose pose is MuJoCo's (the eye site), so only the world
//! differs between the backends.
//!
//! Each world step: the actuators' controls are set (the perturbation's position at the
//! step's end, or the joint's velocity command clamped to its velocity limit), then
//! `mj_step2` integrates and `mj_step1` computes the new state's kinematics and sensors (so
//! `sensordata` belongs to the state after the step, not before it as with `mj_step`).

use crate::mjcf::{board_pose, world_mjcf, WorldMjcf};
use gazestab_core::control::{EncoderSample, GyroSample, SlipSample};
use gazestab_core::robot::Robot;
use gazestab_sim::backend::{Backend, BackendError, SensorSet, Simulated};
use gazestab_sim::sensors::{CameraClock, Encoders, Gyro, SlipPipeline, SlipSource};
use gazestab_sim::{
    CameraView, GazeShift, GazeTarget, Scenario, ScenarioError, Signal, WorldError, WORLD_DT,
    WORLD_RATE_HZ,
};
use mujoco_rs::prelude::*;
use nalgebra::{Isometry3, Matrix3, Point3, Rotation3, UnitQuaternion, Vector3};
use std::fmt;
use std::sync::Arc;

/// A world MuJoCo could not build.
#[derive(Debug, Clone, PartialEq)]
pub enum MujocoError {
    /// The scenario does not fit the robot (names the key).
    Scenario(ScenarioError),
    /// MuJoCo refused the generated model, or a name is missing from it.
    Model(String),
}

impl fmt::Display for MujocoError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            MujocoError::Scenario(e) => e.fmt(f),
            MujocoError::Model(m) => write!(f, "MuJoCo model: {m}"),
        }
    }
}

impl std::error::Error for MujocoError {}

impl From<ScenarioError> for MujocoError {
    fn from(e: ScenarioError) -> Self {
        MujocoError::Scenario(e)
    }
}

/// The MuJoCo model of a world and the indices the backend reads and writes.
pub struct Loaded {
    /// The compiled model.
    pub model: Arc<MjModel>,
    /// What [`world_mjcf`] wrote.
    pub world: WorldMjcf,
    /// `qpos` address of each joint (`q` order).
    pub qpos: Vec<usize>,
    /// `qvel` address of each joint.
    pub dof: Vec<usize>,
    /// Actuator of each joint.
    pub actuator: Vec<usize>,
    /// `sensordata` address of the gyro.
    pub gyro: usize,
    /// The eye site (optical frame).
    pub eye_site: usize,
    /// The IMU site.
    pub imu_site: usize,
    /// Mocap index of the chessboard.
    pub board: usize,
    /// Mocap index of the render eye.
    pub render_eye: usize,
    /// Camera id of the render camera.
    pub render_camera: usize,
}

/// Compiles the MJCF world of `scenario` for `robot` and looks its names up.
pub fn load(robot: &Robot, scenario: &Scenario) -> Result<Loaded, MujocoError> {
    let world = world_mjcf(robot, scenario)?;
    let model = MjModel::from_xml_string(&world.xml)
        .map_err(|e| MujocoError::Model(format!("the generated MJCF does not compile: {e}")))?;
    let id = |kind: MjtObjBase, name: &str, what: &str| -> Result<usize, MujocoError> {
        model
            .name_to_id(kind, name)
            .ok_or_else(|| MujocoError::Model(format!("no {what} '{name}'")))
    };
    let mut qpos = Vec::new();
    let mut dof = Vec::new();
    let mut actuator = Vec::new();
    for (j, a) in world.names.joints.iter().zip(&world.names.actuators) {
        let jid = id(MjtObjBase::mjOBJ_JOINT, j, "joint")?;
        qpos.push(model.jnt_qposadr()[jid] as usize);
        dof.push(model.jnt_dofadr()[jid] as usize);
        actuator.push(id(MjtObjBase::mjOBJ_ACTUATOR, a, "actuator")?);
    }
    let gyro_id = id(MjtObjBase::mjOBJ_SENSOR, &world.names.gyro, "sensor")?;
    let gyro = model.sensor_adr()[gyro_id] as usize;
    let eye_site = id(MjtObjBase::mjOBJ_SITE, &world.names.eye_site, "site")?;
    let imu_site = id(MjtObjBase::mjOBJ_SITE, &world.names.imu_site, "site")?;
    let mocap = |name: &str| -> Result<usize, MujocoError> {
        let b = id(MjtObjBase::mjOBJ_BODY, name, "body")?;
        usize::try_from(model.body_mocapid()[b])
            .map_err(|_| MujocoError::Model(format!("body '{name}' is not a mocap body")))
    };
    let board = mocap(&world.names.board)?;
    let render_eye = mocap(&world.names.render_eye)?;
    let render_camera = id(
        MjtObjBase::mjOBJ_CAMERA,
        &world.names.render_camera,
        "camera",
    )?;
    Ok(Loaded {
        model: Arc::new(model),
        world,
        qpos,
        dof,
        actuator,
        gyro,
        eye_site,
        imu_site,
        board,
        render_eye,
        render_camera,
    })
}

/// The pose of site `site` in `data` (world frame).
pub fn site_pose(data: &MjData<Arc<MjModel>>, site: usize) -> Isometry3<f64> {
    let p = data.site_xpos()[site];
    let m = data.site_xmat()[site];
    let r = Matrix3::new(m[0], m[1], m[2], m[3], m[4], m[5], m[6], m[7], m[8]);
    Isometry3::from_parts(
        Vector3::new(p[0], p[1], p[2]).into(),
        UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(r)),
    )
}

/// Sets mocap body `mocap` of `data` to `pose`.
pub fn set_mocap(data: &mut MjData<Arc<MjModel>>, mocap: usize, pose: &Isometry3<f64>) {
    let t = pose.translation.vector;
    data.mocap_pos_mut()[mocap] = [t.x, t.y, t.z];
    let q = pose.rotation;
    data.mocap_quat_mut()[mocap] = [q.w, q.i, q.j, q.k];
}

/// See the module documentation.
pub struct MujocoBackend<S: SlipSource> {
    loaded: Loaded,
    data: MjData<Arc<MjModel>>,
    view: MjData<Arc<MjModel>>,
    driven: Vec<Option<Signal>>,
    velocity_limit: Vec<f64>,
    joint_names: Vec<String>,
    target_signals: [Option<Signal>; 2],
    gaze_shifts: Vec<GazeShift>,
    q: Vec<f64>,
    qd: Vec<f64>,
    q_prev: Vec<f64>,
    target: [f64; 2],
    step: u64,
    end_step: u64,
    encoders: Encoders,
    gyro: Gyro,
    clock: CameraClock,
    pipeline: SlipPipeline,
    source: S,
    steps_per_tick: u64,
    control_period_s: f64,
}

impl<S: SlipSource> MujocoBackend<S> {
    /// Builds the MuJoCo world of `scenario` for `robot` (initial state: the built-in world's,
    /// eyes aimed), its sensors (the scenario's `[sensors]`, as the built-in backend's) and the
    /// camera pipeline feeding `source`.
    pub fn new(
        robot: &Robot,
        scenario: &Scenario,
        source: S,
    ) -> Result<MujocoBackend<S>, MujocoError> {
        let loaded = load(robot, scenario)?;
        let nq = robot.nq();
        let mut driven: Vec<Option<Signal>> = vec![None; nq];
        for p in scenario.resolve_joints(robot)? {
            driven[p.qi] = Some(p.signal);
        }
        let SensorSet {
            steps_per_tick,
            encoders,
            gyro,
            clock,
            pipeline,
        } = SensorSet::new(robot, scenario)?;
        let mut source = source;
        SensorSet::configure_frames(&mut source, scenario, loaded.world.chessboard_square_m);
        let mut data = MjData::new(loaded.model.clone());
        let view = MjData::new(loaded.model.clone());
        let q = loaded.world.q0.clone();
        let qd = loaded.world.qd0.clone();
        for qi in 0..nq {
            data.qpos_mut()[loaded.qpos[qi]] = q[qi];
            data.qvel_mut()[loaded.dof[qi]] = qd[qi];
        }
        let board = board_pose(&loaded.world.board_plane, loaded.world.tv.centre);
        set_mocap(&mut data, loaded.board, &board);
        data.step1();
        let mut b = MujocoBackend {
            velocity_limit: robot.joints.iter().map(|j| j.velocity_limit).collect(),
            joint_names: (0..nq).map(|qi| robot.joint_name(qi).to_string()).collect(),
            target_signals: [
                scenario.target.horizontal.clone(),
                scenario.target.vertical.clone(),
            ],
            gaze_shifts: scenario.gaze_shifts.clone(),
            q_prev: q.clone(),
            q,
            qd,
            target: [0.0; 2],
            step: 0,
            end_step: (scenario.duration_s * WORLD_RATE_HZ).round() as u64,
            encoders,
            gyro,
            clock,
            pipeline,
            source,
            steps_per_tick,
            control_period_s: steps_per_tick as f64 / WORLD_RATE_HZ,
            loaded,
            data,
            view,
            driven,
        };
        b.update_target(0.0);
        b.sense_step();
        b.encoders.sample(0.0, &b.q, &b.qd);
        Ok(b)
    }

    /// The compiled model and its indices.
    pub fn loaded(&self) -> &Loaded {
        &self.loaded
    }

    /// MuJoCo's data of the current state.
    pub fn data(&self) -> &MjData<Arc<MjModel>> {
        &self.data
    }

    /// True joint velocities (`q` order).
    pub fn true_qd(&self) -> &[f64] {
        &self.qd
    }

    /// The gyro model.
    pub fn gyro(&self) -> &Gyro {
        &self.gyro
    }

    /// Slip estimates dropped for a non-finite rate.
    pub fn dropped_slip(&self) -> u64 {
        self.pipeline.dropped()
    }

    fn time_of(step: u64) -> f64 {
        step as f64 / WORLD_RATE_HZ
    }

    fn update_target(&mut self, t: f64) {
        for axis in 0..2 {
            if let Some(s) = &self.target_signals[axis] {
                self.target[axis] = s.value(t);
            }
        }
    }

    fn target_at(&self, t: f64) -> [f64; 2] {
        let mut d = self.target;
        for (axis, v) in d.iter_mut().enumerate() {
            if let Some(s) = &self.target_signals[axis] {
                *v = s.value(t);
            }
        }
        d
    }

    /// The camera's view at `t` within the last step: joint positions interpolated linearly
    /// between the step's two MuJoCo states, the target at `t`, MuJoCo's kinematics of the eye
    /// site.
    fn view_at(&mut self, t: f64) -> CameraView {
        let to = Self::time_of(self.step);
        let from = if self.step == 0 { to } else { to - WORLD_DT };
        let alpha = if to > from {
            ((t - from) / (to - from)).clamp(0.0, 1.0)
        } else {
            1.0
        };
        let l = &self.loaded;
        for qi in 0..self.q.len() {
            self.view.qpos_mut()[l.qpos[qi]] =
                self.q_prev[qi] + alpha * (self.q[qi] - self.q_prev[qi]);
        }
        self.view.kinematics();
        let displacement = self.target_at(t);
        let tv = l.world.tv;
        let offset = tv.offset_for_angles(displacement);
        CameraView {
            t,
            world_from_camera: site_pose(&self.view, l.eye_site),
            target_displacement: displacement,
            target_offset_m: offset,
            target_centre: tv.point(offset),
            tv,
            scene_from_world: l.world.scene_from_world,
        }
    }

    fn sense_step(&mut self) {
        let g = self.loaded.gyro;
        let s = self.data.sensordata();
        let omega = Vector3::new(s[g], s[g + 1], s[g + 2]);
        self.gyro.update(self.step, &omega);
        let now = Self::time_of(self.step);
        loop {
            let request = self.clock.peek();
            if request.t > now + 1e-9 {
                break;
            }
            let view = self.view_at(request.t);
            self.source.capture(&request, &view);
            if let Some(frame) = self.clock.advance() {
                let estimate = self.source.frame_complete(&frame);
                self.pipeline.frame_done(&frame, estimate);
            }
        }
    }

    /// One MuJoCo step (1 ms) under `commands` (validated by the caller).
    fn world_step(&mut self, commands: &[f64]) {
        let t_next = Self::time_of(self.step + 1);
        for (qi, &c) in commands.iter().enumerate() {
            let a = self.loaded.actuator[qi];
            self.data.ctrl_mut()[a] = match &self.driven[qi] {
                Some(s) => s.value(t_next),
                None => {
                    let v = self.velocity_limit[qi];
                    c.clamp(-v, v)
                }
            };
        }
        let board = {
            let tv = &self.loaded.world.tv;
            tv.point(tv.offset_for_angles(self.target_at(t_next)))
        };
        let pose = board_pose(&self.loaded.world.board_plane, board);
        set_mocap(&mut self.data, self.loaded.board, &pose);
        self.q_prev.copy_from_slice(&self.q);
        self.data.step2();
        self.data.step1();
        self.step += 1;
        for qi in 0..self.q.len() {
            self.q[qi] = self.data.qpos()[self.loaded.qpos[qi]];
            self.qd[qi] = self.data.qvel()[self.loaded.dof[qi]];
        }
        self.update_target(t_next);
        self.sense_step();
    }
}

impl<S: SlipSource> Backend for MujocoBackend<S> {
    fn nq(&self) -> usize {
        self.q.len()
    }

    fn time(&self) -> f64 {
        Self::time_of(self.step)
    }

    fn control_period_s(&self) -> f64 {
        self.control_period_s
    }

    fn encoders(&self) -> EncoderSample<'_> {
        self.encoders.reading()
    }

    fn drain_gyro(&mut self, out: &mut Vec<GyroSample>) {
        self.gyro.drain_due(self.step, out);
    }

    fn drain_slip(&mut self, out: &mut Vec<SlipSample>) {
        self.pipeline.drain_due(Self::time_of(self.step), out);
    }

    fn command(&mut self, velocities: &[f64]) -> Result<(), BackendError> {
        if self.step >= self.end_step {
            return Err(BackendError::Finished);
        }
        if velocities.len() != self.q.len() {
            return Err(WorldError::WrongLength {
                expected: self.q.len(),
                got: velocities.len(),
            }
            .into());
        }
        for (qi, &c) in velocities.iter().enumerate() {
            if self.driven[qi].is_none() && !c.is_finite() {
                return Err(WorldError::NonFiniteCommand {
                    joint: self.joint_names[qi].clone(),
                    value: c,
                }
                .into());
            }
        }
        for _ in 0..self.steps_per_tick {
            self.world_step(velocities);
        }
        let state_ok = self.q.iter().chain(&self.qd).all(|v| v.is_finite());
        if !state_ok {
            return Err(BackendError::Other(format!(
                "MuJoCo's state became non-finite at t = {} s",
                self.time()
            )));
        }
        self.encoders.sample(self.time(), &self.q, &self.qd);
        Ok(())
    }

    fn is_finished(&self) -> bool {
        self.step >= self.end_step
    }
}

impl<S: SlipSource> Simulated for MujocoBackend<S> {
    type Source = S;

    fn true_q(&self) -> &[f64] {
        &self.q
    }

    fn gaze_target(&self) -> Point3<f64> {
        let t = self.time() + 1e-9;
        match self.gaze_shifts.iter().rev().find(|g| g.t_s <= t) {
            None => self.loaded.world.fixation,
            Some(g) => match g.target {
                GazeTarget::Point(p) => Point3::from(p),
                GazeTarget::TvOffset(o) => self.loaded.world.tv.point(o),
            },
        }
    }

    fn source(&self) -> &S {
        &self.source
    }

    fn source_mut(&mut self) -> &mut S {
        &mut self.source
    }
}

/// What the report says of this backend (`parameters.backend` of each run).
pub fn description() -> serde_json::Value {
    serde_json::json!({
        "name": "mujoco",
        "engine": format!("MuJoCo {} (mujoco-rs 7.0.0)", mujoco_version()),
        "timestep_s": crate::mjcf::TIMESTEP_S,
        "integrator": "implicitfast",
        "perturbation_drive": format!(
            "position loops, {} Hz bandwidth, damping ratio {}",
            crate::mjcf::POSITION_BANDWIDTH_HZ,
            crate::mjcf::POSITION_DAMPING_RATIO
        ),
        "head_drive": "velocity loops, kv = M_ii / servo_tau_s, torque-limited",
    })
}

/// The version of the loaded libmujoco, e.g. "3.17.0".
pub fn mujoco_version() -> String {
    // SAFETY: mj_versionString returns a static NUL-terminated string.
    unsafe { std::ffi::CStr::from_ptr(mujoco_rs::mujoco_c::mj_versionString()) }
        .to_string_lossy()
        .into_owned()
}

/// [`gazestab_sim::experiment::run`] on MuJoCo: `method` in `scenario` on `robot`, seen through
/// `camera`, under the scenario's faults; the log's `parameters.backend` says so.
pub fn run<C: gazestab_sim::experiment::EvaluationCamera>(
    robot: &Robot,
    scenario: &Scenario,
    method: gazestab_core::control::Method,
    config: gazestab_core::control::ControllerConfig,
    camera: C,
    on_tick: impl FnMut(f64, f64),
) -> Result<gazestab_sim::experiment::RunLog, String> {
    let b = MujocoBackend::new(robot, scenario, camera).map_err(|e| e.to_string())?;
    let b = gazestab_sim::faults::Faulty::new(b, &scenario.faults, robot.eye_pan);
    let mut log =
        gazestab_sim::experiment::run_backend(robot, scenario, method, config, b, on_tick)
            .map_err(|e| e.to_string())?;
    log.parameters["backend"] = description();
    Ok(log)
}
