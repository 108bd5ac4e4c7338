//! Accuracy against OpenCV 5.1 on the reference pairs in `tests/data/farneback` (made by
//! `scripts/make-flow-reference.sh`, described in its README.md): mean |ours − OpenCV| ≤ 1e-3 px and max ≤ 0.05 px per component
//! over the whole image, box and Gaussian windows; and the stabilization index (eq. 9) of the
//! ground truth against an independent computation.
//!
//! Run with `cargo test --release -- --nocapture` to see the figures.

use std::path::PathBuf;

use gazestab::flow::{
    read_flo, stabilization_index, Farneback, FarnebackParams, FlowField, GrayImage, Window,
};

fn reference_dir() -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/farneback");
    assert!(
        dir.join("README.md").is_file(),
        "reference data not found at {} (it is part of the repository)",
        dir.display()
    );
    dir
}

fn scenes(dir: &std::path::Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .filter_map(|e| {
            let name = e.ok()?.file_name().into_string().ok()?;
            name.strip_suffix("_f0.png").map(str::to_owned)
        })
        .collect();
    names.sort();
    assert!(!names.is_empty(), "no *_f0.png pairs in {}", dir.display());
    names
}

/// (mean, max) of |a − b| per component (u, v).
fn diff(a: &FlowField, b: &FlowField) -> ([f64; 2], [f64; 2]) {
    assert_eq!((a.width(), a.height()), (b.width(), b.height()));
    let (mut sum, mut max) = ([0.0f64; 2], [0.0f64; 2]);
    for (p, q) in a.data().chunks_exact(2).zip(b.data().chunks_exact(2)) {
        for c in 0..2 {
            let d = (p[c] as f64 - q[c] as f64).abs();
            sum[c] += d;
            max[c] = max[c].max(d);
        }
    }
    let n = (a.width() * a.height()) as f64;
    ([sum[0] / n, sum[1] / n], max)
}

#[test]
fn matches_opencv_on_every_reference_pair() {
    let dir = reference_dir();
    let mut failures = Vec::new();
    for scene in scenes(&dir) {
        let f0 = GrayImage::load(dir.join(format!("{scene}_f0.png"))).unwrap();
        let f1 = GrayImage::load(dir.join(format!("{scene}_f1.png"))).unwrap();
        for (window, tag) in [(Window::Box, "box"), (Window::Gaussian, "gauss")] {
            let want = read_flo(dir.join(format!("{scene}_opencv_{tag}.flo"))).unwrap();
            let mut fb = Farneback::new(FarnebackParams {
                window,
                ..FarnebackParams::PAPER
            })
            .unwrap();
            let got = fb.compute(f0.view(), f1.view()).unwrap();
            let (mean, max) = diff(&got, &want);
            println!(
                "{scene:>14} {tag:<5} mean |Δu| {:.2e} |Δv| {:.2e}   max |Δu| {:.2e} |Δv| {:.2e} px",
                mean[0], mean[1], max[0], max[1]
            );
            if mean.iter().any(|&m| m > 1e-3) || max.iter().any(|&m| m > 0.05) {
                failures.push(format!("{scene} {tag}: mean {mean:?} max {max:?}"));
            }
        }
    }
    assert!(failures.is_empty(), "outside tolerance: {failures:#?}");
}

/// Eq. (9) on the ground-truth fields, against a direct computation written out here.
#[test]
fn stabilization_index_of_ground_truth() {
    let dir = reference_dir();
    let (focal_px, rate_hz) = (300.0, 30.0);
    for scene in scenes(&dir) {
        let gt = read_flo(dir.join(format!("{scene}_gt.flo"))).unwrap();
        let (w, h) = (gt.width(), gt.height());
        let mut sq = Vec::new();
        for y in h / 4..h / 4 + h / 2 {
            for x in w / 4..w / 4 + w / 2 {
                let [u, v] = gt.get(x, y).unwrap();
                sq.push((u as f64).hypot(v as f64).powi(2));
            }
        }
        let rms = (sq.iter().sum::<f64>() / sq.len() as f64).sqrt();
        let want = rms / focal_px * rate_hz * 180.0 / std::f64::consts::PI;
        let got = stabilization_index(&gt, focal_px, rate_hz).unwrap();
        println!("{scene:>14} eq. 9 index of ground truth: {got:.4} deg/s");
        assert!(
            (got - want).abs() <= 1e-9 * want.max(1.0),
            "{scene}: {got} vs {want}"
        );
        if scene.starts_with("trans") {
            // Pure translation (1.7, −0.8) px/frame.
            let exact = (1.7f64.hypot(0.8) / focal_px * rate_hz).to_degrees();
            assert!((got - exact).abs() < 1e-3 * exact, "{got} vs {exact}");
        }
    }
}
