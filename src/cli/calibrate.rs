//! `gazestab calibrate`: the forward model's sensor parameters estimated from a recording of
//! the robot moving itself (a `gazestab run` directory), and the calibrated head
//! configuration; `--simulate` runs the whole loop on the `miscalibrated` scenario.
//! `gazestab miscalibration-cost`: what each sensor error costs the Reafference index.

use gazestab::calibration::{self as cal, Comparison, CostRow};
use gazestab::control::Method;
use gazestab::robot::Robot;
use gazestab::sim::Scenario;
use gazestab_core::calibration::pipeline::{calibrate, Calibration, Options};
use std::fmt::Write as _;
use std::path::PathBuf;

use super::args::{positive_seconds, MethodArg};

/// Arguments of `gazestab calibrate`.
#[derive(Debug, clap::Args)]
pub struct CalibrateArgs {
    /// A `gazestab run` output directory (timeseries.csv, gyro.csv, slip.csv, summary.json)
    /// of the robot moving itself, e.g. with a `gazestab calibration-motion` trajectory.
    #[arg(required_unless_present = "simulate")]
    pub recording: Option<PathBuf>,
    /// The head configuration the recording's controller was given (built-in name or path);
    /// default: the recording's robot when it is built in.
    #[arg(long)]
    pub robot: Option<String>,
    /// Where to write the calibrated head configuration (with `--simulate`: the output
    /// directory); default RECORDING/head.toml (with `--simulate`: out/calibrate).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Run the whole loop in simulation: record the calibration motion on `--scenario` (its
    /// [miscalibration] applied), calibrate, rerun with the true, nominal and calibrated heads
    /// (geometric camera).
    #[arg(long, conflicts_with = "recording")]
    pub simulate: bool,
    /// The scenario of `--simulate`.
    #[arg(long, default_value = "miscalibrated")]
    pub scenario: String,
    /// Length of the calibration motion recorded by `--simulate` (s).
    #[arg(long, default_value_t = 20.0, value_parser = positive_seconds)]
    pub motion_duration: f64,
    /// Length of the reruns of `--simulate` (s); default the scenario's.
    #[arg(long, value_parser = positive_seconds)]
    pub duration: Option<f64>,
    /// The method of the reruns.
    #[arg(long, value_enum, default_value_t = MethodArg(Method::Reafference))]
    pub method: MethodArg,
}

/// The parameter table and the rest of the report of one calibration.
pub fn report(c: &Calibration) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "| parameter | estimate | σ | determined | note |\n|---|---|---|---|---|"
    );
    for p in &c.parameters {
        let _ = writeln!(
            s,
            "| {} | {:.6} {} | {:.2e} | {} | {} |",
            p.name,
            p.estimate.value,
            p.unit,
            p.estimate.std,
            if p.determined { "yes" } else { "**no**" },
            p.note
        );
    }
    let _ = writeln!(
        s,
        "\nResiduals (RMS, rad/s): gyro {:.5} before → {:.5} after; slip {:.5} before → {:.5} after.",
        c.gyro_residual_before, c.gyro_residual_after, c.slip_residual_before, c.slip_residual_after
    );
    let _ = writeln!(
        s,
        "Explained variance: gyro {:.1} %, slip {:.1} %. Condition numbers: gyro fit {:.3e}, rotation {:.3e}. Samples used: {} gyro, {} slip.",
        100.0 * c.gyro_explained,
        100.0 * c.slip_explained,
        c.gyro_condition,
        c.rotation_condition,
        c.used_samples.0,
        c.used_samples.1
    );
    let not: Vec<&str> = c
        .parameters
        .iter()
        .filter(|p| !p.determined)
        .map(|p| p.name.as_str())
        .collect();
    if !not.is_empty() {
        let _ = writeln!(
            s,
            "Not excited by this motion (left nominal, not guessed): {}.",
            not.join(", ")
        );
    } else {
        let _ = writeln!(s, "Every parameter was determined.");
    }
    for n in &c.notes {
        let _ = writeln!(s, "Note: {n}");
    }
    s
}

fn comparison_table(rows: &[Comparison]) -> String {
    let mut s = String::from(
        "| parameter | truth | estimate ± σ | error | target |\n|---|---|---|---|---|\n",
    );
    for r in rows {
        let est = if r.determined {
            format!("{:.5} ± {:.1e}", r.estimate, r.std)
        } else {
            "not determined".into()
        };
        let target = r.target.map_or(String::new(), |t| {
            let met = r.determined && r.error <= t;
            format!("{t} ({})", if met { "met" } else { "missed" })
        });
        let _ = writeln!(
            s,
            "| {} | {:.5} {} | {est} | {:.2e} | {target} |",
            r.name, r.truth, r.unit, r.error
        );
    }
    s
}

/// The cost table.
pub fn cost_table(rows: &[CostRow]) -> String {
    let base = rows.first().map_or(f64::NAN, |r| r.index_deg_s);
    let mut s = String::from("| sensor error | index (deg/s) | cost |\n|---|---|---|\n");
    for r in rows {
        let _ = writeln!(
            s,
            "| {} | {:.3} | {:+.1} % |",
            r.error,
            r.index_deg_s,
            100.0 * (r.index_deg_s / base - 1.0)
        );
    }
    s
}

/// Runs `gazestab calibrate`.
pub fn run(a: CalibrateArgs) -> Result<(), String> {
    let MethodArg(method) = a.method;
    if a.simulate {
        let scenario = Scenario::load(&a.scenario).map_err(|e| e.to_string())?;
        let source = a.robot.clone().unwrap_or_else(|| scenario.robot.clone());
        let robot = Robot::load(&source).map_err(|e| e.to_string())?;
        let out = a.out.unwrap_or_else(|| PathBuf::from("out/calibrate"));
        let run_s = a.duration.unwrap_or(scenario.duration_s);
        let r = cal::simulate(
            &source,
            &robot,
            &scenario,
            a.motion_duration,
            run_s,
            method,
            &out,
        )?;
        let mut md = format!(
            "# Calibration in simulation: {} on {}\n\nRecording: {:.0} s of the calibration motion (method none) in `{}` with its [miscalibration]; geometric camera.\n\n",
            scenario.name,
            robot.name,
            a.motion_duration,
            scenario.name
        );
        md += &report(&r.calibration);
        md += "\n## Estimates against the truth\n\n";
        md += &comparison_table(&r.comparisons);
        let within = (r.index_calibrated - r.index_true) / r.index_true;
        let _ = write!(
            md,
            "\n## {} index of {} ({:.0} s, geometric camera)\n\n| controller head | index (deg/s) |\n|---|---|\n| true configuration | {:.3} |\n| nominal (wrong) | {:.3} |\n| calibrated | {:.3} |\n\nCalibrated vs true: {:+.1} % (target within 10 %: {}).\n",
            method,
            scenario.name,
            run_s,
            r.index_true,
            r.index_wrong,
            r.index_calibrated,
            100.0 * within,
            if within.abs() <= 0.10 { "met" } else { "missed" }
        );
        let rp = out.join("report.md");
        std::fs::write(&rp, &md).map_err(|e| format!("{}: cannot write: {e}", rp.display()))?;
        println!(
            "{md}\nwrote {}, {} and the recording in {}",
            r.head_path.display(),
            rp.display(),
            r.recording_dir.display()
        );
        return Ok(());
    }
    let dir = a
        .recording
        .ok_or("give RECORDING (a `gazestab run` directory) or --simulate")?;
    let source = match &a.robot {
        Some(r) => r.clone(),
        None => {
            let sj = dir.join("summary.json");
            let text = std::fs::read_to_string(&sj)
                .map_err(|e| format!("{}: cannot read: {e}", sj.display()))?;
            let v: serde_json::Value = serde_json::from_str(&text)
                .map_err(|e| format!("{}: not JSON: {e}", sj.display()))?;
            let name = v["parameters"]["robot"]
                .as_str()
                .unwrap_or_default()
                .to_string();
            if !gazestab::robot::builtin_names().any(|b| b == name) {
                return Err(format!(
                    "{}: the recording's robot '{name}' is not built in: give --robot with its head configuration",
                    sj.display()
                ));
            }
            name
        }
    };
    let robot = Robot::load(&source).map_err(|e| e.to_string())?;
    let (rec, info) = cal::read_recording(&dir, &robot)?;
    if let Some(r) = &info.robot {
        if r != &robot.name {
            eprintln!(
                "warning: the recording was made with robot '{r}', calibrating with '{}'",
                robot.name
            );
        }
    }
    let c = calibrate(&robot, &rec, &Options::default())
        .map_err(|e| format!("{}: {e}", dir.display()))?;
    let out = a.out.unwrap_or_else(|| dir.join("head.toml"));
    let out_dir = out.parent().map(PathBuf::from).unwrap_or_default();
    let out_dir = if out_dir.as_os_str().is_empty() {
        PathBuf::from(".")
    } else {
        out_dir
    };
    std::fs::create_dir_all(&out_dir)
        .map_err(|e| format!("{}: cannot create: {e}", out_dir.display()))?;
    let (toml, urdf) = cal::calibrated_head(
        &source,
        &robot,
        &c.calibration,
        info.fx_px,
        info.fy_px,
        &out_dir,
    )?;
    if let Some((p, text)) = urdf {
        std::fs::write(&p, text).map_err(|e| format!("{}: cannot write: {e}", p.display()))?;
    }
    std::fs::write(&out, toml).map_err(|e| format!("{}: cannot write: {e}", out.display()))?;
    println!("{}\nwrote {}", report(&c), out.display());
    Ok(())
}

/// Arguments of `gazestab miscalibration-cost`.
#[derive(Debug, clap::Args)]
pub struct CostArgs {
    /// The scenario whose [miscalibration] is costed.
    #[arg(long, default_value = "miscalibrated")]
    pub scenario: String,
    /// Robot (default: the scenario's).
    #[arg(long)]
    pub robot: Option<String>,
    /// Simulated seconds per run (default: the scenario's).
    #[arg(long, value_parser = positive_seconds)]
    pub duration: Option<f64>,
    /// The method.
    #[arg(long, value_enum, default_value_t = MethodArg(Method::Reafference))]
    pub method: MethodArg,
}

/// Runs `gazestab miscalibration-cost`.
pub fn run_cost(a: CostArgs) -> Result<(), String> {
    let mut scenario = Scenario::load(&a.scenario).map_err(|e| e.to_string())?;
    if let Some(d) = a.duration {
        scenario.duration_s = d;
    }
    let robot =
        Robot::load(a.robot.as_deref().unwrap_or(&scenario.robot)).map_err(|e| e.to_string())?;
    let rows = cal::miscalibration_cost(&robot, &scenario, a.method.0)?;
    println!(
        "{} index of {} on {} ({:.0} s, geometric camera: exact image motion of the TV plane), each sensor error alone and all together; the controller given the nominal head:\n\n{}",
        a.method.0,
        scenario.name,
        robot.name,
        scenario.duration_s,
        cost_table(&rows)
    );
    Ok(())
}
