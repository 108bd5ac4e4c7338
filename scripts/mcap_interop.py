"""MCAP interoperability of gazestab with the Python `mcap` and `mcap-ros2-support` packages
(the reference implementations of MCAP and of its ROS 2 profile).

  python mcap_interop.py write PATH
      writes a 2 s recording as rosbag2 would: /joint_states (JointState, 100 Hz), /imu/data
      (Imu, 200 Hz), /camera/image_raw (Image mono8 160x120 of a moving texture, 30 Hz) and
      /temperature (sensor_msgs/msg/Temperature, a type gazestab does not read); the message
      definitions below are typed in here, independently of gazestab's.
  python mcap_interop.py read PATH N_COMMAND
      decodes every message of a gazestab-written MCAP with the ROS 2 decoder (which parses
      gazestab's schemas and CDR), prints the count per topic and checks the values.
  python mcap_interop.py check-replay SUMMARY_JSON
      checks `gazestab replay`'s summary of the recording `write` made.
Exit 0 and "MCAP OK" on success; a reason and exit 1 otherwise.
"""

import json
import math
import sys
from collections import Counter

SEP = "=" * 80
HEADER = f"""{SEP}
MSG: std_msgs/Header
builtin_interfaces/Time stamp
string frame_id
{SEP}
MSG: builtin_interfaces/Time
int32 sec
uint32 nanosec
"""
JOINT_STATE = (
    "std_msgs/Header header\nstring[] name\nfloat64[] position\nfloat64[] velocity\n"
    "float64[] effort\n" + HEADER
)
IMU = (
    "std_msgs/Header header\ngeometry_msgs/Quaternion orientation\n"
    "float64[9] orientation_covariance\ngeometry_msgs/Vector3 angular_velocity\n"
    "float64[9] angular_velocity_covariance\ngeometry_msgs/Vector3 linear_acceleration\n"
    "float64[9] linear_acceleration_covariance\n"
    + HEADER
    + f"{SEP}\nMSG: geometry_msgs/Quaternion\nfloat64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n"
    + f"{SEP}\nMSG: geometry_msgs/Vector3\nfloat64 x\nfloat64 y\nfloat64 z\n"
)
IMAGE = (
    "std_msgs/Header header\nuint32 height\nuint32 width\nstring encoding\n"
    "uint8 is_bigendian\nuint32 step\nuint8[] data\n" + HEADER
)
TEMPERATURE = "std_msgs/Header header\nfloat64 temperature\nfloat64 variance\n" + HEADER

T0 = 1_750_000_000  # s since the epoch


def stamp(t):
    ns = int(round((T0 + t) * 1e9))
    return {"sec": ns // 1_000_000_000, "nanosec": ns % 1_000_000_000}, ns


def texture(w, h, shift):
    out = bytearray(w * h)
    for y in range(h):
        for x in range(w):
            u = x - shift
            s = math.sin(0.31 * u) * math.cos(0.23 * y) + 0.5 * math.sin(0.11 * u + 0.17 * y)
            out[y * w + x] = max(0, min(255, int(128 + 80 * s)))
    return bytes(out)


def write(path, names):
    from mcap_ros2.writer import Writer

    names = names.split(",")
    with open(path, "wb") as f:
        w = Writer(f)
        js = w.register_msgdef("sensor_msgs/msg/JointState", JOINT_STATE)
        imu = w.register_msgdef("sensor_msgs/msg/Imu", IMU)
        img = w.register_msgdef("sensor_msgs/msg/Image", IMAGE)
        temp = w.register_msgdef("sensor_msgs/msg/Temperature", TEMPERATURE)
        events = []
        for k in range(400):  # IMU at 200 Hz
            t = k / 200.0
            events.append((t, "imu"))
        for k in range(200):  # joint states at 100 Hz
            events.append((k / 100.0 + 0.001, "js"))
        for k in range(60):  # images at 30 Hz
            events.append((k / 30.0 + 0.002, "img"))
        for k in range(4):
            events.append((k * 0.5, "temp"))
        events.sort()
        for t, kind in events:
            st, ns = stamp(t)
            yaw = 0.3 * math.sin(2 * math.pi * 0.5 * t)
            if kind == "js":
                q = [0.0] * len(names)
                qd = [0.0] * len(names)
                if "Hip_Yaw" in names:
                    i = names.index("Hip_Yaw")
                    q[i] = yaw
                    qd[i] = 0.3 * math.pi * math.cos(math.pi * t)
                msg = {"header": {"stamp": st, "frame_id": ""}, "name": names,
                       "position": q, "velocity": qd, "effort": []}
                w.write_message("/joint_states", js, msg, log_time=ns + 300_000, publish_time=ns)
            elif kind == "imu":
                wz = 0.3 * math.pi * math.cos(math.pi * t) + 0.01 * math.sin(37 * t)
                msg = {"header": {"stamp": st, "frame_id": "imu"},
                       "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0},
                       "orientation_covariance": [-1.0] + [0.0] * 8,
                       "angular_velocity": {"x": 0.001 * math.sin(11 * t), "y": 0.0, "z": wz},
                       "angular_velocity_covariance": [0.0] * 9,
                       "linear_acceleration": {"x": 0.0, "y": 0.0, "z": 9.81},
                       "linear_acceleration_covariance": [0.0] * 9}
                w.write_message("/imu/data", imu, msg, log_time=ns + 200_000, publish_time=ns)
            elif kind == "img":
                width, height = 160, 120
                msg = {"header": {"stamp": st, "frame_id": "camera"}, "height": height,
                       "width": width, "encoding": "mono8", "is_bigendian": 0, "step": width,
                       "data": texture(width, height, 40.0 * math.sin(0.7 * t))}
                w.write_message("/camera/image_raw", img, msg, log_time=ns + 500_000,
                                publish_time=ns)
            else:
                msg = {"header": {"stamp": st, "frame_id": ""}, "temperature": 21.5,
                       "variance": 0.0}
                w.write_message("/temperature", temp, msg, log_time=ns, publish_time=ns)
        w.finish()
    print("MCAP OK: wrote", path)


def fail(why):
    print("MCAP FAIL:", why)
    sys.exit(1)


def read(path, n_command):
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    counts = Counter()
    schemas = {}
    checks = Counter()
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for schema, channel, message, m in reader.iter_decoded_messages():
            counts[channel.topic] += 1
            schemas[channel.topic] = schema.name
            if channel.message_encoding != "cdr" or schema.encoding != "ros2msg":
                fail(f"{channel.topic}: encodings {channel.message_encoding}/{schema.encoding}")
            if schema.name == "sensor_msgs/msg/JointState":
                if not m.name or len(m.name) != len(m.position):
                    fail(f"{channel.topic}: joint state names/positions {m.name} {m.position}")
                checks["joint_state"] += 1
            elif schema.name == "sensor_msgs/msg/Imu":
                if not all(math.isfinite(v) for v in (m.angular_velocity.x,
                                                      m.angular_velocity.y,
                                                      m.angular_velocity.z)):
                    fail(f"{channel.topic}: angular velocity {m.angular_velocity}")
                checks["imu"] += 1
            elif channel.topic == "/head_velocity_controller/commands":
                if len(m.data) != n_command or m.layout.dim[0].size != n_command:
                    fail(f"command: {len(m.data)} values, {m.layout.dim} (want {n_command})")
                checks["command"] += 1
            elif channel.topic == "/gazestab/diagnostics":
                labels = m.layout.dim[0].label.split(",")
                if len(m.data) != 18 or labels[0] != "t_s" or len(labels) != 18:
                    fail(f"diagnostics: {len(m.data)} values, labels {labels[:3]}")
                checks["diagnostics"] += 1
            elif schema.name == "diagnostic_msgs/msg/DiagnosticArray":
                if not m.status or not all(s.name.startswith("gazestab") for s in m.status):
                    fail(f"/diagnostics: {m.status}")
                checks["ros_diagnostics"] += 1
            elif schema.name == "sensor_msgs/msg/Image":
                if len(m.data) != m.step * m.height or m.encoding != "mono8":
                    fail(f"image: {len(m.data)} bytes for {m.step}x{m.height} {m.encoding}")
                checks["image"] += 1
    for topic in sorted(counts):
        print(f"  {topic} [{schemas[topic]}]: {counts[topic]}")
    for need in ("joint_state", "imu", "command", "diagnostics"):
        if checks[need] == 0:
            fail(f"no {need} message decoded")
    print("MCAP OK: decoded", sum(counts.values()), "messages of", path, dict(checks))


def check_replay(summary_path):
    s = json.load(open(summary_path))
    c = s["counters"]
    print("  replay counters:", c, "skipped:", [k["topic"] for k in s["skipped_topics"]],
          "stabilization index:", s["stabilization_index_deg_s"])
    if c["joint_states"] < 150 or c["imu"] < 300 or c["images"] < 50 or c["slips"] < 40:
        fail(f"replay read too little: {c}")
    if [k["topic"] for k in s["skipped_topics"]] != ["/temperature"]:
        fail(f"skipped topics {s['skipped_topics']}")
    if s["ticks"] < 190 or s["tick_times"] != "uniform":
        fail(f"ticks {s['ticks']} ({s['tick_times']})")
    if not (s["stabilization_index_deg_s"] or 0) > 0:
        fail("no eq. 9 on the recorded images")
    print("MCAP OK: gazestab replay read the Python-written recording")


if __name__ == "__main__":
    if len(sys.argv) == 4 and sys.argv[1] == "write":
        write(sys.argv[2], sys.argv[3])
    elif len(sys.argv) == 4 and sys.argv[1] == "read":
        read(sys.argv[2], int(sys.argv[3]))
    elif len(sys.argv) == 3 and sys.argv[1] == "check-replay":
        check_replay(sys.argv[2])
    else:
        print(__doc__)
        sys.exit(2)
