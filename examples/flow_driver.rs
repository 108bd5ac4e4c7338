//! A small driver for load-independent measurements of the Farnebäck flow (e.g. instruction
//! counts under `valgrind --tool=callgrind`): `cargo run --release --example flow_driver --
//! [640|320] [repeat] [box|gauss|slip|stream|window]` (`stream`: box window, frames
//! alternated so that each call's first frame is the previous call's second one; `window`:
//! the same for the centred half window only, eq. 9's `Farneback::calc_window`).
//!
//! Frames: the reference `trans` pair (`tests/data/farneback`, 320×240), enlarged 2×
//! bilinearly for 640×480; a synthetic texture shifted by (1.7, −0.8) px if the reference
//! data is absent.

use std::path::PathBuf;

use gazestab::flow::synthetic::benchmark_pair;
use gazestab::flow::{
    Farneback, FarnebackParams, FlowField, Region, SlipConfig, SlipEstimator, Window,
};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let size: usize = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(640);
    let repeat: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(3);
    let mode = args.get(3).map(String::as_str).unwrap_or("box");
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/farneback");
    let (a, b) = benchmark_pair(&dir, size == 640);
    let pool = rayon::ThreadPoolBuilder::new()
        .build()
        .expect("thread pool");
    pool.install(|| {
        if mode == "slip" {
            let mut slip = SlipEstimator::new(SlipConfig::default()).expect("valid config");
            for _ in 0..repeat {
                let s = slip
                    .estimate(a.view(), b.view(), 500.0, 1.0 / 30.0)
                    .expect("slip");
                std::hint::black_box(s);
            }
            return;
        }
        let windowed = mode == "window";
        let stream = mode == "stream" || windowed;
        let window = if mode == "gauss" {
            Window::Gaussian
        } else {
            Window::Box
        };
        let mut fb = Farneback::new(FarnebackParams {
            window,
            ..FarnebackParams::PAPER
        })
        .expect("valid parameters");
        let mut flow = FlowField::default();
        let mut times = Vec::with_capacity(repeat);
        for i in 0..repeat {
            let t = std::time::Instant::now();
            // "stream": alternate the frames, so that every call's first frame is the last
            // call's second one (as in a video stream).
            let (p, q) = if stream && i % 2 == 1 {
                (&b, &a)
            } else {
                (&a, &b)
            };
            if windowed {
                let region = Region::central(p.width, p.height);
                fb.calc_window(p.view(), q.view(), &region, &mut flow)
                    .expect("flow");
            } else {
                fb.calc(p.view(), q.view(), &mut flow).expect("flow");
            }
            times.push(t.elapsed().as_secs_f64() * 1e3);
        }
        let mean = times.iter().sum::<f64>() / repeat.max(1) as f64;
        times.sort_by(f64::total_cmp);
        let (min, median) = (times[0], times[times.len() / 2]);
        let c = flow.get(flow.width() / 2, flow.height() / 2).expect("centre");
        println!(
            "{}x{} {mode} ({}, {} threads): min {min:.2} / median {median:.2} / mean {mean:.2} ms per call, centre flow {c:?}",
            a.width,
            a.height,
            gazestab::flow::simd_level(),
            rayon::current_num_threads()
        );
    });
}
