//! What a motion told a fit about its parameters: the information matrix `N/σ²` of a linear
//! (or linearised) least-squares problem, its condition number, and each parameter's
//! standard deviation. A direction of the parameter space whose eigenvalue is below
//! [`RELATIVE_EIGEN_FLOOR`] of the largest (or zero) carries no information: the parameters
//! along it get an infinite standard deviation, so no estimate is reported as confident
//! ("not excited by the motion") instead of a guess.

use nalgebra::{DMatrix, DVector, Matrix3, Vector3};

/// Eigenvalues below this fraction of the largest count as zero (no information).
pub const RELATIVE_EIGEN_FLOOR: f64 = 1e-9;

/// A parameter whose component in an unobserved direction exceeds this is unobserved
/// (smaller components come from noise tilting the null direction).
pub const UNOBSERVED_COMPONENT: f64 = 0.05;

/// Condition numbers above this are ill-conditioned (some combination barely observed).
pub const ILL_CONDITIONED: f64 = 1e6;

/// The information of a fit on its `n` parameters.
#[derive(Debug, Clone, PartialEq)]
pub struct Information {
    /// Eigenvalues of the normal matrix `N` (ascending).
    pub eigenvalues: Vec<f64>,
    /// Eigenvectors (columns, same order).
    pub eigenvectors: DMatrix<f64>,
    /// Residual variance `σ²` per observation.
    pub sigma2: f64,
    /// Covariance `σ² N⁺` (pseudo-inverse; unobserved directions are infinite on the
    /// diagonal of every parameter they touch).
    pub covariance: DMatrix<f64>,
}

impl Information {
    /// From a normal matrix `N = Σ JᵀJ` (3×3) and the residual variance.
    pub fn from_normal(n: Matrix3<f64>, sigma2: f64) -> Information {
        Information::from_dmatrix(DMatrix::from_iterator(3, 3, n.iter().copied()), sigma2)
    }

    /// From any square normal matrix and the residual variance.
    pub fn from_dmatrix(n: DMatrix<f64>, sigma2: f64) -> Information {
        let dim = n.nrows();
        let sym = (&n + n.transpose()) * 0.5;
        let finite = sym.iter().all(|v| v.is_finite()) && sigma2.is_finite();
        if !finite || dim == 0 {
            return Information {
                eigenvalues: vec![0.0; dim],
                eigenvectors: DMatrix::identity(dim, dim),
                sigma2,
                covariance: DMatrix::from_element(dim, dim, f64::INFINITY),
            };
        }
        let eig = nalgebra::SymmetricEigen::new(sym);
        let mut order: Vec<usize> = (0..dim).collect();
        order.sort_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]));
        let values: Vec<f64> = order.iter().map(|&i| eig.eigenvalues[i]).collect();
        let vectors = DMatrix::from_fn(dim, dim, |r, c| eig.eigenvectors[(r, order[c])]);
        let max = values.last().copied().unwrap_or(0.0).max(0.0);
        let mut cov = DMatrix::<f64>::zeros(dim, dim);
        let mut unobserved = vec![false; dim];
        for (c, &l) in values.iter().enumerate() {
            let v = vectors.column(c);
            if l > RELATIVE_EIGEN_FLOOR * max && l > 0.0 {
                cov += (v * v.transpose()) * (sigma2 / l);
            } else {
                for (p, flag) in unobserved.iter_mut().enumerate() {
                    if v[p].abs() > UNOBSERVED_COMPONENT {
                        *flag = true;
                    }
                }
            }
        }
        for (p, &u) in unobserved.iter().enumerate() {
            if u {
                for k in 0..dim {
                    cov[(p, k)] = f64::INFINITY;
                    cov[(k, p)] = f64::INFINITY;
                }
            }
        }
        Information {
            eigenvalues: values,
            eigenvectors: vectors,
            sigma2,
            covariance: cov,
        }
    }

    /// Standard deviation of each of the first three parameters (for 3-parameter fits).
    pub fn std(&self) -> Vector3<f64> {
        let s = self.std_all();
        Vector3::new(
            s.first().copied().unwrap_or(f64::INFINITY),
            s.get(1).copied().unwrap_or(f64::INFINITY),
            s.get(2).copied().unwrap_or(f64::INFINITY),
        )
    }

    /// Standard deviation of every parameter.
    pub fn std_all(&self) -> Vec<f64> {
        (0..self.covariance.nrows())
            .map(|i| self.covariance[(i, i)].max(0.0).sqrt())
            .collect()
    }

    /// Largest over smallest eigenvalue (∞ if the smallest is ≤ 0).
    pub fn condition(&self) -> f64 {
        match (self.eigenvalues.first(), self.eigenvalues.last()) {
            (Some(&lo), Some(&hi)) if lo > 0.0 => hi / lo,
            _ => f64::INFINITY,
        }
    }

    /// True if the condition number is below [`ILL_CONDITIONED`].
    pub fn is_well_conditioned(&self) -> bool {
        self.condition() < ILL_CONDITIONED
    }

    /// Variance of the linear combination `uᵀ·θ` (∞ if it touches an unobserved direction).
    pub fn variance_along(&self, u: &DVector<f64>) -> f64 {
        let mut v = 0.0;
        for i in 0..u.len() {
            for k in 0..u.len() {
                let c = self.covariance[(i, k)];
                if u[i] != 0.0 && u[k] != 0.0 {
                    v += u[i] * c * u[k];
                }
            }
        }
        v
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unobserved_direction_gives_infinite_std_and_condition() {
        let n = Matrix3::from_diagonal(&Vector3::new(100.0, 4.0, 0.0));
        let info = Information::from_normal(n, 1.0);
        let s = info.std();
        assert!((s.x - 0.1).abs() < 1e-12 && (s.y - 0.5).abs() < 1e-12);
        assert!(s.z.is_infinite());
        assert!(info.condition().is_infinite() && !info.is_well_conditioned());
        let good = Information::from_normal(Matrix3::identity() * 9.0, 1.0);
        assert!((good.condition() - 1.0).abs() < 1e-12 && good.is_well_conditioned());
        assert!((good.std().x - 1.0 / 3.0).abs() < 1e-12);
    }

    #[test]
    fn non_finite_input_is_no_information() {
        let mut n = Matrix3::identity();
        n[(0, 1)] = f64::NAN;
        let info = Information::from_normal(n, 1.0);
        assert!(info.std().iter().all(|s| s.is_infinite()));
    }
}
