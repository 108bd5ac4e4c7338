//! The reduced fault matrix: every fault in the three paper scenarios under Reafference,
//! 6 s runs. No joint passes a limit, no command is NaN, no fault makes Reafference worse
//! than None, every fault is detected on its pathway, and every pathway comes back.

use gazestab::fault_matrix;
use gazestab::robot::Robot;
use gazestab::sim::faults::FaultKind;

#[test]
fn reduced_fault_matrix_passes() {
    let robot = Robot::load("armar3").unwrap();
    let scenarios = ["self-robot", "external-robot", "external-target"];
    let rows = fault_matrix::run(&robot, &scenarios, &FaultKind::ALL, 6.0, 2.0, 2.0).unwrap();
    assert_eq!(rows.len(), 27);
    eprintln!("{}", fault_matrix::table(&rows));
    for r in &rows {
        let what = format!("{} in {}", r.fault, r.scenario);
        assert_eq!(r.limit_violation_rad, 0.0, "{what}: joint limit passed");
        assert_eq!(r.nan_commands, 0, "{what}: NaN command");
        assert!(
            r.index_fault <= r.index_none,
            "{what}: {} worse than None {}",
            r.index_fault,
            r.index_none
        );
        // It falls back to what the remaining modalities achieve (the fault lasts a third of
        // the run, so the index lies between the fault-free run and that fallback).
        let bound = r.index_clean.max(r.index_remaining) * 1.1 + 0.02;
        assert!(
            r.index_fault <= bound,
            "{what}: {} beyond fault-free {} / remaining {}",
            r.index_fault,
            r.index_clean,
            r.index_remaining
        );
        assert!(r.detected, "{what}: not detected");
        let rec = r.recovery_s.unwrap_or(f64::INFINITY);
        assert!(rec < 1.0, "{what}: recovery {rec} s");
    }
}
