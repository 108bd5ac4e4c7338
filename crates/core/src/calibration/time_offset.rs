//! Time offsets by a scan of a fit's residual over the offset, refined below one step.
//!
//! `ssr(δ)` is the residual sum of squares of a sensor's fit against the forward model's
//! prediction shifted by `δ` (the prediction evaluated at `stamp − δ`): the offset is its
//! minimum — a cross-correlation that is blind to the sensor's scale, bias and rotation,
//! since each `ssr(δ)` refits them. The grid minimum (step `h`) is refined by the parabola
//! through it and its neighbours, `δ* = δ_j − h·(s₊ − s₋) / (2(s₊ − 2s_j + s₋))`, which is
//! one Gauss–Newton step on `δ`. Near the minimum `ssr(δ) ≈ ssr* + ½·c·(δ − δ*)²` with
//! `c = (s₊ − 2s_j + s₋)/h²`; in least squares `c ≈ 2·Σ(∂e/∂δ)²`, so
//! `Var(δ*) ≈ 2σ²/c` with `σ² = ssr*/(n − p)`. A flat scan (a motion with no rate change, or
//! pure noise) gives a tiny `c` and a huge standard deviation; a minimum on the edge of the
//! scan is reported with an infinite one.

use super::Estimate;

/// The result of a scan.
#[derive(Debug, Clone, PartialEq)]
pub struct OffsetFit {
    /// The offset (s) and its standard deviation.
    pub offset: Estimate,
    /// `ssr` at the refined offset's grid point.
    pub ssr_min: f64,
    /// `ssr` at zero offset (`NaN` if zero is outside the scan or not evaluable).
    pub ssr_zero: f64,
    /// Observations at the minimum.
    pub n: usize,
    /// Curvature `c` of `ssr` at the minimum (1/s²).
    pub curvature: f64,
    /// True if the minimum lies on the edge of the scan (the offset may be larger).
    pub at_edge: bool,
}

/// Scans `ssr(δ) → Some((sum of squares, observations))` over `δ = lo, lo + h, …, hi` and
/// refines the minimum; `params` is the number of parameters each fit estimates (for σ²).
/// `None` if no offset was evaluable or the inputs are not finite.
pub fn scan(
    mut ssr: impl FnMut(f64) -> Option<(f64, usize)>,
    lo: f64,
    hi: f64,
    h: f64,
    params: usize,
) -> Option<OffsetFit> {
    if !(lo.is_finite() && hi.is_finite() && h.is_finite() && h > 0.0 && hi > lo) {
        return None;
    }
    let steps = ((hi - lo) / h).round() as usize;
    if steps > 1_000_000 {
        return None;
    }
    let grid: Vec<f64> = (0..=steps).map(|j| lo + j as f64 * h).collect();
    let values: Vec<Option<(f64, usize)>> = grid
        .iter()
        .map(|&d| ssr(d).filter(|(s, _)| s.is_finite()))
        .collect();
    let (jmin, &(smin, n)) = values
        .iter()
        .enumerate()
        .filter_map(|(j, v)| v.as_ref().map(|v| (j, v)))
        .min_by(|a, b| a.1 .0.total_cmp(&b.1 .0))?;
    let zero = grid.iter().position(|d| d.abs() < 0.5 * h);
    let ssr_zero = zero
        .and_then(|j| values[j].map(|v| v.0))
        .unwrap_or(f64::NAN);
    let neighbours = (jmin > 0 && jmin < steps)
        .then(|| Some((values[jmin - 1]?.0, values[jmin + 1]?.0)))
        .flatten();
    let dof = n.saturating_sub(params).max(1) as f64;
    let sigma2 = smin / dof;
    let (offset, curvature, at_edge) = match neighbours {
        Some((sm, sp)) => {
            let c2 = sp - 2.0 * smin + sm;
            let curvature = c2 / (h * h);
            if c2 > 0.0 {
                let shift = (-h * (sp - sm) / (2.0 * c2)).clamp(-h, h);
                let std = (2.0 * sigma2 / curvature).sqrt();
                (Estimate::new(grid[jmin] + shift, std), curvature, false)
            } else {
                (Estimate::new(grid[jmin], f64::INFINITY), curvature, false)
            }
        }
        None => (Estimate::new(grid[jmin], f64::INFINITY), 0.0, true),
    };
    Some(OffsetFit {
        offset,
        ssr_min: smin,
        ssr_zero,
        n,
        curvature,
        at_edge,
    })
}

/// Linear interpolation of samples `(t_j, x_j)` (times increasing) at `t`; `None` outside
/// `[t_0, t_last]` or across a gap longer than `max_gap` (s).
pub fn interpolate<T>(times: &[f64], values: &[T], t: f64, max_gap: f64) -> Option<T>
where
    T: Copy + std::ops::Mul<f64, Output = T> + std::ops::Add<Output = T>,
{
    if times.is_empty() || !(t >= times[0] && t <= times[times.len() - 1]) {
        return None;
    }
    let j = times.partition_point(|&x| x <= t);
    if j == 0 {
        return Some(values[0]);
    }
    if j >= times.len() {
        return Some(values[times.len() - 1]);
    }
    let (t0, t1) = (times[j - 1], times[j]);
    if t1 - t0 > max_gap {
        return None;
    }
    let w = if t1 > t0 { (t - t0) / (t1 - t0) } else { 0.0 };
    Some(values[j - 1] * (1.0 - w) + values[j] * w)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    /// A sensor `y(t) = g·x(t − δ) + noise` sampled at 100 Hz against the signal x known
    /// at 100 Hz on another grid; the scan refits the gain at each offset.
    fn run(delta: f64, sigma: f64, signal: impl Fn(f64) -> f64) -> Option<OffsetFit> {
        let mut rng = Rng::new(5);
        let tx: Vec<f64> = (0..2000).map(|k| 0.003 + k as f64 * 0.01).collect();
        let x: Vec<f64> = tx.iter().map(|&t| signal(t)).collect();
        let ty: Vec<f64> = (10..1990).map(|k| k as f64 * 0.01).collect();
        let y: Vec<f64> = ty
            .iter()
            .map(|&t| 1.3 * signal(t - delta) + sigma * rng.normal())
            .collect();
        scan(
            |d| {
                let (mut sxx, mut sxy, mut syy, mut n) = (0.0, 0.0, 0.0, 0);
                for (&t, &yv) in ty.iter().zip(&y) {
                    let xv = interpolate(&tx, &x, t - d, 0.05)?;
                    sxx += xv * xv;
                    sxy += xv * yv;
                    syy += yv * yv;
                    n += 1;
                }
                Some((syy - sxy * sxy / sxx, n))
            },
            -0.1,
            0.1,
            0.01,
            1,
        )
    }

    fn chirp(t: f64) -> f64 {
        (2.0 * t).sin() + 0.5 * (7.3 * t).sin() + 0.3 * (13.1 * t + 1.0).sin()
    }

    #[test]
    fn finds_a_sub_sample_offset_within_its_uncertainty() {
        for delta in [0.0, 0.0237, -0.041] {
            let fit = run(delta, 0.01, chirp).unwrap();
            let e = fit.offset;
            assert!((e.value - delta).abs() < 1e-3, "{delta}: {e:?}");
            assert!(e.std < 1e-3 && !fit.at_edge, "{e:?}");
        }
    }

    #[test]
    fn a_constant_signal_or_pure_noise_gives_no_confident_offset() {
        let flat = run(0.02, 0.01, |_| 1.0).unwrap();
        assert!(!flat.offset.is_confident(0.002), "{:?}", flat.offset);
        // Offset beyond the scan: at the edge, not confident.
        let far = run(0.3, 0.01, chirp).unwrap();
        assert!(far.at_edge && !far.offset.is_confident(0.002), "{far:?}");
    }

    #[test]
    fn interpolation_refuses_gaps_and_outside() {
        let t = [0.0, 1.0, 3.0];
        let v = [0.0, 1.0, 3.0];
        assert_eq!(interpolate(&t, &v, 0.5, 1.5), Some(0.5));
        assert_eq!(interpolate(&t, &v, 2.0, 1.5), None);
        assert_eq!(interpolate(&t, &v, -0.1, 1.5), None);
        assert_eq!(interpolate(&t, &v, f64::NAN, 1.5), None);
    }
}
