//! Once a `Data` exists, kinematics calls allocate nothing.

#[path = "support/counting_alloc.rs"]
mod counting_alloc;

use counting_alloc::{allocations_in, CountingAlloc};
use gazestab::kinematics::{forward_velocities, link_jacobian, point_jacobian, Data};
use gazestab::robot::Robot;
use nalgebra::Vector3;

#[global_allocator]
static ALLOC: CountingAlloc = CountingAlloc;

#[test]
fn kinematics_calls_do_not_allocate() {
    let robot = Robot::load("armar3").unwrap();
    let model = &robot.model;
    let mut data = Data::new(model);
    let mut jac = data.jacobian.clone();
    let q = vec![0.1; model.nq()];
    let qd = vec![-0.2; model.nq()];
    let (count, ok) = allocations_in(|| {
        let mut ok = true;
        for _ in 0..100 {
            ok &= forward_velocities(model, &mut data, &q, &qd).is_ok();
            ok &= link_jacobian(model, &data, robot.camera_link, &mut jac).is_ok();
            ok &= link_jacobian(model, &data, robot.imu_link, &mut jac).is_ok();
            ok &= point_jacobian(
                model,
                &data,
                robot.camera_link,
                &Vector3::new(2.0, 0.0, 1.6),
                &mut jac,
            )
            .is_ok();
        }
        ok
    });
    assert!(ok);
    assert_eq!(count, 0, "kinematics allocated {count} times in 100 steps");
    // The counter does count: a Vec allocates.
    let (count, _) = allocations_in(|| vec![0u8; 16]);
    assert_eq!(count, 1);
}
