//! One full control step (forward model, VOR, OKR, IK, combination, safety) for ARMAR-III.
//! Run: `cargo bench --bench control`.
//!
//! The gyro reading carries a small dither, as a real MEMS reading does: a perfectly constant
//! one is (rightly) taken for a frozen IMU after 0.1 s, which would switch the VOR off and time
//! a step without it.

use criterion::{criterion_group, criterion_main, Criterion};
use gazestab_core::{
    Controller, ControllerConfig, EncoderSample, Faults, GyroSample, ImageRate, Method, Robot,
    SlipSample,
};
use nalgebra::Vector3;
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let robot = Robot::load("armar3").unwrap();
    for method in [
        Method::Reafference,
        Method::ReafferenceFull,
        Method::Ik,
        Method::Vor,
    ] {
        let mut ctl = Controller::new(&robot, ControllerConfig::default(), method).unwrap();
        let q: Vec<f64> = (0..robot.nq()).map(|i| 0.02 * i as f64).collect();
        let qd: Vec<f64> = (0..robot.nq()).map(|i| 0.1 - 0.01 * i as f64).collect();
        let gyro = |t: f64| GyroSample {
            t: t - 0.01,
            omega: Vector3::new(0.01, -0.02, 0.3 + 1e-3 * (377.0 * t).sin()),
        };
        // Fill the prediction history as in steady state.
        let mut t = 0.0;
        for _ in 0..200 {
            t += 0.01;
            ctl.set_encoders(EncoderSample { t, q: &q, qd: &qd });
            ctl.push_gyro(gyro(t));
            ctl.step(t);
        }
        let faults = ctl.diagnostics().faults;
        assert!(
            !faults.intersects(Faults::GYRO_FROZEN | Faults::GYRO_STALE),
            "{method}: the VOR is off ({faults})"
        );
        c.bench_function(&format!("control step armar3 {method}"), |b| {
            b.iter(|| {
                t += 0.01;
                ctl.set_encoders(EncoderSample {
                    t,
                    q: black_box(&q),
                    qd: black_box(&qd),
                });
                ctl.push_gyro(gyro(t));
                ctl.push_slip(SlipSample {
                    t_prev: t - 0.093,
                    t_next: t - 0.06,
                    rate: ImageRate::new(0.01, 0.02),
                    confidence: 0.9,
                    window_mean: None,
                });
                black_box(ctl.step(t));
            })
        });
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
