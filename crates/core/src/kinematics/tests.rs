use super::*;
use crate::model::Model;
use crate::rng::Rng;
use crate::robot::Robot;
use nalgebra::{Matrix6xX, UnitQuaternion, Vector3};

fn armar3() -> Robot {
    Robot::load("armar3").expect("built-in armar3 loads")
}

/// A head unlike ARMAR-III: tilted axes, offsets with rotations, a prismatic neck lift and a
/// branch (a second camera arm and an ear link).
pub(crate) const OTHER_HEAD: &str = r#"<robot name="other">
  <link name="base"/><link name="torso"/><link name="lift"/><link name="skull"/>
  <link name="ear"/><link name="eyeball"/><link name="cam"/><link name="arm"/>
  <joint name="waist" type="continuous"><parent link="base"/><child link="torso"/>
    <origin xyz="0.1 -0.05 0.7" rpy="0.1 -0.2 0.3"/><axis xyz="0.1 0.2 1"/></joint>
  <joint name="lift_z" type="prismatic"><parent link="torso"/><child link="lift"/>
    <origin xyz="0 0.02 0.3" rpy="0 0 0.5"/><axis xyz="0 0.3 1"/>
    <limit lower="-0.1" upper="0.2" velocity="0.5" effort="1"/></joint>
  <joint name="nod" type="revolute"><parent link="lift"/><child link="skull"/>
    <origin xyz="0.03 0 0.15" rpy="0.2 0 0"/><axis xyz="0 1 0.2"/>
    <limit lower="-1" upper="1" velocity="2" effort="1"/></joint>
  <joint name="ear_fixed" type="fixed"><parent link="skull"/><child link="ear"/>
    <origin xyz="0 0.08 0.05" rpy="0.3 0.4 0.5"/></joint>
  <joint name="eye_yaw" type="revolute"><parent link="skull"/><child link="eyeball"/>
    <origin xyz="0.09 0.03 0.02" rpy="0 0.1 -0.2"/><axis xyz="-0.1 0 1"/>
    <limit lower="-0.7" upper="0.7" velocity="4" effort="1"/></joint>
  <joint name="cam_fixed" type="fixed"><parent link="eyeball"/><child link="cam"/>
    <origin xyz="0.015 0 0" rpy="-1.5707963 0 -1.5707963"/></joint>
  <joint name="arm_roll" type="revolute"><parent link="torso"/><child link="arm"/>
    <origin xyz="0 0.2 0.1" rpy="0 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-2" upper="2" velocity="1" effort="1"/></joint>
</robot>"#;

fn random_q(model: &Model, rng: &mut Rng) -> Vec<f64> {
    (0..model.nq())
        .map(|i| {
            let (lo, hi) = model.q_limits(i);
            if lo.is_finite() {
                rng.range(lo, hi)
            } else {
                rng.range(-3.0, 3.0)
            }
        })
        .collect()
}

/// Rotation vector of `a · b⁻¹` (≈ ω·2h for poses at q ± h), from the quaternion's
/// imaginary part, which keeps full precision for tiny angles (unlike `acos` of the trace).
fn rotation_difference(a: &UnitQuaternion<f64>, b: &UnitQuaternion<f64>) -> Vector3<f64> {
    let d = a * b.inverse();
    let sign = if d.w < 0.0 { -1.0 } else { 1.0 };
    d.imag() * 2.0 * sign
}

/// Jacobian columns vs central finite differences of forward kinematics, and link
/// velocities vs J·q̇, for every link on 100 random configurations.
fn check_against_finite_differences(model: &Model) {
    let mut rng = Rng::new(42);
    let mut data = Data::new(model);
    let mut plus = Data::new(model);
    let mut minus = Data::new(model);
    let mut jac = Matrix6xX::zeros(model.nq());
    let h = 1e-6;
    let mut worst: f64 = 0.0;
    for _ in 0..100 {
        let q = random_q(model, &mut rng);
        let qd: Vec<f64> = (0..model.nq()).map(|_| rng.range(-1.0, 1.0)).collect();
        forward_velocities(model, &mut data, &q, &qd).unwrap();
        for link in 0..model.links.len() {
            link_jacobian(model, &data, link, &mut jac).unwrap();
            for i in 0..model.nq() {
                let mut qp = q.clone();
                let mut qm = q.clone();
                qp[i] += h;
                qm[i] -= h;
                forward_kinematics(model, &mut plus, &qp).unwrap();
                forward_kinematics(model, &mut minus, &qm).unwrap();
                let dp = (plus.link_pose[link].translation.vector
                    - minus.link_pose[link].translation.vector)
                    / (2.0 * h);
                let dw = rotation_difference(
                    &plus.link_pose[link].rotation,
                    &minus.link_pose[link].rotation,
                ) / (2.0 * h);
                let col = jac.column(i);
                for k in 0..3 {
                    worst = worst
                        .max((col[k] - dp[k]).abs())
                        .max((col[k + 3] - dw[k]).abs());
                }
            }
            let twist = &jac * nalgebra::DVector::from_column_slice(&qd);
            let v = data.link_linear_velocity[link];
            let w = data.link_angular_velocity[link];
            for k in 0..3 {
                assert!(
                    (twist[k] - v[k]).abs() < 1e-12,
                    "link {link}: v {v:?} vs J q̇ {twist:?}"
                );
                assert!(
                    (twist[k + 3] - w[k]).abs() < 1e-12,
                    "link {link}: ω {w:?} vs J q̇ {twist:?}"
                );
            }
        }
    }
    assert!(
        worst < 1e-7,
        "largest Jacobian vs finite-difference error {worst:e}"
    );
}

#[test]
fn armar3_zero_pose_matches_the_spec_table() {
    let robot = armar3();
    let m = &robot.model;
    let data = Data::new(m);
    let at = |name: &str| {
        data.link_pose[m.link_index(name).unwrap()]
            .translation
            .vector
    };
    let close = |a: Vector3<f64>, b: [f64; 3]| (a - Vector3::from(b)).norm() < 1e-12;
    assert!(close(at("EyeLeftCam_optical"), [0.243, 0.0465, 1.6675]));
    assert!(close(at("EyeRightCam_optical"), [0.243, -0.0465, 1.6675]));
    assert!(close(at("HeadIMU"), [0.123, 0.0, 1.6775]));
    // The eye-tilt axis passes through the Eyes link origin.
    assert!(close(at("Eyes"), [0.223, 0.0, 1.6675]));
    // Optical frame: z forward (world x), x right (world −y), y down (world −z).
    let r = data.link_pose[robot.camera_link].rotation;
    assert!((r * Vector3::z() - Vector3::x()).norm() < 1e-12);
    assert!((r * Vector3::x() + Vector3::y()).norm() < 1e-12);
    assert!((r * Vector3::y() + Vector3::z()).norm() < 1e-12);
}

#[test]
fn armar3_joint_directions_match_the_spec() {
    // + Hip_Yaw turns left, + Neck_3_Yaw and + Eye_Left look right, + Cameras looks up,
    // + Neck_1_Pitch nods down: check the gaze direction moves that way.
    let robot = armar3();
    let m = &robot.model;
    let mut data = Data::new(m);
    let gaze = |data: &Data| data.link_pose[robot.camera_link].rotation * Vector3::z();
    for (joint, expect) in [
        ("Hip_Yaw", Vector3::y()),
        ("Neck_3_Yaw", -Vector3::y()),
        ("Eye_Left", -Vector3::y()),
        ("Cameras", Vector3::z()),
        ("Head_Tilt", Vector3::z()),
        ("Neck_1_Pitch", -Vector3::z()),
    ] {
        let mut q = vec![0.0; m.nq()];
        q[m.q_index(joint).unwrap()] = 0.05;
        forward_kinematics(m, &mut data, &q).unwrap();
        let g = gaze(&data);
        assert!(g.dot(&expect) > 0.04, "{joint}: gaze {g:?}");
    }
}

#[test]
fn armar3_jacobians_match_finite_differences() {
    check_against_finite_differences(&armar3().model);
}

#[test]
fn other_head_jacobians_match_finite_differences() {
    let model = Model::from_urdf_str(OTHER_HEAD, "other.urdf").unwrap();
    assert_eq!(model.nq(), 5);
    assert_eq!(model.links[0].name, "base");
    check_against_finite_differences(&model);
}

#[test]
fn prismatic_joint_translates_along_its_axis() {
    let model = Model::from_urdf_str(OTHER_HEAD, "other.urdf").unwrap();
    let mut data = Data::new(&model);
    let lift = model.link_index("lift").unwrap();
    let p0 = data.link_pose[lift].translation.vector;
    let mut q = vec![0.0; model.nq()];
    q[model.q_index("lift_z").unwrap()] = 0.1;
    forward_kinematics(&model, &mut data, &q).unwrap();
    let moved = data.link_pose[lift].translation.vector - p0;
    assert!((moved.norm() - 0.1).abs() < 1e-12);
    let axis_world = data.joint_axis[model.joint_index("lift_z").unwrap()];
    assert!((moved.normalize() - axis_world).norm() < 1e-12);
}

#[test]
fn wrong_lengths_are_errors() {
    let model = armar3().model;
    let mut data = Data::new(&model);
    assert_eq!(
        forward_kinematics(&model, &mut data, &[0.0; 3]),
        Err(KinematicsError::WrongLength {
            expected: 9,
            got: 3
        })
    );
    let mut jac = Matrix6xX::zeros(9);
    assert_eq!(
        link_jacobian(&model, &data, 999, &mut jac),
        Err(KinematicsError::NoSuchLink(999))
    );
}
