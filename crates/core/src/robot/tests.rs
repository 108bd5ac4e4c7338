use super::*;

const HEAD: &str = include_str!("../../../../robots/armar3/head.toml");
const URDF: &str = include_str!("../../../../robots/armar3/armar3.urdf");

fn load_with(head: &str) -> Result<Robot, RobotError> {
    Robot::from_strs(head, "test_head.toml", URDF, "armar3.urdf")
}

fn error_with(from: &str, to: &str) -> String {
    assert!(HEAD.contains(from), "test setup: '{from}' not in head.toml");
    match load_with(&HEAD.replacen(from, to, 1)) {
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
fn builtin_armar3_has_the_papers_roles() {
    let r = Robot::load("armar3").unwrap();
    assert_eq!(r.nq(), 9);
    let name = |qi: usize| r.joint_name(qi).to_string();
    let controlled: Vec<String> = r.controlled.iter().map(|&q| name(q)).collect();
    assert_eq!(
        controlled,
        [
            "Neck_1_Pitch",
            "Neck_2_Roll",
            "Neck_3_Yaw",
            "Cameras",
            "Eye_Left",
            "Eye_Right"
        ]
    );
    let head_tilt = r.model.q_index("Head_Tilt").unwrap();
    assert!(!r.joints[head_tilt].controlled);
    assert_eq!(r.joints[head_tilt].role, Role::Neck);
    let platform = r.model.q_index("Platform_Yaw").unwrap();
    assert_eq!(r.joints[platform].role, Role::UnknownPerturbation);
    assert!(!r.joints[platform].role.is_known());
    assert_eq!(name(r.eye_pan), "Eye_Left");
    assert_eq!(name(r.eye_tilt), "Cameras");
    // 640 px over 70°: f = 320 / tan(35°).
    assert!((r.intrinsics.fx - 320.0 / 35f64.to_radians().tan()).abs() < 1e-9);
    assert_eq!(r.joints[r.eye_pan].velocity_limit, 3.0);
    assert_eq!(r.joints[r.neck[0]].velocity_limit, 1.5);
}

#[test]
fn a_resized_camera_keeps_its_field_of_view() {
    let cam = Intrinsics::from_hfov(640, 480, 70.0).unwrap();
    // Halving the image: exactly the camera configured at 320×240 with the same field of view.
    assert_eq!(
        cam.resized(320, 240).unwrap(),
        Intrinsics::from_hfov(320, 240, 70.0).unwrap()
    );
    assert_eq!(cam.resized(640, 480).unwrap(), cam);
    // An off-centre principal point stays at the same place on the sensor.
    let off = Intrinsics { cx: 300.0, ..cam };
    let half = off.resized(320, 240).unwrap();
    assert!((half.cx - (300.5 / 2.0 - 0.5)).abs() < 1e-12);
    let e = cam.resized(320, 200).unwrap_err();
    assert_contains(&e, &["320×200", "aspect ratio", "640×480", "320×240"]);
    assert_contains(&cam.resized(16, 12).unwrap_err(), &["16×12", "32 to 16384"]);
}

#[test]
fn unknown_robot_name_lists_the_builtins() {
    let e = Robot::load("armar4").unwrap_err().to_string();
    assert_contains(&e, &["armar4", "armar3"]);
}

#[test]
fn configuration_errors_name_file_key_and_problem() {
    let cases: &[(&str, &str, &[&str])] = &[
        (
            r#"eye_tilt = "Cameras""#,
            r#"eye_tilt = "Cameraz""#,
            &[
                "test_head.toml",
                "joints.eye_tilt",
                "'Cameraz'",
                "armar3.urdf",
                "Eye_Left",
            ],
        ),
        (
            r#"link = "HeadIMU""#,
            r#"link = "HeadIMUX""#,
            &[
                "test_head.toml",
                "imu.link",
                "'HeadIMUX'",
                "not in armar3.urdf",
            ],
        ),
        (
            r#"link = "EyeLeftCam_optical""#,
            r#"link = "Nope""#,
            &["camera.link", "'Nope'"],
        ),
        (
            r#"eye_pan = "Eye_Left""#,
            r#"eye_pan = "EyeLeftCam_Fixed""#,
            &["joints.eye_pan", "fixed"],
        ),
        (
            r#"hfov_deg = 70.0"#,
            r#"hfov_deg = 190.0"#,
            &["camera.hfov_deg", "190", "impossible"],
        ),
        (
            r#"width = 640"#,
            r#"width = 0"#,
            &["camera", "0×480", "impossible"],
        ),
        (
            r#"hfov_deg = 70.0"#,
            r#"hfov_deg = nan"#,
            &["camera.hfov_deg", "NaN"],
        ),
        (
            r#"rate_hz = 30.0"#,
            r#"rate_hz = -30.0"#,
            &["camera.rate_hz", "-30"],
        ),
        (
            r#"known_perturbation = ["Hip_Yaw"]"#,
            r#"known_perturbation = ["Hip_Yaw", "Eye_Left"]"#,
            &[
                "joints.eye_pan",
                "Eye_Left",
                "already has role known_perturbation",
            ],
        ),
        (
            r#"controlled = ["Neck_1_Pitch","#,
            r#"controlled = ["Hip_Yaw", "Neck_1_Pitch","#,
            &["joints.controlled", "Hip_Yaw", "known_perturbation"],
        ),
        (
            r#"[camera]"#,
            "[camera]\nzoom = 2",
            &["test_head.toml", "zoom"],
        ),
        (
            r#"Eye_Left = 60.0"#,
            r#"Eye_Left = 0.0"#,
            &["limits.acceleration.Eye_Left", "positive"],
        ),
        (
            r#"Eye_Left = 60.0"#,
            r#"Eye_Lefty = 60.0"#,
            &["limits.acceleration.Eye_Lefty", "not in armar3.urdf"],
        ),
        (
            r#"link = "HeadIMU""#,
            r#"link = "EyeLeft""#,
            &["imu.link", "moved by eye joint"],
        ),
    ];
    for (from, to, parts) in cases {
        let msg = error_with(from, to);
        assert_contains(&msg, parts);
    }
}

#[test]
fn a_prismatic_joint_cannot_be_an_eye() {
    let urdf = URDF.replacen(
        r#"<joint name="Eye_Left" type="revolute">"#,
        r#"<joint name="Eye_Left" type="prismatic">"#,
        1,
    );
    let e = Robot::from_strs(HEAD, "test_head.toml", &urdf, "armar3.urdf")
        .unwrap_err()
        .to_string();
    assert_contains(
        &e,
        &[
            "joints.eye_pan",
            "Eye_Left",
            "prismatic",
            "revolute or continuous",
        ],
    );
}

#[test]
fn another_head_loads_from_files() {
    let dir = std::env::temp_dir().join(format!("gazestab-robot-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(
        dir.join("other.urdf"),
        crate::kinematics::tests_support::OTHER_HEAD,
    )
    .unwrap();
    let head = r#"
name = "other"
urdf = "other.urdf"
[joints]
known_perturbation = ["waist"]
neck = ["lift_z_is_not_rotational"]
eye_tilt = "nod"
eye_pan = "eye_yaw"
controlled = ["nod", "eye_yaw"]
[camera]
link = "cam"
width = 320
height = 240
hfov_deg = 60
rate_hz = 60
[imu]
link = "lift"
rate_hz = 200
"#;
    std::fs::write(dir.join("head.toml"), head).unwrap();
    let path = dir.join("head.toml");
    let e = Robot::load(path.to_str().unwrap()).unwrap_err().to_string();
    assert_contains(
        &e,
        &["head.toml", "joints.neck", "lift_z_is_not_rotational"],
    );
    std::fs::write(
        dir.join("head.toml"),
        head.replace(r#"neck = ["lift_z_is_not_rotational"]"#, "neck = []"),
    )
    .unwrap();
    let r = Robot::load(path.to_str().unwrap()).unwrap();
    assert_eq!(r.nq(), 5);
    assert_eq!(r.controlled.len(), 2);
    assert_eq!(r.intrinsics.width, 320);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn loading_warns_about_placeholders_zeros_outside_limits_and_mirrored_eyes() {
    let armar = Robot::load("armar3").unwrap();
    assert!(armar.warnings.is_empty(), "{:?}", armar.warnings);
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../tests/data/robots/testhead/head.toml"
    );
    let r = Robot::load(path).unwrap();
    let has = |parts: &[&str]| {
        r.warnings
            .iter()
            .any(|w| parts.iter().all(|p| w.contains(p)))
    };
    for joint in [
        "platform_yaw",
        "hip_yaw",
        "neck_yaw",
        "eye_left_pan",
        "elbow_left",
    ] {
        assert!(
            has(&[&format!("joint '{joint}'"), "velocity limit 50000"]),
            "{joint}: {:#?}",
            r.warnings
        );
    }
    assert!(has(&[
        "'elbow_left'",
        "outside its limits [0.262, 2.5]",
        "initial_q"
    ]));
    assert!(has(&[
        "'eye_left_pan' [-0.52, 0.96]",
        "'eye_right_pan' [-0.96, 0.52]"
    ]));
    // Once each: 9 placeholders, 1 zero outside its limits, 1 pair of eyes.
    assert_eq!(r.warnings.len(), 11, "{:#?}", r.warnings);
}

#[test]
fn a_missing_camera_link_lists_the_links() {
    let e = Robot::from_strs(
        &HEAD.replace("EyeLeftCam_optical", "NoSuchCam"),
        "head.toml",
        URDF,
        "armar3.urdf",
    )
    .unwrap_err()
    .to_string();
    assert_contains(
        &e,
        &[
            "camera.link",
            "'NoSuchCam'",
            "its links:",
            "EyeLeftCam_optical",
            "HeadIMU",
        ],
    );
}
