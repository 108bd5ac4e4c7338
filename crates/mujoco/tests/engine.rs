//! The MuJoCo engine against our own kinematics and the built-in backend (only with the
//! `engine` feature and libmujoco: `cargo test --release -p gazestab-mujoco --features engine`).
#![cfg(feature = "engine")]

use gazestab_core::control::Method;
use gazestab_core::kinematics::{forward_velocities, Data};
use gazestab_core::robot::Robot;
use gazestab_mujoco::backend::{load, site_pose, MujocoBackend};
use gazestab_sim::experiment::{run, run_backend, GeometricCamera};
use gazestab_sim::faults::Faulty;
use gazestab_sim::Scenario;
use mujoco_rs::prelude::*;
use nalgebra::Vector3;

/// A deterministic pseudo-random stream in [−1, 1).
fn stream(seed: u64) -> impl FnMut() -> f64 {
    let mut s = seed;
    move || {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((s >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }
}

#[test]
fn mujoco_poses_and_gyro_match_our_kinematics_at_random_states() {
    let robot = Robot::load("armar3").unwrap();
    let scenario = Scenario::load("self-robot").unwrap();
    let l = load(&robot, &scenario).unwrap();
    let mut data = MjData::new(l.model.clone());
    let mut ours = Data::new(&robot.model);
    let mut r = stream(19);
    for _ in 0..20 {
        let q: Vec<f64> = (0..robot.nq()).map(|_| 0.5 * r()).collect();
        let qd: Vec<f64> = (0..robot.nq()).map(|_| 2.0 * r()).collect();
        for qi in 0..robot.nq() {
            data.qpos_mut()[l.qpos[qi]] = q[qi];
            data.qvel_mut()[l.dof[qi]] = qd[qi];
        }
        data.forward();
        forward_velocities(&robot.model, &mut ours, &q, &qd).unwrap();
        let eye = site_pose(&data, l.eye_site);
        let want = ours.link_pose[robot.camera_link];
        assert!((eye.translation.vector - want.translation.vector).norm() < 1e-9);
        assert!(eye.rotation.angle_to(&want.rotation) < 1e-9);
        let imu = site_pose(&data, l.imu_site);
        let il = robot.imu_link;
        assert!((imu.translation.vector - ours.link_pose[il].translation.vector).norm() < 1e-9);
        // MuJoCo's gyro sensor (IMU site frame) against R_imuᵀ·ω_imu of our kinematics.
        let s = data.sensordata();
        let gyro = Vector3::new(s[l.gyro], s[l.gyro + 1], s[l.gyro + 2]);
        let want = ours.link_pose[il]
            .rotation
            .inverse_transform_vector(&ours.link_angular_velocity[il]);
        assert!((gyro - want).norm() < 1e-9, "{gyro} vs {want}");
    }
}

#[test]
fn closed_loop_on_mujoco_stabilizes_like_the_builtin_world() {
    let robot = Robot::load("armar3").unwrap();
    let mut scenario = Scenario::load("self-robot").unwrap();
    scenario.duration_s = 3.0;
    let index = |method: Method| -> (f64, f64) {
        let cam = GeometricCamera::new(robot.intrinsics);
        let b = MujocoBackend::new(&robot, &scenario, cam).unwrap();
        let b = Faulty::new(b, &scenario.faults, robot.eye_pan);
        let mj = run_backend(&robot, &scenario, method, scenario.controller, b, |_, _| {})
            .unwrap()
            .summary
            .stabilization_index_deg_s;
        let cam = GeometricCamera::new(robot.intrinsics);
        let builtin = run(
            &robot,
            &scenario,
            method,
            scenario.controller,
            cam,
            |_, _| {},
        )
        .unwrap()
        .summary
        .stabilization_index_deg_s;
        (mj, builtin)
    };
    let (none_mj, none_b) = index(Method::None);
    let (ik_mj, ik_b) = index(Method::Ik);
    eprintln!("self-robot 3 s geometric: none {none_mj:.3} (builtin {none_b:.3}), ik {ik_mj:.3} (builtin {ik_b:.3})");
    // The hip's perturbation reaches the eye through MuJoCo's position loop: without
    // stabilization the image moves as much as in the built-in world (the loop tracks at
    // 20 Hz bandwidth), and the IK removes most of it in both.
    assert!(
        (none_mj - none_b).abs() < 0.1 * none_b,
        "{none_mj} vs {none_b}"
    );
    assert!(ik_mj < 0.3 * none_mj, "{ik_mj} vs {none_mj}");
}

/// Mean and standard deviation of a gray image.
fn stats(img: &[u8]) -> (f64, f64) {
    let n = img.len() as f64;
    let mean = img.iter().map(|&p| p as f64).sum::<f64>() / n;
    let var = img.iter().map(|&p| (p as f64 - mean).powi(2)).sum::<f64>() / n;
    (mean, var.sqrt())
}

#[test]
fn mujoco_renders_the_kitchen_and_the_chessboard_like_the_builtin_renderer() {
    use gazestab_mujoco::camera::MujocoFrames;
    use gazestab_render::{Renderer, Scene, SceneState};
    use gazestab_sim::experiment::FrameSource;
    use gazestab_sim::World;
    let robot = Robot::load("armar3").unwrap();
    let scenario = Scenario::load("external-target").unwrap();
    let k = robot.intrinsics;
    let mut world = World::new(&robot, &scenario).unwrap();
    let view = world.view_at(0.0).unwrap();
    let mut frames = match MujocoFrames::new(&robot, &scenario) {
        Ok(f) => f,
        Err(e) => panic!("MuJoCo's renderer (EGL: libegl1 libegl-mesa0 libgl1-mesa-dri): {e}"),
    };
    let mut mj = vec![0u8; k.width * k.height];
    frames.render(&view, &mut mj).unwrap();
    let mut ours = vec![0u8; k.width * k.height];
    Renderer::new()
        .render(
            &Scene::kitchen(),
            &SceneState::default(),
            &k,
            &view.scene_from_camera(),
            &mut ours,
        )
        .unwrap();
    if let Ok(dir) = std::env::var("GAZESTAB_MUJOCO_FRAME_DIR") {
        let p = std::path::Path::new(&dir);
        gazestab_render::png::save_gray_png(&p.join("mujoco.png"), k.width, k.height, &mj).unwrap();
        gazestab_render::png::save_gray_png(&p.join("builtin.png"), k.width, k.height, &ours)
            .unwrap();
    }
    // The central window (eq. 9's) is the chessboard in both: strong contrast around a mean
    // between its squares' levels (0.92 and 0.08 of full scale).
    let window = |img: &[u8]| -> Vec<u8> {
        let (w, h) = (k.width, k.height);
        (h / 4..3 * h / 4)
            .flat_map(|y| img[y * w + w / 4..y * w + 3 * w / 4].to_vec())
            .collect()
    };
    let (m_mj, s_mj) = stats(&window(&mj));
    let (m_b, s_b) = stats(&window(&ours));
    eprintln!(
        "central window: MuJoCo mean {m_mj:.1} sd {s_mj:.1}; builtin mean {m_b:.1} sd {s_b:.1}"
    );
    assert!(s_mj > 40.0 && s_b > 40.0, "{s_mj} {s_b}");
    assert!((m_mj - m_b).abs() < 0.25 * m_b, "{m_mj} vs {m_b}");
    // The whole frame is textured (not one flat colour).
    assert!(stats(&mj).1 > 20.0);
}

#[test]
fn our_kinematics_from_mjcf_agree_with_mujoco_xpos_xquat_cvel() {
    use gazestab_mujoco::mjcf_model::model_from_mjcf;
    use nalgebra::{Matrix3, Quaternion, Rotation3, UnitQuaternion};
    let xml = include_str!("../../../tests/data/robots/mjhead/mjhead.xml");
    let ours_model = model_from_mjcf(xml, "mjhead.xml").unwrap();
    let model = std::sync::Arc::new(MjModel::from_xml_string(xml).unwrap());
    let mut data = MjData::new(model.clone());
    let mut ours = Data::new(&ours_model);
    let id = |k: MjtObjBase, n: &str| model.name_to_id(k, n).unwrap();
    let mut r = stream(7);
    let mut worst = 0.0f64;
    for _ in 0..25 {
        let q: Vec<f64> = (0..ours_model.nq()).map(|_| 0.5 * r()).collect();
        let qd: Vec<f64> = (0..ours_model.nq()).map(|_| 3.0 * r()).collect();
        for (qi, name) in ours_model.q_names().enumerate() {
            let j = id(MjtObjBase::mjOBJ_JOINT, name);
            data.qpos_mut()[model.jnt_qposadr()[j] as usize] = q[qi];
            data.qvel_mut()[model.jnt_dofadr()[j] as usize] = qd[qi];
        }
        data.forward();
        forward_velocities(&ours_model, &mut ours, &q, &qd).unwrap();
        for body in ["torso", "neck", "head", "eyes", "eye_left", "eye_right"] {
            let b = id(MjtObjBase::mjOBJ_BODY, body);
            let l = ours_model.link_index(body).unwrap();
            let pose = ours.link_pose[l];
            let p = data.xpos()[b];
            let xq = data.xquat()[b];
            let mq = UnitQuaternion::from_quaternion(Quaternion::new(xq[0], xq[1], xq[2], xq[3]));
            let dp = (pose.translation.vector - Vector3::new(p[0], p[1], p[2])).norm();
            let dr = pose.rotation.angle_to(&mq);
            // cvel: [ω; v] at the subtree centre of mass of the body's root, world frame.
            let cv = data.cvel()[b];
            let w = Vector3::new(cv[0], cv[1], cv[2]);
            let root = model.body_rootid()[b] as usize;
            let c = data.subtree_com()[root];
            let v_c = Vector3::new(cv[3], cv[4], cv[5]);
            let v_origin =
                v_c + w.cross(&(Vector3::new(p[0], p[1], p[2]) - Vector3::new(c[0], c[1], c[2])));
            let dw = (ours.link_angular_velocity[l] - w).norm();
            let dv = (ours.link_linear_velocity[l] - v_origin).norm();
            worst = worst.max(dp).max(dr).max(dw).max(dv);
            assert!(
                dp < 1e-9 && dr < 1e-9 && dw < 1e-9 && dv < 1e-9,
                "{body}: {dp} {dr} {dw} {dv}"
            );
        }
        // The cameras: MuJoCo's camera frame, and our optical frame = it rotated π about x.
        for cam in ["cam_left", "cam_right"] {
            let c = id(MjtObjBase::mjOBJ_CAMERA, cam);
            let m = data.cam_xmat()[c];
            let rot = Rotation3::from_matrix_unchecked(Matrix3::new(
                m[0], m[1], m[2], m[3], m[4], m[5], m[6], m[7], m[8],
            ));
            let ours_cam = ours.link_pose[ours_model.link_index(cam).unwrap()];
            assert!(
                ours_cam
                    .rotation
                    .angle_to(&UnitQuaternion::from_rotation_matrix(&rot))
                    < 1e-9
            );
            let p = data.cam_xpos()[c];
            assert!((ours_cam.translation.vector - Vector3::new(p[0], p[1], p[2])).norm() < 1e-9);
            let optical = ours.link_pose[ours_model.link_index(&format!("{cam}_optical")).unwrap()];
            // Optical z (forward) is MuJoCo's camera −z.
            let fwd = optical.rotation * Vector3::z();
            let mj_fwd = rot * -Vector3::z();
            assert!((fwd - mj_fwd).norm() < 1e-12);
        }
        // The gyro at the IMU site against R_imuᵀ·ω_imu.
        let g = model.sensor_adr()[id(MjtObjBase::mjOBJ_SENSOR, "head_gyro")] as usize;
        let s = data.sensordata();
        let imu = ours_model.link_index("imu").unwrap();
        let want = ours.link_pose[imu]
            .rotation
            .inverse_transform_vector(&ours.link_angular_velocity[imu]);
        assert!((Vector3::new(s[g], s[g + 1], s[g + 2]) - want).norm() < 1e-9);
    }
    eprintln!("largest difference over 25 random states: {worst:.2e}");
}

/// `gazestab sim --ros2 --backend mujoco`: the ROS 2 simulated robot on MuJoCo publishes what
/// it does on the built-in world (joint states at every tick, IMU samples at the gyro's rate,
/// images at the camera's), here without DDS.
#[test]
fn the_ros2_simulated_robot_runs_on_mujoco() {
    use gazestab_ros2::sim::{Images, SimRobot};
    let robot = Robot::load("armar3").unwrap();
    let mut scenario = Scenario::load("self-robot").unwrap();
    scenario.duration_s = 1.0;
    let mut sim = SimRobot::with_backend(&robot, &scenario, Images::Texture, |cam| {
        MujocoBackend::new(&robot, &scenario, cam)
            .map_err(|e| gazestab_ros2::SimError::Simulator(e.to_string()))
    })
    .unwrap();
    let zero = vec![0.0; robot.nq()];
    let (mut imu, mut images, mut ticks) = (Vec::new(), Vec::new(), 0);
    let hip = (0..robot.nq())
        .find(|&i| robot.joint_name(i) == "Hip_Yaw")
        .unwrap();
    let mut hip_moved = 0.0f64;
    while !sim.is_finished() {
        hip_moved = hip_moved.max(sim.encoders().q[hip].abs());
        sim.command(&zero).unwrap();
        sim.drain_imu(&mut imu);
        sim.drain_images(&mut images);
        ticks += 1;
    }
    assert!(
        (99..=101).contains(&ticks),
        "{ticks} ticks in 1 s at 100 Hz"
    );
    let rate = robot.imu_rate_hz;
    assert!(
        (imu.len() as f64 - rate).abs() <= 0.05 * rate + 2.0,
        "{} IMU samples in 1 s at {rate} Hz",
        imu.len()
    );
    assert!(imu.iter().all(|g| g.omega.iter().all(|w| w.is_finite())));
    let cam = robot.camera_rate_hz;
    assert!(
        (images.len() as f64 - cam).abs() <= 0.1 * cam + 2.0,
        "{} images in 1 s at {cam} Hz",
        images.len()
    );
    let pixels = robot.intrinsics.width * robot.intrinsics.height;
    assert!(images.iter().all(|(_, img)| img.len() == pixels));
    assert!(
        hip_moved > 0.05,
        "the hip follows the scenario: {hip_moved} rad"
    );
}
