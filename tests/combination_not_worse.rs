//! The combination is never worse than its best member: `reafference-full` against IK, VOR
//! and OKR alone, in the paper's three scenarios, on ARMAR-III and on the synthetic test head
//! (whose eye sits 0.08 m from the platform's axis against ARMAR-III's 0.24 m, so the VOR
//! leaves little image motion for the OKR to correct). Geometric runs: 10 s, except Self
//! Robot's whole 30 s. There the IK alone is the best member and the margin is thin (0.18 %
//! on ARMAR-III): it holds because `reafference-full` learns the gyro's turn-on bias online
//! (without, the VOR is fed the bias and, over 30 s, the combination is 0.1 % worse than the
//! IK on ARMAR-III: 0.4919 against 0.4914 deg/s).
//!
//! And the rendered case that failed until `reafference-full` compared the slip's window mean
//! (ARMAR-III, 640×480 frames through the renderer and Farnebäck flow, External Target): the
//! OKR's median follows the TV, which fills more than half of the window, while eq. 9 also
//! counts the still wall; following the TV by the paper's gain moved the wall by more than it
//! steadied the TV (30 s: 0.809 against the OKR's 0.795; 10 s: 0.883 against 0.869).

use gazestab::control::Method;
use gazestab::experiment::{self, GeometricCamera, RenderedCamera};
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

#[test]
fn reafference_full_is_not_worse_than_the_okr_on_rendered_frames_of_external_target() {
    let robot = Robot::load("armar3").unwrap();
    let mut sc = Scenario::load("external-target").unwrap();
    sc.duration_s = 10.0;
    let index = |method: Method| {
        let camera = RenderedCamera::new(robot.intrinsics, robot.camera_rate_hz).unwrap();
        let log = experiment::run(&robot, &sc, method, sc.controller, camera, |_, _| {}).unwrap();
        log.summary.stabilization_index_deg_s
    };
    // IK and VOR alone leave the TV's whole motion (≈ 1.2 deg/s): the OKR is the best member.
    let okr = index(Method::Okr);
    let full = index(Method::ReafferenceFull);
    eprintln!("armar3 external-target, rendered 640×480, 10 s: reafference-full {full:.3}, okr {okr:.3} deg/s");
    assert!(
        full.is_finite() && full <= okr,
        "reafference-full {full} worse than the OKR {okr}"
    );
}
