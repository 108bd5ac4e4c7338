//! The MCAP commands end to end: `gazestab run --mcap` writes a simulated run that the reader
//! and `gazestab replay` read; `gazestab replay` refuses a file that is not MCAP with a clear
//! error and no panic.

use gazestab::ros2::record::{AnyMessage, Recording};
use std::path::PathBuf;
use std::process::Command;

fn tmp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("gazestab-mcap-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

fn gazestab(args: &[&str]) -> (bool, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_gazestab"))
        .args(args)
        .output()
        .unwrap();
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn run_mcap_writes_a_recording_that_replay_reads() {
    let file = tmp("run.mcap");
    let out = tmp("run-out");
    let (ok, stdout, stderr) = gazestab(&[
        "run",
        "--scenario",
        "self-robot",
        "--duration",
        "0.6",
        "--mcap",
        file.to_str().unwrap(),
        "--mcap-image-every",
        "2",
        "--mcap-image-downscale",
        "4",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(ok, "{stdout}\n{stderr}");
    assert!(stdout.contains("one frame in 2, downscaled 4×"), "{stdout}");
    let rec = Recording::open(&file).unwrap();
    let (msgs, skipped) = rec.read_all().unwrap();
    assert!(skipped.is_empty(), "{skipped:?}");
    let count = |topic: &str| msgs.iter().filter(|m| m.topic == topic).count();
    // 0.6 s at 100 Hz; frames at 30 Hz, one in two kept.
    assert_eq!(count("/joint_states"), 60);
    assert_eq!(count("/head_velocity_controller/commands"), 60);
    let images: Vec<_> = msgs
        .iter()
        .filter_map(|m| match &m.message {
            Ok(AnyMessage::Image(i)) => Some(i),
            _ => None,
        })
        .collect();
    assert!((8..=10).contains(&images.len()), "{}", images.len());
    assert!(images
        .iter()
        .all(|i| (i.width, i.height, i.encoding.as_str()) == (160, 120, "mono8")));
    assert_eq!(count("/camera/camera_info"), 1);

    let replay_out = tmp("replay-out");
    let (ok, stdout, stderr) = gazestab(&[
        "replay",
        file.to_str().unwrap(),
        "--out",
        replay_out.to_str().unwrap(),
    ]);
    assert!(ok, "{stdout}\n{stderr}");
    assert!(
        stdout.contains("60 ticks (recorded times) with reafference"),
        "{stdout}"
    );
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(replay_out.join("summary.json")).unwrap())
            .unwrap();
    assert_eq!(summary["ticks"], 60);
    assert_eq!(summary["comparison_with_recorded"]["commands"], 60);
    assert!(summary["frames"].as_u64().unwrap() >= 7, "{summary}");
}

#[test]
fn replay_refuses_a_file_that_is_not_mcap() {
    let file = tmp("notes.mcap");
    std::fs::write(&file, "these are my notes, not a recording\n").unwrap();
    let (ok, _, stderr) = gazestab(&["replay", file.to_str().unwrap()]);
    assert!(!ok);
    assert!(
        stderr.contains("notes.mcap: not an MCAP file") && !stderr.contains("panicked"),
        "{stderr}"
    );
    let (ok, _, stderr) = gazestab(&["replay", tmp("absent.mcap").to_str().unwrap()]);
    assert!(!ok);
    assert!(stderr.contains("absent.mcap"), "{stderr}");
}
