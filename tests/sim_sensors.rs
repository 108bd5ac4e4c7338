//! Sensor models against independent computations: the gyro against the analytic angular
//! velocity of a hip sinusoid, its noise and bias walk against their parameters, determinism
//! from the seed, and the camera's slip timing and sign.

use gazestab::control::{GyroSample, ImageRate, SlipSample};
use gazestab::robot::Robot;
use gazestab::sim::sensors::{GeometricSlip, Gyro, GyroParams, NoSlip};
use gazestab::sim::{Backend, Scenario, SimBackend};
use nalgebra::Vector3;
use std::f64::consts::TAU;

const HIP: &str = r#"
name = "hip"
fixation_point = [2.2, 0.0, 1.6]
duration_s = 4.0
seed = 11
[[joint_perturbation]]
joint = "Hip_Yaw"
sinusoid = { amplitude = 0.48, frequency_hz = 0.125 }
"#;

fn scenario(extra: &str) -> Scenario {
    Scenario::parse(&format!("{HIP}\n{extra}"), "test.toml", None).unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn noise_free_gyro_reads_the_analytic_rate_one_sample_late() {
    let robot = Robot::load("armar3").unwrap();
    let s = scenario(
        "[sensors.gyro]\nnoise_density = 0.0\nbias_random_walk = 0.0\ninitial_bias_std = 0.0\ndelay_s = 0.01\n",
    );
    let mut sim = SimBackend::new(&robot, &s, NoSlip).unwrap();
    let zeros = vec![0.0; sim.nq()];
    let mut got = Vec::new();
    let mut ticks = 0;
    while !sim.is_finished() {
        got.clear();
        sim.drain_gyro(&mut got);
        let now = sim.time();
        if ticks == 0 {
            assert!(got.is_empty(), "a sample before its delay elapsed");
        } else {
            assert_eq!(got.len(), 1, "one sample per 10 ms tick at t = {now}");
            let g = got[0];
            assert!(
                (g.t - (now - 0.01)).abs() < 1e-12,
                "sample of {} at {now}",
                g.t
            );
            let w = TAU * 0.125;
            let expected = Vector3::new(0.0, 0.0, 0.48 * w * (w * g.t).cos());
            assert!(
                (g.omega - expected).norm() < 1e-12,
                "t = {}: {:?} vs {:?}",
                g.t,
                g.omega,
                expected
            );
        }
        sim.command(&zeros).unwrap();
        ticks += 1;
    }
    assert_eq!(ticks, 400);
}

#[test]
fn white_noise_std_matches_its_density() {
    let params = GyroParams {
        bias_random_walk: 0.0,
        initial_bias_std: 0.0,
        delay_s: 0.0,
        ..GyroParams::default()
    };
    let mut gyro = Gyro::new(params, 100.0, 1000.0, 5).unwrap();
    let mut out = Vec::with_capacity(64);
    let (mut n, mut s2) = (0usize, 0.0);
    for step in 0..300_000u64 {
        gyro.update(step, &Vector3::zeros());
        out.clear();
        gyro.drain_due(step, &mut out);
        for g in &out {
            for i in 0..3 {
                s2 += g.omega[i] * g.omega[i];
                n += 1;
            }
        }
    }
    let std = (s2 / n as f64).sqrt();
    // σ = N·√f_s: 0.01 °/s/√Hz at 100 Hz is 0.1 °/s.
    let expected = params.noise_density * 100f64.sqrt();
    assert!((expected - 0.1f64.to_radians()).abs() < 1e-12);
    assert!(
        (std / expected - 1.0).abs() < 0.02,
        "std {std} vs {expected} ({n} values)"
    );
}

#[test]
fn bias_random_walk_and_initial_bias_match_their_parameters() {
    // Increments of a noise-free reading are the bias walk's: N(0, K²·T).
    let params = GyroParams {
        noise_density: 0.0,
        initial_bias_std: 0.0,
        delay_s: 0.0,
        bias_random_walk: 4e-5,
        ..GyroParams::default()
    };
    let mut gyro = Gyro::new(params, 100.0, 1000.0, 9).unwrap();
    let mut out: Vec<GyroSample> = Vec::new();
    for step in 0..200_000u64 {
        gyro.update(step, &Vector3::zeros());
        gyro.drain_due(step, &mut out);
    }
    let (mut n, mut s2) = (0usize, 0.0);
    for w in out.windows(2) {
        let d = w[1].omega - w[0].omega;
        s2 += d.norm_squared();
        n += 3;
    }
    let std = (s2 / n as f64).sqrt();
    let expected = 4e-5 * 0.01f64.sqrt();
    assert!((std / expected - 1.0).abs() < 0.03, "{std} vs {expected}");
    // The walk grows like K·√t: across 400 seeds, the 20 s bias has variance K²·20.
    let mut var = 0.0;
    let seeds = 400;
    for seed in 0..seeds {
        let mut g = Gyro::new(params, 100.0, 1000.0, seed).unwrap();
        for step in 0..=20_000u64 {
            g.update(step, &Vector3::zeros());
        }
        var += g.bias().norm_squared();
    }
    let var = var / (3 * seeds) as f64;
    let expected = 4e-5f64.powi(2) * 20.0;
    assert!((var / expected - 1.0).abs() < 0.15, "{var} vs {expected}");
    // The initial bias is N(0, σ0²) per axis, constant without a walk.
    let p0 = GyroParams {
        noise_density: 0.0,
        bias_random_walk: 0.0,
        initial_bias_std: 1e-3,
        ..params
    };
    let mut s2 = 0.0;
    for seed in 0..2000 {
        s2 += Gyro::new(p0, 100.0, 1000.0, seed)
            .unwrap()
            .bias()
            .norm_squared();
    }
    let std = (s2 / 6000.0).sqrt();
    assert!((std / 1e-3 - 1.0).abs() < 0.05, "{std}");
}

type Log = (Vec<f64>, Vec<GyroSample>, Vec<SlipSample>);

fn run_log(seed: u64) -> Log {
    let robot = Robot::load("armar3").unwrap();
    let mut s = Scenario::load("combined").unwrap();
    s.duration_s = 2.0;
    s.seed = seed;
    let mut sim = SimBackend::new(&robot, &s, GeometricSlip::new()).unwrap();
    let (mut enc, mut gyro, mut slip) = (Vec::new(), Vec::new(), Vec::new());
    // A command depending on the sensors closes the loop, so any difference propagates.
    let mut cmd = vec![0.0; sim.nq()];
    while !sim.is_finished() {
        enc.extend_from_slice(sim.encoders().q);
        enc.extend_from_slice(sim.encoders().qd);
        let before = gyro.len();
        sim.drain_gyro(&mut gyro);
        sim.drain_slip(&mut slip);
        if let Some(g) = gyro[before..].last() {
            cmd[robot.eye_pan] = g.omega.z;
        }
        sim.command(&cmd).unwrap();
    }
    (enc, gyro, slip)
}

#[test]
fn same_seed_same_logs_other_seed_other_logs() {
    let a = run_log(1);
    let b = run_log(1);
    let c = run_log(2);
    assert!(!a.1.is_empty() && !a.2.is_empty());
    assert_eq!(a, b);
    assert_ne!(a.1, c.1);
}

#[test]
fn slip_arrives_late_with_the_sign_of_the_target_motion() {
    // The TV chessboard moves right (+): the scene moves right in the image, u̇ > 0, with
    // head still. Its rate ≈ the target's angular rate (distance ≈ viewing distance).
    let robot = Robot::load("armar3").unwrap();
    let mut s = Scenario::load("external-target").unwrap();
    s.duration_s = 6.0;
    let mut sim = SimBackend::new(&robot, &s, GeometricSlip::new()).unwrap();
    let zeros = vec![0.0; sim.nq()];
    let mut slip = Vec::new();
    let mut checked = 0;
    while !sim.is_finished() {
        slip.clear();
        sim.drain_slip(&mut slip);
        for x in &slip {
            let latency = sim.time() - x.t_prev;
            assert!((0.05..0.08).contains(&latency), "latency {latency}");
            let t_mid = 0.5 * (x.t_prev + x.t_next);
            let w = TAU * 0.066;
            let target_rate = 0.1 * w * (w * t_mid).cos();
            assert!(
                (x.rate.u - target_rate).abs() < 0.03 * 0.1 * w + 1e-4,
                "{x:?} vs {target_rate}"
            );
            assert!(x.rate.v.abs() < 1e-3, "{x:?}");
            checked += 1;
        }
        sim.command(&zeros).unwrap();
    }
    assert!(checked > 170, "{checked} slip samples");
}

/// A caller-supplied source that records what it is asked to render.
#[derive(Default)]
struct Recorder {
    captures: Vec<(u64, u32, f64, f64)>,
    frames: Vec<u64>,
}

impl gazestab::sim::sensors::SlipSource for Recorder {
    fn capture(
        &mut self,
        request: &gazestab::sim::sensors::CaptureRequest,
        view: &gazestab::sim::CameraView,
    ) {
        self.captures
            .push((request.frame, request.subframe, request.t, view.t));
    }
    fn frame_complete(
        &mut self,
        frame: &gazestab::sim::sensors::FrameInfo,
    ) -> Option<gazestab::sim::sensors::SlipEstimate> {
        self.frames.push(frame.frame);
        Some(gazestab::sim::sensors::SlipEstimate {
            rate: ImageRate::new(frame.frame as f64, 0.0),
            confidence: 0.5,
            window_mean: None,
        })
    }
}

#[test]
fn capture_requests_cover_the_exposure_and_slip_follows_its_frames() {
    let robot = Robot::load("armar3").unwrap();
    let s = scenario("[sensors.camera]\nexposure_s = 0.008\nsubframes = 4\n");
    let mut sim = SimBackend::new(&robot, &s, Recorder::default()).unwrap();
    let zeros = vec![0.0; sim.nq()];
    let mut slip = Vec::new();
    while !sim.is_finished() {
        sim.drain_slip(&mut slip);
        sim.command(&zeros).unwrap();
    }
    let rec = sim.source();
    let frames = rec.frames.len() as u64;
    assert_eq!(frames, 120, "30 Hz over 4 s");
    assert_eq!(rec.captures.len() as u64, 4 * frames);
    for &(frame, sub, t, view_t) in &rec.captures {
        let expected = frame as f64 / 30.0 + 0.001 + 0.002 * sub as f64;
        assert!((t - expected).abs() < 1e-12 && view_t == t);
    }
    // Slip k pairs frames k−1 and k and is the source's estimate for frame k.
    assert!(slip.len() >= 117);
    for x in &slip {
        let k = x.rate.u;
        assert!((x.t_next - (k / 30.0 + 0.004)).abs() < 1e-12);
        assert!((x.t_prev - ((k - 1.0) / 30.0 + 0.004)).abs() < 1e-12);
        assert_eq!(x.confidence, 0.5);
    }
}
