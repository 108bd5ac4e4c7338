//! `gazestab run --mcap FILE`: a simulated run as an MCAP file on the node's topics, so that
//! Foxglove (or PlotJuggler, or `gazestab replay`) opens it like a recording of the robot.
//!
//! The clock is the simulated one: stamps and log times count from 0 at the run's start (as a
//! `use_sim_time` robot's would). Per control tick: `/joint_states` (the true joint
//! positions, model order: the simulator's encoders are these plus their noise), `/imu/data`
//! (the gyro afference the controller used at the tick, IMU frame), the command (the
//! controlled joints' velocities, `robot.controlled` order), `/gazestab/diagnostics` (the
//! node's layout; node faults 0) and `/gazestab/faults`. The images, when the run rendered
//! them, are the frames the recorder kept (every Nth, downscaled, gray: `mono8`), with a
//! `/camera/camera_info` of their size.

use super::writer::McapFile;
use super::RecordError;
use crate::config::Topics;
use crate::msg::{
    CameraInfo, Float64MultiArray, Header, Image, Imu, JointState, StringMsg, Time, Vector3,
};
use gazestab_core::control::Faults;
use gazestab_core::robot::Robot;
use gazestab_sim::experiment::RunLog;
use std::path::Path;

/// Frames kept by [`gazestab_sim::experiment::FrameRecorder`]: (time, width, height, gray).
pub type Frames<'a> = &'a [(f64, usize, usize, Vec<u8>)];

/// What [`write_run`] wrote.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct SimRunSummary {
    /// Messages.
    pub messages: u64,
    /// Images among them.
    pub images: usize,
}

fn stamp(t: f64) -> Time {
    Time::from_secs(t.max(0.0)).unwrap_or_default()
}

fn ns(t: f64) -> u64 {
    (t.max(0.0) * 1e9).round() as u64
}

/// Writes `log` (a run of `robot`) and its kept `frames` to `path` on `topics`.
pub fn write_run(
    path: &Path,
    robot: &Robot,
    log: &RunLog,
    frames: Frames<'_>,
    topics: &Topics,
) -> Result<SimRunSummary, RecordError> {
    let mut f = McapFile::create(path)?;
    let mut meta = std::collections::BTreeMap::new();
    meta.insert("robot".to_string(), robot.name.clone());
    meta.insert("scenario".to_string(), log.summary.scenario.clone());
    meta.insert(
        "method".to_string(),
        log.summary.method.as_str().to_string(),
    );
    meta.insert(
        "clock".to_string(),
        "simulated, 0 at the run's start".into(),
    );
    f.metadata(super::replay::SIM_RUN_METADATA, meta)?;
    let command_names: Vec<String> = robot
        .controlled
        .iter()
        .map(|&i| robot.joint_name(i).to_string())
        .collect();
    let command_label = command_names.join(",");
    let diag_label = crate::DIAGNOSTICS_LAYOUT.join(",");
    let imu_frame = "imu".to_string();
    let mut fi = 0;
    let mut images = 0;
    let mut camera_info_for: Option<(usize, usize)> = None;
    for r in &log.ticks {
        // Frames up to this tick first (their capture time is before it).
        while fi < frames.len() && frames[fi].0 <= r.t + 1e-9 {
            let (t, w, h, px) = &frames[fi];
            fi += 1;
            let header = Header {
                stamp: stamp(*t),
                frame_id: "camera".into(),
            };
            if camera_info_for != Some((*w, *h)) {
                if let Ok(k) = robot.intrinsics.resized(*w, *h) {
                    let info = CameraInfo {
                        header: header.clone(),
                        height: *h as u32,
                        width: *w as u32,
                        distortion_model: "plumb_bob".into(),
                        d: vec![0.0; 5],
                        k: [k.fx, 0.0, k.cx, 0.0, k.fy, k.cy, 0.0, 0.0, 1.0],
                        r: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
                        p: [
                            k.fx, 0.0, k.cx, 0.0, 0.0, k.fy, k.cy, 0.0, 0.0, 0.0, 1.0, 0.0,
                        ],
                        ..CameraInfo::default()
                    };
                    f.write(&topics.camera_info, &info, ns(*t))?;
                }
                camera_info_for = Some((*w, *h));
            }
            let img = Image {
                header,
                height: *h as u32,
                width: *w as u32,
                encoding: "mono8".into(),
                is_bigendian: 0,
                step: *w as u32,
                data: px.clone(),
            };
            f.write(&topics.image, &img, ns(*t))?;
            images += 1;
        }
        let at = ns(r.t);
        let header = Header {
            stamp: stamp(r.t),
            frame_id: String::new(),
        };
        let js = JointState {
            header: header.clone(),
            name: log.joint_names.clone(),
            position: r.q.clone(),
            velocity: Vec::new(),
            effort: Vec::new(),
        };
        f.write(&topics.joint_states, &js, at)?;
        let g = r.gyro.afference;
        let imu = Imu {
            header: Header {
                frame_id: imu_frame.clone(),
                ..header
            },
            orientation_covariance: [-1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            angular_velocity: Vector3 {
                x: g.x,
                y: g.y,
                z: g.z,
            },
            linear_acceleration_covariance: [-1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            ..Imu::default()
        };
        f.write(&topics.imu, &imu, at)?;
        let cmd: Vec<f64> = robot.controlled.iter().map(|&i| r.command[i]).collect();
        f.write(
            &topics.command,
            &Float64MultiArray::vector(&command_label, cmd),
            at,
        )?;
        let mut d = Vec::with_capacity(crate::DIAGNOSTICS_LAYOUT.len());
        d.push(r.t);
        for v in r.gyro.parts() {
            d.extend_from_slice(&[v.x, v.y, v.z]);
        }
        for v in r.slip.parts() {
            d.extend_from_slice(&[v.u, v.v]);
        }
        d.push(r.faults as f64);
        d.push(0.0);
        f.write(
            &topics.diagnostics,
            &Float64MultiArray::vector(&diag_label, d),
            at,
        )?;
        let names: Vec<&str> = Faults(r.faults).names().collect();
        let faults = if names.is_empty() {
            "none".to_string()
        } else {
            names.join("|")
        };
        f.write(&topics.faults, &StringMsg { data: faults }, at)?;
    }
    let messages = f.finish()?;
    Ok(SimRunSummary { messages, images })
}
