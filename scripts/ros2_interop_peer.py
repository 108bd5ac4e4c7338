"""A foreign DDS peer (Eclipse Cyclone DDS, Python) for gazestab's ROS 2 node.

Publishes sensor_msgs/JointState and sensor_msgs/Imu at 100 Hz under the ROS 2 wire names
(topics rt/..., types pkg::msg::dds_::Name_, plain CDR), receives the node's
std_msgs/Float64MultiArray command and its std_msgs/String faults, and checks that
  * commands arrive, with one finite value per command joint;
  * the node decoded our messages: its faults drop `encoder_stale` and `gyro_stale`;
  * the node's diagnostics echo our angular velocity (gyro afference).
Exit 0 and "PEER OK" on success; a reason and exit 1 otherwise.

Usage: python ros2_interop_peer.py DOMAIN JOINT_NAMES_COMMA_SEPARATED N_COMMAND SECONDS
"""

import math
import sys
import time
from dataclasses import dataclass

from cyclonedds.core import Policy, Qos
from cyclonedds.domain import DomainParticipant
from cyclonedds.idl import IdlStruct
from cyclonedds.idl.annotations import final
from cyclonedds.idl.types import array, float64, int32, sequence, uint32
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cyclonedds.util import duration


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
class Quaternion(IdlStruct, typename="geometry_msgs::msg::dds_::Quaternion_"):
    x: float64
    y: float64
    z: float64
    w: float64


@final
@dataclass
class Vector3(IdlStruct, typename="geometry_msgs::msg::dds_::Vector3_"):
    x: float64
    y: float64
    z: float64


@final
@dataclass
class Imu(IdlStruct, typename="sensor_msgs::msg::dds_::Imu_"):
    header: Header
    orientation: Quaternion
    orientation_covariance: array[float64, 9]
    angular_velocity: Vector3
    angular_velocity_covariance: array[float64, 9]
    linear_acceleration: Vector3
    linear_acceleration_covariance: array[float64, 9]


@final
@dataclass
class MultiArrayDimension(IdlStruct, typename="std_msgs::msg::dds_::MultiArrayDimension_"):
    label: str
    size: uint32
    stride: uint32


@final
@dataclass
class MultiArrayLayout(IdlStruct, typename="std_msgs::msg::dds_::MultiArrayLayout_"):
    dim: sequence[MultiArrayDimension]
    data_offset: uint32


@final
@dataclass
class Float64MultiArray(IdlStruct, typename="std_msgs::msg::dds_::Float64MultiArray_"):
    layout: MultiArrayLayout
    data: sequence[float64]


@final
@dataclass
class String(IdlStruct, typename="std_msgs::msg::dds_::String_"):
    data: str


def main():
    domain = int(sys.argv[1])
    names = sys.argv[2].split(",")
    n_command = int(sys.argv[3])
    seconds = float(sys.argv[4])
    cdr = Policy.DataRepresentation(use_cdrv0_representation=True)
    best_effort = Qos(Policy.Reliability.BestEffort, Policy.History.KeepLast(10), cdr)
    reliable = Qos(
        Policy.Reliability.Reliable(duration(milliseconds=100)),
        Policy.History.KeepLast(10),
        cdr,
    )
    dp = DomainParticipant(domain)
    w_js = DataWriter(dp, Topic(dp, "rt/joint_states", JointState), qos=best_effort)
    w_imu = DataWriter(dp, Topic(dp, "rt/imu/data", Imu), qos=best_effort)
    r_cmd = DataReader(
        dp, Topic(dp, "rt/head_velocity_controller/commands", Float64MultiArray), qos=reliable
    )
    r_faults = DataReader(dp, Topic(dp, "rt/gazestab/faults", String), qos=reliable)
    r_diag = DataReader(
        dp, Topic(dp, "rt/gazestab/diagnostics", Float64MultiArray), qos=reliable
    )
    omega_z = 0.123
    k = 0
    commands, bad_commands, faults, diag = 0, 0, [], []
    end = time.time() + seconds
    while time.time() < end:
        now = time.time()
        stamp = Time(sec=int(now), nanosec=int((now % 1.0) * 1e9))
        w_js.write(
            JointState(
                header=Header(stamp=stamp, frame_id=""),
                name=names,
                position=[0.0] * len(names),
                velocity=[0.0] * len(names),
                effort=[],
            )
        )
        w_imu.write(
            Imu(
                header=Header(stamp=stamp, frame_id="imu"),
                orientation=Quaternion(0.0, 0.0, 0.0, 1.0),
                orientation_covariance=[-1.0] + [0.0] * 8,
                # A real gyro is never constant (the node flags a frozen one).
                angular_velocity=Vector3(0.0, 0.0, omega_z + 1e-5 * (k % 7)),
                angular_velocity_covariance=[0.0] * 9,
                linear_acceleration=Vector3(0.0, 0.0, 0.0),
                linear_acceleration_covariance=[-1.0] + [0.0] * 8,
            )
        )
        for m in r_cmd.take(N=100):
            if len(m.data) == n_command and all(math.isfinite(v) for v in m.data):
                commands += 1
            else:
                bad_commands += 1
        faults += [m.data for m in r_faults.take(N=100)]
        diag += [list(m.data) for m in r_diag.take(N=100)]
        k += 1
        time.sleep(0.01)
    print(f"peer: {commands} good commands, {bad_commands} bad, {len(faults)} fault messages")
    print(f"peer: last faults: {faults[-1] if faults else None}")
    ok = True
    if commands < 50 or bad_commands:
        print("peer: too few or malformed commands")
        ok = False
    recent = faults[-20:]
    if not recent or any("encoder_stale" in f or "gyro_stale" in f for f in recent):
        print("peer: the node did not accept our JointState/Imu (stale faults)")
        ok = False
    if not diag or abs(diag[-1][3] - omega_z) > 1e-4:
        print(f"peer: diagnostics do not echo our gyro z = {omega_z}: {diag[-1] if diag else None}")
        ok = False
    print("PEER OK" if ok else "PEER FAILED")
    sys.exit(0 if ok else 1)


if __name__ == "__main__":
    main()
