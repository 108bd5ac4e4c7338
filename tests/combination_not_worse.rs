//! The combination is never worse than its best member: `reafference-full` against IK, VOR
//! and OKR alone, in the paper's three scenarios, on ARMAR-III and on the synthetic test head
//! (whose eye sits 0.08 m from the platform's axis against ARMAR-III's 0.24 m, so the VOR
//! leaves little image motion for the OKR to correct). Geometric runs: 10 s, except Self
//! Robot's whole 30 s. There the IK alone is the best member and the margin is thin (0.18 %
//! on ARMAR-III): it holds because `reafference-full` learns the gyro's turn-on bias online
//! (without, the VOR is fed the bias and, over 30 s, the combination is 0.1 % worse than the
//! IK on ARMAR-III: 0.4919 against 0.4914 deg/s).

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
    if scenario != "self-robot" {
        sc.duration_s = 10.0;
    }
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
        for scenario in ["self-robot", "external-robot", "external-target"] {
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
