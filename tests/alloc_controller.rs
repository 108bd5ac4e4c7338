//! The control step allocates nothing, for every method, with good and bad input.

#[path = "support/counting_alloc.rs"]
mod counting_alloc;

use counting_alloc::{allocations_in, CountingAlloc};
use gazestab::control::{
    CalibrationConfig, CalibrationStatus, Controller, ControllerConfig, EncoderSample, GyroSample,
    ImageRate, Method, SlipSample,
};
use gazestab::robot::Robot;
use nalgebra::Vector3;

#[global_allocator]
static ALLOC: CountingAlloc = CountingAlloc;

#[test]
fn control_step_does_not_allocate() {
    let robot = Robot::load("armar3").unwrap();
    // Every method as configured by default, then with the online calibration forced on
    // (time offsets applied).
    let calibrating = ControllerConfig {
        calibration: CalibrationConfig {
            online: Some(true),
            apply_time_offsets: true,
            ..CalibrationConfig::default()
        },
        ..ControllerConfig::default()
    };
    let configs = [ControllerConfig::default(), calibrating];
    for (method, config) in configs.iter().flat_map(|c| Method::ALL.map(|m| (m, *c))) {
        let mut ctl = Controller::new(&robot, config, method).unwrap();
        let q = vec![0.05; robot.nq()];
        let qd = vec![0.1; robot.nq()];
        let nan = vec![f64::NAN; robot.nq()];
        let (count, sum) = allocations_in(|| {
            let mut sum = 0.0;
            for k in 0..300 {
                let t = k as f64 * 0.01;
                let bad = k % 50 == 7;
                ctl.set_encoders(EncoderSample {
                    t,
                    q: if bad { &nan } else { &q },
                    qd: &qd,
                });
                ctl.push_gyro(GyroSample {
                    t: t - 0.01,
                    omega: Vector3::new(0.01, -0.02, if bad { f64::NAN } else { 0.3 }),
                });
                if k % 3 == 0 {
                    ctl.push_slip(SlipSample {
                        t_prev: t - 0.09,
                        t_next: t - 0.06,
                        rate: ImageRate::new(0.01, 0.02),
                        confidence: 0.9,
                        window_mean: None,
                    });
                }
                sum += ctl.step(t).iter().sum::<f64>();
            }
            sum
        });
        assert!(sum.is_finite());
        assert_eq!(
            count, 0,
            "{method}: {count} allocations in 300 control steps"
        );
    }
}

/// The online calibration's learning path allocates nothing either: a still robot, a gyro
/// with a bias and noise, a quiet slip, so that the calibration learns (checked).
#[test]
fn online_calibration_learns_without_allocating() {
    let robot = Robot::load("armar3").unwrap();
    let config = ControllerConfig {
        calibration: CalibrationConfig {
            apply_time_offsets: true,
            ..CalibrationConfig::default()
        },
        ..ControllerConfig::default()
    };
    let mut ctl = Controller::new(&robot, config, Method::ReafferenceFull).unwrap();
    let q = vec![0.0; robot.nq()];
    // Deterministic noise in [−1, 1].
    let noise = |k: u64| ((k.wrapping_mul(2654435761) % 2001) as f64 - 1000.0) / 1000.0;
    let mut learned = 0;
    let (count, ()) = allocations_in(|| {
        for k in 0..400u64 {
            let t = k as f64 * 0.01;
            ctl.set_encoders(EncoderSample { t, q: &q, qd: &q });
            let n = Vector3::new(noise(3 * k), noise(3 * k + 1), noise(3 * k + 2)) * 2e-3;
            ctl.push_gyro(GyroSample {
                t: t - 0.01,
                omega: Vector3::new(1e-3, -1e-3, 5e-4) + n,
            });
            if k % 3 == 0 {
                ctl.push_slip(SlipSample {
                    t_prev: t - 0.09,
                    t_next: t - 0.057,
                    rate: ImageRate::new(2e-3 * noise(7 * k), 2e-3 * noise(7 * k + 5)),
                    confidence: 0.9,
                    window_mean: None,
                });
            }
            ctl.step(t);
            if ctl.diagnostics().calibration.status == CalibrationStatus::Learning {
                learned += 1;
            }
        }
    });
    assert!(learned > 100, "learned at {learned} steps of 400");
    assert_eq!(count, 0, "{count} allocations while calibrating");
}

/// The model-mismatch guard, fired and following its own fit, allocates nothing either: the
/// gyro reads a yawing head's rate 5 % too high (checked: the guard fires).
#[test]
fn the_model_mismatch_guard_does_not_allocate() {
    use gazestab::control::history::PredictionHistory;
    use gazestab::control::online_calibration::CalibrationInput;
    use gazestab::control::{Faults, OnlineCalibration};
    let config = CalibrationConfig::default();
    let mut cal = OnlineCalibration::default();
    let mut history = PredictionHistory::default();
    let rate = |t: f64| Vector3::new(0.0, 0.0, 0.2 * (std::f64::consts::TAU * 0.5 * t).sin());
    let mut fired = 0;
    let (count, ()) = allocations_in(|| {
        for k in 0..1000u64 {
            let t = k as f64 * 0.01;
            history.push(t, rate(t), ImageRate::new(0.0, 0.0));
            let jitter = ((k.wrapping_mul(2654435761) % 2001) as f64 - 1000.0) * 2e-6;
            let input = CalibrationInput {
                history: &history,
                gyro: Some(GyroSample {
                    t: t - 0.01,
                    omega: rate(t - 0.01) * 1.05 + Vector3::new(jitter, -jitter, jitter),
                }),
                slip: (k % 3 == 0).then_some(SlipSample {
                    t_prev: t - 0.09,
                    t_next: t - 0.057,
                    rate: ImageRate::new(jitter, -jitter),
                    confidence: 0.9,
                    window_mean: None,
                }),
                slip_healthy: true,
                faults: Faults::NONE,
            };
            let e = cal.update(t, input, &config);
            if e.status == CalibrationStatus::ModelMismatch {
                fired += 1;
            }
        }
    });
    assert!(fired > 500, "the guard fired at {fired} steps of 1000");
    assert_eq!(count, 0, "{count} allocations in the guard");
}
