//! `gazestab faults`: the fault matrix.

use gazestab::fault_matrix::{self, FaultRow};
use gazestab::robot::Robot;
use gazestab::sim::faults::FaultKind;
use gazestab::sim::Scenario;

/// Arguments of `gazestab faults`.
#[derive(Debug, clap::Args)]
pub struct FaultsArgs {
    /// Seconds simulated per run (the fault starts at 30% of it and lasts 30%).
    #[arg(long, default_value_t = 12.0, value_parser = super::args::positive_seconds)]
    pub duration: f64,
    /// Only the three paper scenarios, 6 s runs.
    #[arg(long)]
    pub quick: bool,
    /// Print the rows as one JSON array.
    #[arg(long)]
    pub json: bool,
    /// The simulator: the built-in world or MuJoCo (a build with `--features mujoco`).
    #[arg(long, value_enum, default_value_t = super::mujoco::BackendArg::Builtin)]
    pub backend: super::mujoco::BackendArg,
}

/// One row of `--json`. The fields are in alphabetical order: the order of the keys that
/// the output had when it was built as a `serde_json::Value` (whose maps sort their keys).
#[derive(serde::Serialize)]
struct RowJson<'a> {
    detected: bool,
    fault: &'static str,
    index_fault_deg_s: f64,
    index_fault_free_deg_s: f64,
    index_none_deg_s: f64,
    index_remaining_modalities_deg_s: f64,
    limit_violation_rad: f64,
    nan_commands: usize,
    pass: bool,
    recovery_s: Option<f64>,
    scenario: &'a str,
}

impl<'a> RowJson<'a> {
    /// The JSON of a row.
    fn of(r: &'a FaultRow) -> RowJson<'a> {
        RowJson {
            detected: r.detected,
            fault: r.fault.as_str(),
            index_fault_deg_s: r.index_fault,
            index_fault_free_deg_s: r.index_clean,
            index_none_deg_s: r.index_none,
            index_remaining_modalities_deg_s: r.index_remaining,
            limit_violation_rad: r.limit_violation_rad,
            nan_commands: r.nan_commands,
            pass: r.passes(),
            recovery_s: r.recovery_s,
            scenario: &r.scenario,
        }
    }
}

/// Runs `gazestab faults`.
pub fn run(args: FaultsArgs) -> Result<(), String> {
    let duration = if args.quick { 6.0 } else { args.duration };
    if duration <= 1.0 {
        return Err(format!("--duration {duration}: must be more than 1 s"));
    }
    let all: Vec<&str> = Scenario::builtin_names().collect();
    let mut scenarios: Vec<&str> = if args.quick {
        all.into_iter().take(3).collect()
    } else {
        all
    };
    let backend = gazestab::backend::BackendKind::from(args.backend);
    if backend == gazestab::backend::BackendKind::Mujoco {
        // Scenarios MuJoCo cannot run as described are left out, and said so.
        scenarios.retain(|name| {
            let why = Scenario::load(name)
                .ok()
                .and_then(|s| gazestab::backend::unsupported_on_mujoco(&s));
            if let Some(why) = &why {
                eprintln!("faults: skipping {name}: {why}");
            }
            why.is_none()
        });
    }
    // The built-in scenarios' robot (their `robot` key).
    let loaded = scenarios
        .iter()
        .map(|s| Scenario::load(s).map_err(|e| e.to_string()))
        .collect::<Result<Vec<_>, _>>()?;
    let robot: Robot =
        super::args::RobotArg { name: None }.load_for(&loaded.iter().collect::<Vec<_>>())?;
    backend.check_available()?;
    let rows = fault_matrix::run_on(
        backend,
        &robot,
        &scenarios,
        &FaultKind::ALL,
        duration,
        0.3 * duration,
        0.3 * duration,
    )?;
    if args.json {
        let v: Vec<RowJson<'_>> = rows.iter().map(RowJson::of).collect();
        println!("{}", serde_json::to_string(&v).map_err(|e| e.to_string())?);
    } else {
        println!(
            "Fault matrix under Reafference ({duration} s runs, fault from {:.1} s for {:.1} s):\n",
            0.3 * duration,
            0.3 * duration
        );
        print!("{}", fault_matrix::table(&rows));
        let failed = rows.iter().filter(|r| !r.passes()).count();
        println!("\n{} of {} cells pass", rows.len() - failed, rows.len());
    }
    Ok(())
}
