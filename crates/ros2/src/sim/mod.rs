//! The simulator as a ROS 2 robot: the scenario's simulated robot ([`SimRobot`]: the
//! simulator's backend under the scenario's `[[fault]]`s) stepped in real time,
//! publishing what a real head publishes and obeying the velocity command topic, so that
//! the controller ([`super::node`]) runs in another process.
//!
//! * `/joint_states` at the control rate: every joint of the model (encoder positions and
//!   velocities), stamped with the encoder sampling time;
//! * `/imu/data` at the gyro rate: each gyro sample once it is delivered (after the gyro's
//!   delay), stamped with its measurement time;
//! * `/camera/image_raw` at the camera rate (30 Hz): mono8 images drawn by
//!   `gazestab::render` (the kitchen with the TV chessboard, [`Images::Rendered`], default)
//!   or by [`crate::TextureCamera`] (a procedural texture on the TV plane, [`Images::Texture`]) at
//!   the capture instant nearest mid-exposure, published at the first tick after the
//!   exposure ends, stamped mid-exposure;
//! * `/gazestab/target` (latched): the scenario's gaze target, at start and on every change;
//! * `/head_velocity_controller/commands` in: joint velocities in the configured order.
//!
//! Simulated time (`publish_clock`): the sim publishes `rosgraph_msgs/Clock` on `/clock`
//! (best effort, keep last 1, as Gazebo does) once per control tick, after that tick's
//! samples, and stamps every message with the simulated time (0 at the sim's first tick;
//! it runs while the sim waits for the controller, the world held at its initial state).
//! Simulated time then maps to the wall clock at `rate_factor` simulated seconds per wall
//! second (1: real time, 3: three times faster); the command timeout is in simulated
//! seconds, the command grace in wall seconds. A node with `use_sim_time` follows it.
//!
//! Timing: the sim waits (publishing the initial joint state) until the controller answers
//! with a first command, then maps simulated time `s` to the wall clock `start + s`. At wall
//! time `start + (k+1)·T` it steps the world over `[k·T, (k+1)·T]` under the newest command
//! received by then — the zero-order hold of the in-process loop, so a controller that
//! answers within one period sees the in-process timing — and publishes the new samples. A
//! command older than `command_timeout_s` is replaced by zero (the robot's safety stop).
//!
//! At the end it reports the stabilization index measured from the true camera poses by
//! [`gazestab_sim::experiment::GeometricCamera`] (mean φ_rmse over frame pairs, eq. 9), the metric `gazestab run`
//! prints, so a two-process run compares with an in-process one.
//!
//! Faults act on what is published: the IMU and joint-state samples as the in-process
//! controller would receive them; `camera_dropped` publishes no image, `camera_late`
//! publishes images 250 ms late (stamped with their exposure), `slip_low_confidence`
//! publishes blank images.

mod drawer;
mod robot;

pub use robot::{RosCamera, SimRobot};

use super::config::{Qos, Topics};
use super::dds;
use super::error::SimError;
use super::msg::{Clock, Float64MultiArray, Header, Image, Imu, JointState, Point, Time, Vector3};
use super::node::unix_now;
use gazestab_core::robot::Robot;
use gazestab_sim::backend::Simulated;
use gazestab_sim::Scenario;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// What draws the camera images.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Images {
    /// `gazestab::render`: the kitchen scene with the TV chessboard, ray cast.
    Rendered,
    /// [`crate::TextureCamera`]: a procedural texture on the TV plane (cheaper).
    Texture,
}

/// Options of [`run`].
#[derive(Debug, Clone)]
pub struct SimOptions {
    /// DDS domain.
    pub domain_id: u16,
    /// Topic names (the node's `[topics]`).
    pub topics: Topics,
    /// QoS (the node's `[qos]`).
    pub qos: Qos,
    /// Joint order of the command array; default the robot's controlled joints.
    pub command_joints: Option<Vec<String>>,
    /// Longest wait for the controller's first command (s).
    pub wait_s: f64,
    /// A command older than this is replaced by zero (s).
    pub command_timeout_s: f64,
    /// When no new command has arrived by a tick, wait at most this long for one (s): the
    /// tolerance of a servo loop to a controller answering slightly late.
    pub command_grace_s: f64,
    /// What draws the camera images.
    pub images: Images,
    /// Publish `/clock` (`topics.clock`) and stamp every message with the simulated time
    /// instead of the system clock.
    pub publish_clock: bool,
    /// Simulated seconds per wall second, with `publish_clock` (1 = real time; the CLI
    /// allows 0.1 to 20). Without `publish_clock` it must be 1.
    pub rate_factor: f64,
}

impl Default for SimOptions {
    fn default() -> Self {
        SimOptions {
            domain_id: 0,
            topics: Topics::default(),
            qos: Qos::default(),
            command_joints: None,
            wait_s: 30.0,
            command_timeout_s: 0.1,
            command_grace_s: 0.002,
            images: Images::Rendered,
            publish_clock: false,
            rate_factor: 1.0,
        }
    }
}

/// What a real-time run measured.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct SimReport {
    /// Scenario name.
    pub scenario: String,
    /// Simulated duration (s).
    pub duration_s: f64,
    /// Mean φ_rmse over frame pairs (deg/s), from the true camera poses.
    pub stabilization_index_deg_s: f64,
    /// Frame pairs averaged.
    pub frames: usize,
    /// Control ticks simulated.
    pub ticks: u64,
    /// Commands received.
    pub commands_received: u64,
    /// Commands rejected (wrong length or non-finite).
    pub commands_rejected: u64,
    /// Ticks that had to reuse the previous command (no new one within the grace).
    pub reused_command_ticks: u64,
    /// Ticks run under the zero command because the last command was too old (or none yet).
    pub stale_command_ticks: u64,
    /// Ticks that started more than one control period late (real time lost).
    pub late_ticks: u64,
    /// Largest lateness of a tick (ms).
    pub max_lateness_ms: f64,
    /// Images published.
    pub images: u64,
    /// IMU samples published.
    pub imu_samples: u64,
    /// What the metric is.
    pub metric: String,
    /// `(t, φ_rmse)` of every frame pair (s, deg/s).
    pub frame_phi: Vec<(f64, f64)>,
    /// What drew the camera images.
    pub images_from: String,
    /// Whether `/clock` was published and the stamps were simulated time.
    pub publish_clock: bool,
    /// Simulated seconds per wall second.
    pub rate_factor: f64,
    /// Wall-clock seconds of the run (from its first tick to its end).
    pub wall_s: f64,
    /// Simulated time (s, the stamps' clock) of the run's first and last ticks; with
    /// `publish_clock`, the `/clock` values.
    pub sim_time_span_s: (f64, f64),
}

fn header(unix_s: f64, frame_id: &str) -> Header {
    Header {
        stamp: Time::from_secs(unix_s).unwrap_or_default(),
        frame_id: frame_id.to_string(),
    }
}

/// Runs `scenario` on `robot` in real time as a ROS 2 robot until its end (or `stop`).
pub fn run(
    robot: &Robot,
    scenario: &Scenario,
    options: &SimOptions,
    stop: &AtomicBool,
) -> Result<SimReport, SimError> {
    let backend = SimRobot::new(robot, scenario, options.images)?;
    run_with(robot, scenario, options, stop, backend)
}

/// As [`run`] on a simulated robot built by the caller ([`SimRobot::with_backend`], e.g. on
/// MuJoCo) for the same `robot` and `scenario`.
pub fn run_with<B: Simulated<Source = RosCamera>>(
    robot: &Robot,
    scenario: &Scenario,
    options: &SimOptions,
    stop: &AtomicBool,
    mut backend: SimRobot<B>,
) -> Result<SimReport, SimError> {
    let metric = backend.metric();
    let images_from = backend.images_from().to_string();
    let nq = robot.nq();
    let command_joints: Vec<usize> = match &options.command_joints {
        None => robot.controlled.clone(),
        Some(names) => names
            .iter()
            .map(|n| {
                (0..nq)
                    .find(|&i| robot.joint_name(i) == n)
                    .ok_or_else(|| SimError::UnknownJoint {
                        joint: n.clone(),
                        robot: robot.name.clone(),
                    })
            })
            .collect::<Result<_, _>>()?,
    };
    let names: Vec<String> = (0..nq).map(|i| robot.joint_name(i).to_string()).collect();

    let mut node = dds::node(options.domain_id, "gazestab_sim")?;
    let (t, q) = (&options.topics, &options.qos);
    let sensor_qos = dds::qos(q.sensors, q.depth, false);
    let pub_js =
        dds::publisher::<JointState>(&mut node, &t.joint_states, JointState::TYPE, &sensor_qos)?;
    let pub_imu = dds::publisher::<Imu>(&mut node, &t.imu, Imu::TYPE, &sensor_qos)?;
    let pub_img = dds::publisher::<Image>(
        &mut node,
        &t.image,
        Image::TYPE,
        &dds::qos(q.sensors, 2, false),
    )?;
    let pub_target = dds::publisher::<Point>(
        &mut node,
        &t.target,
        Point::TYPE,
        &dds::qos(q.commands, 1, true),
    )?;
    let speed = if options.publish_clock {
        options.rate_factor
    } else {
        1.0
    };
    if !(speed.is_finite() && speed > 0.0) {
        return Err(SimError::RateFactor(options.rate_factor));
    }
    let pub_clock = match options.publish_clock {
        true => Some(dds::publisher::<Clock>(
            &mut node,
            &t.clock,
            Clock::TYPE,
            &dds::qos(super::config::Reliability::BestEffort, 1, false),
        )?),
        false => None,
    };
    let publish_clock = |s: f64| {
        if let Some(p) = &pub_clock {
            let _ = p.publish(Clock {
                clock: Time::from_secs(s).unwrap_or_default(),
            });
        }
    };
    let sub_cmd = dds::subscription::<Float64MultiArray>(
        &mut node,
        &t.command,
        Float64MultiArray::TYPE,
        &dds::qos(q.commands, q.depth, false),
    )?;

    let mut report = SimReport {
        scenario: scenario.name.clone(),
        duration_s: scenario.duration_s,
        stabilization_index_deg_s: f64::NAN,
        frames: 0,
        ticks: 0,
        commands_received: 0,
        commands_rejected: 0,
        stale_command_ticks: 0,
        reused_command_ticks: 0,
        late_ticks: 0,
        max_lateness_ms: 0.0,
        images: 0,
        imu_samples: 0,
        metric,
        frame_phi: Vec::new(),
        images_from,
        publish_clock: options.publish_clock,
        rate_factor: speed,
        wall_s: 0.0,
        sim_time_span_s: (f64::NAN, f64::NAN),
    };
    let mut command = vec![0.0; nq];
    let mut last_command: Option<Instant> = None;
    // Newest valid command on the topic, if any arrived.
    let take_command = |command: &mut [f64], report: &mut SimReport| -> bool {
        let mut newest = None;
        while let Ok(Some((m, _))) = sub_cmd.take() {
            newest = Some(m);
        }
        let Some(m) = newest else { return false };
        report.commands_received += 1;
        if m.data.len() != command_joints.len() || !m.data.iter().all(|v| v.is_finite()) {
            report.commands_rejected += 1;
            return false;
        }
        command.fill(0.0);
        for (k, &i) in command_joints.iter().enumerate() {
            command[i] = m.data[k];
        }
        true
    };
    let publish_js = |backend: &SimRobot<B>, unix_s: f64| {
        let e = backend.encoders();
        let _ = pub_js.publish(JointState {
            header: header(unix_s, ""),
            name: names.clone(),
            position: e.q.to_vec(),
            velocity: e.qd.to_vec(),
            effort: Vec::new(),
        });
    };
    let publish_target = |p: nalgebra::Point3<f64>| {
        let _ = pub_target.publish(Point {
            x: p.x,
            y: p.y,
            z: p.z,
        });
    };

    // Wait for the controller.
    let mut target = backend.gaze_target();
    publish_target(target);
    let wait_end = Instant::now() + Duration::from_secs_f64(options.wait_s.max(0.0));
    let period = backend.control_period_s();
    // Wall seconds per control period.
    let wall_period = period / speed;
    // The waiting ticks lie on the grid of the real-time ticks that follow, so a controller
    // whose timer locks onto the joint states stays locked at the start; the run starts
    // `SETTLE_TICKS` ticks after the first command.
    const SETTLE_TICKS: u64 = 30;
    let grid0 = Instant::now();
    let mut n: u64 = 0;
    let mut answered: Option<u64> = None;
    let start = loop {
        if stop.load(Ordering::Relaxed) {
            return Err(SimError::Stopped);
        }
        if Instant::now() > wait_end {
            return Err(SimError::NoController {
                topic: t.command.clone(),
                wait_s: options.wait_s,
                domain_id: options.domain_id,
            });
        }
        let tick = grid0 + Duration::from_secs_f64(n as f64 * wall_period);
        if let Some(d) = tick.checked_duration_since(Instant::now()) {
            std::thread::sleep(d);
        }
        if options.publish_clock {
            publish_js(&backend, n as f64 * period);
            publish_clock(n as f64 * period);
        } else {
            publish_js(&backend, unix_now());
        }
        if answered.is_none() && take_command(&mut command, &mut report) {
            answered = Some(n);
        }
        if answered.is_some_and(|a| n >= a + SETTLE_TICKS) {
            break tick;
        }
        n += 1;
    };
    while take_command(&mut command, &mut report) {}
    command.fill(0.0);
    last_command = last_command.or(Some(Instant::now()));

    // Real time (or `speed` × real time): the stamps are `stamp0 + backend.time()`.
    let stamp0 = if options.publish_clock {
        n as f64 * period - backend.time()
    } else {
        unix_now() - start.elapsed().as_secs_f64() - backend.time()
    };
    report.sim_time_span_s.0 = stamp0 + backend.time();
    let mut frames: Vec<(f64, f64)> = Vec::new();
    let mut phi_sum = 0.0;
    let mut gyro = Vec::with_capacity(16);
    let mut images = Vec::new();
    let mut k: u64 = 0;
    while !backend.is_finished() && !stop.load(Ordering::Relaxed) {
        k += 1;
        let deadline = start + Duration::from_secs_f64(k as f64 * wall_period);
        let now = Instant::now();
        if deadline > now {
            std::thread::sleep(deadline - now);
        } else {
            let late = (now - deadline).as_secs_f64();
            report.max_lateness_ms = report.max_lateness_ms.max(late * 1e3);
            if late > wall_period {
                report.late_ticks += 1;
            }
        }
        let mut fresh = take_command(&mut command, &mut report);
        let grace_end = Instant::now() + Duration::from_secs_f64(options.command_grace_s);
        while !fresh && Instant::now() < grace_end {
            std::thread::sleep(Duration::from_micros(100));
            fresh = take_command(&mut command, &mut report);
        }
        if fresh {
            last_command = Some(Instant::now());
        } else {
            report.reused_command_ticks += 1;
        }
        // The command's age in simulated seconds.
        if last_command
            .is_none_or(|c| c.elapsed().as_secs_f64() * speed > options.command_timeout_s)
        {
            command.fill(0.0);
            report.stale_command_ticks += 1;
        }
        backend.command(&command)?;
        report.ticks += 1;
        publish_js(&backend, stamp0 + backend.time());
        backend.drain_imu(&mut gyro);
        for g in gyro.drain(..) {
            let _ = pub_imu.publish(Imu {
                header: header(stamp0 + g.t, "imu"),
                orientation: Default::default(),
                orientation_covariance: [-1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
                angular_velocity: Vector3 {
                    x: g.omega.x,
                    y: g.omega.y,
                    z: g.omega.z,
                },
                angular_velocity_covariance: [0.0; 9],
                linear_acceleration: Default::default(),
                linear_acceleration_covariance: [-1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            });
            report.imu_samples += 1;
        }
        let intr = robot.intrinsics;
        backend.drain_images(&mut images);
        for (tf, data) in images.drain(..) {
            let _ = pub_img.publish(Image {
                header: header(stamp0 + tf, "camera"),
                height: intr.height as u32,
                width: intr.width as u32,
                encoding: "mono8".into(),
                is_bigendian: 0,
                step: intr.width as u32,
                data,
            });
            report.images += 1;
        }
        backend.drain_frame_metrics(&mut frames);
        for (tf, phi) in frames.drain(..) {
            report.frame_phi.push((tf, phi));
            phi_sum += phi;
            report.frames += 1;
        }
        // The clock last: a node following it then finds this tick's samples.
        publish_clock(stamp0 + backend.time());
        let g = backend.gaze_target();
        if g != target {
            target = g;
            publish_target(g);
        }
    }
    report.wall_s = start.elapsed().as_secs_f64();
    report.sim_time_span_s.1 = stamp0 + backend.time();
    drop(node);
    if report.frames > 0 {
        report.stabilization_index_deg_s = phi_sum / report.frames as f64;
    }
    Ok(report)
}
