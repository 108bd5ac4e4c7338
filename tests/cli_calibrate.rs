//! `gazestab calibration-motion`, `gazestab run` of it on a miscalibrated robot,
//! `gazestab calibrate` of the recording, `run --controller-head` with the result, and
//! `gazestab calibrate --simulate`, end to end (geometric camera, short runs).

use std::path::PathBuf;
use std::process::Command;

fn gazestab(args: &[&str]) -> (bool, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_gazestab"))
        .args(args)
        .output()
        .unwrap();
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!(
        "gazestab-cli-calibrate-{}-{name}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn motion_record_calibrate_and_rerun_with_the_calibrated_head() {
    let dir = tmp("loop");
    let motion = dir.join("motion.csv");
    let (ok, out, err) = gazestab(&[
        "calibration-motion",
        "--duration",
        "12",
        "--out",
        motion.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    assert!(
        out.contains("Neck_2_Roll") && out.contains("Eye_Left"),
        "{out}"
    );
    let text = std::fs::read_to_string(&motion).unwrap();
    assert!(text
        .lines()
        .find(|l| !l.starts_with('#'))
        .unwrap()
        .starts_with("t_s,"));
    // A scenario recording it on the robot with errors (the built-in one's, no sway).
    let scenario = dir.join("record.toml");
    let base = include_str!("../scenarios/miscalibrated.toml")
        .replace(
            "sinusoid = { amplitude = 0.03, frequency_hz = 0.31 }",
            "sinusoid = { amplitude = 0.0, frequency_hz = 0.31 }",
        )
        .replace(
            "duration_s = 30.0",
            "duration_s = 12.0\nself_motion = \"motion.csv\"",
        );
    std::fs::write(&scenario, base).unwrap();
    let rec = dir.join("rec");
    let (ok, _, err) = gazestab(&[
        "run",
        "--scenario",
        scenario.to_str().unwrap(),
        "--method",
        "none",
        "--camera",
        "geometric",
        "--out",
        rec.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    for f in ["timeseries.csv", "gyro.csv", "slip.csv", "summary.json"] {
        assert!(rec.join(f).is_file(), "{f}");
    }
    let head = dir.join("cal").join("head.toml");
    let (ok, out, err) = gazestab(&[
        "calibrate",
        rec.to_str().unwrap(),
        "--out",
        head.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    assert!(
        out.contains("imu_rotation_deg") && out.contains("Residuals"),
        "{out}"
    );
    let written = std::fs::read_to_string(&head).unwrap();
    assert!(
        written.contains("[calibration]") && written.contains("fx ="),
        "{written}"
    );
    assert!(dir.join("cal").join("armar3.urdf").is_file());
    // The calibrated head is accepted by --controller-head (and by --robot).
    let (ok, _, err) = gazestab(&[
        "run",
        "--scenario",
        "miscalibrated",
        "--duration",
        "3",
        "--camera",
        "geometric",
        "--controller-head",
        head.to_str().unwrap(),
        "--out",
        dir.join("rerun").to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    assert!(
        err.contains("differs from the world's robot") && err.contains("[calibration]"),
        "{err}"
    );
    let (ok, _, err) = gazestab(&["inspect", "--robot", head.to_str().unwrap()]);
    assert!(ok, "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn simulate_runs_the_whole_loop_in_one_command() {
    let dir = tmp("simulate");
    let (ok, out, err) = gazestab(&[
        "calibrate",
        "--simulate",
        "--motion-duration",
        "12",
        "--duration",
        "6",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    for s in [
        "true configuration",
        "nominal (wrong)",
        "calibrated",
        "Estimates against the truth",
    ] {
        assert!(out.contains(s), "{s}: {out}");
    }
    assert!(dir.join("report.md").is_file() && dir.join("head.toml").is_file());
    let (ok, out, err) = gazestab(&["miscalibration-cost", "--duration", "4"]);
    assert!(ok, "{err}");
    for s in ["imu_rotation", "camera_time_offset", "focal_length", "all"] {
        assert!(out.contains(s), "{s}: {out}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bad_input_is_a_clear_error() {
    let (ok, _, err) = gazestab(&["calibrate", "/nonexistent/recording"]);
    assert!(!ok && err.contains("/nonexistent/recording"), "{err}");
    let testhead = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/robots/testhead/head.toml"
    );
    let (ok, _, err) = gazestab(&[
        "run",
        "--scenario",
        "self-robot",
        "--duration",
        "1",
        "--camera",
        "geometric",
        "--controller-head",
        testhead,
        "--out",
        tmp("bad").join("x").to_str().unwrap(),
    ]);
    assert!(!ok && err.contains("not the same kinematic robot"), "{err}");
    let dir = tmp("badsc");
    let sc = dir.join("s.toml");
    std::fs::write(
        &sc,
        "name = \"x\"\n[miscalibration]\ngyro_scale = [1.0, 5.0, 1.0]\n",
    )
    .unwrap();
    let (ok, _, err) = gazestab(&[
        "run",
        "--scenario",
        sc.to_str().unwrap(),
        "--camera",
        "geometric",
    ]);
    assert!(!ok && err.contains("miscalibration.gyro_scale[1]"), "{err}");
    std::fs::write(
        &sc,
        "name = \"x\"\n[miscalibration.encoder_offset]\nNo_Such_Joint = 0.01\n",
    )
    .unwrap();
    let (ok, _, err) = gazestab(&[
        "run",
        "--scenario",
        sc.to_str().unwrap(),
        "--camera",
        "geometric",
        "--duration",
        "1",
    ]);
    assert!(
        !ok && err.contains("miscalibration.encoder_offset.No_Such_Joint"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
