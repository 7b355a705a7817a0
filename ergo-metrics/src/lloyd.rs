//! Lloyd's k-means with k-means++ seeding for d-dimensional data (a secondary API: in 1-D use
//! the exact [`crate::two_means`] / [`crate::ckmeans`]).

use crate::error::MetricsError;
use rand::Rng;

/// Settings of [`lloyd`]; check them with [`LloydSettings::validate`] (done by [`lloyd`]).
///
/// # Examples
/// ```
/// let s = ergo_metrics::LloydSettings { k: 3, ..Default::default() };
/// assert!(s.validate().is_ok());
/// assert!(ergo_metrics::LloydSettings { n_init: 0, ..s }.validate().is_err());
/// ```
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct LloydSettings {
    /// Number of clusters (≥ 1). Default 2.
    pub k: usize,
    /// Iteration cap of one run (≥ 1). Default 300 (as scikit-learn).
    pub max_iter: usize,
    /// A run has converged when no centroid moves by more than `tol` (Euclidean, ≥ 0).
    /// Default 1e-12.
    pub tol: f64,
    /// Independent k-means++ restarts; the lowest inertia wins (≥ 1). Default 10.
    pub n_init: usize,
}

impl Default for LloydSettings {
    fn default() -> Self {
        Self {
            k: 2,
            max_iter: 300,
            tol: 1e-12,
            n_init: 10,
        }
    }
}

impl LloydSettings {
    /// Checks the ranges documented on the fields.
    ///
    /// # Errors
    /// [`MetricsError::InvalidSetting`] naming the field.
    pub fn validate(&self) -> Result<(), MetricsError> {
        let bad = |name, value: f64, expected| {
            Err(MetricsError::InvalidSetting {
                name,
                value,
                expected,
            })
        };
        if self.k == 0 {
            return bad("k", 0.0, "at least 1");
        }
        if self.max_iter == 0 {
            return bad("max_iter", 0.0, "at least 1");
        }
        if self.n_init == 0 {
            return bad("n_init", 0.0, "at least 1");
        }
        if !(self.tol.is_finite() && self.tol >= 0.0) {
            return bad("tol", self.tol, "finite and >= 0");
        }
        Ok(())
    }
}

/// The result of [`lloyd`]: the best of the restarts. Not converging within `max_iter` is a
/// status ([`LloydResult::converged`]), not an error.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct LloydResult {
    /// Cluster centres, `k` points of the data's dimension.
    pub centroids: Vec<Vec<f64>>,
    /// Cluster of each point, in input order.
    pub labels: Vec<usize>,
    /// Points per cluster.
    pub sizes: Vec<usize>,
    /// Sum of squared distances of the points to their centre (the k-means objective).
    pub inertia: f64,
    /// Iterations of the winning run.
    pub iterations: usize,
    /// Whether the winning run converged before `max_iter`.
    pub converged: bool,
}

fn dist2(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum()
}

/// Index and squared distance of the nearest centroid.
fn nearest(p: &[f64], centroids: &[Vec<f64>]) -> (usize, f64) {
    let mut best = (0, f64::INFINITY);
    for (j, c) in centroids.iter().enumerate() {
        let d = dist2(p, c);
        if d < best.1 {
            best = (j, d);
        }
    }
    best
}

/// k-means++ seeding: the first centre uniformly, each next one with probability ∝ D².
fn seed_plus_plus<P: AsRef<[f64]>, R: Rng + ?Sized>(
    points: &[P],
    k: usize,
    rng: &mut R,
) -> Vec<Vec<f64>> {
    let n = points.len();
    let mut centroids = vec![points[rng.random_range(0..n)].as_ref().to_vec()];
    let mut d2: Vec<f64> = points
        .iter()
        .map(|p| dist2(p.as_ref(), &centroids[0]))
        .collect();
    while centroids.len() < k {
        let total: f64 = d2.iter().sum();
        let pick = if total > 0.0 {
            let mut r = rng.random::<f64>() * total;
            let mut idx = n - 1;
            for (i, &d) in d2.iter().enumerate() {
                if r < d {
                    idx = i;
                    break;
                }
                r -= d;
            }
            idx
        } else {
            rng.random_range(0..n)
        };
        let c = points[pick].as_ref().to_vec();
        for (d, p) in d2.iter_mut().zip(points) {
            *d = d.min(dist2(p.as_ref(), &c));
        }
        centroids.push(c);
    }
    centroids
}

fn run_once<P: AsRef<[f64]>, R: Rng + ?Sized>(
    points: &[P],
    dim: usize,
    s: &LloydSettings,
    rng: &mut R,
) -> LloydResult {
    let mut centroids = seed_plus_plus(points, s.k, rng);
    let mut labels = vec![0usize; points.len()];
    let mut iterations = 0;
    let mut converged = false;
    while iterations < s.max_iter {
        iterations += 1;
        for (l, p) in labels.iter_mut().zip(points) {
            *l = nearest(p.as_ref(), &centroids).0;
        }
        let mut sums = vec![vec![0.0; dim]; s.k];
        let mut counts = vec![0usize; s.k];
        for (&l, p) in labels.iter().zip(points) {
            counts[l] += 1;
            for (a, v) in sums[l].iter_mut().zip(p.as_ref()) {
                *a += v;
            }
        }
        let mut shift = 0.0f64;
        for j in 0..s.k {
            let new = if counts[j] == 0 {
                // An empty cluster takes the point farthest from its centre.
                let far = labels
                    .iter()
                    .zip(points)
                    .map(|(&l, p)| dist2(p.as_ref(), &centroids[l]))
                    .enumerate()
                    .fold((0, -1.0), |b, (i, d)| if d > b.1 { (i, d) } else { b })
                    .0;
                points[far].as_ref().to_vec()
            } else {
                sums[j].iter().map(|v| v / counts[j] as f64).collect()
            };
            shift = shift.max(dist2(&new, &centroids[j]).sqrt());
            centroids[j] = new;
        }
        if shift <= s.tol {
            converged = true;
            break;
        }
    }
    let mut sizes = vec![0usize; s.k];
    let mut inertia = 0.0;
    for (l, p) in labels.iter_mut().zip(points) {
        let (j, d) = nearest(p.as_ref(), &centroids);
        *l = j;
        sizes[j] += 1;
        inertia += d;
    }
    LloydResult {
        centroids,
        labels,
        sizes,
        inertia,
        iterations,
        converged,
    }
}

/// Lloyd's k-means with k-means++ seeding, `n_init` restarts, the lowest inertia kept.
/// Randomness comes only from `rng` (seed it for reproducible results).
///
/// # Errors
/// [`MetricsError::InvalidSetting`], [`MetricsError::TooFewSamples`] when there are fewer
/// points than `k` or no points, [`MetricsError::DimensionMismatch`] for ragged or
/// zero-dimensional points, [`MetricsError::NonFinitePoint`].
///
/// # Examples
/// ```
/// use rand::SeedableRng;
/// let pts = [[0.0, 0.0], [0.1, 0.0], [5.0, 5.0], [5.1, 5.0]];
/// let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(42);
/// let r = ergo_metrics::lloyd(&pts, &Default::default(), &mut rng)?;
/// assert_eq!(r.labels[0], r.labels[1]);
/// assert_ne!(r.labels[0], r.labels[2]);
/// assert!((r.inertia - 0.01).abs() < 1e-12 && r.converged);
/// # Ok::<(), ergo_metrics::MetricsError>(())
/// ```
pub fn lloyd<P: AsRef<[f64]>, R: Rng + ?Sized>(
    points: &[P],
    settings: &LloydSettings,
    rng: &mut R,
) -> Result<LloydResult, MetricsError> {
    settings.validate()?;
    if points.len() < settings.k.max(1) {
        return Err(MetricsError::TooFewSamples {
            what: "k-means points",
            got: points.len(),
            need: settings.k.max(1),
        });
    }
    let dim = points.first().map_or(0, |p| p.as_ref().len());
    for (index, p) in points.iter().enumerate() {
        let p = p.as_ref();
        if p.len() != dim || dim == 0 {
            return Err(MetricsError::DimensionMismatch {
                index,
                expected: dim,
                got: p.len(),
            });
        }
        if let Some(coord) = p.iter().position(|v| !v.is_finite()) {
            return Err(MetricsError::NonFinitePoint {
                index,
                coord,
                value: p[coord],
            });
        }
    }
    let mut best: Option<LloydResult> = None;
    for _ in 0..settings.n_init {
        let r = run_once(points, dim, settings, rng);
        if best.as_ref().is_none_or(|b| r.inertia < b.inertia) {
            best = Some(r);
        }
    }
    best.ok_or(MetricsError::InvalidSetting {
        name: "n_init",
        value: 0.0,
        expected: "at least 1",
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn rejections() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let s = LloydSettings::default();
        assert!(matches!(
            lloyd(&[[0.0]], &s, &mut rng),
            Err(MetricsError::TooFewSamples {
                got: 1,
                need: 2,
                ..
            })
        ));
        let ragged: Vec<Vec<f64>> = vec![vec![0.0, 1.0], vec![1.0]];
        assert!(matches!(
            lloyd(&ragged, &s, &mut rng),
            Err(MetricsError::DimensionMismatch {
                index: 1,
                expected: 2,
                got: 1
            })
        ));
        assert!(matches!(
            lloyd(&[[0.0, 1.0], [f64::NAN, 0.0]], &s, &mut rng),
            Err(MetricsError::NonFinitePoint {
                index: 1,
                coord: 0,
                ..
            })
        ));
        let bad = LloydSettings { tol: -1.0, ..s };
        assert!(matches!(
            lloyd(&[[0.0], [1.0]], &bad, &mut rng),
            Err(MetricsError::InvalidSetting { name: "tol", .. })
        ));
    }

    #[test]
    fn same_seed_same_result_and_iteration_cap_is_a_status() {
        let pts: Vec<[f64; 2]> = (0..50)
            .map(|i| [f64::from(i % 7), f64::from((i * 13) % 11)])
            .collect();
        let s = LloydSettings {
            k: 4,
            ..Default::default()
        };
        let a = lloyd(&pts, &s, &mut ChaCha8Rng::seed_from_u64(7)).unwrap();
        let b = lloyd(&pts, &s, &mut ChaCha8Rng::seed_from_u64(7)).unwrap();
        assert_eq!(a, b);
        assert_eq!(a.sizes.iter().sum::<usize>(), 50);
        let capped = LloydSettings {
            max_iter: 1,
            n_init: 1,
            ..s
        };
        let c = lloyd(&pts, &capped, &mut ChaCha8Rng::seed_from_u64(7)).unwrap();
        assert_eq!(c.iterations, 1);
        assert!(c.inertia >= a.inertia - 1e-9);
    }
}
