//! MCAP record and replay: every message type survives the CDR + MCAP round trip; the reader
//! rejects what is not a usable recording with a clear error and skips unknown types; a
//! recording made the way the node makes it (its handlers, its recorder) replays to the same
//! commands, diagnostics and `/diagnostics`.

use gazestab::robot::Robot;
use gazestab::ros2::msg::{
    CameraInfo, DiagnosticArray, DiagnosticStatus, Float64MultiArray, Header, Image, Imu,
    JointState, KeyValue, Point, Quaternion, RegionOfInterest, StringMsg, Time, Vector3,
};
use gazestab::ros2::record::mcap;
use gazestab::ros2::record::{
    self, replay, AnyMessage, McapFile, RecordOptions, Recording, ReplayOptions, SlipEvent,
    MESSAGE_TYPES,
};
use gazestab::ros2::{NodeConfig, NodeCore, SlipTracker, DIAGNOSTICS_LAYOUT};
use std::path::PathBuf;

fn tmp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("gazestab-mcap-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

fn header(sec: i32, nanosec: u32, frame: &str) -> Header {
    Header {
        stamp: Time { sec, nanosec },
        frame_id: frame.into(),
    }
}

/// One message of each type, every field set to something unlike its default.
fn one_of_each() -> Vec<(&'static str, AnyMessage)> {
    vec![
        (
            "/joint_states",
            AnyMessage::JointState(JointState {
                header: header(1_700_000_000, 1, "base"),
                name: vec!["a".into(), "bé".into()],
                position: vec![0.5, -1.25],
                velocity: vec![f64::MIN_POSITIVE, 3.0],
                effort: vec![],
            }),
        ),
        (
            "/imu/data",
            AnyMessage::Imu(Imu {
                header: header(2, 999_999_999, "imu"),
                orientation: Quaternion {
                    x: 0.1,
                    y: 0.2,
                    z: 0.3,
                    w: 0.9,
                },
                orientation_covariance: [-1.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0],
                angular_velocity: Vector3 {
                    x: 1e-9,
                    y: -2.5,
                    z: 7.0,
                },
                angular_velocity_covariance: [9.0; 9],
                linear_acceleration: Vector3 {
                    x: 0.0,
                    y: 9.81,
                    z: -1.0,
                },
                linear_acceleration_covariance: [0.5; 9],
            }),
        ),
        (
            "/camera/image_raw",
            AnyMessage::Image(Image {
                header: header(3, 5, "camera"),
                height: 2,
                width: 3,
                encoding: "rgb8".into(),
                is_bigendian: 0,
                step: 9,
                data: (0..18).collect(),
            }),
        ),
        (
            "/camera/camera_info",
            AnyMessage::CameraInfo(CameraInfo {
                header: header(3, 5, "camera"),
                height: 480,
                width: 640,
                distortion_model: "plumb_bob".into(),
                d: vec![0.1, -0.2, 0.0, 0.0, 0.01],
                k: [500.0, 0.0, 319.5, 0.0, 501.0, 239.5, 0.0, 0.0, 1.0],
                r: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
                p: [
                    500.0, 0.0, 319.5, 0.0, 0.0, 501.0, 239.5, 0.0, 0.0, 0.0, 1.0, 0.0,
                ],
                binning_x: 1,
                binning_y: 2,
                roi: RegionOfInterest {
                    x_offset: 1,
                    y_offset: 2,
                    height: 3,
                    width: 4,
                    do_rectify: true,
                },
            }),
        ),
        (
            "/head_velocity_controller/commands",
            AnyMessage::Float64MultiArray(Float64MultiArray::vector(
                "Neck_1_Pitch,Eye_Left",
                vec![0.25, -0.125],
            )),
        ),
        (
            "/gazestab/method",
            AnyMessage::String(StringMsg {
                data: "reafference-full".into(),
            }),
        ),
        (
            "/gazestab/target",
            AnyMessage::Point(Point {
                x: 2.0,
                y: -0.5,
                z: 1.5,
            }),
        ),
        (
            "/diagnostics",
            AnyMessage::DiagnosticArray(DiagnosticArray {
                header: header(4, 0, ""),
                status: vec![DiagnosticStatus {
                    level: DiagnosticStatus::WARN,
                    name: "gazestab: gyro / VOR".into(),
                    message: "stale".into(),
                    hardware_id: "armar3".into(),
                    values: vec![KeyValue {
                        key: "rate_hz".into(),
                        value: "99.5".into(),
                    }],
                }],
            }),
        ),
    ]
}

fn write_any(f: &mut McapFile, topic: &str, m: &AnyMessage, log_ns: u64) {
    match m {
        AnyMessage::JointState(m) => f.write(topic, m, log_ns),
        AnyMessage::Imu(m) => f.write(topic, m, log_ns),
        AnyMessage::Image(m) => f.write(topic, m, log_ns),
        AnyMessage::CameraInfo(m) => f.write(topic, m, log_ns),
        AnyMessage::Float64MultiArray(m) => f.write(topic, m, log_ns),
        AnyMessage::String(m) => f.write(topic, m, log_ns),
        AnyMessage::Point(m) => f.write(topic, m, log_ns),
        AnyMessage::DiagnosticArray(m) => f.write(topic, m, log_ns),
    }
    .unwrap();
}

#[test]
fn every_message_type_round_trips_through_cdr_and_mcap() {
    let msgs = one_of_each();
    let covered: Vec<_> = msgs.iter().map(|(_, m)| m.type_name()).collect();
    for t in MESSAGE_TYPES {
        assert!(covered.contains(&t), "{t:?} not covered");
    }
    let path = tmp("round_trip.mcap");
    let mut f = McapFile::create(&path).unwrap();
    for (i, (topic, m)) in msgs.iter().enumerate() {
        write_any(&mut f, topic, m, 1_000 + i as u64);
    }
    assert_eq!(f.finish().unwrap(), msgs.len() as u64);
    let rec = Recording::open(&path).unwrap();
    let (back, skipped) = rec.read_all().unwrap();
    assert!(skipped.is_empty(), "{skipped:?}");
    assert_eq!(back.len(), msgs.len());
    for ((topic, m), r) in msgs.iter().zip(&back) {
        assert_eq!(&r.topic, topic);
        assert_eq!(r.message.as_ref().unwrap(), m, "{topic}");
        // The publish time is the header stamp where there is one, else the log time.
        let want = m.stamp().map_or(r.log_time_ns, record::time_ns);
        assert_eq!(r.publish_time_ns, want, "{topic}");
    }
    // The schemas are the ros2msg definitions, the messages cdr.
    let data = std::fs::read(&path).unwrap();
    let summary = mcap::Summary::read(&data).unwrap().unwrap();
    for ch in summary.channels.values() {
        assert_eq!(ch.message_encoding, "cdr");
        let s = ch.schema.as_ref().unwrap();
        assert_eq!(s.encoding, "ros2msg");
        assert!(s.name.contains("/msg/"), "{}", s.name);
    }
    let imu = summary
        .channels
        .values()
        .find(|c| c.topic == "/imu/data")
        .unwrap();
    let text = String::from_utf8(imu.schema.as_ref().unwrap().data.to_vec()).unwrap();
    assert!(
        text.contains("\nMSG: geometry_msgs/Vector3\nfloat64 x\n"),
        "{text}"
    );
}

#[test]
fn the_reader_rejects_what_is_not_a_recording_and_skips_unknown_types() {
    let garbage = tmp("garbage.mcap");
    std::fs::write(&garbage, b"%PDF-1.7 definitely not mcap").unwrap();
    let e = Recording::open(&garbage).unwrap_err().to_string();
    assert!(
        e.contains("garbage.mcap") && e.contains("not an MCAP file"),
        "{e}"
    );
    let empty = tmp("empty.mcap");
    std::fs::write(&empty, b"").unwrap();
    let e = Recording::open(&empty).unwrap_err().to_string();
    assert!(e.contains("empty"), "{e}");
    let e = Recording::open(&tmp("missing.mcap"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("missing.mcap"), "{e}");

    // A good file with one topic of a type the node does not read.
    let path = tmp("unknown.mcap");
    {
        let data = std::fs::File::create(&path).unwrap();
        let mut w = mcap::Writer::new(std::io::BufWriter::new(data)).unwrap();
        let s = w
            .add_schema("sensor_msgs/msg/PointCloud2", "ros2msg", b"uint32 height\n")
            .unwrap();
        let c = w
            .add_channel(s, "/points", "cdr", &Default::default())
            .unwrap();
        let j = w
            .add_channel(0, "/json", "json", &Default::default())
            .unwrap();
        for (ch, data) in [(c, &[0u8, 1, 0, 0, 7, 0, 0, 0][..]), (j, b"{}")] {
            w.write_to_known_channel(
                &mcap::records::MessageHeader {
                    channel_id: ch,
                    sequence: 1,
                    log_time: 5,
                    publish_time: 5,
                },
                data,
            )
            .unwrap();
        }
        let s = w
            .add_schema("std_msgs/msg/String", "ros2msg", b"string data\n")
            .unwrap();
        let c = w
            .add_channel(s, "/gazestab/method", "cdr", &Default::default())
            .unwrap();
        let mut m = record::cdr::encode(&StringMsg { data: "vor".into() }).unwrap();
        w.write_to_known_channel(
            &mcap::records::MessageHeader {
                channel_id: c,
                sequence: 2,
                log_time: 6,
                publish_time: 6,
            },
            &m,
        )
        .unwrap();
        // A String whose length runs past its data: undecodable, not a crash.
        m.truncate(6);
        w.write_to_known_channel(
            &mcap::records::MessageHeader {
                channel_id: c,
                sequence: 3,
                log_time: 7,
                publish_time: 7,
            },
            &m,
        )
        .unwrap();
        w.finish().unwrap();
    }
    let rec = Recording::open(&path).unwrap();
    let (msgs, skipped) = rec.read_all().unwrap();
    assert_eq!(msgs.len(), 2);
    assert_eq!(
        msgs[0].message.as_ref().unwrap(),
        &AnyMessage::String(StringMsg { data: "vor".into() })
    );
    assert!(msgs[1].message.is_err());
    let topics: Vec<(&str, &str)> = skipped
        .iter()
        .map(|s| (s.topic.as_str(), s.schema.as_str()))
        .collect();
    assert_eq!(
        topics,
        [("/json", ""), ("/points", "sensor_msgs/msg/PointCloud2")]
    );
    assert!(skipped[0].reason.contains("json"), "{:?}", skipped[0]);

    // The same file cut short: a clear error, or its beginning with --allow-truncated.
    let data = std::fs::read(&path).unwrap();
    let cut = tmp("cut.mcap");
    std::fs::write(&cut, &data[..data.len() / 2]).unwrap();
    let rec = Recording::open(&cut).unwrap();
    let e = rec.read_all().unwrap_err().to_string();
    assert!(e.contains("cut.mcap") && e.contains("truncated"), "{e}");
    let robot = Robot::load("armar3").unwrap();
    let e = replay(&rec, &robot, &ReplayOptions::default()).unwrap_err();
    assert!(e.contains("--allow-truncated"), "{e}");
    let log = replay(
        &rec,
        &robot,
        &ReplayOptions {
            allow_truncated: true,
            ..ReplayOptions::default()
        },
    )
    .unwrap();
    assert!(log.damage.is_some());
}

/// A textured frame shifted by `shift` pixels to the right (mono8).
fn frame(w: usize, h: usize, shift: f64) -> Vec<u8> {
    let mut px = Vec::with_capacity(w * h);
    for y in 0..h {
        for x in 0..w {
            let u = x as f64 - shift;
            let v = y as f64;
            let s = (0.31 * u).sin() * (0.23 * v).cos() + 0.5 * (0.11 * u + 0.17 * v).sin();
            px.push((128.0 + 80.0 * s).clamp(0.0, 255.0) as u8);
        }
    }
    px
}

#[test]
fn a_recording_made_as_the_node_records_replays_to_the_same_commands_and_diagnostics() {
    // The node's loop without DDS: its handlers fed and its recorder tapped as node.rs does,
    // the slip stored after the image with a recorded slip event (as the node's slip thread
    // does), ticks at 100 Hz.
    let robot = Robot::load("armar3").unwrap();
    let config = NodeConfig::default();
    let method = "reafference-full".parse().unwrap();
    let origin: i64 = 1_800_000_000;
    let mut core = NodeCore::new(&robot, method, &config, origin).unwrap();
    let mut tracker = SlipTracker::new(&robot, config.slip.downscale).unwrap();
    let path = tmp("node.mcap");
    let recorder = RecordOptions {
        path: path.clone(),
        config_toml: String::new(),
    }
    .start(
        &robot.name,
        method,
        origin,
        &core.command_joint_names(),
        false,
    )
    .unwrap();
    let rec = recorder.handle();
    let ns = |t: f64| record::replay::node_time_ns(origin, t);
    let stamp = |t: f64| record::ns_time(ns(t));
    let topics = &config.topics;
    let names: Vec<String> = (0..robot.nq())
        .map(|i| robot.joint_name(i).to_string())
        .collect();
    let (w, h) = (160, 120);
    let mut recorded_ros = Vec::new();
    let ticks = 150;
    for k in 0..ticks {
        let t = 0.5 + k as f64 * 0.01;
        // A head yawing to and fro, the gyro seeing it plus a platform sway.
        let phase = 2.0 * std::f64::consts::PI * 0.8 * t;
        let mut q = vec![0.0; robot.nq()];
        let mut qd = vec![0.0; robot.nq()];
        q[4] = 0.1 * phase.sin();
        qd[4] = 0.1 * 2.0 * std::f64::consts::PI * 0.8 * phase.cos();
        let js = JointState {
            header: Header {
                stamp: stamp(t - 0.003),
                frame_id: String::new(),
            },
            name: names.clone(),
            position: q,
            velocity: qd,
            effort: vec![],
        };
        assert!(rec.record(&topics.joint_states, &js, ns(t - 0.002)));
        core.on_joint_state(&js);
        let imu = Imu {
            header: Header {
                stamp: stamp(t - 0.004),
                frame_id: "imu".into(),
            },
            angular_velocity: Vector3 {
                x: 0.01 * (3.0 * t).sin(),
                y: 0.02 * (5.0 * t).cos(),
                z: 0.3 * phase.cos() + 0.05 * (7.0 * t).sin(),
            },
            ..Imu::default()
        };
        assert!(rec.record(&topics.imu, &imu, ns(t - 0.0015)));
        core.on_imu(&imu);
        if k % 3 == 0 {
            let img = Image {
                header: Header {
                    stamp: stamp(t - 0.005),
                    frame_id: "camera".into(),
                },
                height: h as u32,
                width: w as u32,
                encoding: "mono8".into(),
                is_bigendian: 0,
                step: w as u32,
                data: frame(w, h, 4.0 * (0.7 * t).sin() * 10.0),
            };
            let frame = core.on_image(&img);
            // As the node does: the image moved to the writer thread after its handler.
            assert!(rec.record_owned(&topics.image, img, ns(t - 0.001)));
            // The slip thread, busy, skips one frame in four; it stores the others' slips
            // some time later, at a slip event.
            if let Some(f) = frame.filter(|_| k % 12 != 9) {
                let t_frame = f.t;
                let r = tracker.process(f);
                SlipEvent::of(t_frame, &r).record(&Some(rec.clone()), ns(t - 0.0007));
                match r {
                    Ok(Some(s)) => core.push_slip(s),
                    Ok(None) => {}
                    Err(_) => core.on_flow_failed(),
                }
            }
        }
        if k == 70 {
            let m = StringMsg { data: "vor".into() };
            assert!(rec.record(&topics.method, &m, ns(t - 0.0005)));
            core.on_method(&m.data).unwrap();
        }
        let out = core.tick(t);
        let ros = core.ros_diagnostics(t);
        let cmd = Float64MultiArray::vector("joints", out.command.clone());
        assert!(rec.record(&topics.command, &cmd, ns(t + 0.0002)));
        let diag = Float64MultiArray::vector("d", out.diagnostics.clone());
        assert!(rec.record(&topics.diagnostics, &diag, ns(t + 0.0003)));
        let faults = StringMsg { data: out.faults };
        assert!(rec.record(&topics.faults, &faults, ns(t + 0.0003)));
        if let Some(a) = ros {
            assert!(rec.record(&topics.ros_diagnostics, &a, ns(t + 0.0004)));
            recorded_ros.push(a);
        }
    }
    let summary = recorder.finish().unwrap();
    assert_eq!(summary.dropped, 0);
    assert!(summary.written > 4 * ticks as u64);
    assert!(!recorded_ros.is_empty(), "1 Hz /diagnostics over 1.5 s");

    let recording = Recording::open(&path).unwrap();
    let log = replay(&recording, &robot, &ReplayOptions::default()).unwrap();
    assert_eq!(log.tick_times, "recorded");
    assert!(log.slip_at_events);
    assert_eq!((log.slip_events_unmatched, log.slip_results_differ), (0, 0));
    assert!(log.unused.is_empty(), "{:?}", log.unused);
    assert_eq!(log.method, method);
    assert_eq!(log.ticks.len(), ticks);
    assert!(log.counters.slips > 30, "{:?}", log.counters);
    let c = log.comparison();
    // Same handlers, same inputs bit for bit (CDR keeps every f64), same order, same tick
    // times: the same numbers exactly. A tolerance of 1e-12 only allows for nothing.
    assert_eq!((c.commands, c.diagnostics), (ticks, ticks), "{c:?}");
    assert!(c.max_command_diff <= 1e-12, "{c:?}");
    assert!(c.max_diagnostics_diff <= 1e-12, "{c:?}");
    assert_eq!((c.mismatched, c.fault_bits_differ), (0, 0), "{c:?}");
    assert_eq!(log.ros_diagnostics, recorded_ros);
    // The commands are not trivially zero, and the method change was replayed: VOR after.
    let moving = log
        .ticks
        .iter()
        .filter(|t| t.command.iter().any(|v| v.abs() > 1e-4))
        .count();
    assert!(moving > ticks / 2, "{moving}");
    // Eq. 9 of the recorded frames: one value per frame pair, positive (the frames move).
    assert_eq!(log.frames.len(), ticks / 3 - 1);
    assert!(log.stabilization_index_deg_s() > 0.0);

    // Another method: other commands, the recorded method change ignored.
    let other = replay(
        &recording,
        &robot,
        &ReplayOptions {
            method: Some("none".parse().unwrap()),
            ..ReplayOptions::default()
        },
    )
    .unwrap();
    assert!(other.comparison().max_command_diff > 1e-3);
    assert!(other
        .ticks
        .iter()
        .all(|t| t.command.iter().all(|v| *v == 0.0)));

    // The output files have run's columns and the diagnostics layout.
    let out = tmp("replay-out");
    let files = log.write(&out).unwrap();
    assert_eq!(files.len(), 4);
    let csv = std::fs::read_to_string(out.join("timeseries.csv")).unwrap();
    let head = csv.lines().next().unwrap();
    for col in [
        "t_s",
        "q_Neck_3_Yaw",
        "cmd_Eye_Left",
        "gyro_exafference_z",
        "slip_reafference_u",
        "phi_rmse_deg_s",
        "faults",
    ] {
        assert!(head.split(',').any(|c| c == col), "{col} in {head}");
    }
    assert_eq!(csv.lines().count(), ticks + 1);
    let diag = std::fs::read_to_string(out.join("diagnostics.csv")).unwrap();
    assert!(diag.starts_with(&DIAGNOSTICS_LAYOUT.join(",")));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["comparison_with_recorded"]["commands"], ticks);
    assert_eq!(summary["recorder"]["dropped"], "0");
}

#[test]
fn a_full_queue_drops_and_counts_instead_of_blocking() {
    // A queue of two messages, handed 20 000 as fast as a loop can: the writer thread cannot
    // keep up, the handle never waits, and written + dropped accounts for every message.
    let path = tmp("flood.mcap");
    let recorder = gazestab::ros2::record::Recorder::with_queue(&path, vec![], 2, 1 << 20).unwrap();
    let rec = recorder.handle();
    let n = 20_000u64;
    let m = Float64MultiArray::vector("joints", vec![0.5; 6]);
    let start = std::time::Instant::now();
    let mut accepted = 0;
    for i in 0..n {
        if rec.record("/head_velocity_controller/commands", &m, i) {
            accepted += 1;
        }
    }
    let handed = start.elapsed();
    let s = recorder.finish().unwrap();
    assert_eq!(s.written, accepted);
    assert_eq!(s.written + s.dropped, n);
    assert!(s.dropped > 0, "{s:?}");
    assert!(handed.as_secs_f64() < 5.0, "{handed:?}");
    let rec = Recording::open(&path).unwrap();
    let meta = rec.metadata_named("gazestab.record").unwrap();
    assert_eq!(meta["dropped"], s.dropped.to_string());
    assert_eq!(meta["written"], s.written.to_string());
    let (msgs, _) = rec.read_all().unwrap();
    assert_eq!(msgs.len() as u64, s.written);
}
