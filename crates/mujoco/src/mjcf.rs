//! The experiment's world as an MJCF model (MuJoCo's XML), written from our robot model and
//! scenario: the robot's kinematic tree as nested bodies with documented mass estimates
//! ([`crate::inertia`]), a gyro sensor at the IMU site, a camera in the evaluation eye, the
//! built-in kitchen as textured boxes, the TV's chessboard as a mocap body (External Target),
//! position actuators on the perturbed joints and velocity actuators with force limits on
//! the head's joints. Every physical parameter is a named constant here and in
//! docs/mujoco.md. `gazestab export-mjcf` writes it; [`crate`]'s engine loads it.

use crate::inertia::{joint_inertias, link_mass};
use gazestab_core::model::JointType;
use gazestab_core::robot::Robot;
use gazestab_render::scene::Material;
use gazestab_render::texture::TextureKind;
use gazestab_render::Scene;
use gazestab_sim::{Scenario, ScenarioError, TvPlane, World};
use nalgebra::{Isometry3, Matrix3, Rotation3, UnitQuaternion, Vector3};
use std::fmt::Write;

/// MuJoCo's time step (s): the built-in world's 1 kHz.
pub const TIMESTEP_S: f64 = gazestab_sim::WORLD_DT;
/// Gravity (m/s², −z).
pub const GRAVITY_M_S2: f64 = 9.81;
/// Bandwidth of the position loops that drive the perturbed joints (platform, hip) along the
/// scenario's signal (Hz): `kp = M_ii (2π f)²`, `kv = 2 ζ M_ii 2π f`.
pub const POSITION_BANDWIDTH_HZ: f64 = 20.0;
/// Damping ratio of those position loops (critical).
pub const POSITION_DAMPING_RATIO: f64 = 1.0;
/// Shortest velocity-loop time constant (s): one step (a scenario's `servo_tau_s = 0`).
pub const MIN_VELOCITY_TAU_S: f64 = 0.001;
/// Torque limit of the neck's velocity actuators (N·m): armar3.urdf's `effort` of the neck.
pub const NECK_FORCE_LIMIT_NM: f64 = 10.0;
/// Torque limit of the eyes' velocity actuators (N·m): armar3.urdf's `effort` of the eyes.
pub const EYE_FORCE_LIMIT_NM: f64 = 5.0;
/// Texture density of the kitchen's surfaces (texels per metre): the built-in scene's 400.
pub const TEXELS_PER_M: f64 = 400.0;
/// Side of the procedural textures (texels).
pub const TEXTURE_SIZE: u32 = 512;
/// The built-in renderer's ambient term, as every kitchen material's emission (MuJoCo's
/// light ambient would also reach the TV's picture).
pub const AMBIENT: f64 = 0.55;
/// The built-in renderer's diffuse term: the directional light's diffuse.
pub const LIGHT_DIFFUSE: f64 = 0.45;
/// MuJoCo's uniform texture mapping spreads a 2D texture over twice a box face's half size per
/// `texrepeat` (the rendered test frame's 8 cm squares): repeats per metre = texrepeat / 2.
pub const TEXREPEAT_PER_M: f64 = 2.0;
/// Thickness of the room's walls (m; outside the room's inner faces).
pub const WALL_M: f64 = 0.05;
/// Half thickness of a face of the kitchen's boxes (m): each face is a thin box.
pub const FACE_M: f64 = 0.0005;
/// Gap between the chessboard and the TV's screen face (m), towards the robot.
pub const BOARD_GAP_M: f64 = 0.002;

/// How one joint is driven.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Drive {
    /// A position loop along the scenario's perturbation: force `kp (ref − q) − kv q̇`.
    Position {
        /// Stiffness (N·m/rad or N/m).
        kp: f64,
        /// Damping (N·m·s/rad or N·s/m).
        kv: f64,
    },
    /// A velocity loop on the controller's command: force `kv (q̇_cmd − q̇)`, limited.
    Velocity {
        /// Gain (N·m·s/rad or N·s/m) = `M_ii / τ`.
        kv: f64,
        /// Force limit (N·m or N), symmetric.
        force_limit: f64,
    },
}

/// The names the engine looks up in the model.
#[derive(Debug, Clone, PartialEq)]
pub struct Names {
    /// MJCF joint of each `q` index (our joint names).
    pub joints: Vec<String>,
    /// Actuator of each `q` index.
    pub actuators: Vec<String>,
    /// The gyro sensor (rad/s, in the IMU site's frame).
    pub gyro: String,
    /// The IMU site.
    pub imu_site: String,
    /// The site at the evaluation camera's optical frame (z forward, x right, y down).
    pub eye_site: String,
    /// The MJCF camera inside the evaluation eye (MuJoCo's convention: looks along −z, y up).
    pub eye_camera: String,
    /// The mocap body carrying the TV's chessboard.
    pub board: String,
    /// A mocap body with a camera that the renderer places at a view's pose.
    pub render_eye: String,
    /// That camera.
    pub render_camera: String,
}

/// The MJCF text of a world and what the engine needs to drive it.
#[derive(Debug, Clone)]
pub struct WorldMjcf {
    /// The MJCF document.
    pub xml: String,
    /// Names of its joints, actuators, sensor, sites, cameras and mocap bodies.
    pub names: Names,
    /// How each joint is driven (`q` order).
    pub drives: Vec<Drive>,
    /// `M_ii` (kg·m² or kg) of each joint at the initial configuration.
    pub joint_inertia: Vec<f64>,
    /// The initial configuration (`q` order): the built-in world's, eyes aimed.
    pub q0: Vec<f64>,
    /// The initial velocities (`q` order): the perturbations' rates at t = 0.
    pub qd0: Vec<f64>,
    /// The TV plane (world).
    pub tv: TvPlane,
    /// The plane the chessboard moves in: the TV plane's centre, oriented as the kitchen's
    /// screen face (whose normal is −x of the scene frame), so the board lies on the screen.
    pub board_plane: TvPlane,
    /// The initial fixation point (world, m).
    pub fixation: nalgebra::Point3<f64>,
    /// Pose of the world in the built-in renderer's scene frame (`None` = identity).
    pub scene_from_world: Option<Isometry3<f64>>,
    /// Side of the TV picture's chessboard squares (m; `[scene] chessboard_square_m`).
    pub chessboard_square_m: f64,
}

/// Writes the MJCF world of `scenario` for `robot` (its initial state is the built-in
/// world's: [`World::new`]). Errors name the scenario key at fault.
pub fn world_mjcf(robot: &Robot, scenario: &Scenario) -> Result<WorldMjcf, ScenarioError> {
    let world = World::new(robot, scenario)?;
    let q0 = world.q().to_vec();
    let qd0 = world.qd().to_vec();
    let m = joint_inertias(robot, &q0);
    let tau = scenario.servo_tau_s.max(MIN_VELOCITY_TAU_S);
    let eye_joints: Vec<usize> = [robot.eye_tilt, robot.eye_pan]
        .into_iter()
        .chain(robot.eye_pan_followers.iter().copied())
        .collect();
    let w = std::f64::consts::TAU * POSITION_BANDWIDTH_HZ;
    let drives: Vec<Drive> = (0..robot.nq())
        .map(|qi| {
            if world.is_driven(qi) {
                Drive::Position {
                    kp: m[qi] * w * w,
                    kv: 2.0 * POSITION_DAMPING_RATIO * m[qi] * w,
                }
            } else {
                Drive::Velocity {
                    kv: m[qi] / tau,
                    force_limit: if eye_joints.contains(&qi) {
                        EYE_FORCE_LIMIT_NM
                    } else {
                        NECK_FORCE_LIMIT_NM
                    },
                }
            }
        })
        .collect();
    let names = Names {
        joints: (0..robot.nq())
            .map(|qi| robot.joint_name(qi).to_string())
            .collect(),
        actuators: (0..robot.nq())
            .map(|qi| format!("gs_act_{}", robot.joint_name(qi)))
            .collect(),
        gyro: "gs_gyro".into(),
        imu_site: "gs_imu".into(),
        eye_site: "gs_eye".into(),
        eye_camera: "gs_eye_camera".into(),
        board: "gs_tv_board".into(),
        render_eye: "gs_render_eye".into(),
        render_camera: "gs_render_camera".into(),
    };
    let mut x = String::with_capacity(32 * 1024);
    let fovy = fovy_deg(robot);
    let k = &robot.intrinsics;
    let _ = writeln!(
        x,
        "<mujoco model=\"gazestab-{}-{}\">",
        xml_escape(&robot.name),
        xml_escape(&scenario.name)
    );
    let _ = writeln!(
        x,
        "  <!-- Written by gazestab (crates/mujoco/src/mjcf.rs); parameters: docs/mujoco.md. -->"
    );
    x.push_str("  <compiler angle=\"radian\" autolimits=\"true\"/>\n");
    let _ = writeln!(
        x,
        "  <option timestep=\"{TIMESTEP_S}\" integrator=\"implicitfast\" gravity=\"0 0 {}\">\n    <flag contact=\"disable\"/>\n  </option>",
        -GRAVITY_M_S2
    );
    let _ = writeln!(
        x,
        "  <visual>\n    <global offwidth=\"{}\" offheight=\"{}\"/>\n    <headlight active=\"0\"/>\n    <quality shadowsize=\"0\"/>\n    <map znear=\"0.005\" zfar=\"50\"/>\n  </visual>",
        k.width, k.height
    );
    let scene = Scene::kitchen().with_chessboard_square(world.layout().chessboard_square_m);
    write_assets(&mut x, &scene);
    x.push_str("  <worldbody>\n");
    // The built-in renderer's shading: ambient 0.55 + 0.45·max(0, n·L), L ∝ (−0.35, 0.25, 1).
    let l = Vector3::new(-0.35, 0.25, 1.0).normalize();
    let _ = writeln!(
        x,
        "    <light name=\"gs_sun\" directional=\"true\" castshadow=\"false\" dir=\"{}\" ambient=\"0 0 0\" diffuse=\"{LIGHT_DIFFUSE} {LIGHT_DIFFUSE} {LIGHT_DIFFUSE}\" specular=\"0 0 0\"/>",
        v3(&(-l))
    );
    write_robot_children(&mut x, robot, 0, 2, fovy);
    let world_from_scene = world
        .layout()
        .world_from_scene
        .unwrap_or_else(Isometry3::identity);
    write_kitchen(&mut x, &scene, &world_from_scene);
    let board_plane = screen_plane(world.tv(), &world_from_scene);
    let board = board_pose(&board_plane, world.target_centre());
    let _ = writeln!(
        x,
        "    <body name=\"{}\" mocap=\"true\" pos=\"{}\" quat=\"{}\">\n      <geom type=\"box\" size=\"{} {} 0.0005\" material=\"gs_chessboard\" contype=\"0\" conaffinity=\"0\"/>\n    </body>",
        names.board,
        v3(&board.translation.vector),
        quat(&board.rotation),
        scene.tv.half_width,
        scene.tv.half_height
    );
    let _ = writeln!(
        x,
        "    <body name=\"{}\" mocap=\"true\">\n      <camera name=\"{}\" quat=\"0 1 0 0\" fovy=\"{fovy}\"/>\n    </body>",
        names.render_eye, names.render_camera
    );
    x.push_str("  </worldbody>\n  <actuator>\n");
    for (qi, d) in drives.iter().enumerate() {
        match *d {
            Drive::Position { kp, kv } => {
                let _ = writeln!(
                    x,
                    "    <general name=\"{}\" joint=\"{}\" gaintype=\"fixed\" gainprm=\"{kp}\" biastype=\"affine\" biasprm=\"0 {} {}\"/>",
                    xml_escape(&names.actuators[qi]),
                    xml_escape(&names.joints[qi]),
                    -kp,
                    -kv
                );
            }
            Drive::Velocity { kv, force_limit } => {
                let _ = writeln!(
                    x,
                    "    <general name=\"{}\" joint=\"{}\" gaintype=\"fixed\" gainprm=\"{kv}\" biastype=\"affine\" biasprm=\"0 0 {}\" forcerange=\"{} {force_limit}\"/>",
                    xml_escape(&names.actuators[qi]),
                    xml_escape(&names.joints[qi]),
                    -kv,
                    -force_limit
                );
            }
        }
    }
    let _ = writeln!(
        x,
        "  </actuator>\n  <sensor>\n    <gyro name=\"{}\" site=\"{}\"/>\n  </sensor>\n</mujoco>",
        names.gyro, names.imu_site
    );
    Ok(WorldMjcf {
        xml: x,
        names,
        drives,
        joint_inertia: m,
        q0,
        qd0,
        tv: *world.tv(),
        board_plane,
        fixation: world.fixation_point(),
        scene_from_world: world.layout().world_from_scene.map(|w| w.inverse()),
        chessboard_square_m: world.layout().chessboard_square_m,
    })
}

/// `tv` turned to face along the kitchen screen's normal (−x of the scene frame).
fn screen_plane(tv: &TvPlane, world_from_scene: &Isometry3<f64>) -> TvPlane {
    let mut n = world_from_scene.rotation * -Vector3::x();
    n.z = 0.0;
    let normal = n.normalize();
    TvPlane {
        normal,
        right: (-normal).cross(&tv.up),
        ..*tv
    }
}

/// The vertical field of view of the robot's camera (deg), MuJoCo's `fovy`.
pub fn fovy_deg(robot: &Robot) -> f64 {
    let k = &robot.intrinsics;
    (2.0 * (k.height as f64 / 2.0 / k.fy).atan()).to_degrees()
}

/// The chessboard's pose: centred on `centre` plus the gap towards the robot, local x to the
/// right, y up, z along the TV's normal towards the robot (the box's thin axis, so that
/// MuJoCo's 2D texture lies on its face).
pub fn board_pose(tv: &TvPlane, centre: nalgebra::Point3<f64>) -> Isometry3<f64> {
    let r = Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[tv.right, tv.up, tv.normal]));
    Isometry3::from_parts(
        (centre.coords + tv.normal * BOARD_GAP_M).into(),
        UnitQuaternion::from_rotation_matrix(&r),
    )
}

fn write_robot_children(x: &mut String, robot: &Robot, link: usize, indent: usize, fovy: f64) {
    let model = &robot.model;
    for joint in model.joints.iter().filter(|j| j.parent_link == link) {
        let child = joint.child_link;
        let pad = " ".repeat(2 * indent);
        let _ = writeln!(
            x,
            "{pad}<body name=\"{}\" pos=\"{}\" quat=\"{}\" gravcomp=\"1\">",
            xml_escape(&model.links[child].name),
            v3(&joint.parent_from_joint.translation.vector),
            quat(&joint.parent_from_joint.rotation)
        );
        let axis = joint.axis.into_inner();
        match joint.kind {
            JointType::Fixed => {}
            JointType::Continuous => {
                let _ = writeln!(
                    x,
                    "{pad}  <joint name=\"{}\" type=\"hinge\" axis=\"{}\"/>",
                    xml_escape(&joint.name),
                    v3(&axis)
                );
            }
            JointType::Revolute | JointType::Prismatic => {
                let kind = if joint.kind == JointType::Revolute {
                    "hinge"
                } else {
                    "slide"
                };
                let range = if joint.lower.is_finite() && joint.upper.is_finite() {
                    format!(" range=\"{} {}\"", joint.lower, joint.upper)
                } else {
                    String::new()
                };
                let _ = writeln!(
                    x,
                    "{pad}  <joint name=\"{}\" type=\"{kind}\" axis=\"{}\"{range}/>",
                    xml_escape(&joint.name),
                    v3(&axis)
                );
            }
        }
        if let Some(m) = link_mass(robot, child) {
            let h = m.half_size_m;
            let _ = writeln!(
                x,
                "{pad}  <geom type=\"box\" size=\"{} {} {}\" pos=\"{}\" mass=\"{}\" group=\"3\" contype=\"0\" conaffinity=\"0\" rgba=\"0.6 0.6 0.65 1\"/>",
                h[0],
                h[1],
                h[2],
                v3(&Vector3::from(m.centre_m)),
                m.mass_kg
            );
        }
        if child == robot.imu_link {
            let _ = writeln!(x, "{pad}  <site name=\"gs_imu\"/>");
        }
        if child == robot.camera_link {
            let _ = writeln!(
                x,
                "{pad}  <site name=\"gs_eye\"/>\n{pad}  <camera name=\"gs_eye_camera\" quat=\"0 1 0 0\" fovy=\"{fovy}\"/>"
            );
        }
        write_robot_children(x, robot, child, indent + 1, fovy);
        let _ = writeln!(x, "{pad}</body>");
    }
}

/// A material's name in the MJCF (one per distinct built-in material).
fn material_name(m: &Material) -> String {
    let kind = match m.texture {
        TextureKind::Wood => "wood",
        TextureKind::Plaster => "plaster",
        TextureKind::Blotches => "blotches",
        TextureKind::Tiles => "tiles",
    };
    format!(
        "gs_{kind}_{:03}_{:03}",
        (m.mean * 1000.0).round() as i32,
        (m.contrast * 1000.0).round() as i32
    )
}

/// The textures and materials: each built-in material becomes a procedural MuJoCo texture of
/// its mean albedo and contrast (tiles a checker of 15 cm tiles, the others random texels at
/// the built-in density), without specular light; the chessboard a checker of 8 cm squares.
fn write_assets(x: &mut String, scene: &Scene) {
    x.push_str("  <asset>\n");
    let mut seen: Vec<String> = Vec::new();
    let all = scene
        .room_materials
        .iter()
        .chain(scene.boxes.iter().map(|b| &b.material));
    for m in all {
        let name = material_name(m);
        if seen.contains(&name) {
            continue;
        }
        let lo = (m.mean - m.contrast / 2.0).clamp(0.0, 1.0);
        let hi = (m.mean + m.contrast / 2.0).clamp(0.0, 1.0);
        let (builtin, repeat) = if m.texture == TextureKind::Tiles {
            // 2 × 2 tiles of 15 cm per texture repeat.
            ("checker", TEXREPEAT_PER_M / 0.30)
        } else {
            (
                "flat\" mark=\"random\" random=\"0.5",
                TEXELS_PER_M / TEXTURE_SIZE as f64,
            )
        };
        let _ = writeln!(
            x,
            "    <texture name=\"{name}\" type=\"2d\" builtin=\"{builtin}\" rgb1=\"{lo} {lo} {lo}\" rgb2=\"{hi} {hi} {hi}\" markrgb=\"{hi} {hi} {hi}\" width=\"{TEXTURE_SIZE}\" height=\"{TEXTURE_SIZE}\"/>\n    <material name=\"{name}\" texture=\"{name}\" texuniform=\"true\" texrepeat=\"{repeat} {repeat}\" emission=\"{AMBIENT}\" specular=\"0\" shininess=\"0\"/>"
        );
        seen.push(name);
    }
    let [white, black, _] = scene.tv.levels;
    let repeat = TEXREPEAT_PER_M / (2.0 * scene.tv.square_m);
    // The TV's picture is emitted, not lit: emission 1, and its colour scaled down by the
    // diffuse light its face (normal −x of the scene) still receives.
    let l = Vector3::<f64>::new(-0.35, 0.25, 1.0).normalize();
    let lit = 1.0 + LIGHT_DIFFUSE * (-l.x).max(0.0);
    let c = 1.0 / lit;
    let _ = writeln!(
        x,
        "    <texture name=\"gs_chessboard\" type=\"2d\" builtin=\"checker\" rgb1=\"{white} {white} {white}\" rgb2=\"{black} {black} {black}\" width=\"{TEXTURE_SIZE}\" height=\"{TEXTURE_SIZE}\"/>\n    <material name=\"gs_chessboard\" texture=\"gs_chessboard\" texuniform=\"true\" texrepeat=\"{repeat} {repeat}\" emission=\"1\" rgba=\"{c} {c} {c} 1\" specular=\"0\" shininess=\"0\"/>"
    );
    x.push_str("  </asset>\n");
}

/// The kitchen: its boxes and the room's six walls (outside its inner faces), in a static
/// body at the scene's pose in the world.
fn write_kitchen(x: &mut String, scene: &Scene, world_from_scene: &Isometry3<f64>) {
    let _ = writeln!(
        x,
        "    <body name=\"gs_kitchen\" pos=\"{}\" quat=\"{}\">",
        v3(&world_from_scene.translation.vector),
        quat(&world_from_scene.rotation)
    );
    // MuJoCo maps a 2D texture onto a geom's local x-y plane: every visible face is its own
    // thin box whose local z is the face's outward normal, so the texture lies flat on it at
    // `texrepeat` per metre.
    let face = |x: &mut String,
                name: &str,
                lo: [f64; 3],
                hi: [f64; 3],
                k: usize,
                out: bool,
                m: &Material| {
        let (a, b) = ((k + 1) % 3, (k + 2) % 3);
        let mut e = [Vector3::zeros(), Vector3::zeros(), Vector3::zeros()];
        for (i, v) in e.iter_mut().enumerate() {
            v[i] = 1.0;
        }
        let s = if out { 1.0 } else { -1.0 };
        let r =
            Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[e[a] * s, e[b], e[k] * s]));
        let mut c = Vector3::new(
            (lo[0] + hi[0]) / 2.0,
            (lo[1] + hi[1]) / 2.0,
            (lo[2] + hi[2]) / 2.0,
        );
        c[k] = if out { hi[k] } else { lo[k] } - s * FACE_M;
        let _ = writeln!(
            x,
            "      <geom name=\"gs_{name}_{}{}\" type=\"box\" pos=\"{}\" quat=\"{}\" size=\"{} {} {FACE_M}\" material=\"{}\" contype=\"0\" conaffinity=\"0\"/>",
            ["x", "y", "z"][k],
            if out { "p" } else { "n" },
            v3(&c),
            quat(&UnitQuaternion::from_rotation_matrix(&r)),
            (hi[a] - lo[a]) / 2.0,
            (hi[b] - lo[b]) / 2.0,
            material_name(m)
        );
    };
    for bx in &scene.boxes {
        let (lo, hi) = (bx.aabb.min, bx.aabb.max);
        for k in 0..3 {
            for out in [false, true] {
                face(
                    x,
                    bx.name,
                    [lo.x, lo.y, lo.z],
                    [hi.x, hi.y, hi.z],
                    k,
                    out,
                    &bx.material,
                );
            }
        }
    }
    let (lo, hi) = (scene.room.min, scene.room.max);
    let t = WALL_M;
    // Inward normals: 0 −x (front wall, x = max), 1 +x (back, x = min), 2 −y (left, y = max),
    // 3 +y (right, y = min), 4 −z (ceiling), 5 +z (floor): each wall's inner face.
    let walls = [
        (
            "wall_front",
            [hi.x, lo.y, lo.z],
            [hi.x + t, hi.y, hi.z],
            0,
            false,
        ),
        (
            "wall_back",
            [lo.x - t, lo.y, lo.z],
            [lo.x, hi.y, hi.z],
            0,
            true,
        ),
        (
            "wall_left",
            [lo.x, hi.y, lo.z],
            [hi.x, hi.y + t, hi.z],
            1,
            false,
        ),
        (
            "wall_right",
            [lo.x, lo.y - t, lo.z],
            [hi.x, lo.y, hi.z],
            1,
            true,
        ),
        (
            "ceiling",
            [lo.x, lo.y, hi.z],
            [hi.x, hi.y, hi.z + t],
            2,
            false,
        ),
        ("floor", [lo.x, lo.y, lo.z - t], [hi.x, hi.y, lo.z], 2, true),
    ];
    for (i, (name, a, b, k, out)) in walls.into_iter().enumerate() {
        face(x, name, a, b, k, out, &scene.room_materials[i]);
    }
    x.push_str("    </body>\n");
}

fn v3(v: &Vector3<f64>) -> String {
    format!("{} {} {}", v.x, v.y, v.z)
}

fn quat(q: &UnitQuaternion<f64>) -> String {
    format!("{} {} {} {}", q.w, q.i, q.j, q.k)
}

/// Escapes `&`, `<`, `>` and `"` for an XML attribute.
pub fn xml_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn armar3_world_has_every_joint_actuator_and_the_sensors() {
        let robot = Robot::load("armar3").unwrap();
        let s = Scenario::load("self-robot").unwrap();
        let w = world_mjcf(&robot, &s).unwrap();
        for (j, a) in w.names.joints.iter().zip(&w.names.actuators) {
            assert!(w.xml.contains(&format!("<joint name=\"{j}\"")), "{j}");
            assert!(
                w.xml.contains(&format!("name=\"{a}\" joint=\"{j}\"")),
                "{a}"
            );
        }
        assert!(w.xml.contains("<gyro name=\"gs_gyro\" site=\"gs_imu\"/>"));
        assert_eq!(w.xml.matches("<site name=\"gs_imu\"/>").count(), 1);
        assert_eq!(w.xml.matches("<site name=\"gs_eye\"/>").count(), 1);
        // Self Robot drives the hip by a position loop; the platform is held by a velocity
        // loop (not driven in this scenario), the head's joints by velocity loops.
        let hip = robot.model.q_index("Hip_Yaw").unwrap();
        assert!(matches!(w.drives[hip], Drive::Position { .. }));
        let eye = robot.eye_pan;
        assert!(matches!(
            w.drives[eye],
            Drive::Velocity { force_limit, .. } if force_limit == EYE_FORCE_LIMIT_NM
        ));
        // Balanced XML: as many <body openings as closings.
        assert_eq!(
            w.xml.matches("<body ").count(),
            w.xml.matches("</body>").count()
        );
    }

    #[test]
    fn board_faces_the_robot() {
        let robot = Robot::load("armar3").unwrap();
        let s = Scenario::load("external-target").unwrap();
        let w = world_mjcf(&robot, &s).unwrap();
        let p = board_pose(&w.board_plane, w.tv.centre);
        // The board's local z (thin axis) is the screen's normal, towards the robot (−x).
        let n = p.rotation * Vector3::z();
        assert!((n + Vector3::x()).norm() < 1e-12, "{n}");
        assert!((p.translation.vector - w.tv.centre.coords).norm() < 0.01);
    }
}
