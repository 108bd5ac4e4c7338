//! The renderer allocates nothing per frame once its buffers are sized.
//!
//! A counting global allocator (this test binary only) counts allocations
//! made by any thread while frames are rendered with a warmed-up renderer.

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

use gazestab::render::camera::{left_camera_position_zero_pose, optical_pose};
use gazestab::render::{PinholeCamera, Renderer, Scene, SceneState};
use nalgebra::UnitQuaternion;

struct Counting;

static ALLOCS: AtomicUsize = AtomicUsize::new(0);

// SAFETY: forwards to the system allocator unchanged; only counts calls.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::Relaxed);
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::Relaxed);
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn no_allocation_per_frame_after_the_first() {
    let scene = Scene::kitchen();
    let cam = PinholeCamera::wide_default();
    let mut r = Renderer::new();
    let mut img = vec![0u8; cam.pixel_count()];
    let pose = |k: usize| {
        optical_pose(
            left_camera_position_zero_pose(),
            UnitQuaternion::from_euler_angles(0.0, 0.01 * k as f64, 0.03 * k as f64),
        )
    };
    let state = |k: usize| SceneState {
        tv_azimuth_rad: 0.01 * k as f64,
        ..Default::default()
    };
    for k in 0..3 {
        r.render(&scene, &state(k), &cam, &pose(k), &mut img)
            .unwrap();
    }
    let before = ALLOCS.load(Ordering::Relaxed);
    let frames = 100;
    for k in 3..3 + frames {
        r.render(&scene, &state(k), &cam, &pose(k), &mut img)
            .unwrap();
    }
    let n = ALLOCS.load(Ordering::Relaxed) - before;
    println!("{n} allocations in {frames} frames");
    // Our buffers never allocate after warm-up; rayon's global injector
    // queue (crossbeam) allocates one block per ~63 jobs injected from outside
    // the pool (2 per frame), i.e. ≈ 3 per 100 frames.
    assert!(n <= frames / 10, "{n} allocations in {frames} frames");
}
