//! Defaults users' scripts rely on, read from the command line's own help.

use std::process::Command;

fn help(command: &str) -> String {
    let out = Command::new(env!("CARGO_BIN_EXE_gazestab"))
        .args([command, "--help"])
        .output()
        .expect("run gazestab");
    assert!(out.status.success());
    String::from_utf8_lossy(&out.stdout).into_owned()
}

#[test]
fn the_ros2_node_runs_reafference_full_unless_told_otherwise() {
    let h = help("ros2");
    assert!(h.contains("[default: reafference-full]"), "{h}");
    // The paper's method stays selectable.
    assert!(h.contains("reafference"), "{h}");
}

#[test]
fn run_keeps_the_papers_method_as_its_default() {
    let h = help("run");
    assert!(h.contains("[default: reafference]"), "{h}");
}
