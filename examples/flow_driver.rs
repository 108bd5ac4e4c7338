//! A small driver for load-independent measurements of the Farnebäck flow (e.g. instruction
//! counts under `valgrind --tool=callgrind`): `cargo run --release --example flow_driver --
//! [640|320] [repeat] [box|gauss|slip|stream]` (`stream`: box window, frames alternated
//! so that each call's first frame is the previous call's second one).
//!
//! Frames: the reference `trans` pair (320×240), enlarged 2× bilinearly for 640×480; a
//! synthetic texture shifted by (1.7, −0.8) px if the reference data is absent.

use std::path::PathBuf;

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

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let size: usize = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(640);
    let repeat: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(3);
    let mode = args.get(3).map(String::as_str).unwrap_or("box");
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/reference/farneback");
    let (a, b) = match (
        GrayImage::load(dir.join("trans_320x240_f0.png")),
        GrayImage::load(dir.join("trans_320x240_f1.png")),
    ) {
        (Ok(a), Ok(b)) => (a, b),
        _ => (
            synthetic(320, 240, 0.0, 0.0),
            synthetic(320, 240, 1.7, -0.8),
        ),
    };
    let (a, b) = if size == 640 {
        (enlarge(&a), enlarge(&b))
    } else {
        (a, b)
    };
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
        let stream = mode == "stream";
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
            fb.calc(p.view(), q.view(), &mut flow).expect("flow");
            times.push(t.elapsed().as_secs_f64() * 1e3);
        }
        let mean = times.iter().sum::<f64>() / repeat.max(1) as f64;
        times.sort_by(f64::total_cmp);
        let (min, median) = (times[0], times[times.len() / 2]);
        let c = flow.get(a.width / 2, a.height / 2).expect("centre");
        println!(
            "{}x{} {mode} ({}, {} threads): min {min:.2} / median {median:.2} / mean {mean:.2} ms per call, centre flow {c:?}",
            a.width,
            a.height,
            gazestab::flow::simd_level(),
            rayon::current_num_threads()
        );
    });
}
