//! # gazestab-core
//!
//! The robot model and the paper's controller, with nothing for images, plots, threads, ROS
//! or the terminal: URDF → kinematic tree ([`model`]), forward kinematics and Jacobians
//! ([`kinematics`]), the head configuration ([`robot`]) and the controllers of Habra et al.,
//! *Multimodal Gaze Stabilization of a Humanoid Robot based on Reafferences* ([`control`]).
//!
//! ## Embedding the controller
//!
//! Load a robot, make a [`Controller`], feed it the latest encoder, gyro and slip samples
//! as they arrive (any rate, each with the time it was measured), call
//! [`Controller::step`] at the control rate and send the command to the joints:
//!
//! ```
//! use gazestab_core::{
//!     Controller, ControllerConfig, EncoderSample, Faults, GyroSample, ImageRate, Method,
//!     Robot, SlipSample,
//! };
//! use nalgebra::Vector3;
//!
//! let robot = Robot::load("armar3").unwrap();
//! let mut ctl = Controller::new(&robot, ControllerConfig::default(), Method::Reafference)
//!     .unwrap();
//! let (q, qd) = (vec![0.0; robot.nq()], vec![0.0; robot.nq()]);
//! for k in 0..50 {
//!     let t = 0.01 * k as f64;
//!     ctl.set_encoders(EncoderSample { t, q: &q, qd: &qd });
//!     // Someone turns the robot left: the gyro feels it (with a real gyro's noise), the
//!     // encoders do not.
//!     let yaw = 0.2 + 1e-3 * (k % 2) as f64;
//!     ctl.push_gyro(GyroSample { t: t - 0.01, omega: Vector3::new(0.0, 0.0, yaw) });
//!     // The scene moves right in the image: 0.2 rad/s, two frames 33 ms apart.
//!     ctl.push_slip(SlipSample {
//!         t_prev: t - 0.093,
//!         t_next: t - 0.06,
//!         rate: ImageRate::new(0.2, 0.0),
//!         confidence: 0.9,
//!         window_mean: None,
//!     });
//!     let command = ctl.step(t);
//!     assert_eq!(command.len(), robot.nq());
//! }
//! let d = ctl.diagnostics();
//! // Nothing the robot did explains the rotation: all of it is exafference...
//! assert_eq!(d.gyro.exafference, d.gyro.afference);
//! assert!((d.gyro.exafference.z - 0.2).abs() < 2e-3);
//! assert!(!d.faults.intersects(Faults::GYRO_STALE | Faults::SLIP_STALE));
//! // ...and the eyes turn right against it (VOR, eq. 1, and OKR, eq. 2).
//! assert!(d.vor.pan > 0.0 && d.okr.pan > 0.0 && ctl.command()[robot.eye_pan] > 0.0);
//! println!("pan {:.3} rad/s, faults {}", ctl.command()[robot.eye_pan], d.faults);
//! ```

pub mod calibration;
pub mod control;
pub mod flags;
pub mod kinematics;
pub mod model;
pub mod rng;
pub mod robot;

pub use control::{
    Afferences, ControlError, Controller, ControllerConfig, Diagnostics, EncoderSample, EyeRates,
    FaultEvent, Faults, GyroSample, ImageRate, Method, SlipSample,
};
pub use robot::{Robot, RobotError};
