//! The two reflexes of one step (eqs. 1–2): each asks for a camera rotation, which the eye
//! map turns into tilt and pan velocities.

use super::eyes::EyeMap;
use super::faults::Faults;
use super::okr::Okr;
use super::rates::{EyeRates, ImageRate};
use super::vor::Vor;
use nalgebra::{UnitQuaternion, Vector3};

/// The reflexes' contributions to the eye joints.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Reflexes {
    /// The VOR's eye rates (zero when it had no input).
    pub vor: EyeRates,
    /// The OKR's eye rates (zero when it had no input).
    pub okr: EyeRates,
    /// `EYES_SINGULAR` when the eyes could not produce a reflex's rotation (it is then zero).
    pub faults: Faults,
}

impl Reflexes {
    /// Runs the VOR on the head rate `gyro` (IMU frame, rad/s; `camera_from_imu` rotates it
    /// into the camera frame) and the OKR on the `slip`; a reflex without input stays zero.
    pub fn new(
        eyes: &EyeMap,
        vor: &Vor,
        okr: &Okr,
        gyro: Option<Vector3<f64>>,
        slip: Option<ImageRate>,
        camera_from_imu: &UnitQuaternion<f64>,
    ) -> Reflexes {
        let mut out = Reflexes::default();
        let mut eye_rates = |rate| match eyes.solve(rate) {
            Some(v) => v,
            None => {
                out.faults.insert(Faults::EYES_SINGULAR);
                EyeRates::default()
            }
        };
        let vor_rates = gyro.map(|w| eye_rates(vor.camera_rate(&w, camera_from_imu)));
        let okr_rates = slip.map(|s| eye_rates(okr.camera_rate(s)));
        out.vor = vor_rates.unwrap_or_default();
        out.okr = okr_rates.unwrap_or_default();
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::{forward_kinematics, Data};
    use crate::robot::Robot;

    #[test]
    fn each_reflex_runs_on_its_input_alone() {
        let robot = Robot::load("armar3").unwrap();
        let mut data = Data::new(&robot.model);
        forward_kinematics(&robot.model, &mut data, &vec![0.0; robot.nq()]).unwrap();
        let eyes = EyeMap::new(&robot, &data);
        let r = data.link_pose[robot.camera_link].rotation.inverse()
            * data.link_pose[robot.imu_link].rotation;
        let (vor, okr) = (Vor { gain: 1.0 }, Okr { gain: 0.8 });
        let none = Reflexes::new(&eyes, &vor, &okr, None, None, &r);
        assert_eq!(none, Reflexes::default());
        let w = Vector3::new(0.0, 0.0, 0.3);
        let only_vor = Reflexes::new(&eyes, &vor, &okr, Some(w), None, &r);
        assert_eq!(only_vor.okr, EyeRates::default());
        assert_eq!(Some(only_vor.vor), eyes.solve(vor.camera_rate(&w, &r)));
        let s = ImageRate::new(0.2, -0.1);
        let only_okr = Reflexes::new(&eyes, &vor, &okr, None, Some(s), &r);
        assert_eq!(only_okr.vor, EyeRates::default());
        assert_eq!(Some(only_okr.okr), eyes.solve(okr.camera_rate(s)));
        assert!(only_okr.faults.is_empty());
    }
}
