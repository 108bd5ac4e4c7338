//! Retinal slip for the OKR: the velocity of the scene's image at the image centre, in rad/s,
//! with a confidence figure so that the controller can ignore untrustworthy estimates.
//!
//! Method: Farnebäck flow ([`Farneback`]) between the two frames, on the frames reduced by
//! `downscale` (box average of `downscale × downscale` pixels, default 2), then the
//! **component-wise median** of the flow over the centred window covering `region` of the width
//! and height (default ½, the window of eq. 9). The median ignores independently moving
//! objects and border artefacts as long as they cover less than half of the window.
//! `rate = median_flow · downscale / (focal_px · dt_s)` (small angle, as eq. 9; positive u̇ =
//! the scene moves right in the image, positive v̇ = it moves down).
//!
//! Confidence = inlier share × texture factor, where
//! * inlier share: the fraction of window vectors within `max(inlier_px, inlier_rel · |median|)`
//!   of the median (px at full resolution) — low when the window holds several motions;
//! * texture: `g² / (g² + texture_ref²)` with g the RMS intensity gradient (grey levels/px at
//!   the working resolution) over the window — low on blank walls, where flow is unreliable.
//!
//! Why a ½-resolution field by default — measured (median of 15 calls, 2-core machine under
//! load from other builds; errors in full-resolution px):
//!
//! | working resolution | ref. `trans` pair error (u, v) | synthetic 640×480, shifts 1.7 … 14.6 px | time at 640×480 |
//! |---|---|---|---|
//! | full (`downscale` 1) | (−0.001, −0.001) | 0.015 … 0.107 | ≈ 58 ms |
//! | ½ (default)          | (−0.018, −0.013) | 0.006 … 0.008 | ≈ 8 ms |
//! | ¼                    | (+0.028, −0.038) | 0.015 … 0.020 | ≈ 2 ms |
//!
//! Half resolution costs a quarter of the full field and stays within 0.02 px (≈ 1 % of the
//! 1.9-px reference slip, far below what the OKR gain can use); on smooth scenes it is even
//! more accurate, because the 11×11 expansion then sees more structure. Levels 2 and 3 give the
//! same results at ½ (320×240 allows only 2 anyway), so 2 is the default. A central crop was
//! rejected: it saves as much as downscaling but removes the context the pyramid needs for
//! large slips. (What is computed now is the window's flow with all of that context:
//! [`Farneback::calc_window`] gives the values of the whole field there, for about half its
//! cost: 1.6 vs 2.9 ms at 320×240 on one thread, `cargo bench --bench flow -- stream_1thread`.)
//! Limits: slips beyond the pyramid's reach (≈ 15 px per frame at the working
//! resolution) or aliasing on periodic texture give a consistently wrong field that the
//! confidence cannot detect.

use super::error::invalid;
use super::index::central_window;
use super::{Farneback, FarnebackParams, FlowError, FlowField, GrayView, Region};

/// Settings of the [`SlipEstimator`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SlipConfig {
    /// Working resolution = full / `downscale` (1, 2 or 4; default 2).
    pub downscale: usize,
    /// Side of the centred median window as a fraction of the image side, in (0, 1]
    /// (default 0.5: the eq. 9 window).
    pub region: f64,
    /// Farnebäck parameters at the working resolution (default: the paper's, with 2 levels).
    pub params: FarnebackParams,
    /// Absolute inlier radius around the median (px at full resolution; default 0.5).
    pub inlier_px: f64,
    /// Relative inlier radius (fraction of |median|; default 0.2).
    pub inlier_rel: f64,
    /// RMS gradient (grey levels/px) at which the texture factor is ½ (default 3).
    pub texture_ref: f64,
}

impl Default for SlipConfig {
    fn default() -> Self {
        SlipConfig {
            downscale: 2,
            region: 0.5,
            params: FarnebackParams {
                levels: 2,
                ..FarnebackParams::PAPER
            },
            inlier_px: 0.5,
            inlier_rel: 0.2,
            texture_ref: 3.0,
        }
    }
}

/// One slip estimate.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SlipEstimate {
    /// Image-centre velocity (u̇, v̇) of the scene in rad/s (u̇ > 0: moves right, v̇ > 0: down).
    pub rate_rad_s: [f64; 2],
    /// Median flow (u, v) over the window, px/frame at full resolution.
    pub flow_px: [f64; 2],
    /// Trust in the estimate, in [0, 1]: `inlier_share × texture`.
    pub confidence: f64,
    /// Fraction of window vectors that agree with the median, in [0, 1].
    pub inlier_share: f64,
    /// Texture factor in [0, 1] (see the module docs).
    pub texture: f64,
}

/// Retinal-slip estimator with a reusable workspace: after the first call at a given frame
/// size, [`SlipEstimator::estimate`] allocates nothing (on a rayon worker thread; see
/// [`Farneback`]).
#[derive(Debug)]
pub struct SlipEstimator {
    config: SlipConfig,
    flow: Farneback,
    field: FlowField,
    small: [Vec<u8>; 2],
    values: Vec<f32>,
}

impl SlipEstimator {
    /// A new estimator; checks the configuration.
    pub fn new(config: SlipConfig) -> Result<Self, FlowError> {
        if ![1, 2, 4].contains(&config.downscale) {
            return Err(invalid("downscale", config.downscale, "must be 1, 2 or 4"));
        }
        if !(config.region > 0.0 && config.region <= 1.0) {
            return Err(invalid("region", config.region, "must be in (0, 1]"));
        }
        for (name, v) in [
            ("inlier_px", config.inlier_px),
            ("inlier_rel", config.inlier_rel),
            ("texture_ref", config.texture_ref),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(invalid(name, v, "must be a finite number ≥ 0"));
            }
        }
        if config.params.use_initial_flow {
            return Err(invalid(
                "params.use_initial_flow",
                true,
                "is not supported by the slip estimator",
            ));
        }
        Ok(SlipEstimator {
            config,
            flow: Farneback::new(config.params)?,
            field: FlowField::default(),
            small: [Vec::new(), Vec::new()],
            values: Vec::new(),
        })
    }

    /// The configuration.
    pub fn config(&self) -> &SlipConfig {
        &self.config
    }

    /// Runs the flow on at most `n` threads ([`Farneback::set_max_threads`]).
    pub fn set_max_threads(&mut self, n: usize) {
        self.flow.set_max_threads(n);
    }

    /// The flow of the last estimate over its centred window (at the working resolution,
    /// px/frame there): pixel (i, j) is the working image's pixel (x₀ + i, y₀ + j) of the
    /// window.
    pub fn last_field(&self) -> &FlowField {
        &self.field
    }

    /// Slip between `prev` and `next`, taken `dt_s` seconds apart by a camera of focal length
    /// `focal_px` (pixels at full resolution).
    pub fn estimate(
        &mut self,
        prev: GrayView<'_>,
        next: GrayView<'_>,
        focal_px: f64,
        dt_s: f64,
    ) -> Result<SlipEstimate, FlowError> {
        if !(focal_px.is_finite() && focal_px > 0.0) {
            return Err(invalid(
                "focal_px",
                focal_px,
                "must be a positive number of pixels",
            ));
        }
        if !(dt_s.is_finite() && dt_s > 0.0) {
            return Err(invalid(
                "dt_s",
                dt_s,
                "must be a positive number of seconds",
            ));
        }
        if (prev.width(), prev.height()) != (next.width(), next.height()) {
            return Err(FlowError::SizeMismatch {
                prev: (prev.width(), prev.height()),
                next: (next.width(), next.height()),
            });
        }
        let k = self.config.downscale;
        let (w, h) = (prev.width() / k, prev.height() / k);
        if w < 32 || h < 32 {
            return Err(FlowError::ImageTooSmall {
                width: prev.width(),
                height: prev.height(),
                min_side: 32 * k,
            });
        }
        // The flow of the median window only (the same values as in the whole field).
        let (xs, ys) = region(w, h, self.config.region);
        let window = Region {
            cols: xs.clone(),
            rows: ys.clone(),
        };
        if k == 1 {
            self.flow
                .calc_window(prev, next, &window, &mut self.field)?;
        } else {
            let [a, b] = &mut self.small;
            shrink(prev, k, a);
            shrink(next, k, b);
            let (va, vb) = (GrayView::new(w, h, a)?, GrayView::new(w, h, b)?);
            self.flow.calc_window(va, vb, &window, &mut self.field)?;
        }
        let view = if k == 1 {
            prev
        } else {
            GrayView::new(w, h, &self.small[0])?
        };
        let d = self.field.data();
        self.values.clear();
        self.values.reserve(d.len());
        for c in 0..2 {
            self.values.extend(d.iter().skip(c).step_by(2));
        }
        let n = xs.len() * ys.len();
        let (us, vs) = self.values.split_at_mut(n);
        let mu = median(us);
        let mv = median(vs);
        // Inliers, in working-resolution px.
        let radius = (self.config.inlier_px / k as f64).max(self.config.inlier_rel * mu.hypot(mv));
        let r2 = radius * radius;
        let mut inliers = 0usize;
        for p in d.chunks_exact(2) {
            let (du, dv) = (p[0] as f64 - mu, p[1] as f64 - mv);
            inliers += usize::from(du * du + dv * dv <= r2);
        }
        let inlier_share = inliers as f64 / n as f64;
        let g2 = gradient_energy(view, xs, ys);
        let t2 = self.config.texture_ref * self.config.texture_ref;
        let texture = if g2 + t2 > 0.0 { g2 / (g2 + t2) } else { 0.0 };
        let flow_px = [mu * k as f64, mv * k as f64];
        let to_rate = 1.0 / (focal_px * dt_s);
        Ok(SlipEstimate {
            rate_rad_s: [flow_px[0] * to_rate, flow_px[1] * to_rate],
            flow_px,
            confidence: (inlier_share * texture).clamp(0.0, 1.0),
            inlier_share,
            texture,
        })
    }
}

/// The centred window covering `frac` of each side (the eq. 9 window for ½).
fn region(w: usize, h: usize, frac: f64) -> (std::ops::Range<usize>, std::ops::Range<usize>) {
    if frac == 0.5 {
        return central_window(w, h);
    }
    let side = |n: usize| {
        let len = ((n as f64 * frac).round() as usize).clamp(1, n);
        let start = (n - len) / 2;
        start..start + len
    };
    (side(w), side(h))
}

/// Median of `v` (reordered); the mean of the two middle values for an even count.
fn median(v: &mut [f32]) -> f64 {
    let n = v.len();
    let (_, &mut hi, _) = v.select_nth_unstable_by(n / 2, f32::total_cmp);
    if n % 2 == 1 {
        return hi as f64;
    }
    let lo = v[..n / 2].iter().copied().fold(f32::NEG_INFINITY, f32::max);
    (lo as f64 + hi as f64) / 2.0
}

/// Box-average reduction by `k` (rounded to nearest), into `out` (resized).
fn shrink(src: GrayView<'_>, k: usize, out: &mut Vec<u8>) {
    match k {
        2 => shrink_by::<2>(src, out),
        4 => shrink_by::<4>(src, out),
        _ => shrink_by::<1>(src, out),
    }
}

/// [`shrink`] for a compile-time factor (a loop the compiler vectorizes).
fn shrink_by<const K: usize>(src: GrayView<'_>, out: &mut Vec<u8>) {
    let (w, h) = (src.width() / K, src.height() / K);
    out.resize(w * h, 0);
    let area = (K * K) as u32;
    for (y, dst) in out.chunks_exact_mut(w.max(1)).enumerate().take(h) {
        let rows: [&[u8]; K] = std::array::from_fn(|j| &src.row(y * K + j)[..w * K]);
        for (x, o) in dst.iter_mut().enumerate() {
            let mut s = 0u32;
            for row in &rows {
                for &v in &row[x * K..x * K + K] {
                    s += v as u32;
                }
            }
            *o = ((s + area / 2) / area) as u8;
        }
    }
}

/// Mean squared central-difference gradient (grey levels²/px²) over the window.
fn gradient_energy(
    img: GrayView<'_>,
    xs: std::ops::Range<usize>,
    ys: std::ops::Range<usize>,
) -> f64 {
    let (w, h) = (img.width(), img.height());
    let mut sum = 0.0f64;
    let mut n = 0usize;
    for y in ys.start.max(1)..ys.end.min(h - 1) {
        let (up, row, down) = (img.row(y - 1), img.row(y), img.row(y + 1));
        for x in xs.start.max(1)..xs.end.min(w - 1) {
            let gx = (row[x + 1] as f64 - row[x - 1] as f64) * 0.5;
            let gy = (down[x] as f64 - up[x] as f64) * 0.5;
            sum += gx * gx + gy * gy;
            n += 1;
        }
    }
    if n == 0 {
        0.0
    } else {
        sum / n as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::flow::GrayImage;
    use std::path::PathBuf;

    fn reference(name: &str) -> GrayImage {
        let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/reference/farneback");
        GrayImage::load(dir.join(name)).unwrap_or_else(|e| panic!("reference data missing: {e}"))
    }

    fn texture(w: usize, h: usize, dx: f64, dy: f64) -> Vec<u8> {
        crate::flow::synthetic::sine_texture(w, h, dx, dy, [0.13, 0.11, 0.05]).data
    }

    #[test]
    fn reference_translation_and_sign_convention() {
        let (a, b) = (
            reference("trans_320x240_f0.png"),
            reference("trans_320x240_f1.png"),
        );
        let mut est = SlipEstimator::new(SlipConfig::default()).unwrap();
        let (f, dt) = (300.0, 1.0 / 30.0);
        let e = est.estimate(a.view(), b.view(), f, dt).unwrap();
        // The second frame is the first shifted by (1.7, −0.8) px: right and up.
        assert!(
            (e.flow_px[0] - 1.7).abs() < 0.05 && (e.flow_px[1] + 0.8).abs() < 0.05,
            "{e:?}"
        );
        assert!((e.rate_rad_s[0] - e.flow_px[0] / (f * dt)).abs() < 1e-12);
        assert!(e.rate_rad_s[0] > 0.0 && e.rate_rad_s[1] < 0.0);
        assert!(e.confidence > 0.8, "{e:?}");
        let (a, b) = (
            reference("rot_320x240_f0.png"),
            reference("rot_320x240_f1.png"),
        );
        let e = est.estimate(a.view(), b.view(), f, dt).unwrap();
        // A rotation about the centre: no slip at the centre.
        assert!(
            e.flow_px[0].abs() < 0.05 && e.flow_px[1].abs() < 0.05,
            "{e:?}"
        );
    }

    #[test]
    fn blank_scene_is_untrustworthy() {
        let (w, h) = (160, 120);
        let a = vec![100u8; w * h];
        let mut est = SlipEstimator::new(SlipConfig::default()).unwrap();
        let v = GrayView::new(w, h, &a).unwrap();
        let e = est.estimate(v, v, 200.0, 0.04).unwrap();
        assert!(e.confidence < 0.05 && e.texture < 0.05, "{e:?}");
    }

    #[test]
    fn a_moving_object_does_not_drag_the_median() {
        let (w, h) = (320, 240);
        let a = texture(w, h, 0.0, 0.0);
        let mut b = texture(w, h, 2.0, 0.0);
        let mut est = SlipEstimator::new(SlipConfig::default()).unwrap();
        let va = GrayView::new(w, h, &a).unwrap();
        let clean = est
            .estimate(va, GrayView::new(w, h, &b).unwrap(), 250.0, 0.033)
            .unwrap();
        // An object of 40×40 px (8 % of the central window) moves by (−3, +2) instead.
        let moved = texture(w, h, -3.0, 2.0);
        for y in 100..140 {
            for x in 130..170 {
                b[y * w + x] = moved[y * w + x];
            }
        }
        let e = est
            .estimate(va, GrayView::new(w, h, &b).unwrap(), 250.0, 0.033)
            .unwrap();
        assert!((clean.flow_px[0] - 2.0).abs() < 0.05, "{clean:?}");
        assert!(
            (e.flow_px[0] - 2.0).abs() < 0.1 && e.flow_px[1].abs() < 0.1,
            "{e:?}"
        );
        assert!(
            e.inlier_share < clean.inlier_share - 0.1,
            "{e:?} vs clean {clean:?}"
        );
    }

    #[test]
    fn configuration_and_inputs_are_checked() {
        assert!(SlipEstimator::new(SlipConfig {
            downscale: 3,
            ..SlipConfig::default()
        })
        .is_err());
        assert!(SlipEstimator::new(SlipConfig {
            region: 0.0,
            ..SlipConfig::default()
        })
        .is_err());
        assert!(SlipEstimator::new(SlipConfig {
            texture_ref: f64::NAN,
            ..SlipConfig::default()
        })
        .is_err());
        let mut est = SlipEstimator::new(SlipConfig::default()).unwrap();
        let a = vec![0u8; 40 * 40];
        let v = GrayView::new(40, 40, &a).unwrap();
        assert!(matches!(
            est.estimate(v, v, 200.0, 0.03),
            Err(FlowError::ImageTooSmall { .. })
        ));
        let big = vec![0u8; 80 * 80];
        let v = GrayView::new(80, 80, &big).unwrap();
        assert!(est.estimate(v, v, 0.0, 0.03).is_err());
        assert!(est.estimate(v, v, 200.0, -1.0).is_err());
    }

    #[test]
    fn median_of_even_and_odd_counts() {
        assert_eq!(median(&mut [3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&mut [4.0, 1.0, 3.0, 2.0]), 2.5);
    }
}
