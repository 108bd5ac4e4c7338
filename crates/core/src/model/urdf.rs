//! URDF → [`Model`]: parsing with `urdf-rs`, then validation and topological ordering.

use super::{Joint, JointType, Link, Model, ModelError};
use nalgebra::{Isometry3, Translation3, Unit, UnitQuaternion, Vector3};
use std::collections::HashMap;

/// Parses and validates a URDF document; `source` names it in errors.
pub(super) fn parse(text: &str, source: &str) -> Result<Model, ModelError> {
    super::xml_limits::check(text).map_err(|problem| ModelError::Limit {
        source_name: source.to_string(),
        problem,
    })?;
    let robot = urdf_rs::read_from_string(text).map_err(|e| ModelError::Parse {
        source_name: source.to_string(),
        message: e.to_string(),
    })?;
    let invalid = |element: String, problem: String| ModelError::Invalid {
        source_name: source.to_string(),
        element,
        problem,
    };

    if robot.links.is_empty() {
        return Err(invalid(
            format!("robot '{}'", robot.name),
            "has no links".into(),
        ));
    }
    let mut link_ids: HashMap<&str, usize> = HashMap::new();
    for (i, l) in robot.links.iter().enumerate() {
        if link_ids.insert(l.name.as_str(), i).is_some() {
            return Err(invalid(
                format!("link '{}'", l.name),
                "is defined twice".into(),
            ));
        }
    }
    let mut joint_names: HashMap<&str, ()> = HashMap::new();
    // For each URDF link, the URDF joint whose child it is.
    let mut parent_joint_of: Vec<Option<usize>> = vec![None; robot.links.len()];
    let mut converted: Vec<Joint> = Vec::with_capacity(robot.joints.len());
    for (ji, j) in robot.joints.iter().enumerate() {
        let element = format!("joint '{}'", j.name);
        if joint_names.insert(j.name.as_str(), ()).is_some() {
            return Err(invalid(element, "is defined twice".into()));
        }
        let kind = match &j.joint_type {
            urdf_rs::JointType::Revolute => JointType::Revolute,
            urdf_rs::JointType::Continuous => JointType::Continuous,
            urdf_rs::JointType::Prismatic => JointType::Prismatic,
            urdf_rs::JointType::Fixed => JointType::Fixed,
            other => {
                return Err(invalid(
                    element,
                    format!(
                        "type '{other:?}' is not supported (only revolute, continuous, prismatic and fixed)"
                    )
                    .to_lowercase(),
                ))
            }
        };
        if j.mimic.is_some() {
            return Err(invalid(
                element,
                "mimic joints are not supported: model the coupling in the controller configuration"
                    .into(),
            ));
        }
        let parent = *link_ids.get(j.parent.link.as_str()).ok_or_else(|| {
            invalid(
                element.clone(),
                format!("parent link '{}' does not exist", j.parent.link),
            )
        })?;
        let child = *link_ids.get(j.child.link.as_str()).ok_or_else(|| {
            invalid(
                element.clone(),
                format!("child link '{}' does not exist", j.child.link),
            )
        })?;
        if parent == child {
            return Err(invalid(
                element,
                format!("link '{}' is its own parent", j.parent.link),
            ));
        }
        if let Some(other) = parent_joint_of[child] {
            return Err(invalid(
                element,
                format!(
                    "link '{}' already has parent joint '{}': a link has one parent",
                    j.child.link, robot.joints[other].name
                ),
            ));
        }
        parent_joint_of[child] = Some(ji);

        let finite = |what: &str, v: &[f64]| -> Result<(), ModelError> {
            if v.iter().all(|x| x.is_finite()) {
                Ok(())
            } else {
                Err(invalid(
                    element.clone(),
                    format!("{what} has a NaN or infinite number: {v:?}"),
                ))
            }
        };
        finite("origin xyz", &j.origin.xyz.0)?;
        finite("origin rpy", &j.origin.rpy.0)?;
        let [x, y, z] = j.origin.xyz.0;
        let [roll, pitch, yaw] = j.origin.rpy.0;
        let parent_from_joint = Isometry3::from_parts(
            Translation3::new(x, y, z),
            UnitQuaternion::from_euler_angles(roll, pitch, yaw),
        );

        let axis_raw = Vector3::from(j.axis.xyz.0);
        let axis = if kind == JointType::Fixed {
            Unit::try_new(axis_raw, 1e-12).unwrap_or_else(Vector3::x_axis)
        } else {
            finite("axis", &j.axis.xyz.0)?;
            Unit::try_new(axis_raw, 1e-9)
                .ok_or_else(|| invalid(element.clone(), "axis is the zero vector".into()))?
        };

        let (lower, upper) = match kind {
            JointType::Revolute | JointType::Prismatic => {
                finite("limit lower/upper", &[j.limit.lower, j.limit.upper])?;
                if j.limit.lower > j.limit.upper {
                    return Err(invalid(
                        element,
                        format!(
                            "limit lower {} is greater than upper {}",
                            j.limit.lower, j.limit.upper
                        ),
                    ));
                }
                (j.limit.lower, j.limit.upper)
            }
            _ => (f64::NEG_INFINITY, f64::INFINITY),
        };
        let v = j.limit.velocity;
        if v.is_nan() || v < 0.0 {
            return Err(invalid(
                element,
                format!("limit velocity {v} must be a positive number"),
            ));
        }
        let velocity_limit = if v > 0.0 { v } else { f64::INFINITY };

        converted.push(Joint {
            name: j.name.clone(),
            kind,
            parent_link: parent,
            child_link: child,
            parent_from_joint,
            axis,
            lower,
            upper,
            velocity_limit,
            q_index: None,
        });
    }

    // The root: the one link that is nobody's child.
    let roots: Vec<usize> = (0..robot.links.len())
        .filter(|&i| parent_joint_of[i].is_none())
        .collect();
    let root = match roots.as_slice() {
        [r] => *r,
        [] => {
            return Err(invalid(
                format!("robot '{}'", robot.name),
                "every link has a parent joint: the joints form a cycle".into(),
            ))
        }
        many => {
            let names: Vec<&str> = many.iter().map(|&i| robot.links[i].name.as_str()).collect();
            return Err(invalid(
                format!("robot '{}'", robot.name),
                format!(
                    "has {} root links ({}): a URDF is one tree with one root",
                    many.len(),
                    names.join(", ")
                ),
            ));
        }
    };

    // Children of each link, in URDF joint order; depth-first preorder from the root.
    let mut children: Vec<Vec<usize>> = vec![Vec::new(); robot.links.len()];
    for (ji, j) in converted.iter().enumerate() {
        children[j.parent_link].push(ji);
    }
    let mut new_link_of = vec![usize::MAX; robot.links.len()];
    let mut links: Vec<Link> = Vec::with_capacity(robot.links.len());
    let mut joints: Vec<Joint> = Vec::with_capacity(converted.len());
    let mut stack: Vec<(usize, Option<usize>)> = vec![(root, None)];
    while let Some((urdf_link, via_joint)) = stack.pop() {
        let new_index = links.len();
        new_link_of[urdf_link] = new_index;
        let parent_joint = via_joint.map(|uj| {
            let mut j = converted[uj].clone();
            j.parent_link = new_link_of[j.parent_link];
            j.child_link = new_index;
            joints.push(j);
            joints.len() - 1
        });
        links.push(Link {
            name: robot.links[urdf_link].name.clone(),
            parent_joint,
        });
        for &cj in children[urdf_link].iter().rev() {
            stack.push((converted[cj].child_link, Some(cj)));
        }
    }
    if links.len() != robot.links.len() {
        let unreached: Vec<&str> = (0..robot.links.len())
            .filter(|&i| new_link_of[i] == usize::MAX)
            .map(|i| robot.links[i].name.as_str())
            .collect();
        return Err(invalid(
            format!("link '{}'", unreached[0]),
            format!(
                "is not reachable from root '{}': links {} form a cycle",
                robot.links[root].name,
                unreached.join(", ")
            ),
        ));
    }

    let mut q_joints = Vec::new();
    for (ji, j) in joints.iter_mut().enumerate() {
        if j.kind != JointType::Fixed {
            j.q_index = Some(q_joints.len());
            q_joints.push(ji);
        }
    }
    Ok(Model {
        name: robot.name,
        links,
        joints,
        q_joints,
    })
}
