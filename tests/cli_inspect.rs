//! `gazestab inspect` end to end: the JSON schema, joint values and errors.

use std::process::Command;

fn gazestab(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_gazestab"))
        .args(args)
        .current_dir(std::env::temp_dir())
        .output()
        .expect("run gazestab")
}

#[test]
fn json_has_the_documented_schema_and_state() {
    let out = gazestab(&[
        "inspect",
        "--robot",
        "armar3",
        "--q",
        "Hip_Yaw=0.3",
        "--qdot",
        "Hip_Yaw=0.5",
        "--json",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value =
        serde_json::from_slice(&out.stdout).expect("exactly one JSON object");
    assert_eq!(v["robot"], "armar3");
    let joints = v["joints"].as_array().unwrap();
    let hip = joints.iter().find(|j| j["name"] == "Hip_Yaw").unwrap();
    for key in ["name", "type", "role", "lower", "upper", "velocity_limit"] {
        assert!(hip.get(key).is_some(), "joint lacks {key}");
    }
    assert_eq!(hip["type"], "revolute");
    assert_eq!(hip["role"], "known_perturbation");
    let imu = &v["links"]["HeadIMU"];
    let t: Vec<f64> = imu["translation"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    // IMU at (−0.035, 0, 0.7875) from the hip axis, rotated by 0.3 rad about z.
    let (s, c) = 0.3f64.sin_cos();
    let expect = [0.158 - 0.035 * c, -0.035 * s, 1.6775];
    for k in 0..3 {
        assert!((t[k] - expect[k]).abs() < 1e-9, "{t:?} vs {expect:?}");
    }
    let w = imu["angular_velocity"].as_array().unwrap();
    assert!((w[2].as_f64().unwrap() - 0.5).abs() < 1e-12);
    let v_lin = imu["linear_velocity"].as_array().unwrap();
    // v = ω × r, r = (−0.035 c, −0.035 s, ·): vx = 0.5·0.035·s, vy = −0.5·0.035·c
    assert!((v_lin[0].as_f64().unwrap() - 0.5 * 0.035 * s).abs() < 1e-12);
    assert!((v_lin[1].as_f64().unwrap() + 0.5 * 0.035 * c).abs() < 1e-12);
    assert_eq!(imu["rotation"].as_array().unwrap().len(), 3);
}

#[test]
fn unknown_joint_is_an_error_listing_valid_names() {
    let out = gazestab(&["inspect", "--q", "Hip_Yow=0.3"]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("Hip_Yow") && err.contains("Hip_Yaw") && err.contains("Eye_Left"),
        "{err}"
    );
}

#[test]
fn bad_number_and_missing_robot_are_errors() {
    let out = gazestab(&["inspect", "--q", "Hip_Yaw=abc"]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("'abc' is not a number"));
    let out = gazestab(&["inspect", "--robot", "no/such/head.toml"]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("no/such/head.toml"));
}

#[test]
fn table_output_lists_joints_and_links() {
    let out = gazestab(&["inspect"]);
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    for name in [
        "Platform_Yaw",
        "Head_Tilt",
        "held",
        "EyeLeftCam_optical",
        "HeadIMU",
    ] {
        assert!(text.contains(name), "table lacks {name}");
    }
}
