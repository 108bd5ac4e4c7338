//! Mass properties of the robot's links for the MuJoCo world, and the joint-space inertia
//! they give each joint (the diagonal of the mass matrix, `M_ii`), from which the actuators'
//! gains follow ([`crate::mjcf::Drive`]).
//!
//! Our URDFs carry no `<inertial>` (the gaze controller is kinematic), so every link gets a
//! uniform box: its mass and size are documented estimates for ARMAR-III (docs/mujoco.md,
//! "Mass properties"), and a small default for any link of another robot.

use gazestab_core::kinematics::{forward_kinematics, Data};
use gazestab_core::model::JointType;
use gazestab_core::robot::Robot;
use nalgebra::{Matrix3, Point3, Vector3};

/// A link's mass as a uniform solid box.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinkMass {
    /// Mass (kg).
    pub mass_kg: f64,
    /// Half sizes of the box along the link frame's axes (m).
    pub half_size_m: [f64; 3],
    /// Centre of the box in the link frame (m).
    pub centre_m: [f64; 3],
}

impl LinkMass {
    /// Rotational inertia about the box's centre, in the link frame (kg·m²): a uniform box,
    /// `I_xx = m (b² + c²) / 3` with half sizes `a, b, c`.
    pub fn inertia_about_centre(&self) -> Matrix3<f64> {
        let [a, b, c] = self.half_size_m;
        let m = self.mass_kg / 3.0;
        Matrix3::from_diagonal(&Vector3::new(
            m * (b * b + c * c),
            m * (a * a + c * c),
            m * (a * a + b * b),
        ))
    }
}

/// The default for a link without an estimate: 50 g in a 4 cm cube at its origin (a light
/// bracket; keeps MuJoCo's moving bodies massive without changing the dynamics much).
pub const DEFAULT_LINK: LinkMass = LinkMass {
    mass_kg: 0.05,
    half_size_m: [0.02, 0.02, 0.02],
    centre_m: [0.0, 0.0, 0.0],
};

/// Documented estimates for the links of the built-in ARMAR-III (docs/mujoco.md): the whole
/// robot is about 135 kg (Asfour et al., Humanoids 2006), most of it in the holonomic
/// platform (batteries, drives) and the upper body with its two 7-DoF arms; the head with
/// its 7 DoF and four cameras is a few kilograms.
const ARMAR3: &[(&str, LinkMass)] = &[
    (
        "Platform",
        LinkMass {
            mass_kg: 70.0,
            half_size_m: [0.35, 0.35, 0.30],
            centre_m: [0.0, 0.0, 0.30],
        },
    ),
    (
        "Hip",
        LinkMass {
            mass_kg: 50.0,
            half_size_m: [0.15, 0.30, 0.30],
            centre_m: [-0.035, 0.0, 0.30],
        },
    ),
    (
        "Neck_1_Link",
        LinkMass {
            mass_kg: 0.5,
            half_size_m: [0.03, 0.03, 0.03],
            centre_m: [0.0, 0.0, 0.03],
        },
    ),
    (
        "Neck_2_Link",
        LinkMass {
            mass_kg: 0.5,
            half_size_m: [0.03, 0.03, 0.03],
            centre_m: [0.0, 0.0, 0.05],
        },
    ),
    (
        "Neck_3_Link",
        LinkMass {
            mass_kg: 0.8,
            half_size_m: [0.04, 0.04, 0.05],
            centre_m: [0.0, 0.0, 0.07],
        },
    ),
    (
        "Head",
        LinkMass {
            mass_kg: 3.0,
            half_size_m: [0.10, 0.12, 0.10],
            centre_m: [0.02, 0.0, 0.06],
        },
    ),
    (
        "Eyes",
        LinkMass {
            mass_kg: 0.3,
            half_size_m: [0.03, 0.08, 0.02],
            centre_m: [0.01, 0.0, 0.0],
        },
    ),
    (
        "EyeLeft",
        LinkMass {
            mass_kg: 0.12,
            half_size_m: [0.025, 0.02, 0.02],
            centre_m: [0.015, 0.0, 0.0],
        },
    ),
    (
        "EyeRight",
        LinkMass {
            mass_kg: 0.12,
            half_size_m: [0.025, 0.02, 0.02],
            centre_m: [0.015, 0.0, 0.0],
        },
    ),
];

/// The mass of link `link` of `robot`: for the robot named `armar3`, the estimate of its link
/// by name (`None` for its massless frames); for another robot, [`DEFAULT_LINK`] on every link
/// that a moving joint carries directly and `None` on fixed frames. The root (the world) has
/// none.
pub fn link_mass(robot: &Robot, link: usize) -> Option<LinkMass> {
    if link == 0 {
        return None;
    }
    let name = robot.model.links[link].name.as_str();
    if robot.name == "armar3" {
        if let Some((_, m)) = ARMAR3.iter().find(|(n, _)| *n == name) {
            return Some(*m);
        }
        // Frames (NeckBase, HeadCenter, cameras, optical frames) carry no mass of their own.
        return None;
    }
    // Another robot: a default mass on every link that a joint moves, so that MuJoCo's moving
    // bodies have inertia; fixed frames merged into their parent get none.
    let joint = robot.model.links[link].parent_joint?;
    (robot.model.joints[joint].kind != JointType::Fixed).then_some(DEFAULT_LINK)
}

/// `M_ii` for every joint in `q` order at configuration `q`: the inertia of the subtree below
/// the joint about its axis (kg·m², rotational joints) or its mass (kg, prismatic joints),
/// which is exactly the diagonal of the joint-space mass matrix (composite rigid body).
pub fn joint_inertias(robot: &Robot, q: &[f64]) -> Vec<f64> {
    let model = &robot.model;
    let mut data = Data::new(model);
    // Cannot fail for a q of the model's length; a shorter one gives the zero pose.
    let _ = forward_kinematics(model, &mut data, q);
    let masses: Vec<Option<LinkMass>> = (0..model.links.len())
        .map(|l| link_mass(robot, l))
        .collect();
    let mut out = Vec::with_capacity(model.nq());
    for qi in 0..model.nq() {
        let j = model.q_joints[qi];
        let joint = &model.joints[j];
        let axis = data.joint_axis[j];
        let origin = data.link_pose[joint.child_link].translation.vector;
        let mut total = 0.0;
        for (l, m) in masses.iter().enumerate() {
            let Some(m) = m else { continue };
            if !moves(robot, j, l) {
                continue;
            }
            if joint.kind.is_rotational() {
                let pose = &data.link_pose[l];
                let c = pose * Point3::from(m.centre_m);
                let r = c.coords - origin;
                let perp = r - axis * r.dot(&axis);
                let rot = pose.rotation.to_rotation_matrix();
                let i_world = rot.matrix() * m.inertia_about_centre() * rot.matrix().transpose();
                total += m.mass_kg * perp.norm_squared() + axis.dot(&(i_world * axis));
            } else {
                total += m.mass_kg;
            }
        }
        out.push(total);
    }
    out
}

/// True if joint `j` is on the path from the root to link `l` (`l` is below `j`).
fn moves(robot: &Robot, j: usize, mut l: usize) -> bool {
    let model = &robot.model;
    while let Some(pj) = model.links[l].parent_joint {
        if pj == j {
            return true;
        }
        l = model.joints[pj].parent_link;
    }
    false
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn armar3_inertias_are_positive_and_ordered() {
        let robot = Robot::load("armar3").unwrap();
        let i = joint_inertias(&robot, &vec![0.0; robot.nq()]);
        let at = |n: &str| i[robot.model.q_index(n).unwrap()];
        for (qi, v) in i.iter().enumerate() {
            assert!(*v > 0.0, "joint {} has M_ii {v}", robot.joint_name(qi));
        }
        // The platform carries everything, the hip less, the eyes almost nothing.
        assert!(at("Platform_Yaw") > at("Hip_Yaw"));
        assert!(at("Hip_Yaw") > at("Neck_3_Yaw"));
        assert!(at("Neck_3_Yaw") > at("Eye_Left"));
        // An eye's 0.12 kg box spinning about its own vertical axis through x = 0: a box of
        // half sizes (0.025, 0.02, 0.02) offset 1.5 cm along x.
        let eye = 0.12 * ((0.025f64.powi(2) + 0.02f64.powi(2)) / 3.0 + 0.015f64.powi(2));
        assert!((at("Eye_Left") - eye).abs() < 1e-12, "{}", at("Eye_Left"));
    }
}
