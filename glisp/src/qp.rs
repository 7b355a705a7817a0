//! The GLISp convex QP for the RBF weights `β` ("SolveConvexProblem"), solved with clarabel.
//!
//! ```text
//! min_{β, s ≥ 0}  ½ λ ‖β‖² + Σ_h c_h s_h
//!   Ĵ(θ_i) − Ĵ(θ_j) ≤ −σ + s_h      if θ_i was better than θ_j
//!   |Ĵ(θ_i) − Ĵ(θ_j)| ≤ σ + s_h     if θ_i was as good as θ_j
//! ```
//! with `Ĵ(θ_i) = Σ_k β_k Φ_ik`, `Φ_ik = φ(ε‖θ_i − θ_k‖)`, `c_h = 1`, or `best_pair_weight`
//! for pairs containing the current best.

use crate::optimizer::Preference;
use crate::GlispError;
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT::NonnegativeConeT,
};
use faer::Mat;

/// One answered comparison in sample indices: `first` compared with `second`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Pair {
    pub first: usize,
    pub second: usize,
    pub preference: Preference,
}

impl Pair {
    /// `(better, worse)` indices, or `None` for "as good".
    pub(crate) fn ordered(&self) -> Option<(usize, usize)> {
        match self.preference {
            Preference::Better => Some((self.first, self.second)),
            Preference::Worse => Some((self.second, self.first)),
            Preference::Same => None,
        }
    }

    /// Whether surrogate values `f` (indexed by sample) reproduce this answer with margin `σ`.
    pub(crate) fn predicted(&self, f: &[f64], sigma: f64) -> bool {
        match self.ordered() {
            Some((b, w)) => f[b] <= f[w] - sigma,
            None => (f[self.first] - f[self.second]).abs() <= sigma,
        }
    }
}

/// Parameters of one QP.
#[derive(Debug, Clone, Copy)]
pub(crate) struct QpParams {
    pub lambda: f64,
    pub sigma: f64,
    pub best_pair_weight: f64,
    pub max_iter: u32,
    /// Only reported in errors.
    pub epsilon: f64,
}

/// Solution of the QP: weights and one slack per answer.
#[derive(Debug, Clone)]
pub(crate) struct QpSolution {
    pub beta: Vec<f64>,
    #[cfg_attr(not(test), allow(dead_code))]
    pub slack: Vec<f64>,
}

/// Solves the QP for the `n × n` RBF matrix `phi` and the answers `pairs` (indices `< n`).
/// With no answers the solution is `β = 0` (the exact optimum), without calling the solver.
pub(crate) fn fit_weights(
    phi: &Mat<f64>,
    pairs: &[Pair],
    best: usize,
    p: &QpParams,
) -> Result<QpSolution, GlispError> {
    let n = phi.nrows();
    let m = pairs.len();
    if m == 0 {
        return Ok(QpSolution {
            beta: vec![0.0; n],
            slack: Vec::new(),
        });
    }
    let nv = n + m;
    // P: λ on the β block (upper triangular = diagonal).
    let (pi, pv): (Vec<usize>, Vec<f64>) = if p.lambda > 0.0 {
        ((0..n).collect(), vec![p.lambda; n])
    } else {
        (Vec::new(), Vec::new())
    };
    let pmat = CscMatrix::new_from_triplets(nv, nv, pi.clone(), pi, pv);
    let mut q = vec![0.0; nv];
    for (h, pair) in pairs.iter().enumerate() {
        q[n + h] = if pair.first == best || pair.second == best {
            p.best_pair_weight
        } else {
            1.0
        };
    }
    let mut ri = Vec::new();
    let mut ci = Vec::new();
    let mut vals = Vec::new();
    let mut b = Vec::new();
    let mut row = 0usize;
    let mut push_diff = |row: usize, i: usize, j: usize, sign: f64, h: usize| {
        for k in 0..n {
            let d = sign * (phi[(i, k)] - phi[(j, k)]);
            if d != 0.0 {
                ri.push(row);
                ci.push(k);
                vals.push(d);
            }
        }
        ri.push(row);
        ci.push(n + h);
        vals.push(-1.0);
    };
    for (h, pair) in pairs.iter().enumerate() {
        match pair.ordered() {
            Some((bi, wi)) => {
                push_diff(row, bi, wi, 1.0, h);
                b.push(-p.sigma);
                row += 1;
            }
            None => {
                push_diff(row, pair.first, pair.second, 1.0, h);
                b.push(p.sigma);
                push_diff(row + 1, pair.first, pair.second, -1.0, h);
                b.push(p.sigma);
                row += 2;
            }
        }
    }
    for h in 0..m {
        ri.push(row + h);
        ci.push(n + h);
        vals.push(-1.0);
        b.push(0.0);
    }
    let rows = row + m;
    let amat = CscMatrix::new_from_triplets(rows, nv, ri, ci, vals);
    let settings = DefaultSettings {
        verbose: false,
        max_iter: p.max_iter,
        ..DefaultSettings::default()
    };
    let cones = [NonnegativeConeT(rows)];
    let mut solver =
        DefaultSolver::new(&pmat, &q, &amat, &b, &cones, settings).map_err(|source| {
            GlispError::QpSetup {
                samples: n,
                answers: m,
                source,
            }
        })?;
    solver.solve();
    let status = solver.solution.status;
    let ok = matches!(status, SolverStatus::Solved | SolverStatus::AlmostSolved)
        && solver.solution.x.iter().all(|v| v.is_finite());
    if !ok {
        return Err(GlispError::QpSolver {
            status,
            samples: n,
            answers: m,
            epsilon: p.epsilon,
        });
    }
    let x = &solver.solution.x;
    Ok(QpSolution {
        beta: x[..n].to_vec(),
        slack: x[n..].iter().map(|s| s.max(0.0)).collect(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::surrogate::rbf_matrix;
    use crate::Rbf;
    use proptest::prelude::*;

    fn params() -> QpParams {
        QpParams {
            lambda: 1e-6,
            sigma: 0.1,
            best_pair_weight: 10.0,
            max_iter: 100,
            epsilon: 1.0,
        }
    }

    fn values(phi: &Mat<f64>, beta: &[f64]) -> Vec<f64> {
        (0..phi.nrows())
            .map(|i| (0..phi.ncols()).map(|k| phi[(i, k)] * beta[k]).sum())
            .collect()
    }

    #[test]
    fn consistent_answers_are_reproduced_without_slack() {
        let xs = vec![vec![-1.0], vec![0.0], vec![1.0]];
        let phi = rbf_matrix(&xs, 1.0, Rbf::InverseQuadratic);
        // 1 better than 0, 2 worse than 1.
        let pairs = [
            Pair {
                first: 1,
                second: 0,
                preference: Preference::Better,
            },
            Pair {
                first: 2,
                second: 1,
                preference: Preference::Worse,
            },
        ];
        let sol = fit_weights(&phi, &pairs, 1, &params()).unwrap();
        let f = values(&phi, &sol.beta);
        assert!(f[1] <= f[0] - 0.1 + 1e-6, "{f:?}");
        assert!(f[1] <= f[2] - 0.1 + 1e-6, "{f:?}");
        assert!(sol.slack.iter().all(|&s| s < 1e-6), "{:?}", sol.slack);
    }

    #[test]
    fn contradictory_answers_need_slack() {
        let xs = vec![vec![-1.0], vec![1.0]];
        let phi = rbf_matrix(&xs, 1.0, Rbf::InverseQuadratic);
        let pairs = [
            Pair {
                first: 1,
                second: 0,
                preference: Preference::Better,
            },
            Pair {
                first: 0,
                second: 1,
                preference: Preference::Better,
            },
        ];
        let sol = fit_weights(&phi, &pairs, 1, &params()).unwrap();
        // The two constraints sum to 0 ≤ −2σ + s₁ + s₂.
        assert!(sol.slack[0] + sol.slack[1] >= 0.2 - 1e-6, "{:?}", sol.slack);
    }

    #[test]
    fn solver_failure_is_a_typed_error_with_status() {
        let xs = vec![vec![-1.0], vec![0.0], vec![1.0]];
        let phi = rbf_matrix(&xs, 1.0, Rbf::InverseQuadratic);
        let pairs = [Pair {
            first: 1,
            second: 0,
            preference: Preference::Same,
        }];
        let p = QpParams {
            max_iter: 1,
            ..params()
        };
        match fit_weights(&phi, &pairs, 1, &p) {
            Err(GlispError::QpSolver {
                status, answers, ..
            }) => {
                assert_eq!(status, SolverStatus::MaxIterations);
                assert_eq!(answers, 1);
            }
            other => panic!("expected a QpSolver error, got {other:?}"),
        }
    }

    #[test]
    fn no_answers_gives_zero_weights() {
        let phi = rbf_matrix(&[vec![0.0], vec![0.5]], 1.0, Rbf::Gaussian);
        let sol = fit_weights(&phi, &[], 0, &params()).unwrap();
        assert_eq!(sol.beta, vec![0.0, 0.0]);
    }

    proptest! {
        /// Every answered preference holds up to its slack (and σ).
        #[test]
        fn qp_solution_satisfies_answers_up_to_slack(
            pts in proptest::collection::vec(proptest::collection::vec(-1.0f64..1.0, 2), 3..9),
            prefs in proptest::collection::vec(0u8..3, 8),
            eps in 0.1f64..5.0,
        ) {
            let n = pts.len();
            let phi = rbf_matrix(&pts, eps, Rbf::InverseQuadratic);
            let mut best = 0;
            let mut pairs = Vec::new();
            for k in 1..n {
                let preference = [Preference::Better, Preference::Same, Preference::Worse][prefs[k - 1] as usize];
                pairs.push(Pair { first: k, second: best, preference });
                if preference == Preference::Better { best = k; }
            }
            let sol = fit_weights(&phi, &pairs, best, &params()).unwrap();
            let f = values(&phi, &sol.beta);
            let tol = 1e-5 * (1.0 + sol.beta.iter().map(|b| b.abs()).sum::<f64>());
            for (h, pr) in pairs.iter().enumerate() {
                let s = sol.slack[h];
                prop_assert!(s >= 0.0);
                match pr.ordered() {
                    Some((b, w)) => prop_assert!(f[b] - f[w] <= -0.1 + s + tol, "pair {h}: {} vs {}", f[b], f[w]),
                    None => prop_assert!((f[pr.first] - f[pr.second]).abs() <= 0.1 + s + tol),
                }
            }
        }
    }
}
