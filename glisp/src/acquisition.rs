//! The acquisition `a(x) = Ĵ(x)/ΔĴ − δ_E z(x) + δ_G (1 − Ĝ(x)) + δ_S (1 − Ŝ(x)) + ρ·penalty(x)`,
//! its IDW exploration term `z(x) = arctan(1 / Σᵢ 1/dᵢ²)`, the C-GLISp label interpolants and
//! the known constraints.

use crate::surrogate::{dist2, Surrogate};
use crate::{Bounds, GlispError, LinearConstraints};

/// A nonlinear known constraint `g(θ) ≤ 0` (unscaled units, every component).
pub type NonlinearConstraint = Box<dyn Fn(&[f64]) -> Vec<f64> + Send + Sync>;

/// Known constraints, evaluated on scaled points.
pub(crate) struct Known<'a> {
    pub bounds: &'a Bounds,
    pub linear: Option<&'a LinearConstraints>,
    pub nonlinear: Option<&'a NonlinearConstraint>,
}

impl Known<'_> {
    pub(crate) fn is_active(&self) -> bool {
        self.linear.is_some() || self.nonlinear.is_some()
    }

    /// `Σ max(Aθ−b, 0)² + Σ max(g(θ), 0)²`; a non-finite `g` counts as infinitely violated.
    pub(crate) fn violation(&self, x: &[f64]) -> f64 {
        if !self.is_active() {
            return 0.0;
        }
        let theta = self.bounds.unscale_unchecked(x);
        let mut v = self.linear.map_or(0.0, |l| l.violation(&theta));
        if let Some(g) = self.nonlinear {
            for gi in g(&theta) {
                if !gi.is_finite() {
                    return f64::INFINITY;
                }
                if gi > 0.0 {
                    v += gi * gi;
                }
            }
        }
        v
    }

    /// Whether `x` satisfies every known constraint; a non-finite `g` is an error.
    pub(crate) fn check(&self, x: &[f64]) -> Result<bool, GlispError> {
        if !self.is_active() {
            return Ok(true);
        }
        let theta = self.bounds.unscale_unchecked(x);
        if let Some(g) = self.nonlinear {
            for (index, gi) in g(&theta).into_iter().enumerate() {
                if !gi.is_finite() {
                    return Err(GlispError::NonFiniteNonlinear {
                        index,
                        value: gi,
                        theta,
                    });
                }
            }
        }
        Ok(self.violation(x) == 0.0)
    }
}

/// Below this squared distance a point counts as a sample.
const AT_SAMPLE: f64 = 1e-12;

/// Inverse-distance interpolation of 0/1 labels with `w_i = exp(−d_i²)/d_i²`, skipping `skip`.
pub(crate) fn interpolate_labels(
    centres: &[Vec<f64>],
    labels: &[f64],
    x: &[f64],
    skip: Option<usize>,
) -> f64 {
    let mut sw = 0.0;
    let mut swl = 0.0;
    for (i, (c, &l)) in centres.iter().zip(labels).enumerate() {
        if Some(i) == skip {
            continue;
        }
        let d2 = dist2(x, c);
        if d2 < AT_SAMPLE {
            return l;
        }
        let w = (-d2).exp() / d2;
        sw += w;
        swl += w * l;
    }
    if sw > 0.0 && sw.is_finite() {
        swl / sw
    } else {
        1.0
    }
}

/// C-GLISp's adaptive weight: `(1 − s) δ` with `s` the leave-one-out RMS error of the
/// interpolated labels, clamped to `[0, 1]`.
pub(crate) fn adaptive_delta(centres: &[Vec<f64>], labels: &[f64], delta: f64) -> f64 {
    let n = centres.len();
    if n < 2 {
        return delta;
    }
    let sq: f64 = (0..n)
        .map(|i| {
            let e = interpolate_labels(centres, labels, &centres[i], Some(i)) - labels[i];
            e * e
        })
        .sum();
    let s = (sq / n as f64).sqrt().clamp(0.0, 1.0);
    (1.0 - s) * delta
}

/// Labels of unknown constraints and their weights.
pub(crate) struct Labels<'a> {
    pub feasible: &'a [f64],
    pub satisfactory: &'a [f64],
    pub delta_g: f64,
    pub delta_s: f64,
}

/// The acquisition function on scaled points.
pub(crate) struct Acquisition<'a> {
    pub surrogate: Surrogate<'a>,
    /// `1 / ΔĴ`.
    pub inv_range: f64,
    pub delta_e: f64,
    pub labels: Option<Labels<'a>>,
    pub known: &'a Known<'a>,
    pub penalty: f64,
}

impl Acquisition<'_> {
    /// `a(x)`.
    pub(crate) fn eval(&self, x: &[f64]) -> f64 {
        let s = &self.surrogate;
        let e2 = s.epsilon * s.epsilon;
        let mut fhat = 0.0;
        let mut inv_d2 = 0.0;
        let mut at_sample = None;
        let (mut sw, mut swg, mut sws) = (0.0, 0.0, 0.0);
        for (i, (c, b)) in s.centres.iter().zip(s.beta).enumerate() {
            let d2 = dist2(x, c);
            fhat += b * s.rbf.phi(e2 * d2);
            if d2 < AT_SAMPLE {
                at_sample = Some(i);
            } else {
                inv_d2 += 1.0 / d2;
                if let Some(l) = &self.labels {
                    let w = (-d2).exp() / d2;
                    sw += w;
                    swg += w * l.feasible[i];
                    sws += w * l.satisfactory[i];
                }
            }
        }
        let z = if at_sample.is_some() || inv_d2 == 0.0 {
            0.0
        } else {
            (1.0 / inv_d2).atan()
        };
        let mut a = fhat * self.inv_range - self.delta_e * z;
        if let Some(l) = &self.labels {
            let (g, sa) = match at_sample {
                Some(i) => (l.feasible[i], l.satisfactory[i]),
                None if sw > 0.0 && sw.is_finite() => (swg / sw, sws / sw),
                None => (1.0, 1.0),
            };
            a += l.delta_g * (1.0 - g) + l.delta_s * (1.0 - sa);
        }
        if self.known.is_active() {
            a += self.penalty * self.known.violation(x);
        }
        a
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Rbf;

    #[test]
    fn exploration_is_zero_at_samples_and_positive_elsewhere() {
        let b = Bounds::new(vec![-1.0], vec![1.0]).unwrap();
        let known = Known {
            bounds: &b,
            linear: None,
            nonlinear: None,
        };
        let centres = vec![vec![-0.5], vec![0.5]];
        let beta = [0.0, 0.0];
        let a = Acquisition {
            surrogate: Surrogate {
                centres: &centres,
                beta: &beta,
                epsilon: 1.0,
                rbf: Rbf::InverseQuadratic,
            },
            inv_range: 1.0,
            delta_e: 1.0,
            labels: None,
            known: &known,
            penalty: 1000.0,
        };
        assert_eq!(a.eval(&[0.5]), 0.0);
        // z(0) = arctan(1 / (4 + 4)) and a = −z.
        assert!((a.eval(&[0.0]) + (1.0f64 / 8.0).atan()).abs() < 1e-15);
    }

    #[test]
    fn label_interpolant_reproduces_labels_and_adapts_delta() {
        let centres = vec![vec![0.0], vec![1.0], vec![2.0]];
        let labels = [1.0, 0.0, 1.0];
        assert_eq!(interpolate_labels(&centres, &labels, &[1.0], None), 0.0);
        let mid = interpolate_labels(&centres, &labels, &[0.5], None);
        assert!(mid > 0.0 && mid < 1.0);
        // All equal labels predict perfectly: δ unchanged.
        assert_eq!(adaptive_delta(&centres, &[1.0; 3], 0.5), 0.5);
        // Alternating labels are badly predicted: δ reduced.
        let d = adaptive_delta(&centres, &labels, 0.5);
        assert!((0.0..0.5).contains(&d), "{d}");
    }
}
