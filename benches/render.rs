//! Renderer benchmark: one 640×480 frame of the kitchen scene.
//!
//! `cargo bench --bench render` (target: ≤ 5 ms per frame on 2 cores).

use criterion::{criterion_group, criterion_main, Criterion};
use gazestab::render::camera::{left_camera_position_zero_pose, optical_pose};
use gazestab::render::{ground_truth_flow, PinholeCamera, Renderer, Scene, SceneState};
use nalgebra::UnitQuaternion;
use std::hint::black_box;

fn bench_render(c: &mut Criterion) {
    let scene = Scene::kitchen();
    let cam = PinholeCamera::wide_default();
    let mut renderer = Renderer::new();
    let mut img = vec![0u8; cam.pixel_count()];
    let state = SceneState::default();
    let zero = optical_pose(left_camera_position_zero_pose(), UnitQuaternion::identity());
    let turned = optical_pose(
        left_camera_position_zero_pose(),
        UnitQuaternion::from_euler_angles(0.05, 0.1, 0.4),
    );
    c.bench_function("render_640x480_zero_pose", |b| {
        b.iter(|| {
            renderer
                .render(&scene, &state, &cam, black_box(&zero), &mut img)
                .unwrap()
        })
    });
    c.bench_function("render_640x480_turned", |b| {
        b.iter(|| {
            renderer
                .render(&scene, &state, &cam, black_box(&turned), &mut img)
                .unwrap()
        })
    });
    let mut flow = vec![0f32; 2 * cam.pixel_count()];
    let mut valid = vec![0u8; cam.pixel_count()];
    let mut group = c.benchmark_group("ground_truth");
    group.sample_size(10);
    group.bench_function("ground_truth_flow_640x480", |b| {
        b.iter(|| {
            ground_truth_flow(
                &scene,
                &state,
                &zero,
                &state,
                black_box(&turned),
                &cam,
                &mut flow,
                &mut valid,
            )
            .unwrap()
        })
    });
    group.finish();
}

criterion_group!(benches, bench_render);
criterion_main!(benches);
