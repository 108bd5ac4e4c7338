//! The robot's kinematic tree: an immutable [`Model`] built once from a URDF.
//!
//! Following Pinocchio's layout (see `STYLE.md`), links are stored in topological order
//! (every link after its parent) and each non-root link has exactly one parent joint, so a
//! forward pass is one loop over a flat array. Mutable state lives apart, in
//! [`crate::kinematics::Data`].

mod error;
mod urdf;
mod xml_limits;

pub use error::ModelError;
pub use xml_limits::{MAX_URDF_BYTES, MAX_URDF_DEPTH};

use nalgebra::{Isometry3, Unit, Vector3};

/// The kind of motion a joint allows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JointType {
    /// Rotation about `axis`, between `lower` and `upper`.
    Revolute,
    /// Rotation about `axis`, unlimited.
    Continuous,
    /// Translation along `axis`, between `lower` and `upper` (metres).
    Prismatic,
    /// No motion; consumes no configuration variable.
    Fixed,
}

impl JointType {
    /// The URDF spelling of the type.
    pub fn as_str(self) -> &'static str {
        match self {
            JointType::Revolute => "revolute",
            JointType::Continuous => "continuous",
            JointType::Prismatic => "prismatic",
            JointType::Fixed => "fixed",
        }
    }

    /// True for revolute and continuous joints.
    pub fn is_rotational(self) -> bool {
        matches!(self, JointType::Revolute | JointType::Continuous)
    }
}

/// One joint of the tree, as read from the URDF.
#[derive(Debug, Clone)]
pub struct Joint {
    /// The joint's URDF name.
    pub name: String,
    /// Motion type.
    pub kind: JointType,
    /// Index of the parent link in [`Model::links`].
    pub parent_link: usize,
    /// Index of the child link in [`Model::links`].
    pub child_link: usize,
    /// Pose of the joint frame (= child link frame at zero motion) in the parent link frame.
    pub parent_from_joint: Isometry3<f64>,
    /// Unit motion axis, in the joint frame.
    pub axis: Unit<Vector3<f64>>,
    /// Lower position limit (rad or m); `-inf` for continuous joints.
    pub lower: f64,
    /// Upper position limit (rad or m); `+inf` for continuous joints.
    pub upper: f64,
    /// Velocity limit (rad/s or m/s); `+inf` when the URDF gives none.
    pub velocity_limit: f64,
    /// Index of this joint's variable in `q`, `None` for fixed joints.
    pub q_index: Option<usize>,
}

/// One link of the tree.
#[derive(Debug, Clone)]
pub struct Link {
    /// The link's URDF name.
    pub name: String,
    /// Index of the joint whose child this link is; `None` for the root.
    pub parent_joint: Option<usize>,
}

/// An immutable kinematic tree.
#[derive(Debug, Clone)]
pub struct Model {
    /// The robot's URDF name.
    pub name: String,
    /// Links in topological order; `links[0]` is the root.
    pub links: Vec<Link>,
    /// Joints, indexed so that `links[i].parent_joint` points into it.
    pub joints: Vec<Joint>,
    /// For each configuration variable, the index of its joint in [`Model::joints`].
    pub q_joints: Vec<usize>,
}

impl Model {
    /// Parses a URDF document. `source` names the file in error messages.
    pub fn from_urdf_str(urdf: &str, source: &str) -> Result<Model, ModelError> {
        urdf::parse(urdf, source)
    }

    /// Reads and parses a URDF file.
    pub fn from_urdf_file(path: &std::path::Path) -> Result<Model, ModelError> {
        let source = path.display().to_string();
        // The size first: a file too large to be a URDF is not read into memory.
        if let Ok(meta) = std::fs::metadata(path) {
            if meta.len() > MAX_URDF_BYTES {
                return Err(ModelError::Limit {
                    source_name: source,
                    problem: xml_limits::too_large(meta.len()),
                });
            }
        }
        let text = std::fs::read_to_string(path).map_err(|e| ModelError::Io {
            source_name: source.clone(),
            message: e.to_string(),
        })?;
        urdf::parse(&text, &source)
    }

    /// Number of configuration variables (non-fixed joints).
    pub fn nq(&self) -> usize {
        self.q_joints.len()
    }

    /// Index of the link called `name`.
    pub fn link_index(&self, name: &str) -> Option<usize> {
        self.links.iter().position(|l| l.name == name)
    }

    /// Index of the joint called `name`.
    pub fn joint_index(&self, name: &str) -> Option<usize> {
        self.joints.iter().position(|j| j.name == name)
    }

    /// Index in `q` of the (non-fixed) joint called `name`.
    pub fn q_index(&self, name: &str) -> Option<usize> {
        self.joint_index(name).and_then(|j| self.joints[j].q_index)
    }

    /// Names of the configuration variables, in `q` order.
    pub fn q_names(&self) -> impl Iterator<Item = &str> {
        self.q_joints.iter().map(|&j| self.joints[j].name.as_str())
    }

    /// Lower and upper position limits of configuration variable `i`.
    pub fn q_limits(&self, i: usize) -> (f64, f64) {
        let j = &self.joints[self.q_joints[i]];
        (j.lower, j.upper)
    }

    /// True if configuration variable `qi` moves link `link` (lies on its path to the root).
    pub fn moves_link(&self, qi: usize, link: usize) -> bool {
        let target = self.q_joints[qi];
        let mut l = link;
        while let Some(j) = self.links[l].parent_joint {
            if j == target {
                return true;
            }
            l = self.joints[j].parent_link;
        }
        false
    }
}
