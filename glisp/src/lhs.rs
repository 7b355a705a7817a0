//! Maximin Latin hypercube design of the `N̄` initial samples in `[−1, 1]ⁿ`, rejecting points
//! that violate the known constraints.

use crate::surrogate::dist2;
use crate::GlispError;
use rand::seq::SliceRandom;
use rand::Rng;

/// One random Latin hypercube of `m` points.
fn latin_hypercube<R: Rng>(m: usize, dim: usize, rng: &mut R) -> Vec<Vec<f64>> {
    let mut pts = vec![vec![0.0; dim]; m];
    let mut perm: Vec<usize> = (0..m).collect();
    for d in 0..dim {
        perm.shuffle(rng);
        for (i, p) in pts.iter_mut().enumerate() {
            let u: f64 = rng.random();
            p[d] = -1.0 + 2.0 * (perm[i] as f64 + u) / m as f64;
        }
    }
    pts
}

fn min_pairwise(pts: &[Vec<f64>]) -> f64 {
    let mut best = f64::INFINITY;
    for i in 0..pts.len() {
        for k in (i + 1)..pts.len() {
            best = best.min(dist2(&pts[i], &pts[k]));
        }
    }
    best
}

/// The design with the largest minimum pairwise distance among `designs` random ones; each
/// design keeps the first `n` feasible points of a hypercube that grows until it has them.
pub(crate) fn maximin_design<R: Rng, F: FnMut(&[f64]) -> Result<bool, GlispError>>(
    n: usize,
    dim: usize,
    designs: usize,
    rng: &mut R,
    mut feasible: F,
) -> Result<Vec<Vec<f64>>, GlispError> {
    const MAX_POINTS: usize = 100_000;
    let mut best: Option<(f64, Vec<Vec<f64>>)> = None;
    for _ in 0..designs {
        let mut m = n;
        let design = loop {
            let cand = latin_hypercube(m, dim, rng);
            let mut keep = Vec::with_capacity(n);
            for p in cand {
                if keep.len() == n {
                    break;
                }
                if feasible(&p)? {
                    keep.push(p);
                }
            }
            if keep.len() == n {
                break keep;
            }
            if m >= MAX_POINTS {
                return Err(GlispError::InfeasibleInitialDesign {
                    found: keep.len(),
                    needed: n,
                    tried: m,
                });
            }
            m = (m * 4).min(MAX_POINTS);
        };
        let score = min_pairwise(&design);
        if best.as_ref().is_none_or(|(s, _)| score > *s) {
            best = Some((score, design));
        }
    }
    best.map(|(_, d)| d).ok_or(GlispError::InvalidSetting {
        field: "lhs_designs",
        value: 0.0,
        reason: "must be ≥ 1",
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn one_point_per_stratum_in_each_coordinate() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let pts = latin_hypercube(6, 3, &mut rng);
        for d in 0..3 {
            let mut bins: Vec<usize> = pts
                .iter()
                .map(|p| ((p[d] + 1.0) / 2.0 * 6.0).floor() as usize)
                .collect();
            bins.sort_unstable();
            assert_eq!(bins, vec![0, 1, 2, 3, 4, 5]);
        }
    }

    #[test]
    fn maximin_is_at_least_as_spread_as_a_single_design_and_feasible() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let pts = maximin_design(6, 2, 30, &mut rng, |p| Ok(p[0] + p[1] <= 0.0)).unwrap();
        assert_eq!(pts.len(), 6);
        assert!(pts.iter().all(|p| p[0] + p[1] <= 0.0));
        let mut rng1 = ChaCha8Rng::seed_from_u64(7);
        let one = maximin_design(6, 2, 1, &mut rng1, |p| Ok(p[0] + p[1] <= 0.0)).unwrap();
        assert!(min_pairwise(&pts) >= min_pairwise(&one));
    }

    #[test]
    fn infeasible_everywhere_is_an_error() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let r = maximin_design(3, 2, 2, &mut rng, |_| Ok(false));
        assert!(matches!(
            r,
            Err(GlispError::InfeasibleInitialDesign { found: 0, .. })
        ));
    }
}
