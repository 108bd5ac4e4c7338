//! Farnebäck timing at 640×480 and 320×240 with the paper's parameters (pyr_scale 0.5,
//! levels 3, winsize 15, iterations 3, poly_n 5, poly_sigma 1.2), box and Gaussian windows,
//! a stream of alternating frames (box), the stream on one thread for the whole field and for
//! eq. 9's centred window alone (`calc_window`, as the rendered camera runs it), the
//! retinal-slip estimator, and a rendered camera's frame (eq. 9's flow plus the slip, computed
//! separately or read from eq. 9's flow: `frame_eq9_slip_{separate,shared}_*`).
//! `cargo bench --bench flow`.
//!
//! Frames: the reference `trans` pair (`tests/data/farneback`, 320×240) and its 2× bilinear
//! enlargement (640×480); a synthetic texture shifted by (1.7, −0.8) px if the reference data
//! is absent.

use std::path::PathBuf;

use criterion::{criterion_group, criterion_main, Criterion};
use gazestab::flow::synthetic::benchmark_pair;
use gazestab::flow::{
    Farneback, FarnebackParams, FlowField, GrayImage, Region, SlipConfig, SlipEstimator, Window,
};

fn frames() -> [(GrayImage, GrayImage); 2] {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/farneback");
    [benchmark_pair(&dir, true), benchmark_pair(&dir, false)]
}

fn bench(c: &mut Criterion) {
    let pool = rayon::ThreadPoolBuilder::new()
        .build()
        .expect("thread pool");
    for (a, b) in frames() {
        let size = format!("{}x{}", a.width, a.height);
        for (window, tag) in [(Window::Box, "box"), (Window::Gaussian, "gauss")] {
            let mut fb = Farneback::new(FarnebackParams {
                window,
                ..FarnebackParams::PAPER
            })
            .expect("valid parameters");
            let mut flow = FlowField::default();
            c.bench_function(&format!("farneback_{tag}_{size}"), |bench| {
                pool.install(|| {
                    bench.iter(|| fb.calc(a.view(), b.view(), &mut flow).expect("flow"))
                })
            });
        }
        // A stream: the frames alternate, so every call's first frame is the previous call's
        // second one (whose expansions the estimator reuses).
        let mut fb = Farneback::new(FarnebackParams::PAPER).expect("valid parameters");
        let mut flow = FlowField::default();
        let mut odd = false;
        c.bench_function(&format!("farneback_box_stream_{size}"), |bench| {
            pool.install(|| {
                bench.iter(|| {
                    let (p, q) = if odd { (&b, &a) } else { (&a, &b) };
                    odd = !odd;
                    fb.calc(p.view(), q.view(), &mut flow).expect("flow")
                })
            })
        });
        // One thread, as in the paper's parallel batch: the whole field against eq. 9's
        // centred window alone (`calc_window`), both in a stream.
        let central = Region::central(a.width, a.height);
        for (tag, window) in [("whole", None), ("window", Some(&central))] {
            let mut fb = Farneback::new(FarnebackParams::PAPER).expect("valid parameters");
            fb.set_max_threads(1);
            let mut flow = FlowField::default();
            let mut odd = false;
            c.bench_function(&format!("stream_1thread_{tag}_{size}"), |bench| {
                bench.iter(|| {
                    let (p, q) = if odd { (&b, &a) } else { (&a, &b) };
                    odd = !odd;
                    match window {
                        None => fb.calc(p.view(), q.view(), &mut flow),
                        Some(r) => fb.calc_window(p.view(), q.view(), r, &mut flow),
                    }
                    .expect("flow")
                })
            });
        }
        let mut slip = SlipEstimator::new(SlipConfig::default()).expect("valid config");
        slip.set_max_threads(1);
        let mut odd = false;
        c.bench_function(&format!("slip_stream_1thread_{size}"), |bench| {
            bench.iter(|| {
                let (p, q) = if odd { (&b, &a) } else { (&a, &b) };
                odd = !odd;
                slip.estimate(p.view(), q.view(), 500.0, 1.0 / 30.0)
                    .expect("slip")
            })
        });
        // A rendered camera's frame, one thread: eq. 9's window flow and the OKR's slip, the
        // slip computed on its own (`separate`) or read from eq. 9's flow (`shared`).
        for tag in ["separate", "shared"] {
            let mut slip = SlipEstimator::new(SlipConfig::default()).expect("valid config");
            slip.set_max_threads(1);
            let mut eq9 = Farneback::new(slip.config().params).expect("valid parameters");
            eq9.set_max_threads(1);
            if tag == "shared" {
                let tap = slip.tap_for(a.width, a.height).expect("a tap");
                eq9.set_level_tap(Some(tap)).expect("valid tap");
            }
            let mut flow = FlowField::default();
            let mut odd = false;
            c.bench_function(&format!("frame_eq9_slip_{tag}_{size}"), |bench| {
                bench.iter(|| {
                    let (p, q) = if odd { (&b, &a) } else { (&a, &b) };
                    odd = !odd;
                    eq9.calc_window(p.view(), q.view(), &central, &mut flow)
                        .expect("flow");
                    if tag == "shared" {
                        slip.estimate_from(&eq9, 500.0, 1.0 / 30.0)
                    } else {
                        slip.estimate(p.view(), q.view(), 500.0, 1.0 / 30.0)
                    }
                    .expect("slip")
                })
            });
        }
        let mut slip = SlipEstimator::new(SlipConfig::default()).expect("valid config");
        c.bench_function(&format!("slip_{size}"), |bench| {
            pool.install(|| {
                bench.iter(|| {
                    slip.estimate(a.view(), b.view(), 500.0, 1.0 / 30.0)
                        .expect("slip")
                })
            })
        });
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(30).warm_up_time(std::time::Duration::from_secs(1))
        .measurement_time(std::time::Duration::from_secs(3));
    targets = bench
}
criterion_main!(benches);
