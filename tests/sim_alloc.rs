//! Once built, the simulator's step path allocates nothing: `World::step`, the sensor
//! updates, the camera pipeline with the geometric slip source, and the backend's drains.

#[path = "support/counting_alloc.rs"]
mod counting_alloc;

use counting_alloc::{allocations_in, CountingAlloc};
use gazestab::robot::Robot;
use gazestab::sim::sensors::GeometricSlip;
use gazestab::sim::{Backend, Scenario, SimBackend, World};

#[global_allocator]
static ALLOC: CountingAlloc = CountingAlloc;

#[test]
fn world_step_and_backend_tick_do_not_allocate() {
    let robot = Robot::load("armar3").unwrap();
    let scenario = Scenario::load("combined").unwrap();
    let mut world = World::new(&robot, &scenario).unwrap();
    let cmd = vec![0.1; robot.nq()];
    let (count, ok) = allocations_in(|| (0..1000).all(|_| world.step(&cmd).is_ok()));
    assert!(ok);
    assert_eq!(
        count, 0,
        "World::step allocated {count} times in 1000 steps"
    );

    let mut sim = SimBackend::new(&robot, &scenario, GeometricSlip::new()).unwrap();
    let mut gyro = Vec::with_capacity(64);
    let mut slip = Vec::with_capacity(64);
    let (count, n) = allocations_in(|| {
        let mut n = 0;
        for _ in 0..500 {
            gyro.clear();
            slip.clear();
            sim.drain_gyro(&mut gyro);
            sim.drain_slip(&mut slip);
            n += gyro.len() + slip.len();
            if sim.command(&cmd).is_err() {
                break;
            }
        }
        n
    });
    assert!(n > 500, "only {n} samples");
    assert_eq!(count, 0, "SimBackend allocated {count} times in 500 ticks");
}
