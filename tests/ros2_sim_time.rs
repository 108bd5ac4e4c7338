//! Simulated time (`use_sim_time`, `/clock`).
//!
//! * Without DDS: the node core driven by the simulated-time timer ([`SimTimer`]) — ticks on
//!   the simulated grid, sensor timeouts on simulated time (a jump of the clock makes a
//!   sample stale however little wall time passed), a backwards jump restarting the
//!   controller.
//! * End to end: `gazestab sim --ros2 --publish-clock --rate-factor 3` and
//!   `gazestab ros2 --use-sim-time` over loopback DDS (in a fresh network namespace when
//!   permitted): the sim runs three times faster than real time, the node ticks once per
//!   10 ms of simulated time (its tick count against the simulated seconds it saw × 100 Hz),
//!   its joint-state ages are simulated milliseconds, and the VOR still compensates (the
//!   stabilization index near the in-process run's and far below no stabilization).
//! * Over DDS with the node in a thread: no `/clock`, no tick, and `clock_missing` on the
//!   faults topic with an ERROR `gazestab: clock` on `/diagnostics`; ticks once a clock is
//!   published; a backwards jump reported as `clock_reset`.

mod ros2_util;

use gazestab::control::Method;
use gazestab::experiment::{self, GeometricCamera};
use gazestab::robot::Robot;
use gazestab::ros2::clock::{ns_to_secs, ClockStep, SimTimer};
use gazestab::ros2::config::Reliability;
use gazestab::ros2::dds;
use gazestab::ros2::msg::{
    Clock, DiagnosticArray, DiagnosticStatus, Header, Imu, JointState, StringMsg, Time, Vector3,
};
use gazestab::ros2::node::{self, RunOptions};
use gazestab::ros2::{NodeConfig, NodeCore};
use gazestab::sim::Scenario;
use ros2_util::*;
use std::process::Command;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

fn header(t: f64) -> Header {
    Header {
        stamp: Time::from_secs(t).unwrap(),
        frame_id: String::new(),
    }
}

fn joints(robot: &Robot, t: f64) -> JointState {
    let n = robot.nq();
    JointState {
        header: header(t),
        name: (0..n).map(|i| robot.joint_name(i).to_string()).collect(),
        position: vec![0.0; n],
        velocity: vec![0.0; n],
        effort: vec![],
    }
}

fn imu(t: f64, z: f64) -> Imu {
    Imu {
        header: header(t),
        angular_velocity: Vector3 { x: 0.0, y: 0.0, z },
        ..Imu::default()
    }
}

/// Runs the ticks a `/clock` at `ns` asks for; returns their times and fault strings.
fn clock(timer: &mut SimTimer, core: &mut NodeCore, ns: i64) -> Vec<(f64, String)> {
    match timer.on_clock(ns) {
        ClockStep::Wait => vec![],
        ClockStep::Backwards { .. } => {
            core.on_clock_reset();
            vec![]
        }
        ClockStep::Ticks {
            first_ns, count, ..
        } => (0..count as i64)
            .map(|k| {
                let t = ns_to_secs(first_ns + k * timer.period_ns());
                (t, core.tick(t).faults)
            })
            .collect(),
    }
}

#[test]
fn the_core_on_simulated_time_ticks_and_times_out_on_the_clock_not_the_wall() {
    let robot = Robot::load("armar3").unwrap();
    let config = NodeConfig::parse("use_sim_time = true").unwrap();
    let mut core = NodeCore::new(&robot, Method::Vor, &config, 0).unwrap();
    let mut timer = SimTimer::new(config.control_rate_hz);
    const MS: i64 = 1_000_000;
    // A simulator at 1 kHz publishing samples every 10 ms, stamped in simulated seconds
    // from 2 s, with a dithered gyro (a constant one is a frozen IMU).
    let mut ticks = Vec::new();
    for k in 0..=300i64 {
        let ns = 2000 * MS + k * MS;
        if k % 10 == 0 {
            let t = ns_to_secs(ns);
            assert!(core.on_joint_state(&joints(&robot, t)));
            assert!(core.on_imu(&imu(t, 0.2 + 1e-3 * (k % 7) as f64)));
        }
        ticks.extend(clock(&mut timer, &mut core, ns));
    }
    // 2.00, 2.01, …, 2.30: 31 ticks on the simulated grid.
    assert_eq!(ticks.len(), 31);
    for (k, (t, _)) in ticks.iter().enumerate() {
        assert!(
            (t - (2.0 + 0.01 * k as f64)).abs() < 1e-9,
            "tick {k} at {t}"
        );
    }
    let last = &ticks.last().unwrap().1;
    assert!(
        !last.contains("encoder_stale") && !last.contains("gyro_stale"),
        "fresh samples: {last}"
    );
    let vor = core.tick(2.30).command.clone();
    assert!(
        vor.iter().any(|v| v.abs() > 0.05),
        "the VOR answers the gyro: {vor:?}"
    );

    // The clock jumps 200 ms without samples (no wall time passes): the ticks it passed run
    // and see the samples stale on simulated time.
    let jumped = clock(&mut timer, &mut core, 2500 * MS);
    assert_eq!(jumped.len(), 10, "{jumped:?}");
    assert!((jumped[0].0 - 2.41).abs() < 1e-9 && (jumped[9].0 - 2.50).abs() < 1e-9);
    assert!(
        jumped.iter().all(|(_, f)| f.contains("encoder_stale")),
        "{jumped:?}"
    );

    // The clock goes back (a simulator reset): the controller restarts, clock_reset is
    // reported, and samples from the new time are taken.
    assert_eq!(clock(&mut timer, &mut core, 500 * MS), vec![]);
    assert!(core.on_joint_state(&joints(&robot, 0.505)));
    let after = clock(&mut timer, &mut core, 510 * MS);
    assert_eq!(after.len(), 1);
    assert!(after[0].1.contains("clock_reset"), "{after:?}");
    assert!(!after[0].1.contains("encoder_stale"), "{after:?}");
}

const SCENARIO: &str = "self-robot";
const METHOD: &str = "vor";
const DURATION_S: f64 = 6.0;
const RATE_FACTOR: f64 = 3.0;

#[test]
fn the_node_follows_a_simulator_running_three_times_faster_than_real_time() {
    let robot = Robot::load("armar3").unwrap();
    let mut scenario = Scenario::load(SCENARIO).unwrap();
    scenario.duration_s = DURATION_S;
    let in_process = |method: Method| {
        experiment::run(
            &robot,
            &scenario,
            method,
            scenario.controller,
            GeometricCamera::new(robot.intrinsics),
            |_, _| {},
        )
        .unwrap()
        .summary
        .stabilization_index_deg_s
    };
    let reference = in_process(METHOD.parse().unwrap());
    let none = in_process(Method::None);

    let bin = env!("CARGO_BIN_EXE_gazestab");
    let dir = std::env::temp_dir().join(format!("gazestab-ros2-simtime-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let d = dir.display();
    let netns = netns_available();
    let domain = private_domain();
    // The slip at a quarter resolution: the node's flow runs on 90 images a wall second.
    std::fs::write(
        dir.join("node.toml"),
        "use_sim_time = true\n[slip]\ndownscale = 4\n",
    )
    .unwrap();
    let script = format!(
        "RAYON_NUM_THREADS=1 {bin} ros2 --use-sim-time --config {d}/node.toml --method {METHOD} \
           --domain-id {domain} --duration 25 --stats-json {d}/node.json > {d}/node.log 2>&1 &\n\
         NODE=$!\n\
         {bin} sim --ros2 --scenario {SCENARIO} --duration {DURATION_S} --domain-id {domain} \
           --publish-clock --rate-factor {RATE_FACTOR} --images texture --wait 10 \
           --command-grace 0.02 \
           --json {d}/sim.json > {d}/sim.log 2>&1\n\
         RC=$?\n\
         sleep 0.2; kill -INT $NODE 2>/dev/null; wait $NODE 2>/dev/null\n\
         exit $RC"
    );
    let mut failures = Vec::new();
    for attempt in 1..=2 {
        for f in ["sim.json", "node.json"] {
            let _ = std::fs::remove_file(dir.join(f));
        }
        let mut cmd;
        if netns {
            cmd = Command::new("unshare");
            cmd.args(["-n", "bash", "-c"])
                .arg(format!("{LO_SETUP} && {{\n{script}\n}}"));
        } else {
            cmd = Command::new("bash");
            cmd.args(["-c", &script]);
        }
        let f = run_bounded(cmd, Duration::from_secs(40));
        let sim_log = std::fs::read_to_string(dir.join("sim.log")).unwrap_or_default();
        let node_log = std::fs::read_to_string(dir.join("node.log")).unwrap_or_default();
        assert!(
            f.success,
            "attempt {attempt}: the pair failed (timed out: {}; network namespace: {netns}):\n\
             sim:\n{sim_log}\nnode:\n{node_log}\n{}",
            f.timed_out, f.stderr
        );
        let read = |name: &str| -> serde_json::Value {
            serde_json::from_str(&std::fs::read_to_string(dir.join(name)).unwrap()).unwrap()
        };
        let (sim, node) = (read("sim.json"), read("node.json"));
        // The simulated seconds the node saw: from its first /clock (logged) to the last.
        let first: f64 = node_log
            .lines()
            .find_map(|l| l.strip_prefix("gazestab ros2: first /clock at "))
            .and_then(|l| l.split(' ').next())
            .and_then(|s| s.parse().ok())
            .unwrap_or_else(|| panic!("no first /clock in the node's log:\n{node_log}"));
        let last = sim["sim_time_span_s"][1].as_f64().unwrap();
        let expected = ((last - first) * 100.0).round() + 1.0;
        let ticks = node["commands"].as_f64().unwrap();
        let wall = sim["wall_s"].as_f64().unwrap();
        let index = sim["stabilization_index_deg_s"].as_f64().unwrap();
        let age_p95 = node["joint_state_age_at_tick_ms"]["p95_ms"]
            .as_f64()
            .unwrap();
        let rel = (index - reference) / reference;
        println!(
            "attempt {attempt}: simulated {first:.3} → {last:.3} s, node ticks {ticks} (expected \
             {expected} at 100 Hz of simulated time); run of {DURATION_S} simulated s in {wall:.2} \
             wall s ({:.2}× real time); joint-state age p95 {age_p95:.2} ms (simulated); \
             {SCENARIO} / {METHOD}: index {index:.4} deg/s, in-process {reference:.4} ({:+.1} %), \
             none {none:.3}; sim: {} ticks, {} reused-command ticks, {} late ticks",
            DURATION_S / wall,
            100.0 * rel,
            sim["ticks"],
            sim["reused_command_ticks"],
            sim["late_ticks"]
        );
        // The tick count follows simulated time exactly but for /clock messages lost at
        // the very end (best effort): 1 % or 3 ticks.
        let tick_ok = (ticks - expected).abs() <= (0.01 * expected).max(3.0);
        // Ages in simulated time: within a couple of control periods (on the wall clock a
        // 3× sim would make them meaningless; stale ones would be ≥ 50 ms).
        let ages_ok = age_p95 <= 25.0;
        let vor_ok = rel.abs() <= 0.15 && index < 0.3 * none;
        if tick_ok && ages_ok && vor_ok {
            let _ = std::fs::remove_dir_all(&dir);
            return;
        }
        failures.push(format!(
            "attempt {attempt}: ticks ok {tick_ok}, ages ok \
             {ages_ok}, VOR ok {vor_ok}\nsim:\n{sim_log}\nnode:\n{node_log}"
        ));
    }
    panic!("{}", failures.join("\n"));
}

const SILENT: &str = "a_silent_clock_stops_the_ticks_and_is_reported_and_a_backwards_one_resets";

#[test]
fn a_silent_clock_stops_the_ticks_and_is_reported_and_a_backwards_one_resets() {
    if let Place::Done = in_netns(SILENT, Duration::from_secs(45)) {
        return;
    }
    let robot = Robot::load("armar3").unwrap();
    let mut config = NodeConfig::parse("use_sim_time = true").unwrap();
    config.domain_id = private_domain();
    let stop = Arc::new(AtomicBool::new(false));
    let node_thread = std::thread::spawn({
        let (robot, config, stop) = (robot.clone(), config.clone(), stop.clone());
        move || {
            let options = RunOptions {
                duration_s: Some(20.0),
                stats_every_s: None,
                ..RunOptions::default()
            };
            node::run(&robot, Method::Vor, &config, &options, stop).map(|s| s.commands)
        }
    });
    let mut peer = dds::node(config.domain_id, "sim_time_peer").unwrap();
    let t = &config.topics;
    let reliable = dds::qos(Reliability::Reliable, 100, false);
    let clock = dds::publisher::<Clock>(
        &mut peer,
        &t.clock,
        Clock::TYPE,
        &dds::qos(Reliability::BestEffort, 1, false),
    )
    .unwrap();
    let faults =
        dds::subscription::<StringMsg>(&mut peer, &t.faults, StringMsg::TYPE, &reliable).unwrap();
    let diags = dds::subscription::<DiagnosticArray>(
        &mut peer,
        &t.ros_diagnostics,
        DiagnosticArray::TYPE,
        &reliable,
    )
    .unwrap();
    let drain = |faults_seen: &mut Vec<String>, clock_errors: &mut usize| {
        while let Ok(Some((m, _))) = faults.take() {
            faults_seen.push(m.data);
        }
        while let Ok(Some((m, _))) = diags.take() {
            *clock_errors += m
                .status
                .iter()
                .filter(|s| s.name == "gazestab: clock" && s.level == DiagnosticStatus::ERROR)
                .count();
        }
    };

    // 1. No clock for 2.5 s: no tick, the missing clock reported.
    let (mut seen, mut clock_errors) = (Vec::new(), 0);
    let end = Instant::now() + Duration::from_millis(2500);
    while Instant::now() < end {
        drain(&mut seen, &mut clock_errors);
        std::thread::sleep(Duration::from_millis(10));
    }
    println!("silent clock: faults {seen:?}, {clock_errors} clock ERROR statuses");
    assert!(!seen.is_empty(), "nothing on the faults topic");
    assert!(
        seen.iter().all(|f| f == "clock_missing"),
        "ticks without a clock: {seen:?}"
    );
    assert!(
        clock_errors >= 1,
        "no ERROR status for the clock on /diagnostics"
    );

    // 2. A clock at 100 Hz from 5 s: ticks, each reporting the controller's faults (no
    //    joint states: encoder_stale), the missing clock no more.
    let publish = |from_ms: i64, n: i64| {
        for k in 0..n {
            let ms = from_ms + 10 * k;
            let _ = clock.publish(Clock {
                clock: Time {
                    sec: (ms / 1000) as i32,
                    nanosec: (ms % 1000) as u32 * 1_000_000,
                },
            });
            std::thread::sleep(Duration::from_millis(10));
        }
    };
    seen.clear();
    publish(5000, 50);
    std::thread::sleep(Duration::from_millis(100));
    drain(&mut seen, &mut clock_errors);
    let ticks = seen.iter().filter(|f| f.contains("encoder_stale")).count();
    let phase2_ticks = seen.iter().filter(|f| *f != "clock_missing").count();
    println!("clock at 100 Hz for 0.5 s: {ticks} ticks");
    assert!(
        (40..=51).contains(&ticks),
        "ticks on the clock: {ticks} ({seen:?})"
    );
    assert!(
        !seen.iter().skip(1).any(|f| f == "clock_missing"),
        "{seen:?}"
    );

    // 3. Back to 1 s: the controller restarted, clock_reset at the next tick.
    seen.clear();
    publish(1000, 20);
    std::thread::sleep(Duration::from_millis(100));
    drain(&mut seen, &mut clock_errors);
    println!("after the backwards jump: {:?}", &seen[..seen.len().min(3)]);
    assert!(
        seen.iter().any(|f| f.contains("clock_reset")),
        "no clock_reset after the jump back: {seen:?}"
    );
    let phase3_ticks = seen.iter().filter(|f| *f != "clock_missing").count();
    assert!(phase3_ticks >= 10, "ticks after the jump back: {seen:?}");

    stop.store(true, Ordering::Relaxed);
    let commands = node_thread.join().unwrap().unwrap();
    // Every tick published its faults: the node's command count is the ticks seen.
    assert_eq!(commands as usize, phase2_ticks + phase3_ticks);
}
