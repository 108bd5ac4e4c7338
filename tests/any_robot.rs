//! Any robot, first time: the synthetic test head (`tests/data/robots/testhead`, facing −x,
//! root at z = 0, hip yaw axis pointing down) runs every built-in scenario; the kitchen
//! follows its eye; scenarios name joints by role and rotate about the world's vertical;
//! a scenario's `robot` key is honoured.

use gazestab::robot::Robot;
use gazestab::sim::layout::Layout;
use gazestab::sim::{Scenario, World};
use nalgebra::{Isometry3, Point3, Vector3};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const TESTHEAD: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/tests/data/robots/testhead/head.toml"
);

fn testhead() -> Robot {
    Robot::load(TESTHEAD).unwrap()
}

fn gazestab(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_gazestab"))
        .args(args)
        .output()
        .expect("run gazestab")
}

fn temp_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("gazestab-any-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The yaw (rad) of the horizontal projection of a camera's optical axis.
fn heading(pose: &Isometry3<f64>) -> f64 {
    let z = pose.rotation * Vector3::z();
    z.y.atan2(z.x)
}

#[test]
fn paper_quick_runs_every_scenario_on_the_test_head() {
    let dir = temp_dir("paper");
    let out = gazestab(&[
        "paper",
        "--quick",
        "--robot",
        TESTHEAD,
        "--out",
        dir.to_str().unwrap(),
    ]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(!stdout.contains("skipped"), "{stdout}");
    let results: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("results.json")).unwrap()).unwrap();
    let runs = results["runs"].as_array().unwrap();
    // The paper's scenarios and its extras (`miscalibrated` is not part of `paper`).
    let paper = gazestab::paper::PAPER_SCENARIOS
        .iter()
        .chain(gazestab::paper::EXTRA_SCENARIOS.iter());
    for &sc in paper {
        let of_sc: Vec<_> = runs.iter().filter(|r| r["scenario"] == sc).collect();
        assert_eq!(of_sc.len(), 8, "{sc}: {stdout}");
        for r in of_sc {
            let phi = r["stabilization_index_deg_s"].as_f64().unwrap();
            assert!(phi.is_finite() && phi > 0.0, "{sc}: index {phi}");
            // The elbow, whose zero lies outside its limits, starts at its limit: no joint
            // ever leaves its limits.
            assert_eq!(r["worst_limit_violation_rad"], 0.0, "{sc}: {}", r["method"]);
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_test_heads_tv_is_in_front_of_its_eye_and_fixated() {
    let robot = testhead();
    let s = Scenario::load("external-target").unwrap();
    let layout = Layout::of(&robot, &s).unwrap();
    assert!(layout.world_from_scene.is_some());
    assert!(layout.warnings.is_empty(), "{:?}", layout.warnings);
    assert_eq!(layout.fixation_point, layout.tv_centre);
    assert!(layout.is_on_tv(&layout.fixation_point));
    let w = World::new(&robot, &s).unwrap();
    // The robot faces −x (its right is +y) with its left eye at (−0.08, −0.034, 1.45) m at
    // the zero configuration: the kitchen's reference geometry puts the TV's centre 1.957 m
    // ahead of it, 4.65 cm to its right and 6.75 cm below it.
    let tv = w.tv().centre;
    let expected = Point3::new(-0.08 - 1.957, -0.034 + 0.0465, 1.45 - 0.0675);
    assert!((tv - expected).norm() < 1e-9, "{tv} vs {expected}");
    // The eyes start aimed at it: straight ahead in the optical frame.
    let p = w.camera_pose().inverse_transform_point(&w.fixation_point());
    assert!(p.z > 1.9 && p.x.abs() < 1e-6 && p.y.abs() < 1e-6, "{p}");
}

#[test]
fn a_fixation_point_off_the_tv_is_a_warning() {
    let robot = Robot::load("armar3").unwrap();
    let text = "name = \"off\"\nfixation_point = [2.2, 0.9, 1.6]\n";
    let s = Scenario::parse(text, "off.toml", None).unwrap();
    let layout = Layout::of(&robot, &s).unwrap();
    assert_eq!(layout.warnings.len(), 1);
    assert!(
        layout.warnings[0].contains("off.toml: fixation_point")
            && layout.warnings[0].contains("not on the TV"),
        "{:?}",
        layout.warnings
    );
    let on = Scenario::parse(
        "name = \"on\"\nfixation_point = [2.2, 0.3, 1.7]\n",
        "on.toml",
        None,
    )
    .unwrap();
    assert!(Layout::of(&robot, &on).unwrap().warnings.is_empty());
}

#[test]
fn world_vertical_rotations_add_up_on_the_test_head() {
    let robot = testhead();
    let base = Scenario::load("combined").unwrap();
    let mut by_joint = base.clone();
    for jp in &mut by_joint.joint_perturbations {
        jp.about = gazestab::sim::scenario::About::Joint;
    }
    let yaw_change = |s: &Scenario| -> f64 {
        let mut w = World::new(&robot, s).unwrap();
        let h0 = heading(w.camera_pose());
        let zeros = vec![0.0; robot.nq()];
        for _ in 0..2000 {
            w.step(&zeros).unwrap();
        }
        let d = heading(w.camera_pose()) - h0;
        (d + std::f64::consts::PI).rem_euclid(2.0 * std::f64::consts::PI) - std::f64::consts::PI
    };
    // At t = 2 s each rotation is 0.48·sin(2π·0.125·2) = 0.48 rad: the camera turns by both.
    let each = 0.48 * (2.0 * std::f64::consts::PI * 0.125 * 2.0).sin();
    let sum = yaw_change(&base);
    assert!((sum - 2.0 * each).abs() < 1e-9, "{sum} vs {}", 2.0 * each);
    // As joint angles, the hip (axis down) undoes the platform.
    assert!(yaw_change(&by_joint).abs() < 1e-9);
}

#[test]
fn roles_in_scenarios() {
    let robot = testhead();
    let scenario = |joint: &str| {
        Scenario::parse(
            &format!(
                "name = \"r\"\n[[joint_perturbation]]\njoint = \"{joint}\"\nsinusoid = {{ amplitude = 0.1, frequency_hz = 0.1 }}\n"
            ),
            "roles.toml",
            None,
        )
        .unwrap()
    };
    assert_eq!(
        scenario("known_perturbation").check_joints(&robot).unwrap(),
        vec![robot.model.q_index("hip_yaw").unwrap()]
    );
    let e = scenario("neck")
        .check_joints(&robot)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("roles.toml: joint_perturbation[0].joint")
            && e.contains("known_perturbation, unknown_perturbation"),
        "{e}"
    );
    let e = scenario("knee")
        .check_joints(&robot)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("'knee'") && e.contains("hip_yaw") && e.contains("unknown_perturbation"),
        "{e}"
    );
    // A head configuration without a known perturbation: the scenario is skipped, why said.
    let dir = temp_dir("roles");
    let src = Path::new(TESTHEAD).parent().unwrap();
    std::fs::copy(src.join("testhead.urdf"), dir.join("testhead.urdf")).unwrap();
    let head = std::fs::read_to_string(TESTHEAD)
        .unwrap()
        .replace("known_perturbation = [\"hip_yaw\"]\n", "");
    std::fs::write(dir.join("head.toml"), head).unwrap();
    let lacking = Robot::load(dir.join("head.toml").to_str().unwrap()).unwrap();
    let why = Scenario::load("self-robot")
        .unwrap()
        .skip_reason(&lacking)
        .expect("self-robot needs a known perturbation");
    assert!(why.contains("known_perturbation"), "{why}");
    assert_eq!(
        Scenario::load("external-robot")
            .unwrap()
            .skip_reason(&lacking),
        None
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_scenarios_robot_key_is_honoured() {
    let dir = temp_dir("robotkey");
    let file = dir.join("s.toml");
    let write = |robot: &str| {
        std::fs::write(
            &file,
            format!("name = \"s\"\nrobot = \"{robot}\"\nduration_s = 0.5\n"),
        )
        .unwrap()
    };
    let run = |extra: &[&str]| {
        let mut args = vec![
            "run",
            "--scenario",
            file.to_str().unwrap(),
            "--camera",
            "geometric",
            "--out",
            dir.to_str().unwrap(),
        ];
        args.extend_from_slice(extra);
        gazestab(&args)
    };
    write("no-such-head.toml");
    let out = run(&[]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(
        stderr.contains("s.toml: robot:") && stderr.contains("no-such-head.toml"),
        "{stderr}"
    );
    let out = run(&["--robot", "armar3"]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(stderr.contains("--robot armar3 overrides"), "{stderr}");
    // A relative path resolves against the scenario's folder: the test head runs.
    let src = Path::new(TESTHEAD).parent().unwrap();
    for f in ["testhead.urdf", "head.toml"] {
        std::fs::copy(src.join(f), dir.join(f)).unwrap();
    }
    write("head.toml");
    let out = run(&[]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["parameters"]["robot"], "testhead");
    let _ = std::fs::remove_dir_all(&dir);
}

/// The test head's eyes have mirrored pan ranges (left [−0.52, 0.96], right [−0.96, 0.52]).
/// In `combined` the eyes swing past 0.52 rad to the left: the right eye stops at its limit
/// while the left goes on. Driven with the leader's velocity alone, the right eye stayed
/// 0.375 rad behind for the rest of the run; tracking the leader's angle, it comes back.
#[test]
fn the_eyes_keep_their_version_at_mirrored_limits() {
    use gazestab::control::Method;
    use gazestab::experiment::{self, GeometricCamera};
    let robot = testhead();
    let s = Scenario::load("combined").unwrap();
    let log = experiment::run(
        &robot,
        &s,
        Method::ReafferenceFull,
        s.controller,
        GeometricCamera::new(robot.intrinsics),
        |_, _| {},
    )
    .unwrap();
    let (l, r) = (robot.eye_pan, robot.eye_pan_followers[0]);
    let vergence = |row: &gazestab::experiment::TickRow| row.q[r] - row.q[l];
    let start = vergence(&log.ticks[0]);
    let apart: Vec<f64> = log
        .ticks
        .iter()
        .map(|t| (vergence(t) - start).abs())
        .collect();
    let worst = apart.iter().cloned().fold(0.0, f64::max);
    let right_limit = robot.model.q_limits(r).1;
    let at_limit = log.ticks.iter().any(|t| t.q[r] >= right_limit - 1e-9);
    // The run does take the right eye to its limit and the eyes apart meanwhile ...
    assert!(
        at_limit && worst > 0.05,
        "worst {worst}, at limit {at_limit}"
    );
    // ... and they come back together whenever the leader is back within the follower's
    // reach (0.1 rad inside both eyes' ranges, for 0.5 s): apart by less than 1 mrad then.
    let (lo_r, hi_r) = robot.model.q_limits(r);
    let (lo_l, hi_l) = robot.model.q_limits(l);
    let (lo, hi) = (lo_r.max(lo_l), hi_r.min(hi_l));
    let mut within_since = None;
    let mut checked = 0;
    for (t, a) in log.ticks.iter().zip(&apart) {
        let inside = t.q[l] > lo + 0.1 && t.q[l] < hi - 0.1 && t.q[l] + start > lo + 0.1;
        within_since = if inside {
            within_since.or(Some(t.t))
        } else {
            None
        };
        if within_since.is_some_and(|t0| t.t - t0 >= 0.5) {
            assert!(
                *a < 1e-3,
                "t = {} s: eyes apart by {a} rad (worst {worst})",
                t.t
            );
            checked += 1;
        }
    }
    assert!(checked > 500, "only {checked} ticks checked");
}
