//! The combination is never worse than its best member: `reafference-full` against IK, VOR
//! and OKR alone, in External Robot and External Target, on ARMAR-III and on the synthetic
//! test head (whose eye sits 0.08 m from the platform's axis against ARMAR-III's 0.24 m, so
//! the VOR leaves little image motion for the OKR to correct). Short geometric runs.

use gazestab::control::Method;
use gazestab::experiment::{self, GeometricCamera};
use gazestab::robot::Robot;
use gazestab::sim::Scenario;

const TESTHEAD: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/tests/data/robots/testhead/head.toml"
);

fn index(robot: &Robot, scenario: &str, method: Method) -> f64 {
    let mut sc = Scenario::load(scenario).unwrap();
    sc.duration_s = 10.0;
    let camera = GeometricCamera::new(robot.intrinsics);
    let log = experiment::run(robot, &sc, method, sc.controller, camera, |_, _| {}).unwrap();
    log.summary.stabilization_index_deg_s
}

#[test]
fn reafference_full_is_not_worse_than_its_best_member() {
    for robot in [
        Robot::load("armar3").unwrap(),
        Robot::load(TESTHEAD).unwrap(),
    ] {
        for scenario in ["external-robot", "external-target"] {
            let members = [Method::Ik, Method::Vor, Method::Okr];
            let best = members
                .map(|m| index(&robot, scenario, m))
                .into_iter()
                .fold(f64::INFINITY, f64::min);
            let full = index(&robot, scenario, Method::ReafferenceFull);
            eprintln!(
                "{} {scenario}: reafference-full {full:.3}, best member {best:.3} deg/s",
                robot.name
            );
            assert!(
                full.is_finite() && full <= best,
                "{} {scenario}: reafference-full {full} worse than the best member {best}",
                robot.name
            );
        }
    }
}
