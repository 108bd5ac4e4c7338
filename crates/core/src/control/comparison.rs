//! The comparison of Fig. 4: each measurement (afference) minus the forward model's
//! prediction for the instants it was measured at (reafference) is what the robot did not
//! cause itself (exafference).

use super::forward_model::Reafference;
use super::history::PredictionHistory;
use super::rates::ImageRate;
use super::samples::{GyroSample, SlipSample};
use nalgebra::{UnitQuaternion, Vector3};

/// A measured signal, its prediction and their difference.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Afferences<T> {
    /// The measurement (afference).
    pub afference: T,
    /// The forward model's prediction (reafference).
    pub reafference: T,
    /// Measurement minus prediction (exafference).
    pub exafference: T,
}

/// Both modalities' signals at one step; `None` for a modality without a usable sample.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Comparison {
    /// Gyro (rad/s, IMU frame).
    pub gyro: Option<Afferences<Vector3<f64>>>,
    /// Retinal slip (rad/s).
    pub slip: Option<Afferences<ImageRate>>,
}

impl Comparison {
    /// Compares the gyro with the prediction at its sample time (eq. 5) and the slip with the
    /// prediction averaged over its two frames' capture times (eq. 7), from `history`;
    /// `now` stands in while the history is empty. With `camera_from_imu` given, the slip's
    /// prediction also holds the image motion the gyro's exafference explains (a rotation of
    /// the body the kinematics cannot see: `u̇ = −ω_y`, `v̇ = +ω_x` in the camera frame).
    pub fn new(
        history: &PredictionHistory,
        now: &Reafference,
        gyro: Option<GyroSample>,
        slip: Option<SlipSample>,
        camera_from_imu: Option<&UnitQuaternion<f64>>,
    ) -> Comparison {
        let gyro = gyro.map(|g| {
            let predicted = history.gyro_at(g.t).unwrap_or(now.gyro);
            Afferences {
                afference: g.omega,
                reafference: predicted,
                exafference: g.omega - predicted,
            }
        });
        let slip = slip.map(|s| {
            let mut predicted = history.slip_mean(s.t_prev, s.t_next).unwrap_or(now.slip);
            if let Some(r) = camera_from_imu {
                let w = r * gyro.map_or(Vector3::zeros(), |a| a.exafference);
                predicted.u -= w.y;
                predicted.v += w.x;
            }
            let measured = ImageRate::from(s.rate);
            Afferences {
                afference: measured,
                reafference: predicted,
                exafference: measured - predicted,
            }
        });
        Comparison { gyro, slip }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn compares_each_sample_with_the_prediction_for_its_own_time() {
        let mut h = PredictionHistory::default();
        for k in 0..20 {
            let t = k as f64 * 0.01;
            h.push(t, Vector3::new(0.0, 0.0, t), ImageRate::new(t, 0.0));
        }
        let now = Reafference::default();
        let gyro = GyroSample {
            t: 0.1,
            omega: Vector3::new(0.0, 0.0, 0.5),
        };
        let slip = SlipSample {
            t_prev: 0.05,
            t_next: 0.15,
            rate: [0.3, 0.2],
            confidence: 1.0,
        };
        let c = Comparison::new(&h, &now, Some(gyro), Some(slip), None);
        let g = c.gyro.unwrap();
        assert!((g.reafference.z - 0.1).abs() < 1e-12);
        assert_eq!(g.exafference, g.afference - g.reafference);
        let s = c.slip.unwrap();
        assert!((s.reafference.u - 0.1).abs() < 1e-12 && s.reafference.v == 0.0);
        assert_eq!(s.exafference, ImageRate::new(0.3, 0.2) - s.reafference);

        // The fuller model: a yaw exafference about the camera's y axis explains u̇ = −ω_y.
        let yaw_to_y =
            UnitQuaternion::from_axis_angle(&Vector3::x_axis(), -std::f64::consts::FRAC_PI_2);
        let full = Comparison::new(&h, &now, Some(gyro), Some(slip), Some(&yaw_to_y));
        let w = yaw_to_y * g.exafference;
        assert!((w.y - 0.4).abs() < 1e-12);
        assert_eq!(full.slip.unwrap().reafference.u, s.reafference.u - w.y);
        // Without a gyro sample nothing is explained; without samples nothing is compared.
        let no_gyro = Comparison::new(&h, &now, None, Some(slip), Some(&yaw_to_y));
        assert!(no_gyro.gyro.is_none());
        assert_eq!(no_gyro.slip.unwrap().reafference.u, s.reafference.u - 0.0);
        assert_eq!(
            Comparison::new(&h, &now, None, None, None),
            Comparison::default()
        );
    }
}
