//! The retinal-slip estimator's error and time at each working resolution, the figures behind
//! the default `downscale` in `gazestab::flow::slip`:
//! `cargo run --release --example slip_accuracy`.
//!
//! Errors are in full-resolution px (estimate − truth, u and v): the reference `trans` pair
//! (`tests/data/farneback`, 320×240, a shift of (1.7, −0.8) px) and a synthetic 640×480
//! texture shifted by 1.7 to 14.6 px. The time is the median of 15 calls on the 640×480
//! benchmark frames, one thread.

use std::path::PathBuf;
use std::time::Instant;

use gazestab::flow::synthetic::{benchmark_pair, sine_texture};
use gazestab::flow::{GrayImage, SlipConfig, SlipEstimator};

fn main() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/farneback");
    let reference = (
        GrayImage::load(dir.join("trans_320x240_f0.png")),
        GrayImage::load(dir.join("trans_320x240_f1.png")),
    );
    let shifts = [(1.7, -0.8), (4.3, 2.1), (8.6, -3.7), (14.6, 1.2)];
    let freq = [0.13, 0.11, 0.05];
    let still = sine_texture(640, 480, 0.0, 0.0, freq);
    let (a, b) = benchmark_pair(&dir, true);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("thread pool");
    println!("| downscale | ref. `trans` (u, v) error | synthetic 640×480: shift → (u, v) error | median time, 640×480 |");
    println!("|---|---|---|---|");
    pool.install(|| {
        for downscale in [1usize, 2, 4] {
            let mut est = SlipEstimator::new(SlipConfig {
                downscale,
                ..SlipConfig::default()
            })
            .expect("valid configuration");
            let (f, dt) = (500.0, 1.0 / 30.0);
            let reference = match &reference {
                (Ok(p), Ok(q)) => {
                    let e = est.estimate(p.view(), q.view(), f, dt).expect("slip");
                    format!("({:+.3}, {:+.3})", e.flow_px[0] - 1.7, e.flow_px[1] + 0.8)
                }
                _ => "(reference data missing)".into(),
            };
            let synthetic: Vec<String> = shifts
                .iter()
                .map(|&(dx, dy)| {
                    let moved = sine_texture(640, 480, dx, dy, freq);
                    let e = est
                        .estimate(still.view(), moved.view(), f, dt)
                        .expect("slip");
                    format!(
                        "{:.1} → ({:+.3}, {:+.3})",
                        dx.hypot(dy),
                        e.flow_px[0] - dx,
                        e.flow_px[1] - dy
                    )
                })
                .collect();
            let mut times: Vec<f64> = (0..15)
                .map(|i| {
                    let (p, q) = if i % 2 == 0 { (&a, &b) } else { (&b, &a) };
                    let t = Instant::now();
                    est.estimate(p.view(), q.view(), f, dt).expect("slip");
                    t.elapsed().as_secs_f64() * 1e3
                })
                .collect();
            times.sort_by(f64::total_cmp);
            println!(
                "| {downscale} | {reference} | {} | {:.2} ms |",
                synthetic.join("; "),
                times[times.len() / 2]
            );
        }
    });
}
