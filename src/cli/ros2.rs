//! `gazestab ros2`: the stabilizer as a ROS 2 node (see `docs/ros2.md`).

use super::args::{positive_seconds, MethodArg, NodeConfigArgs, RobotArg};
use gazestab::control::Method;
use gazestab::ros2::node::{self, RunOptions};
use gazestab::ros2::record::RecordOptions;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

/// Arguments of `gazestab ros2`.
#[derive(Debug, clap::Args)]
pub struct Ros2Args {
    #[command(flatten)]
    pub robot: RobotArg,
    /// The stabilization method; can be changed at run time on the method topic. Default
    /// reafference-full (ours): the paper's reafference also answers a body motion the robot
    /// cannot measure twice, with the VOR and again with the OKR (docs/ros2.md).
    #[arg(long, value_enum, default_value_t = MethodArg(Method::ReafferenceFull))]
    pub method: MethodArg,
    #[command(flatten)]
    pub node: NodeConfigArgs,
    /// Stop after this many seconds (default: until Ctrl-C, SIGINT or SIGTERM; the node then
    /// publishes a zero velocity command and exits).
    #[arg(long, value_parser = positive_seconds)]
    pub duration: Option<f64>,
    /// Print the end-to-end latency (sensor message in → command out) every 5 s and at the end.
    #[arg(long)]
    pub stats: bool,
    /// Follow the simulated time on `/clock` (sets node.toml's `use_sim_time`): the control
    /// timer, timeouts and stamps run on it; --duration stays wall time.
    #[arg(long)]
    pub use_sim_time: bool,
    /// Write the latency statistics as JSON here at the end.
    #[arg(long)]
    pub stats_json: Option<PathBuf>,
    /// Record every message the node receives and publishes to this MCAP file (ROS 2 CDR
    /// with the message definitions, as `ros2 bag record -s mcap`; `gazestab replay` runs
    /// the controller on it offline, Foxglove opens it).
    #[arg(long, value_name = "FILE.mcap")]
    pub record: Option<PathBuf>,
}

/// Runs `gazestab ros2`.
pub fn run(args: Ros2Args) -> Result<(), String> {
    let MethodArg(method) = args.method;
    let robot = args.robot.load()?;
    let mut config = args.node.load()?;
    config.use_sim_time |= args.use_sim_time;
    let record = match &args.record {
        Some(path) => Some(RecordOptions {
            path: path.clone(),
            config_toml: match &args.node.config {
                Some(c) => std::fs::read_to_string(c)
                    .map_err(|e| format!("{}: cannot read: {e}", c.display()))?,
                None => String::new(),
            },
        }),
        None => None,
    };
    let options = RunOptions {
        duration_s: args.duration,
        stats_every_s: args.stats.then_some(5.0),
        record,
    };
    eprintln!(
        "gazestab ros2: robot {}, method {method}, domain {}, {}, command {} [{}]",
        robot.name,
        config.domain_id,
        if config.use_sim_time {
            format!("simulated time from {}", config.topics.clock)
        } else {
            "system clock".to_string()
        },
        config.topics.command,
        config
            .command_joints
            .clone()
            .unwrap_or_else(|| robot
                .controlled
                .iter()
                .map(|&i| robot.joint_name(i).to_string())
                .collect())
            .join(", ")
    );
    if !robot.calibration.is_identity() {
        eprintln!(
            "gazestab ros2: applying the head configuration's [calibration] to the raw samples: {}",
            robot.calibration.summary()
        );
    }
    // Ctrl-C / SIGINT / SIGTERM stop the control loop at its next tick; the node then
    // publishes a zero velocity command (a velocity controller would otherwise keep the last
    // one) and reports as at the end of `--duration`.
    let stop = Arc::new(AtomicBool::new(false));
    let signalled = Arc::new(AtomicBool::new(false));
    let (flag, seen) = (stop.clone(), signalled.clone());
    let handler = move || {
        seen.store(true, Ordering::Relaxed);
        flag.store(true, Ordering::Relaxed);
    };
    if let Err(e) = ctrlc::set_handler(handler) {
        eprintln!("gazestab ros2: no Ctrl-C handler ({e}): stop it with --duration");
    }
    let stats = node::run(&robot, method, &config, &options, stop).map_err(|e| e.to_string())?;
    if signalled.load(Ordering::Relaxed) {
        eprintln!("gazestab ros2: stopped by signal");
    }
    if args.stats {
        println!("{}", stats.report());
    }
    if let Some(p) = &args.stats_json {
        let text = serde_json::to_string_pretty(&stats.to_json()).map_err(|e| e.to_string())?;
        std::fs::write(p, text + "\n")
            .map_err(|e| format!("{}: cannot write: {e}", p.display()))?;
    }
    Ok(())
}
