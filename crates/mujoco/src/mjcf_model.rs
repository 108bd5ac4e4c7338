//! Our kinematic model from an MJCF document (a robot described only in MJCF): the
//! `<worldbody>` body tree, each body's `pos`/`quat`, its `hinge`/`slide` joints (`axis`,
//! `pos` anchor, `range`), and its `site`s and `camera`s as fixed frames, so that a head
//! configuration can name MJCF joints, a site for the IMU and a camera.
//!
//! Frames: a body becomes a link at its MJCF frame. A joint with an anchor `pos` becomes a
//! link at the anchor (the joint rotates about its axis there) followed by a fixed joint back
//! to the body's frame; several joints in one body become a chain in document order. A site
//! `S` becomes a link `S`; a camera `C` becomes a link `C` (MuJoCo's camera frame: looks along
//! −z, y up) and a link `C_optical` (z forward, x right, y down: rotated by π about x), the
//! frame our camera model uses.
//!
//! Supported: `<compiler angle="radian">` (required when a joint has a `range`: MJCF's
//! default unit is degrees), `pos`, `quat` (w x y z). Orientation by `euler`, `axisangle`,
//! `xyaxes` or `zaxis`, `<default>` classes, `<include>`, `ball` and `free` joints are refused
//! with an error naming the element.

use gazestab_core::model::{Joint, JointType, Link, Model};
use gazestab_core::robot::{HeadFile, Robot};
use nalgebra::{Isometry3, Quaternion, Translation3, Unit, UnitQuaternion, Vector3};
use quick_xml::events::{BytesStart, Event};
use quick_xml::Reader;

/// Velocity limit given to MJCF joints (rad/s or m/s): MJCF has no such attribute; a head
/// configuration's `[limits.velocity]` overrides it.
pub const DEFAULT_VELOCITY_LIMIT: f64 = 3.0;

/// Parses `xml` (named `source` in errors) into our kinematic model.
pub fn model_from_mjcf(xml: &str, source: &str) -> Result<Model, String> {
    let err = |m: String| format!("{source}: {m}");
    let mut reader = Reader::from_str(xml);
    let mut model = Model {
        name: String::new(),
        links: vec![Link {
            name: "world".into(),
            parent_joint: None,
        }],
        joints: Vec::new(),
        q_joints: Vec::new(),
    };
    let mut radian = false;
    let mut in_world = false;
    // Per open <body> (the world at the bottom): its link once made, or what makes it.
    let mut stack: Vec<Open> = Vec::new();
    loop {
        let ev = reader.read_event().map_err(|e| {
            err(format!(
                "XML error at byte {}: {e}",
                reader.buffer_position()
            ))
        })?;
        match ev {
            Event::Eof => break,
            Event::Start(e) => {
                handle_start(&e, &mut model, &mut radian, &mut in_world, &mut stack)
                    .map_err(&err)?;
            }
            Event::Empty(e) => {
                let is_body = e.name().as_ref() == b"body";
                handle_start(&e, &mut model, &mut radian, &mut in_world, &mut stack)
                    .map_err(&err)?;
                if is_body && in_world {
                    close_body(&mut model, &mut stack);
                }
            }
            Event::End(e) => match e.name().as_ref() {
                b"worldbody" => in_world = false,
                b"body" if in_world => close_body(&mut model, &mut stack),
                _ => {}
            },
            _ => {}
        }
    }
    if model.links.len() < 2 {
        return Err(err("no <body> in <worldbody>".into()));
    }
    Ok(model)
}

/// An open `<body>`: its link, or (until a joint, a site, a camera or a child makes it) its
/// name, its pose in the parent's frame and the parent's link.
enum Open {
    Made(usize),
    Pending(String, Isometry3<f64>, usize),
}

/// The link of the innermost open body, made (fixed to its parent) if still pending.
fn body_link(model: &mut Model, stack: &mut [Open]) -> usize {
    match stack.last_mut() {
        None => 0,
        Some(Open::Made(l)) => *l,
        Some(open) => {
            let Open::Pending(name, pose, parent) = std::mem::replace(open, Open::Made(0)) else {
                unreachable!()
            };
            let l = add_link(
                model,
                name.clone(),
                parent,
                fixed(format!("{name}_fixed"), pose),
            );
            *open = Open::Made(l);
            l
        }
    }
}

fn close_body(model: &mut Model, stack: &mut Vec<Open>) {
    body_link(model, stack);
    stack.pop();
}

/// The attribute `key` of `e`, unescaped.
fn attr(e: &BytesStart, key: &str) -> Result<Option<String>, String> {
    for a in e.attributes() {
        let a = a.map_err(|x| format!("bad attribute: {x}"))?;
        if a.key.as_ref() == key.as_bytes() {
            return a
                .unescape_value()
                .map(|v| Some(v.into_owned()))
                .map_err(|x| format!("attribute {key}: {x}"));
        }
    }
    Ok(None)
}

fn numbers(e: &BytesStart, key: &str, n: usize, what: &str) -> Result<Option<Vec<f64>>, String> {
    let Some(v) = attr(e, key)? else {
        return Ok(None);
    };
    let parsed: Result<Vec<f64>, _> = v.split_whitespace().map(str::parse::<f64>).collect();
    match parsed {
        Ok(p) if p.len() == n && p.iter().all(|x| x.is_finite()) => Ok(Some(p)),
        _ => Err(format!("{what}: {key}=\"{v}\" is not {n} finite numbers")),
    }
}

/// `pos` and `quat` of an element (identity if absent); other orientations are refused.
fn frame(e: &BytesStart, what: &str) -> Result<Isometry3<f64>, String> {
    for k in [
        "euler",
        "axisangle",
        "xyaxes",
        "zaxis",
        "class",
        "childclass",
    ] {
        if attr(e, k)?.is_some() {
            return Err(format!(
                "{what}: attribute '{k}' is not supported (give pos and quat)"
            ));
        }
    }
    let p = numbers(e, "pos", 3, what)?.unwrap_or_else(|| vec![0.0; 3]);
    let q = numbers(e, "quat", 4, what)?.unwrap_or_else(|| vec![1.0, 0.0, 0.0, 0.0]);
    let quat = Quaternion::new(q[0], q[1], q[2], q[3]);
    if quat.norm() < 1e-12 {
        return Err(format!("{what}: quat is zero"));
    }
    Ok(Isometry3::from_parts(
        Translation3::new(p[0], p[1], p[2]),
        UnitQuaternion::from_quaternion(quat),
    ))
}

fn add_link(model: &mut Model, name: String, parent: usize, joint: Joint) -> usize {
    let child = model.links.len();
    let ji = model.joints.len();
    model.links.push(Link {
        name,
        parent_joint: Some(ji),
    });
    let mut joint = joint;
    joint.parent_link = parent;
    joint.child_link = child;
    if joint.kind != JointType::Fixed {
        joint.q_index = Some(model.q_joints.len());
        model.q_joints.push(ji);
    }
    model.joints.push(joint);
    child
}

fn fixed(name: String, pose: Isometry3<f64>) -> Joint {
    Joint {
        name,
        kind: JointType::Fixed,
        parent_link: 0,
        child_link: 0,
        parent_from_joint: pose,
        axis: Vector3::x_axis(),
        lower: 0.0,
        upper: 0.0,
        velocity_limit: 0.0,
        q_index: None,
    }
}

fn handle_start(
    e: &BytesStart,
    model: &mut Model,
    radian: &mut bool,
    in_world: &mut bool,
    stack: &mut Vec<Open>,
) -> Result<(), String> {
    let tag = String::from_utf8_lossy(e.name().as_ref()).into_owned();
    match tag.as_str() {
        "mujoco" => model.name = attr(e, "model")?.unwrap_or_else(|| "mjcf".into()),
        "compiler" => {
            if let Some(a) = attr(e, "angle")? {
                *radian = a == "radian";
            }
        }
        "include" | "default" => {
            return Err(format!("<{tag}> is not supported"));
        }
        "worldbody" => {
            *in_world = true;
            stack.clear();
            stack.push(Open::Made(0));
        }
        "body" if *in_world => {
            let name = attr(e, "name")?
                .ok_or_else(|| format!("<body> #{} has no name", model.links.len()))?;
            if model.links.iter().any(|l| l.name == name) {
                return Err(format!("body '{name}': the name is used twice"));
            }
            let pose = frame(e, &format!("body '{name}'"))?;
            let parent = body_link(model, stack);
            stack.push(Open::Pending(name, pose, parent));
        }
        "joint" | "freejoint" if *in_world => {
            let Some(Open::Pending(body, pose, parent)) = stack.last() else {
                let body = match stack.last() {
                    Some(Open::Made(l)) if *l > 0 => model.links[*l].name.clone(),
                    _ => return Err(format!("a <{tag}> outside any <body>")),
                };
                return Err(format!(
                    "body '{body}': a joint after another joint, a site, a camera or a child body is not supported; give each joint its own body, first in it"
                ));
            };
            let (body, pose, parent) = (body.clone(), *pose, *parent);
            let name = attr(e, "name")?
                .ok_or_else(|| format!("a <joint> of body '{body}' has no name"))?;
            let what = format!("joint '{name}'");
            let kind = match (tag.as_str(), attr(e, "type")?.as_deref()) {
                ("freejoint", _) | (_, Some("free")) | (_, Some("ball")) => {
                    return Err(format!("{what}: only hinge and slide joints are supported"))
                }
                (_, None) | (_, Some("hinge")) => JointType::Revolute,
                (_, Some("slide")) => JointType::Prismatic,
                (_, Some(t)) => return Err(format!("{what}: unknown type '{t}'")),
            };
            let axis = numbers(e, "axis", 3, &what)?.unwrap_or_else(|| vec![0.0, 0.0, 1.0]);
            let axis = Unit::try_new(Vector3::new(axis[0], axis[1], axis[2]), 1e-12)
                .ok_or_else(|| format!("{what}: axis is zero"))?;
            let anchor = numbers(e, "pos", 3, &what)?.unwrap_or_else(|| vec![0.0; 3]);
            let anchor = Vector3::new(anchor[0], anchor[1], anchor[2]);
            let range = numbers(e, "range", 2, &what)?;
            let limited = attr(e, "limited")?.as_deref() != Some("false") && range.is_some();
            let (mut lower, mut upper) = match (limited, &range) {
                (true, Some(r)) => (r[0], r[1]),
                _ => (f64::NEG_INFINITY, f64::INFINITY),
            };
            if limited && kind == JointType::Revolute && !*radian {
                lower = lower.to_radians();
                upper = upper.to_radians();
            }
            if limited && lower > upper {
                return Err(format!("{what}: range {lower} > {upper}"));
            }
            let kind = if kind == JointType::Revolute && !limited {
                JointType::Continuous
            } else {
                kind
            };
            // The joint turns (or slides) about its axis through the anchor: a link at the
            // anchor, then the body's own frame fixed to it.
            let joint = Joint {
                name: name.clone(),
                kind,
                parent_link: 0,
                child_link: 0,
                parent_from_joint: pose * Isometry3::translation(anchor.x, anchor.y, anchor.z),
                axis,
                lower,
                upper,
                velocity_limit: DEFAULT_VELOCITY_LIMIT,
                q_index: None,
            };
            let at_anchor = add_link(model, format!("{name}_anchor"), parent, joint);
            let link = add_link(
                model,
                body.clone(),
                at_anchor,
                fixed(
                    format!("{body}_from_{name}"),
                    Isometry3::translation(-anchor.x, -anchor.y, -anchor.z),
                ),
            );
            if let Some(top) = stack.last_mut() {
                *top = Open::Made(link);
            }
        }
        "site" | "camera" if *in_world => {
            let body = body_link(model, stack);
            let name = attr(e, "name")?.ok_or_else(|| {
                format!("a <{tag}> in body '{}' has no name", model.links[body].name)
            })?;
            if model.links.iter().any(|l| l.name == name) {
                return Err(format!("{tag} '{name}': the name is used twice"));
            }
            let pose = frame(e, &format!("{tag} '{name}'"))?;
            let link = add_link(
                model,
                name.clone(),
                body,
                fixed(format!("{name}_fixed"), pose),
            );
            if tag == "camera" {
                let flip =
                    UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI);
                add_link(
                    model,
                    format!("{name}_optical"),
                    link,
                    fixed(
                        format!("{name}_optical_fixed"),
                        Isometry3::from_parts(Translation3::identity(), flip),
                    ),
                );
            }
        }
        _ => {}
    }
    Ok(())
}

/// A robot described only in MJCF: the head configuration TOML at `path` whose `urdf` key
/// names an MJCF file (relative to it), its joints, IMU link (an MJCF site) and camera link (an
/// MJCF camera's `<name>_optical` frame) named as [`model_from_mjcf`] makes them. Errors name
/// the file and the key.
pub fn robot_from_mjcf_file(path: &std::path::Path) -> Result<Robot, String> {
    let head_source = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| format!("{head_source}: {e}"))?;
    let file: HeadFile =
        toml::from_str(&text).map_err(|e| format!("{head_source}: {}", e.message()))?;
    let mjcf = path
        .parent()
        .unwrap_or_else(|| std::path::Path::new("."))
        .join(&file.urdf);
    let mjcf_source = mjcf.display().to_string();
    let xml = std::fs::read_to_string(&mjcf)
        .map_err(|e| format!("{head_source}: urdf: {mjcf_source}: {e}"))?;
    let model = model_from_mjcf(&xml, &mjcf_source)?;
    Robot::from_parts(file, &head_source, model, &mjcf_source).map_err(|e| e.to_string())
}

/// True if `path` is a head configuration TOML whose `urdf` key names an MJCF (`.xml`) file.
pub fn is_mjcf_head(path: &std::path::Path) -> bool {
    let Ok(text) = std::fs::read_to_string(path) else {
        return false;
    };
    let Ok(table) = text.parse::<toml::Table>() else {
        return false;
    };
    table
        .get("urdf")
        .and_then(|v| v.as_str())
        .is_some_and(|f| f.to_ascii_lowercase().ends_with(".xml"))
}

#[cfg(test)]
mod tests {
    use super::*;

    const HEAD: &str = include_str!("../../../tests/data/robots/mjhead/mjhead.xml");

    #[test]
    fn the_mjcf_head_has_its_joints_sites_and_cameras() {
        let m = model_from_mjcf(HEAD, "mjhead.xml").unwrap();
        let q: Vec<&str> = m.q_names().collect();
        assert_eq!(
            q,
            [
                "torso_yaw",
                "neck_yaw",
                "neck_pitch",
                "eye_tilt",
                "eye_left_pan",
                "eye_right_pan"
            ]
        );
        for l in [
            "torso",
            "head",
            "imu",
            "cam_left",
            "cam_left_optical",
            "eye_right",
        ] {
            assert!(m.link_index(l).is_some(), "no link {l}");
        }
        let j = &m.joints[m.joint_index("eye_tilt").unwrap()];
        assert_eq!((j.lower, j.upper), (-0.4, 0.2));
        assert_eq!(j.kind, JointType::Revolute);
    }

    #[test]
    fn unsupported_mjcf_is_refused_by_name() {
        let e = model_from_mjcf(
            "<mujoco><worldbody><body name=\"b\" euler=\"0 0 1\"><joint name=\"j\"/><geom size=\"1\"/></body></worldbody></mujoco>",
            "x.xml",
        )
        .unwrap_err();
        assert!(
            e.contains("x.xml") && e.contains("body 'b'") && e.contains("euler"),
            "{e}"
        );
        let e = model_from_mjcf(
            "<mujoco><worldbody><body name=\"b\"><joint name=\"j\" type=\"ball\"/></body></worldbody></mujoco>",
            "x.xml",
        )
        .unwrap_err();
        assert!(e.contains("joint 'j'") && e.contains("hinge"), "{e}");
        let e = model_from_mjcf("<mujoco><worldbody/></mujoco>", "x.xml").unwrap_err();
        assert!(e.contains("no <body>"), "{e}");
        assert!(model_from_mjcf("<mujoco><worldbody><body", "x.xml").is_err());
    }

    #[test]
    fn a_robot_described_only_in_mjcf_is_stabilized_in_the_builtin_world() {
        use gazestab_core::control::Method;
        use gazestab_sim::experiment::{run, GeometricCamera};
        use gazestab_sim::Scenario;
        let dir = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../tests/data/robots/mjhead"
        );
        let head = std::path::Path::new(dir).join("head.toml");
        assert!(is_mjcf_head(&head));
        let robot = robot_from_mjcf_file(&head).unwrap();
        assert_eq!(robot.nq(), 6);
        let mut s = Scenario::load("self-robot").unwrap();
        s.duration_s = 3.0;
        let index = |m: Method| {
            run(
                &robot,
                &s,
                m,
                s.controller,
                GeometricCamera::new(robot.intrinsics),
                |_, _| {},
            )
            .unwrap()
            .summary
            .stabilization_index_deg_s
        };
        let (none, ik) = (index(Method::None), index(Method::Ik));
        // The torso's yaw moves the image; the IK on the MJCF head's model removes most of it.
        assert!(none > 5.0, "{none}");
        assert!(ik < 0.2 * none, "ik {ik} none {none}");
    }

    #[test]
    fn degrees_are_the_default_angle_unit() {
        let m = model_from_mjcf(
            "<mujoco><worldbody><body name=\"b\"><joint name=\"j\" range=\"-90 45\"/></body></worldbody></mujoco>",
            "x.xml",
        )
        .unwrap();
        let j = &m.joints[m.joint_index("j").unwrap()];
        assert!((j.lower + std::f64::consts::FRAC_PI_2).abs() < 1e-15);
        assert!((j.upper - std::f64::consts::FRAC_PI_4).abs() < 1e-15);
    }
}
