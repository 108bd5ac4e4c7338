//! The report of `gazestab paper`: tables, figures (PNG) and the claims checked against our
//! numbers, written as Markdown.

pub mod animation;
pub mod claims;
pub mod figures;
pub mod timing;

use crate::control::Method;
use crate::paper::{PaperResults, EXTRA_SCENARIOS, PAPER_SCENARIOS};
use std::fmt::Write as _;
use std::path::Path;

/// The methods of the tables: the paper's seven, then ours.
pub const TABLE_METHODS: [Method; 8] = Method::ALL;

/// A Markdown table of indices: one row per scenario, one column per method.
pub fn index_table(r: &PaperResults, scenarios: &[&str]) -> String {
    let mut s = String::from("| scenario |");
    for m in TABLE_METHODS {
        let _ = write!(s, " {m} |");
    }
    s.push_str("\n|---|");
    for _ in TABLE_METHODS {
        s.push_str("---|");
    }
    s.push('\n');
    for sc in scenarios {
        let _ = write!(s, "| {sc} |");
        for m in TABLE_METHODS {
            let _ = write!(s, " {:.3} |", r.index(sc, m));
        }
        s.push('\n');
    }
    s
}

fn fmt_json(v: &serde_json::Value) -> String {
    serde_json::to_string_pretty(v).unwrap_or_default()
}

/// Writes `report.md`, the figures and `results.json` into `dir`; returns the report text.
pub fn write(r: &PaperResults, dir: &Path, command: &str) -> Result<String, String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: cannot create: {e}", dir.display()))?;
    use Method::*;
    // Fig. 5: individual mechanisms; Fig. 6: combinations against the best individual.
    let groups: Vec<&str> = PAPER_SCENARIOS.to_vec();
    let fig5: Vec<Vec<f64>> = groups
        .iter()
        .map(|s| {
            [None, Ik, Vor, Okr]
                .iter()
                .map(|&m| r.index(s, m))
                .collect()
        })
        .collect();
    figures::bar_chart(
        &dir.join("fig5_individual.png"),
        "Fig. 5 — individual mechanisms",
        &groups,
        &["None", "IK", "VOR", "OKR"],
        &fig5,
        "stabilization index (deg/s)",
    )?;
    let fig6: Vec<Vec<f64>> = groups
        .iter()
        .map(|s| {
            let best = r.index(s, Ik).min(r.index(s, Vor)).min(r.index(s, Okr));
            vec![
                best,
                r.index(s, Sum),
                r.index(s, Mean),
                r.index(s, Reafference),
                r.index(s, ReafferenceFull),
            ]
        })
        .collect();
    figures::bar_chart(
        &dir.join("fig6_combinations.png"),
        "Fig. 6 — combinations",
        &groups,
        &[
            "best individual",
            "Sum",
            "Mean",
            "Reafference",
            "Reafference-full (ours)",
        ],
        &fig6,
        "stabilization index (deg/s)",
    )?;
    let mut fig78 = String::new();
    if let Some(run) = r.run("self-robot", Reafference) {
        let deg = 180.0 / std::f64::consts::PI;
        let pick = |f: &dyn Fn(&crate::experiment::TickRow) -> f64| -> Vec<(f64, f64)> {
            run.ticks
                .iter()
                .filter(|t| t.t > 0.5)
                .map(|t| (t.t, f(t) * deg))
                .collect()
        };
        let lim = run
            .ticks
            .iter()
            .flat_map(|t| [t.gyro.afference.z, t.slip.afference.u])
            .fold(0.0f64, |a, v| a.max(v.abs()))
            * deg;
        let range = Some((-lim, lim));
        figures::time_series(
            &dir.join("fig7_gyro_self_robot.png"),
            "Fig. 7 — gyro yaw rate, Self Robot, Reafference",
            &[
                ("afference", pick(&|t| t.gyro.afference.z)),
                ("reafference", pick(&|t| t.gyro.reafference.z)),
                ("exafference", pick(&|t| t.gyro.exafference.z)),
            ],
            "deg/s",
            range,
        )?;
        figures::time_series(
            &dir.join("fig8_slip_self_robot.png"),
            "Fig. 8 — horizontal retinal slip, Self Robot, Reafference",
            &[
                ("afference", pick(&|t| t.slip.afference.u)),
                ("reafference", pick(&|t| t.slip.reafference.u)),
                ("exafference", pick(&|t| t.slip.exafference.u)),
            ],
            "deg/s",
            range,
        )?;
        fig78 =
            "![Fig. 7](fig7_gyro_self_robot.png)\n\n![Fig. 8](fig8_slip_self_robot.png)\n".into();
    }

    let mut gifs = String::new();
    for sc in PAPER_SCENARIOS.iter().chain(EXTRA_SCENARIOS.iter()) {
        let find = |m: Method| {
            r.recordings
                .iter()
                .find(|x| x.0 == *sc && x.1 == m)
                .map(|x| &x.2)
        };
        if let (Some(a), Some(b)) = (find(None), find(Reafference)) {
            let name = format!("video_{sc}.gif");
            animation::side_by_side_gif(&dir.join(&name), a, b, 10)?;
            let _ = writeln!(gifs, "- `{sc}`: ![{sc}]({name})");
        }
    }
    if gifs.is_empty() {
        gifs = "No animations: this run used the geometric (renderer-free) camera.\n".into();
    }
    let claims = claims::evaluate(r);
    let metric = r
        .runs
        .first()
        .and_then(|x| x.parameters["metric"].as_str().map(String::from))
        .unwrap_or_default();
    let robot = match r
        .runs
        .first()
        .and_then(|x| x.parameters["robot"].as_str())
        .unwrap_or("armar3")
    {
        "armar3" => "ARMAR-III".to_string(),
        other => format!("`{other}`"),
    };
    let timing = timing::BatchTiming::of(r);
    let mut md = String::new();
    let _ = writeln!(
        md,
        "# gazestab — reproduction of Habra et al., Fig. 5–8, on the simulated {robot}\n"
    );
    let _ = writeln!(
        md,
        "Command: `{command}`. {} runs in {:.1} s of wall time. Evaluation: {metric}.\n",
        r.runs.len(),
        r.wall_s
    );
    for (sc, why) in &r.skipped {
        let _ = writeln!(md, "Skipped `{sc}` on {robot}: {why}.\n");
    }
    for w in &r.warnings {
        let _ = writeln!(md, "Warning: {w}\n");
    }
    let _ = writeln!(md, "Stabilization index (eq. 9): mean over the run of the RMS image speed over the centred window of half the width and height, in deg/s. Lower is better. `reafference-full` is ours, not the paper's.\n");
    let _ = writeln!(
        md,
        "## The paper's scenarios (Fig. 5 and Fig. 6)\n\n{}",
        index_table(r, &PAPER_SCENARIOS)
    );
    let _ = writeln!(
        md,
        "![Fig. 5](fig5_individual.png)\n\n![Fig. 6](fig6_combinations.png)\n"
    );
    let _ = writeln!(
        md,
        "## Beyond the paper\n\n{}",
        index_table(r, &EXTRA_SCENARIOS)
    );
    let _ = writeln!(
        md,
        "## Reafference in Self Robot (Fig. 7 and Fig. 8)\n\n{fig78}"
    );
    let _ = writeln!(md, "## The evaluation camera, None (left) beside Reafference (right)\n\nThe first 8 s at 10 frames/s, quarter resolution (the paper's accompanying video).\n\n{gifs}");
    let _ = writeln!(md, "## The paper's claims against our numbers\n");
    let _ = writeln!(md, "\"≈\" means within {:.0}%.\n", claims::SIMILAR * 100.0);
    for c in &claims {
        let _ = writeln!(
            md,
            "- **{}** {} — {}",
            if c.holds {
                "Borne out."
            } else {
                "Not borne out."
            },
            c.text,
            c.evidence
        );
    }
    let er_reaf = r.index("external-robot", Reafference);
    let er_full = r.index("external-robot", ReafferenceFull);
    let er_vor = r.index("external-robot", Vor);
    if er_reaf > er_vor * (1.0 + claims::SIMILAR) {
        let _ = writeln!(
            md,
            "\n**Finding (External Robot).** Reafference gives {er_reaf:.3} deg/s where VOR alone gives {er_vor:.3}. The forward model takes the encoders as input (the paper's choice), so the unmeasured platform rotation is missing from both predictions and appears in both exafferences. The VOR compensates it; the OKR, whose prediction includes the eye motion the VOR just made, sees the platform's image motion again and compensates it a second time, with gain k_okr. Our `reafference-full`, which also subtracts from the slip the image motion that the gyro's exafference explains (averaged over the slip's two frames, as the slip measured it, and weighed by its estimated signal share, as is each reflex's input), gives {er_full:.3} deg/s. Whether the paper's robot avoided this (for example because its slip was too slow and noisy for the OKR to act) the paper does not let us tell."
        );
    }
    let er_sum = r.index("external-robot", Sum);
    let (er_best, best_method) = claims::best_individual(r, "external-robot");
    let er_best_name = best_method.as_str().to_uppercase();
    if !(er_sum > er_best && er_sum > er_reaf) {
        let versus_best = if er_sum > er_best {
            format!(
                "worse than the best individual mechanism, {er_best_name} ({er_best:.3}), by {:.0}%",
                100.0 * (er_sum / er_best - 1.0)
            )
        } else {
            format!("better than the best individual mechanism, {er_best_name} ({er_best:.3})")
        };
        let versus_reaf = if er_sum <= er_reaf {
            format!(", and better than Reafference ({er_reaf:.3}), which fails here for its own reason (above)")
        } else {
            String::new()
        };
        let _ = writeln!(
            md,
            "\n**Finding (External Robot, Sum).** Sum gives {er_sum:.3} deg/s: {versus_best}{versus_reaf}. The IK has nothing to add in this scenario (it sees the encoders, and the platform's rotation is not among them), so Sum is VOR + OKR, and the OKR acts on the slip that the VOR leaves: a feedback on a residual, which cannot double the VOR's compensation the way the IK's feed-forward does in Self Robot. A large over-compensation would need an OKR that also reacts to the rotation the VOR has already cancelled, as Reafference's does."
        );
    }
    let _ = writeln!(md, "\n## Where the time went\n\n{}", timing.markdown());
    let _ = writeln!(
        md,
        "\n## Simulation parameters (the same for every method)\n"
    );
    if let Some(run) = r.run("self-robot", None) {
        let p = &run.parameters;
        let _ = writeln!(
            md,
            "Sensors:\n\n```json\n{}\n```\n",
            fmt_json(&p["sensors"])
        );
        let _ = writeln!(
            md,
            "Controller (per scenario; `gaze-shift` sets `kp`):\n\n```json\n{}\n```\n",
            fmt_json(&p["controller"])
        );
        let _ = writeln!(
            md,
            "Image processing (eq. 9's flow and the OKR's slip):\n\n```json\n{}\n```\n",
            fmt_json(&p["vision"])
        );
        let _ = writeln!(
            md,
            "Camera: `{}`. Robot: `{}`. Simulator backend: `{}`. Version {}.\n",
            p["camera"], p["robot"], p["backend"], p["version"]
        );
    }
    for sc in PAPER_SCENARIOS.iter().chain(EXTRA_SCENARIOS.iter()) {
        if let Some(run) = r.run(sc, Method::None) {
            let s = &run.parameters["scenario"];
            let _ = writeln!(md, "- `{sc}`: {} — {} s, seed {}, control {} Hz, servo τ {} s; perturbations {}; target {}; gaze shifts {}.", s["description"].as_str().unwrap_or(""), s["duration_s"], s["seed"], s["control_rate_hz"], s["servo_tau_s"], s["perturbations"], s["target"], s["gaze_shifts"]);
        }
    }
    std::fs::write(dir.join("report.md"), &md)
        .map_err(|e| format!("{}: cannot write: {e}", dir.join("report.md").display()))?;
    let results: Vec<serde_json::Value> = r.runs.iter().map(|x| x.summary_json()).collect();
    let json = serde_json::json!({ "wall_s": r.wall_s, "timing": timing.to_json(), "runs": results, "claims": claims.iter().map(|c| serde_json::json!({"claim": c.text, "holds": c.holds, "evidence": c.evidence})).collect::<Vec<_>>() });
    std::fs::write(dir.join("results.json"), fmt_json(&json) + "\n")
        .map_err(|e| format!("{}: cannot write: {e}", dir.display()))?;
    Ok(md)
}
