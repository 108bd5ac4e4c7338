//! The control step allocates nothing, for every method, with good and bad input.

#[path = "support/counting_alloc.rs"]
mod counting_alloc;

use counting_alloc::{allocations_in, CountingAlloc};
use gazestab::control::{
    Controller, ControllerConfig, EncoderSample, GyroSample, ImageRate, Method, SlipSample,
};
use gazestab::robot::Robot;
use nalgebra::Vector3;

#[global_allocator]
static ALLOC: CountingAlloc = CountingAlloc;

#[test]
fn control_step_does_not_allocate() {
    let robot = Robot::load("armar3").unwrap();
    for method in Method::ALL {
        let mut ctl = Controller::new(&robot, ControllerConfig::default(), method).unwrap();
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
