//! Argument parsing and dispatch; each subcommand lives in its own module.

mod args;
mod calibrate;
mod calibration_motion;
mod faults;
mod flow;
mod init_head;
mod inspect;
mod mujoco;
mod paper;
mod replay;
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
    /// Estimate the sensors' calibration (IMU rotation, gyro bias/scale, time offsets, focal
    /// length, roll) from a recording; write a calibrated head configuration.
    Calibrate(calibrate::CalibrateArgs),
    /// Write a self-motion exciting every neck and eye axis within limits (a trajectory file).
    CalibrationMotion(calibration_motion::CalibrationMotionArgs),
    /// What each sensor error of a scenario's [miscalibration] costs the index.
    MiscalibrationCost(calibrate::CostArgs),
    /// Run the controller offline on an MCAP recording (`ros2 --record`, `ros2 bag record -s
    /// mcap`): the commands it would have given, afferences, reafferences, exafferences,
    /// faults and eq. 9 on the recorded images, written as `run` writes them.
    Replay(replay::ReplayArgs),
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
        Command::Calibrate(a) => calibrate::run(a),
        Command::CalibrationMotion(a) => calibration_motion::run(a),
        Command::MiscalibrationCost(a) => calibrate::run_cost(a),
        Command::Replay(a) => replay::run(a),
        Command::ExportMjcf(a) => mujoco::export(a),
    }
}
