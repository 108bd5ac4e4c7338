//! `gazestab run`: one method in one scenario, with a progress bar; writes a CSV time series
//! and a JSON summary.

use gazestab::control::Method;
use gazestab::experiment::{FrameRecorder, GeometricCamera};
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
    /// Output folder for `timeseries.csv`, `gyro.csv`, `slip.csv` and `summary.json`.
    #[arg(long, default_value = "out/run")]
    pub out: PathBuf,
    /// Give the controller this head configuration (e.g. one `gazestab calibrate` wrote)
    /// while the world stays the scenario's robot with its [miscalibration]; it must be the
    /// same kinematic robot.
    #[arg(long, value_name = "FILE")]
    pub controller_head: Option<String>,
    /// Also write the run as MCAP (ROS 2 CDR on the node's topics, simulated clock from 0):
    /// joint states, IMU, commands, diagnostics, faults and, with the rendered camera, the
    /// images (see --mcap-image-every, --mcap-image-downscale), for Foxglove.
    #[arg(long, value_name = "FILE")]
    pub mcap: Option<PathBuf>,
    /// With --mcap: keep one rendered frame in this many (1: every frame).
    #[arg(long, default_value_t = 3, value_parser = clap::value_parser!(u64).range(1..))]
    pub mcap_image_every: u64,
    /// With --mcap: downscale the kept frames by this factor (1, 2 or 4).
    #[arg(long, default_value_t = 2, value_parser = downscale)]
    pub mcap_image_downscale: usize,
}

/// `--mcap-image-downscale`: 1, 2 or 4.
fn downscale(text: &str) -> Result<usize, String> {
    match text.trim().parse::<usize>() {
        Ok(k @ (1 | 2 | 4)) => Ok(k),
        _ => Err("must be 1, 2 or 4".into()),
    }
}

/// Runs `gazestab run`.
pub fn run(args: RunArgs) -> Result<(), String> {
    let MethodArg(method) = args.method;
    let backend = gazestab::backend::BackendKind::from(args.backend);
    backend.check_available()?;
    let scenario = args.scenario.load()?;
    let robot = args.robot.load_for(&[&scenario])?;
    super::args::warn_about_layout(&robot, &scenario);
    let head = match &args.controller_head {
        None => None,
        Some(path) => {
            let head = gazestab::robot::Robot::load(path).map_err(|e| e.to_string())?;
            let diff = gazestab::calibration::head_differences(&robot, &head)
                .map_err(|e| format!("--controller-head {path}: {e}"))?;
            if diff.is_empty() {
                eprintln!("--controller-head {path}: the same head as the world's");
            } else {
                eprintln!("--controller-head {path}: differs from the world's robot in:");
                for d in diff {
                    eprintln!("  {d}");
                }
            }
            Some(head)
        }
    };
    let bar = indicatif::ProgressBar::new(1000);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{msg} [{bar:40}] {percent}% {elapsed}, about {eta} left",
        )
        .map_err(|e| e.to_string())?,
    );
    bar.set_message(format!("{} / {}", scenario.name, method));
    let progress = |t: f64, d: f64| bar.set_position((1000.0 * t / d) as u64);
    let mut frames = Vec::new();
    let log = match CameraKind::from(args.camera) {
        CameraKind::Geometric => gazestab::backend::run_with_controller_head(
            backend,
            &robot,
            head.as_ref(),
            &scenario,
            method,
            scenario.controller,
            GeometricCamera::new(robot.intrinsics),
            progress,
        )?,
        CameraKind::Rendered => {
            let mut camera = gazestab::backend::rendered_camera(backend, &robot, &scenario)?;
            if args.mcap.is_some() {
                camera.recorder = Some(FrameRecorder {
                    every: args.mcap_image_every,
                    until_s: f64::INFINITY,
                    downscale: args.mcap_image_downscale,
                    frames: Vec::new(),
                });
            }
            let log = gazestab::backend::run_with_controller_head(
                backend,
                &robot,
                head.as_ref(),
                &scenario,
                method,
                scenario.controller,
                &mut camera,
                progress,
            )?;
            frames = camera.recorder.take().map(|r| r.frames).unwrap_or_default();
            log
        }
    };
    bar.finish_and_clear();
    std::fs::create_dir_all(&args.out)
        .map_err(|e| format!("{}: cannot create: {e}", args.out.display()))?;
    let csv = args.out.join("timeseries.csv");
    std::fs::write(&csv, log.to_csv())
        .map_err(|e| format!("{}: cannot write: {e}", csv.display()))?;
    for (name, text) in [("gyro.csv", log.gyro_csv()), ("slip.csv", log.slip_csv())] {
        let p = args.out.join(name);
        std::fs::write(&p, text).map_err(|e| format!("{}: cannot write: {e}", p.display()))?;
    }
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
    if let Some(path) = &args.mcap {
        let topics = gazestab::ros2::NodeConfig::default().topics;
        let s = gazestab::ros2::record::simrun::write_run(path, &robot, &log, &frames, &topics)
            .map_err(|e| e.to_string())?;
        let images = match CameraKind::from(args.camera) {
            CameraKind::Rendered => format!(
                "{} images (one frame in {}, downscaled {}×, mono8)",
                s.images, args.mcap_image_every, args.mcap_image_downscale
            ),
            CameraKind::Geometric => "no images (the geometric camera renders none)".into(),
        };
        println!(
            "wrote {}: {} messages, {images}",
            path.display(),
            s.messages
        );
    }
    Ok(())
}
