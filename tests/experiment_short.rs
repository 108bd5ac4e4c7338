//! Short closed-loop runs of every built-in scenario on the simulated ARMAR-III, with the
//! renderer-free geometric evaluation camera.

use gazestab::control::Method;
use gazestab::experiment::{self, GeometricCamera, RunLog};
use gazestab::robot::Robot;
use gazestab::sim::Scenario;

fn run(scenario: &str, method: Method, seconds: f64) -> RunLog {
    let robot = Robot::load("armar3").unwrap();
    let mut sc = Scenario::load(scenario).unwrap();
    sc.duration_s = seconds;
    let camera = GeometricCamera::new(robot.intrinsics);
    experiment::run(&robot, &sc, method, sc.controller, camera, |_, _| {}).unwrap()
}

#[test]
fn every_scenario_runs_and_reafference_beats_none() {
    for name in Scenario::builtin_names() {
        let none = run(name, Method::None, 8.0);
        let reaf = run(name, Method::Reafference, 8.0);
        let (a, b) = (
            none.summary.stabilization_index_deg_s,
            reaf.summary.stabilization_index_deg_s,
        );
        eprintln!("{name}: none {a:.3} deg/s, reafference {b:.3} deg/s");
        assert!(
            none.summary.frames > 200,
            "{name}: {} frames",
            none.summary.frames
        );
        assert!(a.is_finite() && b.is_finite());
        assert!(b < a, "{name}: reafference {b} should beat none {a}");
        assert_eq!(
            reaf.summary.worst_limit_violation, 0.0,
            "{name}: a joint passed its limit"
        );
        for r in &reaf.ticks {
            assert!(r.command.iter().all(|v| v.is_finite()));
        }
    }
}

#[test]
fn same_seed_same_log_other_seed_other_noise() {
    let a = run("external-robot", Method::Reafference, 3.0).to_csv();
    let b = run("external-robot", Method::Reafference, 3.0).to_csv();
    assert_eq!(a, b);
    let robot = Robot::load("armar3").unwrap();
    let mut sc = Scenario::load("external-robot").unwrap();
    sc.duration_s = 3.0;
    sc.seed += 1;
    let c = experiment::run(
        &robot,
        &sc,
        Method::Reafference,
        sc.controller,
        GeometricCamera::new(robot.intrinsics),
        |_, _| {},
    )
    .unwrap()
    .to_csv();
    assert_ne!(a, c);
}

#[test]
fn run_command_writes_csv_and_json() {
    let dir = std::env::temp_dir().join(format!("gazestab-run-{}", std::process::id()));
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_gazestab"))
        .args([
            "run",
            "--scenario",
            "self-robot",
            "--method",
            "ik",
            "--duration",
            "2",
            "--out",
        ])
        .arg(&dir)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(json["method"], "ik");
    assert!(json["stabilization_index_deg_s"].as_f64().unwrap() > 0.0);
    assert!(json["parameters"]["sensors"].is_object());
    let timing = &json["timing"];
    for key in ["wall_s", "render_s", "flow_s"] {
        assert!(timing[key].as_f64().is_some(), "summary timing lacks {key}");
    }
    let csv = std::fs::read_to_string(dir.join("timeseries.csv")).unwrap();
    let header = csv.lines().next().unwrap();
    for col in [
        "t_s",
        "q_Hip_Yaw",
        "cmd_Eye_Left",
        "gyro_exafference_z",
        "slip_reafference_u",
        "phi_rmse_deg_s",
        "cal_status",
        "cal_gyro_bias_x",
        "cal_camera_time_offset_s",
        "cal_rate_mismatch",
    ] {
        assert!(header.contains(col), "CSV lacks {col}");
    }
    assert!(csv.lines().count() > 190);
    let n = header.split(',').count();
    for (i, line) in csv.lines().enumerate() {
        assert_eq!(
            line.split(',').count(),
            n,
            "line {} of timeseries.csv",
            i + 1
        );
    }
    let bad = std::process::Command::new(env!("CARGO_BIN_EXE_gazestab"))
        .args(["run", "--scenario", "self-robot", "--duration=-1"])
        .output()
        .unwrap();
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("--duration"));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn rendered_camera_runs_end_to_end() {
    use gazestab::experiment::RenderedCamera;
    let robot = Robot::load("armar3").unwrap();
    let mut sc = Scenario::load("self-robot").unwrap();
    sc.duration_s = 1.0;
    let camera = RenderedCamera::new(robot.intrinsics, robot.camera_rate_hz).unwrap();
    let log = experiment::run(
        &robot,
        &sc,
        Method::Reafference,
        sc.controller,
        camera,
        |_, _| {},
    )
    .unwrap();
    let geometric = run("self-robot", Method::Reafference, 1.0);
    let (r, g) = (
        log.summary.stabilization_index_deg_s,
        geometric.summary.stabilization_index_deg_s,
    );
    eprintln!(
        "1 s of self-robot/reafference: rendered + Farnebäck {r:.3} deg/s, geometric {g:.3} deg/s"
    );
    assert!(
        log.summary.frames >= 28,
        "{} frame pairs",
        log.summary.frames
    );
    assert!(r.is_finite() && r < 3.0, "rendered index {r}");
    // The OKR saw rendered slip: the slip pathway was active for most ticks.
    let slip_seen = log
        .ticks
        .iter()
        .filter(|t| (t.slip.afference.u, t.slip.afference.v) != (0.0, 0.0))
        .count();
    assert!(
        slip_seen > log.ticks.len() / 2,
        "slip in {slip_seen} of {} ticks",
        log.ticks.len()
    );
    // Where the time went: both stages measured, inside the run's own time; the geometric
    // camera renders nothing.
    let t = log.timing;
    assert!(t.stages.render_s > 0.0 && t.stages.flow_s > 0.0, "{t:?}");
    assert!(t.stages.render_s + t.stages.flow_s < t.wall_s, "{t:?}");
    assert!(log.parameters["metric"]
        .as_str()
        .is_some_and(|m| m.contains("640×480")));
    let g = geometric.timing;
    assert_eq!((g.stages.render_s, g.stages.flow_s), (0.0, 0.0));
    assert!(g.wall_s > 0.0);
}

/// A near chessboard defeats Farnebäck flow on noise-free frames (its squares are wider than
/// the flow's window); the read noise of `[sensors.camera] noise_std` reaches the frames and
/// tames it; a bad value is an error naming the key.
#[test]
fn camera_read_noise_reaches_the_rendered_frames() {
    use gazestab::experiment::RenderedCamera;
    let robot = Robot::load("armar3").unwrap();
    let index = |noise: f64| {
        let mut sc = Scenario::load("external-target").unwrap();
        sc.duration_s = 1.0;
        sc.scene.tv_distance_m = Some(1.0);
        sc.sensors.camera.noise_std = noise;
        let camera = RenderedCamera::new(robot.intrinsics, robot.camera_rate_hz).unwrap();
        let log =
            experiment::run(&robot, &sc, Method::None, sc.controller, camera, |_, _| {}).unwrap();
        assert!(
            log.warnings
                .iter()
                .any(|w| w.contains("chessboard squares")),
            "{:?}",
            log.warnings
        );
        log.summary.stabilization_index_deg_s
    };
    let (clean, noisy) = (index(0.0), index(2.0));
    eprintln!("TV at 1 m, still robot, 1 s: eq. 9 {clean:.1} deg/s noise-free, {noisy:.2} with 2 grey levels of noise");
    assert!(clean > 30.0 && noisy < 10.0, "{clean} {noisy}");
    let text = "name = \"n\"\nduration_s = 1.0\n[sensors.camera]\nnoise_std = -1.0\n";
    let e = Scenario::parse(text, "n.toml", None)
        .map(|_| ())
        .unwrap_err()
        .to_string();
    assert!(e.contains("sensors.camera.noise_std"), "{e}");
}

/// A near TV with a chessboard of smaller squares renders as the world moves it: the rendered
/// eq. 9 of a still robot matches the geometric camera's (the picture was once displaced at
/// the kitchen's own viewing distance, 1.957 m, whatever the TV's: 2.95 against 1.51 deg/s
/// over 30 s), without the flat-square warning; a bad square size is an error naming the key.
#[test]
fn a_near_tv_with_small_squares_renders_as_the_world_moves_it() {
    use gazestab::experiment::RenderedCamera;
    let robot = Robot::load("armar3").unwrap();
    let mut sc = Scenario::load("external-target").unwrap();
    sc.duration_s = 2.0;
    sc.scene.tv_distance_m = Some(1.0);
    sc.scene.chessboard_square_m = Some(0.04);
    let camera = RenderedCamera::new(robot.intrinsics, robot.camera_rate_hz).unwrap();
    let rendered =
        experiment::run(&robot, &sc, Method::None, sc.controller, camera, |_, _| {}).unwrap();
    assert!(
        !rendered
            .warnings
            .iter()
            .any(|w| w.contains("chessboard squares")),
        "{:?}",
        rendered.warnings
    );
    let geometric = experiment::run(
        &robot,
        &sc,
        Method::None,
        sc.controller,
        GeometricCamera::new(robot.intrinsics),
        |_, _| {},
    )
    .unwrap();
    let (r, g) = (
        rendered.summary.stabilization_index_deg_s,
        geometric.summary.stabilization_index_deg_s,
    );
    eprintln!("TV at 1 m, 4 cm squares, still robot, 2 s: rendered {r:.3}, geometric {g:.3} deg/s");
    assert!(
        (r / g - 1.0).abs() < 0.1,
        "rendered {r} against geometric {g}"
    );
    let text = "name = \"n\"\nduration_s = 1.0\n[scene]\nchessboard_square_m = 0.0\n";
    let e = Scenario::parse(text, "n.toml", None)
        .map(|_| ())
        .unwrap_err()
        .to_string();
    assert!(e.contains("scene.chessboard_square_m"), "{e}");
}
