//! Scenarios: every built-in loads and runs headless to its end; every kind of mistake in a
//! scenario file is an error naming the file, the key and the problem.

use gazestab::robot::Robot;
use gazestab::sim::sensors::GeometricSlip;
use gazestab::sim::{Backend, Scenario, ScenarioError, SimBackend, World};

const BASE: &str = r#"name = "t"
description = "test"
duration_s = 2.0
seed = 3
fixation_point = [2.2, 0.0, 1.6]
control_rate_hz = 100.0
servo_tau_s = 0.025

[[joint_perturbation]]
joint = "Hip_Yaw"
sinusoid = { amplitude = 0.48, frequency_hz = 0.125 }
"#;

fn parse(text: &str) -> Result<Scenario, ScenarioError> {
    Scenario::parse(text, "bad.toml", None)
}

/// The error of `BASE` with `from` replaced by `to` (`to` appended if `from` is empty) (at parse or world-building time).
fn error_with(from: &str, to: &str) -> String {
    let text = if from.is_empty() {
        format!("{BASE}{to}\n")
    } else {
        assert!(BASE.contains(from), "test setup: '{from}' not in BASE");
        BASE.replacen(from, to, 1)
    };
    let robot = Robot::load("armar3").unwrap();
    match parse(&text).and_then(|s| SimBackend::new(&robot, &s, GeometricSlip::new())) {
        Ok(_) => panic!("replacing '{from}' by '{to}' should fail"),
        Err(e) => e.to_string(),
    }
}

fn assert_contains(msg: &str, parts: &[&str]) {
    for p in parts {
        assert!(msg.contains(p), "message '{msg}' lacks '{p}'");
    }
}

#[test]
fn every_builtin_runs_headless_to_the_end() {
    let robot = Robot::load("armar3").unwrap();
    let names: Vec<&str> = Scenario::builtin_names().collect();
    assert_eq!(
        names,
        [
            "self-robot",
            "external-robot",
            "external-target",
            "gaze-shift",
            "combined",
            "miscalibrated"
        ]
    );
    for name in names {
        let s = Scenario::load(name).unwrap_or_else(|e| panic!("{e}"));
        assert!(s.duration_s > 0.0 && s.source.contains(name));
        let mut sim = SimBackend::new(&robot, &s, GeometricSlip::new()).unwrap();
        let zeros = vec![0.0; sim.nq()];
        let (mut gyro, mut slip) = (Vec::new(), Vec::new());
        let mut ticks = 0u64;
        while !sim.is_finished() {
            sim.drain_gyro(&mut gyro);
            sim.drain_slip(&mut slip);
            sim.command(&zeros).unwrap();
            ticks += 1;
        }
        assert_eq!(ticks as f64, (s.duration_s * 100.0).round(), "{name}");
        assert!((sim.time() - s.duration_s).abs() < 1e-9);
        let w = sim.world();
        assert!(w.q().iter().chain(w.qd()).all(|v| v.is_finite()), "{name}");
        assert!(gyro.iter().all(|g| g.omega.iter().all(|v| v.is_finite())));
        assert!(slip.iter().all(|x| x.rate.is_finite()));
        // A gyro stamped late ([miscalibration]) is delivered that much later too.
        let late = (s.miscalibration.gyro_time_offset_s.max(0.0) * 100.0).ceil() as u64;
        assert!(
            gyro.len() as u64 + late >= ticks - 1,
            "{name}: {} gyro",
            gyro.len()
        );
        // 30 Hz camera; a frame without the TV on its axis gives no geometric slip.
        assert!(
            slip.len() as f64 > 25.0 * s.duration_s,
            "{name}: {} slip",
            slip.len()
        );
        assert!(matches!(
            sim.command(&zeros),
            Err(gazestab::sim::BackendError::Finished)
        ));
    }
}

#[test]
fn perturbations_drive_their_joints_exactly() {
    let robot = Robot::load("armar3").unwrap();
    let s = Scenario::load("combined").unwrap();
    let mut w = World::new(&robot, &s).unwrap();
    let hip = robot.model.q_index("Hip_Yaw").unwrap();
    let platform = robot.model.q_index("Platform_Yaw").unwrap();
    let cmd = vec![1.0; robot.nq()];
    for _ in 0..1234 {
        w.step(&cmd).unwrap();
    }
    let wt = std::f64::consts::TAU * 0.125 * 1.234;
    assert!((w.q()[hip] - 0.48 * wt.sin()).abs() < 1e-12);
    assert!((w.q()[platform] - 0.48 * wt.sin()).abs() < 1e-12);
    assert!(w.is_driven(hip) && !w.is_driven(robot.eye_pan));
    let h = 0.1 * (std::f64::consts::TAU * 0.066 * 1.234).sin();
    assert!((w.target_displacement()[0] - h).abs() < 1e-12);
    let offset = w.target_offset_m();
    assert!((offset[0] - w.tv().distance_m * h.tan()).abs() < 1e-12);
    // A held (zero-command) joint stays; a commanded one moves and stops at its limit.
    assert!(w.q()[robot.eye_pan] <= robot.model.q_limits(robot.eye_pan).1);
    assert_eq!(w.q()[robot.eye_pan], robot.model.q_limits(robot.eye_pan).1);
}

#[test]
fn gaze_shift_moves_the_fixation_target_on_the_tv() {
    let robot = Robot::load("armar3").unwrap();
    let s = Scenario::load("gaze-shift").unwrap();
    let mut w = World::new(&robot, &s).unwrap();
    let zeros = vec![0.0; robot.nq()];
    let centre = w.fixation_point();
    let mut seen = Vec::new();
    while !w.is_finished() {
        w.step(&zeros).unwrap();
        if w.step_count().is_multiple_of(1000) {
            seen.push(w.gaze_target());
        }
    }
    // Sampled at t = 1, 2, …, 30 s: 2–5 s 0.15 m to the robot's right (−y), 12–15 s 0.15 m to
    // its left, 22–25 s 0.10 m up, the centre at the other times.
    assert_eq!(seen.len(), 30);
    let tv = w.tv();
    for (i, p) in seen.iter().enumerate() {
        let t = i + 1;
        let want = match t {
            2..=5 => centre + tv.right * 0.15,
            12..=15 => centre - tv.right * 0.15,
            22..=25 => centre + tv.up * 0.10,
            _ => centre,
        };
        assert!((p - want).norm() < 1e-12, "t = {t} s: {p:?} vs {want:?}");
    }
    assert!(seen[1].y < centre.y - 0.14 && seen[11].y > centre.y + 0.14);
    assert!(seen[21].z > centre.z + 0.09);
}

#[test]
fn csv_perturbation_from_a_file() {
    let dir = std::env::temp_dir().join(format!("gazestab-sim-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let csv = dir.join("hip.csv");
    std::fs::write(&csv, "time,value\n0,0\n1,0.2\n2,-0.1\n").unwrap();
    let toml = dir.join("s.toml");
    std::fs::write(
        &toml,
        BASE.replace(
            "sinusoid = { amplitude = 0.48, frequency_hz = 0.125 }",
            "csv = \"hip.csv\"",
        ),
    )
    .unwrap();
    let s = Scenario::load(toml.to_str().unwrap()).unwrap_or_else(|e| panic!("{e}"));
    let robot = Robot::load("armar3").unwrap();
    let mut w = World::new(&robot, &s).unwrap();
    let hip = robot.model.q_index("Hip_Yaw").unwrap();
    let zeros = vec![0.0; robot.nq()];
    for _ in 0..1500 {
        w.step(&zeros).unwrap();
    }
    assert!((w.q()[hip] - 0.05).abs() < 1e-12);
    assert!((w.qd()[hip] + 0.3).abs() < 1e-12);

    std::fs::write(&csv, "0,0\n1,0.2\n0.5,0.1\n").unwrap();
    let e = Scenario::load(toml.to_str().unwrap())
        .unwrap_err()
        .to_string();
    assert_contains(
        &e,
        &[
            "s.toml",
            "joint_perturbation[0].csv",
            "hip.csv:3",
            "does not increase",
        ],
    );
    std::fs::remove_file(&csv).unwrap();
    let e = Scenario::load(toml.to_str().unwrap())
        .unwrap_err()
        .to_string();
    assert_contains(&e, &["joint_perturbation[0].csv", "hip.csv", "cannot read"]);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn scenario_errors_name_file_key_and_problem() {
    let cases: &[(&str, &str, &[&str])] = &[
        ("seed = 3", "seed = 3\nspeed = 2", &["bad.toml", "unknown field", "speed"]),
        ("duration_s = 2.0", "duration_s = -1.0", &["bad.toml", "duration_s", "-1"]),
        ("duration_s = 2.0", "duration_s = nan", &["duration_s", "NaN"]),
        (
            "frequency_hz = 0.125",
            "frequency_hz = 0.0",
            &["joint_perturbation[0].sinusoid.frequency_hz", "0 Hz", "positive"],
        ),
        (
            "amplitude = 0.48",
            "amplitude = 0.48, amplitde = 1",
            &["unknown field", "amplitde"],
        ),
        (
            "joint = \"Hip_Yaw\"",
            "joint = \"Hip_Pitch\"",
            &["joint_perturbation[0].joint", "no movable joint 'Hip_Pitch'", "Hip_Yaw"],
        ),
        (
            "joint = \"Hip_Yaw\"",
            "joint = \"Eye_Left\"",
            &["joint_perturbation[0].joint", "role eye_pan", "not a perturbation role", "Platform_Yaw"],
        ),
        (
            "amplitude = 0.48",
            "amplitude = 0.9",
            &["joint_perturbation[0]", "outside its limits", "Hip_Yaw"],
        ),
        (
            "frequency_hz = 0.125",
            "frequency_hz = 1.0",
            &["joint_perturbation[0]", "above its velocity limit"],
        ),
        (
            "sinusoid = { amplitude = 0.48, frequency_hz = 0.125 }",
            "csv = \"a.csv\"\nsinusoid = { amplitude = 0.48, frequency_hz = 0.125 }",
            &["joint_perturbation[0]", "not both"],
        ),
        (
            "control_rate_hz = 100.0",
            "control_rate_hz = 300.0",
            &["control_rate_hz", "300 Hz", "whole number"],
        ),
        ("servo_tau_s = 0.025", "servo_tau_s = -0.1", &["servo_tau_s", "≥ 0"]),
        (
            "fixation_point = [2.2, 0.0, 1.6]",
            "fixation_point = [-2.2, 0.0, 1.6]",
            &["fixation_point", "behind the camera"],
        ),
        (
            "fixation_point = [2.2, 0.0, 1.6]",
            "fixation_point = [2.2, 3.0, 1.6]",
            &["fixation_point", "out of the eyes' range"],
        ),
        (
            "",
            "[sensors.gyro]\nnoise_density = -1.0",
            &["sensors.gyro.noise_density", "-1"],
        ),
        (
            "",
            "[sensors.gyro]\nrate_hz = 300.0",
            &["sensors.gyro.rate_hz", "whole number"],
        ),
        (
            "",
            "[sensors.camera]\nexposure_s = 0.05",
            &["sensors.camera.exposure_s", "frame interval"],
        ),
        (
            "",
            "[sensors.camera]\nsubframes = 0",
            &["sensors.camera.subframes", "1 to 64"],
        ),
        (
            "",
            "[sensors.encoder]\nvelocity = \"magic\"",
            &["unknown variant", "magic"],
        ),
        (
            "",
            "[target_perturbation]\nhorizontal = { sinusoid = { amplitude = 1.2, frequency_hz = 0.1 } }",
            &["target_perturbation.horizontal", "below 1 rad"],
        ),
        (
            "",
            "[[gaze_shift]]\nt_s = 2.0",
            &["gaze_shift[0]", "exactly one of point or tv_offset_m"],
        ),
        (
            "",
            "[[gaze_shift]]\nt_s = 2.0\npoint=[2,0,1]\n[[gaze_shift]]\nt_s = 1.0\npoint=[2,0,1]",
            &["gaze_shift[1].t_s", "does not come after"],
        ),
        (
            "",
            "[initial_q]\nHip_Yaw = 0.1",
            &["initial_q.Hip_Yaw", "driven by a joint_perturbation"],
        ),
        (
            "",
            "[initial_q]\nNeck_1_Pitch = 2.0",
            &["initial_q.Neck_1_Pitch", "outside the joint's limits"],
        ),
        ("name = \"t\"", "", &["bad.toml", "missing field", "name"]),
    ];
    for (from, to, parts) in cases {
        let e = error_with(from, to);
        assert_contains(&e, parts);
    }
    let e = Scenario::load("no-such-scenario").unwrap_err().to_string();
    assert_contains(&e, &["no-such-scenario", "self-robot", "combined"]);
}
