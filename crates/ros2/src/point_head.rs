//! The `control_msgs/action/PointHead` action server: "look at this point", as ROS head
//! controllers offer it (TIAGo's `/head_controller/point_head_action`).
//!
//! Wire types, field for field `control_msgs/action/PointHead` (Jazzy):
//! Goal `{target: geometry_msgs/PointStamped, pointing_axis: geometry_msgs/Vector3,
//! pointing_frame: string, min_duration: builtin_interfaces/Duration, max_velocity:
//! float64}`, Result `{}` (an empty message, which ROS 2 puts on the wire as one `uint8
//! structure_needs_at_least_one_member`), Feedback `{pointing_angle_error: float64}`;
//! wrapped by `ros2_client::action` in the action protocol's `SendGoal`/`GetResult`
//! services and `FeedbackMessage` (with a `unique_identifier_msgs/UUID` goal id), the
//! `action_msgs/CancelGoal` service and the `action_msgs/GoalStatusArray` topic under
//! `<name>/_action/`.
//!
//! Semantics (see `docs/ros2.md`):
//! * `target.header.frame_id`: any link of the robot model, or empty for the model's root
//!   (the frame of `/gazestab/target` and of the kinematics). The point is put into the root
//!   frame once, at the joint positions of the goal's arrival.
//! * `pointing_frame` / `pointing_axis`: only the camera's optical axis is supported: the
//!   frame empty or the camera link, the axis zero (default) or along +z of the camera's
//!   optical frame. Anything else is aborted, saying so.
//! * Unreachable targets are aborted at once: an unknown frame, non-finite numbers, a target
//!   closer than [`MIN_DISTANCE_M`] to the camera, or one the camera cannot point at within
//!   its joints' limits (a bounded search over the controlled joints, [`Aim::best_error`]:
//!   behind the head, beyond the ranges). So is a goal when the method has no IK (it would
//!   not move the gaze), and one before the first joint state.
//! * Executing: the gaze target of the controller's IK is moved to the target, at most at
//!   `max_velocity` rad/s about the camera when it is positive (a target point swept from
//!   the current line of sight; the IK follows it), at once otherwise. Feedback
//!   `pointing_angle_error` (rad: the angle between the optical axis and the direction from
//!   the camera to the target) at [`FEEDBACK_PERIOD_S`]. Success when that error is within
//!   `tolerance_rad` and `min_duration` has passed; abort when it has not come within it
//!   `timeout_s` after `min_duration`.
//! * A new goal preempts the executing one, which ends CANCELED (as ros2_control's
//!   joint_trajectory_controller does); a cancel request ends it CANCELED. The gaze target
//!   stays where the goal left it.

use super::msg::{PointStamped, RosDuration, TypeName, Vector3 as MsgVector3};
use gazestab_core::control::Method;
use gazestab_core::kinematics::{forward_kinematics, link_jacobian, Data};
use gazestab_core::robot::Robot;
use nalgebra::{Matrix3, Matrix6xX, Point3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

/// The action type, `control_msgs/action/PointHead`.
pub const ACTION_TYPE: TypeName = ("control_msgs", "PointHead");

/// Feedback period (s of node time): 10 Hz.
pub const FEEDBACK_PERIOD_S: f64 = 0.1;

/// A target closer than this to the camera (m) is unreachable (its direction is not
/// defined well enough to look at).
pub const MIN_DISTANCE_M: f64 = 0.05;

/// `control_msgs/action/PointHead` Goal.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct PointHeadGoal {
    /// The point to look at, in `header.frame_id` (a link of the robot, or empty: the root).
    pub target: PointStamped,
    /// The axis to point at the target, in `pointing_frame` (zero: the optical axis).
    pub pointing_axis: MsgVector3,
    /// The frame of `pointing_axis` (empty: the camera's optical frame).
    pub pointing_frame: String,
    /// The shortest time the goal takes.
    pub min_duration: RosDuration,
    /// The largest angular speed of the gaze shift (rad/s); 0 or less: no limit beyond the
    /// controller's.
    pub max_velocity: f64,
}

/// `control_msgs/action/PointHead` Result: empty, as ROS 2 sends an empty message.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct PointHeadResult {
    /// The placeholder field rosidl adds to an empty message (always 0).
    pub structure_needs_at_least_one_member: u8,
}

/// `control_msgs/action/PointHead` Feedback.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct PointHeadFeedback {
    /// The angle between the pointing axis and the direction to the target (rad).
    pub pointing_angle_error: f64,
}

impl ros2_client::Message for PointHeadGoal {}
impl ros2_client::Message for PointHeadResult {}
impl ros2_client::Message for PointHeadFeedback {}

/// The camera's pointing geometry on the robot model: forward kinematics in a workspace
/// allocated once.
#[derive(Debug, Clone)]
pub struct Aim {
    robot: Robot,
    data: Data,
    jacobian: Matrix6xX<f64>,
    q: Vec<f64>,
}

impl Aim {
    /// The geometry of `robot`'s camera.
    pub fn new(robot: &Robot) -> Aim {
        Aim {
            data: Data::new(&robot.model),
            jacobian: Matrix6xX::zeros(robot.nq()),
            q: vec![0.0; robot.nq()],
            robot: robot.clone(),
        }
    }

    /// The camera's position and optical axis (root frame) at joint positions `q`.
    pub fn camera(&mut self, q: &[f64]) -> Option<(Point3<f64>, Vector3<f64>)> {
        forward_kinematics(&self.robot.model, &mut self.data, q).ok()?;
        let pose = self.data.pose(self.robot.camera_link);
        Some((
            Point3::from(pose.translation.vector),
            pose.rotation * Vector3::z(),
        ))
    }

    /// The angle (rad) between the optical axis and the direction from the camera to
    /// `target` (root frame) at `q`; `None` for a target at the camera or bad input.
    pub fn error(&mut self, q: &[f64], target: &Vector3<f64>) -> Option<f64> {
        let (c, z) = self.camera(q)?;
        let d = target - c.coords;
        let n = d.norm();
        (n > 1e-9 && n.is_finite()).then(|| z.angle(&(d / n)))
    }

    /// The goal's target in the root frame at `q`, or why it cannot be looked at (the
    /// abort reason). Checks the frames, the axis, the numbers, the distance and the
    /// reach ([`Aim::best_error`] against `reach_rad`).
    pub fn resolve(
        &mut self,
        goal: &PointHeadGoal,
        q: &[f64],
        reach_rad: f64,
    ) -> Result<Vector3<f64>, String> {
        let model = &self.robot.model;
        let camera = model.links[self.robot.camera_link].name.clone();
        let pf = goal.pointing_frame.trim_start_matches('/');
        if !(pf.is_empty() || pf == camera) {
            return Err(format!(
                "pointing_frame '{}': only the camera's optical frame ('{camera}' or empty) is supported",
                goal.pointing_frame
            ));
        }
        let a = Vector3::new(
            goal.pointing_axis.x,
            goal.pointing_axis.y,
            goal.pointing_axis.z,
        );
        if !a.iter().all(|v| v.is_finite()) {
            return Err("pointing_axis is not finite".into());
        }
        if a.norm() > 0.0 && a.normalize().angle(&Vector3::z()) > 1e-6 {
            return Err(format!(
                "pointing_axis ({}, {}, {}): only the optical axis (0, 0, 1) of '{camera}' (or zero) is supported",
                a.x, a.y, a.z
            ));
        }
        let frame = goal.target.header.frame_id.trim_start_matches('/');
        let link = if frame.is_empty() {
            0
        } else {
            model.link_index(frame).ok_or_else(|| {
                format!(
                    "target frame '{frame}' is not a link of robot '{}' (empty: its root '{}')",
                    self.robot.name, model.links[0].name
                )
            })?
        };
        let p = &goal.target.point;
        let p = Point3::new(p.x, p.y, p.z);
        if !p.coords.iter().all(|v| v.is_finite()) {
            return Err("target point is not finite".into());
        }
        if goal.min_duration.to_secs().is_none() || !goal.max_velocity.is_finite() {
            return Err("min_duration or max_velocity is malformed".into());
        }
        forward_kinematics(model, &mut self.data, q)
            .map_err(|e| format!("joint positions: {e}"))?;
        let target = (self.data.pose(link) * p).coords;
        let (c, _) = self.camera(q).ok_or("joint positions unusable")?;
        let dist = (target - c.coords).norm();
        if dist < MIN_DISTANCE_M {
            return Err(format!(
                "target {dist:.3} m from the camera (at least {MIN_DISTANCE_M} m)"
            ));
        }
        let best = self.best_error(q, &target);
        if best > reach_rad {
            return Err(format!(
                "target unreachable: the camera cannot point within {reach_rad:.3} rad of it inside its joints' limits (best {best:.3} rad)"
            ));
        }
        Ok(target)
    }

    /// The smallest pointing error (rad) a bounded search finds over the controlled joints
    /// within their position limits, from `q`: 200 damped-least-squares steps on the
    /// camera's rotation (damping 0.05), each clamped to the limits.
    pub fn best_error(&mut self, q: &[f64], target: &Vector3<f64>) -> f64 {
        let model = &self.robot.model;
        if q.len() != self.q.len() {
            return f64::INFINITY;
        }
        self.q.copy_from_slice(q);
        let mut best = f64::INFINITY;
        for _ in 0..200 {
            if forward_kinematics(model, &mut self.data, &self.q).is_err() {
                return f64::INFINITY;
            }
            let pose = *self.data.pose(self.robot.camera_link);
            let z = pose.rotation * Vector3::z();
            let d = target - pose.translation.vector;
            let n = d.norm();
            if n.is_nan() || n <= 1e-9 {
                return f64::INFINITY;
            }
            let d = d / n;
            let err = z.angle(&d);
            best = best.min(err);
            if err < 1e-4 {
                break;
            }
            // The rotation that turns z onto d (at most 0.3 rad a step).
            let w = z.cross(&d);
            let w = if w.norm() < 1e-9 {
                // Opposite: any perpendicular axis.
                pose.rotation * Vector3::x() * 0.3
            } else {
                w.normalize() * err.min(0.3)
            };
            if link_jacobian(
                model,
                &self.data,
                self.robot.camera_link,
                &mut self.jacobian,
            )
            .is_err()
            {
                return best;
            }
            let mut jjt = Matrix3::<f64>::identity() * 0.05f64.powi(2);
            for &i in &self.robot.controlled {
                let c = self.jacobian.fixed_view::<3, 1>(3, i).into_owned();
                jjt += c * c.transpose();
            }
            let Some(inv) = jjt.try_inverse() else {
                return best;
            };
            let y = inv * w;
            for &i in &self.robot.controlled {
                let c = self.jacobian.fixed_view::<3, 1>(3, i);
                let (lo, hi) = model.q_limits(i);
                self.q[i] = (self.q[i] + c.dot(&y)).clamp(lo, hi);
            }
        }
        best
    }
}

/// How a running goal stands after a tick.
#[derive(Debug, Clone, PartialEq)]
pub enum Progress {
    /// Still moving; the pointing error (rad), if the camera's pose is known.
    Running(Option<f64>),
    /// On target within the tolerance after `min_duration`; the error (rad).
    Succeeded(f64),
    /// Given up (the reason).
    Aborted(String),
}

/// A goal being executed: its target and the gaze target swept towards it.
#[derive(Debug, Clone, PartialEq)]
pub struct GoalRun {
    /// The target (m, root frame).
    pub target: Vector3<f64>,
    /// The gaze target given to the controller now (m, root frame).
    pub aim: Vector3<f64>,
    /// Node time of the start (s).
    pub start_t: f64,
    /// `min_duration` (s).
    pub min_duration_s: f64,
    /// `max_velocity` (rad/s; ≤ 0: none).
    pub max_velocity: f64,
    last_t: f64,
}

impl GoalRun {
    /// Starts towards `target` at node time `t`, the gaze target starting on the current
    /// line of sight at the target's distance (or on the target when there is no limit).
    pub fn start(
        aim: &mut Aim,
        goal: &PointHeadGoal,
        target: Vector3<f64>,
        q: &[f64],
        t: f64,
    ) -> GoalRun {
        let from = match (goal.max_velocity > 0.0, aim.camera(q)) {
            (true, Some((c, z))) => c.coords + z * (target - c.coords).norm(),
            _ => target,
        };
        GoalRun {
            target,
            aim: from,
            start_t: t,
            min_duration_s: goal.min_duration.to_secs().unwrap_or(0.0).max(0.0),
            max_velocity: goal.max_velocity,
            last_t: t,
        }
    }

    /// One control tick at node time `t` with joint positions `q`: sweeps the gaze target
    /// and judges the goal (`tolerance` rad, `timeout_s` after `min_duration`).
    pub fn step(
        &mut self,
        aim: &mut Aim,
        q: &[f64],
        t: f64,
        tolerance: f64,
        timeout_s: f64,
    ) -> Progress {
        let dt = (t - self.last_t).max(0.0);
        self.last_t = t;
        if self.max_velocity > 0.0 && self.aim != self.target {
            if let Some((c, _)) = aim.camera(q) {
                let a = self.aim - c.coords;
                let b = self.target - c.coords;
                let angle = a.angle(&b);
                let step = self.max_velocity * dt;
                if angle.is_nan() || angle <= step {
                    self.aim = self.target;
                } else {
                    let axis = a.cross(&b);
                    let r = UnitQuaternion::from_axis_angle(
                        &nalgebra::Unit::new_normalize(if axis.norm() > 1e-12 {
                            axis
                        } else {
                            Vector3::z()
                        }),
                        step,
                    );
                    self.aim = c.coords + (r * a).normalize() * b.norm();
                }
            } else {
                self.aim = self.target;
            }
        }
        let error = aim.error(q, &self.target);
        let elapsed = t - self.start_t;
        match error {
            Some(e) if e <= tolerance && elapsed >= self.min_duration_s && self.aim == self.target => {
                Progress::Succeeded(e)
            }
            e if elapsed > self.min_duration_s + timeout_s => Progress::Aborted(format!(
                "the gaze did not come within {tolerance} rad of the target in {timeout_s} s after min_duration (error {})",
                e.map_or("unknown".into(), |e| format!("{e:.4} rad"))
            )),
            e => Progress::Running(e),
        }
    }
}

/// Why the controller cannot serve a goal: a method without the IK (which aims the gaze),
/// or the IK's gain `kp` at 0 (the paper's stabilization setting: it holds the fixation and
/// does not follow a target).
pub fn method_aims(method: Method, kp: f64) -> Result<(), String> {
    if !method.combination().ik {
        return Err(format!(
            "method {method} does not aim the gaze (no IK): choose one with the IK"
        ));
    }
    if kp.is_nan() || kp <= 0.0 {
        return Err(format!(
            "the IK's gain kp is {kp}: it holds the fixation and follows no target; set [controller] kp > 0 (e.g. 4) in node.toml"
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msg::{Header, Point, Time};

    fn goal(frame: &str, x: f64, y: f64, z: f64) -> PointHeadGoal {
        PointHeadGoal {
            target: PointStamped {
                header: Header {
                    stamp: Time::default(),
                    frame_id: frame.into(),
                },
                point: Point { x, y, z },
            },
            ..PointHeadGoal::default()
        }
    }

    fn start_q(robot: &Robot) -> Vec<f64> {
        vec![0.0; robot.nq()]
    }

    /// A point 2 m ahead of the camera, `side` m off its axis.
    fn ahead(aim: &mut Aim, q: &[f64], side: f64) -> Vector3<f64> {
        let (c, z) = aim.camera(q).unwrap();
        let p = z.cross(&Vector3::z()).normalize();
        c.coords + 2.0 * z + side * p
    }

    #[test]
    fn the_wire_layout_is_control_msgs_point_head() {
        use byteorder::LittleEndian;
        use ros2_client::dds::rustdds::cdr_encoding::to_vec;
        let mut g = goal("base", 1.0, 2.0, 3.0);
        g.pointing_axis.z = 1.0;
        g.pointing_frame = "cam".into();
        g.min_duration = RosDuration { sec: 2, nanosec: 7 };
        g.max_velocity = 0.5;
        let b = to_vec::<_, LittleEndian>(&g).unwrap();
        let u32_at = |i: usize| u32::from_le_bytes(b[i..i + 4].try_into().unwrap());
        let f64_at = |i: usize| f64::from_le_bytes(b[i..i + 8].try_into().unwrap());
        // header (stamp 0 0, "base\0"), pad to 16, the point, the axis.
        assert_eq!((u32_at(8), &b[12..17]), (5, &b"base\0"[..]));
        assert_eq!((f64_at(24), f64_at(32), f64_at(40)), (1.0, 2.0, 3.0));
        assert_eq!(f64_at(64), 1.0);
        // pointing_frame "cam\0", min_duration, max_velocity aligned to 8.
        assert_eq!((u32_at(72), &b[76..80]), (4, &b"cam\0"[..]));
        assert_eq!((u32_at(80), u32_at(84)), (2, 7));
        assert_eq!((f64_at(88), b.len()), (0.5, 96));
        assert_eq!(
            to_vec::<_, LittleEndian>(&PointHeadResult::default()).unwrap(),
            [0]
        );
        assert_eq!(
            to_vec::<_, LittleEndian>(&PointHeadFeedback {
                pointing_angle_error: 0.25
            })
            .unwrap(),
            0.25f64.to_le_bytes()
        );
    }

    #[test]
    fn goals_are_checked_and_unreachable_ones_said_why() {
        let robot = Robot::load("armar3").unwrap();
        let mut aim = Aim::new(&robot);
        let q = start_q(&robot);
        let root = robot.model.links[0].name.clone();
        let camera = robot.model.links[robot.camera_link].name.clone();
        // In front: reachable, in the root frame as given.
        let p = ahead(&mut aim, &q, 0.3);
        let t = aim.resolve(&goal("", p.x, p.y, p.z), &q, 0.02).unwrap();
        assert_eq!(t, p);
        let t2 = aim.resolve(&goal(&root, p.x, p.y, p.z), &q, 0.02).unwrap();
        assert_eq!(t, t2);
        // A point on the optical axis in the camera frame is on target already.
        let (c, z) = aim.camera(&q).unwrap();
        let on_axis = aim
            .resolve(&goal(&camera, 0.0, 0.0, 1.0), &q, 0.02)
            .unwrap();
        assert!((on_axis - (c.coords + z)).norm() < 1e-9);
        assert!(aim.error(&q, &on_axis).unwrap() < 1e-6);
        // Behind the head.
        let behind = c.coords - z * 2.0;
        let e = aim
            .resolve(&goal("", behind.x, behind.y, behind.z), &q, 0.02)
            .unwrap_err();
        assert!(e.contains("unreachable"), "{e}");
        let e = aim
            .resolve(&goal("no_such_link", 1.0, 0.0, 0.0), &q, 0.02)
            .unwrap_err();
        assert!(e.contains("no_such_link") && e.contains(&root), "{e}");
        let e = aim
            .resolve(&goal("", f64::NAN, 0.0, 0.0), &q, 0.02)
            .unwrap_err();
        assert!(e.contains("finite"), "{e}");
        let p = ahead(&mut aim, &q, 0.0);
        let mut g = goal("", p.x, p.y, p.z);
        g.pointing_axis.x = 1.0;
        let e = aim.resolve(&g, &q, 0.02).unwrap_err();
        assert!(e.contains("pointing_axis"), "{e}");
        let mut g = goal("", p.x, p.y, p.z);
        g.pointing_frame = root.clone();
        let e = aim.resolve(&g, &q, 0.02).unwrap_err();
        assert!(e.contains("pointing_frame"), "{e}");
        let mut g = goal("", p.x, p.y, p.z);
        g.pointing_frame = camera.clone();
        g.pointing_axis.z = 2.0;
        assert!(aim.resolve(&g, &q, 0.02).is_ok());
        assert!(method_aims(Method::Vor, 4.0).is_err());
        assert!(method_aims(Method::ReafferenceFull, 0.0)
            .unwrap_err()
            .contains("kp"));
        assert!(method_aims(Method::ReafferenceFull, 4.0).is_ok());
    }

    #[test]
    fn the_swept_target_moves_at_max_velocity_and_the_goal_waits_for_min_duration() {
        let robot = Robot::load("armar3").unwrap();
        let mut aim = Aim::new(&robot);
        let q = start_q(&robot);
        let (c, _) = aim.camera(&q).unwrap();
        let p = ahead(&mut aim, &q, 0.8);
        let mut g = goal("", p.x, p.y, p.z);
        g.max_velocity = 0.5;
        g.min_duration = RosDuration { sec: 1, nanosec: 0 };
        let target = aim.resolve(&g, &q, 0.02).unwrap();
        let mut run = GoalRun::start(&mut aim, &g, target, &q, 10.0);
        let mut prev = run.aim;
        for k in 1..=5 {
            let p = run.step(&mut aim, &q, 10.0 + 0.01 * k as f64, 0.01, 5.0);
            assert!(matches!(p, Progress::Running(Some(_))), "{p:?}");
            let swept = (prev - c.coords).angle(&(run.aim - c.coords));
            assert!((swept - 0.005).abs() < 1e-9, "{swept}");
            prev = run.aim;
        }
        // The head does not move here (q fixed): after the timeout the goal aborts.
        let p = run.step(&mut aim, &q, 16.5, 0.01, 5.0);
        assert!(
            matches!(&p, Progress::Aborted(m) if m.contains("did not come within")),
            "{p:?}"
        );
        // A target already on the line of sight succeeds, but only after min_duration.
        let (c, z) = aim.camera(&q).unwrap();
        let ahead = c.coords + 2.0 * z;
        let mut run = GoalRun::start(&mut aim, &g, ahead, &q, 0.0);
        assert!(matches!(
            run.step(&mut aim, &q, 0.5, 0.01, 5.0),
            Progress::Running(_)
        ));
        assert!(
            matches!(run.step(&mut aim, &q, 1.0, 0.01, 5.0), Progress::Succeeded(e) if e < 0.01)
        );
    }
}
