//! The RBF surrogate `Ĵ(x) = Σᵢ βᵢ φ(ε‖x − xᵢ‖)` in scaled units and its matrix `Φ`.

use crate::Rbf;
use faer::Mat;

/// Squared Euclidean distance.
#[inline]
pub(crate) fn dist2(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum()
}

/// `Φ_ik = φ(ε‖x_i − x_k‖)` for all pairs of `xs`.
pub(crate) fn rbf_matrix(xs: &[Vec<f64>], epsilon: f64, rbf: Rbf) -> Mat<f64> {
    let n = xs.len();
    let e2 = epsilon * epsilon;
    let mut m = Mat::<f64>::zeros(n, n);
    for i in 0..n {
        m[(i, i)] = rbf.phi(0.0);
        for k in (i + 1)..n {
            let v = rbf.phi(e2 * dist2(&xs[i], &xs[k]));
            m[(i, k)] = v;
            m[(k, i)] = v;
        }
    }
    m
}

/// `Φ β`: the surrogate at its own centres.
pub(crate) fn values_at_centres(phi: &Mat<f64>, beta: &[f64]) -> Vec<f64> {
    let b = faer::col::ColRef::from_slice(beta);
    let f = phi * b;
    (0..f.nrows()).map(|i| f[i]).collect()
}

/// A fitted surrogate.
#[derive(Debug, Clone)]
pub(crate) struct Surrogate<'a> {
    pub centres: &'a [Vec<f64>],
    pub beta: &'a [f64],
    pub epsilon: f64,
    pub rbf: Rbf,
}

impl Surrogate<'_> {
    /// `Ĵ(x)`.
    #[cfg(test)]
    pub(crate) fn eval(&self, x: &[f64]) -> f64 {
        let e2 = self.epsilon * self.epsilon;
        self.centres
            .iter()
            .zip(self.beta)
            .map(|(c, b)| b * self.rbf.phi(e2 * dist2(x, c)))
            .sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matrix_is_symmetric_with_unit_diagonal_and_matches_eval() {
        let xs = vec![vec![0.0, 0.0], vec![1.0, 0.0], vec![0.0, -0.5]];
        let m = rbf_matrix(&xs, 2.0, Rbf::InverseQuadratic);
        assert_eq!(m[(0, 0)], 1.0);
        assert_eq!(m[(0, 1)], m[(1, 0)]);
        assert!((m[(0, 1)] - 1.0 / (1.0 + 4.0)).abs() < 1e-15);
        let beta = [0.5, -1.0, 2.0];
        let s = Surrogate {
            centres: &xs,
            beta: &beta,
            epsilon: 2.0,
            rbf: Rbf::InverseQuadratic,
        };
        let f = values_at_centres(&m, &beta);
        for (i, x) in xs.iter().enumerate() {
            assert!((f[i] - s.eval(x)).abs() < 1e-14);
        }
    }
}
