//! The node's message handlers fed directly (no DDS): late, duplicated, out-of-order and
//! malformed messages, missing joints, unsupported encodings, stale sensors stopping only
//! their pathway, run-time method and target changes, configuration errors, camera infos
//! replacing the configured intrinsics (or rejected as faults), and the `/diagnostics`
//! statuses.

use gazestab::control::{ImageRate, SlipSample};
use gazestab::robot::Robot;
use gazestab::ros2::msg::{
    CameraInfo, DiagnosticArray, DiagnosticStatus, Header, Image, Imu, JointState, Point, Time,
    Vector3,
};
use gazestab::ros2::{NodeConfig, NodeCore, NodeFaults, SlipTracker, TextureCamera};

fn h(t: f64) -> Header {
    Header {
        stamp: Time::from_secs(t).unwrap(),
        frame_id: String::new(),
    }
}

fn setup() -> (Robot, NodeCore) {
    let robot = Robot::load("armar3").unwrap();
    let core = NodeCore::new(
        &robot,
        "reafference".parse().unwrap(),
        &NodeConfig::default(),
        0,
    )
    .unwrap();
    (robot, core)
}

fn joints(robot: &Robot, t: f64, qd_neck: f64) -> JointState {
    let n = robot.nq();
    let mut velocity = vec![0.0; n];
    velocity[robot.joint_index_of("Hip_Yaw")] = qd_neck;
    JointState {
        header: h(t),
        name: (0..n).map(|i| robot.joint_name(i).to_string()).collect(),
        position: vec![0.0; n],
        velocity,
        effort: vec![],
    }
}

trait Idx {
    fn joint_index_of(&self, name: &str) -> usize;
}
impl Idx for Robot {
    fn joint_index_of(&self, name: &str) -> usize {
        (0..self.nq())
            .find(|&i| self.joint_name(i) == name)
            .unwrap()
    }
}

fn imu(t: f64, z: f64) -> Imu {
    Imu {
        header: h(t),
        angular_velocity: Vector3 { x: 0.0, y: 0.0, z },
        ..Imu::default()
    }
}

#[test]
fn out_of_order_duplicates_and_malformed_messages_are_dropped_not_fatal() {
    let (robot, mut core) = setup();
    assert!(core.on_joint_state(&joints(&robot, 10.00, 0.3)));
    assert!(
        !core.on_joint_state(&joints(&robot, 10.00, 0.3)),
        "duplicate"
    );
    assert!(
        !core.on_joint_state(&joints(&robot, 9.99, 0.3)),
        "out of order"
    );
    let mut bad = joints(&robot, 10.01, 0.3);
    bad.position.pop();
    assert!(!core.on_joint_state(&bad), "lengths disagree");
    let mut bad = joints(&robot, 10.01, 0.3);
    bad.header.stamp.nanosec = 2_000_000_000;
    assert!(!core.on_joint_state(&bad), "bad stamp");
    assert!(core.on_imu(&imu(10.0, 0.1)));
    assert!(!core.on_imu(&imu(10.0, 0.1)));
    assert!(!core.on_imu(&imu(9.9, 0.1)));
    core.on_undecodable();
    let out = core.tick(10.005);
    for f in ["out_of_order", "joint_state_malformed", "undecodable"] {
        assert!(out.faults.contains(f), "{}", out.faults);
    }
    assert!(!out.faults.contains("encoder_stale"), "{}", out.faults);
    assert!(
        out.command.iter().any(|v| *v != 0.0),
        "the IK still compensates the hip"
    );
    let c = core.counters();
    assert_eq!(
        (c.joint_states, c.imu, c.out_of_order, c.malformed),
        (1, 1, 4, 3)
    );
    // Per-tick faults are cleared at the next tick.
    assert!(core.on_joint_state(&joints(&robot, 10.01, 0.3)));
    assert!(core.on_imu(&imu(10.01, 0.1)));
    let out = core.tick(10.012);
    assert!(!out.faults.contains("out_of_order"), "{}", out.faults);
}

#[test]
fn missing_joint_is_a_fault_and_unknown_names_are_ignored() {
    let (robot, mut core) = setup();
    let mut m = joints(&robot, 1.0, 0.0);
    m.name.push("Not_A_Joint".into());
    m.position.push(1.0);
    m.velocity.push(1.0);
    assert!(core.on_joint_state(&m), "unknown names are ignored");
    let k = robot.joint_index_of("Eye_Left");
    let mut m = joints(&robot, 1.01, 0.0);
    m.name.remove(k);
    m.position.remove(k);
    m.velocity.remove(k);
    assert!(!core.on_joint_state(&m));
    let out = core.tick(1.015);
    assert!(out.faults.contains("joint_missing"), "{}", out.faults);
    // The condition is held until a complete joint state.
    let out = core.tick(1.02);
    assert!(out.faults.contains("joint_missing"), "{}", out.faults);
    // Stale encoders stop everything: zero command.
    let out = core.tick(1.2);
    assert!(out.faults.contains("encoder_stale"), "{}", out.faults);
    assert!(out.command.iter().all(|v| *v == 0.0));
    assert!(core.on_joint_state(&joints(&robot, 1.21, 0.0)));
    let out = core.tick(1.215);
    assert!(!out.faults.contains("joint_missing"), "{}", out.faults);
    assert!(!out.faults.contains("encoder_stale"), "{}", out.faults);
}

#[test]
fn platform_joint_may_be_absent_and_velocities_may_be_estimated() {
    let (robot, mut core) = setup();
    let p = robot.joint_index_of("Platform_Yaw");
    let hip = robot.joint_index_of("Hip_Yaw");
    let mut m = joints(&robot, 2.0, 0.0);
    m.name.remove(p);
    m.position.remove(p);
    m.velocity.clear();
    assert!(
        core.on_joint_state(&m),
        "the unknown perturbation is not needed"
    );
    let mut m2 = m.clone();
    m2.header = h(2.01);
    let hip_k = if hip > p { hip - 1 } else { hip };
    m2.position[hip_k] = 0.003; // 0.3 rad/s by difference
    assert!(core.on_joint_state(&m2));
    let out = core.tick(2.012);
    assert!(!out.faults.contains("encoder"), "{}", out.faults);
    assert!(
        out.command.iter().any(|v| v.abs() > 0.1),
        "{:?}",
        out.command
    );
}

#[test]
fn a_stale_imu_stops_only_the_vor() {
    let (robot, mut core) = setup();
    for k in 0..10 {
        let t = 5.0 + 0.01 * k as f64;
        core.on_joint_state(&joints(&robot, t, 0.2));
        core.on_imu(&imu(t, 0.25 + 1e-4 * k as f64)); // a real gyro is never constant
        core.tick(t + 0.002);
    }
    let fresh = core.tick(5.095);
    assert!(!fresh.faults.contains("gyro_stale"), "{}", fresh.faults);
    // Joint states go on, the IMU stops: 40 ms later the VOR is off, the IK still runs.
    for k in 10..20 {
        let t = 5.0 + 0.01 * k as f64;
        core.on_joint_state(&joints(&robot, t, 0.2));
    }
    let stale = core.tick(5.195);
    assert!(stale.faults.contains("gyro_stale"), "{}", stale.faults);
    assert!(!stale.faults.contains("encoder_stale"), "{}", stale.faults);
    assert!(stale.command.iter().any(|v| v.abs() > 0.05));
    assert_eq!(&stale.diagnostics[1..10], &[0.0; 9], "no gyro afferences");
    // The IMU restarts: the VOR is back after the controller's recovery time (0.2 s).
    let mut back = None;
    for k in 20..60 {
        let t = 5.0 + 0.01 * k as f64;
        core.on_joint_state(&joints(&robot, t, 0.2));
        core.on_imu(&imu(t, 0.25 + 1e-4 * k as f64));
        back = Some(core.tick(t + 0.002));
    }
    let back = back.unwrap();
    assert!(!back.faults.contains("gyro_stale"), "{}", back.faults);
    assert!(
        (back.diagnostics[3] - (0.25 + 59e-4)).abs() < 1e-12,
        "gyro afference z: {:?}",
        &back.diagnostics[1..4]
    );
}

#[test]
fn imu_timeout_comes_from_node_toml() {
    let robot = Robot::load("armar3").unwrap();
    let config = NodeConfig::parse("[timeouts]\nimu_s = 0.2").unwrap();
    let mut core = NodeCore::new(&robot, "reafference".parse().unwrap(), &config, 0).unwrap();
    core.on_joint_state(&joints(&robot, 1.0, 0.0));
    core.on_imu(&imu(1.0, 0.0));
    core.on_joint_state(&joints(&robot, 1.1, 0.0));
    let out = core.tick(1.1);
    assert!(
        !out.faults.contains("gyro_stale"),
        "100 ms < 200 ms: {}",
        out.faults
    );
}

#[test]
fn images_bad_encodings_and_sizes_are_faults_and_good_ones_give_slip() {
    let (robot, mut core) = setup();
    let k = robot.intrinsics;
    let img = |t: f64, enc: &str, ch: u32, data: Vec<u8>| Image {
        header: h(t),
        height: k.height as u32,
        width: k.width as u32,
        encoding: enc.into(),
        is_bigendian: 0,
        step: k.width as u32 * ch,
        data,
    };
    let n = k.width * k.height;
    assert!(core
        .on_image(&img(1.0, "yuv422", 2, vec![0; 2 * n]))
        .is_none());
    assert!(core.faults().contains(NodeFaults::IMAGE_ENCODING));
    assert!(core
        .on_image(&img(1.0, "mono8", 1, vec![0; n - 1]))
        .is_none());
    assert!(core.faults().contains(NodeFaults::IMAGE_MALFORMED));
    let out = core.tick(1.0);
    assert!(out.faults.contains("image_encoding"), "{}", out.faults);
    // rgb8 and bgr8 reduce to the same gray as mono8.
    let rgb: Vec<u8> = (0..n).flat_map(|i| [(i % 251) as u8, 0, 0]).collect();
    let bgr: Vec<u8> = (0..n).flat_map(|i| [0, 0, (i % 251) as u8]).collect();
    let a = core.on_image(&img(2.0, "rgb8", 3, rgb)).unwrap();
    let b = core.on_image(&img(2.1, "bgr8", 3, bgr)).unwrap();
    assert_eq!(a.pixels, b.pixels);
    assert!(!core.faults().contains(NodeFaults::IMAGE_ENCODING));
    assert!(
        core.on_image(&img(2.1, "mono8", 1, vec![0; n])).is_none(),
        "duplicate"
    );

    // Slip between two drawn frames of a camera turning at 5 deg/s.
    let tex = TextureCamera::new(k, 3);
    let mut tracker = SlipTracker::new(&robot, 2).unwrap();
    let tv = gazestab::sim::TvPlane::facing(
        nalgebra::Point3::new(2.0, 0.0, 0.0),
        nalgebra::Point3::origin(),
    )
    .unwrap();
    let base = nalgebra::UnitQuaternion::from_matrix(&nalgebra::Matrix3::new(
        0.0, 0.0, 1.0, -1.0, 0.0, 0.0, 0.0, -1.0, 0.0,
    ));
    let view = |t: f64| gazestab::sim::CameraView {
        t,
        world_from_camera: nalgebra::Isometry3::from_parts(
            nalgebra::Translation3::identity(),
            nalgebra::UnitQuaternion::from_axis_angle(
                &nalgebra::Vector3::z_axis(),
                5f64.to_radians() * t,
            ) * base,
        ),
        target_displacement: [0.0; 2],
        target_offset_m: [0.0; 2],
        target_centre: tv.centre,
        tv,
        scene_from_world: None,
    };
    let mut samples = vec![];
    for (i, t) in [3.0, 3.0 + 1.0 / 30.0].into_iter().enumerate() {
        let mut data = Vec::new();
        tex.render(&view(t - 3.0), &mut data);
        let f = core.on_image(&img(t, "mono8", 1, data)).unwrap();
        let s = tracker.process(f).unwrap();
        assert_eq!(s.is_some(), i == 1);
        samples.extend(s);
    }
    let s = samples[0];
    assert!((s.t_next - s.t_prev - 1.0 / 30.0).abs() < 1e-9);
    assert!(
        (s.rate.u - 5f64.to_radians()).abs() < 0.05 * 5f64.to_radians(),
        "{:?}",
        s.rate
    );
}

#[test]
fn method_and_target_change_at_run_time() {
    let (robot, mut core) = setup();
    assert_eq!(core.on_method("vor").unwrap().to_string(), "vor");
    assert_eq!(core.controller().method().to_string(), "vor");
    assert!(core.on_method("nonsense").is_err());
    assert_eq!(core.controller().method().to_string(), "vor", "kept");
    assert!(core.on_target(&Point {
        x: 2.0,
        y: 0.1,
        z: 1.5
    }));
    assert!(!core.on_target(&Point {
        x: f64::NAN,
        y: 0.0,
        z: 0.0
    }));
    core.on_joint_state(&joints(&robot, 1.0, 0.0));
    let out = core.tick(1.0);
    assert!(out.faults.contains("bad_method") && out.faults.contains("bad_target"));
    let t = core.controller().target().unwrap();
    assert_eq!((t.x, t.y, t.z), (2.0, 0.1, 1.5));
}

#[test]
fn bad_configurations_are_clear_errors() {
    let robot = Robot::load("armar3").unwrap();
    let c = NodeConfig::parse("command_joints = [\"Eye_Left\", \"Nope\"]").unwrap();
    let e = NodeCore::new(&robot, "ik".parse().unwrap(), &c, 0)
        .unwrap_err()
        .to_string();
    assert!(e.contains("command_joints") && e.contains("Nope"), "{e}");
    let c = NodeConfig::parse("command_joints = [\"Eye_Right\", \"Eye_Left\"]").unwrap();
    let core = NodeCore::new(&robot, "ik".parse().unwrap(), &c, 0).unwrap();
    assert_eq!(core.command_joint_names(), ["Eye_Right", "Eye_Left"]);
    let dir = std::env::temp_dir().join(format!("gazestab-node-toml-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("node.toml");
    std::fs::write(&p, "[timeouts]\nimu_s = 0\n").unwrap();
    let e = NodeConfig::load(&p).unwrap_err().to_string();
    assert!(
        e.contains("node.toml") && e.contains("timeouts.imu_s"),
        "{e}"
    );
    std::fs::write(&p, "[topics]\nimu_data = \"/imu\"\n").unwrap();
    let e = NodeConfig::load(&p).unwrap_err().to_string();
    assert!(e.contains("node.toml") && e.contains("imu_data"), "{e}");
    let e = NodeConfig::load(&dir.join("missing.toml"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("missing.toml"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_clock_jumping_back_restarts_the_controller_but_isolated_old_samples_are_dropped() {
    let (robot, mut core) = setup();
    // One bogus stamp far in the future is accepted...
    assert!(core.on_joint_state(&joints(&robot, 1000.0, 0.0)));
    // ... the real ones behind it are dropped, a few times...
    let ordered = gazestab::ros2::core::RESET_COUNT as usize - 1;
    for k in 0..ordered {
        assert!(!core.on_joint_state(&joints(&robot, 10.0 + 0.01 * k as f64, 0.0)));
    }
    // ... until the run says the clock jumped: the controller restarts and accepts them.
    assert!(core.on_joint_state(&joints(&robot, 10.2, 0.0)));
    let out = core.tick(10.205);
    assert!(out.faults.contains("clock_reset"), "{}", out.faults);
    assert!(!out.faults.contains("encoder_stale"), "{}", out.faults);
    // An isolated old sample is only dropped.
    assert!(!core.on_joint_state(&joints(&robot, 5.0, 0.0)));
    assert!(core.on_joint_state(&joints(&robot, 10.21, 0.0)));
    let out = core.tick(10.215);
    assert!(!out.faults.contains("clock_reset"), "{}", out.faults);
}

/// A smooth texture shifted right by `shift_px` pixels (mono8, `w × h`).
fn shifted(t: f64, w: usize, rows: usize, shift_px: f64) -> Image {
    let mut data = Vec::with_capacity(w * rows);
    for y in 0..rows {
        for x in 0..w {
            let (u, v) = (x as f64 - shift_px, y as f64);
            let g = 128.0
                + 45.0 * (0.21 * u + 0.3 * (0.05 * v).sin()).sin() * (0.17 * v).cos()
                + 35.0 * (0.13 * u - 0.11 * v).cos()
                + 20.0 * (0.07 * u + 0.19 * v).sin();
            data.push(g.round().clamp(0.0, 255.0) as u8);
        }
    }
    Image {
        header: h(t),
        height: rows as u32,
        width: w as u32,
        encoding: "mono8".into(),
        is_bigendian: 0,
        step: w as u32,
        data,
    }
}

fn camera_info(w: u32, hgt: u32, fx: f64, fy: f64, cx: f64, cy: f64) -> CameraInfo {
    CameraInfo {
        header: h(0.5),
        height: hgt,
        width: w,
        distortion_model: "plumb_bob".into(),
        d: vec![0.0; 5],
        k: [fx, 0.0, cx, 0.0, fy, cy, 0.0, 0.0, 1.0],
        r: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
        p: [fx, 0.0, cx, 0.0, 0.0, fy, cy, 0.0, 0.0, 0.0, 1.0, 0.0],
        ..CameraInfo::default()
    }
}

/// The slip of two frames `SHIFT_PX` apart, 1/30 s apart, of size `w × h`, through `core`.
const SHIFT_PX: f64 = 2.0;
const DT: f64 = 1.0 / 30.0;
fn slip_of_shift(robot: &Robot, core: &mut NodeCore, w: usize, h: usize) -> [f64; 2] {
    let mut tracker = SlipTracker::new(robot, 2).unwrap();
    let t0 = 1.0 + core.counters().images as f64;
    let a = core.on_image(&shifted(t0, w, h, 0.0)).unwrap();
    assert!(tracker.process(a).unwrap().is_none());
    let b = core.on_image(&shifted(t0 + DT, w, h, SHIFT_PX)).unwrap();
    tracker.process(b).unwrap().unwrap().rate.to_array()
}

#[test]
fn a_camera_info_replaces_the_focal_length_of_the_slip() {
    let (robot, mut plain) = setup();
    let k = robot.intrinsics;
    let (w, h) = (k.width, k.height);
    let rate0 = slip_of_shift(&robot, &mut plain, w, h);
    // The known shift at the configured focal length (small angle).
    let expected = SHIFT_PX / (k.fx * DT);
    assert!(
        (rate0[0].abs() - expected).abs() < 0.1 * expected,
        "{rate0:?} against {expected}"
    );

    let (_, mut core) = setup();
    let fx = 1.6 * k.fx;
    let info = camera_info(w as u32, h as u32, fx, fx, k.cx + 3.0, k.cy - 2.0);
    assert_eq!(core.on_camera_info(&info), Ok(true), "first: said");
    assert_eq!(
        core.on_camera_info(&info),
        Ok(false),
        "same: not said again"
    );
    let c = core.camera_info().unwrap();
    assert_eq!((c.fx, c.fy, c.cx, c.cy), (fx, fx, k.cx + 3.0, k.cy - 2.0));
    assert_eq!((c.width, c.height), (w, h));
    let rate1 = slip_of_shift(&robot, &mut core, w, h);
    for i in 0..2 {
        assert!(
            (rate1[i] - rate0[i] * k.fx / fx).abs() <= 1e-9 * rate0[i].abs().max(1e-9),
            "{rate1:?} against {rate0:?} · {}",
            k.fx / fx
        );
    }
    assert!((rate1[0].abs() - SHIFT_PX / (fx * DT)).abs() < 0.1 * SHIFT_PX / (fx * DT));
    assert!(!core.tick(2.0).faults.contains("camera_info"));
    // Another K: said again.
    let info2 = camera_info(w as u32, h as u32, 2.0 * k.fx, 2.0 * k.fx, k.cx, k.cy);
    assert_eq!(core.on_camera_info(&info2), Ok(true));
    assert_eq!(core.camera_info().unwrap().fx, 2.0 * k.fx);
}

#[test]
fn a_camera_info_of_another_size_is_a_fault_and_keeps_the_intrinsics_in_force() {
    let (robot, mut core) = setup();
    let k = robot.intrinsics;
    let (w, h) = (k.width as u32, k.height as u32);
    core.on_image(&shifted(1.0, k.width, k.height, 0.0))
        .unwrap();
    // Unlike the images: the configured intrinsics stay.
    let small = camera_info(w / 2, h / 2, k.fx / 2.0, k.fx / 2.0, k.cx / 2.0, k.cy / 2.0);
    let e = core.on_camera_info(&small).unwrap_err();
    assert!(e.contains("the images are"), "{e}");
    assert!(core.faults().contains(NodeFaults::CAMERA_INFO_MISMATCH));
    assert_eq!(core.camera_info(), None);
    let f = core
        .on_image(&shifted(1.1, k.width, k.height, 0.0))
        .unwrap();
    assert_eq!(f.camera, None);
    let out = core.tick(1.1);
    assert!(
        out.faults.contains("camera_info_mismatch"),
        "{}",
        out.faults
    );
    assert!(
        core.tick(1.2).faults.contains("camera_info_mismatch"),
        "held"
    );
    // A usable one clears it and is used; a later mismatched one keeps it.
    let good = camera_info(w, h, 1.2 * k.fx, 1.2 * k.fx, k.cx, k.cy);
    assert_eq!(core.on_camera_info(&good), Ok(true));
    assert!(!core.tick(1.3).faults.contains("camera_info_mismatch"));
    assert!(core.on_camera_info(&small).is_err());
    assert_eq!(core.camera_info().unwrap().fx, 1.2 * k.fx);
    assert!(core.tick(1.4).faults.contains("camera_info_mismatch"));
    let f = core
        .on_image(&shifted(1.5, k.width, k.height, 0.0))
        .unwrap();
    assert_eq!(f.camera.unwrap().fx, 1.2 * k.fx);
    // Images changing size under a camera info: back to the configured intrinsics (scaled
    // to the images' width, as without a camera info).
    assert_eq!(core.on_camera_info(&good), Ok(false));
    let f = core
        .on_image(&shifted(1.6, k.width / 2, k.height / 2, 0.0))
        .unwrap();
    assert_eq!(f.camera, None);
    assert_eq!(core.camera_info(), None);
    assert!(core.tick(1.6).faults.contains("camera_info_mismatch"));
    // A camera info before any image is used until the images disagree.
    let (_, mut fresh) = setup();
    assert_eq!(fresh.on_camera_info(&small), Ok(true));
    fresh
        .on_image(&shifted(1.0, k.width, k.height, 0.0))
        .unwrap();
    assert_eq!(fresh.camera_info(), None);
    assert!(fresh.faults().contains(NodeFaults::CAMERA_INFO_MISMATCH));
}

#[test]
fn non_finite_or_non_positive_k_and_outside_principal_points_are_faults() {
    let (robot, mut core) = setup();
    let k = robot.intrinsics;
    let (w, h) = (k.width as u32, k.height as u32);
    let (fx, cx, cy) = (k.fx, k.cx, k.cy);
    let bad = [
        camera_info(w, h, f64::NAN, fx, cx, cy),
        camera_info(w, h, fx, f64::NAN, cx, cy),
        camera_info(w, h, 0.0, fx, cx, cy),
        camera_info(w, h, fx, 0.0, cx, cy),
        camera_info(w, h, -fx, fx, cx, cy),
        camera_info(w, h, f64::INFINITY, fx, cx, cy),
        camera_info(w, h, fx, fx, f64::NAN, cy),
        camera_info(w, h, fx, fx, cx, f64::NEG_INFINITY),
        camera_info(w, h, fx, fx, -1.0, cy),
        camera_info(w, h, fx, fx, w as f64, cy),
        camera_info(w, h, fx, fx, cx, h as f64 + 10.0),
        camera_info(0, h, fx, fx, cx, cy),
        camera_info(w, 0, fx, fx, cx, cy),
        CameraInfo::default(),
    ];
    for (i, m) in bad.iter().enumerate() {
        assert!(core.on_camera_info(m).is_err(), "{i}");
        assert_eq!(core.camera_info(), None, "{i}");
        let out = core.tick(1.0 + i as f64);
        assert!(
            out.faults.contains("camera_info_mismatch"),
            "{i}: {}",
            out.faults
        );
        assert_eq!(
            out.diagnostics[17] as u64 & NodeFaults::CAMERA_INFO_MISMATCH.0 as u64,
            NodeFaults::CAMERA_INFO_MISMATCH.0 as u64
        );
    }
    // The edges of the image are inside.
    let edge = camera_info(w, h, fx, fx, -0.5, h as f64 - 0.5);
    assert_eq!(core.on_camera_info(&edge), Ok(true));
    assert!(!core.tick(100.0).faults.contains("camera_info"));
}

#[test]
fn without_a_camera_info_the_configured_intrinsics_are_used_as_before() {
    let (robot, mut core) = setup();
    let k = robot.intrinsics;
    let rate = slip_of_shift(&robot, &mut core, k.width, k.height);
    assert_eq!(core.camera_info(), None);
    let out = core.tick(2.0);
    assert_eq!(out.diagnostics[17], 0.0, "no node fault: {}", out.faults);
    // The same frames straight through the estimator at the configured focal length.
    let est = |w: usize, h: usize, focal: f64| {
        let (a, b) = (shifted(0.0, w, h, 0.0), shifted(0.0, w, h, SHIFT_PX));
        let mut e = gazestab::flow::SlipEstimator::new(gazestab::flow::SlipConfig {
            downscale: 2,
            ..Default::default()
        })
        .unwrap();
        let a = gazestab::flow::GrayView::new(w, h, &a.data).unwrap();
        let b = gazestab::flow::GrayView::new(w, h, &b.data).unwrap();
        e.estimate(a, b, focal, DT).unwrap().rate_rad_s
    };
    let close = |a: [f64; 2], b: [f64; 2]| {
        (0..2).all(|i| (a[i] - b[i]).abs() <= 1e-6 * b[i].abs().max(1e-6))
    };
    let direct = est(k.width, k.height, k.fx);
    assert!(close(rate, direct), "{rate:?} against {direct:?}");
    // Images of another width: the focal length scaled as before.
    let (w2, h2) = (k.width / 2, k.height / 2);
    let rate2 = slip_of_shift(&robot, &mut core, w2, h2);
    let direct2 = est(w2, h2, k.fx * w2 as f64 / k.width as f64);
    assert!(close(rate2, direct2), "{rate2:?} against {direct2:?}");
    assert_eq!(core.tick(3.0).diagnostics[17], 0.0);
}

/// Feeds `core` from `t0` for `seconds`: joint states and IMU at 100 Hz (the gyro constant
/// when `frozen`), slip at the camera rate, the joint states stopping after `encoders_until`;
/// a control tick 2 ms after each joint state's instant. Returns the `/diagnostics` arrays
/// with their tick times.
fn run_diag(
    robot: &Robot,
    core: &mut NodeCore,
    t0: f64,
    seconds: f64,
    frozen: bool,
    encoders_until: f64,
) -> Vec<(f64, DiagnosticArray)> {
    let frame = 1.0 / robot.camera_rate_hz;
    let mut next_frame = t0;
    let mut out = Vec::new();
    let n = (seconds * 100.0).round() as usize;
    for k in 0..n {
        let t = t0 + 0.01 * k as f64;
        if t < encoders_until {
            core.on_joint_state(&joints(robot, t, 0.2));
        }
        let z = if frozen {
            0.25
        } else {
            0.25 + 0.01 * (7.0 * t).sin()
        };
        core.on_imu(&imu(t, z));
        while next_frame <= t + 1e-9 {
            core.push_slip(SlipSample {
                t_prev: next_frame - frame,
                t_next: next_frame,
                rate: ImageRate::new(0.01 * (3.0 * next_frame).sin(), 0.0),
                confidence: 1.0,
                window_mean: None,
            });
            next_frame += frame;
        }
        let tt = t + 0.002;
        core.tick(tt);
        if let Some(a) = core.ros_diagnostics(tt) {
            out.push((tt, a));
        }
    }
    out
}

fn status<'a>(a: &'a DiagnosticArray, name: &str) -> &'a DiagnosticStatus {
    a.status
        .iter()
        .find(|s| s.name == name)
        .unwrap_or_else(|| panic!("no status {name:?} in {a:#?}"))
}

fn print_statuses(a: &DiagnosticArray) {
    for s in &a.status {
        let values: Vec<String> = s
            .values
            .iter()
            .map(|kv| format!("{}={}", kv.key, kv.value))
            .collect();
        eprintln!(
            "[{}] {} ({}): {} | {}",
            ["OK", "WARN", "ERROR", "STALE"][s.level.min(3) as usize],
            s.name,
            s.hardware_id,
            s.message,
            values.join(" ")
        );
    }
}

fn rate(s: &DiagnosticStatus, key: &str) -> f64 {
    s.value(key)
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("{key} in {s:?}"))
}

#[test]
fn ros_diagnostics_healthy_inputs_are_ok_with_the_fed_rates() {
    let (robot, mut core) = setup();
    let arrays = run_diag(&robot, &mut core, 20.0, 3.0, false, f64::INFINITY);
    assert_eq!(arrays.len(), 2, "1 Hz over 3 s of ticks");
    let (_, a) = arrays.last().unwrap();
    print_statuses(a);
    assert_eq!(a.status.len(), 4);
    assert_eq!(a.header.stamp.sec, 22);
    for s in &a.status {
        assert_eq!(s.level, DiagnosticStatus::OK, "{s:?}");
        assert_eq!(s.message, "ok");
        assert_eq!(s.hardware_id, robot.name);
        assert_eq!(s.value("faults"), Some("none"), "{s:?}");
    }
    let enc = status(a, "gazestab: encoders");
    assert!((rate(enc, "rate_hz") - 100.0).abs() < 2.0, "{enc:?}");
    assert!((rate(enc, "age_mean_ms") - 2.0).abs() < 0.1, "{enc:?}");
    let gyro = status(a, "gazestab: gyro / VOR");
    assert!((rate(gyro, "rate_hz") - 100.0).abs() < 2.0, "{gyro:?}");
    assert!(rate(gyro, "exafference_rms_rad_s").is_finite());
    // The paper's `reafference` does not calibrate online: reported as such, estimates zero.
    assert_eq!(gyro.value("calibration"), Some("off"), "{gyro:?}");
    assert_eq!(rate(gyro, "gyro_bias_x_rad_s"), 0.0, "{gyro:?}");
    let slip = status(a, "gazestab: slip / OKR");
    assert_eq!(rate(slip, "camera_time_offset_s"), 0.0, "{slip:?}");
    let cam = robot.camera_rate_hz;
    assert!(
        (rate(slip, "rate_hz") - cam).abs() < 0.05 * cam + 1.0,
        "{slip:?}"
    );
    let gaze = status(a, "gazestab: gaze / IK");
    assert!(
        (rate(gaze, "control_rate_hz") - 100.0).abs() < 2.0,
        "{gaze:?}"
    );
}

#[test]
fn ros_diagnostics_report_the_online_calibration_of_reafference_full() {
    let robot = Robot::load("armar3").unwrap();
    let mut core = NodeCore::new(
        &robot,
        "reafference-full".parse().unwrap(),
        &NodeConfig::default(),
        0,
    )
    .unwrap();
    let arrays = run_diag(&robot, &mut core, 20.0, 3.0, false, f64::INFINITY);
    let (_, a) = arrays.last().unwrap();
    print_statuses(a);
    let gyro = status(a, "gazestab: gyro / VOR");
    let cal = gyro.value("calibration").unwrap();
    assert!(
        ["learning", "exafference", "frozen", "model_mismatch"].contains(&cal),
        "reafference-full calibrates online by default: {gyro:?}"
    );
    for axis in ["x", "y", "z"] {
        let b = rate(gyro, &format!("gyro_bias_{axis}_rad_s"));
        assert!(
            b.is_finite() && b.abs() <= 0.02,
            "bounded bias {axis}: {gyro:?}"
        );
    }
    assert!(rate(gyro, "gyro_time_offset_s").is_finite());
    let m = rate(gyro, "gyro_rate_mismatch");
    assert!(m.is_finite() && m >= 0.0, "{gyro:?}");
}

#[test]
fn ros_diagnostics_frozen_gyro_turns_the_vor_status_to_error() {
    let (robot, mut core) = setup();
    let arrays = run_diag(&robot, &mut core, 20.0, 2.5, true, f64::INFINITY);
    let (_, a) = arrays.last().unwrap();
    print_statuses(a);
    let gyro = status(a, "gazestab: gyro / VOR");
    assert_eq!(gyro.level, DiagnosticStatus::ERROR, "{gyro:?}");
    assert!(gyro.message.contains("gyro_frozen"), "{gyro:?}");
    assert!(gyro.value("faults").unwrap().contains("gyro_frozen"));
    assert_eq!(status(a, "gazestab: encoders").level, DiagnosticStatus::OK);
}

#[test]
fn ros_diagnostics_stale_encoders_are_an_error_everywhere() {
    let (robot, mut core) = setup();
    let arrays = run_diag(&robot, &mut core, 20.0, 3.5, false, 21.5);
    let (_, a) = arrays.last().unwrap();
    print_statuses(a);
    for s in &a.status {
        assert_eq!(s.level, DiagnosticStatus::ERROR, "{s:?}");
        assert!(s.message.starts_with("encoder_stale"), "{s:?}");
    }
    let enc = status(a, "gazestab: encoders");
    assert!(enc.value("faults").unwrap().contains("encoder_stale"));
    assert_eq!(rate(enc, "rate_hz"), 0.0);
    // The period in which they stopped: the first half healthy, then off.
    let (_, b) = &arrays[0];
    assert_eq!(status(b, "gazestab: encoders").level, DiagnosticStatus::OK);
}

#[test]
fn ros_diagnostics_come_at_the_configured_rate_not_every_tick() {
    let robot = Robot::load("armar3").unwrap();
    let config = NodeConfig::parse("diagnostics_rate_hz = 5.0").unwrap();
    let mut core = NodeCore::new(&robot, "reafference".parse().unwrap(), &config, 0).unwrap();
    let arrays = run_diag(&robot, &mut core, 20.0, 2.0, false, f64::INFINITY);
    assert_eq!(arrays.len(), 9, "200 ticks, the first at 20.002: 5 Hz");
    for w in arrays.windows(2) {
        assert!(
            ((w[1].0 - w[0].0) - 0.2).abs() < 1e-6,
            "{} {}",
            w[0].0,
            w[1].0
        );
    }
    // Default 1 Hz; outside 1–10 Hz an error naming the key.
    assert_eq!(NodeConfig::default().diagnostics_rate_hz, 1.0);
    assert_eq!(NodeConfig::default().topics.ros_diagnostics, "/diagnostics");
    for bad in ["0.5", "20.0", "nan"] {
        let e = NodeConfig::parse(&format!("diagnostics_rate_hz = {bad}"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("diagnostics_rate_hz"), "{e}");
    }
    let e = NodeConfig::parse("[topics]\nros_diagnostics = \"diagnostics\"")
        .unwrap_err()
        .to_string();
    assert!(e.contains("topics.ros_diagnostics"), "{e}");
}

#[test]
fn ros_diagnostics_survive_bad_and_backward_times() {
    let (robot, mut core) = setup();
    assert!(
        core.ros_diagnostics(10.0).is_none(),
        "nothing before a tick"
    );
    for t in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY, -5.0] {
        core.tick(t);
        assert!(core.ros_diagnostics(t).is_none());
    }
    // The tick at −5 s began a period: at 30 s it has long passed (one array at once, over
    // the 35 s since), then one a second later.
    let arrays = run_diag(&robot, &mut core, 30.0, 1.5, false, f64::INFINITY);
    assert_eq!(arrays.len(), 2);
    let enc = |a: &DiagnosticArray| {
        status(a, "gazestab: encoders")
            .value("period_s")
            .map(str::to_string)
    };
    assert_eq!(enc(&arrays[0].1).as_deref(), Some("35.002"));
    assert_eq!(enc(&arrays[1].1).as_deref(), Some("1.000"));
    // The clock jumps back: a new period starts there, no array until it has passed.
    let arrays = run_diag(&robot, &mut core, 5.0, 0.5, false, f64::INFINITY);
    assert!(arrays.is_empty(), "{arrays:?}");
    assert!(core.ros_diagnostics(f64::NAN).is_none());
}

/// A head configuration's `[calibration]` (as `gazestab calibrate` writes it) corrects the
/// node's raw samples, as `run --controller-head` does in the simulation.
#[test]
fn the_heads_calibration_corrects_the_raw_samples() {
    let mut robot = Robot::load("armar3").unwrap();
    robot.calibration.gyro_bias = nalgebra::Vector3::new(0.0, 0.0, 0.05);
    robot.calibration.gyro_scale = nalgebra::Vector3::new(1.0, 1.0, 1.25);
    robot.calibration.encoder_offsets = vec![("Neck_3_Yaw".to_string(), 0.01)];
    let mut core = NodeCore::new(
        &robot,
        "reafference".parse().unwrap(),
        &NodeConfig::default(),
        0,
    )
    .unwrap();
    assert!(core.applies_calibration());
    let mut out = None;
    for k in 0..10 {
        let t = 5.0 + 0.01 * k as f64;
        core.on_joint_state(&joints(&robot, t, 0.2));
        core.on_imu(&imu(t, 0.30));
        out = Some(core.tick(t + 0.002));
    }
    let out = out.unwrap();
    // (0.30 − 0.05) / 1.25 = 0.2 rad/s about z.
    assert!(
        (out.diagnostics[3] - 0.2).abs() < 1e-12,
        "gyro afference z: {:?}",
        &out.diagnostics[1..4]
    );
    let neck = robot.joint_index_of("Neck_3_Yaw");
    assert!((core.joint_positions()[neck] + 0.01).abs() < 1e-15);
    // Without a [calibration] nothing changes.
    let (robot, core) = setup();
    assert!(!core.applies_calibration() && robot.calibration.is_identity());
    assert!(robot.calibration.summary().contains("identity"));
}
