//! Farnebäck on two consecutive rendered frames of the simulated robot matches the
//! renderer's geometric ground-truth flow in textured regions (issue 5: mean endpoint error
//! ≤ 0.1 px).

use gazestab::flow::{Farneback, FarnebackParams, FlowField, GrayView};
use gazestab::render::{ground_truth_flow, PinholeCamera, Renderer, Scene, SceneState};
use gazestab::robot::Robot;
use gazestab::sim::world::World;
use gazestab::sim::Scenario;

fn frames_of(scenario: &str, t0: f64) -> (Vec<u8>, Vec<u8>, Vec<f32>, Vec<u8>, PinholeCamera) {
    let robot = Robot::load("armar3").unwrap();
    let sc = Scenario::load(scenario).unwrap();
    let mut world = World::new(&robot, &sc).unwrap();
    let zero = vec![0.0; robot.nq()];
    while world.time() < t0 - 1e-9 {
        world.step(&zero).unwrap();
    }
    let v0 = world.view_at(world.time()).unwrap();
    for _ in 0..33 {
        world.step(&zero).unwrap();
    }
    let v1 = world.view_at(world.time()).unwrap();
    let state = |v: &gazestab::sim::world::CameraView| SceneState {
        tv_azimuth_rad: -v.target_displacement[0],
        tv_elevation_rad: v.target_displacement[1],
        tv_roll_rad: 0.0,
    };
    let camera: PinholeCamera = robot.intrinsics;
    let scene = Scene::kitchen();
    let mut renderer = Renderer::new();
    let n = camera.width * camera.height;
    let (mut a, mut b) = (vec![0u8; n], vec![0u8; n]);
    renderer
        .render(&scene, &state(&v0), &camera, &v0.world_from_camera, &mut a)
        .unwrap();
    renderer
        .render(&scene, &state(&v1), &camera, &v1.world_from_camera, &mut b)
        .unwrap();
    let mut gt = vec![0f32; 2 * n];
    let mut valid = vec![0u8; n];
    ground_truth_flow(
        &scene,
        &state(&v0),
        &v0.world_from_camera,
        &state(&v1),
        &v1.world_from_camera,
        &camera,
        &mut gt,
        &mut valid,
    )
    .unwrap();
    (a, b, gt, valid, camera)
}

fn endpoint_error(scenario: &str, t0: f64) -> (f64, f64, usize) {
    let (a, b, gt, valid, cam) = frames_of(scenario, t0);
    let (w, h) = (cam.width, cam.height);
    let mut fb = Farneback::new(FarnebackParams::PAPER).unwrap();
    let mut flow = FlowField::new(w, h);
    fb.calc(
        GrayView::new(w, h, &a).unwrap(),
        GrayView::new(w, h, &b).unwrap(),
        &mut flow,
    )
    .unwrap();
    let f = flow.data();
    let (mut sum, mut n, mut motion) = (0.0, 0usize, 0.0);
    let border = 16;
    for y in border..h - border {
        for x in border..w - border {
            let i = y * w + x;
            // Textured: a local gradient of at least 4 grey levels per pixel.
            let gx = a[i + 1] as f64 - a[i - 1] as f64;
            let gy = a[i + w] as f64 - a[i - w] as f64;
            if valid[i] == 0 || (gx * gx + gy * gy).sqrt() < 8.0 {
                continue;
            }
            let (du, dv) = (
                f[2 * i] as f64 - gt[2 * i] as f64,
                f[2 * i + 1] as f64 - gt[2 * i + 1] as f64,
            );
            sum += (du * du + dv * dv).sqrt();
            motion += (gt[2 * i] as f64).hypot(gt[2 * i + 1] as f64);
            n += 1;
        }
    }
    (sum / n as f64, motion / n as f64, n)
}

#[test]
fn farneback_on_rendered_frames_matches_ground_truth() {
    for (scenario, t0) in [("self-robot", 1.0), ("external-robot", 3.0)] {
        let (epe, motion, n) = endpoint_error(scenario, t0);
        eprintln!("{scenario} at {t0} s: mean endpoint error {epe:.4} px over {n} textured pixels, mean motion {motion:.2} px");
        assert!(n > 20_000, "{scenario}: too few textured pixels ({n})");
        assert!(
            motion > 1.0,
            "{scenario}: the frames should move ({motion} px)"
        );
        assert!(epe <= 0.1, "{scenario}: mean endpoint error {epe} px");
    }
}

#[test]
fn same_seed_same_images() {
    let (a1, b1, ..) = frames_of("external-target", 2.0);
    let (a2, b2, ..) = frames_of("external-target", 2.0);
    assert_eq!(a1, a2);
    assert_eq!(b1, b2);
    assert_ne!(a1, b1);
}
