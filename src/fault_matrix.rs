//! The fault matrix (`gazestab faults`): every sensor fault in every scenario under
//! Reafference, against the fault-free run and against None.

use crate::control::{Method, Pathway};
use crate::experiment::{GeometricCamera, RunLog};
use crate::robot::Robot;
use crate::sim::faults::{FaultKind, ScheduledFault};
use crate::sim::Scenario;
use rayon::prelude::*;

/// One cell of the matrix.
#[derive(Debug, Clone)]
pub struct FaultRow {
    /// The fault injected.
    pub fault: FaultKind,
    /// The scenario.
    pub scenario: String,
    /// Largest excursion past a joint position limit (rad): must be 0.
    pub limit_violation_rad: f64,
    /// Control ticks with a NaN or infinite command: must be 0.
    pub nan_commands: usize,
    /// Index with the fault (deg/s).
    pub index_fault: f64,
    /// Index of the same run without the fault (deg/s).
    pub index_clean: f64,
    /// Index of None (deg/s): the fault must never make Reafference worse than this.
    pub index_none: f64,
    /// Index of Reafference without the faulty pathway for the whole run (deg/s): what the
    /// remaining modalities achieve (None for encoder faults: nothing works without them).
    pub index_remaining: f64,
    /// The controller reported the fault on its pathway during the fault window.
    pub detected: bool,
    /// Time from the fault's end until its pathway was trusted again (s).
    pub recovery_s: Option<f64>,
}

impl FaultRow {
    /// The matrix's pass criterion: no limit violation, no NaN command, not worse than None.
    pub fn passes(&self) -> bool {
        self.limit_violation_rad == 0.0
            && self.nan_commands == 0
            && self.index_fault <= self.index_none
    }
}

fn pathway_of(kind: FaultKind) -> Pathway {
    if kind.is_gyro() {
        Pathway::Gyro
    } else if kind.is_slip() {
        Pathway::Slip
    } else {
        Pathway::Encoders
    }
}

/// Runs the matrix: each scenario `duration_s` long, each fault from `start_s` for
/// `fault_s`, with the renderer-free camera, in the built-in world.
pub fn run(
    robot: &Robot,
    scenarios: &[&str],
    faults: &[FaultKind],
    duration_s: f64,
    start_s: f64,
    fault_s: f64,
) -> Result<Vec<FaultRow>, String> {
    run_on(
        crate::backend::BackendKind::Builtin,
        robot,
        scenarios,
        faults,
        duration_s,
        start_s,
        fault_s,
    )
}

/// [`run`] on the simulator `backend` (the built-in world or MuJoCo).
pub fn run_on(
    backend: crate::backend::BackendKind,
    robot: &Robot,
    scenarios: &[&str],
    faults: &[FaultKind],
    duration_s: f64,
    start_s: f64,
    fault_s: f64,
) -> Result<Vec<FaultRow>, String> {
    let run_with = |sc: &Scenario,
                    method: Method,
                    fault: Option<FaultKind>,
                    vor: bool,
                    okr: bool|
     -> Result<RunLog, String> {
        let mut sc = sc.clone();
        sc.duration_s = duration_s;
        if let Some(kind) = fault {
            sc.faults.push(ScheduledFault {
                kind,
                start_s,
                duration_s: fault_s,
            });
        }
        let config = crate::control::ControllerConfig {
            vor_enabled: vor,
            okr_enabled: okr,
            ..sc.controller
        };
        let camera = GeometricCamera::new(robot.intrinsics);
        crate::backend::run(backend, robot, &sc, method, config, camera, |_, _| {})
            .map_err(|e| format!("{} / {method}: {e}", sc.name))
    };
    let run_one = |sc: &Scenario, method: Method, fault: Option<FaultKind>| {
        run_with(sc, method, fault, true, true)
    };
    let loaded: Vec<Scenario> = scenarios
        .iter()
        .map(|s| Scenario::load(s).map_err(|e| e.to_string()))
        .collect::<Result<_, _>>()?;
    type Baseline = (RunLog, RunLog, RunLog, RunLog);
    let baselines: Vec<Baseline> = loaded
        .par_iter()
        .map(|sc| {
            Ok((
                run_one(sc, Method::Reafference, None)?,
                run_one(sc, Method::None, None)?,
                run_with(sc, Method::Reafference, None, false, true)?,
                run_with(sc, Method::Reafference, None, true, false)?,
            ))
        })
        .collect::<Result<_, String>>()?;
    let cells: Vec<(usize, FaultKind)> = (0..loaded.len())
        .flat_map(|i| faults.iter().map(move |&f| (i, f)))
        .collect();
    cells
        .par_iter()
        .map(|&(i, kind)| {
            let log = run_one(&loaded[i], Method::Reafference, Some(kind))?;
            let end = start_s + fault_s;
            let path = pathway_of(kind);
            let detected = log.fault_events.iter().any(|e| {
                e.pathway == path && e.raised && e.t >= start_s - 1e-9 && e.t <= end + 0.05
            });
            let recovery_s = log
                .fault_events
                .iter()
                .filter(|e| e.pathway == path && !e.raised && e.t >= end - 1e-9)
                .map(|e| e.t - end)
                .next();
            Ok(FaultRow {
                fault: kind,
                scenario: loaded[i].name.clone(),
                limit_violation_rad: log.summary.worst_limit_violation,
                nan_commands: log.non_finite_commands,
                index_fault: log.summary.stabilization_index_deg_s,
                index_clean: baselines[i].0.summary.stabilization_index_deg_s,
                index_none: baselines[i].1.summary.stabilization_index_deg_s,
                index_remaining: if kind.is_gyro() {
                    baselines[i].2.summary.stabilization_index_deg_s
                } else if kind.is_slip() {
                    baselines[i].3.summary.stabilization_index_deg_s
                } else {
                    baselines[i].1.summary.stabilization_index_deg_s
                },
                detected,
                recovery_s: if detected { recovery_s } else { None },
            })
        })
        .collect()
}

/// The matrix as a Markdown table.
pub fn table(rows: &[FaultRow]) -> String {
    let mut s = String::from("| fault | scenario | limit violations (rad) | NaN commands | index with fault | fault-free | remaining modalities | None | detected | recovery (s) | pass |\n|---|---|---|---|---|---|---|---|---|---|---|\n");
    for r in rows {
        s.push_str(&format!(
            "| {} | {} | {:.3} | {} | {:.3} | {:.3} | {:.3} | {:.3} | {} | {} | {} |\n",
            r.fault,
            r.scenario,
            r.limit_violation_rad,
            r.nan_commands,
            r.index_fault,
            r.index_clean,
            r.index_remaining,
            r.index_none,
            if r.detected { "yes" } else { "no" },
            r.recovery_s.map_or("-".into(), |v| format!("{v:.2}")),
            if r.passes() { "yes" } else { "NO" }
        ));
    }
    s
}
