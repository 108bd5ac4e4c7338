//! The simulated world: the robot's joints, the TV target and time, stepped deterministically
//! at 1 kHz (MuJoCo-style `step`, STYLE.md). Sensors sample it; the renderer only reads it.
//!
//! State: `q`, `q̇` of every joint (the model's `q` order), the visual target's displacement
//! and the time. Joints driven by a scenario perturbation follow their generator exactly
//! (position and derivative imposed); every other joint is a [`Servo`] tracking the velocity
//! command it is given (zero for held joints).

use super::layout::Layout;
use super::perturbation::{GazeShift, GazeTarget, Signal, Spline, Trajectory};
use super::scenario::{Scenario, ScenarioError};
use super::servo::{Servo, ServoParams};
use gazestab_core::kinematics::{forward_kinematics, forward_velocities, Data};
use gazestab_core::robot::Robot;
use nalgebra::{Isometry3, Matrix2, Point3, Vector2, Vector3};
use std::fmt;

/// World steps per second.
pub const WORLD_RATE_HZ: f64 = 1000.0;
/// World step (s).
pub const WORLD_DT: f64 = 1.0 / WORLD_RATE_HZ;

/// The TV screen's plane, facing the robot. The chessboard's centre sits at the TV centre
/// plus the target offset.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TvPlane {
    /// TV centre = the scenario's fixation point (world, m).
    pub centre: Point3<f64>,
    /// Unit normal, horizontal, pointing from the TV towards the robot's eye.
    pub normal: Vector3<f64>,
    /// Unit vector in the plane, horizontal, to the right as seen from the robot.
    pub right: Vector3<f64>,
    /// Unit vector in the plane, up (world +z).
    pub up: Vector3<f64>,
    /// Distance (m) from the reference viewpoint (the evaluation camera at the initial
    /// configuration) to the plane.
    pub distance_m: f64,
}

impl TvPlane {
    /// The vertical plane through `centre` facing `viewpoint`; `None` if the viewpoint is
    /// less than 10 cm from it horizontally.
    pub fn facing(centre: Point3<f64>, viewpoint: Point3<f64>) -> Option<TvPlane> {
        let mut towards = viewpoint - centre;
        towards.z = 0.0;
        let d = towards.norm();
        if d.is_nan() || d < 0.1 {
            return None;
        }
        let normal = towards / d;
        let up = Vector3::z();
        let right = (-normal).cross(&up);
        Some(TvPlane {
            centre,
            normal,
            right,
            up,
            distance_m: d,
        })
    }

    /// The point at offset `[right, up]` (m) from the centre.
    pub fn point(&self, offset_m: [f64; 2]) -> Point3<f64> {
        self.centre + self.right * offset_m[0] + self.up * offset_m[1]
    }

    /// The offset `[right, up]` (m) at which a point is seen `angles = [horizontal,
    /// vertical]` (rad) away from the centre from the reference viewpoint:
    /// `distance·tan(angle)` (exact when the centre is straight ahead of the viewpoint).
    pub fn offset_for_angles(&self, angles: [f64; 2]) -> [f64; 2] {
        [
            self.distance_m * angles[0].tan(),
            self.distance_m * angles[1].tan(),
        ]
    }
}

/// What the camera sees at one instant: its pose and where the chessboard is.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CameraView {
    /// Instant (s).
    pub t: f64,
    /// Pose of the evaluation camera's optical frame (z forward, x right, y down).
    pub world_from_camera: Isometry3<f64>,
    /// Target displacement `[horizontal, vertical]` (rad, seen from the robot; + = right, up).
    pub target_displacement: [f64; 2],
    /// The same as an offset `[right, up]` (m) on the TV plane.
    pub target_offset_m: [f64; 2],
    /// Chessboard centre (world, m).
    pub target_centre: Point3<f64>,
    /// The TV plane.
    pub tv: TvPlane,
    /// Pose of the world in the renderer's scene frame ([`Layout`]); `None` = the identity.
    pub scene_from_world: Option<Isometry3<f64>>,
}

impl CameraView {
    /// Pose of the camera's optical frame in the renderer's scene frame (what to render the
    /// kitchen from): [`CameraView::world_from_camera`] itself when the scene is not moved.
    pub fn scene_from_camera(&self) -> Isometry3<f64> {
        match &self.scene_from_world {
            None => self.world_from_camera,
            Some(s) => s * self.world_from_camera,
        }
    }
}

/// A bad call to the world.
#[derive(Debug, Clone, PartialEq)]
pub enum WorldError {
    /// The command vector does not have one entry per joint.
    WrongLength {
        /// Joints in the model.
        expected: usize,
        /// Entries given.
        got: usize,
    },
    /// A servoed joint was commanded NaN or ±∞.
    NonFiniteCommand {
        /// Joint name.
        joint: String,
        /// The command.
        value: f64,
    },
    /// [`World::view_at`] was asked for an instant outside the last step.
    OutsideLastStep {
        /// Requested instant (s).
        t: f64,
        /// Start of the last step (s).
        from: f64,
        /// End of the last step (s).
        to: f64,
    },
}

impl fmt::Display for WorldError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            WorldError::WrongLength { expected, got } => write!(
                f,
                "velocity command has {got} entries, the robot has {expected} joints"
            ),
            WorldError::NonFiniteCommand { joint, value } => {
                write!(
                    f,
                    "velocity command {value} for joint '{joint}' is not finite"
                )
            }
            WorldError::OutsideLastStep { t, from, to } => write!(
                f,
                "instant {t} s is outside the last world step [{from}, {to}] s"
            ),
        }
    }
}

impl std::error::Error for WorldError {}

/// How a joint moves.
#[derive(Debug, Clone)]
enum Drive {
    Servo(Servo),
    Driven(Signal),
}

/// The deterministic world.
#[derive(Debug, Clone)]
pub struct World {
    robot: Robot,
    seed: u64,
    drives: Vec<Drive>,
    q: Vec<f64>,
    qd: Vec<f64>,
    q_prev: Vec<f64>,
    q_scratch: Vec<f64>,
    target_signals: [Option<Signal>; 2],
    target: [f64; 2],
    target_rate: [f64; 2],
    gaze_shifts: Vec<GazeShift>,
    tv: TvPlane,
    layout: Layout,
    scene_from_world: Option<Isometry3<f64>>,
    data: Data,
    scratch: Data,
    step: u64,
    end_step: u64,
}

impl World {
    /// Builds the world of `scenario` for `robot` at t = 0: joints at 0 or their
    /// `initial_q`, driven joints at their generator's value and rate, the kitchen placed
    /// ([`Layout`]), the evaluation eye aimed at the fixation point if `aim_eyes`. Errors
    /// name the scenario key at fault.
    pub fn new(robot: &Robot, scenario: &Scenario) -> Result<World, ScenarioError> {
        let driven = scenario.resolve_joints(robot)?;
        let layout = Layout::new(robot, scenario, &driven)?;
        let model = &robot.model;
        let nq = model.nq();
        let mut drives = Vec::with_capacity(nq);
        for qi in 0..nq {
            if let Some(p) = driven.iter().find(|p| p.qi == qi) {
                drives.push(Drive::Driven(p.signal.clone()));
                continue;
            }
            let (lower, upper) = model.q_limits(qi);
            let info = &robot.joints[qi];
            let params = ServoParams {
                tau_s: scenario.servo_tau_s,
                velocity_limit: info.velocity_limit,
                acceleration_limit: info.acceleration_limit,
                lower,
                upper,
            };
            let servo = Servo::new(params, WORLD_DT).map_err(|p| {
                scenario.error(
                    "servo_tau_s",
                    format!("servo of joint '{}': {p}", robot.joint_name(qi)),
                )
            })?;
            drives.push(Drive::Servo(servo));
        }
        let mut q = scenario.initial_configuration(robot, &driven);
        // A servoed joint starts within its limits: a model whose zero lies outside them
        // (Robot::warnings says so) starts at the nearest limit, not with a violation.
        for (qi, d) in drives.iter().enumerate() {
            if matches!(d, Drive::Servo(_)) {
                let (lower, upper) = model.q_limits(qi);
                q[qi] = q[qi].clamp(lower, upper);
            }
        }
        let mut qd = vec![0.0; nq];
        for (qi, d) in drives.iter().enumerate() {
            if let Drive::Driven(s) = d {
                qd[qi] = s.rate(0.0);
            }
        }
        let fixation = layout.fixation_point;
        let mut data = Data::new(model);
        if scenario.aim_eyes {
            aim_eyes(robot, &mut data, &mut q, &fixation)
                .map_err(|p| scenario.error("fixation_point", p))?;
        }
        if let Some(sm) = &scenario.self_motion {
            let m = &sm.motion;
            for (j, name) in m.joints.iter().enumerate() {
                let Some(qi) = model.q_index(name) else {
                    return Err(scenario.error(
                        "self_motion",
                        format!(
                            "{}: column '{name}' is not a movable joint of robot '{}' (its joints: {})",
                            sm.source,
                            robot.name,
                            model.q_names().collect::<Vec<_>>().join(", ")
                        ),
                    ));
                };
                if matches!(drives[qi], Drive::Driven(_)) {
                    return Err(scenario.error(
                        "self_motion",
                        format!(
                            "{}: joint '{name}' is already driven by a joint_perturbation",
                            sm.source
                        ),
                    ));
                }
                let Some(traj) = Trajectory::from_knots(&sm.source, &m.times, &m.values[j], q[qi])
                else {
                    return Err(scenario.error(
                        "self_motion",
                        format!("{}: column '{name}' is not a trajectory", sm.source),
                    ));
                };
                let signal = Signal::Spline(Spline::new(traj));
                let (lo, hi) = model.q_limits(qi);
                let (vmin, vmax) = signal.value_range();
                if vmin < lo || vmax > hi {
                    return Err(scenario.error(
                        "self_motion",
                        format!(
                            "{}: joint '{name}' would move over [{vmin:.4}, {vmax:.4}], outside its limits [{lo}, {hi}]",
                            sm.source
                        ),
                    ));
                }
                let vel = signal.max_abs_rate();
                let vlim = robot.joints[qi].velocity_limit;
                if vel > vlim * (1.0 + 1e-9) {
                    return Err(scenario.error(
                        "self_motion",
                        format!("{}: joint '{name}' would move at {vel:.4}, above its velocity limit {vlim}", sm.source),
                    ));
                }
                q[qi] = signal.value(0.0);
                qd[qi] = signal.rate(0.0);
                drives[qi] = Drive::Driven(signal);
            }
        }
        let _ = forward_velocities(model, &mut data, &q, &qd);
        let eye = Point3::from(data.link_pose[robot.camera_link].translation.vector);
        let tv = TvPlane::facing(layout.tv_centre, eye).ok_or_else(|| {
            let c = layout.tv_centre;
            scenario.error(
                "scene",
                format!(
                    "the TV's centre {:?} is less than 10 cm (horizontally) from the camera at {:?}",
                    [c.x, c.y, c.z],
                    [eye.x, eye.y, eye.z]
                ),
            )
        })?;
        let scene_from_world = layout.world_from_scene.map(|w| w.inverse());
        let target_signals = [
            scenario.target.horizontal.clone(),
            scenario.target.vertical.clone(),
        ];
        let mut world = World {
            robot: robot.clone(),
            seed: scenario.seed,
            drives,
            q_prev: q.clone(),
            q_scratch: q.clone(),
            q,
            qd,
            target_signals,
            target: [0.0; 2],
            target_rate: [0.0; 2],
            gaze_shifts: scenario.gaze_shifts.clone(),
            tv,
            layout,
            scene_from_world,
            scratch: data.clone(),
            data,
            step: 0,
            end_step: (scenario.duration_s * WORLD_RATE_HZ).round() as u64,
        };
        world.update_target(0.0);
        Ok(world)
    }

    fn update_target(&mut self, t: f64) {
        for axis in 0..2 {
            if let Some(s) = &self.target_signals[axis] {
                self.target[axis] = s.value(t);
                self.target_rate[axis] = s.rate(t);
            }
        }
    }

    /// Advances the world by one step (1 ms). `commands` holds a velocity reference per
    /// joint in `q` order (rad/s or m/s): servoed joints track it, driven joints ignore it.
    /// On error nothing moves. Allocates nothing.
    pub fn step(&mut self, commands: &[f64]) -> Result<(), WorldError> {
        if commands.len() != self.q.len() {
            return Err(WorldError::WrongLength {
                expected: self.q.len(),
                got: commands.len(),
            });
        }
        for (qi, (d, &c)) in self.drives.iter().zip(commands).enumerate() {
            if matches!(d, Drive::Servo(_)) && !c.is_finite() {
                return Err(WorldError::NonFiniteCommand {
                    joint: self.robot.joint_name(qi).to_string(),
                    value: c,
                });
            }
        }
        self.q_prev.copy_from_slice(&self.q);
        self.step += 1;
        let t = self.time();
        for (qi, d) in self.drives.iter().enumerate() {
            match d {
                Drive::Servo(s) => s.step(&mut self.q[qi], &mut self.qd[qi], commands[qi]),
                Drive::Driven(s) => {
                    self.q[qi] = s.value(t);
                    self.qd[qi] = s.rate(t);
                }
            }
        }
        self.update_target(t);
        // Cannot fail: q and qd have the model's length.
        let _ = forward_velocities(&self.robot.model, &mut self.data, &self.q, &self.qd);
        Ok(())
    }

    /// Current time (s) = steps × 1 ms.
    pub fn time(&self) -> f64 {
        self.step as f64 / WORLD_RATE_HZ
    }

    /// Steps taken since t = 0.
    pub fn step_count(&self) -> u64 {
        self.step
    }

    /// Steps in the scenario's duration.
    pub fn end_step(&self) -> u64 {
        self.end_step
    }

    /// True once the scenario's duration has elapsed.
    pub fn is_finished(&self) -> bool {
        self.step >= self.end_step
    }

    /// The scenario's seed (sensors derive their random streams from it).
    pub fn seed(&self) -> u64 {
        self.seed
    }

    /// The robot.
    pub fn robot(&self) -> &Robot {
        &self.robot
    }

    /// True joint positions (rad or m), `q` order.
    pub fn q(&self) -> &[f64] {
        &self.q
    }

    /// True joint velocities, `q` order.
    pub fn qd(&self) -> &[f64] {
        &self.qd
    }

    /// True if joint `qi` is driven by a perturbation (ignores commands).
    pub fn is_driven(&self, qi: usize) -> bool {
        matches!(self.drives.get(qi), Some(Drive::Driven(_)))
    }

    /// Kinematics at the current state: `link_pose`, `link_angular_velocity`,
    /// `link_linear_velocity` of every link (world frame).
    pub fn data(&self) -> &Data {
        &self.data
    }

    /// World pose of link `link` (panics never: out-of-range links give the root's pose).
    pub fn link_pose(&self, link: usize) -> &Isometry3<f64> {
        self.data
            .link_pose
            .get(link)
            .unwrap_or(&self.data.link_pose[0])
    }

    /// Pose of the evaluation camera's optical frame.
    pub fn camera_pose(&self) -> &Isometry3<f64> {
        &self.data.link_pose[self.robot.camera_link]
    }

    /// True angular velocity of the IMU link in the IMU frame (rad/s): `R_imuᵀ·ω_imu`
    /// (SPEC §2.5), what an ideal gyro reads.
    pub fn imu_angular_velocity(&self) -> Vector3<f64> {
        let l = self.robot.imu_link;
        self.data.link_pose[l]
            .rotation
            .inverse_transform_vector(&self.data.link_angular_velocity[l])
    }

    /// Target displacement `[horizontal, vertical]` (rad, seen from the robot; + = right, up).
    pub fn target_displacement(&self) -> [f64; 2] {
        self.target
    }

    /// Its time derivative (rad/s).
    pub fn target_rate(&self) -> [f64; 2] {
        self.target_rate
    }

    /// The target displacement as an offset `[right, up]` (m) on the TV plane.
    pub fn target_offset_m(&self) -> [f64; 2] {
        self.tv.offset_for_angles(self.target)
    }

    /// The chessboard centre (world, m).
    pub fn target_centre(&self) -> Point3<f64> {
        self.tv.point(self.target_offset_m())
    }

    /// The TV plane.
    pub fn tv(&self) -> &TvPlane {
        &self.tv
    }

    /// The initial fixation point (world, m): the scenario's, or the TV's centre.
    pub fn fixation_point(&self) -> Point3<f64> {
        self.layout.fixation_point
    }

    /// Where the kitchen and the TV stand, and the scenario's warnings about them.
    pub fn layout(&self) -> &Layout {
        &self.layout
    }

    /// The voluntary fixation target now (world, m): the fixation point until the first
    /// gaze shift, then the last shift's target (the IK's `x_des`).
    pub fn gaze_target(&self) -> Point3<f64> {
        let t = self.time() + 1e-9;
        match self.gaze_shifts.iter().rev().find(|g| g.t_s <= t) {
            None => self.layout.fixation_point,
            Some(g) => match g.target {
                GazeTarget::Point(p) => Point3::from(p),
                GazeTarget::TvOffset(o) => self.tv.point(o),
            },
        }
    }

    /// The camera's view at instant `t` within the last step `[t − 1 ms, t_now]` (or exactly
    /// t = 0 before any step): servoed joints interpolated linearly between the two states,
    /// driven joints and the target evaluated exactly. Allocates nothing.
    pub fn view_at(&mut self, t: f64) -> Result<CameraView, WorldError> {
        let to = self.time();
        let from = if self.step == 0 { to } else { to - WORLD_DT };
        if !(t >= from - 1e-9 && t <= to + 1e-9) {
            return Err(WorldError::OutsideLastStep { t, from, to });
        }
        let alpha = if to > from {
            ((t - from) / (to - from)).clamp(0.0, 1.0)
        } else {
            1.0
        };
        for (qi, d) in self.drives.iter().enumerate() {
            self.q_scratch[qi] = match d {
                Drive::Servo(_) => self.q_prev[qi] + alpha * (self.q[qi] - self.q_prev[qi]),
                Drive::Driven(s) => s.value(t),
            };
        }
        let _ = forward_kinematics(&self.robot.model, &mut self.scratch, &self.q_scratch);
        let mut displacement = self.target;
        for (axis, d) in displacement.iter_mut().enumerate() {
            if let Some(s) = &self.target_signals[axis] {
                *d = s.value(t);
            }
        }
        let offset = self.tv.offset_for_angles(displacement);
        Ok(CameraView {
            t,
            world_from_camera: self.scratch.link_pose[self.robot.camera_link],
            target_displacement: displacement,
            target_offset_m: offset,
            target_centre: self.tv.point(offset),
            tv: self.tv,
            scene_from_world: self.scene_from_world,
        })
    }
}

/// Sets the evaluation eye's tilt and pan (and the followers' pans) so that the camera's
/// optical axis passes through `point`: Gauss–Newton on the normalised image coordinates
/// `(x/z, y/z)` of the point, with a finite-difference 2×2 Jacobian, so no sign convention
/// of the robot is assumed.
fn aim_eyes(
    robot: &Robot,
    data: &mut Data,
    q: &mut [f64],
    point: &Point3<f64>,
) -> Result<(), String> {
    let model = &robot.model;
    let joints = [robot.eye_tilt, robot.eye_pan];
    let project = |q: &[f64], data: &mut Data| -> Option<Vector2<f64>> {
        forward_kinematics(model, data, q).ok()?;
        let p = data.link_pose[robot.camera_link].inverse_transform_point(point);
        (p.z > 1e-6).then(|| Vector2::new(p.x / p.z, p.y / p.z))
    };
    let sync = |q: &mut [f64]| {
        for &f in &robot.eye_pan_followers {
            q[f] = q[robot.eye_pan];
        }
    };
    let behind = || {
        format!(
            "point {:?} is behind the camera '{}'; the eyes cannot aim at it",
            [point.x, point.y, point.z],
            model.links[robot.camera_link].name
        )
    };
    sync(q);
    for _ in 0..100 {
        let e = project(q, data).ok_or_else(behind)?;
        if e.norm() < 1e-12 {
            break;
        }
        let h = 1e-7;
        let mut jac = Matrix2::zeros();
        for (c, &qi) in joints.iter().enumerate() {
            let saved = q[qi];
            q[qi] += h;
            sync(q);
            let ep = project(q, data).ok_or_else(behind)?;
            q[qi] = saved;
            sync(q);
            jac.set_column(c, &((ep - e) / h));
        }
        let Some(inv) = jac.try_inverse() else {
            return Err("the eye joints cannot move the line of sight (singular)".into());
        };
        let delta = -(inv * e);
        for (c, &qi) in joints.iter().enumerate() {
            let (lo, hi) = model.q_limits(qi);
            q[qi] = (q[qi] + delta[c]).clamp(lo, hi);
        }
        sync(q);
    }
    let e = project(q, data).ok_or_else(behind)?;
    if e.norm() > 1e-6 {
        return Err(format!(
            "point {:?} is out of the eyes' range: aiming leaves {:.2}° of error (eye_tilt {:.3} rad, eye_pan {:.3} rad)",
            [point.x, point.y, point.z],
            e.norm().atan().to_degrees(),
            q[robot.eye_tilt],
            q[robot.eye_pan]
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn eyes_start_aimed_and_tv_faces_the_robot() {
        let robot = Robot::load("armar3").unwrap();
        let s = Scenario::load("external-target").unwrap();
        let w = World::new(&robot, &s).unwrap();
        let p = w.camera_pose().inverse_transform_point(&w.fixation_point());
        assert!(p.x.abs() < 1e-6 * p.z && p.y.abs() < 1e-6 * p.z && p.z > 1.5);
        let tv = w.tv();
        assert!((tv.right - Vector3::new(0.0, -1.0, 0.0)).norm() < 0.05);
        assert!((tv.distance_m - 1.96).abs() < 0.02);
        assert_eq!(w.gaze_target(), w.fixation_point());
    }
}
