//! `gazestab paper`: reproduce the paper's Fig. 5–8 and write the report.

use gazestab::paper::{self, CameraKind, PaperOptions, EXTRA_SCENARIOS, PAPER_SCENARIOS};
use gazestab::report;
use std::path::PathBuf;

use super::args::{positive_seconds, CameraArg, EvaluationRobotArgs};

/// Simulated seconds per run with `--quick`.
const QUICK_DURATION_S: f64 = 6.0;

/// Arguments of `gazestab paper`.
#[derive(Debug, clap::Args)]
pub struct PaperArgs {
    /// Output folder for report.md, the figures and results.json.
    #[arg(long, default_value = "out/paper")]
    pub out: PathBuf,
    /// Short runs (6 s simulated each) with the geometric camera, for a quick look and tests.
    #[arg(long)]
    pub quick: bool,
    /// The evaluation camera (default: rendered; geometric with --quick).
    #[arg(long, value_enum)]
    pub camera: Option<CameraArg>,
    /// Simulated seconds per run (default: each scenario's, 30 s for the paper's; 6 with --quick).
    #[arg(long, value_parser = positive_seconds)]
    pub duration: Option<f64>,
    /// The simulator: the built-in world or MuJoCo (a build with `--features mujoco`).
    #[arg(long, value_enum, default_value_t = super::mujoco::BackendArg::Builtin)]
    pub backend: super::mujoco::BackendArg,
    // The experiment on another head, or on ARMAR-III with other sensors.
    #[command(flatten)]
    pub robot: EvaluationRobotArgs,
}

impl PaperArgs {
    /// The command line that reproduces this run, for the report.
    fn command(&self) -> String {
        let mut c = String::from("gazestab paper");
        if self.quick {
            c.push_str(" --quick");
        }
        if let Some(cam) = self.camera {
            c.push_str(&format!(" --camera {cam}"));
        }
        if self.backend != super::mujoco::BackendArg::Builtin {
            c.push_str(&format!(" --backend {}", self.backend));
        }
        if let Some(d) = self.duration {
            c.push_str(&format!(" --duration {d}"));
        }
        if let Some(r) = &self.robot.head.name {
            c.push_str(&format!(" --robot {r}"));
        }
        if let Some(r) = &self.robot.resolution {
            c.push_str(&format!(" --resolution {r}"));
        }
        c
    }
}

/// Runs `gazestab paper`.
pub fn run(args: PaperArgs) -> Result<(), String> {
    let scenarios = PAPER_SCENARIOS
        .iter()
        .chain(EXTRA_SCENARIOS.iter())
        .map(|s| gazestab::sim::Scenario::load(s).map_err(|e| e.to_string()))
        .collect::<Result<Vec<_>, _>>()?;
    let robot = args.robot.load_for(&scenarios.iter().collect::<Vec<_>>())?;
    let camera = match args.camera {
        None if args.quick => CameraKind::Geometric,
        None => CameraKind::Rendered,
        Some(c) => c.into(),
    };
    let options = PaperOptions {
        duration_s: args.duration.or(args.quick.then_some(QUICK_DURATION_S)),
        camera,
        backend: args.backend.into(),
    };
    options.backend.check_available()?;
    if camera == CameraKind::Rendered {
        eprintln!("rendering every frame and computing Farnebäck flow: this takes minutes (--quick or --camera geometric for seconds)");
    }
    let bar = indicatif::ProgressBar::new(0);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "runs {pos}/{len} [{bar:40}] {elapsed}, about {eta} left",
        )
        .map_err(|e| e.to_string())?,
    );
    let results = paper::run_all(&robot, &options, |done, total| {
        bar.set_length(total as u64);
        bar.set_position(done as u64);
    })?;
    bar.finish_and_clear();
    for (sc, why) in &results.skipped {
        println!("skipped {sc} on robot {}: {why}", robot.name);
    }
    for w in &results.warnings {
        eprintln!("warning: {w}");
    }
    report::write(&results, &args.out, &args.command())?;
    println!("Stabilization index (deg/s), the paper's scenarios:\n");
    println!("{}", report::index_table(&results, &PAPER_SCENARIOS));
    println!("Beyond the paper:\n");
    println!("{}", report::index_table(&results, &EXTRA_SCENARIOS));
    for c in report::claims::evaluate(&results) {
        println!(
            "{} {} — {}",
            if c.holds { "[holds]" } else { "[FAILS]" },
            c.text,
            c.evidence
        );
    }
    println!(
        "\n{}; wrote {}",
        report::timing::BatchTiming::of(&results).line(),
        args.out.join("report.md").display()
    );
    Ok(())
}
