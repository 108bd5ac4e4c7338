//! `gazestab run`: one method in one scenario, with a progress bar; writes a CSV time series
//! and a JSON summary.

use gazestab::control::Method;
use gazestab::experiment::GeometricCamera;
use gazestab::paper::CameraKind;

use super::args::{CameraArg, EvaluationRobotArgs, MethodArg, ScenarioArgs};
use std::path::PathBuf;

/// Arguments of `gazestab run`.
#[derive(Debug, clap::Args)]
pub struct RunArgs {
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    /// The stabilization method (reafference-full is ours).
    #[arg(long, value_enum, default_value_t = MethodArg(Method::Reafference))]
    pub method: MethodArg,
    #[command(flatten)]
    pub robot: EvaluationRobotArgs,
    /// The evaluation camera.
    #[arg(long, value_enum, default_value_t = CameraArg::Rendered)]
    pub camera: CameraArg,
    /// The simulator: the built-in world or MuJoCo (a build with `--features mujoco`).
    #[arg(long, value_enum, default_value_t = super::mujoco::BackendArg::Builtin)]
    pub backend: super::mujoco::BackendArg,
    /// Output folder for `timeseries.csv` and `summary.json`.
    #[arg(long, default_value = "out/run")]
    pub out: PathBuf,
}

/// Runs `gazestab run`.
pub fn run(args: RunArgs) -> Result<(), String> {
    let MethodArg(method) = args.method;
    let backend = gazestab::backend::BackendKind::from(args.backend);
    backend.check_available()?;
    let scenario = args.scenario.load()?;
    let robot = args.robot.load_for(&[&scenario])?;
    super::args::warn_about_layout(&robot, &scenario);
    let bar = indicatif::ProgressBar::new(1000);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{msg} [{bar:40}] {percent}% {elapsed}, about {eta} left",
        )
        .map_err(|e| e.to_string())?,
    );
    bar.set_message(format!("{} / {}", scenario.name, method));
    let progress = |t: f64, d: f64| bar.set_position((1000.0 * t / d) as u64);
    let log = match CameraKind::from(args.camera) {
        CameraKind::Geometric => gazestab::backend::run(
            backend,
            &robot,
            &scenario,
            method,
            scenario.controller,
            GeometricCamera::new(robot.intrinsics),
            progress,
        )?,
        CameraKind::Rendered => {
            let camera = gazestab::backend::rendered_camera(backend, &robot, &scenario)?;
            gazestab::backend::run(
                backend,
                &robot,
                &scenario,
                method,
                scenario.controller,
                camera,
                progress,
            )?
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
