//! `gazestab export-mjcf` and `--backend` end to end (the MuJoCo engine itself is tested in
//! crates/mujoco with its feature; here, what every build does).

use std::process::Command;

fn gazestab(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_gazestab"))
        .args(args)
        .current_dir(std::env::temp_dir())
        .output()
        .expect("run gazestab")
}

#[test]
fn export_mjcf_writes_the_world_of_a_scenario() {
    let dir = std::env::temp_dir().join(format!("gazestab-mjcf-{}", std::process::id()));
    let out = dir.join("world.xml");
    let o = gazestab(&[
        "export-mjcf",
        "--scenario",
        "external-target",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let xml = std::fs::read_to_string(&out).unwrap();
    assert!(xml.starts_with("<mujoco model=\"gazestab-armar3-external-target\">"));
    for needle in [
        "<joint name=\"Eye_Left\"",
        "<gyro name=\"gs_gyro\" site=\"gs_imu\"/>",
        "name=\"gs_tv_board\" mocap=\"true\"",
        "<camera name=\"gs_eye_camera\"",
    ] {
        assert!(xml.contains(needle), "the MJCF lacks {needle}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn export_mjcf_names_a_bad_scenario() {
    let o = gazestab(&["export-mjcf", "--scenario", "no-such-scenario"]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("no-such-scenario"), "{err}");
}

#[test]
fn backend_flag_is_builtin_by_default_and_mujoco_needs_the_feature() {
    let o = gazestab(&["run", "--help"]);
    let help = String::from_utf8_lossy(&o.stdout);
    assert!(
        help.contains("--backend") && help.contains("builtin"),
        "{help}"
    );
    let o = gazestab(&["run", "--backend", "nonsense"]);
    assert!(!o.status.success());
    if !cfg!(feature = "mujoco") {
        let out = std::env::temp_dir().join(format!("gazestab-mj-run-{}", std::process::id()));
        let o = gazestab(&[
            "run",
            "--scenario",
            "self-robot",
            "--backend",
            "mujoco",
            "--camera",
            "geometric",
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(!o.status.success());
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains("--features mujoco"), "{err}");
    }
}

#[test]
fn a_robot_described_only_in_mjcf_runs_from_the_command_line() {
    let head = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/robots/mjhead/head.toml"
    );
    let out = std::env::temp_dir().join(format!("gazestab-mjhead-{}", std::process::id()));
    let o = gazestab(&[
        "run",
        "--scenario",
        "self-robot",
        "--duration",
        "2",
        "--robot",
        head,
        "--method",
        "ik",
        "--camera",
        "geometric",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let summary = std::fs::read_to_string(out.join("summary.json")).unwrap();
    assert!(summary.contains("mjhead"), "{summary}");
    let _ = std::fs::remove_dir_all(&out);
}
