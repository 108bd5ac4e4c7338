//! Gyro bias and per-axis scale: linear least squares of the gyro afference on the forward
//! model's gyro reafference.
//!
//! Per sensor axis `i`: `a_i = m_iᵀ·r + b_i + e_i`, four unknowns, with the normal matrix
//! `N = Σ [r; 1][r; 1]ᵀ` shared by the three axes and covariance `σ_i² N⁻¹`. With the model
//! `a = S·R_mᵀ·r + b`, the rows are `m_i = s_i·(row i of R_mᵀ)`, so the scale is
//! `s_i = |m_i|` (variance `uᵀ Cov(m_i) u`, `u = m_i/|m_i|`) and the bias `b_i` the
//! intercept. The rotation is then fitted by [`super::rotation::wahba`] on `S⁻¹(a − b)`.

use super::observability::Information;
use super::Estimate;
use nalgebra::{DMatrix, DVector, Matrix3, Matrix4, Vector3, Vector4};

/// The affine fit `a ≈ M·r + b` and the scale and bias read from it.
#[derive(Debug, Clone, PartialEq)]
pub struct AffineFit {
    /// `M` (rows `m_i`).
    pub matrix: Matrix3<f64>,
    /// Bias per axis (rad/s).
    pub bias: [Estimate; 3],
    /// Scale per axis.
    pub scale: [Estimate; 3],
    /// RMS residual per axis.
    pub residual_rms: Vector3<f64>,
    /// Information on `(m_i, b_i)` of each axis (4 parameters: r_x, r_y, r_z, intercept).
    pub information: [Information; 3],
    /// Pairs used.
    pub n: usize,
}

/// Fits `a ≈ M·r + b`. `None` with fewer than five finite pairs.
pub fn fit_affine(a: &[Vector3<f64>], r: &[Vector3<f64>]) -> Option<AffineFit> {
    let mut n = Matrix4::zeros();
    let mut rhs = [Vector4::zeros(); 3];
    let mut count = 0usize;
    for (x, y) in a.iter().zip(r) {
        if !x.iter().chain(y.iter()).all(|v| v.is_finite()) {
            continue;
        }
        let phi = Vector4::new(y.x, y.y, y.z, 1.0);
        n += phi * phi.transpose();
        for i in 0..3 {
            rhs[i] += phi * x[i];
        }
        count += 1;
    }
    if count < 5 {
        return None;
    }
    // Pseudo-inverse through the eigen-decomposition (unobserved directions dropped).
    let info1 = Information::from_dmatrix(DMatrix::from_iterator(4, 4, n.iter().copied()), 1.0);
    let mut pinv = Matrix4::zeros();
    let max = info1.eigenvalues.last().copied().unwrap_or(0.0);
    for (c, &l) in info1.eigenvalues.iter().enumerate() {
        if l > super::observability::RELATIVE_EIGEN_FLOOR * max && l > 0.0 {
            let v = Vector4::from_iterator(info1.eigenvectors.column(c).iter().copied());
            pinv += v * v.transpose() / l;
        }
    }
    let theta: Vec<Vector4<f64>> = rhs.iter().map(|b| pinv * b).collect();
    let mut sse = Vector3::zeros();
    for (x, y) in a.iter().zip(r) {
        if !x.iter().chain(y.iter()).all(|v| v.is_finite()) {
            continue;
        }
        let phi = Vector4::new(y.x, y.y, y.z, 1.0);
        for i in 0..3 {
            sse[i] += (x[i] - theta[i].dot(&phi)).powi(2);
        }
    }
    let dof = (count - 4) as f64;
    let nd = DMatrix::from_iterator(4, 4, n.iter().copied());
    let information = [0, 1, 2].map(|i| Information::from_dmatrix(nd.clone(), sse[i] / dof));
    let matrix = Matrix3::from_fn(|i, k| theta[i][k]);
    let mut bias = [Estimate::new(0.0, f64::INFINITY); 3];
    let mut scale = [Estimate::new(1.0, f64::INFINITY); 3];
    for i in 0..3 {
        let std = information[i].std_all();
        bias[i] = Estimate::new(theta[i][3], std[3]);
        let row = Vector3::new(theta[i][0], theta[i][1], theta[i][2]);
        let s = row.norm();
        let u = if s > 0.0 { row / s } else { Vector3::zeros() };
        // |m_i| depends on every component of the row: one unobserved is enough.
        let cov = &information[i].covariance;
        let unobserved = (0..3).any(|k| !cov[(k, k)].is_finite());
        let var = information[i].variance_along(&DVector::from_vec(vec![u.x, u.y, u.z, 0.0]));
        let std = if s > 0.0 && !unobserved {
            var.max(0.0).sqrt()
        } else {
            f64::INFINITY
        };
        scale[i] = Estimate::new(s, std);
    }
    Some(AffineFit {
        matrix,
        bias,
        scale,
        residual_rms: (sse / count as f64).map(f64::sqrt),
        information,
        n: count,
    })
}

/// The residual sum of squares of the affine fit `a ≈ M·r + b` with each residual's
/// component along the unit vector `w_k` left out (`P_k = I − w_k w_kᵀ`; a zero `w_k`
/// leaves the sample whole): the fit blind to a motion the encoders cannot see whose
/// direction is known, e.g. the sensor-frame axis of an unmeasured platform joint. Returns
/// `(ssr, observations)`; `None` with fewer than five finite samples.
pub fn projected_ssr(
    a: &[Vector3<f64>],
    r: &[Vector3<f64>],
    w: &[Vector3<f64>],
) -> Option<(f64, usize)> {
    use nalgebra::{SMatrix, SVector};
    let mut n = SMatrix::<f64, 12, 12>::zeros();
    let mut rhs = SVector::<f64, 12>::zeros();
    let mut aa = 0.0;
    let mut count = 0usize;
    let mut dims = 0usize;
    for ((x, y), wk) in a.iter().zip(r).zip(w) {
        if !x
            .iter()
            .chain(y.iter())
            .chain(wk.iter())
            .all(|v| v.is_finite())
        {
            continue;
        }
        let p = Matrix3::identity() - wk * wk.transpose();
        // Design D (3×12): row i has r at columns 3i..3i+3 and 1 at column 9+i.
        let mut d = SMatrix::<f64, 3, 12>::zeros();
        for i in 0..3 {
            for j in 0..3 {
                d[(i, 3 * i + j)] = y[j];
            }
            d[(i, 9 + i)] = 1.0;
        }
        let pd = p * d;
        n += d.transpose() * pd;
        let px = p * x;
        rhs += d.transpose() * px;
        aa += x.dot(&px);
        count += 1;
        dims += if wk.norm_squared() > 0.5 { 2 } else { 3 };
    }
    if count < 5 {
        return None;
    }
    let svd = n.svd(true, true);
    let max = svd.singular_values.max();
    let theta = svd.solve(&rhs, 1e-12 * max).ok()?;
    let ssr = (aa - theta.dot(&rhs)).max(0.0);
    Some((ssr, dims))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;
    use nalgebra::UnitQuaternion;

    type Data = (
        Vec<Vector3<f64>>,
        Vec<Vector3<f64>>,
        Vector3<f64>,
        Vector3<f64>,
    );

    fn data(rng: &mut Rng, n: usize, axes: Vector3<f64>, sigma: f64) -> Data {
        let rot = UnitQuaternion::from_euler_angles(0.1, 0.05, -0.08);
        let s = Vector3::new(1.04, 0.97, 1.01);
        let b = Vector3::new(0.01, -0.004, 0.002);
        let r: Vec<_> = (0..n)
            .map(|_| Vector3::new(rng.normal(), rng.normal(), rng.normal()).component_mul(&axes))
            .collect();
        let a = r
            .iter()
            .map(|y| {
                (rot.inverse() * y).component_mul(&s)
                    + b
                    + Vector3::new(rng.normal(), rng.normal(), rng.normal()) * sigma
            })
            .collect();
        (a, r, s, b)
    }

    #[test]
    fn recovers_bias_and_scale_within_stated_uncertainty() {
        let mut rng = Rng::new(11);
        let (a, r, s, b) = data(&mut rng, 3000, Vector3::repeat(0.5), 2e-3);
        let fit = fit_affine(&a, &r).unwrap();
        for i in 0..3 {
            let (e, t) = (fit.scale[i], s[i]);
            assert!(
                (e.value - t).abs() < 4.0 * e.std && e.std < 1e-3,
                "{i}: {e:?} vs {t}"
            );
            let (e, t) = (fit.bias[i], b[i]);
            assert!(
                (e.value - t).abs() < 4.0 * e.std && e.std < 1e-4,
                "{i}: {e:?} vs {t}"
            );
        }
    }

    #[test]
    fn an_axis_without_motion_has_no_confident_scale() {
        let mut rng = Rng::new(12);
        // Only yaw moves: the x and y scales are not excited, and neither is z's, which the
        // mounting's tilt confounds (only s_z·cos(tilt) is seen); the bias still is.
        let (a, r, _, b) = data(&mut rng, 2000, Vector3::new(0.0, 0.0, 1.0), 1e-3);
        let fit = fit_affine(&a, &r).unwrap();
        assert!(
            fit.scale.iter().all(|s| !s.is_confident(0.01)),
            "{:?}",
            fit.scale
        );
        for i in 0..3 {
            assert!(fit.bias[i].is_confident(1e-4) && (fit.bias[i].value - b[i]).abs() < 1e-3);
        }
        assert!(fit.information[0].condition().is_infinite());
    }

    #[test]
    fn pure_noise_gives_no_confident_scale() {
        let mut rng = Rng::new(13);
        let r: Vec<_> = (0..2000)
            .map(|_| Vector3::new(rng.normal(), rng.normal(), rng.normal()) * 0.5)
            .collect();
        let a: Vec<_> = (0..2000)
            .map(|_| Vector3::new(rng.normal(), rng.normal(), rng.normal()) * 0.5)
            .collect();
        let fit = fit_affine(&a, &r).unwrap();
        // The fitted "scale" is only noise; its std is of the order of the value itself.
        for e in fit.scale {
            assert!(e.value < 0.2 && e.std > 0.1 * e.value, "{e:?}");
        }
        assert!(fit_affine(&a[..3], &r[..3]).is_none());
    }
}

#[cfg(test)]
mod projected_tests {
    use super::*;
    use crate::rng::Rng;

    #[test]
    fn a_motion_along_the_left_out_direction_does_not_count() {
        let mut rng = Rng::new(31);
        let r: Vec<Vector3<f64>> = (0..500)
            .map(|_| Vector3::new(rng.normal(), rng.normal(), rng.normal()))
            .collect();
        let w = vec![Vector3::z(); 500];
        // An unseen motion along z: large residual unprojected, none projected.
        let a: Vec<Vector3<f64>> = r
            .iter()
            .map(|y| y * 1.02 + Vector3::z() * rng.normal())
            .collect();
        let (ssr, n) = projected_ssr(&a, &r, &w).unwrap();
        assert!(ssr < 1e-18 && n == 1000, "{ssr}");
        let (full, _) = projected_ssr(&a, &r, &vec![Vector3::zeros(); 500]).unwrap();
        assert!(full > 100.0, "{full}");
    }
}
