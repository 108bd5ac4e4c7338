//! MuJoCo beside the built-in world: one 1 kHz world step of the ARMAR-III head model, one
//! control tick (10 steps, sensors), one rendered 640×480 frame, each as wall time and process
//! CPU time (the CPU time also counts Mesa's rendering threads).
//!
//! `cargo bench -p gazestab-mujoco --features engine` (libmujoco from scripts/setup-mujoco.sh).

use gazestab_core::robot::Robot;
use gazestab_mujoco::backend::{load, MujocoBackend};
use gazestab_mujoco::camera::MujocoFrames;
use gazestab_render::{Renderer, Scene, SceneState};
use gazestab_sim::experiment::FrameSource;
use gazestab_sim::sensors::NoSlip;
use gazestab_sim::{Backend, Scenario, SimBackend, World};
use mujoco_rs::prelude::*;
use std::time::Instant;

/// Process CPU time (s): user + system of every thread, from /proc/self/stat.
fn cpu_s() -> f64 {
    let stat = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    let after = stat.rsplit(')').next().unwrap_or("");
    let f: Vec<&str> = after.split_whitespace().collect();
    let ticks = |i: usize| {
        f.get(i)
            .and_then(|v| v.parse::<f64>().ok())
            .unwrap_or(f64::NAN)
    };
    // Fields 14 and 15 of stat (utime, stime) are 11 and 12 after the command name.
    (ticks(11) + ticks(12)) / 100.0
}

/// Runs `f` `n` times; prints and returns (wall, CPU) per call in µs.
fn measure(what: &str, n: u32, mut f: impl FnMut()) -> (f64, f64) {
    f();
    let (w0, c0) = (Instant::now(), cpu_s());
    for _ in 0..n {
        f();
    }
    let wall = w0.elapsed().as_secs_f64() / n as f64 * 1e6;
    let cpu = (cpu_s() - c0) / n as f64 * 1e6;
    println!("| {what} | {n} | {wall:.1} | {cpu:.1} |");
    (wall, cpu)
}

fn main() {
    let robot = Robot::load("armar3").expect("armar3");
    let scenario = Scenario::load("self-robot").expect("self-robot");
    println!("| what | calls | wall µs/call | CPU µs/call |\n|---|---|---|---|");
    let l = load(&robot, &scenario).expect("MJCF");
    let mut data = MjData::new(l.model.clone());
    // The backend's initial state (qpos 0 here), kinematics and sensors computed once.
    data.step1();
    measure(
        "MuJoCo mj_step2 + mj_step1 (1 ms world step)",
        20_000,
        || {
            data.step2();
            data.step1();
        },
    );
    let mut world = World::new(&robot, &scenario).expect("world");
    let zero = vec![0.0; robot.nq()];
    measure("built-in World::step (1 ms)", 20_000, || {
        if world.is_finished() {
            world = World::new(&robot, &scenario).expect("world");
        }
        let _ = world.step(&zero);
    });
    let mut mj = MujocoBackend::new(&robot, &scenario, NoSlip).expect("backend");
    measure(
        "MujocoBackend::command (10 ms tick: 10 steps, sensors)",
        2_000,
        || {
            if mj.is_finished() {
                mj = MujocoBackend::new(&robot, &scenario, NoSlip).expect("backend");
            }
            let _ = mj.command(&zero);
        },
    );
    let mut sim = SimBackend::new(&robot, &scenario, NoSlip).expect("backend");
    measure("SimBackend::command (10 ms tick)", 2_000, || {
        if sim.is_finished() {
            sim = SimBackend::new(&robot, &scenario, NoSlip).expect("backend");
        }
        let _ = sim.command(&zero);
    });
    let mut w = World::new(&robot, &scenario).expect("world");
    let view = w.view_at(0.0).expect("view");
    let k = robot.intrinsics;
    let mut frame = vec![0u8; k.width * k.height];
    match MujocoFrames::new(&robot, &scenario) {
        Ok(mut frames) => {
            measure("MuJoCo offscreen render, 640×480 gray (EGL)", 50, || {
                let _ = frames.render(&view, &mut frame);
            });
        }
        Err(e) => println!("| MuJoCo offscreen render | skipped: {e} | | |"),
    }
    let scene = Scene::kitchen();
    let mut renderer = Renderer::new();
    measure("built-in Renderer::render, 640×480", 50, || {
        let _ = renderer.render(
            &scene,
            &SceneState::default(),
            &k,
            &view.scene_from_camera(),
            &mut frame,
        );
    });
}
