//! The `control_msgs/action/PointHead` server on DDS ([`crate::point_head`] has the types and
//! the geometry): served from the control thread after every tick, so that goals run on the
//! node clock (simulated time with `use_sim_time`).
//!
//! Protocol (ROS 2 actions): a goal request is answered `accepted` at once, with the node
//! time as its stamp; it then runs (EXECUTING) or is aborted at once (ABORTED: unreachable,
//! unsupported axis, no IK, no joint state yet; the reason in the node's log). A new goal
//! ends the executing one CANCELED; a cancel request (one goal, all, or all accepted before
//! a stamp) ends the matching executing goal CANCELED and lists it in the answer (return
//! code 0; 2 for an unknown goal id, 3 for a goal already ended). A result request is
//! answered when its goal has ended (status and the empty result), at once for a goal
//! unknown to the server (status UNKNOWN). The status array of the last [`KEPT_GOALS`]
//! goals is published (reliable, transient local) on every change.

use super::config::{split_topic, PointHeadSection, Reliability, ServiceMappingKey};
use super::core::NodeCore;
use super::dds;
use super::error::DdsError;
use super::msg::Point;
use super::point_head::{
    method_aims, Aim, GoalRun, PointHeadFeedback, PointHeadGoal, PointHeadResult, Progress,
    ACTION_TYPE, FEEDBACK_PERIOD_S,
};
use gazestab_core::robot::Robot;
use ros2_client::action::{
    ActionServer, ActionServerQosPolicies, GetResultResponse, GoalId, GoalInfo, GoalStatusEnum,
    SendGoalResponse,
};
use ros2_client::action_msgs::{
    CancelGoalResponse, CancelGoalResponseEnum, GoalStatus, GoalStatusArray,
};
use ros2_client::builtin_interfaces::Time as RosTime;
use ros2_client::dds::{Node, ServiceMapping};
use ros2_client::request_id::RmwRequestId;
use ros2_client::{ActionTypeName, Name};
use serde::Deserialize;
use std::collections::VecDeque;

/// Goals whose status the server keeps (and publishes) after they end.
pub const KEPT_GOALS: usize = 32;

/// `action_msgs/CancelGoal` request, read through serde (ros2-client keeps its field
/// private).
#[derive(Deserialize)]
struct CancelRequest {
    goal_info: GoalInfo,
}

/// The PointHead server. See the module documentation.
pub struct PointHeadAction {
    server: ActionServer<PointHeadGoal, PointHeadResult, PointHeadFeedback>,
    name: String,
    aim: Aim,
    config: PointHeadSection,
    origin_sec: i64,
    active: Option<(GoalId, GoalRun)>,
    goals: VecDeque<(GoalInfo, GoalStatusEnum)>,
    waiting: Vec<(RmwRequestId, GoalId)>,
    last_feedback_t: f64,
    changed: bool,
}

fn terminal(s: GoalStatusEnum) -> bool {
    matches!(
        s,
        GoalStatusEnum::Succeeded | GoalStatusEnum::Canceled | GoalStatusEnum::Aborted
    )
}

impl PointHeadAction {
    /// The server `config.action` on `node` for `robot`, stamps on the node clock of origin
    /// `origin_sec`.
    pub fn new(
        node: &mut Node,
        robot: &Robot,
        config: &PointHeadSection,
        origin_sec: i64,
    ) -> Result<PointHeadAction, DdsError> {
        let what = || format!("action {}", config.action);
        let (ns, base) = split_topic(&config.action).map_err(|e| DdsError {
            what: what(),
            detail: e,
        })?;
        let name = Name::new(&ns, &base).map_err(|e| DdsError::new(what(), e))?;
        // As rclcpp's defaults: services and feedback reliable, volatile, keep last 10; the
        // status reliable, transient local, keep last 1.
        let services = dds::qos(Reliability::Reliable, 10, false);
        let policies = ActionServerQosPolicies {
            goal_service: services.clone(),
            result_service: services.clone(),
            cancel_service: services.clone(),
            feedback_publisher: services,
            status_publisher: dds::qos(Reliability::Reliable, 1, true),
        };
        let server = node
            .create_action_server(
                match config.service_mapping {
                    ServiceMappingKey::Enhanced => ServiceMapping::Enhanced,
                    ServiceMappingKey::Cyclone => ServiceMapping::Cyclone,
                    ServiceMappingKey::Basic => ServiceMapping::Basic,
                },
                &name,
                &ActionTypeName::new(ACTION_TYPE.0, ACTION_TYPE.1),
                policies,
            )
            .map_err(|e| DdsError::new(what(), e))?;
        Ok(PointHeadAction {
            server,
            name: config.action.clone(),
            aim: Aim::new(robot),
            config: config.clone(),
            origin_sec,
            active: None,
            goals: VecDeque::new(),
            waiting: Vec::new(),
            last_feedback_t: f64::NEG_INFINITY,
            changed: false,
        })
    }

    fn set_status(&mut self, id: GoalId, status: GoalStatusEnum) {
        if let Some(g) = self.goals.iter_mut().find(|g| g.0.goal_id == id) {
            g.1 = status;
            self.changed = true;
        }
    }

    fn status(&self, id: GoalId) -> Option<GoalStatusEnum> {
        self.goals.iter().find(|g| g.0.goal_id == id).map(|g| g.1)
    }

    fn end(&mut self, id: GoalId, status: GoalStatusEnum, why: &str) {
        eprintln!(
            "gazestab ros2: {} goal {id:?}: {} ({why})",
            self.name,
            match status {
                GoalStatusEnum::Succeeded => "succeeded",
                GoalStatusEnum::Canceled => "canceled",
                _ => "aborted",
            }
        );
        self.set_status(id, status);
        if self.active.as_ref().is_some_and(|a| a.0 == id) {
            self.active = None;
        }
    }

    /// Serves the action after a control tick at node time `t`: new goals, cancel and
    /// result requests, the executing goal's step (its gaze target set in `core`), feedback
    /// and status.
    pub fn service(&mut self, t: f64, core: &mut NodeCore) {
        let ns = ((self.origin_sec as f64 + t) * 1e9).round();
        let now = RosTime::from_nanos(if ns.is_finite() { ns as i64 } else { 0 });
        while let Ok(Some((req_id, req))) = self.server.receive_goal() {
            let id = req.goal_id;
            let _ = self.server.send_goal_response(
                req_id,
                SendGoalResponse {
                    accepted: true,
                    stamp: now,
                },
            );
            if let Some((old, _)) = self.active.take() {
                self.end(old, GoalStatusEnum::Canceled, "preempted by a new goal");
            }
            self.goals.push_back((
                GoalInfo {
                    goal_id: id,
                    stamp: now,
                },
                GoalStatusEnum::Accepted,
            ));
            while self.goals.len() > KEPT_GOALS {
                self.goals.pop_front();
            }
            self.changed = true;
            let q = core.joint_positions().to_vec();
            let ctl = core.controller();
            let checked = method_aims(ctl.method(), ctl.config().ik.kp)
                .and_then(|_| match core.last_joint_state_t() {
                    Some(_) => Ok(()),
                    None => Err("no joint state received yet".to_string()),
                })
                .and_then(|_| self.aim.resolve(&req.goal, &q, self.config.reach_rad()));
            match checked {
                Ok(target) => {
                    let run = GoalRun::start(&mut self.aim, &req.goal, target, &q, t);
                    eprintln!(
                        "gazestab ros2: {} goal {id:?}: executing, target ({:.3}, {:.3}, {:.3}) m (root frame)",
                        self.name, target.x, target.y, target.z
                    );
                    self.set_status(id, GoalStatusEnum::Executing);
                    self.active = Some((id, run));
                    self.last_feedback_t = f64::NEG_INFINITY;
                }
                Err(why) => self.end(id, GoalStatusEnum::Aborted, &why),
            }
        }

        while let Ok(Some((req_id, req))) = self.server.receive_cancel_request() {
            let info = serde_json::to_value(&req)
                .ok()
                .and_then(|v| serde_json::from_value::<CancelRequest>(v).ok())
                .map(|c| c.goal_info);
            let mut canceling = Vec::new();
            let mut code = CancelGoalResponseEnum::None;
            if let Some(info) = info {
                let any_id = info.goal_id == GoalId::ZERO;
                let before = info.stamp.to_nanos();
                if !any_id && self.status(info.goal_id).is_none() {
                    code = CancelGoalResponseEnum::UnknownGoal;
                } else if !any_id && self.status(info.goal_id).is_some_and(terminal) {
                    code = CancelGoalResponseEnum::GoalTerminated;
                }
                if let Some((id, _)) = &self.active {
                    let g = self.goals.iter().find(|g| g.0.goal_id == *id).cloned();
                    if let Some((gi, _)) = g {
                        let by_id = !any_id && gi.goal_id == info.goal_id;
                        let by_stamp = (any_id && before == 0)
                            || (before != 0 && gi.stamp.to_nanos() <= before);
                        if by_id || by_stamp {
                            canceling.push(gi);
                        }
                    }
                }
            }
            let _ = self.server.send_cancel_response(
                req_id,
                CancelGoalResponse {
                    return_code: if canceling.is_empty() {
                        code
                    } else {
                        CancelGoalResponseEnum::None
                    },
                    goals_canceling: canceling.clone(),
                },
            );
            for gi in canceling {
                self.set_status(gi.goal_id, GoalStatusEnum::Canceling);
                self.end(gi.goal_id, GoalStatusEnum::Canceled, "cancel requested");
            }
        }

        if let Some((id, mut run)) = self.active.take() {
            let c = &self.config;
            let progress = run.step(
                &mut self.aim,
                core.joint_positions(),
                t,
                c.tolerance_rad,
                c.timeout_s,
            );
            let a = run.aim;
            core.on_target(&Point {
                x: a.x,
                y: a.y,
                z: a.z,
            });
            self.active = Some((id, run));
            let feedback = |s: &Self, e: f64| {
                let _ = s.server.send_feedback(
                    id,
                    PointHeadFeedback {
                        pointing_angle_error: e,
                    },
                );
            };
            match progress {
                Progress::Running(e) => {
                    if t - self.last_feedback_t >= FEEDBACK_PERIOD_S - 1e-9 {
                        if let Some(e) = e {
                            feedback(self, e);
                        }
                        self.last_feedback_t = t;
                    }
                }
                Progress::Succeeded(e) => {
                    feedback(self, e);
                    self.end(
                        id,
                        GoalStatusEnum::Succeeded,
                        &format!("pointing error {e:.4} rad"),
                    );
                }
                Progress::Aborted(why) => self.end(id, GoalStatusEnum::Aborted, &why),
            }
        }

        while let Ok(Some((req_id, req))) = self.server.receive_result_request() {
            self.waiting.push((req_id, req.goal_id));
        }
        let mut k = 0;
        while k < self.waiting.len() {
            let (req_id, id) = self.waiting[k];
            let status = self.status(id);
            if status.is_none_or(terminal) {
                let _ = self.server.send_result(
                    req_id,
                    GetResultResponse {
                        status: status.unwrap_or(GoalStatusEnum::Unknown),
                        result: PointHeadResult::default(),
                    },
                );
                self.waiting.swap_remove(k);
            } else {
                k += 1;
            }
        }

        if self.changed {
            self.changed = false;
            let _ = self.server.send_goal_statuses(GoalStatusArray {
                status_list: self
                    .goals
                    .iter()
                    .map(|(info, status)| GoalStatus {
                        goal_info: info.clone(),
                        status: *status,
                    })
                    .collect(),
            });
        }
    }
}
