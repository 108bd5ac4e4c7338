//! The comparison of Fig. 4: each measurement (afference) minus the forward model's
//! prediction for the instants it was measured at (reafference) is what the robot did not
//! cause itself (exafference).

use super::forward_model::Reafference;
use super::history::{GyroExafferenceHistory, PredictionHistory};
use super::rates::ImageRate;
use super::reliability::Reliability;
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

/// The fuller forward model's inputs (see [`super::Method::ReafferenceFull`]): the rotation
/// from the IMU's frame into the camera's, the history of the body rotation the gyro's
/// exafference implies, which [`Comparison::new`] extends with this step's gyro sample, and
/// optionally the estimator of that exafference's signal share.
#[derive(Debug)]
pub struct BodyRotation<'a> {
    /// Rotates IMU-frame vectors into the camera frame.
    pub camera_from_imu: &'a UnitQuaternion<f64>,
    /// The (weighed) gyro exafference by sample time.
    pub gyro_exafference: &'a mut GyroExafferenceHistory,
    /// With `Some((estimator, τ))`, the body rotation is the exafference weighed per axis by
    /// its Wiener-like gain (averaging time τ, s): the VOR is fed it, and the slip's
    /// prediction holds it, so that the OKR still sees what the VOR leaves.
    pub weight: Option<(&'a mut Reliability<3>, f64)>,
}

/// Both modalities' signals at one step; `None` for a modality without a usable sample.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Comparison {
    /// Gyro (rad/s, IMU frame).
    pub gyro: Option<Afferences<Vector3<f64>>>,
    /// Retinal slip (rad/s).
    pub slip: Option<Afferences<ImageRate>>,
    /// The per-axis weights in [0, 1] on the gyro's exafference, when it is weighed (see
    /// [`BodyRotation::weight`]).
    pub gyro_weight: Option<Vector3<f64>>,
}

impl Comparison {
    /// Compares the gyro with the prediction at its sample time (eq. 5) and the slip with the
    /// prediction averaged over its two frames' capture times (eq. 7), from `history`;
    /// `now` stands in while the history is empty. With `body` given, the slip's prediction
    /// also holds the image motion the gyro's exafference explains (a rotation of the body
    /// the kinematics cannot see: `u̇ = −ω_y`, `v̇ = +ω_x` in the camera frame), that
    /// exafference averaged over the slip's two capture times like the prediction itself;
    /// without a gyro sample this step nothing is explained and the history is emptied.
    pub fn new(
        history: &PredictionHistory,
        now: &Reafference,
        gyro: Option<GyroSample>,
        slip: Option<SlipSample>,
        body: Option<BodyRotation<'_>>,
    ) -> Comparison {
        let gyro_sample_time = gyro.map(|g| g.t);
        let gyro = gyro.map(|g| {
            let predicted = history.gyro_at(g.t).unwrap_or(now.gyro);
            Afferences {
                afference: g.omega,
                reafference: predicted,
                exafference: g.omega - predicted,
            }
        });
        let mut gyro_weight = None;
        let body = body.map(|b| {
            match (gyro_sample_time, &gyro) {
                (Some(t), Some(a)) => {
                    let mut rotation = a.exafference;
                    if let Some((r, tau)) = b.weight {
                        let k = Vector3::from(r.update(t, a.exafference.into(), tau));
                        rotation.component_mul_assign(&k);
                        gyro_weight = Some(k);
                    }
                    b.gyro_exafference.push(t, rotation);
                }
                _ => {
                    b.gyro_exafference.clear();
                    if let Some((r, _)) = b.weight {
                        r.gap();
                    }
                }
            }
            (b.camera_from_imu, &*b.gyro_exafference)
        });
        let slip = slip.map(|s| {
            let mut predicted = history.slip_mean(s.t_prev, s.t_next).unwrap_or(now.slip);
            if let Some((r, exafference)) = body {
                let w_imu = gyro.map_or(Vector3::zeros(), |a| {
                    exafference.mean(s.t_prev, s.t_next).unwrap_or(
                        a.exafference
                            .component_mul(&gyro_weight.unwrap_or(Vector3::repeat(1.0))),
                    )
                });
                let w = r * w_imu;
                predicted.u -= w.y;
                predicted.v += w.x;
            }
            let measured = s.rate;
            Afferences {
                afference: measured,
                reafference: predicted,
                exafference: measured - predicted,
            }
        });
        Comparison {
            gyro,
            slip,
            gyro_weight,
        }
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
            rate: ImageRate::new(0.3, 0.2),
            confidence: 1.0,
            window_mean: None,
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
        let mut gx = GyroExafferenceHistory::default();
        fn body<'a>(
            r: &'a UnitQuaternion<f64>,
            gx: &'a mut GyroExafferenceHistory,
        ) -> Option<BodyRotation<'a>> {
            Some(BodyRotation {
                camera_from_imu: r,
                gyro_exafference: gx,
                weight: None,
            })
        }
        let full = Comparison::new(&h, &now, Some(gyro), Some(slip), body(&yaw_to_y, &mut gx));
        let w = yaw_to_y * g.exafference;
        assert!((w.y - 0.4).abs() < 1e-12);
        assert_eq!(full.slip.unwrap().reafference.u, s.reafference.u - w.y);
        // Without a gyro sample nothing is explained; without samples nothing is compared.
        // The exafference is averaged over the slip's frames: a later gyro sample (0.18 s,
        // exafference 0.5 − 0.18 = 0.32, so 0.35 at 0.15 s) changes the mean over
        // [0.05, 0.15] only from 0.1 s (the first sample's time, before which it is held).
        let later = GyroSample {
            t: 0.18,
            omega: Vector3::new(0.0, 0.0, 0.5),
        };
        let full = Comparison::new(&h, &now, Some(later), Some(slip), body(&yaw_to_y, &mut gx));
        let mean_z = (0.4 * 0.05 + 0.5 * (0.4 + 0.35) * 0.05) / 0.1;
        let w = yaw_to_y * Vector3::new(0.0, 0.0, mean_z);
        let u = full.slip.unwrap().reafference.u;
        assert!((u - (s.reafference.u - w.y)).abs() < 1e-12, "{u}");
        let no_gyro = Comparison::new(&h, &now, None, Some(slip), body(&yaw_to_y, &mut gx));
        assert!(no_gyro.gyro.is_none() && gx.is_empty());
        assert_eq!(no_gyro.slip.unwrap().reafference.u, s.reafference.u - 0.0);
        assert_eq!(
            Comparison::new(&h, &now, None, None, None),
            Comparison::default()
        );
    }
}
