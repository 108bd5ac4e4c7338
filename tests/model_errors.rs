//! Every URDF loading error, produced by a file in `tests/data/urdf/`, names the file, the
//! element and the problem.

use gazestab::model::Model;
use std::path::PathBuf;

fn error_of(file: &str) -> String {
    let path: PathBuf = [env!("CARGO_MANIFEST_DIR"), "tests", "data", "urdf", file]
        .iter()
        .collect();
    match Model::from_urdf_file(&path) {
        Ok(_) => panic!("{file} should not load"),
        Err(e) => e.to_string(),
    }
}

fn check(file: &str, parts: &[&str]) {
    let msg = error_of(file);
    assert!(msg.contains(file), "'{msg}' does not name the file {file}");
    for p in parts {
        assert!(msg.contains(p), "{file}: '{msg}' lacks '{p}'");
    }
}

#[test]
fn missing_parent() {
    check(
        "missing_parent.urdf",
        &["joint 'j1'", "parent link 'ghost' does not exist"],
    );
}

#[test]
fn missing_child() {
    check(
        "missing_child.urdf",
        &["joint 'j1'", "child link 'ghost' does not exist"],
    );
}

#[test]
fn cycle_without_root() {
    check("cycle.urdf", &["cycle"]);
}

#[test]
fn cycle_detached_from_the_root() {
    check(
        "cycle_detached.urdf",
        &["not reachable from root 'root'", "cycle", "a, b"],
    );
}

#[test]
fn two_roots() {
    check("two_roots.urdf", &["2 root links", "a, c"]);
}

#[test]
fn two_parents() {
    check(
        "two_parents.urdf",
        &["joint 'cb'", "link 'b' already has parent joint 'ab'"],
    );
}

#[test]
fn zero_axis() {
    check("zero_axis.urdf", &["joint 'j1'", "axis is the zero vector"]);
}

#[test]
fn nan_origin() {
    check(
        "nan_origin.urdf",
        &["joint 'j1'", "origin xyz", "NaN or infinite"],
    );
}

#[test]
fn infinite_limit() {
    check(
        "infinite_limit.urdf",
        &["joint 'j1'", "limit", "NaN or infinite"],
    );
}

#[test]
fn lower_above_upper() {
    check(
        "lower_above_upper.urdf",
        &["joint 'j1'", "lower 0.5 is greater than upper 0.1"],
    );
}

#[test]
fn mimic_refused() {
    check(
        "mimic.urdf",
        &["joint 'j2'", "mimic joints are not supported"],
    );
}

#[test]
fn floating_refused() {
    check(
        "floating.urdf",
        &["joint 'free'", "floating", "not supported"],
    );
}

#[test]
fn not_xml() {
    check("not_xml.urdf", &["not a valid URDF"]);
}

#[test]
fn missing_file() {
    check("does_not_exist.urdf", &["cannot read"]);
}
