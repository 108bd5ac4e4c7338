//! `gazestab paper --quick` end to end: the report's structure, its figures, and the one
//! claim asserted rather than reported: Reafference beats None in every scenario.

use std::process::Command;

#[test]
fn paper_quick_writes_a_complete_report() {
    let dir = std::env::temp_dir().join(format!("gazestab-paper-{}", std::process::id()));
    let out = Command::new(env!("CARGO_BIN_EXE_gazestab"))
        .args(["paper", "--quick", "--out"])
        .arg(&dir)
        .output()
        .expect("run gazestab paper");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("| self-robot |"), "{stdout}");
    let report = std::fs::read_to_string(dir.join("report.md")).unwrap();
    for section in [
        "## The paper's scenarios (Fig. 5 and Fig. 6)",
        "## Beyond the paper",
        "## Reafference in Self Robot (Fig. 7 and Fig. 8)",
        "## The paper's claims against our numbers",
        "## Simulation parameters",
        "| external-target |",
        "| gaze-shift |",
        "| combined |",
    ] {
        assert!(report.contains(section), "report lacks '{section}'");
    }
    assert!(report.contains("Borne out.") || report.contains("Not borne out."));
    for fig in [
        "fig5_individual.png",
        "fig6_combinations.png",
        "fig7_gyro_self_robot.png",
        "fig8_slip_self_robot.png",
    ] {
        let bytes = std::fs::read(dir.join(fig)).unwrap_or_else(|_| panic!("{fig} missing"));
        assert!(bytes.starts_with(b"\x89PNG"), "{fig} is not a PNG");
        assert!(bytes.len() > 10_000, "{fig} looks empty");
    }
    let results: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("results.json")).unwrap()).unwrap();
    let runs = results["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 5 * 8);
    let index = |sc: &str, m: &str| -> f64 {
        runs.iter()
            .find(|r| r["scenario"] == sc && r["method"] == m)
            .and_then(|r| r["stabilization_index_deg_s"].as_f64())
            .unwrap_or_else(|| panic!("no index for {sc}/{m}"))
    };
    for sc in [
        "self-robot",
        "external-robot",
        "external-target",
        "gaze-shift",
        "combined",
    ] {
        let (none, reaf) = (index(sc, "none"), index(sc, "reafference"));
        assert!(
            reaf < none,
            "{sc}: reafference {reaf} should beat none {none}"
        );
    }
    std::fs::remove_dir_all(&dir).ok();
}
