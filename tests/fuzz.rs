//! Property tests (proptest): URDF, head configuration and scenario parsing, and the control
//! step, on arbitrary and mutated input. Nothing panics; every error names where.

use gazestab::control::{
    CalibrationConfig, Controller, ControllerConfig, EncoderSample, GyroSample, ImageRate, Method,
    SlipSample,
};
use gazestab::model::Model;
use gazestab::robot::Robot;
use gazestab::sim::Scenario;
use nalgebra::Vector3;
use proptest::prelude::*;

const URDF: &str = include_str!("../robots/armar3/armar3.urdf");
const HEAD: &str = include_str!("../robots/armar3/head.toml");
const SCENARIO: &str = include_str!("../scenarios/gaze-shift.toml");

/// Replaces the `k`-th number-like token of `text` with `with`, or deletes line `k`.
fn mutate(text: &str, k: usize, with: &str, delete_line: bool) -> String {
    if delete_line {
        let lines: Vec<&str> = text.lines().collect();
        let i = k % lines.len().max(1);
        return lines
            .iter()
            .enumerate()
            .filter(|(j, _)| *j != i)
            .map(|(_, l)| *l)
            .collect::<Vec<_>>()
            .join("\n");
    }
    let spans: Vec<(usize, usize)> = {
        let b = text.as_bytes();
        let mut v = Vec::new();
        let mut i = 0;
        while i < b.len() {
            if b[i].is_ascii_digit() {
                let s = i;
                while i < b.len() && (b[i].is_ascii_digit() || b[i] == b'.') {
                    i += 1;
                }
                v.push((s, i));
            } else {
                i += 1;
            }
        }
        v
    };
    if spans.is_empty() {
        return text.to_string();
    }
    let (s, e) = spans[k % spans.len()];
    format!("{}{}{}", &text[..s], with, &text[e..])
}

fn weird() -> impl Strategy<Value = String> {
    prop_oneof![
        Just("NaN".to_string()),
        Just("inf".to_string()),
        Just("-inf".to_string()),
        Just("1e309".to_string()),
        Just("-0".to_string()),
        Just("".to_string()),
        Just("abc".to_string()),
        Just("\"".to_string()),
        Just("<".to_string()),
        Just("]".to_string()),
        any::<f64>().prop_map(|x| format!("{x}")),
        "[a-z_ \\[\\]=<>\"/]{0,8}",
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]

    #[test]
    fn urdf_parsing_never_panics(k in 0usize..10_000, with in weird(), delete in any::<bool>()) {
        let text = mutate(URDF, k, &with, delete);
        if let Err(e) = Model::from_urdf_str(&text, "fuzz.urdf") {
            prop_assert!(e.to_string().starts_with("fuzz.urdf: "), "{}", e);
        }
    }

    #[test]
    fn arbitrary_text_is_not_a_urdf(text in "\\PC{0,200}") {
        let r = Model::from_urdf_str(&text, "junk.urdf");
        if let Err(e) = r {
            prop_assert!(e.to_string().contains("junk.urdf"));
        }
    }

    #[test]
    fn head_configuration_parsing_never_panics(k in 0usize..10_000, with in weird(), delete in any::<bool>()) {
        let text = mutate(HEAD, k, &with, delete);
        if let Err(e) = Robot::from_strs(&text, "fuzz_head.toml", URDF, "armar3.urdf") {
            let m = e.to_string();
            prop_assert!(m.contains("fuzz_head.toml") || m.contains("armar3.urdf"), "{}", m);
        }
    }

    #[test]
    fn scenario_parsing_never_panics(k in 0usize..10_000, with in weird(), delete in any::<bool>()) {
        let text = mutate(SCENARIO, k, &with, delete);
        if let Err(e) = Scenario::parse(&text, "fuzz_scenario.toml", None) {
            prop_assert!(e.to_string().contains("fuzz_scenario.toml"), "{}", e);
        }
    }
}

fn any_f64() -> impl Strategy<Value = f64> {
    prop_oneof![
        Just(f64::NAN),
        Just(f64::INFINITY),
        Just(f64::NEG_INFINITY),
        Just(0.0),
        -10.0f64..10.0,
        any::<f64>(),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    #[test]
    fn control_step_is_safe_on_arbitrary_input(
        method in 0usize..8,
        calibrate in any::<bool>(),
        steps in prop::collection::vec((any_f64(), prop::collection::vec(any_f64(), 9), any_f64(), any_f64(), any_f64(), any_f64()), 1..30),
    ) {
        let robot = Robot::load("armar3").unwrap();
        // With the online calibration forced on (time offsets applied) or left to the method.
        let config = ControllerConfig {
            calibration: CalibrationConfig {
                online: calibrate.then_some(true),
                apply_time_offsets: calibrate,
                ..CalibrationConfig::default()
            },
            ..ControllerConfig::default()
        };
        let mut ctl = Controller::new(&robot, config, Method::ALL[method]).unwrap();
        for (k, (t, q, w, u, v, c)) in steps.iter().enumerate() {
            let tt = if k % 3 == 0 { *t } else { k as f64 * 0.01 };
            ctl.set_encoders(EncoderSample { t: tt, q, qd: q });
            ctl.push_gyro(GyroSample { t: tt - 0.01, omega: Vector3::new(*w, *u, *v) });
            ctl.push_slip(SlipSample { t_prev: tt - 0.09, t_next: tt - 0.06 + *c * 0.0, rate: ImageRate::new(*u, *v), confidence: *c, window_mean: (k % 2 == 0).then(|| ImageRate::new(*v, *w)) });
            ctl.set_target(Vector3::new(*w, *u, *v));
            let cmd = ctl.step(tt).to_vec();
            for (qi, x) in cmd.iter().enumerate() {
                prop_assert!(x.is_finite());
                prop_assert!(x.abs() <= robot.joints[qi].velocity_limit + 1e-12);
                if !robot.joints[qi].controlled {
                    prop_assert_eq!(*x, 0.0);
                }
            }
            let e = ctl.diagnostics().calibration;
            let bounds = config.calibration;
            prop_assert!(e.gyro_bias.iter().all(|b| b.is_finite() && b.abs() <= bounds.max_gyro_bias));
            prop_assert!(e.gyro_time_offset.is_finite() && e.gyro_time_offset.abs() <= bounds.max_time_offset);
            prop_assert!(e.camera_time_offset.is_finite() && e.camera_time_offset.abs() <= bounds.max_time_offset);
        }
    }
}
