//! Argument parsing and dispatch; each subcommand lives in its own module.

use clap::{Parser, Subcommand};

mod flow;

/// Multimodal gaze stabilization of a humanoid robot head (IK + VOR + OKR, fused by reafference).
#[derive(Debug, Parser)]
#[command(name = "gazestab", version, about)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Dense optical flow between two PNG frames (Farnebäck, as OpenCV's calcOpticalFlowFarneback).
    Flow(flow::FlowArgs),
}

/// Runs one parsed command line. Errors are returned as text, printed once by `main`.
pub fn run(cli: Cli) -> Result<(), String> {
    match cli.command {
        Command::Flow(args) => flow::run(args),
    }
}
