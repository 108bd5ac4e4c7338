//! Argument parsing and dispatch; each subcommand lives in its own module.

mod args;
mod faults;
mod flow;
mod init_head;
mod inspect;
mod mujoco;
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
    /// Write a scenario's world as a MuJoCo MJCF model (robot, kitchen, TV, actuators, gyro).
    ExportMjcf(mujoco::ExportMjcfArgs),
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
        Command::ExportMjcf(a) => mujoco::export(a),
    }
}
