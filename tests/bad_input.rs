//! Bad input end to end: each case exits non-zero with an error that names what and where,
//! never an abort, a panic or a hang.

use std::process::{Command, Output};
use std::time::{Duration, Instant};

fn gazestab(args: &[&str]) -> (Output, Duration) {
    let t = Instant::now();
    let out = Command::new(env!("CARGO_BIN_EXE_gazestab"))
        .args(args)
        .current_dir(std::env::temp_dir())
        .output()
        .expect("run gazestab");
    (out, t.elapsed())
}

/// Asserts a clean failure (exit code 1 or 2, no panic, no signal) whose message holds `parts`.
fn fails_cleanly(args: &[&str], parts: &[&str]) {
    let (out, _) = gazestab(args);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        matches!(out.status.code(), Some(1 | 2)),
        "{args:?}: status {:?}, stderr:\n{stderr}",
        out.status
    );
    assert!(!stderr.contains("panicked"), "{args:?}: {stderr}");
    for p in parts {
        assert!(stderr.contains(p), "{args:?}: '{stderr}' lacks '{p}'");
    }
}

fn temp_dir(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("gazestab-bad-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn a_huge_png_is_refused_from_its_header() {
    let dir = temp_dir("png");
    let big = dir.join("big.png");
    // A valid header claiming 20000 × 20000 pixels, in a few dozen bytes.
    std::fs::write(
        &big,
        gazestab::flow::synthetic::png_claiming(20_000, 20_000),
    )
    .unwrap();
    let b = big.to_str().unwrap();
    fails_cleanly(&["flow", b, b], &["big.png", "20000×20000"]);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_deeply_nested_urdf_is_refused_before_parsing() {
    let dir = temp_dir("urdf");
    let head = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("robots/armar3/head.toml"),
    )
    .unwrap();
    // The built-in head configuration, pointing at a URDF nested 1.4 million levels deep.
    let head = head.replace("armar3.urdf", "deep.urdf");
    std::fs::write(dir.join("head.toml"), head).unwrap();
    let deep = format!("<robot name=\"deep\">{}", "<a>".repeat(1_400_000));
    std::fs::write(dir.join("deep.urdf"), deep).unwrap();
    let h = dir.join("head.toml");
    let (out, took) = gazestab(&["inspect", "--robot", h.to_str().unwrap()]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("deep.urdf") && stderr.contains("more than 64 levels"),
        "{stderr}"
    );
    assert!(took < Duration::from_secs(10), "took {took:?}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_urdf_given_as_robot_points_to_init_head() {
    let urdf = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("robots/armar3/armar3.urdf");
    fails_cleanly(
        &["inspect", "--robot", urdf.to_str().unwrap()],
        &[
            "armar3.urdf",
            "head configuration (TOML) was expected",
            "gazestab init-head",
        ],
    );
}

#[test]
fn numeric_arguments_are_bounded() {
    // A duration the scenario file would refuse is refused on the command line too (it used to
    // abort allocating the log for 10⁹ s of ticks).
    fails_cleanly(
        &["run", "--scenario", "self-robot", "--duration", "1e9"],
        &["--duration", "at most 86400 s"],
    );
    for d in ["0", "-1", "nan", "inf", "x"] {
        fails_cleanly(
            &["paper", "--quick", &format!("--duration={d}")],
            &["--duration"],
        );
    }
    fails_cleanly(
        &[
            "sim",
            "--ros2",
            "--scenario",
            "self-robot",
            "--wait",
            "1e12",
        ],
        &["--wait"],
    );
    fails_cleanly(
        &["run", "--scenario", "self-robot", "--seed=-3"],
        &["--seed"],
    );
    fails_cleanly(&["ros2", "--domain-id", "70000"], &["--domain-id"]);
    fails_cleanly(
        &["flow", "a.png", "b.png", "--iterations", "100000"],
        &["iterations"],
    );
    fails_cleanly(&["flow", "a.png", "b.png", "--repeat", "0"], &["--repeat"]);
    fails_cleanly(
        &[
            "run",
            "--scenario",
            "self-robot",
            "--resolution",
            "99999x99999",
        ],
        &["--resolution"],
    );
    fails_cleanly(&["inspect", "--q", "Hip_Yaw=1e999"], &["--q"]);
}
