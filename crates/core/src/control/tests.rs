//! Closed-loop tests of the controller on an ideal plant (actuators follow the command
//! exactly, sensors are exact or add white noise), against independent computations.

use super::*;
use crate::kinematics::{forward_velocities, Data};
use crate::rng::Rng;
use crate::robot::Robot;
use nalgebra::{Point3, Vector3};
use std::f64::consts::PI;

/// An ideal plant stepped at `dt_world`: controlled joints integrate the command, the hip
/// (or platform) follows a sinusoid exactly.
struct Plant {
    robot: Robot,
    data: Data,
    q: Vec<f64>,
    qd: Vec<f64>,
    t: f64,
    /// Servo time constant (s); 0 = ideal actuators (velocity = command).
    tau: f64,
}

impl Plant {
    fn new(robot: &Robot) -> Plant {
        Plant {
            robot: robot.clone(),
            data: Data::new(&robot.model),
            q: vec![0.0; robot.nq()],
            qd: vec![0.0; robot.nq()],
            t: 0.0,
            tau: 0.0,
        }
    }

    /// Advances by `dt` with `cmd`; `driven` joints follow `a·sin(2πft)`.
    fn step(&mut self, cmd: &[f64], dt: f64, driven: &[(usize, f64, f64)]) {
        self.t += dt;
        for (qi, v) in cmd.iter().enumerate() {
            if self.robot.joints[qi].controlled {
                let a = if self.tau > 0.0 {
                    1.0 - (-dt / self.tau).exp()
                } else {
                    1.0
                };
                self.qd[qi] += (v - self.qd[qi]) * a;
                self.q[qi] += self.qd[qi] * dt;
            }
        }
        for &(qi, a, f) in driven {
            let w = 2.0 * PI * f;
            self.q[qi] = a * (w * self.t).sin();
            self.qd[qi] = a * w * (w * self.t).cos();
        }
        forward_velocities(&self.robot.model, &mut self.data, &self.q, &self.qd).unwrap();
    }

    fn camera(&self) -> nalgebra::Isometry3<f64> {
        self.data.link_pose[self.robot.camera_link]
    }

    /// True gyro: IMU angular velocity in the IMU frame.
    fn gyro(&self) -> Vector3<f64> {
        let imu = self.robot.imu_link;
        self.data.link_pose[imu]
            .rotation
            .inverse_transform_vector(&self.data.link_angular_velocity[imu])
    }

    /// Normalised image coordinates of a world point.
    fn project(&self, p: &Vector3<f64>) -> [f64; 2] {
        let pc = self.camera().inverse_transform_point(&Point3::from(*p));
        [pc.x / pc.z, pc.y / pc.z]
    }
}

fn armar3() -> Robot {
    Robot::load("armar3").unwrap()
}

fn fixation_target(plant: &Plant, distance: f64) -> Vector3<f64> {
    let cam = plant.camera();
    cam.translation.vector + cam.rotation * Vector3::z() * distance
}

#[test]
fn ik_keeps_the_fixation_point_under_a_hip_sinusoid() {
    let robot = armar3();
    let config = ControllerConfig {
        dt: 0.001,
        ..ControllerConfig::default()
    };
    let mut ctl = Controller::new(&robot, config, Method::Ik).unwrap();
    let mut plant = Plant::new(&robot);
    let hip = robot.model.q_index("Hip_Yaw").unwrap();
    plant.step(&vec![0.0; robot.nq()], 0.0, &[(hip, 0.48, 0.125)]);
    let target = fixation_target(&plant, 2.0);
    ctl.set_target(target);
    let (mut worst_mm, mut worst_deg): (f64, f64) = (0.0, 0.0);
    let dt = 0.001;
    let mut cmd = vec![0.0; robot.nq()];
    for _ in 0..20_000 {
        ctl.set_encoders(EncoderSample {
            t: plant.t,
            q: &plant.q,
            qd: &plant.qd,
        });
        cmd.copy_from_slice(ctl.step(plant.t));
        assert!(!ctl.diagnostics().faults.contains(Faults::IK_FAILED));
        plant.step(&cmd, dt, &[(hip, 0.48, 0.125)]);
        let cam = plant.camera();
        let axis = cam.rotation * Vector3::z();
        let to_target = (target - cam.translation.vector).normalize();
        worst_deg = worst_deg.max(axis.angle(&to_target).to_degrees());
        let lambda = (target - cam.translation.vector).dot(&axis);
        let fixation = cam.translation.vector + axis * lambda;
        worst_mm = worst_mm.max((fixation - target).norm() * 1e3);
    }
    assert!(worst_mm < 1.0, "fixation point moved {worst_mm} mm");
    assert!(worst_deg < 0.05, "line of sight moved {worst_deg}°");
}

/// A closed loop: ideal plant at 1 kHz, controller and gyro at 100 Hz (gyro one sample
/// late), camera at 30 Hz with the slip delivered 25 ms after the second frame. The slip is
/// what a flow measures at the image centre: the displacement, between two frames, of the
/// static scene point seen at the centre in the first (on a plane at `scene_depth`), divided
/// by the frame interval.
struct Harness {
    plant: Plant,
    ctl: Controller,
    rng: Rng,
    gyro_sigma: f64,
    /// A constant gyro bias (rad/s, IMU frame).
    gyro_bias: Vector3<f64>,
    slip_sigma: f64,
    scene_depth: f64,
    /// Extra image motion of the scene (rad/s), e.g. a moving target.
    scene_rate: [f64; 2],
    last_frame: Option<(f64, nalgebra::Isometry3<f64>)>,
    pending: Vec<(f64, SlipSample)>,
    gyro_delayed: Option<GyroSample>,
    cmd: Vec<f64>,
    k: u64,
}

impl Harness {
    fn new(method: Method, config: ControllerConfig) -> Harness {
        let robot = armar3();
        let ctl = Controller::new(&robot, config, method).unwrap();
        let mut plant = Plant::new(&robot);
        plant.step(&vec![0.0; robot.nq()], 0.0, &[]);
        Harness {
            plant,
            ctl,
            rng: Rng::new(11),
            gyro_sigma: 0.0,
            gyro_bias: Vector3::zeros(),
            slip_sigma: 0.0,
            scene_depth: 2.0,
            scene_rate: [0.0; 2],
            last_frame: None,
            pending: Vec::new(),
            gyro_delayed: None,
            cmd: vec![0.0; robot.nq()],
            k: 0,
        }
    }

    fn capture(&mut self) {
        let t = self.plant.t;
        let cam = self.plant.camera();
        if let Some((t0, cam0)) = self.last_frame {
            let axis0 = cam0.rotation * Vector3::z();
            let point = cam0.translation.vector + axis0 * self.scene_depth;
            let p1 = self.plant.project(&point);
            let dt = t - t0;
            let rate = [
                p1[0] / dt + self.scene_rate[0] + self.rng.normal() * self.slip_sigma,
                p1[1] / dt + self.scene_rate[1] + self.rng.normal() * self.slip_sigma,
            ];
            self.pending.push((
                t + 0.025,
                SlipSample {
                    t_prev: t0,
                    t_next: t,
                    rate: rate.into(),
                    confidence: 1.0,
                    window_mean: None,
                },
            ));
        }
        self.last_frame = Some((t, cam));
    }

    /// Runs for `seconds`; `driven` joints follow sinusoids; `each` sees every control step.
    fn run(
        &mut self,
        seconds: f64,
        driven: &[(usize, f64, f64)],
        mut each: impl FnMut(&Plant, &Diagnostics),
    ) {
        let steps = (seconds * 1000.0).round() as u64;
        for _ in 0..steps {
            if self.k.is_multiple_of(10) {
                if let Some(g) = self.gyro_delayed.take() {
                    self.ctl.push_gyro(g);
                }
                let n = Vector3::new(self.rng.normal(), self.rng.normal(), self.rng.normal());
                self.gyro_delayed = Some(GyroSample {
                    t: self.plant.t,
                    omega: self.plant.gyro() + self.gyro_bias + n * self.gyro_sigma,
                });
                let now = self.plant.t;
                let mut i = 0;
                while i < self.pending.len() {
                    if self.pending[i].0 <= now + 1e-9 {
                        let s = self.pending.remove(i).1;
                        self.ctl.push_slip(s);
                    } else {
                        i += 1;
                    }
                }
                self.ctl.set_encoders(EncoderSample {
                    t: now,
                    q: &self.plant.q,
                    qd: &self.plant.qd,
                });
                self.cmd.copy_from_slice(self.ctl.step(now));
                each(&self.plant, self.ctl.diagnostics());
            }
            if self.k.is_multiple_of(100) || self.k % 100 == 33 || self.k % 100 == 67 {
                self.capture();
            }
            self.plant.step(&self.cmd, 0.001, driven);
            self.k += 1;
        }
    }
}

/// Self-motion only (hip sinusoid, IK active), exact forward model, noisy sensors with their
/// real delays: the reflexes' inputs (exafferences) stay at the sensor-noise level while the
/// afferences are large.
#[test]
fn reafference_cancels_pure_self_motion_down_to_sensor_noise() {
    let mut h = Harness::new(Method::Reafference, ControllerConfig::default());
    h.gyro_sigma = 0.002;
    h.slip_sigma = 0.002;
    let hip = h.plant.robot.model.q_index("Hip_Yaw").unwrap();
    let (mut g2, mut s2, mut ng, mut ns) = (0.0, 0.0, 0usize, 0usize);
    let (mut g_af, mut s_af): (f64, f64) = (0.0, 0.0);
    h.run(10.0, &[(hip, 0.48, 0.125)], |plant, d| {
        if plant.t < 0.5 {
            return;
        }
        if !d.faults.contains(Faults::GYRO_STALE) {
            g2 += d.gyro.exafference.norm_squared() / 3.0;
            g_af = g_af.max(d.gyro.afference.norm());
            ng += 1;
        }
        if !d.faults.contains(Faults::SLIP_STALE) {
            s2 += (d.slip.exafference.u.powi(2) + d.slip.exafference.v.powi(2)) / 2.0;
            s_af = s_af.max(d.slip.reafference.u.abs());
            ns += 1;
        }
    });
    let (rms_g, rms_s) = ((g2 / ng as f64).sqrt(), (s2 / ns as f64).sqrt());
    assert!(ng > 900 && ns > 900, "pathways must be active ({ng}, {ns})");
    assert!(
        g_af > 0.1,
        "the hip motion must reach the gyro ({g_af} rad/s)"
    );
    assert!(
        rms_g < 1.5 * h.gyro_sigma,
        "gyro exafference RMS {rms_g} vs noise {}",
        h.gyro_sigma
    );
    assert!(
        rms_s < 1.5 * h.slip_sigma,
        "slip exafference RMS {rms_s} vs noise {}",
        h.slip_sigma
    );
}

/// Online calibration in the closed loop (`reafference-full`, Self Robot's hip motion, noisy
/// sensors): a gyro bias is learned within 2e-4 rad/s in 10 s and taken out of the VOR's
/// input; with `online = false` it stays in.
#[test]
fn reafference_full_learns_the_gyro_bias_online() {
    let bias = Vector3::new(1.5e-3, -1e-3, 5e-4);
    let run = |online: Option<bool>| {
        let config = ControllerConfig {
            calibration: CalibrationConfig {
                online,
                ..CalibrationConfig::default()
            },
            ..ControllerConfig::default()
        };
        let mut h = Harness::new(Method::ReafferenceFull, config);
        h.gyro_sigma = 0.002;
        h.slip_sigma = 0.002;
        h.gyro_bias = bias;
        let hip = h.plant.robot.model.q_index("Hip_Yaw").unwrap();
        let (mut sum, mut n) = (Vector3::zeros(), 0.0);
        h.run(10.0, &[(hip, 0.48, 0.125)], |plant, d| {
            if plant.t > 7.0 && !d.faults.contains(Faults::GYRO_STALE) {
                sum += d.gyro.exafference;
                n += 1.0;
            }
        });
        (h.ctl.diagnostics().calibration, sum / n)
    };
    let (on, residual) = run(None);
    assert_eq!(on.status, CalibrationStatus::Learning);
    assert!((on.gyro_bias - bias).amax() < 2e-4, "{:?}", on.gyro_bias);
    assert!(residual.amax() < 3e-4, "VOR input mean {residual:?}");
    assert!(on.gyro_time_offset.abs() < 2e-3, "{}", on.gyro_time_offset);
    let (off, residual) = run(Some(false));
    assert_eq!(off.status, CalibrationStatus::Off);
    assert_eq!(off.gyro_bias, Vector3::zeros());
    assert!(
        (residual - bias).amax() < 3e-4,
        "VOR input mean {residual:?}"
    );
}

/// Without the IK the head turns with the hip, so the slip is large; its prediction must
/// still cancel it although it arrives ~60 ms late.
#[test]
fn late_slip_is_compared_with_the_prediction_for_its_own_frames() {
    let mut h = Harness::new(Method::Vor, ControllerConfig::default());
    h.plant.tau = 0.025; // smooth servos: encoder velocities are continuous
    let hip = h.plant.robot.model.q_index("Hip_Yaw").unwrap();
    let (mut worst, mut biggest): (f64, f64) = (0.0, 0.0);
    h.run(6.0, &[(hip, 0.48, 0.125)], |plant, d| {
        if plant.t > 0.5 && !d.faults.contains(Faults::SLIP_STALE) {
            worst = worst.max(d.slip.exafference.u.abs());
            biggest = biggest.max(d.slip.afference.u.abs());
        }
    });
    // VOR alone leaves the translation-induced slip: still large, still predicted.
    assert!(biggest > 0.005, "slip afference {biggest}");
    assert!(
        worst < 0.02 * biggest.max(0.05),
        "exafference {worst} vs afference {biggest}"
    );
}

/// Time for the gaze to settle within 5% of a 0.2 m shift on a plane 2 m away.
fn gaze_shift_settling_time(method: Method) -> f64 {
    let config = ControllerConfig {
        ik: GazeIkParams {
            kp: 5.0,
            ..GazeIkParams::default()
        },
        ..ControllerConfig::default()
    };
    let mut h = Harness::new(method, config);
    h.run(0.5, &[], |_, _| {});
    let start = h.ctl.target().unwrap();
    let goal = start + Vector3::new(0.0, -0.2, 0.0);
    h.ctl.set_target(goal);
    let t0 = h.plant.t;
    let mut settled_at = f64::INFINITY;
    h.run(4.0, &[], |_, d| {
        let err = (d.gaze.fixation_point - goal).norm();
        if err > 0.01 {
            settled_at = f64::INFINITY;
        } else if settled_at.is_infinite() {
            settled_at = d.t;
        }
    });
    settled_at - t0
}

#[test]
fn gaze_shift_is_not_slowed_by_the_okr_under_reafference_but_is_under_sum() {
    let ik = gaze_shift_settling_time(Method::Ik);
    let reaf = gaze_shift_settling_time(Method::Reafference);
    let sum = gaze_shift_settling_time(Method::Sum);
    eprintln!("gaze-shift settling time: IK {ik:.3} s, Reafference {reaf:.3} s, Sum {sum:.3} s");
    assert!(
        ik.is_finite() && reaf.is_finite(),
        "IK {ik}, Reafference {reaf}"
    );
    assert!(
        (reaf - ik).abs() <= 0.05,
        "Reafference {reaf} s vs IK {ik} s"
    );
    assert!(
        sum > reaf + 0.2,
        "Sum {sum} s should be slower than Reafference {reaf} s"
    );
}

#[test]
fn okr_turns_the_eye_towards_a_scene_moving_right() {
    let robot = armar3();
    let mut ctl = Controller::new(&robot, ControllerConfig::default(), Method::Okr).unwrap();
    let mut plant = Plant::new(&robot);
    plant.step(&vec![0.0; robot.nq()], 0.0, &[]);
    ctl.set_encoders(EncoderSample {
        t: 0.1,
        q: &plant.q,
        qd: &plant.qd,
    });
    ctl.push_slip(SlipSample {
        t_prev: 0.033,
        t_next: 0.066,
        rate: ImageRate::new(0.2, 0.0),
        confidence: 1.0,
        window_mean: None,
    });
    let cmd = ctl.step(0.1).to_vec();
    assert!(
        cmd[robot.eye_pan] > 0.0,
        "Eye_Left + is 'look right': {cmd:?}"
    );
    // Independent check through the kinematics: the gaze direction moves right (−y world).
    let before = plant.camera().rotation * Vector3::z();
    plant.step(&cmd, 0.01, &[]);
    let after = plant.camera().rotation * Vector3::z();
    assert!(after.y < before.y - 1e-4);
    // The scene moving down in the image tilts the eye down.
    ctl.push_slip(SlipSample {
        t_prev: 0.066,
        t_next: 0.099,
        rate: ImageRate::new(0.0, 0.2),
        confidence: 1.0,
        window_mean: None,
    });
    ctl.set_encoders(EncoderSample {
        t: 0.11,
        q: &plant.q,
        qd: &plant.qd,
    });
    let cmd = ctl.step(0.11).to_vec();
    let before = plant.camera().rotation * Vector3::z();
    plant.step(&cmd, 0.01, &[]);
    assert!((plant.camera().rotation * Vector3::z()).z < before.z - 1e-4);
}

#[test]
fn vor_turns_the_eyes_right_when_the_head_turns_left() {
    let robot = armar3();
    let mut ctl = Controller::new(&robot, ControllerConfig::default(), Method::Vor).unwrap();
    let q = vec![0.0; robot.nq()];
    ctl.set_encoders(EncoderSample {
        t: 0.1,
        q: &q,
        qd: &q,
    });
    ctl.push_gyro(GyroSample {
        t: 0.09,
        omega: Vector3::new(0.0, 0.0, 0.3),
    });
    let cmd = ctl.step(0.1);
    assert!((cmd[robot.eye_pan] - 0.3).abs() < 1e-12, "{cmd:?}");
    assert_eq!(cmd[robot.eye_pan_followers[0]], cmd[robot.eye_pan]);
    // Neck untouched by the VOR.
    for &n in &robot.neck {
        assert_eq!(cmd[n], 0.0);
    }
}

#[test]
fn bad_input_disables_only_its_pathway_and_never_panics() {
    let robot = armar3();
    let mut ctl = Controller::new(&robot, ControllerConfig::default(), Method::Sum).unwrap();
    // No encoders yet: zero command.
    assert!(ctl.step(0.0).iter().all(|&v| v == 0.0));
    assert!(ctl.diagnostics().faults.contains(Faults::ENCODER_STALE));
    let q = vec![0.0; robot.nq()];
    ctl.set_encoders(EncoderSample {
        t: 1.0,
        q: &q,
        qd: &q,
    });
    ctl.push_gyro(GyroSample {
        t: 0.99,
        omega: Vector3::new(f64::NAN, 0.0, 0.0),
    });
    ctl.push_slip(SlipSample {
        t_prev: 0.9,
        t_next: 0.95,
        rate: ImageRate::new(0.1, 0.0),
        confidence: 1.0,
        window_mean: None,
    });
    let cmd = ctl.step(1.0).to_vec();
    let d = ctl.diagnostics();
    assert!(d.faults.contains(Faults::GYRO_INVALID));
    assert!(!d.faults.contains(Faults::SLIP_STALE));
    assert!(cmd[robot.eye_pan] > 0.0, "the OKR still works: {cmd:?}");
    // Every kind of garbage.
    let garbage = [
        f64::NAN,
        f64::INFINITY,
        f64::NEG_INFINITY,
        1e308,
        -1e308,
        0.0,
    ];
    for &x in &garbage {
        let bad = vec![x; robot.nq()];
        ctl.set_encoders(EncoderSample {
            t: x,
            q: &bad,
            qd: &bad,
        });
        ctl.set_encoders(EncoderSample {
            t: 2.0,
            q: &bad,
            qd: &bad,
        });
        ctl.set_encoders(EncoderSample {
            t: 2.0,
            q: &bad[..3],
            qd: &bad,
        });
        ctl.push_gyro(GyroSample {
            t: x,
            omega: Vector3::new(x, x, x),
        });
        ctl.push_slip(SlipSample {
            t_prev: x,
            t_next: 2.0,
            rate: ImageRate::new(x, x),
            confidence: x,
            window_mean: None,
        });
        ctl.set_target(Vector3::new(x, x, x));
        let cmd = ctl.step(x);
        assert!(cmd.iter().all(|v| v.is_finite()));
        let cmd = ctl.step(2.0);
        for (qi, v) in cmd.iter().enumerate() {
            assert!(v.is_finite() && v.abs() <= robot.joints[qi].velocity_limit + 1e-12);
        }
    }
}

#[test]
fn command_respects_velocity_and_position_limits() {
    let robot = armar3();
    let mut ctl = Controller::new(&robot, ControllerConfig::default(), Method::Vor).unwrap();
    let mut q = vec![0.0; robot.nq()];
    ctl.set_encoders(EncoderSample {
        t: 0.1,
        q: &q,
        qd: &q,
    });
    // A huge head rate: the eyes saturate, keeping the direction of the command.
    ctl.push_gyro(GyroSample {
        t: 0.1,
        omega: Vector3::new(0.0, 8.0, 4.0),
    });
    let cmd = ctl.step(0.1).to_vec();
    let (tilt, pan) = (cmd[robot.eye_tilt], cmd[robot.eye_pan]);
    assert!(ctl.diagnostics().faults.contains(Faults::SATURATED));
    assert!(
        (tilt.abs().max(pan.abs()) - 3.0).abs() < 1e-12,
        "{tilt} {pan}"
    );
    assert!(
        (tilt / pan - 20.0 / 10.0).abs() < 1e-9,
        "direction kept: {tilt}/{pan}"
    );
    // At the pan's upper limit, no further push.
    let mut ctl = Controller::new(&robot, ControllerConfig::default(), Method::Vor).unwrap();
    q[robot.eye_pan] = robot.model.q_limits(robot.eye_pan).1;
    ctl.set_encoders(EncoderSample {
        t: 0.11,
        q: &q,
        qd: &vec![0.0; robot.nq()],
    });
    ctl.push_gyro(GyroSample {
        t: 0.11,
        omega: Vector3::new(0.0, 0.0, 1.0),
    });
    let cmd = ctl.step(0.11);
    assert!(cmd[robot.eye_pan] <= 0.0);
    assert!(ctl.diagnostics().faults.contains(Faults::POSITION_LIMITED));
}

/// Feeds a VOR controller a steady head rate, with `fault` applied to the gyro stream between
/// 1.0 s and 1.5 s; returns, per control step, (t, VOR active, faults).
fn gyro_fault_run(
    fault: impl Fn(f64, GyroSample) -> Option<GyroSample>,
) -> Vec<(f64, bool, Faults)> {
    let robot = armar3();
    let mut ctl = Controller::new(&robot, ControllerConfig::default(), Method::Vor).unwrap();
    let q = vec![0.0; robot.nq()];
    let mut rng = Rng::new(5);
    let mut out = Vec::new();
    for k in 0..300 {
        let t = k as f64 * 0.01;
        ctl.set_encoders(EncoderSample { t, q: &q, qd: &q });
        let g = GyroSample {
            t: t - 0.01,
            omega: Vector3::new(0.0, 0.0, 0.2 + 0.001 * rng.normal()),
        };
        let g = if (1.0..1.5).contains(&t) {
            fault(t, g)
        } else {
            Some(g)
        };
        if let Some(g) = g {
            ctl.push_gyro(g);
        }
        let cmd = ctl.step(t);
        out.push((t, cmd[robot.eye_pan].abs() > 0.1, ctl.diagnostics().faults));
    }
    out
}

fn check_gyro_fault(
    name: &str,
    flag: Faults,
    fault: impl Fn(f64, GyroSample) -> Option<GyroSample>,
) {
    let run = gyro_fault_run(fault);
    let active = |a: f64, b: f64| run.iter().filter(|r| r.0 >= a && r.0 < b).all(|r| r.1);
    let inactive = |a: f64, b: f64| run.iter().filter(|r| r.0 >= a && r.0 < b).all(|r| !r.1);
    assert!(active(0.1, 1.0), "{name}: VOR active before the fault");
    assert!(
        run.iter().any(|r| r.2.contains(flag)),
        "{name}: {flag} never reported"
    );
    assert!(inactive(1.16, 1.5), "{name}: VOR off during the fault");
    // Hysteresis: still off just after the fault, back after the recovery time.
    assert!(
        inactive(1.5, 1.65),
        "{name}: VOR waits out the recovery time"
    );
    assert!(active(1.8, 3.0), "{name}: VOR back after recovery");
}

#[test]
fn gyro_faults_disable_the_vor_with_hysteresis() {
    check_gyro_fault("frozen", Faults::GYRO_FROZEN, |_, g| {
        Some(GyroSample {
            omega: Vector3::new(0.0, 0.0, 0.2),
            ..g
        })
    });
    check_gyro_fault("stale", Faults::GYRO_STALE, |_, _| None);
    check_gyro_fault("nan", Faults::GYRO_INVALID, |_, g| {
        Some(GyroSample {
            omega: Vector3::new(f64::NAN, 0.0, 0.0),
            ..g
        })
    });
    check_gyro_fault("spike", Faults::GYRO_SPIKE, |t, g| {
        let k = (t * 100.0).round() as i64;
        Some(if k % 2 == 0 {
            GyroSample {
                omega: Vector3::new(0.0, 0.0, 50.0),
                ..g
            }
        } else {
            g
        })
    });
}

#[test]
fn late_slip_encoder_jumps_and_backwards_time_are_reported() {
    let robot = armar3();
    let mut ctl = Controller::new(&robot, ControllerConfig::default(), Method::Okr).unwrap();
    let mut q = vec![0.0; robot.nq()];
    ctl.set_encoders(EncoderSample {
        t: 1.0,
        q: &q,
        qd: &q,
    });
    ctl.push_slip(SlipSample {
        t_prev: 0.7,
        t_next: 0.733,
        rate: ImageRate::new(0.1, 0.0),
        confidence: 1.0,
        window_mean: None,
    });
    ctl.step(1.0);
    assert!(ctl.diagnostics().faults.contains(Faults::SLIP_LATE));
    assert_eq!(ctl.command()[robot.eye_pan], 0.0);
    // Frames dropped: accepted, reported.
    let mut ctl = Controller::new(&robot, ControllerConfig::default(), Method::Okr).unwrap();
    ctl.set_encoders(EncoderSample {
        t: 1.0,
        q: &q,
        qd: &q,
    });
    ctl.push_slip(SlipSample {
        t_prev: 0.87,
        t_next: 0.97,
        rate: ImageRate::new(0.1, 0.0),
        confidence: 1.0,
        window_mean: None,
    });
    ctl.step(1.0);
    assert!(ctl.diagnostics().faults.contains(Faults::FRAMES_DROPPED));
    assert!(ctl.command()[robot.eye_pan] > 0.0);
    // An encoder jump zeroes the command for the recovery time.
    q[robot.eye_pan] = 0.3;
    ctl.set_encoders(EncoderSample {
        t: 1.01,
        q: &q,
        qd: &vec![0.0; robot.nq()],
    });
    ctl.step(1.01);
    assert!(ctl.diagnostics().faults.contains(Faults::ENCODER_JUMP));
    assert!(ctl.command().iter().all(|&v| v == 0.0));
    // Time going backwards is ignored and reported.
    ctl.set_encoders(EncoderSample {
        t: 0.5,
        q: &q,
        qd: &q,
    });
    ctl.step(1.02);
    assert!(ctl.diagnostics().faults.contains(Faults::TIME_BACKWARDS));
    let log: Vec<_> = ctl.fault_log().iter().collect();
    assert!(log
        .iter()
        .any(|e| e.raised && e.cause.contains(Faults::ENCODER_JUMP) && e.t == 1.01));
}

#[test]
fn reafference_full_compares_the_window_mean_and_the_paper_method_the_median() {
    let robot = armar3();
    let q = vec![0.0; robot.nq()];
    // A TV filling most of the window moves right (the median's 0.2 rad/s), the wall holds
    // still: the window's mean motion is 0.12 rad/s.
    let slip = SlipSample {
        t_prev: 0.033,
        t_next: 0.066,
        rate: ImageRate::new(0.2, 0.0),
        confidence: 1.0,
        window_mean: Some(ImageRate::new(0.12, 0.0)),
    };
    let run = |method: Method, s: SlipSample| {
        let mut ctl = Controller::new(&robot, ControllerConfig::default(), method).unwrap();
        ctl.set_encoders(EncoderSample {
            t: 0.1,
            q: &q,
            qd: &q,
        });
        ctl.push_slip(s);
        let pan = ctl.step(0.1)[robot.eye_pan];
        let d = ctl.diagnostics();
        (d.slip.afference.u, d.okr.pan, pan, d.faults)
    };
    let (full_u, full_okr, full_pan, _) = run(Method::ReafferenceFull, slip);
    let (paper_u, paper_okr, _, _) = run(Method::Reafference, slip);
    let (okr_u, _, _, _) = run(Method::Okr, slip);
    assert_eq!((full_u, paper_u, okr_u), (0.12, 0.2, 0.2));
    assert!(full_okr > 0.0 && full_pan > 0.0, "{full_okr} {full_pan}");
    // The robot is still: the OKR's output is proportional to the slip it compares.
    assert!(
        (full_okr / paper_okr - 0.6).abs() < 1e-9,
        "{full_okr} vs {paper_okr}"
    );
    // Without a window mean the method falls back on the robust estimate.
    let (u, okr, _, _) = run(
        Method::ReafferenceFull,
        SlipSample {
            window_mean: None,
            ..slip
        },
    );
    assert_eq!(u, 0.2);
    assert!((okr - paper_okr).abs() < 1e-12);
    // A non-finite window mean is a bad sample for every method, never a command.
    for m in [Method::ReafferenceFull, Method::Okr] {
        let (_, okr, pan, faults) = run(
            m,
            SlipSample {
                window_mean: Some(ImageRate::new(f64::NAN, 0.0)),
                ..slip
            },
        );
        assert!(faults.contains(Faults::SLIP_INVALID), "{m}: {faults:?}");
        assert!(okr == 0.0 && pan.is_finite(), "{m}: {okr} {pan}");
    }
}
