//! The simulator and the controller as two ROS 2 processes (`gazestab sim --ros2` and
//! `gazestab ros2`), both in real time over loopback DDS, give the stabilization index of
//! the in-process run of the same scenario and method within 10 %; the controller's
//! end-to-end latency is printed.
//!
//! Runs inside a fresh network namespace when permitted (else on plain loopback with a
//! private DDS domain), both processes under real-time scheduling when permitted (else
//! normal), with a hard timeout that kills both. A real-time run on a loaded machine can
//! miss deadlines; the pair is run at most twice and the first run within tolerance passes
//! (every run is printed). Without a network namespace and without DDS discovery on plain
//! loopback the check cannot be made, and the test fails saying so.

mod ros2_util;

use gazestab::control::Method;
use gazestab::experiment::{self, GeometricCamera};
use gazestab::robot::Robot;
use gazestab::sim::Scenario;
use ros2_util::*;
use std::process::Command;
use std::time::Duration;

const SCENARIO: &str = "self-robot";
const METHOD: &str = "reafference";
const DURATION_S: f64 = 6.0;

#[test]
fn two_processes_match_the_in_process_run() {
    let robot = Robot::load("armar3").unwrap();
    let mut scenario = Scenario::load(SCENARIO).unwrap();
    scenario.duration_s = DURATION_S;
    let method: Method = METHOD.parse().unwrap();
    let reference = experiment::run(
        &robot,
        &scenario,
        method,
        scenario.controller,
        GeometricCamera::new(robot.intrinsics),
        |_, _| {},
    )
    .unwrap()
    .summary
    .stabilization_index_deg_s;

    let bin = env!("CARGO_BIN_EXE_gazestab");
    let dir = std::env::temp_dir().join(format!("gazestab-ros2-two-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let d = dir.display();
    let netns = netns_available();
    let rt = if chrt_available() { "chrt -f 20 " } else { "" };
    let domain = private_domain();
    println!(
        "two-process test: {} , {}",
        if netns {
            "fresh network namespace"
        } else {
            "plain loopback (unshare not permitted)"
        },
        if rt.is_empty() {
            "normal scheduling (chrt not permitted)"
        } else {
            "SCHED_FIFO"
        }
    );
    // The node stops by itself after 25 s at the latest; it is killed when the sim is done.
    let script = format!(
        "RAYON_NUM_THREADS=1 {rt}{bin} ros2 --method {METHOD} --domain-id {domain} --duration 25 \
           --stats --stats-json {d}/node.json > {d}/node.log 2>&1 &\n\
         NODE=$!\n\
         {rt}{bin} sim --ros2 --scenario {SCENARIO} --duration {DURATION_S} --domain-id {domain} \
           --wait 10 --json {d}/sim.json > {d}/sim.log 2>&1\n\
         RC=$?\n\
         kill -INT $NODE 2>/dev/null; sleep 0.3; kill -KILL $NODE 2>/dev/null; wait $NODE 2>/dev/null\n\
         exit $RC"
    );
    let mut results = Vec::new();
    for attempt in 1..=2 {
        let _ = std::fs::remove_file(dir.join("sim.json"));
        let mut cmd;
        if netns {
            cmd = Command::new("unshare");
            cmd.args(["-n", "bash", "-c"])
                .arg(format!("{LO_SETUP} && {{\n{script}\n}}"));
        } else {
            cmd = Command::new("bash");
            cmd.args(["-c", &script]);
        }
        let f = run_bounded(cmd, Duration::from_secs(30));
        let sim_log = std::fs::read_to_string(dir.join("sim.log")).unwrap_or_default();
        let node_log = std::fs::read_to_string(dir.join("node.log")).unwrap_or_default();
        if !f.success {
            // Not a skip: a test that cannot make its check fails, and says what was missing.
            if !netns && sim_log.contains("no command from the controller") {
                panic!(
                    "attempt {attempt}: cannot run the two-process check here: no network \
                     namespace (`unshare -n` not permitted) and no DDS discovery between the \
                     two processes on plain loopback (the simulator got no command from the \
                     controller). Run where `unshare -n` is permitted, or where multicast \
                     discovery works on loopback.\nsim:\n{sim_log}\nnode:\n{node_log}"
                );
            }
            panic!(
                "attempt {attempt}: the pair failed (timed out: {}):\nsim:\n{sim_log}\nnode:\n{node_log}\n{}",
                f.timed_out, f.stderr
            );
        }
        let sim: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("sim.json")).unwrap()).unwrap();
        let index = sim["stabilization_index_deg_s"].as_f64().unwrap();
        let rel = (index - reference) / reference;
        println!(
            "attempt {attempt}: {SCENARIO} / {METHOD}, {DURATION_S} s: in-process {reference:.4} deg/s, \
             two processes {index:.4} deg/s ({:+.1} %); sim: {} ticks, {} reused-command ticks, \
             {} late ticks",
            100.0 * rel,
            sim["ticks"],
            sim["reused_command_ticks"],
            sim["late_ticks"]
        );
        if let Some(stats) = node_log.rfind("latency to the command") {
            println!("{}", &node_log[stats..]);
        }
        results.push(rel);
        if rel.abs() <= 0.10 {
            break;
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
    assert!(
        results.iter().any(|r| r.abs() <= 0.10),
        "two-process index off the in-process one by {results:?} (relative) in every attempt"
    );
}
