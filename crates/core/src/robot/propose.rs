//! A head configuration proposed from a URDF alone (`gazestab init-head`): the camera, IMU,
//! eye pan and tilt, neck and perturbation joints found from the tree's structure, the joints'
//! axes at the zero pose and the names, each with the reason it was chosen. What cannot be told
//! is left as a marked TODO, which makes the file fail to load until it is filled in.
//!
//! The structure decides first: an eye is the last movable joints above a camera-like link;
//! the eye tilt is the nearest movable joint shared by the eyes (or the eye's horizontal-axis
//! joint); everything movable between the root and the eye tilt is neck or perturbation, told
//! apart by name (`neck`, `head` against `hip`, `torso`, `waist`, `platform`, `base`, …).

use crate::kinematics::Data;
use crate::model::{JointType, Model};
use nalgebra::Vector3;
use std::fmt::Write;

/// The marker of a value `init-head` could not determine (it fails to load as a joint or link
/// name, naming the key).
pub const TODO: &str = "TODO";

/// One decision of the proposal: the key, the value chosen (or `None`: a TODO) and why.
#[derive(Debug, Clone, PartialEq)]
pub struct Finding {
    /// The configuration key, e.g. `joints.eye_pan`.
    pub key: &'static str,
    /// What was chosen; `None` when nothing could be told.
    pub value: Option<String>,
    /// Why, or what the user must decide.
    pub why: String,
}

/// A proposed head configuration: its TOML text and the findings behind it.
#[derive(Debug, Clone)]
pub struct HeadProposal {
    /// The configuration file, commented.
    pub toml: String,
    /// Every decision, in the file's order.
    pub findings: Vec<Finding>,
}

impl HeadProposal {
    /// True if some value is still a TODO.
    pub fn has_todo(&self) -> bool {
        self.findings.iter().any(|f| f.value.is_none())
    }
}

/// Words of joint names that mark an unmeasured perturbation of the whole robot.
const UNKNOWN_WORDS: &[&str] = &["platform", "base", "world", "floating", "mobile", "odom"];
/// Words of joint names that mark the robot's own measured motion below the neck.
const KNOWN_WORDS: &[&str] = &[
    "hip", "torso", "waist", "trunk", "chest", "spine", "back", "leg", "knee", "ankle",
];
/// Words of joint names that mark a neck joint.
const NECK_WORDS: &[&str] = &["neck", "head"];
/// Words of link names that mark a camera.
const CAMERA_WORDS: &[&str] = &["optical", "cam", "eye"];
/// Words of link names that mark an IMU.
const IMU_WORDS: &[&str] = &["imu", "gyro", "inertial"];

fn has_word(name: &str, words: &[&str]) -> bool {
    let n = name.to_lowercase();
    words.iter().any(|w| n.contains(w))
}

/// `Some(true)` for a left-side name, `Some(false)` for a right-side one.
fn side_of_name(name: &str) -> Option<bool> {
    let n = name.to_lowercase();
    let tokens: Vec<&str> = n.split(|c: char| !c.is_ascii_alphanumeric()).collect();
    if n.contains("left") || tokens.contains(&"l") {
        Some(true)
    } else if n.contains("right") || tokens.contains(&"r") {
        Some(false)
    } else {
        None
    }
}

/// The tree seen from the links: children joints of each link, and helpers on paths.
struct Tree<'m> {
    model: &'m Model,
    data: Data,
}

impl<'m> Tree<'m> {
    fn new(model: &'m Model) -> Self {
        // At the zero configuration.
        let data = Data::new(model);
        Tree { model, data }
    }

    /// Joints from the root down to `link` (root first).
    fn path_to(&self, link: usize) -> Vec<usize> {
        let mut path = Vec::new();
        let mut l = link;
        while let Some(j) = self.model.links[l].parent_joint {
            path.push(j);
            l = self.model.joints[j].parent_link;
        }
        path.reverse();
        path
    }

    fn movable(&self, j: usize) -> bool {
        self.model.joints[j].kind != JointType::Fixed
    }

    /// Movable joints from the root down to `link` (root first).
    fn movable_path_to(&self, link: usize) -> Vec<usize> {
        self.path_to(link)
            .into_iter()
            .filter(|&j| self.movable(j))
            .collect()
    }

    /// The world direction of joint `j`'s axis at the zero pose.
    fn axis(&self, j: usize) -> Vector3<f64> {
        self.data.joint_axis[j]
    }

    fn vertical(&self, j: usize) -> bool {
        self.axis(j).z.abs() > 0.8
    }

    fn joint_name(&self, j: usize) -> &str {
        &self.model.joints[j].name
    }

    fn link_name(&self, l: usize) -> &str {
        &self.model.links[l].name
    }

    /// True if `link`'s frame is an optical frame at the zero pose: y down, z horizontal.
    fn optical(&self, link: usize) -> bool {
        let r = self.data.link_pose[link].rotation;
        let (y, z) = (r * Vector3::y(), r * Vector3::z());
        y.z < -0.9 && z.z.abs() < 0.3
    }
}

/// One eye: the camera-like link and the movable joints above it that no other eye shares.
struct Eye {
    camera: usize,
    pan: usize,
    own_tilt: Option<usize>,
    left: Option<bool>,
}

/// Proposes a head configuration for `model`, whose URDF the file will name as `urdf_path`.
pub fn propose_head(model: &Model, urdf_path: &str) -> HeadProposal {
    let tree = Tree::new(model);
    let mut findings = Vec::new();
    let mut found = |key: &'static str, value: Option<String>, why: String| {
        findings.push(Finding { key, value, why });
    };

    // Cameras: camera-like links, best candidate per last movable joint above it.
    let rank = |l: usize| -> u8 {
        let n = tree.link_name(l).to_lowercase();
        match () {
            _ if n.contains("optical") => 3,
            _ if tree.optical(l) && has_word(&n, CAMERA_WORDS) => 2,
            _ if n.contains("cam") => 1,
            _ => 0,
        }
    };
    let mut eyes: Vec<Eye> = Vec::new();
    for l in 0..model.links.len() {
        if !has_word(tree.link_name(l), CAMERA_WORDS) {
            continue;
        }
        let path = tree.movable_path_to(l);
        let Some(&pan) = path.iter().rev().find(|&&j| tree.vertical(j)) else {
            continue;
        };
        let left = side_of_name(tree.link_name(l)).or(side_of_name(tree.joint_name(pan)));
        match eyes.iter_mut().find(|e| e.pan == pan) {
            Some(e) if rank(l) > rank(e.camera) => e.camera = l,
            Some(_) => {}
            None => eyes.push(Eye {
                camera: l,
                pan,
                own_tilt: None,
                left,
            }),
        }
    }
    // A head or eye carrier named like an eye ("Eyes") hangs below the neck's yaw: an eye
    // whose pan is above another eye's is not an eye.
    let pans: Vec<(usize, Vec<usize>)> = eyes
        .iter()
        .map(|e| (e.pan, tree.movable_path_to(e.camera)))
        .collect();
    eyes.retain(|e| {
        !pans
            .iter()
            .any(|(other, path)| *other != e.pan && path.contains(&e.pan))
    });
    // An eye's own tilt: a horizontal-axis joint between the shared part and its pan.
    let shared_len = match eyes.as_slice() {
        [a, b, ..] => {
            let (pa, pb) = (
                tree.movable_path_to(a.camera),
                tree.movable_path_to(b.camera),
            );
            pa.iter().zip(&pb).take_while(|(x, y)| x == y).count()
        }
        _ => 0,
    };
    for e in &mut eyes {
        let path = tree.movable_path_to(e.camera);
        let own = &path[shared_len.min(path.len())..];
        e.own_tilt = own
            .iter()
            .rev()
            .copied()
            .find(|&j| j != e.pan && !tree.vertical(j));
    }
    // The stabilized eye: the left one by name, else the one on the left of the line of sight.
    if eyes.len() >= 2 && eyes.iter().all(|e| e.left.is_none()) {
        let pos = |e: &Eye| tree.data.link_pose[e.camera].translation.vector;
        let sight = tree.data.link_pose[eyes[0].camera].rotation * Vector3::z();
        let leftward = Vector3::z().cross(&sight);
        let (a, b) = (pos(&eyes[0]).dot(&leftward), pos(&eyes[1]).dot(&leftward));
        eyes[0].left = Some(a > b);
        eyes[1].left = Some(a <= b);
    }
    eyes.sort_by_key(|e| (e.left != Some(true), e.pan));

    let q = |j: usize| format!("\"{}\"", tree.joint_name(j));
    let (mut eye_tilt, mut eye_pan, mut followers) = (None, None, Vec::new());
    let mut camera = None;
    match eyes.first() {
        None => {
            found(
                "joints.eye_pan",
                None,
                "no link named like a camera (optical, cam, eye) below a vertical-axis joint: \
                 name the stabilized eye's pan joint"
                    .into(),
            );
        }
        Some(e) => {
            eye_pan = Some(e.pan);
            let side = match e.left {
                Some(true) => "the left eye",
                Some(false) => "the right eye (no left one found)",
                None => "the only eye found",
            };
            found(
                "joints.eye_pan",
                Some(q(e.pan)),
                format!(
                    "the last vertical-axis joint above camera link '{}': {side}",
                    tree.link_name(e.camera)
                ),
            );
            for f in &eyes[1..] {
                followers.push(f.pan);
            }
            found(
                "joints.eye_pan_follower",
                Some(
                    followers
                        .iter()
                        .map(|&j| q(j))
                        .collect::<Vec<_>>()
                        .join(", "),
                ),
                if followers.is_empty() {
                    "no other eye found".into()
                } else {
                    "the other eyes' pans, driven with the same velocity (version)".into()
                },
            );
            // The tilt: shared by the eyes if there is one, else the eye's own.
            let path = tree.movable_path_to(e.camera);
            let shared_tilt = path[..shared_len.min(path.len())]
                .iter()
                .rev()
                .copied()
                .find(|&j| !tree.vertical(j));
            eye_tilt = if eyes.len() >= 2 {
                shared_tilt.filter(|&j| path.iter().rposition(|&p| p == j) == Some(shared_len - 1))
            } else {
                None
            }
            .or(e.own_tilt)
            .or(shared_tilt);
            match eye_tilt {
                Some(t) => found(
                    "joints.eye_tilt",
                    Some(q(t)),
                    if e.own_tilt == Some(t) && eyes.len() >= 2 {
                        "the stabilized eye's own horizontal-axis joint (each eye tilts alone: \
                         the other eye's tilt is held)"
                            .into()
                    } else {
                        "the nearest horizontal-axis joint above the eyes, shared by them".into()
                    },
                ),
                None => found(
                    "joints.eye_tilt",
                    None,
                    "no horizontal-axis joint above the eye: name the eye tilt".into(),
                ),
            }
            camera = Some(e.camera);
            let why = if tree.optical(e.camera) {
                format!(
                    "in the subtree of '{}'; its frame is an optical frame at the zero pose \
                     (z forward, y down)",
                    tree.joint_name(e.pan)
                )
            } else {
                format!(
                    "in the subtree of '{}'; but its frame is NOT an optical frame (z forward, \
                     x right, y down): add a fixed joint to a link that is, and name that",
                    tree.joint_name(e.pan)
                )
            };
            found(
                "camera.link",
                Some(format!("\"{}\"", tree.link_name(e.camera))),
                why,
            );
        }
    }

    // Above the eye tilt (or the pan): neck, then perturbations, by name.
    let top_eye_joint = eye_tilt.into_iter().chain(eye_pan).min_by_key(|&j| {
        camera.map_or(0, |c| {
            tree.path_to(c).iter().position(|&p| p == j).unwrap_or(0)
        })
    });
    let above: Vec<usize> = match (camera, top_eye_joint) {
        (Some(c), Some(t)) => {
            let path = tree.movable_path_to(c);
            let end = path.iter().position(|&j| j == t).unwrap_or(0);
            path[..end].to_vec()
        }
        _ => Vec::new(),
    };
    let (mut neck, mut known, mut unknown, mut unsure) = (vec![], vec![], vec![], vec![]);
    for &j in &above {
        let n = tree.joint_name(j);
        if has_word(n, NECK_WORDS) {
            neck.push(j);
        } else if has_word(n, UNKNOWN_WORDS) {
            unknown.push(j);
        } else if has_word(n, KNOWN_WORDS) {
            known.push(j);
        } else {
            unsure.push(j);
        }
    }
    let list = |v: &[usize]| v.iter().map(|&j| q(j)).collect::<Vec<_>>().join(", ");
    found(
        "joints.unknown_perturbation",
        Some(list(&unknown)),
        "joints above the neck named like a moving base (platform, base, world, …): moved by \
         what the controllers never measure"
            .into(),
    );
    found(
        "joints.known_perturbation",
        Some(list(&known)),
        "joints above the neck named like the body (hip, torso, waist, …): the robot's own, \
         measured motion"
            .into(),
    );
    if !unsure.is_empty() {
        found(
            "joints.known_perturbation",
            None,
            format!(
                "{} lie between the root and the eyes with names that say neither neck nor \
                 body: add each to neck, known_perturbation or unknown_perturbation",
                list(&unsure)
            ),
        );
    }
    found(
        "joints.neck",
        Some(list(&neck)),
        if neck.is_empty() {
            "no joint named neck or head between the body and the eyes".into()
        } else {
            "joints named neck or head between the body and the eyes, base to head".into()
        },
    );
    let controlled: Vec<usize> = neck
        .iter()
        .copied()
        .chain(eye_tilt)
        .chain(eye_pan)
        .chain(followers.iter().copied())
        .collect();

    // The IMU: a link named like one, preferably on the head (above the eyes, below the neck).
    let head_link = neck
        .last()
        .map(|&j| model.joints[j].child_link)
        .or_else(|| top_eye_joint.map(|j| model.joints[j].parent_link));
    let imu = (0..model.links.len())
        .filter(|&l| has_word(tree.link_name(l), IMU_WORDS))
        .max_by_key(|&l| {
            let path = tree.movable_path_to(l);
            (
                neck.iter().all(|j| path.contains(j)) as u8,
                usize::MAX - path.len(),
            )
        });
    let imu_value = match (imu, head_link) {
        (Some(l), _) => {
            found(
                "imu.link",
                Some(format!("\"{}\"", tree.link_name(l))),
                "a link named like an IMU (imu, gyro, inertial)".into(),
            );
            format!("\"{}\"", tree.link_name(l))
        }
        (None, Some(h)) => {
            found(
                "imu.link",
                None,
                format!(
                    "no link named like an IMU: name the link your gyro is mounted on (the head \
                     is '{}')",
                    tree.link_name(h)
                ),
            );
            format!("\"{TODO}\"  # e.g. \"{}\"", tree.link_name(h))
        }
        (None, None) => {
            found(
                "imu.link",
                None,
                "no link named like an IMU: name it".into(),
            );
            format!("\"{TODO}\"")
        }
    };
    found(
        "camera",
        Some("640×480, hfov_deg 60, 30 Hz".into()),
        "placeholders: a URDF has no image size, field of view or frame rate; set your \
         camera's"
            .into(),
    );

    let value = |v: Option<usize>| v.map_or(format!("\"{TODO}\""), q);
    let mut t = String::new();
    let todo = |key: &str| -> &str {
        if findings_todo(&findings, key) {
            "  # TODO(init-head): see below"
        } else {
            ""
        }
    };
    let _ = writeln!(
        t,
        "# Head configuration proposed by `gazestab init-head` from {urdf_path}.\n\
         # Check every line; values marked TODO could not be told from the URDF and must be\n\
         # filled in before the file loads. Units: rad, rad/s, rad/s², m, px, Hz.\n"
    );
    let _ = writeln!(t, "name = \"{}\"", model.name);
    let _ = writeln!(t, "urdf = \"{urdf_path}\"\n");
    let _ = writeln!(t, "[joints]");
    let _ = writeln!(
        t,
        "# Moved by what the controllers never measure (e.g. a pushed base)."
    );
    let _ = writeln!(t, "unknown_perturbation = [{}]", list(&unknown));
    let _ = writeln!(
        t,
        "# The robot's own measured motion, not driven by the head."
    );
    let _ = writeln!(
        t,
        "known_perturbation = [{}]{}",
        list(&known),
        todo("joints.known_perturbation")
    );
    let _ = writeln!(t, "neck = [{}]", list(&neck));
    let _ = writeln!(
        t,
        "eye_tilt = {}{}",
        value(eye_tilt),
        todo("joints.eye_tilt")
    );
    let _ = writeln!(t, "eye_pan = {}{}", value(eye_pan), todo("joints.eye_pan"));
    let _ = writeln!(t, "eye_pan_follower = [{}]", list(&followers));
    let _ = writeln!(t, "controlled = [{}]\n", list(&controlled));
    let _ = writeln!(t, "[camera]");
    let _ = writeln!(
        t,
        "link = {}{}",
        camera.map_or(format!("\"{TODO}\""), |c| format!(
            "\"{}\"",
            tree.link_name(c)
        )),
        todo("camera.link")
    );
    let _ = writeln!(
        t,
        "# TODO(init-head): your camera's image size, field of view and frame rate.\n\
         width = 640\nheight = 480\nhfov_deg = 60.0\nrate_hz = 30.0\n"
    );
    let _ = writeln!(t, "[imu]");
    let _ = writeln!(t, "link = {imu_value}{}", todo("imu.link"));
    let _ = writeln!(
        t,
        "rate_hz = 100.0  # TODO(init-head): your gyro's sample rate\n"
    );
    let _ = writeln!(t, "[limits]");
    let _ = writeln!(
        t,
        "# Servo acceleration limits (rad/s²); per joint in [limits.acceleration]."
    );
    let _ = writeln!(t, "acceleration_default = 20.0");
    if findings.iter().any(|f| f.value.is_none()) {
        let _ = writeln!(t, "\n# What init-head could not tell:");
        for f in findings.iter().filter(|f| f.value.is_none()) {
            let _ = writeln!(t, "# - {}: {}", f.key, f.why);
        }
    }
    HeadProposal { toml: t, findings }
}

fn findings_todo(findings: &[Finding], key: &str) -> bool {
    findings.iter().any(|f| f.key == key && f.value.is_none())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::Robot;

    const ARMAR3: &str = include_str!("../../../../robots/armar3/armar3.urdf");
    const TESTHEAD: &str = include_str!("../../../../tests/data/robots/testhead/testhead.urdf");

    fn value<'a>(p: &'a HeadProposal, key: &str) -> Option<&'a str> {
        p.findings
            .iter()
            .find(|f| f.key == key && f.value.is_some())
            .and_then(|f| f.value.as_deref())
    }

    #[test]
    fn armar3_roles_are_found_from_its_urdf() {
        let model = Model::from_urdf_str(ARMAR3, "armar3.urdf").unwrap();
        let p = propose_head(&model, "armar3.urdf");
        assert_eq!(value(&p, "joints.eye_pan"), Some("\"Eye_Left\""));
        assert_eq!(value(&p, "joints.eye_pan_follower"), Some("\"Eye_Right\""));
        assert_eq!(value(&p, "joints.eye_tilt"), Some("\"Cameras\""));
        assert_eq!(value(&p, "camera.link"), Some("\"EyeLeftCam_optical\""));
        assert_eq!(value(&p, "imu.link"), Some("\"HeadIMU\""));
        assert_eq!(
            value(&p, "joints.unknown_perturbation"),
            Some("\"Platform_Yaw\"")
        );
        assert_eq!(value(&p, "joints.known_perturbation"), Some("\"Hip_Yaw\""));
        assert_eq!(
            value(&p, "joints.neck"),
            Some("\"Neck_1_Pitch\", \"Neck_2_Roll\", \"Neck_3_Yaw\", \"Head_Tilt\"")
        );
        // Nothing is left undetermined (the camera's intrinsics are placeholders to check).
        assert!(!p.has_todo(), "{:?}", p.findings);
        let robot = Robot::from_strs(&p.toml, "proposed head.toml", ARMAR3, "armar3.urdf")
            .unwrap_or_else(|e| panic!("{e}\n{}", p.toml));
        assert_eq!(robot.joint_name(robot.eye_pan), "Eye_Left");
    }

    #[test]
    fn the_test_head_is_found_with_its_optical_frame_on_the_eye_link() {
        let model = Model::from_urdf_str(TESTHEAD, "testhead.urdf").unwrap();
        let p = propose_head(&model, "testhead.urdf");
        assert_eq!(value(&p, "joints.eye_pan"), Some("\"eye_left_pan\""));
        assert_eq!(
            value(&p, "joints.eye_pan_follower"),
            Some("\"eye_right_pan\"")
        );
        assert_eq!(value(&p, "joints.eye_tilt"), Some("\"eyes_tilt\""));
        assert_eq!(value(&p, "camera.link"), Some("\"eye_left\""));
        let why = &p
            .findings
            .iter()
            .find(|f| f.key == "camera.link")
            .unwrap()
            .why;
        assert!(why.contains("is an optical frame"), "{why}");
        assert_eq!(value(&p, "imu.link"), Some("\"head_imu\""));
        assert_eq!(
            value(&p, "joints.unknown_perturbation"),
            Some("\"platform_yaw\"")
        );
        assert_eq!(value(&p, "joints.known_perturbation"), Some("\"hip_yaw\""));
        assert_eq!(
            value(&p, "joints.neck"),
            Some("\"neck_pitch\", \"neck_yaw\"")
        );
        let robot = Robot::from_strs(&p.toml, "proposed head.toml", TESTHEAD, "testhead.urdf")
            .unwrap_or_else(|e| panic!("{e}\n{}", p.toml));
        assert_eq!(robot.controlled.len(), 5);
    }

    #[test]
    fn what_cannot_be_told_is_a_todo_that_fails_to_load() {
        // One eye with a camera, an unnamed joint between body and eye, no IMU.
        let urdf = r#"<robot name="bare">
          <link name="root"/><link name="a"/><link name="b"/><link name="cam"/>
          <joint name="j1" type="revolute"><parent link="root"/><child link="a"/>
            <axis xyz="0 0 1"/><limit lower="-1" upper="1" velocity="2"/></joint>
          <joint name="j2" type="revolute"><parent link="a"/><child link="b"/>
            <axis xyz="0 0 1"/><limit lower="-1" upper="1" velocity="2"/></joint>
          <joint name="fix" type="fixed"><parent link="b"/><child link="cam"/></joint>
        </robot>"#;
        let model = Model::from_urdf_str(urdf, "bare.urdf").unwrap();
        let p = propose_head(&model, "bare.urdf");
        assert!(p.has_todo());
        assert_eq!(value(&p, "joints.eye_pan"), Some("\"j2\""));
        let todos: Vec<&str> = p
            .findings
            .iter()
            .filter(|f| f.value.is_none())
            .map(|f| f.key)
            .collect();
        for key in ["joints.eye_tilt", "joints.known_perturbation", "imu.link"] {
            assert!(todos.contains(&key), "{key} not a TODO: {todos:?}");
        }
        assert!(p.toml.contains("TODO(init-head)"), "{}", p.toml);
        let e = Robot::from_strs(&p.toml, "head.toml", urdf, "bare.urdf").unwrap_err();
        assert!(e.to_string().contains(TODO), "{e}");
    }
}
