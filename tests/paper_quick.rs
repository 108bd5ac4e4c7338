//! `gazestab paper --quick` end to end: the report's structure, its figures, and the one
//! claim asserted rather than reported: Reafference beats None in every scenario.

use std::ffi::OsStr;
use std::process::{Command, Output};

/// `gazestab ARGS…`, run to its end.
fn gazestab<S: AsRef<OsStr>>(args: &[S]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_gazestab"))
        .args(args)
        .output()
        .expect("run gazestab")
}

/// `gazestab ARGS…`, which must succeed.
fn gazestab_ok<S: AsRef<OsStr>>(args: &[S]) -> Output {
    let out = gazestab(args);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

#[test]
fn paper_quick_writes_a_complete_report() {
    let dir = std::env::temp_dir().join(format!("gazestab-paper-{}", std::process::id()));
    let out = gazestab_ok(&[
        OsStr::new("paper"),
        "--quick".as_ref(),
        "--out".as_ref(),
        dir.as_os_str(),
    ]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("| self-robot |"), "{stdout}");
    let report = std::fs::read_to_string(dir.join("report.md")).unwrap();
    for section in [
        "## The paper's scenarios (Fig. 5 and Fig. 6)",
        "## Beyond the paper",
        "## Reafference in Self Robot (Fig. 7 and Fig. 8)",
        "## The paper's claims against our numbers",
        "## Simulation parameters",
        "## Where the time went",
        "| eq. 9's flow and the slip |",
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
    // The batch's timing adds up its runs'.
    let timing = &results["timing"];
    let frames: u64 = runs.iter().map(|r| r["frames"].as_u64().unwrap()).sum();
    assert_eq!(timing["frames"].as_u64(), Some(frames));
    let thread_s: f64 = runs
        .iter()
        .map(|r| r["timing"]["wall_s"].as_f64().unwrap())
        .sum();
    assert!((timing["thread_s"].as_f64().unwrap() - thread_s).abs() < 1e-9);
    assert!(thread_s > 0.0);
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

/// `--robot`: the experiment on another head configuration (here ARMAR-III's with a 320×240
/// camera); a missing one is an error naming it.
#[test]
fn paper_runs_on_another_robot_and_names_a_missing_one() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("robots/armar3");
    let dir = std::env::temp_dir().join(format!("gazestab-paper-robot-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::copy(root.join("armar3.urdf"), dir.join("armar3.urdf")).unwrap();
    let head = std::fs::read_to_string(root.join("head.toml")).unwrap();
    let head = head
        .replace("name = \"armar3\"", "name = \"armar3-qvga\"")
        .replace("width = 640", "width = 320")
        .replace("height = 480", "height = 240");
    assert!(head.contains("width = 320") && head.contains("armar3-qvga"));
    std::fs::write(dir.join("head.toml"), &head).unwrap();
    let out_dir = dir.join("out");
    let head_path = dir.join("head.toml");
    gazestab_ok(&[
        OsStr::new("paper"),
        "--quick".as_ref(),
        "--duration".as_ref(),
        "2".as_ref(),
        "--robot".as_ref(),
        head_path.as_os_str(),
        "--out".as_ref(),
        out_dir.as_os_str(),
    ]);
    let report = std::fs::read_to_string(out_dir.join("report.md")).unwrap();
    assert!(
        report.contains("on the simulated `armar3-qvga`"),
        "{report}"
    );
    assert!(report.contains("--robot "), "the command is reproducible");
    let results: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out_dir.join("results.json")).unwrap())
            .unwrap();
    let run = &results["runs"][0];
    assert_eq!(run["parameters"]["camera"]["width"], 320);
    assert_eq!(run["parameters"]["robot"], "armar3-qvga");

    for (arg, says) in [
        ("320x200", "aspect ratio"),
        ("320", "WIDTHxHEIGHT"),
        ("8x6", "32 to 16384"),
    ] {
        let bad = gazestab(&["paper", "--quick", "--resolution", arg]);
        let err = String::from_utf8_lossy(&bad.stderr);
        assert!(!bad.status.success());
        assert!(
            err.contains(&format!("--resolution {arg}")) && err.contains(says),
            "{err}"
        );
    }
    let bad = gazestab(&["paper", "--quick", "--robot", "no/such/head.toml"]);
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("no/such/head.toml"));
    std::fs::remove_dir_all(&dir).ok();
}
