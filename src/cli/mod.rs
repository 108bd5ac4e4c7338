//! Argument parsing and dispatch; each subcommand lives in its own module.

mod faults;
mod flow;
mod init_head;
mod inspect;
mod paper;
mod ros2;
mod run;
mod sim;

use clap::{Parser, Subcommand};

/// Multimodal gaze stabilization of a humanoid robot head (IK + VOR + OKR, fused by reafference).
#[derive(Debug, Parser)]
#[command(name = "gazestab", version, about)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Print a robot's joint table and every link's world pose and velocity.
    Inspect(inspect::InspectArgs),
    /// Propose a head configuration (TOML) from a URDF: camera, IMU, eye, neck and perturbation
    /// joints, each with the reason it was chosen; TODOs where it cannot tell.
    InitHead(init_head::InitHeadArgs),
    /// Run one method in one scenario of the simulated robot; write a CSV and a JSON summary.
    Run(run::RunArgs),
    /// Reproduce the paper's experiment (Fig. 5–8): every method in every scenario, a report.
    Paper(paper::PaperArgs),
    /// The fault matrix: every sensor fault in every scenario under Reafference.
    Faults(faults::FaultsArgs),
    /// Dense optical flow between two PNG frames (Farnebäck, as OpenCV's calcOpticalFlowFarneback).
    Flow(flow::FlowArgs),
    /// The stabilizer as a ROS 2 node (joint states, IMU, camera in; head velocity out).
    Ros2(ros2::Ros2Args),
    /// The simulator as a ROS 2 robot, in real time (`--ros2`); prints the stabilization index.
    Sim(sim::SimArgs),
}

/// Runs one parsed command line. Errors are returned as text, printed once by `main`.
pub fn run(cli: Cli) -> Result<(), String> {
    match cli.command {
        Command::Inspect(a) => inspect::run(a),
        Command::InitHead(a) => init_head::run(a),
        Command::Run(a) => run::run(a),
        Command::Paper(a) => paper::run(a),
        Command::Faults(a) => faults::run(a),
        Command::Flow(args) => flow::run(args),
        Command::Ros2(a) => ros2::run(a),
        Command::Sim(a) => sim::run(a),
    }
}

/// Loads a robot by name or path and, with `resolution` (`--resolution WxH`), gives its
/// evaluation camera that image size (same field of view).
pub(crate) fn load_robot(
    name_or_path: &str,
    resolution: Option<&str>,
) -> Result<gazestab::robot::Robot, String> {
    let mut robot = gazestab::robot::Robot::load(name_or_path).map_err(|e| e.to_string())?;
    for w in &robot.warnings {
        eprintln!("warning: {w}");
    }
    if let Some(r) = resolution {
        let bad = |why: String| format!("--resolution {r}: {why}");
        let (w, h) = r
            .split_once(['x', 'X', '×'])
            .and_then(|(w, h)| Some((w.trim().parse::<u32>().ok()?, h.trim().parse::<u32>().ok()?)))
            .ok_or_else(|| bad("expected WIDTHxHEIGHT in pixels, e.g. 320x240".into()))?;
        robot.intrinsics = robot.intrinsics.resized(w, h).map_err(bad)?;
    }
    Ok(robot)
}

/// The robot of a run of `scenarios`: `--robot` (`cli_robot`) if given, saying so in one
/// line when it overrides a scenario's `robot` key; else the scenarios' `robot` key (they must
/// agree), an error naming the scenario file and key if it cannot be loaded.
pub(crate) fn scenario_robot(
    cli_robot: Option<&str>,
    scenarios: &[&gazestab::sim::Scenario],
    resolution: Option<&str>,
) -> Result<gazestab::robot::Robot, String> {
    if let Some(r) = cli_robot {
        if let Some(s) = scenarios.iter().find(|s| s.robot != r) {
            eprintln!(
                "--robot {r} overrides the robot '{}' of {} (key robot)",
                s.robot, s.source
            );
        }
        return load_robot(r, resolution);
    }
    let Some(first) = scenarios.first() else {
        return load_robot("armar3", resolution);
    };
    if let Some(other) = scenarios.iter().find(|s| s.robot != first.robot) {
        return Err(format!(
            "{}: robot: '{}' differs from {}'s '{}'; give --robot",
            other.source, other.robot, first.source, first.robot
        ));
    }
    load_robot(&first.robot, resolution).map_err(|e| {
        format!(
            "{}: robot: cannot load '{}': {e}",
            first.source, first.robot
        )
    })
}

/// Loads a scenario by name or path and applies the `--duration` and `--seed` overrides that
/// `run` and `sim` share.
pub(crate) fn load_scenario(
    name_or_path: &str,
    duration: Option<f64>,
    seed: Option<u64>,
) -> Result<gazestab::sim::Scenario, String> {
    let mut scenario = gazestab::sim::Scenario::load(name_or_path).map_err(|e| e.to_string())?;
    if let Some(d) = duration {
        if !(d.is_finite() && d > 0.0) {
            return Err(format!(
                "--duration {d}: must be a positive number of seconds"
            ));
        }
        scenario.duration_s = d;
    }
    if let Some(s) = seed {
        scenario.seed = s;
    }
    Ok(scenario)
}
