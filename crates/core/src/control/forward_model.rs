//! The kinematic forward model (Section III-C, eqs. 5–8): from the encoders of the joints
//! whose motion the robot knows, the gyro reading and the image-centre slip that this motion
//! causes (the reafference).

use super::rates::ImageRate;
use crate::kinematics::{forward_velocities, Data};
use crate::robot::Robot;
use nalgebra::Vector3;

/// The predicted sensory effect of the robot's own motion at one instant.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Reafference {
    /// Eq. (5): angular velocity of the IMU link in the IMU frame (rad/s).
    pub gyro: Vector3<f64>,
    /// Eq. (7): scene velocity at the image centre, `(u̇, v̇)` (rad/s), same sign convention
    /// as [`super::SlipSample::rate`].
    pub slip: ImageRate,
    /// Eq. (8): camera linear velocity in the camera frame (m/s).
    pub camera_linear: Vector3<f64>,
    /// Eq. (8): camera angular velocity in the camera frame (rad/s).
    pub camera_angular: Vector3<f64>,
}

/// Eq. (7) in our sign convention: the image-centre velocity of a static point at depth `z`
/// (m) on the optical axis, for a camera twist given in the camera frame (x right, y down,
/// z forward), in rad/s (pixels/s divided by the focal length).
///
/// A static point `P` seen from a camera moving with `(v, ω)` moves as `Ṗ = −v − ω × P`,
/// so at `P = (0, 0, Z)`: `u̇ = −v_x/Z − ω_y`, `v̇ = −v_y/Z + ω_x`. The paper's eq. (7)
/// writes the opposite sign (`(f/Z)v_x + fω_y`): it describes the camera's motion relative
/// to the scene; we report the scene's motion in the image, which is what optical flow
/// measures. The finite-difference test of the projection decides.
pub fn image_centre_slip(linear: &Vector3<f64>, angular: &Vector3<f64>, z: f64) -> ImageRate {
    ImageRate {
        u: -linear.x / z - angular.y,
        v: -linear.y / z + angular.x,
    }
}

/// Eqs. (5)–(8) on a reusable workspace; allocation-free after construction.
#[derive(Debug, Clone)]
pub struct ForwardModel {
    data: Data,
    known: Vec<bool>,
    q: Vec<f64>,
    qd: Vec<f64>,
}

impl ForwardModel {
    /// A forward model of `robot`: only joints whose role is known (not an unknown
    /// perturbation) enter the prediction.
    pub fn new(robot: &Robot) -> ForwardModel {
        ForwardModel {
            data: Data::new(&robot.model),
            known: robot.joints.iter().map(|j| j.role.is_known()).collect(),
            q: vec![0.0; robot.nq()],
            qd: vec![0.0; robot.nq()],
        }
    }

    /// Predicts the reafference for encoder positions `q` and velocities `qd` (model order;
    /// unknown joints are ignored) with the fixation point at depth `z` (m). Returns `None`
    /// if the inputs have the wrong length.
    pub fn predict(&mut self, robot: &Robot, q: &[f64], qd: &[f64], z: f64) -> Option<Reafference> {
        if q.len() != self.q.len() || qd.len() != self.qd.len() {
            return None;
        }
        for i in 0..q.len() {
            let k = self.known[i];
            self.q[i] = if k { q[i] } else { 0.0 };
            self.qd[i] = if k { qd[i] } else { 0.0 };
        }
        forward_velocities(&robot.model, &mut self.data, &self.q, &self.qd).ok()?;
        let imu = robot.imu_link;
        let gyro = self.data.link_pose[imu]
            .rotation
            .inverse_transform_vector(&self.data.link_angular_velocity[imu]);
        let cam = robot.camera_link;
        let r = self.data.link_pose[cam].rotation;
        let camera_linear = r.inverse_transform_vector(&self.data.link_linear_velocity[cam]);
        let camera_angular = r.inverse_transform_vector(&self.data.link_angular_velocity[cam]);
        Some(Reafference {
            gyro,
            slip: image_centre_slip(&camera_linear, &camera_angular, z),
            camera_linear,
            camera_angular,
        })
    }

    /// The kinematic workspace of the last prediction (poses with unknown joints at zero).
    pub fn data(&self) -> &Data {
        &self.data
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::forward_kinematics;
    use crate::rng::Rng;
    use nalgebra::{UnitQuaternion, Vector3};

    fn random_state(robot: &Robot, rng: &mut Rng) -> (Vec<f64>, Vec<f64>) {
        let q = (0..robot.nq())
            .map(|i| {
                let (lo, hi) = robot.model.q_limits(i);
                if lo.is_finite() {
                    rng.range(0.8 * lo, 0.8 * hi)
                } else {
                    rng.range(-3.0, 3.0)
                }
            })
            .collect();
        let qd = (0..robot.nq()).map(|_| rng.range(-1.0, 1.0)).collect();
        (q, qd)
    }

    /// Gyro reafference vs the finite difference of the IMU orientation; slip vs the finite
    /// difference of the pinhole projection of a world point on the optical axis.
    #[test]
    fn matches_finite_differences_on_random_states() {
        let robot = Robot::load("armar3").unwrap();
        let model = &robot.model;
        let mut fm = ForwardModel::new(&robot);
        let mut a = Data::new(model);
        let mut b = Data::new(model);
        let mut rng = Rng::new(3);
        let (mut worst_gyro, mut worst_slip): (f64, f64) = (0.0, 0.0);
        for _ in 0..100 {
            let (mut q, mut qd) = random_state(&robot, &mut rng);
            // The platform is unknown: the truth must not depend on it for this comparison.
            let p = model.q_index("Platform_Yaw").unwrap();
            q[p] = 0.0;
            qd[p] = 0.0;
            let z = rng.range(0.5, 4.0);
            let pred = fm.predict(&robot, &q, &qd, z).unwrap();
            let h = 1e-6;
            let step = |sign: f64| -> Vec<f64> {
                q.iter().zip(&qd).map(|(x, v)| x + sign * h * v).collect()
            };
            forward_kinematics(model, &mut a, &step(1.0)).unwrap();
            forward_kinematics(model, &mut b, &step(-1.0)).unwrap();
            // Gyro: body-frame rate R(t)ᵀ Ṙ(t) ≈ log(R(t−h)ᵀ R(t+h)) / 2h.
            let ra: UnitQuaternion<f64> = a.link_pose[robot.imu_link].rotation;
            let rb: UnitQuaternion<f64> = b.link_pose[robot.imu_link].rotation;
            let d = rb.inverse() * ra;
            let w_fd = d.imag() * 2.0 * d.w.signum() / (2.0 * h);
            worst_gyro = worst_gyro.max((w_fd - pred.gyro).amax());
            // Slip: a world point on the optical axis at depth z at time t.
            forward_kinematics(model, &mut a, &q).unwrap();
            let cam = a.link_pose[robot.camera_link];
            let point = cam.transform_point(&nalgebra::Point3::new(0.0, 0.0, z));
            let project = |d: &Data| {
                let pc = d.link_pose[robot.camera_link].inverse_transform_point(&point);
                Vector3::new(pc.x / pc.z, pc.y / pc.z, 0.0)
            };
            forward_kinematics(model, &mut a, &step(1.0)).unwrap();
            let slip_fd = (project(&a) - project(&b)) / (2.0 * h);
            worst_slip = worst_slip
                .max((slip_fd.x - pred.slip.u).abs())
                .max((slip_fd.y - pred.slip.v).abs());
        }
        assert!(worst_gyro < 1e-9, "gyro error {worst_gyro:e} rad/s");
        assert!(worst_slip < 1e-6, "slip error {worst_slip:e} rad/s");
    }

    #[test]
    fn unknown_joints_are_ignored() {
        let robot = Robot::load("armar3").unwrap();
        let mut fm = ForwardModel::new(&robot);
        let mut qd = vec![0.0; robot.nq()];
        qd[robot.model.q_index("Platform_Yaw").unwrap()] = 1.0;
        let q = vec![0.0; robot.nq()];
        let r = fm.predict(&robot, &q, &qd, 2.0).unwrap();
        assert_eq!(r.gyro, Vector3::zeros());
        qd[robot.model.q_index("Hip_Yaw").unwrap()] = 0.5;
        let r = fm.predict(&robot, &q, &qd, 2.0).unwrap();
        assert!((r.gyro.z - 0.5).abs() < 1e-12);
        // Turning left moves the scene right in the image.
        assert!(r.slip.u > 0.4, "{:?}", r.slip);
    }
}
