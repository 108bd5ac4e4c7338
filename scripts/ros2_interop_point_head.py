"""A foreign PointHead action client (Eclipse Cyclone DDS, Python) for gazestab's node.

Speaks ROS 2's action protocol on plain DDS as rmw_cyclonedds_cpp does (the node runs with
[point_head] service_mapping = "cyclone"): requests and replies on rq/<action>/_action/
<service>Request and rr/...Reply carry a 16-byte header (the client GUID's last 8 bytes and
a sequence number) before the request; the feedback and status topics are plain. While
publishing sensor_msgs/JointState (all joints at zero) so that the node knows the head's
pose, it checks that
  * a goal 0.1 rad off the optical axis, in the camera's frame, is accepted and executes,
    its feedback pointing_angle_error equal to atan(0.2 / 2.0) within 0.01 rad (nothing
    moves the joints here), and the status topic lists it EXECUTING;
  * a cancel request lists it, and its result is CANCELED;
  * a goal behind the camera ends ABORTED.
Exit 0 and "POINT HEAD OK" on success; a reason and exit 1 otherwise.

Usage: python ros2_interop_point_head.py DOMAIN JOINT_NAMES_COMMA_SEPARATED CAMERA_LINK
"""

import math
import os
import sys
import time
from dataclasses import dataclass

from cyclonedds.core import Policy, Qos
from cyclonedds.domain import DomainParticipant
from cyclonedds.idl import IdlStruct
from cyclonedds.idl.annotations import final
from cyclonedds.idl.types import array, float64, int8, int32, sequence, uint8, uint32
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cyclonedds.util import duration

ACTION = "head_controller/point_head_action"
PKG = "control_msgs::action::dds_::PointHead"
EXECUTING, SUCCEEDED, CANCELED, ABORTED = 2, 4, 5, 6


@final
@dataclass
class Time(IdlStruct, typename="builtin_interfaces::msg::dds_::Time_"):
    sec: int32
    nanosec: uint32


@final
@dataclass
class Header(IdlStruct, typename="std_msgs::msg::dds_::Header_"):
    stamp: Time
    frame_id: str


@final
@dataclass
class JointState(IdlStruct, typename="sensor_msgs::msg::dds_::JointState_"):
    header: Header
    name: sequence[str]
    position: sequence[float64]
    velocity: sequence[float64]
    effort: sequence[float64]


@final
@dataclass
class Point(IdlStruct, typename="geometry_msgs::msg::dds_::Point_"):
    x: float64
    y: float64
    z: float64


@final
@dataclass
class Vector3(IdlStruct, typename="geometry_msgs::msg::dds_::Vector3_"):
    x: float64
    y: float64
    z: float64


@final
@dataclass
class PointStamped(IdlStruct, typename="geometry_msgs::msg::dds_::PointStamped_"):
    header: Header
    point: Point


@final
@dataclass
class Duration(IdlStruct, typename="builtin_interfaces::msg::dds_::Duration_"):
    sec: int32
    nanosec: uint32


@final
@dataclass
class GoalInfo(IdlStruct, typename="action_msgs::msg::dds_::GoalInfo_"):
    goal_id: array[uint8, 16]
    stamp: Time


@final
@dataclass
class GoalStatus(IdlStruct, typename="action_msgs::msg::dds_::GoalStatus_"):
    goal_info: GoalInfo
    status: int8


@final
@dataclass
class GoalStatusArray(IdlStruct, typename="action_msgs::msg::dds_::GoalStatusArray_"):
    status_list: sequence[GoalStatus]


# Requests and replies: rmw_cyclonedds_cpp's header (client GUID's last 8 bytes, sequence
# number high and low) first, then the ROS 2 type's fields.
@final
@dataclass
class SendGoalRequest(IdlStruct, typename=PKG + "_SendGoal_Request_"):
    guid: array[uint8, 8]
    seq_high: int32
    seq_low: uint32
    goal_id: array[uint8, 16]
    target: PointStamped
    pointing_axis: Vector3
    pointing_frame: str
    min_duration: Duration
    max_velocity: float64


@final
@dataclass
class SendGoalResponse(IdlStruct, typename=PKG + "_SendGoal_Response_"):
    guid: array[uint8, 8]
    seq_high: int32
    seq_low: uint32
    accepted: bool
    stamp: Time


@final
@dataclass
class GetResultRequest(IdlStruct, typename=PKG + "_GetResult_Request_"):
    guid: array[uint8, 8]
    seq_high: int32
    seq_low: uint32
    goal_id: array[uint8, 16]


@final
@dataclass
class GetResultResponse(IdlStruct, typename=PKG + "_GetResult_Response_"):
    guid: array[uint8, 8]
    seq_high: int32
    seq_low: uint32
    status: int8
    structure_needs_at_least_one_member: uint8


@final
@dataclass
class CancelGoalRequest(IdlStruct, typename="action_msgs::srv::dds_::CancelGoal_Request_"):
    guid: array[uint8, 8]
    seq_high: int32
    seq_low: uint32
    goal_info: GoalInfo


@final
@dataclass
class CancelGoalResponse(IdlStruct, typename="action_msgs::srv::dds_::CancelGoal_Response_"):
    guid: array[uint8, 8]
    seq_high: int32
    seq_low: uint32
    return_code: int8
    goals_canceling: sequence[GoalInfo]


@final
@dataclass
class FeedbackMessage(IdlStruct, typename=PKG + "_FeedbackMessage_"):
    goal_id: array[uint8, 16]
    pointing_angle_error: float64


def fail(why):
    print(f"point head: {why}")
    print("POINT HEAD FAILED")
    sys.exit(1)


def main():
    domain = int(sys.argv[1])
    names = sys.argv[2].split(",")
    camera = sys.argv[3]
    cdr = Policy.DataRepresentation(use_cdrv0_representation=True)
    reliable = Qos(
        Policy.Reliability.Reliable(duration(milliseconds=100)),
        Policy.History.KeepLast(10),
        cdr,
    )
    latched = Qos(
        Policy.Reliability.Reliable(duration(milliseconds=100)),
        Policy.Durability.TransientLocal,
        Policy.History.KeepLast(1),
        cdr,
    )
    best_effort = Qos(Policy.Reliability.BestEffort, Policy.History.KeepLast(10), cdr)
    dp = DomainParticipant(domain)
    w_js = DataWriter(dp, Topic(dp, "rt/joint_states", JointState), qos=best_effort)

    def service(name, req, resp):
        w = DataWriter(dp, Topic(dp, f"rq/{ACTION}/_action/{name}Request", req), qos=reliable)
        r = DataReader(dp, Topic(dp, f"rr/{ACTION}/_action/{name}Reply", resp), qos=reliable)
        return w, r

    w_goal, r_goal = service("send_goal", SendGoalRequest, SendGoalResponse)
    w_result, r_result = service("get_result", GetResultRequest, GetResultResponse)
    w_cancel, r_cancel = service("cancel_goal", CancelGoalRequest, CancelGoalResponse)
    r_feedback = DataReader(
        dp, Topic(dp, f"rt/{ACTION}/_action/feedback", FeedbackMessage), qos=reliable
    )
    r_status = DataReader(
        dp, Topic(dp, f"rt/{ACTION}/_action/status", GoalStatusArray), qos=latched
    )
    guid = list(os.urandom(8))
    seq = [0]
    state = {"feedback": [], "status": {}}

    def tick():
        now = time.time()
        w_js.write(
            JointState(
                header=Header(stamp=Time(int(now), int((now % 1.0) * 1e9)), frame_id=""),
                name=names,
                position=[0.0] * len(names),
                velocity=[0.0] * len(names),
                effort=[],
            )
        )
        for m in r_feedback.take(N=100):
            state["feedback"].append((bytes(m.goal_id), m.pointing_angle_error))
        for m in r_status.take(N=10):
            for s in m.status_list:
                state["status"][bytes(s.goal_info.goal_id)] = s.status
        time.sleep(0.01)

    def call(writer, reader, make, seconds=5.0, resend_s=1.0):
        """Sends make(header) until a reply with our header arrives."""
        end = time.time() + seconds
        while time.time() < end:
            seq[0] += 1
            writer.write(make(guid, 0, seq[0]))
            resend = time.time() + resend_s
            while time.time() < min(resend, end):
                for m in reader.take(N=10):
                    if list(m.guid) == guid and m.seq_low == seq[0]:
                        return m
                tick()
        return None

    def send_goal(frame, x, y, z):
        goal_id = list(os.urandom(16))

        def make(g, hi, lo):
            return SendGoalRequest(
                guid=g, seq_high=hi, seq_low=lo, goal_id=goal_id,
                target=PointStamped(Header(Time(0, 0), frame), Point(x, y, z)),
                pointing_axis=Vector3(0.0, 0.0, 0.0), pointing_frame="",
                min_duration=Duration(0, 0), max_velocity=0.0,
            )

        r = call(w_goal, r_goal, make, seconds=10.0)
        if r is None or not r.accepted:
            fail(f"goal not accepted: {r}")
        return goal_id

    def result(goal_id, seconds=5.0):
        r = call(
            w_result, r_result,
            lambda g, hi, lo: GetResultRequest(guid=g, seq_high=hi, seq_low=lo, goal_id=goal_id),
            seconds=seconds, resend_s=seconds,
        )
        if r is None:
            fail("no result")
        return r.status

    # Let discovery and the node's joint state settle.
    for _ in range(50):
        tick()
    # 1. 0.2 m beside the optical axis at 2 m, in the camera's frame: executing, with feedback.
    a = send_goal(camera, 0.2, 0.0, 2.0)
    for _ in range(100):
        tick()
    errors = [e for g, e in state["feedback"] if g == bytes(a)]
    expected = math.atan2(0.2, 2.0)
    print(f"point head: {len(errors)} feedback messages, last {errors[-1] if errors else None}, "
          f"expected {expected:.4f}; status {state['status'].get(bytes(a))}")
    if len(errors) < 3 or abs(errors[-1] - expected) > 0.01:
        fail("feedback missing or not the angle to the target")
    if state["status"].get(bytes(a)) != EXECUTING:
        fail("the status topic does not list the goal as executing")
    # 2. Cancel it.
    c = call(
        w_cancel, r_cancel,
        lambda g, hi, lo: CancelGoalRequest(
            guid=g, seq_high=hi, seq_low=lo, goal_info=GoalInfo(goal_id=a, stamp=Time(0, 0))
        ),
    )
    if c is None or not any(list(gi.goal_id) == a for gi in c.goals_canceling):
        fail(f"cancel answer does not list the goal: {c}")
    s = result(a)
    print(f"point head: canceled goal's result status {s}")
    if s != CANCELED:
        fail("the canceled goal's status is not CANCELED")
    # 3. Behind the camera: aborted.
    b = send_goal(camera, 0.0, 0.0, -2.0)
    s = result(b)
    print(f"point head: goal behind the camera: result status {s}")
    if s != ABORTED:
        fail("a goal behind the camera was not aborted")
    print("POINT HEAD OK")


if __name__ == "__main__":
    main()
