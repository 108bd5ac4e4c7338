//! Farnebäck timing at 640×480 and 320×240 with the paper's parameters (pyr_scale 0.5,
//! levels 3, winsize 15, iterations 3, poly_n 5, poly_sigma 1.2), box and Gaussian windows,
//! a stream of alternating frames (box), plus the retinal-slip estimator.
//! `cargo bench --bench flow`.
//!
//! Frames: the reference `trans` pair (320×240) and its 2× bilinear enlargement (640×480);
//! a synthetic texture shifted by (1.7, −0.8) px if the reference data is absent.

use std::path::PathBuf;

use criterion::{criterion_group, criterion_main, Criterion};
use gazestab::flow::{
    Farneback, FarnebackParams, FlowField, GrayImage, SlipConfig, SlipEstimator, Window,
};

fn synthetic(w: usize, h: usize, dx: f64, dy: f64) -> GrayImage {
    let data = (0..h)
        .flat_map(|y| {
            (0..w).map(move |x| {
                let (u, v) = (x as f64 - dx, y as f64 - dy);
                let s = (u * 0.21).sin() * (v * 0.17).cos() + 0.5 * ((u + 2.0 * v) * 0.07).sin();
                (128.0 + 80.0 * s).round() as u8
            })
        })
        .collect();
    GrayImage {
        width: w,
        height: h,
        data,
    }
}

/// 2× enlargement by bilinear interpolation (sample positions (x + ½)/2 − ½).
fn enlarge(img: &GrayImage) -> GrayImage {
    let (w, h) = (img.width * 2, img.height * 2);
    let at = |x: i64, y: i64| {
        let x = x.clamp(0, img.width as i64 - 1) as usize;
        let y = y.clamp(0, img.height as i64 - 1) as usize;
        img.data[y * img.width + x] as f64
    };
    let mut data = Vec::with_capacity(w * h);
    for y in 0..h {
        for x in 0..w {
            let (fx, fy) = ((x as f64 + 0.5) / 2.0 - 0.5, (y as f64 + 0.5) / 2.0 - 0.5);
            let (x0, y0) = (fx.floor(), fy.floor());
            let (ax, ay) = (fx - x0, fy - y0);
            let (x0, y0) = (x0 as i64, y0 as i64);
            let v = (1.0 - ay) * ((1.0 - ax) * at(x0, y0) + ax * at(x0 + 1, y0))
                + ay * ((1.0 - ax) * at(x0, y0 + 1) + ax * at(x0 + 1, y0 + 1));
            data.push(v.round() as u8);
        }
    }
    GrayImage {
        width: w,
        height: h,
        data,
    }
}

fn frames() -> [(GrayImage, GrayImage); 2] {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/reference/farneback");
    match (
        GrayImage::load(dir.join("trans_320x240_f0.png")),
        GrayImage::load(dir.join("trans_320x240_f1.png")),
    ) {
        (Ok(a), Ok(b)) => [(enlarge(&a), enlarge(&b)), (a, b)],
        _ => [
            (
                synthetic(640, 480, 0.0, 0.0),
                synthetic(640, 480, 1.7, -0.8),
            ),
            (
                synthetic(320, 240, 0.0, 0.0),
                synthetic(320, 240, 1.7, -0.8),
            ),
        ],
    }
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
