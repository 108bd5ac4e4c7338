//! Where the kitchen (the renderer's [`gazestab_render::Scene::kitchen`]) and its TV stand
//! in the world of a run: in front of the robot's eye, whatever the robot's root pose.
//!
//! The kitchen is laid out in its own frame (the *scene* frame: x forward, y left, z up, floor
//! at z = 0) for one reference viewer: ARMAR-III's left camera at its zero configuration,
//! [`REFERENCE_EYE`] = (0.243, 0.0465, 1.6675) m, looking along +x, with the TV screen's
//! centre [`KITCHEN_TV_CENTRE`] = (2.2, 0, 1.6) m, 1.957 m ahead of it, 4.65 cm to its right
//! and 6.75 cm below it. With `placement = "robot"` (the default) the kitchen is moved so
//! that this reference viewer falls on the robot's evaluation camera at the initial
//! configuration (`initial_q`, the perturbations at t = 0, the eyes not yet aimed):
//!
//! - **heading**: the yaw of the horizontal projection of the camera's optical axis (z);
//! - **position**: the camera's, height included, so the TV is at the same height relative
//!   to the eye as for ARMAR-III (the room's floor then lies 1.6675 m below the eye, not
//!   necessarily at the robot's root: the robot's body is not rendered);
//! - `tv_distance_m` moves the reference viewer along its heading, so the eye is that far
//!   from the TV screen's plane (1.957 m by default; [`TV_DISTANCE_RANGE_M`] keeps the
//!   viewer inside the room).
//!
//! The placement is `world_from_scene = T(eye) · Rz(heading) · T(−reference)`. When it is
//! within [`SNAP_TOLERANCE`] of the identity (ARMAR-III: its camera is the reference) it is
//! exactly the identity ([`Layout::world_from_scene`] = `None`) and nothing is transformed,
//! so ARMAR-III's runs are bit-identical to the fixed kitchen's. With `placement = "world"`
//! the kitchen stays at its own coordinates.

use crate::scenario::{Placement, ResolvedPerturbation, Scenario, ScenarioError};
use gazestab_core::kinematics::{forward_kinematics, Data};
use gazestab_core::robot::Robot;
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};

/// Centre of the kitchen's TV screen, scene frame (m): `Scene::kitchen().tv.centre`.
pub const KITCHEN_TV_CENTRE: [f64; 3] = [2.2, 0.0, 1.6];
/// Half width and half height of the TV screen (m): `Scene::kitchen().tv.half_width`,
/// `.half_height`; the screen lies in the plane x = 2.2 m, facing −x.
pub const KITCHEN_TV_HALF_SIZE_M: [f64; 2] = [0.60, 0.34];
/// The reference viewer of the kitchen's layout, scene frame (m): ARMAR-III's left camera
/// (`EyeLeftCam_optical`) at the zero configuration, looking along +x.
pub const REFERENCE_EYE: [f64; 3] = [0.243, 0.0465, 1.6675];
/// Allowed `[scene] tv_distance_m` (m): at most 4.5 m keeps the viewer inside the room
/// (x ≥ −2.5 m), at least 0.3 m keeps it in front of the TV.
pub const TV_DISTANCE_RANGE_M: (f64, f64) = (0.3, 4.5);
/// A placement within this of the identity (m, and rad of heading) is the identity.
pub const SNAP_TOLERANCE: f64 = 1e-9;
/// How far (m) from the TV screen's plane a fixation point still counts as on the TV.
pub const ON_TV_TOLERANCE_M: f64 = 0.01;
/// Side of the TV's chessboard squares (m): `Scene::kitchen().tv.square_m`.
pub const KITCHEN_CHESSBOARD_SQUARE_M: f64 = 0.08;
/// Allowed `[scene] chessboard_square_m` (m): 1 cm to half the screen's height.
pub const CHESSBOARD_SQUARE_RANGE_M: (f64, f64) = (0.01, 0.34);

/// The widest uniform patch (px) in which the paper's Farnebäck flow still has texture in
/// every averaging window: `winsize + poly_n − 1` (15 + 5 − 1 = 19 px). Wider chessboard
/// squares leave windows with nothing to match, where the flow (OpenCV's too) diverges (see
/// [`crate::sensors::image_noise`]).
pub fn flat_patch_limit_px() -> f64 {
    let p = gazestab_flow::FarnebackParams::PAPER;
    (p.winsize + p.poly_n - 1) as f64
}

/// The kitchen's placement in one run, the TV and the fixation point.
#[derive(Debug, Clone, PartialEq)]
pub struct Layout {
    /// Pose of the scene frame in the world; `None` = the identity (exactly).
    pub world_from_scene: Option<Isometry3<f64>>,
    /// The TV screen's centre (world, m).
    pub tv_centre: Point3<f64>,
    /// The initial fixation point (world, m): the scenario's, or the TV's centre.
    pub fixation_point: Point3<f64>,
    /// Side of the TV picture's chessboard squares (m): the scenario's, or the kitchen's.
    pub chessboard_square_m: f64,
    /// Problems worth a warning (e.g. a fixation point off the TV), each naming the
    /// scenario file and key.
    pub warnings: Vec<String>,
}

impl Layout {
    /// The layout of `scenario` on `robot`, its perturbations resolved (see
    /// [`Scenario::resolve_joints`]).
    pub fn new(
        robot: &Robot,
        scenario: &Scenario,
        perturbations: &[ResolvedPerturbation],
    ) -> Result<Layout, ScenarioError> {
        let world_from_scene = match scenario.scene.placement {
            Placement::World => None,
            Placement::Robot => {
                let q = scenario.initial_configuration(robot, perturbations);
                let mut data = Data::new(&robot.model);
                // Cannot fail: q has the model's length.
                let _ = forward_kinematics(&robot.model, &mut data, &q);
                let camera = data.link_pose[robot.camera_link];
                robot_placement(&camera, scenario.scene.tv_distance_m).ok_or_else(|| {
                    scenario.error(
                        "scene.placement",
                        format!(
                            "the optical axis of camera '{}' is vertical at the initial configuration: the robot's heading is undefined; give [scene] placement = \"world\"",
                            robot.model.links[robot.camera_link].name
                        ),
                    )
                })?
            }
        };
        let to_world = |p: [f64; 3]| -> Point3<f64> {
            let p = Point3::from(p);
            world_from_scene.map_or(p, |w| w * p)
        };
        let tv_centre = to_world(KITCHEN_TV_CENTRE);
        let fixation_point = scenario.fixation_point.map_or(tv_centre, Point3::from);
        let mut layout = Layout {
            world_from_scene,
            tv_centre,
            fixation_point,
            chessboard_square_m: scenario
                .scene
                .chessboard_square_m
                .unwrap_or(KITCHEN_CHESSBOARD_SQUARE_M),
            warnings: Vec::new(),
        };
        layout.warn_of_flat_squares(robot, scenario, perturbations);
        if let Some(p) = scenario.fixation_point {
            if !layout.is_on_tv(&Point3::from(p)) {
                let c = layout.tv_centre;
                layout.warnings.push(format!(
                    "{}: fixation_point: {p:?} is not on the TV screen (centre [{:.3}, {:.3}, {:.3}], {:.2} m × {:.2} m): the eyes aim at a point that is not the chessboard; omit fixation_point to fixate the TV's centre",
                    scenario.source,
                    c.x,
                    c.y,
                    c.z,
                    2.0 * KITCHEN_TV_HALF_SIZE_M[0],
                    2.0 * KITCHEN_TV_HALF_SIZE_M[1],
                ));
            }
        }
        Ok(layout)
    }

    /// Warns when the chessboard's squares look wider than [`flat_patch_limit_px`] from the
    /// camera at the initial configuration: the rendered camera's flow is unreliable there.
    fn warn_of_flat_squares(
        &mut self,
        robot: &Robot,
        scenario: &Scenario,
        perturbations: &[ResolvedPerturbation],
    ) {
        let q = scenario.initial_configuration(robot, perturbations);
        let mut data = Data::new(&robot.model);
        let _ = forward_kinematics(&robot.model, &mut data, &q);
        let eye = data.link_pose[robot.camera_link].translation.vector;
        let distance = (self.tv_centre.coords - eye).norm();
        let square = self.chessboard_square_m;
        let px = robot.intrinsics.fx * square / distance;
        let limit = flat_patch_limit_px();
        if !(px.is_finite() && px > limit) {
            return;
        }
        let farthest_needed = robot.intrinsics.fx * square / limit;
        let smallest_needed = limit * distance / robot.intrinsics.fx;
        self.warnings.push(format!(
            "{}: scene: the TV's chessboard squares ({square} m) look {px:.0} px wide from {distance:.2} m, wider than the optical flow's window ({limit:.0} px): inside them the rendered camera's Farnebäck flow has no texture to match and eq. 9 and the slip are unreliable (a still ARMAR-III with the TV at 1 m reads ≈ 190 deg/s). Give the picture smaller squares ([scene] chessboard_square_m ≤ {smallest_needed:.3}), or put the TV at least {farthest_needed:.2} m away ([scene] tv_distance_m); the read noise of a real sensor ([sensors.camera] noise_std = 1 to 2 grey levels) reduces the error but does not remove it; the geometric camera is not affected",
            scenario.source
        ));
    }

    /// The layout of `scenario` on `robot` (resolving its joints first).
    pub fn of(robot: &Robot, scenario: &Scenario) -> Result<Layout, ScenarioError> {
        let perturbations = scenario.resolve_joints(robot)?;
        Layout::new(robot, scenario, &perturbations)
    }

    /// `p` (world) in the scene frame.
    pub fn to_scene(&self, p: &Point3<f64>) -> Point3<f64> {
        self.world_from_scene
            .map_or(*p, |w| w.inverse_transform_point(p))
    }

    /// True if `p` (world, m) lies on the TV screen: within [`ON_TV_TOLERANCE_M`] of its
    /// plane and inside its rectangle.
    pub fn is_on_tv(&self, p: &Point3<f64>) -> bool {
        let s = self.to_scene(p);
        let c = KITCHEN_TV_CENTRE;
        (s.x - c[0]).abs() <= ON_TV_TOLERANCE_M
            && (s.y - c[1]).abs() <= KITCHEN_TV_HALF_SIZE_M[0]
            && (s.z - c[2]).abs() <= KITCHEN_TV_HALF_SIZE_M[1]
    }

    /// The scene frame's pose in the world (the identity if `None`).
    pub fn world_from_scene_or_identity(&self) -> Isometry3<f64> {
        self.world_from_scene.unwrap_or_else(Isometry3::identity)
    }
}

/// The kitchen's placement for a camera at `world_from_camera` (optical frame: z forward):
/// `Some(None)` for the identity, `None` if the optical axis is vertical.
pub fn robot_placement(
    world_from_camera: &Isometry3<f64>,
    tv_distance_m: Option<f64>,
) -> Option<Option<Isometry3<f64>>> {
    let axis = world_from_camera.rotation * Vector3::z();
    if axis.x.hypot(axis.y) < 1e-6 {
        return None;
    }
    let heading = axis.y.atan2(axis.x);
    let eye = world_from_camera.translation.vector;
    let mut reference = Vector3::from(REFERENCE_EYE);
    if let Some(d) = tv_distance_m {
        reference.x = KITCHEN_TV_CENTRE[0] - d;
    }
    if heading.abs() <= SNAP_TOLERANCE && (eye - reference).amax() <= SNAP_TOLERANCE {
        return Some(None);
    }
    let rotation = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), heading);
    Some(Some(
        Isometry3::from_parts(Translation3::from(eye), rotation)
            * Isometry3::from_parts(Translation3::from(-reference), UnitQuaternion::identity()),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_constants_are_the_kitchens() {
        let tv = gazestab_render::Scene::kitchen().tv;
        assert_eq!(tv.centre, Point3::from(KITCHEN_TV_CENTRE));
        assert_eq!([tv.half_width, tv.half_height], KITCHEN_TV_HALF_SIZE_M);
        assert_eq!(tv.square_m, KITCHEN_CHESSBOARD_SQUARE_M);
    }

    #[test]
    fn a_near_chessboard_is_a_warning_naming_the_remedies() {
        let robot = Robot::load("armar3").unwrap();
        let mut s = Scenario::load("external-target").unwrap();
        let near = |s: &Scenario| {
            Layout::of(&robot, s)
                .unwrap()
                .warnings
                .into_iter()
                .filter(|w| w.contains("chessboard squares"))
                .collect::<Vec<_>>()
        };
        assert!(near(&s).is_empty()); // 18.7 px at 1.957 m
        s.scene.tv_distance_m = Some(1.0);
        let w = near(&s);
        assert_eq!(w.len(), 1, "{w:?}");
        assert!(
            w[0].contains("from 1.00 m")
                && w[0].contains("tv_distance_m")
                && w[0].contains("noise_std"),
            "{}",
            w[0]
        );
    }

    #[test]
    fn armar3s_placement_is_exactly_the_identity() {
        let robot = Robot::load("armar3").unwrap();
        for name in Scenario::builtin_names() {
            let s = Scenario::load(name).unwrap();
            let l = Layout::of(&robot, &s).unwrap();
            assert_eq!(l.world_from_scene, None, "{name}");
            assert_eq!(l.tv_centre, Point3::new(2.2, 0.0, 1.6));
            assert_eq!(l.fixation_point, l.tv_centre);
            assert!(l.warnings.is_empty());
        }
    }

    #[test]
    fn a_rotated_camera_gets_the_tv_ahead_at_the_distance() {
        let eye = Isometry3::from_parts(
            Translation3::new(1.0, -2.0, 1.2),
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 2.0)
                * UnitQuaternion::from_euler_angles(
                    -std::f64::consts::FRAC_PI_2,
                    0.0,
                    -std::f64::consts::FRAC_PI_2,
                ),
        );
        let w = robot_placement(&eye, Some(3.0)).unwrap().unwrap();
        let tv = eye.inverse_transform_point(&(w * Point3::from(KITCHEN_TV_CENTRE)));
        // Optical frame: z ahead, x right, y down.
        assert!((tv.z - 3.0).abs() < 1e-12, "{tv}");
        assert!(
            (tv.x - 0.0465).abs() < 1e-12 && (tv.y - 0.0675).abs() < 1e-12,
            "{tv}"
        );
    }
}
