//! `gazestab ros2`: the stabilizer as a ROS 2 node (see `docs/ros2.md`).

use gazestab::control::Method;
use gazestab::robot::Robot;
use gazestab::ros2::node::{self, RunOptions};
use gazestab::ros2::NodeConfig;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

/// Arguments of `gazestab ros2`.
#[derive(Debug, clap::Args)]
pub struct Ros2Args {
    /// Built-in robot name or path to a head configuration TOML.
    #[arg(long, default_value = "armar3")]
    pub robot: String,
    /// none, ik, vor, okr, sum, mean, reafference (or reafference-full, ours); can be changed
    /// at run time on the method topic.
    #[arg(long, default_value = "reafference")]
    pub method: String,
    /// Node configuration (topics, QoS, timeouts, controller); default: built-in defaults.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// DDS domain, overriding the configuration's `domain_id`.
    #[arg(long)]
    pub domain_id: Option<u16>,
    /// Stop after this many seconds (default: until Ctrl-C, SIGINT or SIGTERM; the node then
    /// publishes a zero velocity command and exits).
    #[arg(long)]
    pub duration: Option<f64>,
    /// Print the end-to-end latency (sensor message in → command out) every 5 s and at the end.
    #[arg(long)]
    pub stats: bool,
    /// Write the latency statistics as JSON here at the end.
    #[arg(long)]
    pub stats_json: Option<PathBuf>,
}

/// Runs `gazestab ros2`.
pub fn run(args: Ros2Args) -> Result<(), String> {
    let method = args.method.parse::<Method>().map_err(|e| e.to_string())?;
    let robot = Robot::load(&args.robot).map_err(|e| e.to_string())?;
    let mut config = match &args.config {
        Some(p) => NodeConfig::load(p)?,
        None => NodeConfig::default(),
    };
    if let Some(d) = args.domain_id {
        config.domain_id = d;
        config.check().map_err(|e| format!("--domain-id: {e}"))?;
    }
    if let Some(d) = args.duration {
        if !(d.is_finite() && d > 0.0) {
            return Err(format!(
                "--duration {d}: must be a positive number of seconds"
            ));
        }
    }
    let options = RunOptions {
        duration_s: args.duration,
        stats_every_s: args.stats.then_some(5.0),
    };
    eprintln!(
        "gazestab ros2: robot {}, method {method}, domain {}, command {} [{}]",
        robot.name,
        config.domain_id,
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
    let stats = node::run(&robot, method, &config, &options, stop)?;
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
