//! Focal length and camera roll: least squares of the measured slip against the forward
//! model's predicted slip.
//!
//! The model `m = k·Rot(−ρ)·p` is linear in `(α, β) = (k·cos ρ, −k·sin ρ)`:
//! `m_u = α p_u − β p_v`, `m_v = β p_u + α p_v`. Both unknowns share the normal
//! "matrix" `Σ|p|²` (the problem is isotropic), so `α = Σ m·p / Σ|p|²`,
//! `β = Σ (p_u m_v − p_v m_u) / Σ|p|²`, `Var(α) = Var(β) = σ²/Σ|p|²` with `σ²` the residual
//! variance per component; then `k = √(α² + β²)`, `ρ = −atan2(β, α)`,
//! `std(k) = σ/√Σ|p|²` and `std(ρ) = std(k)/k`. `k` is the true focal length over the
//! configured one (`f_true = k·f_configured`).

use super::Estimate;
use crate::control::ImageRate;

/// The fitted similarity.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CameraFit {
    /// Focal-length factor `k`.
    pub focal_length_factor: Estimate,
    /// Roll `ρ` (rad).
    pub roll_rad: Estimate,
    /// RMS of `m − k·Rot(−ρ)·p` per component (rad/s).
    pub residual_rms: f64,
    /// `Σ|p|²`: the information (times σ²) the motion gave.
    pub excitation: f64,
    /// Pairs used.
    pub n: usize,
}

/// Fits `m ≈ k·Rot(−ρ)·p`. `None` with fewer than three finite pairs or no predicted motion.
pub fn fit_similarity(m: &[ImageRate], p: &[ImageRate]) -> Option<CameraFit> {
    let ok = |x: &ImageRate, y: &ImageRate| x.is_finite() && y.is_finite();
    let (mut spp, mut smp, mut sx, mut n) = (0.0, 0.0, 0.0, 0usize);
    for (x, y) in m.iter().zip(p) {
        if ok(x, y) {
            spp += y.u * y.u + y.v * y.v;
            smp += x.u * y.u + x.v * y.v;
            sx += y.u * x.v - y.v * x.u;
            n += 1;
        }
    }
    if n < 3 || spp <= 0.0 || !spp.is_finite() {
        return None;
    }
    let (alpha, beta) = (smp / spp, sx / spp);
    let mut sse = 0.0;
    for (x, y) in m.iter().zip(p) {
        if ok(x, y) {
            let (pu, pv) = (alpha * y.u - beta * y.v, beta * y.u + alpha * y.v);
            sse += (x.u - pu).powi(2) + (x.v - pv).powi(2);
        }
    }
    let sigma2 = sse / (2 * n - 2).max(1) as f64;
    let k = alpha.hypot(beta);
    let std_k = (sigma2 / spp).sqrt();
    Some(CameraFit {
        focal_length_factor: Estimate::new(k, std_k),
        roll_rad: Estimate::new(
            -beta.atan2(alpha),
            if k > 0.0 { std_k / k } else { f64::INFINITY },
        ),
        residual_rms: (sse / (2 * n) as f64).sqrt(),
        excitation: spp,
        n,
    })
}

/// The residual sum of squares of [`fit_similarity`] with each residual's component along
/// the unit image direction `d_k` left out (a zero `d_k` leaves the sample whole): blind to
/// the image motion of an unmeasured joint whose image direction is known. Returns
/// `(ssr, observations)`.
pub fn projected_ssr(m: &[ImageRate], p: &[ImageRate], d: &[ImageRate]) -> Option<(f64, usize)> {
    use nalgebra::{Matrix2, Vector2};
    let (mut n, mut rhs, mut mm, mut count, mut dims) =
        (Matrix2::zeros(), Vector2::zeros(), 0.0, 0usize, 0usize);
    for ((x, y), dk) in m.iter().zip(p).zip(d) {
        if !(x.is_finite() && y.is_finite() && dk.is_finite()) {
            continue;
        }
        let dv = Vector2::new(dk.u, dk.v);
        let proj = Matrix2::identity() - dv * dv.transpose();
        // m ≈ α·p + β·(−p_v, p_u).
        let g = Matrix2::new(y.u, -y.v, y.v, y.u);
        let xv = Vector2::new(x.u, x.v);
        n += g.transpose() * proj * g;
        rhs += g.transpose() * proj * xv;
        mm += xv.dot(&(proj * xv));
        count += 1;
        dims += if dv.norm_squared() > 0.5 { 1 } else { 2 };
    }
    if count < 3 {
        return None;
    }
    let theta = n.try_inverse()? * rhs;
    Some(((mm - theta.dot(&rhs)).max(0.0), dims))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calibration::rotate_rate;
    use crate::rng::Rng;

    fn predicted(rng: &mut Rng, n: usize, su: f64, sv: f64) -> Vec<ImageRate> {
        (0..n)
            .map(|_| ImageRate::new(su * rng.normal(), sv * rng.normal()))
            .collect()
    }

    #[test]
    fn recovers_focal_length_and_roll_within_stated_uncertainty() {
        let mut rng = Rng::new(21);
        let p = predicted(&mut rng, 900, 0.3, 0.2);
        let (k, rho) = (1.15, 3f64.to_radians());
        let m: Vec<_> = p
            .iter()
            .map(|x| {
                let r = rotate_rate(*x, -rho);
                ImageRate::new(k * r.u + 0.01 * rng.normal(), k * r.v + 0.01 * rng.normal())
            })
            .collect();
        let fit = fit_similarity(&m, &p).unwrap();
        let (fk, fr) = (fit.focal_length_factor, fit.roll_rad);
        assert!(
            (fk.value - k).abs() < 4.0 * fk.std && fk.std < 2e-3,
            "{fk:?}"
        );
        assert!(
            (fr.value - rho).abs() < 4.0 * fr.std && fr.std < 2e-3,
            "{fr:?}"
        );
        assert!((fit.residual_rms - 0.01).abs() < 2e-3);
    }

    #[test]
    fn no_motion_is_none_and_noise_is_not_confident() {
        let zeros = vec![ImageRate::new(0.0, 0.0); 20];
        assert!(fit_similarity(&zeros, &zeros).is_none());
        let mut rng = Rng::new(22);
        let p = predicted(&mut rng, 300, 1e-4, 1e-4);
        let m = predicted(&mut rng, 300, 0.05, 0.05);
        let fit = fit_similarity(&m, &p).unwrap();
        assert!(!fit.focal_length_factor.is_confident(0.01), "{fit:?}");
    }
}
