//! Retinal slip for the OKR: the velocity of the scene's image at the image centre, in rad/s,
//! with a confidence figure so that the controller can ignore untrustworthy estimates.
//!
//! Method: Farnebäck flow ([`Farneback`]) between the two frames at a working resolution of
//! full / `downscale` (default 2), then the **component-wise median** of the flow over the
//! centred window covering `region` of the width and height (default ½, the window of eq. 9).
//! The working resolution is a level of OpenCV's own pyramid of the full-resolution frames
//! (pre-blur, then bilinear resize; level log₂ `downscale`), and the flow there is OpenCV's
//! coarse-to-fine computation stopped after that level
//! ([`Farneback::calc_window_at`]): the estimate from which the full-resolution flow would
//! start. A full-resolution flow with the same parameters therefore contains the slip's:
//! eq. 9's flow in the simulation keeps that level ([`Farneback::set_level_tap`]) and
//! [`SlipEstimator::estimate_from`] reads it, so that the robot's percept and the
//! evaluation's measure cost one computation. The median ignores independently moving objects
//! and border artefacts as long as they cover less than half of the window. The window's
//! **mean** flow is reported too: it is the uniform image motion whose removal leaves the least
//! RMS flow over the window, the very quantity eq. 9 penalises, so a window holding two motions
//! (a moving TV before a still wall) is best stabilised on its mean, not on its majority's
//! motion (`reafference-full` uses it; the paper's methods use the median). It is a 10 %-trimmed
//! mean by default ([`SlipConfig::mean_trim`]), so that gross flow errors (a diverging patch,
//! an occlusion edge) covering up to a tenth of the window on either side do not drag it.
//! `rate = median_flow · downscale / (focal_px · dt_s)` (small angle, as eq. 9; positive u̇ =
//! the scene moves right in the image, positive v̇ = it moves down).
//!
//! Confidence = inlier share × texture factor, where
//! * inlier share: the fraction of window vectors within `max(inlier_px, inlier_rel · |median|)`
//!   of the median (px at full resolution) — low when the window holds several motions;
//! * texture: `g² / (g² + texture_ref²)` with g the RMS intensity gradient (grey levels/px at
//!   the working resolution, of the second frame's pyramid level) over the window — low on
//!   blank walls, where flow is unreliable.
//!
//! Why a ½-resolution field by default — measured with `cargo run --release --example
//! slip_accuracy` (errors in full-resolution px, estimate − truth; one thread; the `trans`
//! pair of `tests/data/farneback`):
//!
//! | working resolution | ref. `trans` pair error (u, v) | synthetic 640×480, shifts 1.9 … 14.6 px | time at 640×480 |
//! |---|---|---|---|
//! | full (`downscale` 1) | (−0.001, +0.000) | up to 0.57 (u; ≈ −3.5 % of the shift) | 7.8 ms |
//! | ½ (default)          | (−0.021, −0.015) | ≤ 0.003 | 2.8 ms |
//! | ¼                    | (+0.023, −0.075) | ≤ 0.016 | 1.2 ms |
//!
//! Half resolution costs about a third of the full field and stays within 0.025 px (≈ 1 % of
//! the 1.9-px reference slip, far below what the OKR gain can use); on the smooth synthetic
//! texture it is far more accurate, because the 11×11 expansion then sees more structure. A
//! central crop was rejected: it saves as much as downscaling but removes the context the
//! pyramid needs for large slips. (Earlier versions made the working frames by a 2×2 box
//! average, with a pyramid of their own: 1.9 ms instead of 2.8 standalone, errors alike; the
//! pyramid level costs nothing when eq. 9's flow is computed anyway.)
//! Limits: slips beyond the pyramid's reach (≈ 15 px per frame at the working
//! resolution) or aliasing on periodic texture give a consistently wrong field that the
//! confidence cannot detect.

use super::error::invalid;
use super::index::central_window;
use super::{Farneback, FarnebackParams, FlowError, FlowField, GrayView, Region};

/// Settings of the [`SlipEstimator`].
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct SlipConfig {
    /// Working resolution = full / `downscale` (1, 2 or 4; default 2): pyramid level
    /// log₂ `downscale` (which needs `params.pyr_scale` = 0.5 and `params.levels` ≥ that level).
    pub downscale: usize,
    /// Side of the centred median window as a fraction of the image side, in (0, 1]
    /// (default 0.5: the eq. 9 window).
    pub region: f64,
    /// Farnebäck parameters of the full-resolution pyramid, followed down to the working level
    /// only (default: the paper's, [`FarnebackParams::PAPER`]: with `downscale` 2 the levels of
    /// 320×240, 160×120 and 80×60 of a 640×480 frame).
    pub params: FarnebackParams,
    /// Absolute inlier radius around the median (px at full resolution; default 0.5).
    pub inlier_px: f64,
    /// Relative inlier radius (fraction of |median|; default 0.2).
    pub inlier_rel: f64,
    /// RMS gradient (grey levels/px) at which the texture factor is ½ (default 3).
    pub texture_ref: f64,
    /// Share of the window's smallest and of its largest values (per component) left out of
    /// the window mean, in [0, 0.5) (default 0.1: the textbook 10 %-trimmed mean, which
    /// ignores gross flow errors up to a tenth of the window on either side and keeps any
    /// motion covering more).
    pub mean_trim: f64,
}

impl Default for SlipConfig {
    fn default() -> Self {
        SlipConfig {
            downscale: 2,
            region: 0.5,
            params: FarnebackParams::PAPER,
            inlier_px: 0.5,
            inlier_rel: 0.2,
            texture_ref: 3.0,
            mean_trim: 0.1,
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
    /// The window's **mean** flow as a rate (rad/s, same convention as `rate_rad_s`): the
    /// uniform image motion that leaves the least RMS flow over the window — the quantity eq. 9
    /// penalises — where the median follows the motion of the window's majority. Trimmed by
    /// [`SlipConfig::mean_trim`] against gross flow errors.
    pub mean_rate_rad_s: [f64; 2],
    /// Mean flow (u, v) over the window, px/frame at full resolution.
    pub mean_flow_px: [f64; 2],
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
    /// The pyramid level of the working resolution: log₂ `downscale`.
    level: usize,
    flow: Farneback,
    field: FlowField,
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
        if !(config.mean_trim >= 0.0 && config.mean_trim < 0.5) {
            return Err(invalid(
                "mean_trim",
                config.mean_trim,
                "must be in [0, 0.5)",
            ));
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
        let level = config.downscale.trailing_zeros() as usize;
        if level > 0 && config.params.pyr_scale != 0.5 {
            return Err(invalid(
                "params.pyr_scale",
                config.params.pyr_scale,
                "must be 0.5 with downscale 2 or 4 (the working resolution is a pyramid level)",
            ));
        }
        if level > config.params.levels as usize {
            return Err(invalid(
                "params.levels",
                config.params.levels,
                "must reach the working resolution: ≥ 1 with downscale 2, ≥ 2 with 4",
            ));
        }
        Ok(SlipEstimator {
            config,
            level,
            flow: Farneback::new(config.params)?,
            field: FlowField::default(),
            values: Vec::new(),
        })
    }

    /// The level tap ([`Farneback::set_level_tap`]) that a flow of `w × h` frames with this
    /// configuration's parameters needs for [`SlipEstimator::estimate_from`]: the working
    /// level and its median window. An error for `downscale` 1 (whose field is the
    /// full-resolution flow itself) and for frames too small.
    pub fn tap_for(&self, w: usize, h: usize) -> Result<(usize, Region), FlowError> {
        if self.level == 0 {
            return Err(invalid(
                "downscale",
                1,
                "must be 2 or 4 to share a flow's coarser level",
            ));
        }
        let (lw, lh) = self.working_size(w, h)?;
        Ok((self.level, self.window(lw, lh)))
    }

    /// The working level's size for `w × h` frames (an error below 32 px a side).
    fn working_size(&self, w: usize, h: usize) -> Result<(usize, usize), FlowError> {
        let small = || FlowError::ImageTooSmall {
            width: w,
            height: h,
            min_side: 32 * self.config.downscale,
        };
        let (lw, lh) = self
            .flow
            .level_size(w, h, self.level)
            .map_err(|_| small())?;
        if lw < 32 || lh < 32 {
            return Err(small());
        }
        Ok((lw, lh))
    }

    /// The median window at the working level (`lw × lh`).
    fn window(&self, lw: usize, lh: usize) -> Region {
        let (cols, rows) = region(lw, lh, self.config.region);
        Region { cols, rows }
    }

    /// The configuration.
    pub fn config(&self) -> &SlipConfig {
        &self.config
    }

    /// Runs the flow on at most `n` threads ([`Farneback::set_max_threads`]).
    pub fn set_max_threads(&mut self, n: usize) {
        self.flow.set_max_threads(n);
    }

    /// The flow of the last [`SlipEstimator::estimate`] (not of
    /// [`SlipEstimator::estimate_from`], whose field is the source's) over its centred window (at the working resolution,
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
        check_camera(focal_px, dt_s)?;
        if (prev.width(), prev.height()) != (next.width(), next.height()) {
            return Err(FlowError::SizeMismatch {
                prev: (prev.width(), prev.height()),
                next: (next.width(), next.height()),
            });
        }
        let (lw, lh) = self.working_size(prev.width(), prev.height())?;
        // The flow of the median window only (the same values as in the whole field).
        let window = self.window(lw, lh);
        self.flow
            .calc_window_at(prev, next, self.level, &window, &mut self.field)?;
        let image = self
            .flow
            .last_level_image(self.level)
            .ok_or_else(|| invalid("level", self.level, "was not computed"))?;
        statistics(
            &self.config,
            &self.field,
            image,
            &window,
            &mut self.values,
            focal_px,
            dt_s,
        )
    }

    /// The slip from a flow computed elsewhere on the same frames: the working level that
    /// `flow`'s last call kept ([`Farneback::set_level_tap`] with [`SlipEstimator::tap_for`]),
    /// e.g. that of eq. 9's full-resolution flow in the simulation, so that the two cost one
    /// computation. The same estimate as [`SlipEstimator::estimate`] up to the rounding of the
    /// box window's running sums; `flow` must have this configuration's parameters.
    pub fn estimate_from(
        &mut self,
        flow: &Farneback,
        focal_px: f64,
        dt_s: f64,
    ) -> Result<SlipEstimate, FlowError> {
        check_camera(focal_px, dt_s)?;
        if *flow.params() != self.config.params {
            return Err(invalid(
                "flow",
                "another estimator",
                "must have the slip configuration's Farnebäck parameters",
            ));
        }
        let missing = || {
            invalid(
                "flow",
                "its last call",
                "must have kept the working level's window (set_level_tap with tap_for)",
            )
        };
        let image = flow.last_level_image(self.level).ok_or_else(missing)?;
        let window = self.window(image.0, image.1);
        let field = flow
            .level_tap()
            .filter(|f| (f.width(), f.height()) == (window.width(), window.height()))
            .ok_or_else(missing)?;
        statistics(
            &self.config,
            field,
            image,
            &window,
            &mut self.values,
            focal_px,
            dt_s,
        )
    }
}

/// Checks the camera's focal length and the frame interval.
fn check_camera(focal_px: f64, dt_s: f64) -> Result<(), FlowError> {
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
    Ok(())
}

/// The estimate from the working level's flow `field` over `window` and that level's image
/// (`(w, h, grey levels)`, for the texture factor); `values` is scratch.
fn statistics(
    config: &SlipConfig,
    field: &FlowField,
    (w, h, img): (usize, usize, &[f32]),
    window: &Region,
    values: &mut Vec<f32>,
    focal_px: f64,
    dt_s: f64,
) -> Result<SlipEstimate, FlowError> {
    let k = config.downscale;
    let d = field.data();
    values.clear();
    values.reserve(d.len());
    for c in 0..2 {
        values.extend(d.iter().skip(c).step_by(2));
    }
    let n = window.width() * window.height();
    let (us, vs) = values.split_at_mut(n);
    let mu = median(us);
    let mv = median(vs);
    let trim = config.mean_trim;
    let (au, av) = (trimmed_mean(us, trim), trimmed_mean(vs, trim));
    // Inliers, in working-resolution px.
    let radius = (config.inlier_px / k as f64).max(config.inlier_rel * mu.hypot(mv));
    let r2 = radius * radius;
    let mut inliers = 0usize;
    for p in d.chunks_exact(2) {
        let (du, dv) = (p[0] as f64 - mu, p[1] as f64 - mv);
        inliers += usize::from(du * du + dv * dv <= r2);
    }
    let inlier_share = inliers as f64 / n as f64;
    let g2 = gradient_energy(w, h, img, window);
    let t2 = config.texture_ref * config.texture_ref;
    let texture = if g2 + t2 > 0.0 { g2 / (g2 + t2) } else { 0.0 };
    let flow_px = [mu * k as f64, mv * k as f64];
    let mean_flow_px = [au * k as f64, av * k as f64];
    let to_rate = 1.0 / (focal_px * dt_s);
    Ok(SlipEstimate {
        rate_rad_s: [flow_px[0] * to_rate, flow_px[1] * to_rate],
        flow_px,
        mean_rate_rad_s: [mean_flow_px[0] * to_rate, mean_flow_px[1] * to_rate],
        mean_flow_px,
        confidence: (inlier_share * texture).clamp(0.0, 1.0),
        inlier_share,
        texture,
    })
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

/// Mean of `v` (0 for an empty slice), summed in f64.
fn mean(v: &[f32]) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    v.iter().map(|&x| f64::from(x)).sum::<f64>() / v.len() as f64
}

/// Mean of `v` without its `frac` smallest and `frac` largest values (`v` reordered).
fn trimmed_mean(v: &mut [f32], frac: f64) -> f64 {
    let n = v.len();
    let k = ((n as f64 * frac) as usize).min(n.saturating_sub(1) / 2);
    if k == 0 {
        return mean(v);
    }
    v.select_nth_unstable_by(k, f32::total_cmp);
    let rest = &mut v[k..];
    let m = rest.len() - k;
    rest.select_nth_unstable_by(m, f32::total_cmp);
    mean(&rest[..m])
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

/// Mean squared central-difference gradient (grey levels²/px²) over `window` of the `w × h`
/// image `img`.
fn gradient_energy(w: usize, h: usize, img: &[f32], window: &Region) -> f64 {
    let mut sum = 0.0f64;
    let mut n = 0usize;
    let xs = window.cols.start.max(1)..window.cols.end.min(w - 1);
    for y in window.rows.start.max(1)..window.rows.end.min(h - 1) {
        let row = |r: usize| &img[r * w..(r + 1) * w];
        let (up, mid, down) = (row(y - 1), row(y), row(y + 1));
        for x in xs.clone() {
            let gx = (mid[x + 1] as f64 - mid[x - 1] as f64) * 0.5;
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
    use crate::GrayImage;
    use std::path::PathBuf;

    fn reference(name: &str) -> GrayImage {
        let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../tests/data/farneback");
        GrayImage::load(dir.join(name)).unwrap_or_else(|e| panic!("reference data missing: {e}"))
    }

    fn texture(w: usize, h: usize, dx: f64, dy: f64) -> Vec<u8> {
        crate::synthetic::sine_texture(w, h, dx, dy, [0.13, 0.11, 0.05]).data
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
        // The 10 %-trimmed mean (the default) leaves out most of the object's 8.3 % of the
        // window (the flow's blur at its edges spreads some of it into the kept values).
        assert!((clean.mean_flow_px[0] - 2.0).abs() < 0.05, "{clean:?}");
        let (du, dv) = (e.mean_flow_px[0] - 2.0, e.mean_flow_px[1]);
        assert!(du.abs() < 0.15 && dv.abs() < 0.15, "{e:?}");
        // The plain mean moves by the object's share of the window: 1600 of the 160×120
        // window's 19200 px, ≈ 8.3 % of (−3 − 2, 2 − 0) = (−0.42, +0.17) (the flow's own blur
        // at the object's edges widens it a little).
        let mut plain = SlipEstimator::new(SlipConfig {
            mean_trim: 0.0,
            ..SlipConfig::default()
        })
        .unwrap();
        let e = plain
            .estimate(va, GrayView::new(w, h, &b).unwrap(), 250.0, 0.033)
            .unwrap();
        let (du, dv) = (e.mean_flow_px[0] - 2.0, e.mean_flow_px[1]);
        assert!(
            (-0.6..-0.25).contains(&du) && (0.1..0.3).contains(&dv),
            "{e:?}"
        );
        let to_rate = 1.0 / (250.0 * 0.033);
        assert!((e.mean_rate_rad_s[0] - e.mean_flow_px[0] * to_rate).abs() < 1e-12);
    }

    #[test]
    fn trimmed_mean_drops_the_tails_only() {
        let mut v: Vec<f32> = (0..100).map(|i| i as f32).collect();
        v.reverse();
        assert_eq!(trimmed_mean(&mut v.clone(), 0.0), 49.5);
        assert_eq!(trimmed_mean(&mut v.clone(), 0.1), 49.5);
        // Ten gross errors on one side: the plain mean moves by about 1000, the trimmed one
        // by about 1.
        for x in v.iter_mut().take(10) {
            *x = 1e4;
        }
        assert!(mean(&v) > 1000.0);
        let t = trimmed_mean(&mut v, 0.1);
        assert!((t - 49.5).abs() < 1.5, "{t}");
        assert_eq!(trimmed_mean(&mut [3.0], 0.4), 3.0);
        assert_eq!(trimmed_mean(&mut [], 0.1), 0.0);
        for bad in [-0.1, 0.5, f64::NAN] {
            assert!(SlipEstimator::new(SlipConfig {
                mean_trim: bad,
                ..SlipConfig::default()
            })
            .is_err());
        }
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
        // The working resolution must be a level of the pyramid.
        let params = |pyr_scale: f64, levels: u32| SlipConfig {
            params: FarnebackParams {
                pyr_scale,
                levels,
                ..FarnebackParams::PAPER
            },
            ..SlipConfig::default()
        };
        let e = SlipEstimator::new(params(0.6, 3)).unwrap_err().to_string();
        assert!(e.contains("params.pyr_scale"), "{e}");
        let e = SlipEstimator::new(params(0.5, 0)).unwrap_err().to_string();
        assert!(e.contains("params.levels"), "{e}");
        assert!(SlipEstimator::new(SlipConfig {
            downscale: 4,
            ..params(0.5, 1)
        })
        .is_err());
        assert!(SlipEstimator::new(SlipConfig {
            downscale: 1,
            ..params(0.6, 0)
        })
        .is_ok());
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

    /// The slip read from eq. 9's flow (its kept half-resolution level) is the estimator's
    /// own, up to the running sums' rounding; a flow without the tap or with other parameters
    /// is refused.
    #[test]
    fn a_shared_flow_gives_the_same_slip() {
        let (w, h) = (320, 240);
        let frames: Vec<Vec<u8>> = (0..3)
            .map(|i| texture(w, h, 1.9 * i as f64, -0.7 * i as f64))
            .collect();
        let view = |i: usize| GrayView::new(w, h, &frames[i]).unwrap();
        let mut own = SlipEstimator::new(SlipConfig::default()).unwrap();
        let mut shared = SlipEstimator::new(SlipConfig::default()).unwrap();
        let mut eq9 = Farneback::new(shared.config().params).unwrap();
        let mut field = FlowField::default();
        eq9.calc_window(view(0), view(1), &Region::central(w, h), &mut field)
            .unwrap();
        assert!(
            shared.estimate_from(&eq9, 250.0, 0.033).is_err(),
            "no tap yet"
        );
        eq9.set_level_tap(Some(shared.tap_for(w, h).unwrap()))
            .unwrap();
        for (a, b) in [(0, 1), (1, 2), (2, 1)] {
            eq9.calc_window(view(a), view(b), &Region::central(w, h), &mut field)
                .unwrap();
            let s = shared.estimate_from(&eq9, 250.0, 0.033).unwrap();
            let o = own.estimate(view(a), view(b), 250.0, 0.033).unwrap();
            for c in 0..2 {
                assert!((s.flow_px[c] - o.flow_px[c]).abs() < 1e-4, "{s:?} vs {o:?}");
            }
            assert!(
                (s.inlier_share - o.inlier_share).abs() < 0.01,
                "{s:?} vs {o:?}"
            );
            assert_eq!(s.texture, o.texture);
            let want = if b > a { [1.9, -0.7] } else { [-1.9, 0.7] };
            assert!((s.flow_px[0] - want[0]).abs() < 0.05, "{s:?}");
            assert!((s.flow_px[1] - want[1]).abs() < 0.05, "{s:?}");
        }
        let other = Farneback::new(FarnebackParams {
            winsize: 21,
            ..FarnebackParams::PAPER
        })
        .unwrap();
        assert!(shared.estimate_from(&other, 250.0, 0.033).is_err());
        let full = SlipEstimator::new(SlipConfig {
            downscale: 1,
            ..SlipConfig::default()
        })
        .unwrap();
        assert!(full.tap_for(w, h).is_err());
    }

    #[test]
    fn median_of_even_and_odd_counts() {
        assert_eq!(median(&mut [3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&mut [4.0, 1.0, 3.0, 2.0]), 2.5);
    }
}
