//! No heap allocation per frame: after the first call at a given size, `Farneback::calc`,
//! `Farneback::calc_window` and `SlipEstimator::estimate` allocate nothing. A counting global allocator (one per test binary,
//! hence this file of its own) counts allocations on every thread, including rayon's workers.
//!
//! The calls run inside `ThreadPool::install`, i.e. on a rayon worker, where rayon splits work
//! on the workers' own deques. (Called from a thread outside the pool, rayon's global injector
//! queue allocates one small block every 63 submitted jobs; the flow code itself still
//! allocates nothing.)

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use gazestab::flow::{
    Farneback, FarnebackParams, FlowField, GrayView, Region, SlipConfig, SlipEstimator, Window,
};

struct Counting;

static COUNTING: AtomicBool = AtomicBool::new(false);
/// The tests of this file share the counter: they run one at a time.
static SERIAL: std::sync::Mutex<()> = std::sync::Mutex::new(());
static ALLOCS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if COUNTING.load(Ordering::Relaxed) {
            ALLOCS.fetch_add(1, Ordering::Relaxed);
        }
        // SAFETY: forwards the caller's contract to the system allocator.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: `ptr` was returned by `System.alloc` with this layout.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if COUNTING.load(Ordering::Relaxed) {
            ALLOCS.fetch_add(1, Ordering::Relaxed);
        }
        // SAFETY: forwards the caller's contract to the system allocator.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn texture(w: usize, h: usize, dx: f64, dy: f64) -> Vec<u8> {
    (0..h)
        .flat_map(|y| {
            (0..w).map(move |x| {
                let (u, v) = (x as f64 - dx, y as f64 - dy);
                (128.0 + 80.0 * ((u * 0.21).sin() * (v * 0.17).cos())).round() as u8
            })
        })
        .collect()
}

/// Allocations made by `f`, called `n` times after untimed warm-up calls.
fn allocations_per_run(n: usize, mut f: impl FnMut()) -> usize {
    // Several warm-up calls: rayon's work-stealing deques grow to their working size on the
    // first calls, depending on which worker stole what; after that nothing allocates.
    for _ in 0..8 {
        f();
    }
    ALLOCS.store(0, Ordering::SeqCst);
    COUNTING.store(true, Ordering::SeqCst);
    for _ in 0..n {
        f();
    }
    COUNTING.store(false, Ordering::SeqCst);
    ALLOCS.load(Ordering::SeqCst)
}

/// One test function only: libtest's own threads for a second test would allocate while this
/// one counts (the counter sees every thread, rayon's workers included).
#[test]
fn steady_state_allocates_nothing() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    // The counter works, so that the checks below cannot pass vacuously.
    let n = allocations_per_run(3, || {
        std::hint::black_box(vec![1u8; 100]);
    });
    assert!(n >= 3);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .expect("pool");
    let (w, h) = (160, 120);
    let a = texture(w, h, 0.0, 0.0);
    let b = texture(w, h, 1.2, -0.6);
    let (va, vb) = (
        GrayView::new(w, h, &a).unwrap(),
        GrayView::new(w, h, &b).unwrap(),
    );
    pool.install(|| {
        for window in [Window::Box, Window::Gaussian] {
            for iterations in [3, 6] {
                let mut fb = Farneback::new(FarnebackParams {
                    window,
                    iterations,
                    ..FarnebackParams::PAPER
                })
                .unwrap();
                let mut flow = FlowField::default();
                let n = allocations_per_run(10, || fb.calc(va, vb, &mut flow).unwrap());
                assert_eq!(
                    n, 0,
                    "{window:?}, {iterations} iterations: {n} allocations in 10 calls"
                );
                // The central window in a stream (a→b, b→a, …: every call reuses the last
                // one's expansions).
                let central = Region::central(w, h);
                let mut forward = true;
                let n = allocations_per_run(10, || {
                    let (p, q) = if forward { (va, vb) } else { (vb, va) };
                    forward = !forward;
                    fb.calc_window(p, q, &central, &mut flow).unwrap()
                });
                assert_eq!(
                    n, 0,
                    "{window:?}, {iterations} iterations, window: {n} allocations"
                );
            }
        }
        let mut init = Farneback::new(FarnebackParams {
            use_initial_flow: true,
            ..FarnebackParams::PAPER
        })
        .unwrap();
        let mut flow = FlowField::new(w, h);
        let n = allocations_per_run(10, || init.calc(va, vb, &mut flow).unwrap());
        assert_eq!(n, 0, "initial flow: {n} allocations in 10 calls");
        let mut slip = SlipEstimator::new(SlipConfig::default()).unwrap();
        let n = allocations_per_run(10, || {
            slip.estimate(va, vb, 200.0, 1.0 / 30.0).unwrap();
        });
        assert_eq!(n, 0, "slip: {n} allocations in 10 calls");
        // The simulation's pair: eq. 9's window flow keeping the slip's level, and the slip
        // read from it.
        let mut eq9 = Farneback::new(slip.config().params).unwrap();
        eq9.set_level_tap(Some(slip.tap_for(w, h).unwrap()))
            .unwrap();
        let central = Region::central(w, h);
        let mut forward = true;
        let n = allocations_per_run(10, || {
            let (p, q) = if forward { (va, vb) } else { (vb, va) };
            forward = !forward;
            eq9.calc_window(p, q, &central, &mut flow).unwrap();
            slip.estimate_from(&eq9, 200.0, 1.0 / 30.0).unwrap();
        });
        assert_eq!(
            n, 0,
            "eq. 9 flow + shared slip: {n} allocations in 10 calls"
        );
    });
}
