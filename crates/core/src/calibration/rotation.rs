//! The IMU's mounting rotation: Wahba's problem solved by SVD (the Kabsch solution).
//!
//! Given pairs `(a_k, r_k)` with `a_k ≈ R·r_k + e_k` (here `a` the gyro afference corrected
//! for bias and scale, `r` the forward model's gyro reafference), the rotation minimising
//! `Σ w_k |a_k − R·r_k|²` is `R = U·diag(1, 1, det(U·Vᵀ))·Vᵀ` with `B = Σ w_k a_k r_kᵀ =
//! U·Σ·Vᵀ`. For a small rotation `δθ` of the solution, `a ≈ R r − [R r]ₓ δθ`, so the
//! information on `δθ` is `J = Σ w_k (|R r_k|² I − (R r_k)(R r_k)ᵀ)` and its covariance
//! `σ² J⁻¹` with `σ²` the residual variance per component. A motion that turns the IMU
//! about one axis only leaves `J` singular: the rotation about that axis is not observed.

use super::observability::Information;
use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};

/// The fitted rotation and what the data said about it.
#[derive(Debug, Clone, PartialEq)]
pub struct RotationFit {
    /// `R` with `a ≈ R·r`.
    pub rotation: UnitQuaternion<f64>,
    /// Standard deviation (rad) of the small rotation about each axis of the frame of `a`.
    pub std_rad: Vector3<f64>,
    /// RMS of `a − R·r` (per component).
    pub residual_rms: f64,
    /// The information on the small rotation `δθ` (`J/σ²`).
    pub information: Information,
}

/// Solves Wahba's problem for `a_k ≈ R·r_k` (equal weights). `None` with fewer than three
/// finite pairs or a degenerate `B` (no motion).
pub fn wahba(a: &[Vector3<f64>], r: &[Vector3<f64>]) -> Option<RotationFit> {
    let mut b = Matrix3::zeros();
    let mut n = 0usize;
    for (x, y) in a.iter().zip(r) {
        if x.iter().chain(y.iter()).all(|v| v.is_finite()) {
            b += x * y.transpose();
            n += 1;
        }
    }
    if n < 3 || b.norm() == 0.0 || !b.norm().is_finite() {
        return None;
    }
    let svd = b.svd(true, true);
    let (u, vt) = (svd.u?, svd.v_t?);
    let d = (u * vt).determinant().signum();
    let m = u * Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, d)) * vt;
    let rot = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(m));
    let mut sse = 0.0;
    let mut j = Matrix3::zeros();
    for (x, y) in a.iter().zip(r) {
        if x.iter().chain(y.iter()).all(|v| v.is_finite()) {
            let ry = rot * y;
            sse += (x - ry).norm_squared();
            j += Matrix3::identity() * ry.norm_squared() - ry * ry.transpose();
        }
    }
    let dof = (3 * n).saturating_sub(3).max(1) as f64;
    let sigma2 = sse / dof;
    let information = Information::from_normal(j, sigma2);
    Some(RotationFit {
        rotation: rot,
        std_rad: information.std(),
        residual_rms: (sse / (3 * n) as f64).sqrt(),
        information,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;
    use nalgebra::Unit;

    fn rates(rng: &mut Rng, n: usize, axes: Vector3<f64>) -> Vec<Vector3<f64>> {
        (0..n)
            .map(|_| Vector3::new(rng.normal(), rng.normal(), rng.normal()).component_mul(&axes))
            .collect()
    }

    #[test]
    fn recovers_a_known_rotation_within_its_stated_uncertainty() {
        let mut rng = Rng::new(7);
        let axis = Unit::new_normalize(Vector3::new(1.0, 1.0, 0.5));
        let truth = UnitQuaternion::from_axis_angle(&axis, 10f64.to_radians());
        let r = rates(&mut rng, 2000, Vector3::repeat(0.5));
        let sigma = 2e-3;
        let a: Vec<_> = r
            .iter()
            .map(|y| truth * y + Vector3::new(rng.normal(), rng.normal(), rng.normal()) * sigma)
            .collect();
        let fit = wahba(&a, &r).unwrap();
        let err = fit.rotation.angle_to(&truth);
        assert!(err < 4.0 * fit.std_rad.norm(), "{err} vs {:?}", fit.std_rad);
        assert!(err.to_degrees() < 0.01, "{}", err.to_degrees());
        assert!((fit.residual_rms - sigma).abs() < 0.2 * sigma);
        assert!(fit.information.condition() < 10.0);
    }

    #[test]
    fn noise_free_is_exact_and_no_motion_gives_none() {
        let truth = UnitQuaternion::from_euler_angles(0.2, -0.1, 0.4);
        let mut rng = Rng::new(1);
        let r = rates(&mut rng, 10, Vector3::repeat(1.0));
        let a: Vec<_> = r.iter().map(|y| truth * y).collect();
        assert!(wahba(&a, &r).unwrap().rotation.angle_to(&truth) < 1e-12);
        let zeros = vec![Vector3::zeros(); 10];
        assert!(wahba(&zeros, &zeros).is_none());
        assert!(wahba(&a[..2], &r[..2]).is_none());
    }

    #[test]
    fn rotation_about_the_only_moving_axis_is_not_observed() {
        // Yaw only: the rotation about z is not determined.
        let mut rng = Rng::new(3);
        let r = rates(&mut rng, 500, Vector3::new(0.0, 0.0, 1.0));
        let a: Vec<_> = r
            .iter()
            .map(|y| y + Vector3::new(rng.normal(), rng.normal(), rng.normal()) * 1e-3)
            .collect();
        let fit = wahba(&a, &r).unwrap();
        assert!(
            fit.std_rad.z > 1e3 * fit.std_rad.x.max(fit.std_rad.y),
            "{:?}",
            fit.std_rad
        );
        assert!(!fit.information.is_well_conditioned());
    }
}
