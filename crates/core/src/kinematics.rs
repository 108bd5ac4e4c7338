//! Forward kinematics, link velocities and geometric Jacobians on a reusable [`Data`]
//! workspace (Pinocchio-style: the [`Model`] never changes, `Data` is overwritten).
//!
//! Conventions: every quantity is in the world frame (the URDF root link's frame). A twist is
//! `[v; ω]`: linear velocity of a point first, angular velocity second, as in eq. (8) of the
//! paper. Nothing here allocates once the `Data` exists.

use crate::model::{JointType, Model};
use nalgebra::{Isometry3, Matrix6xX, Translation3, UnitQuaternion, Vector3};
use std::fmt;

/// Wrong-sized input to a kinematics call.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum KinematicsError {
    /// `q` or `q̇` does not have [`Model::nq`] entries.
    WrongLength {
        /// What the model needs.
        expected: usize,
        /// What was given.
        got: usize,
    },
    /// A link index is out of range.
    NoSuchLink(usize),
}

impl fmt::Display for KinematicsError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            KinematicsError::WrongLength { expected, got } => write!(
                f,
                "joint vector has {got} entries, the model has {expected} joint variables"
            ),
            KinematicsError::NoSuchLink(i) => write!(f, "no link with index {i}"),
        }
    }
}

impl std::error::Error for KinematicsError {}

/// Mutable workspace of the kinematics algorithms, sized once for a [`Model`].
#[derive(Debug, Clone)]
pub struct Data {
    /// World pose of every link frame (`world_from_link`), in [`Model::links`] order.
    pub link_pose: Vec<Isometry3<f64>>,
    /// World angular velocity of every link (rad/s).
    pub link_angular_velocity: Vec<Vector3<f64>>,
    /// World linear velocity of every link frame's origin (m/s).
    pub link_linear_velocity: Vec<Vector3<f64>>,
    /// World direction of every joint's axis (unit).
    pub joint_axis: Vec<Vector3<f64>>,
    /// A 6×nq scratch Jacobian, for callers that want one without allocating.
    pub jacobian: Matrix6xX<f64>,
}

impl Data {
    /// Allocates a workspace for `model`, at the zero configuration.
    pub fn new(model: &Model) -> Data {
        let n = model.links.len();
        let mut data = Data {
            link_pose: vec![Isometry3::identity(); n],
            link_angular_velocity: vec![Vector3::zeros(); n],
            link_linear_velocity: vec![Vector3::zeros(); n],
            joint_axis: vec![Vector3::x(); model.joints.len()],
            jacobian: Matrix6xX::zeros(model.nq()),
        };
        let zeros = vec![0.0; model.nq()];
        // Cannot fail: `zeros` has the model's length.
        let _ = forward_velocities(model, &mut data, &zeros, &zeros);
        data
    }

    /// The world pose of link `link` computed by the last forward pass.
    pub fn pose(&self, link: usize) -> &Isometry3<f64> {
        &self.link_pose[link]
    }
}

fn check_len(model: &Model, v: &[f64]) -> Result<(), KinematicsError> {
    if v.len() == model.nq() {
        Ok(())
    } else {
        Err(KinematicsError::WrongLength {
            expected: model.nq(),
            got: v.len(),
        })
    }
}

/// World pose of every link for configuration `q` (rad or m, in `q` order).
pub fn forward_kinematics(
    model: &Model,
    data: &mut Data,
    q: &[f64],
) -> Result<(), KinematicsError> {
    check_len(model, q)?;
    data.link_pose[0] = Isometry3::identity();
    for (ji, joint) in model.joints.iter().enumerate() {
        let parent = data.link_pose[joint.parent_link];
        let mut pose = parent * joint.parent_from_joint;
        let qi = joint.q_index.map_or(0.0, |i| q[i]);
        match joint.kind {
            JointType::Revolute | JointType::Continuous => {
                pose *= UnitQuaternion::from_axis_angle(&joint.axis, qi);
            }
            JointType::Prismatic => {
                pose *= Translation3::from(joint.axis.into_inner() * qi);
            }
            JointType::Fixed => {}
        }
        data.joint_axis[ji] = pose.rotation * joint.axis.into_inner();
        data.link_pose[joint.child_link] = pose;
    }
    Ok(())
}

/// Poses plus the world angular velocity and the world linear velocity of the origin of
/// every link, for configuration `q` and joint velocities `qd`.
pub fn forward_velocities(
    model: &Model,
    data: &mut Data,
    q: &[f64],
    qd: &[f64],
) -> Result<(), KinematicsError> {
    check_len(model, qd)?;
    forward_kinematics(model, data, q)?;
    data.link_angular_velocity[0] = Vector3::zeros();
    data.link_linear_velocity[0] = Vector3::zeros();
    for (ji, joint) in model.joints.iter().enumerate() {
        let p = joint.parent_link;
        let c = joint.child_link;
        let r = data.link_pose[c].translation.vector - data.link_pose[p].translation.vector;
        let mut w = data.link_angular_velocity[p];
        let mut v = data.link_linear_velocity[p] + w.cross(&r);
        let rate = joint.q_index.map_or(0.0, |i| qd[i]);
        match joint.kind {
            JointType::Revolute | JointType::Continuous => w += data.joint_axis[ji] * rate,
            JointType::Prismatic => v += data.joint_axis[ji] * rate,
            JointType::Fixed => {}
        }
        data.link_angular_velocity[c] = w;
        data.link_linear_velocity[c] = v;
    }
    Ok(())
}

/// Geometric Jacobian (6×nq, rows `[v; ω]`, world frame) of the point `point` (world
/// coordinates) rigidly attached to link `link`, at the configuration of the last
/// [`forward_kinematics`] call. Columns of joints that do not move the link are zero.
pub fn point_jacobian(
    model: &Model,
    data: &Data,
    link: usize,
    point: &Vector3<f64>,
    out: &mut Matrix6xX<f64>,
) -> Result<(), KinematicsError> {
    if link >= model.links.len() {
        return Err(KinematicsError::NoSuchLink(link));
    }
    if out.ncols() != model.nq() {
        return Err(KinematicsError::WrongLength {
            expected: model.nq(),
            got: out.ncols(),
        });
    }
    out.fill(0.0);
    let mut l = link;
    while let Some(ji) = model.links[l].parent_joint {
        let joint = &model.joints[ji];
        if let Some(col) = joint.q_index {
            let axis = data.joint_axis[ji];
            let (lin, ang) = match joint.kind {
                JointType::Prismatic => (axis, Vector3::zeros()),
                _ => {
                    let origin = data.link_pose[joint.child_link].translation.vector;
                    (axis.cross(&(point - origin)), axis)
                }
            };
            out.fixed_view_mut::<3, 1>(0, col).copy_from(&lin);
            out.fixed_view_mut::<3, 1>(3, col).copy_from(&ang);
        }
        l = joint.parent_link;
    }
    Ok(())
}

/// Geometric Jacobian (6×nq, rows `[v; ω]`, world frame) of the origin of link `link`.
pub fn link_jacobian(
    model: &Model,
    data: &Data,
    link: usize,
    out: &mut Matrix6xX<f64>,
) -> Result<(), KinematicsError> {
    let origin = data
        .link_pose
        .get(link)
        .ok_or(KinematicsError::NoSuchLink(link))?
        .translation
        .vector;
    point_jacobian(model, data, link, &origin, out)
}

#[cfg(test)]
mod tests;

/// Test fixtures shared with other modules' tests.
#[cfg(test)]
pub(crate) mod tests_support {
    pub(crate) use super::tests::OTHER_HEAD;
}
