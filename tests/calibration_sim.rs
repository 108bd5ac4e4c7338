//! Offline calibration on simulated recordings (issue #20): each parameter recovered within
//! its tolerance, a motion that cannot excite a parameter reported as such, a recording with
//! a fault handled. Short runs with the geometric camera (seconds).

use gazestab::calibration::{recording_from_log, run_geometric, truth, with_calibration_motion};
use gazestab::control::Method;
use gazestab::robot::Robot;
use gazestab::sim::Scenario;
use gazestab_core::calibration::pipeline::{calibrate, Calibration, Options};

/// The built-in `miscalibrated` scenario's errors without its platform sway (an unmeasured
/// motion during the recording biases the time offsets by a few ms: docs/calibration.md),
/// plus `extra` TOML.
fn scenario(extra: &str) -> Scenario {
    let text = include_str!("../scenarios/miscalibrated.toml").replace(
        "sinusoid = { amplitude = 0.03, frequency_hz = 0.31 }",
        "sinusoid = { amplitude = 0.0, frequency_hz = 0.31 }",
    );
    Scenario::parse(&format!("{text}\n{extra}"), "<test miscalibrated>", None).unwrap()
}

fn record(robot: &Robot, s: &Scenario, motion_s: Option<f64>) -> Calibration {
    let s = match motion_s {
        Some(d) => with_calibration_motion(robot, s, d).unwrap().0,
        None => s.clone(),
    };
    let log = run_geometric(robot, robot, &s, Method::None).unwrap();
    calibrate(robot, &recording_from_log(&log, robot), &Options::default()).unwrap()
}

fn assert_recovered(c: &Calibration, s: &Scenario, robot: &Robot) {
    let t = truth(robot, s).unwrap();
    let e = &c.calibration;
    let p = |n: &str| c.parameters.iter().find(|p| p.name == n).unwrap().clone();
    for n in [
        "imu_rotation_deg",
        "gyro_time_offset_s",
        "camera_time_offset_s",
        "focal_length_factor",
        "camera_roll_deg",
        "gyro_scale[0]",
        "gyro_scale[1]",
    ] {
        assert!(p(n).determined, "{n}: {:?}", p(n));
    }
    let rot = e.imu_rotation.angle_to(&t.imu_rotation).to_degrees();
    assert!(rot < 0.5, "IMU rotation off by {rot}°");
    let dg = (e.gyro_time_offset_s - t.gyro_time_offset_s).abs();
    assert!(dg < 0.002, "gyro time offset off by {dg} s");
    let dc = (e.camera_time_offset_s - t.camera_time_offset_s).abs();
    assert!(dc < 0.002, "camera time offset off by {dc} s");
    let df = (e.focal_length_factor / t.focal_length_factor - 1.0).abs();
    assert!(df < 0.01, "focal length off by {:.2} %", 100.0 * df);
    let dr = (e.camera_roll_rad - t.camera_roll_rad).abs().to_degrees();
    assert!(dr < 0.5, "roll off by {dr}°");
    for i in 0..2 {
        let ds = (e.gyro_scale[i] - t.gyro_scale[i]).abs();
        assert!(ds < 0.01, "scale {i} off by {ds}");
    }
    for i in 0..3 {
        if p(&format!("gyro_bias[{i}]")).determined {
            let db = (e.gyro_bias[i] - t.gyro_bias[i]).abs();
            assert!(db < 1e-3, "bias {i} off by {db} rad/s");
        }
    }
    assert!(c.gyro_residual_after < 0.6 * c.gyro_residual_before);
    assert!(c.slip_residual_after < 0.5 * c.slip_residual_before);
}

#[test]
fn the_calibration_motion_recovers_every_parameter() {
    let robot = Robot::load("armar3").unwrap();
    let s = scenario("");
    let c = record(&robot, &s, Some(12.0));
    assert_recovered(&c, &s, &robot);
}

#[test]
fn the_hip_alone_does_not_excite_the_imu_rotation_and_says_so() {
    // Self Robot's hip yaw turns the head about one axis: the mounting rotation and the
    // scales of the other axes are not observable.
    let robot = Robot::load("armar3").unwrap();
    let mut s = scenario("");
    s.duration_s = 12.0;
    let c = record(&robot, &s, None);
    let rot = c
        .parameters
        .iter()
        .find(|p| p.name == "imu_rotation_deg")
        .unwrap();
    assert!(!rot.determined && !rot.note.is_empty(), "{rot:?}");
    assert!(
        c.calibration.imu_rotation.angle() == 0.0,
        "an undetermined rotation is not written"
    );
    let scales = c
        .parameters
        .iter()
        .filter(|p| p.name.starts_with("gyro_scale"));
    assert!(
        scales.filter(|p| !p.determined).count() >= 2,
        "{:#?}",
        c.parameters
    );
}

#[test]
fn a_faulty_stretch_is_left_out_and_said() {
    let robot = Robot::load("armar3").unwrap();
    let s = scenario("[[fault]]\nkind = \"gyro_spikes\"\nstart_s = 5.0\nduration_s = 1.0\n");
    let c = record(&robot, &s, Some(12.0));
    assert!(!c.excluded_gyro.is_empty(), "{:?}", c.notes);
    // (The controller also flags its first ticks, before the first samples arrive.)
    let gyro = &c.excluded_gyro;
    assert!(gyro.iter().any(|&(a, b)| a <= 5.0 && b >= 6.0), "{gyro:?}");
    // A gyro fault leaves the slip's samples there in.
    let slip = &c.excluded_slip;
    assert!(!slip.iter().any(|&(a, b)| a <= 5.5 && b >= 5.5), "{slip:?}");
    assert!(
        c.notes.iter().any(|n| n.contains("gyro: left out")),
        "{:?}",
        c.notes
    );
    assert!(c.excluded_samples.0 >= 100);
    assert_recovered(&c, &s, &robot);
}
