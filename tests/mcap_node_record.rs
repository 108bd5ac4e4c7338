//! `gazestab ros2 --record`: the node itself records (its set-up, every tick's command,
//! diagnostics and faults, the zero commands at the stop), says how many messages it wrote and
//! dropped, and `gazestab replay` of the file gives back every recorded tick.

mod ros2_util;

use gazestab::ros2::record::{replay, AnyMessage, Recording, ReplayOptions, NODE_METADATA};
use gazestab::ros2::NodeConfig;
use ros2_util::private_domain;
use std::process::Command;

#[test]
fn the_node_records_its_session_and_replay_gives_back_its_ticks() {
    let dir = std::env::temp_dir().join(format!("gazestab-mcap-node-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("node.mcap");
    let out = Command::new(env!("CARGO_BIN_EXE_gazestab"))
        .args(["ros2", "--domain-id", &private_domain().to_string()])
        .args(["--duration", "1.5", "--record", file.to_str().unwrap()])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(
        err.contains("recorded ") && err.contains(", 0 dropped"),
        "{err}"
    );

    let rec = Recording::open(&file).unwrap();
    let meta = rec.metadata_named(NODE_METADATA).unwrap();
    assert_eq!(meta["robot"], "armar3");
    assert_eq!(meta["method"], "reafference-full");
    assert!(meta["origin_sec"].parse::<i64>().unwrap() > 1_600_000_000);
    assert_eq!(
        rec.metadata_named("gazestab.record").unwrap()["dropped"],
        "0"
    );
    let (msgs, skipped) = rec.read_all().unwrap();
    assert!(skipped.is_empty());
    let topics = NodeConfig::default().topics;
    let on = |t: &str| msgs.iter().filter(|m| m.topic == t).count();
    let ticks = on(&topics.diagnostics);
    // 1.5 s at 100 Hz, give or take a loaded machine's missed ticks.
    assert!((100..=151).contains(&ticks), "{ticks}");
    assert_eq!(on(&topics.faults), ticks);
    // One command per tick, then the 10 zero commands of the stop.
    assert_eq!(on(&topics.command), ticks + 10);
    assert!(on(&topics.ros_diagnostics) >= 1);
    let last = msgs
        .iter()
        .rev()
        .find(|m| m.topic == topics.command)
        .unwrap();
    match &last.message {
        Ok(AnyMessage::Float64MultiArray(a)) => assert!(a.data.iter().all(|v| *v == 0.0)),
        m => panic!("{m:?}"),
    }
    // Without sensors the node's ticks are all faults; the replay gives back each of them.
    let robot = gazestab::robot::Robot::load("armar3").unwrap();
    let log = replay(&rec, &robot, &ReplayOptions::default()).unwrap();
    assert_eq!(log.tick_times, "recorded");
    assert_eq!(log.ticks.len(), ticks);
    let c = log.comparison();
    assert_eq!((c.commands, c.diagnostics), (ticks, ticks), "{c:?}");
    assert_eq!(c.max_command_diff, 0.0, "{c:?}");
    assert_eq!((c.mismatched, c.fault_bits_differ), (0, 0), "{c:?}");
    assert!(log.ticks.iter().all(|t| t.faults.contains("encoder_stale")));
}
