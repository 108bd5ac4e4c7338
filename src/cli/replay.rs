//! `gazestab replay`: the controller run offline on an MCAP recording (see `docs/ros2.md`,
//! "Recording and replay").

use super::args::{MethodArg, RobotArg};
use gazestab::ros2::record::{replay, Recording, ReplayOptions, NODE_METADATA};
use gazestab::ros2::NodeConfig;
use std::path::PathBuf;

/// Arguments of `gazestab replay`.
#[derive(Debug, clap::Args)]
pub struct ReplayArgs {
    /// The MCAP recording (`gazestab ros2 --record`, `ros2 bag record -s mcap`, `gazestab run
    /// --mcap`, or any writer of ROS 2 CDR messages with ros2msg schemas).
    #[arg(value_name = "FILE.mcap")]
    pub file: PathBuf,
    /// The method (default: the recording's, or reafference-full for another tool's
    /// recording); a method given here ignores the recorded method changes.
    #[arg(long, value_enum)]
    pub method: Option<MethodArg>,
    #[command(flatten)]
    pub robot: RobotArg,
    /// Node configuration (topics, rates, timeouts, controller); default: the one recorded
    /// in the file by `gazestab ros2 --record`, else the built-in one.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Output folder for `timeseries.csv`, `diagnostics.csv`, `ros_diagnostics.jsonl` and
    /// `summary.json`.
    #[arg(long, default_value = "out/replay")]
    pub out: PathBuf,
    /// Replay a truncated recording (e.g. of a node that was killed) up to the damage.
    #[arg(long)]
    pub allow_truncated: bool,
}

/// Runs `gazestab replay`.
pub fn run(args: ReplayArgs) -> Result<(), String> {
    let recording = Recording::open(&args.file).map_err(|e| e.to_string())?;
    let node = recording.metadata_named(NODE_METADATA);
    // The robot: --robot, else the recording's, else the default.
    let robot = match (&args.robot.name, node.as_ref().and_then(|m| m.get("robot"))) {
        (None, Some(r)) => RobotArg {
            name: Some(r.clone()),
        }
        .load()
        .map_err(|e| {
            format!(
                "{}: the recorded robot '{r}': {e}; give --robot",
                args.file.display()
            )
        })?,
        _ => args.robot.load()?,
    };
    let config = match &args.config {
        Some(p) => Some(NodeConfig::load(p).map_err(|e| e.to_string())?),
        None => None,
    };
    let options = ReplayOptions {
        method: args.method.map(|MethodArg(m)| m),
        config,
        allow_truncated: args.allow_truncated,
    };
    let log = replay(&recording, &robot, &options)?;
    for s in &log.skipped {
        eprintln!(
            "warning: {}: topic {} skipped ({} messages, schema '{}'): {}",
            args.file.display(),
            s.topic,
            s.messages,
            s.schema,
            s.reason
        );
    }
    if !log.unused.is_empty() {
        eprintln!(
            "warning: {}: topics of known types the node does not read (not its configured topic names): {}",
            args.file.display(),
            log.unused.join(", ")
        );
    }
    for w in &log.warnings {
        eprintln!("warning: {}: {w}", args.file.display());
    }
    if let Some(d) = &log.damage {
        eprintln!(
            "warning: {}: truncated ({d}); replayed the messages before",
            args.file.display()
        );
    }
    if let Some(d) = log.recorder.get("dropped").filter(|d| d.as_str() != "0") {
        eprintln!(
            "warning: {}: the recorder dropped {d} messages (its writer fell behind)",
            args.file.display()
        );
    }
    let files = log.write(&args.out).map_err(|e| e.to_string())?;
    let c = log.comparison();
    let si = log.stabilization_index_deg_s();
    println!(
        "{}: {} ticks ({} times) with {} on {}, {} joint states, {} IMU, {} images, {} slips; \
         stabilization index of the recorded images {} over {} frame pairs",
        args.file.display(),
        log.ticks.len(),
        log.tick_times,
        log.method,
        log.robot,
        log.counters.joint_states,
        log.counters.imu,
        log.counters.images,
        log.counters.slips,
        if si.is_finite() {
            format!("{si:.3} deg/s")
        } else {
            "n/a".into()
        },
        log.frames.len()
    );
    if c.commands > 0 || c.diagnostics > 0 {
        println!(
            "against the recording: {} commands, largest difference {:.3e} rad/s; {} diagnostics arrays, largest difference {:.3e}, fault bits unlike in {}; {} entries finite on one side only",
            c.commands,
            c.max_command_diff,
            c.diagnostics,
            c.max_diagnostics_diff,
            c.fault_bits_differ,
            c.mismatched
        );
    }
    let names: Vec<String> = files.iter().map(|f| f.display().to_string()).collect();
    println!("wrote {}", names.join(", "));
    Ok(())
}
