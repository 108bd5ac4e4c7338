//! The controller embedded in a robot's own loop, with nothing but `gazestab-core`:
//! `cargo run --release --example embed_controller`.
//!
//! A robot head at rest is turned left at 0.2 rad/s by something its encoders do not see
//! (someone pushes the platform): the gyro feels it and the scene moves right in the image.
//! The paper's method (Fig. 4) answers with the eyes.

use gazestab_core::{
    Controller, ControllerConfig, EncoderSample, GyroSample, ImageRate, Method, Robot, SlipSample,
};
use nalgebra::Vector3;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let robot = Robot::load("armar3")?;
    let mut ctl = Controller::new(&robot, ControllerConfig::default(), Method::Reafference)?;
    let (q, qd) = (vec![0.0; robot.nq()], vec![0.0; robot.nq()]);
    let mut command = vec![0.0; robot.nq()]; // one velocity per joint (rad/s), model order
    for k in 0..=50 {
        let t = 0.01 * k as f64; // a 100 Hz control loop
        ctl.set_encoders(EncoderSample { t, q: &q, qd: &qd });
        // The IMU's sample of the last period (a real gyro is never without noise); the flow
        // of two frames 33 ms apart, 60 ms late.
        ctl.push_gyro(GyroSample {
            t: t - 0.01,
            omega: Vector3::new(0.0, 0.0, 0.2 + 1e-3 * (k % 2) as f64),
        });
        ctl.push_slip(SlipSample {
            t_prev: t - 0.093,
            t_next: t - 0.06,
            rate: ImageRate::new(0.2, 0.0),
            confidence: 0.9,
            window_mean: None,
        });
        command.copy_from_slice(ctl.step(t)); // to the joints' velocity controllers
        if k % 10 == 0 {
            let d = ctl.diagnostics();
            println!(
                "t = {t:.2} s: eye pan {:+.3} rad/s (VOR {:+.3}, OKR {:+.3}), gyro exafference \
                 {:+.3} rad/s, slip exafference {:+.3} rad/s, faults {}",
                command[robot.eye_pan],
                d.vor.pan,
                d.okr.pan,
                d.gyro.exafference.z,
                d.slip.exafference.u,
                d.faults
            );
        }
    }
    Ok(())
}
