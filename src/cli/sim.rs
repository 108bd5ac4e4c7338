//! `gazestab sim --ros2`: the simulator as a ROS 2 robot, in real time (see `docs/ros2.md`).

use gazestab::ros2::sim::{self, SimOptions};
use std::path::PathBuf;
use std::sync::atomic::AtomicBool;

use super::args::{ImagesArg, NodeConfigArgs, RobotArg, ScenarioArgs};

/// Arguments of `gazestab sim`.
#[derive(Debug, clap::Args)]
pub struct SimArgs {
    /// Serve the simulated robot over ROS 2 (the only mode; `gazestab run` is in-process).
    #[arg(long)]
    pub ros2: bool,
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    #[command(flatten)]
    pub robot: RobotArg,
    #[command(flatten)]
    pub node: NodeConfigArgs,
    /// Longest wait for the controller's first command (s).
    #[arg(long, default_value_t = 30.0)]
    pub wait: f64,
    /// Longest wait for a late command at a tick (s) before the previous one is reused.
    #[arg(long, default_value_t = 0.002)]
    pub command_grace: f64,
    /// What draws the camera images.
    #[arg(long, value_enum, default_value_t = ImagesArg::Rendered)]
    pub images: ImagesArg,
    /// Publish `/clock` (rosgraph_msgs/Clock) and stamp every message with the simulated
    /// time (from 0) instead of the system clock, for a node with `use_sim_time`.
    #[arg(long)]
    pub publish_clock: bool,
    /// Simulated seconds per wall second (needs --publish-clock): 3 runs three times faster
    /// than real time, 0.5 half as fast. 0.1 to 20.
    #[arg(long, default_value_t = 1.0)]
    pub rate_factor: f64,
    /// Write the report as JSON here.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// The simulator: the built-in world or MuJoCo (a build with `--features mujoco`).
    #[arg(long, value_enum, default_value_t = super::mujoco::BackendArg::Builtin)]
    pub backend: super::mujoco::BackendArg,
}

/// The longest `--wait` for the controller's first command (s): an hour.
const MAX_WAIT_S: f64 = 3600.0;

/// The largest `--rate-factor`.
const MAX_RATE_FACTOR: f64 = 20.0;

/// Runs `gazestab sim`.
pub fn run(args: SimArgs) -> Result<(), String> {
    if !args.ros2 {
        return Err("gazestab sim needs --ros2 (for an in-process run use `gazestab run`)".into());
    }
    let scenario = args.scenario.load()?;
    let robot = args.robot.load_for(&[&scenario])?;
    super::args::warn_about_layout(&robot, &scenario);
    if !(args.wait.is_finite() && (0.0..=MAX_WAIT_S).contains(&args.wait)) {
        return Err(format!(
            "--wait {}: must be a number of seconds from 0 to {MAX_WAIT_S}",
            args.wait
        ));
    }
    if !(args.command_grace.is_finite() && (0.0..0.1).contains(&args.command_grace)) {
        return Err(format!(
            "--command-grace {}: must be a number of seconds from 0 to 0.1",
            args.command_grace
        ));
    }
    if !(args.rate_factor.is_finite() && (0.1..=MAX_RATE_FACTOR).contains(&args.rate_factor)) {
        return Err(format!(
            "--rate-factor {}: must be a number from 0.1 to {MAX_RATE_FACTOR} (simulated seconds per wall second)",
            args.rate_factor
        ));
    }
    if args.rate_factor != 1.0 && !args.publish_clock {
        return Err(format!(
            "--rate-factor {} needs --publish-clock: stamps on the system clock cannot run faster or slower than it",
            args.rate_factor
        ));
    }
    let config = args.node.load()?;
    let options = SimOptions {
        domain_id: config.domain_id,
        topics: config.topics.clone(),
        qos: config.qos,
        command_joints: config.command_joints.clone(),
        wait_s: args.wait,
        command_grace_s: args.command_grace,
        images: args.images.into(),
        publish_clock: args.publish_clock,
        rate_factor: args.rate_factor,
        ..SimOptions::default()
    };
    let pace = if args.publish_clock {
        format!(
            "simulated time on {} at {}× real time",
            config.topics.clock, args.rate_factor
        )
    } else {
        "real time".to_string()
    };
    eprintln!(
        "gazestab sim: {} on robot {}, {} s, {pace}, domain {}, {} world; waiting for the controller",
        scenario.name,
        robot.name,
        scenario.duration_s,
        config.domain_id,
        gazestab::backend::BackendKind::from(args.backend)
    );
    let r = run_on(args.backend.into(), &robot, &scenario, &options)?;
    eprintln!("gazestab sim: images from {}", r.images_from);
    println!(
        "{} (ROS 2, {pace}): stabilization index {:.3} deg/s over {} frame pairs ({}); {} ticks, {} commands, {} reused-command ticks, {} stale-command ticks, {} late ticks (max {:.1} ms)",
        r.scenario,
        r.stabilization_index_deg_s,
        r.frames,
        r.metric,
        r.ticks,
        r.commands_received,
        r.reused_command_ticks,
        r.stale_command_ticks,
        r.late_ticks,
        r.max_lateness_ms
    );
    if let Some(p) = &args.json {
        let text = serde_json::to_string_pretty(&r).map_err(|e| e.to_string())?;
        std::fs::write(p, text + "\n")
            .map_err(|e| format!("{}: cannot write: {e}", p.display()))?;
    }
    Ok(())
}

/// [`sim::run`] on the chosen simulator backend.
fn run_on(
    backend: gazestab::backend::BackendKind,
    robot: &gazestab::robot::Robot,
    scenario: &gazestab::sim::Scenario,
    options: &SimOptions,
) -> Result<sim::SimReport, String> {
    let stop = AtomicBool::new(false);
    match backend {
        gazestab::backend::BackendKind::Builtin => {
            sim::run(robot, scenario, options, &stop).map_err(|e| e.to_string())
        }
        #[cfg(feature = "mujoco")]
        gazestab::backend::BackendKind::Mujoco => {
            if let Some(why) = gazestab::backend::unsupported_on_mujoco(scenario) {
                return Err(why);
            }
            let robot_sim = sim::SimRobot::with_backend(robot, scenario, options.images, |cam| {
                gazestab_mujoco::backend::MujocoBackend::new(robot, scenario, cam)
                    .map_err(|e| gazestab::ros2::error::SimError::Simulator(e.to_string()))
            })
            .map_err(|e| e.to_string())?;
            sim::run_with(robot, scenario, options, &stop, robot_sim).map_err(|e| e.to_string())
        }
        #[cfg(not(feature = "mujoco"))]
        gazestab::backend::BackendKind::Mujoco => Err(backend.check_available().unwrap_err()),
    }
}
