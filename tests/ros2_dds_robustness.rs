//! The DDS node keeps running when its sensor publishers stop and restart, when a sensor
//! goes stale (only its pathway stops), and when undecodable or out-of-order messages
//! arrive, and its last command when stopped is zero (and `/diagnostics` reports the stale
//! encoders and the recovery). The node runs in a thread of this test,
//! the sensors are published from it; the test re-runs itself in a fresh network namespace
//! when permitted (hard timeout).

mod ros2_util;

use gazestab::robot::Robot;
use gazestab::ros2::config::Reliability;
use gazestab::ros2::dds;
use gazestab::ros2::msg::{
    DiagnosticArray, DiagnosticStatus, Float64MultiArray, Header, Imu, JointState, StringMsg, Time,
    Vector3,
};
use gazestab::ros2::node::{self, unix_now, RunOptions};
use gazestab::ros2::NodeConfig;
use ros2_client::dds::{Node, Publisher};
use ros2_util::*;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

const NAME: &str = "node_survives_stopping_restarting_stale_and_garbage_publishers";

struct Sensors {
    js: Publisher<JointState>,
    imu: Publisher<Imu>,
}

fn sensors(node: &mut Node, config: &NodeConfig) -> Sensors {
    let q = dds::qos(config.qos.sensors, config.qos.depth, false);
    Sensors {
        js: dds::publisher(node, &config.topics.joint_states, JointState::TYPE, &q).unwrap(),
        imu: dds::publisher(node, &config.topics.imu, Imu::TYPE, &q).unwrap(),
    }
}

fn header(t: f64) -> Header {
    Header {
        stamp: Time::from_secs(t).unwrap(),
        frame_id: String::new(),
    }
}

#[derive(serde::Serialize)]
struct Garbage {
    x: u8,
}

#[test]
fn node_survives_stopping_restarting_stale_and_garbage_publishers() {
    if let Place::Done = in_netns(NAME, Duration::from_secs(45)) {
        return;
    }
    let robot = Robot::load("armar3").unwrap();
    let names: Vec<String> = (0..robot.nq())
        .map(|i| robot.joint_name(i).to_string())
        .collect();
    let config = NodeConfig {
        domain_id: private_domain(),
        ..NodeConfig::default()
    };
    let stop = Arc::new(AtomicBool::new(false));
    let handle = std::thread::spawn({
        let (robot, config, stop) = (robot.clone(), config.clone(), stop.clone());
        move || {
            node::run(
                &robot,
                "reafference".parse().unwrap(),
                &config,
                &RunOptions {
                    duration_s: Some(30.0),
                    stats_every_s: None,
                    ..RunOptions::default()
                },
                stop,
            )
        }
    });
    let mut me = dds::node(config.domain_id, "robustness_test").unwrap();
    let rel = dds::qos(config.qos.commands, config.qos.depth, false);
    let faults_sub =
        dds::subscription::<StringMsg>(&mut me, &config.topics.faults, StringMsg::TYPE, &rel)
            .unwrap();
    let cmd_sub = dds::subscription::<Float64MultiArray>(
        &mut me,
        &config.topics.command,
        Float64MultiArray::TYPE,
        &rel,
    )
    .unwrap();
    let diag_sub = dds::subscription::<DiagnosticArray>(
        &mut me,
        &config.topics.ros_diagnostics,
        DiagnosticArray::TYPE,
        &dds::qos(Reliability::Reliable, 10, false),
    )
    .unwrap();
    // The encoders' status (level, message) of the `/diagnostics` arrays received so far
    // (1 Hz: the reliable queue of 10 holds them between phases).
    let diag = || {
        let mut v = Vec::new();
        while let Ok(Some((a, _))) = diag_sub.take() {
            let a: DiagnosticArray = a;
            assert_eq!(a.status.len(), 4, "{a:?}");
            if let Some(s) = a.status.iter().find(|s| s.name == "gazestab: encoders") {
                v.push((s.level, s.message.clone()));
            }
        }
        v
    };
    // One joint state at rest, and an IMU sample (a slow yaw rate) if `imu`, stamped now.
    let publish = |s: &Sensors, imu: bool| {
        let t = unix_now();
        let _ = s.js.publish(JointState {
            header: header(t),
            name: names.clone(),
            position: vec![0.0; names.len()],
            velocity: vec![0.0; names.len()],
            effort: vec![],
        });
        if imu {
            let _ = s.imu.publish(Imu {
                header: header(t),
                angular_velocity: Vector3 {
                    x: 0.0,
                    y: 0.0,
                    z: 0.05 + 1e-4 * (t * 100.0).sin(), // never constant
                },
                ..Imu::default()
            });
        }
    };
    // Publishes for `secs` (joint states, and the IMU if `imu`), returns the fault strings
    // and the number of commands received in the last half of the phase.
    let phase = |s: Option<&Sensors>, imu: bool, secs: f64| -> (Vec<String>, usize) {
        let end = Instant::now() + Duration::from_secs_f64(secs);
        let half = Instant::now() + Duration::from_secs_f64(secs / 2.0);
        let (mut faults, mut commands) = (Vec::new(), 0);
        while Instant::now() < end {
            if let Some(s) = s {
                publish(s, imu);
            }
            std::thread::sleep(Duration::from_millis(10));
            while let Ok(Some((m, _))) = faults_sub.take() {
                if Instant::now() > half {
                    faults.push(m.data);
                }
            }
            while let Ok(Some(_)) = cmd_sub.take() {
                if Instant::now() > half {
                    commands += 1;
                }
            }
        }
        (faults, commands)
    };
    let has = |f: &[String], what: &str| f.iter().any(|s| s.contains(what));
    let all = |f: &[String], what: &str| !f.is_empty() && f.iter().all(|s| s.contains(what));

    // A: both sensors: no stale fault once discovered.
    let s = sensors(&mut me, &config);
    let (f, c) = phase(Some(&s), true, 3.0);
    assert!(c > 20, "commands arrive: {c}");
    assert!(!has(&f, "encoder_stale") && !has(&f, "gyro_stale"), "{f:?}");
    let d = diag();
    assert!(
        d.last().is_some_and(|(l, _)| *l == DiagnosticStatus::OK),
        "/diagnostics: encoders ok {d:?}"
    );
    // B: the IMU stops: only the VOR's pathway is stale, commands go on.
    let (f, c) = phase(Some(&s), false, 1.0);
    assert!(c > 20, "{c}");
    assert!(all(&f, "gyro_stale") && !has(&f, "encoder_stale"), "{f:?}");
    // C: the publishers disappear: encoders stale, the node keeps publishing.
    drop(s);
    let (f, c) = phase(None, false, 1.0);
    assert!(c > 20, "{c}");
    assert!(all(&f, "encoder_stale"), "{f:?}");
    // D: undecodable messages on the joint-state topic, and stale (old-stamped) ones.
    {
        let q = dds::qos(config.qos.sensors, config.qos.depth, false);
        let garbage: Publisher<Garbage> =
            dds::publisher(&mut me, &config.topics.joint_states, JointState::TYPE, &q).unwrap();
        let s = sensors(&mut me, &config);
        for k in 0..100 {
            let _ = garbage.publish(Garbage { x: k as u8 });
            let _ = s.js.publish(JointState {
                header: header(unix_now() - 100.0 + k as f64 * 0.001),
                name: names.clone(),
                position: vec![0.0; names.len()],
                velocity: vec![],
                effort: vec![],
            });
            std::thread::sleep(Duration::from_millis(5));
        }
    }
    // E: publishers restart: the node recovers.
    let mut d = diag();
    let s = sensors(&mut me, &config);
    let (f, c) = phase(Some(&s), true, 3.0);
    assert!(c > 20, "{c}");
    assert!(!has(&f, "encoder_stale") && !has(&f, "gyro_stale"), "{f:?}");
    d.extend(diag());
    println!("/diagnostics, encoders, phases B–E: {d:?}");
    assert!(
        d.iter()
            .any(|(l, m)| *l == DiagnosticStatus::ERROR && m.contains("encoder_stale")),
        "/diagnostics: stale encoders {d:?}"
    );
    assert!(
        d.last().is_some_and(|(l, _)| *l == DiagnosticStatus::OK),
        "/diagnostics: encoders ok again {d:?}"
    );
    // Stopping: the node's last command leaves the joints at rest (a velocity controller
    // keeps executing its last command).
    let mut last = None;
    let end = Instant::now() + Duration::from_millis(500);
    while Instant::now() < end {
        publish(&s, true);
        std::thread::sleep(Duration::from_millis(10));
        while let Ok(Some((m, _))) = cmd_sub.take() {
            last = Some(m.data);
        }
    }
    assert!(
        last.as_ref().is_some_and(|c| c.iter().any(|&v| v != 0.0)),
        "the VOR moves the eyes before the stop: {last:?}"
    );
    stop.store(true, Ordering::Relaxed);
    // Read while the node stops (its participant and what it sent go away with it).
    let end = Instant::now() + Duration::from_secs(1);
    while Instant::now() < end {
        while let Ok(Some((m, _))) = cmd_sub.take() {
            last = Some(m.data);
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    let stats = handle.join().unwrap().unwrap();
    let last = last.unwrap();
    assert!(
        !last.is_empty() && last.iter().all(|&v| v == 0.0),
        "the last command is zero: {last:?}"
    );
    println!("{}", stats.report());
    let n = stats.counters;
    assert!(
        n.malformed + n.out_of_order > 0,
        "the garbage was seen: {n:?}"
    );
}
