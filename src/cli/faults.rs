//! `gazestab faults`: the fault matrix.

use gazestab::fault_matrix;
use gazestab::robot::Robot;
use gazestab::sim::faults::FaultKind;
use gazestab::sim::Scenario;

/// Arguments of `gazestab faults`.
#[derive(Debug, clap::Args)]
pub struct FaultsArgs {
    /// Seconds simulated per run (the fault starts at 30% of it and lasts 30%).
    #[arg(long, default_value_t = 12.0)]
    pub duration: f64,
    /// Only the three paper scenarios, 6 s runs.
    #[arg(long)]
    pub quick: bool,
    /// Print the rows as one JSON array.
    #[arg(long)]
    pub json: bool,
}

/// Runs `gazestab faults`.
pub fn run(args: FaultsArgs) -> Result<(), String> {
    let duration = if args.quick { 6.0 } else { args.duration };
    if !(duration.is_finite() && duration > 1.0) {
        return Err(format!("--duration {duration}: must be more than 1 s"));
    }
    let all: Vec<&str> = Scenario::builtin_names().collect();
    let scenarios: Vec<&str> = if args.quick {
        all.into_iter().take(3).collect()
    } else {
        all
    };
    // The built-in scenarios' robot (their `robot` key).
    let loaded = scenarios
        .iter()
        .map(|s| Scenario::load(s).map_err(|e| e.to_string()))
        .collect::<Result<Vec<_>, _>>()?;
    let robot: Robot = super::scenario_robot(None, &loaded.iter().collect::<Vec<_>>(), None)?;
    let rows = fault_matrix::run(
        &robot,
        &scenarios,
        &FaultKind::ALL,
        duration,
        0.3 * duration,
        0.3 * duration,
    )?;
    if args.json {
        let v: Vec<serde_json::Value> = rows
            .iter()
            .map(|r| {
                serde_json::json!({
                    "fault": r.fault.as_str(), "scenario": r.scenario,
                    "limit_violation_rad": r.limit_violation_rad, "nan_commands": r.nan_commands,
                    "index_fault_deg_s": r.index_fault, "index_fault_free_deg_s": r.index_clean,
                    "index_none_deg_s": r.index_none, "index_remaining_modalities_deg_s": r.index_remaining, "detected": r.detected,
                    "recovery_s": r.recovery_s, "pass": r.passes(),
                })
            })
            .collect();
        println!("{}", serde_json::Value::Array(v));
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
