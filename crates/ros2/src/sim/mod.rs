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

pub use robot::SimRobot;

use super::config::{Qos, Topics};
use super::dds;
use super::error::SimError;
use super::msg::{Float64MultiArray, Header, Image, Imu, JointState, Point, Time, Vector3};
use super::node::unix_now;
use gazestab_core::robot::Robot;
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
    let mut backend = SimRobot::new(robot, scenario, options.images)?;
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
    let publish_js = |backend: &SimRobot, unix_s: f64| {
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
        let tick = grid0 + Duration::from_secs_f64(n as f64 * period);
        if let Some(d) = tick.checked_duration_since(Instant::now()) {
            std::thread::sleep(d);
        }
        publish_js(&backend, unix_now());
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

    // Real time.
    let unix0 = unix_now() - start.elapsed().as_secs_f64() - backend.time();
    let mut frames: Vec<(f64, f64)> = Vec::new();
    let mut phi_sum = 0.0;
    let mut gyro = Vec::with_capacity(16);
    let mut images = Vec::new();
    let mut k: u64 = 0;
    while !backend.is_finished() && !stop.load(Ordering::Relaxed) {
        k += 1;
        let deadline = start + Duration::from_secs_f64(k as f64 * period);
        let now = Instant::now();
        if deadline > now {
            std::thread::sleep(deadline - now);
        } else {
            let late = (now - deadline).as_secs_f64();
            report.max_lateness_ms = report.max_lateness_ms.max(late * 1e3);
            if late > period {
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
        if last_command.is_none_or(|c| c.elapsed().as_secs_f64() > options.command_timeout_s) {
            command.fill(0.0);
            report.stale_command_ticks += 1;
        }
        backend.command(&command)?;
        report.ticks += 1;
        publish_js(&backend, unix0 + backend.time());
        backend.drain_imu(&mut gyro);
        for g in gyro.drain(..) {
            let _ = pub_imu.publish(Imu {
                header: header(unix0 + g.t, "imu"),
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
                header: header(unix0 + tf, "camera"),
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
        let g = backend.gaze_target();
        if g != target {
            target = g;
            publish_target(g);
        }
    }
    drop(node);
    if report.frames > 0 {
        report.stabilization_index_deg_s = phi_sum / report.frames as f64;
    }
    Ok(report)
}
