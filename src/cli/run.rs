//! `gazestab run`: one method in one scenario, with a progress bar; writes a CSV time series
//! and a JSON summary.

use gazestab::control::Method;
use gazestab::experiment::{self, GeometricCamera, RenderedCamera};
use std::path::PathBuf;

/// Arguments of `gazestab run`.
#[derive(Debug, clap::Args)]
pub struct RunArgs {
    /// Built-in scenario (self-robot, external-robot, external-target, gaze-shift, combined)
    /// or path to a scenario TOML.
    #[arg(long)]
    pub scenario: String,
    /// none, ik, vor, okr, sum, mean, reafference (or reafference-full, ours).
    #[arg(long, default_value = "reafference")]
    pub method: String,
    /// Built-in robot name or path to a head configuration TOML.
    #[arg(long, default_value = "armar3")]
    pub robot: String,
    /// The evaluation camera's image size, WIDTHxHEIGHT (same field of view; default the
    /// robot's, 640x480 for ARMAR-III).
    #[arg(long)]
    pub resolution: Option<String>,
    /// Simulated duration (s); default: the scenario's.
    #[arg(long)]
    pub duration: Option<f64>,
    /// Random seed of the sensors; default: the scenario's.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Evaluation camera: `rendered` (frames rendered and measured with Farnebäck flow, the
    /// paper's metric; the OKR sees the rendered frames) or `geometric` (exact image motion of
    /// a planar scene, no rendering, ~100× faster).
    #[arg(long, default_value = "rendered")]
    pub camera: String,
    /// Output folder for `timeseries.csv` and `summary.json`.
    #[arg(long, default_value = "out/run")]
    pub out: PathBuf,
}

/// Runs `gazestab run`.
pub fn run(args: RunArgs) -> Result<(), String> {
    let method = args.method.parse::<Method>().map_err(|e| e.to_string())?;
    let robot = super::load_robot(&args.robot, args.resolution.as_deref())?;
    let scenario = super::load_scenario(&args.scenario, args.duration, args.seed)?;
    let bar = indicatif::ProgressBar::new(1000);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{msg} [{bar:40}] {percent}% {elapsed}, about {eta} left",
        )
        .map_err(|e| e.to_string())?,
    );
    bar.set_message(format!("{} / {}", scenario.name, method));
    let progress = |t: f64, d: f64| bar.set_position((1000.0 * t / d) as u64);
    let log = match args.camera.as_str() {
        "geometric" => experiment::run(
            &robot,
            &scenario,
            method,
            scenario.controller,
            GeometricCamera::new(robot.intrinsics),
            progress,
        )?,
        "rendered" => {
            let camera = RenderedCamera::new(robot.intrinsics, robot.camera_rate_hz)?;
            experiment::run(
                &robot,
                &scenario,
                method,
                scenario.controller,
                camera,
                progress,
            )?
        }
        other => {
            return Err(format!(
                "--camera '{other}': expected 'rendered' or 'geometric'"
            ))
        }
    };
    bar.finish_and_clear();
    std::fs::create_dir_all(&args.out)
        .map_err(|e| format!("{}: cannot create: {e}", args.out.display()))?;
    let csv = args.out.join("timeseries.csv");
    std::fs::write(&csv, log.to_csv())
        .map_err(|e| format!("{}: cannot write: {e}", csv.display()))?;
    let json = args.out.join("summary.json");
    let text = serde_json::to_string_pretty(&log.summary_json()).map_err(|e| e.to_string())?;
    std::fs::write(&json, text + "\n")
        .map_err(|e| format!("{}: cannot write: {e}", json.display()))?;
    println!(
        "{} / {}: stabilization index {:.3} deg/s over {} frame pairs ({}); wrote {} and {}",
        scenario.name,
        method,
        log.summary.stabilization_index_deg_s,
        log.summary.frames,
        log.parameters["metric"].as_str().unwrap_or(""),
        csv.display(),
        json.display()
    );
    Ok(())
}
