//! `gazestab init-head` end to end, on the synthetic test head (not ARMAR-III): the proposal
//! names what it found and why, the file it writes loads, and it does not overwrite a file.

use std::path::Path;
use std::process::Command;

#[test]
fn proposes_a_loadable_head_for_the_test_robot() {
    let urdf =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/robots/testhead/testhead.urdf");
    let dir = std::env::temp_dir().join(format!("gazestab-init-head-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("head.toml");
    let _ = std::fs::remove_file(&out);
    let run = |extra: &[&str]| {
        Command::new(env!("CARGO_BIN_EXE_gazestab"))
            .arg("init-head")
            .arg(&urdf)
            .arg("--out")
            .arg(&out)
            .args(extra)
            .output()
            .unwrap()
    };
    let o = run(&[]);
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for part in [
        "joints.eye_pan",
        "\"eye_left_pan\"",
        "camera.link",
        "is an optical frame",
        "\"platform_yaw\"",
        "\"hip_yaw\"",
        "wrote",
    ] {
        assert!(stdout.contains(part), "lacks '{part}':\n{stdout}");
    }
    println!("{stdout}");
    let robot = gazestab::robot::Robot::load(out.to_str().unwrap()).unwrap();
    assert_eq!(robot.name, "testhead");
    assert_eq!(robot.joint_name(robot.eye_pan), "eye_left_pan");
    // A second run refuses to overwrite; --force does.
    let o = run(&[]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--force"));
    assert!(run(&["--force"]).status.success());
    let _ = std::fs::remove_dir_all(&dir);
}
