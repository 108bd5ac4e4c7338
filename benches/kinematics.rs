//! Forward kinematics plus the camera and IMU Jacobians of ARMAR-III, per call.
//! Run: `cargo bench --bench kinematics`.

use criterion::{criterion_group, criterion_main, Criterion};
use gazestab::kinematics::{forward_velocities, link_jacobian, Data};
use gazestab::robot::Robot;
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let robot = Robot::load("armar3").unwrap();
    let model = &robot.model;
    let mut data = Data::new(model);
    let mut jac_cam = data.jacobian.clone();
    let mut jac_imu = data.jacobian.clone();
    let q: Vec<f64> = (0..model.nq()).map(|i| 0.05 * i as f64).collect();
    let qd: Vec<f64> = (0..model.nq()).map(|i| 0.1 - 0.02 * i as f64).collect();
    c.bench_function("armar3 fk+velocities+camera&imu jacobians", |b| {
        b.iter(|| {
            forward_velocities(model, &mut data, black_box(&q), black_box(&qd)).unwrap();
            link_jacobian(model, &data, robot.camera_link, &mut jac_cam).unwrap();
            link_jacobian(model, &data, robot.imu_link, &mut jac_imu).unwrap();
            black_box((&jac_cam, &jac_imu));
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
