//! `gazestab paper`: the paper's experiment (3 scenarios × 7 methods, plus ours) and two
//! scenarios beyond it, run in parallel, then the report.

use crate::control::Method;
use crate::experiment::{FrameRecorder, GeometricCamera, RunLog};
use crate::robot::Robot;
use crate::sim::Scenario;
use rayon::prelude::*;
use std::sync::atomic::{AtomicUsize, Ordering};

/// The paper's scenarios (Fig. 5–6), in its order.
pub const PAPER_SCENARIOS: [&str; 3] = ["self-robot", "external-robot", "external-target"];
/// Scenarios beyond the paper (the second table).
pub const EXTRA_SCENARIOS: [&str; 2] = ["gaze-shift", "combined"];

/// How the runs' frames are evaluated.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CameraKind {
    /// Exact image motion of a planar scene (no rendering).
    Geometric,
    /// Rendered frames, Farnebäck flow: the paper's measure.
    Rendered,
}

/// What to run.
#[derive(Debug, Clone)]
pub struct PaperOptions {
    /// Simulated seconds per run; `None` = each scenario's duration.
    pub duration_s: Option<f64>,
    /// The evaluation camera.
    pub camera: CameraKind,
    /// The simulator (built-in world or MuJoCo).
    pub backend: crate::backend::BackendKind,
}

/// Every run of the experiment.
#[derive(Debug, Clone)]
pub struct PaperResults {
    /// One log per (scenario, method), paper scenarios first.
    pub runs: Vec<RunLog>,
    /// Wall time of all the runs (s).
    pub wall_s: f64,
    /// Recorded evaluation-camera frames for animations: (scenario, method, frames).
    pub recordings: Vec<(String, Method, FrameRecorder)>,
    /// Scenarios not run on this robot and why (it lacks a joint or role they name).
    pub skipped: Vec<(String, String)>,
    /// Warnings about the scenarios on this robot, once per scenario (e.g. a fixation point
    /// off the TV).
    pub warnings: Vec<String>,
}

impl PaperResults {
    /// The run of `method` in `scenario`.
    pub fn run(&self, scenario: &str, method: Method) -> Option<&RunLog> {
        self.runs
            .iter()
            .find(|r| r.summary.scenario == scenario && r.summary.method == method)
    }

    /// The stabilization index of `method` in `scenario` (deg/s), NaN if absent.
    pub fn index(&self, scenario: &str, method: Method) -> f64 {
        self.run(scenario, method)
            .map_or(f64::NAN, |r| r.summary.stabilization_index_deg_s)
    }
}

/// Runs every (scenario, method) pair in parallel; `progress(done, total)` after each. A
/// scenario that names a joint or role `robot` lacks ([`Scenario::skip_reason`]) is skipped
/// and listed in [`PaperResults::skipped`].
pub fn run_all(
    robot: &Robot,
    options: &PaperOptions,
    progress: impl Fn(usize, usize) + Sync,
) -> Result<PaperResults, String> {
    let mut jobs: Vec<(Scenario, Method)> = Vec::new();
    let mut skipped = Vec::new();
    let mut warnings = Vec::new();
    for name in PAPER_SCENARIOS.iter().chain(EXTRA_SCENARIOS.iter()) {
        let mut sc = Scenario::load(name).map_err(|e| e.to_string())?;
        if let Some(d) = options.duration_s {
            sc.duration_s = d;
        }
        if let Some(why) = sc.skip_reason(robot) {
            skipped.push((sc.name.clone(), why));
            continue;
        }
        let layout = crate::sim::layout::Layout::of(robot, &sc).map_err(|e| e.to_string())?;
        warnings.extend(layout.warnings);
        for m in Method::ALL {
            jobs.push((sc.clone(), m));
        }
    }
    let total = jobs.len();
    let done = AtomicUsize::new(0);
    let start = std::time::Instant::now();
    type Job = (RunLog, Option<(String, Method, FrameRecorder)>);
    let runs: Result<Vec<Job>, String> = jobs
        .par_iter()
        .map(|(sc, m)| {
            let name = |e: &dyn std::fmt::Display| format!("{} / {m}: {e}", sc.name);
            let out = match options.camera {
                CameraKind::Geometric => {
                    let camera = GeometricCamera::new(robot.intrinsics);
                    let log = crate::backend::run(
                        options.backend,
                        robot,
                        sc,
                        *m,
                        sc.controller,
                        camera,
                        |_, _| {},
                    );
                    (log.map_err(|e| name(&e))?, None)
                }
                CameraKind::Rendered => {
                    let mut camera = crate::backend::rendered_camera(options.backend, robot, sc)
                        .map_err(|e| name(&e))?;
                    // Every scenario's (the gaze shift's first 8 s show its first shift).
                    let animate = matches!(m, Method::None | Method::Reafference);
                    if animate {
                        // 10 frames per second, quarter resolution, the first 8 seconds.
                        camera.recorder = Some(FrameRecorder {
                            every: 3,
                            until_s: 8.0,
                            downscale: 4,
                            frames: Vec::new(),
                        });
                    }
                    let log = crate::backend::run(
                        options.backend,
                        robot,
                        sc,
                        *m,
                        sc.controller,
                        &mut camera,
                        |_, _| {},
                    );
                    let log = log.map_err(|e| name(&e))?;
                    let rec = camera.recorder.take().map(|r| (sc.name.clone(), *m, r));
                    (log, rec)
                }
            };
            progress(done.fetch_add(1, Ordering::Relaxed) + 1, total);
            Ok(out)
        })
        .collect();
    let mut logs = Vec::new();
    let mut recordings = Vec::new();
    for (log, rec) in runs? {
        logs.push(log);
        recordings.extend(rec);
    }
    Ok(PaperResults {
        runs: logs,
        wall_s: start.elapsed().as_secs_f64(),
        recordings,
        skipped,
        warnings,
    })
}
