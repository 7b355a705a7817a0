//! Gaussian basis functions and the forcing term `f(s) = s · Σ ψ_i(s) w_i / Σ ψ_i(s)`, with
//! its two fits: locally weighted regression (LWR) and ridge least squares.
//!
//! * Kernels `ψ_i(s) = exp(−h_i (s − c_i)²)` with centres equally spaced in time,
//!   `c_i = exp(−α_s i/(n−1))`, and widths from the neighbour overlap `o ∈ (0, 1)`:
//!   `h_i = −ln(o) / (c_{i+1} − c_i)²` (the last kernel takes its neighbour's width), so two
//!   neighbouring kernels cross at height `o^{1/4}`.
//! * No `(g − y_0)` amplitude factor.
//! * After the end of the movement (`s < s_end = exp(−α_s)`) the weighted mean is frozen at its
//!   value at `s_end`, so `f(s) = s · φ(s_end)` decays to 0 with the phase and the kernels are
//!   never extrapolated.
//! * LWR (one weight per kernel): `w_i = Σ_k s_k ψ_i(s_k) f_k / Σ_k s_k² ψ_i(s_k)`.
//! * Ridge: `W = argmin Σ_k ‖Φ_k W − f_k‖² + λ‖W‖²` with `Φ_{k,i} = s_k ψ_i(s_k)/Σ_j ψ_j(s_k)`,
//!   solved by a Cholesky factorisation of `ΦᵀΦ + λI` (faer). `λ` is relative:
//!   `λ = ridge · trace(ΦᵀΦ)/n`.

use crate::settings::positive;
use crate::DmpError;
use serde::{Deserialize, Serialize};

/// How the forcing weights are fitted to the demonstration.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
#[non_exhaustive]
pub enum Fit {
    /// Locally weighted regression, one independent weight per kernel (the paper's).
    Lwr,
    /// Ridge least squares over all kernels at once.
    #[default]
    Ridge,
}

/// Exponent beyond which a kernel's activation is taken as 0.
const PSI_CUTOFF: f64 = 40.0;

/// Gaussian kernels over the phase.
///
/// # Examples
/// ```
/// use dmps::GaussianBasis;
/// let b = GaussianBasis::new(10, 5.0, 0.1).unwrap();
/// assert_eq!(b.len(), 10);
/// assert_eq!(b.centres()[0], 1.0);
/// assert!((b.centres()[9] - (-5.0f64).exp()).abs() < 1e-15);
/// ```
/// Serialisable for inspection; not deserialisable (no unchecked way in).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GaussianBasis {
    centres: Vec<f64>,
    widths: Vec<f64>,
}

impl GaussianBasis {
    /// `n ≥ 2` kernels for a canonical system with decay `alpha_s > 0`, neighbours overlapping
    /// at `overlap ∈ (0, 1)`.
    pub fn new(n: usize, alpha_s: f64, overlap: f64) -> Result<Self, DmpError> {
        if n < 2 {
            return Err(DmpError::InvalidSetting {
                name: "n_basis",
                value: n as f64,
                requirement: "at least 2",
            });
        }
        positive("alpha_s", alpha_s)?;
        if !(overlap > 0.0 && overlap < 1.0) {
            return Err(DmpError::InvalidSetting {
                name: "overlap",
                value: overlap,
                requirement: "in (0, 1)",
            });
        }
        let centres: Vec<f64> = (0..n)
            .map(|i| (-alpha_s * i as f64 / (n - 1) as f64).exp())
            .collect();
        let log_overlap = -overlap.ln();
        let mut widths: Vec<f64> = centres
            .windows(2)
            .map(|c| log_overlap / (c[1] - c[0]).powi(2))
            .collect();
        let last = widths.last().copied().unwrap_or(1.0);
        widths.push(last);
        Ok(Self { centres, widths })
    }

    /// Number of kernels.
    pub fn len(&self) -> usize {
        self.centres.len()
    }

    /// Always false (a basis has at least two kernels).
    pub fn is_empty(&self) -> bool {
        self.centres.is_empty()
    }

    /// Kernel centres `c_i` (phase values).
    pub fn centres(&self) -> &[f64] {
        &self.centres
    }

    /// Kernel widths `h_i`.
    pub fn widths(&self) -> &[f64] {
        &self.widths
    }

    /// `ψ_i(s)`, or exactly 0 below `exp(−PSI_CUTOFF)` (≈ 4e-18, negligible against the
    /// nearest kernel, which is ≥ overlap^{1/4} ≥ 0.5 between neighbours), skipping the `exp`.
    fn psi(&self, i: usize, s: f64) -> f64 {
        let d = s - self.centres[i];
        let arg = self.widths[i] * d * d;
        if arg > PSI_CUTOFF {
            0.0
        } else {
            (-arg).exp()
        }
    }

    /// The normalised, phase-weighted activations `Φ_i(s) = s ψ_i(s)/Σ_j ψ_j(s)` into `out`.
    fn activations(&self, s: f64, out: &mut [f64]) {
        let mut sum = 0.0;
        for (i, o) in out.iter_mut().enumerate() {
            *o = self.psi(i, s);
            sum += *o;
        }
        let scale = if sum > 0.0 { s / sum } else { 0.0 };
        for o in out.iter_mut() {
            *o *= scale;
        }
    }
}

/// A multi-dimensional forcing term: one weight per kernel and dimension.
///
/// # Examples
/// ```
/// use dmps::{Fit, ForcingTerm, GaussianBasis};
/// // fit f(s) = s·3 in one dimension, then evaluate it
/// let basis = GaussianBasis::new(20, 5.0, 0.1).unwrap();
/// let phases: Vec<f64> = (0..200).map(|k| (-5.0 * k as f64 / 199.0).exp()).collect();
/// let targets: Vec<f64> = phases.iter().map(|s| 3.0 * s).collect();
/// let f = ForcingTerm::fit(basis, 1, &phases, &targets, Fit::Lwr, 0.0).unwrap();
/// let mut out = [0.0];
/// f.eval(0.5, &mut out);
/// assert!((out[0] - 1.5).abs() < 1e-9);
/// ```
/// Serialisable for inspection; not deserialisable (no unchecked way in).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ForcingTerm {
    basis: GaussianBasis,
    dims: usize,
    /// Row-major `n × dims`.
    weights: Vec<f64>,
    /// Phase below which the weighted mean is frozen (`exp(−α_s)`).
    s_end: f64,
}

impl ForcingTerm {
    /// A forcing term from explicit weights (`weights[i][d]`: kernel `i`, dimension `d`).
    pub fn from_weights(
        basis: GaussianBasis,
        weights: &[Vec<f64>],
        s_end: f64,
    ) -> Result<Self, DmpError> {
        if weights.len() != basis.len() {
            return Err(DmpError::DimensionMismatch {
                field: "weights",
                expected: basis.len(),
                found: weights.len(),
            });
        }
        let dims = weights.first().map_or(0, Vec::len);
        let mut flat = Vec::with_capacity(basis.len() * dims);
        for (i, row) in weights.iter().enumerate() {
            if row.len() != dims {
                return Err(DmpError::DimensionMismatch {
                    field: "weights row",
                    expected: dims,
                    found: row.len(),
                });
            }
            for &value in row {
                if !value.is_finite() {
                    return Err(DmpError::NonFinite {
                        field: "weights",
                        index: i,
                        value,
                    });
                }
            }
            flat.extend_from_slice(row);
        }
        if !(s_end > 0.0 && s_end < 1.0) {
            return Err(DmpError::InvalidSetting {
                name: "s_end",
                value: s_end,
                requirement: "in (0, 1)",
            });
        }
        Ok(Self {
            basis,
            dims,
            weights: flat,
            s_end,
        })
    }

    /// Fits `dims`-dimensional targets (`targets[k*dims + d]` at phase `phases[k]`).
    ///
    /// `ridge` is the relative regularisation of [`Fit::Ridge`] (ignored by LWR).
    pub fn fit(
        basis: GaussianBasis,
        dims: usize,
        phases: &[f64],
        targets: &[f64],
        fit: Fit,
        ridge: f64,
    ) -> Result<Self, DmpError> {
        if targets.len() != phases.len() * dims {
            return Err(DmpError::DimensionMismatch {
                field: "targets",
                expected: phases.len() * dims,
                found: targets.len(),
            });
        }
        let s_end = phases
            .iter()
            .copied()
            .fold(f64::INFINITY, f64::min)
            .clamp(f64::MIN_POSITIVE, 0.5);
        let n = basis.len();
        let weights = match fit {
            Fit::Lwr => {
                let mut num = vec![0.0; n * dims];
                let mut den = vec![0.0; n];
                for (k, &s) in phases.iter().enumerate() {
                    for i in 0..n {
                        let psi = basis.psi(i, s);
                        den[i] += s * s * psi;
                        for d in 0..dims {
                            num[i * dims + d] += s * psi * targets[k * dims + d];
                        }
                    }
                }
                for i in 0..n {
                    for d in 0..dims {
                        num[i * dims + d] = if den[i] > 1e-300 {
                            num[i * dims + d] / den[i]
                        } else {
                            0.0
                        };
                    }
                }
                num
            }
            Fit::Ridge => ridge_fit(&basis, dims, phases, targets, ridge)?,
        };
        Ok(Self {
            basis,
            dims,
            weights,
            s_end,
        })
    }

    /// The basis.
    pub fn basis(&self) -> &GaussianBasis {
        &self.basis
    }

    /// Output dimension.
    pub fn dims(&self) -> usize {
        self.dims
    }

    /// Phase `s_end` below which the weighted mean is frozen.
    pub fn s_end(&self) -> f64 {
        self.s_end
    }

    /// Weights as `weights[i][d]` (kernel `i`, dimension `d`).
    pub fn weights(&self) -> Vec<Vec<f64>> {
        self.weights
            .chunks(self.dims.max(1))
            .map(<[f64]>::to_vec)
            .collect()
    }

    /// `f(s)` into `out` (length `dims`; extra entries are left alone). Allocates nothing.
    pub fn eval(&self, s: f64, out: &mut [f64]) {
        let dims = self.dims.min(out.len());
        let (s_eval, scale) = if s < self.s_end {
            (self.s_end, s / self.s_end)
        } else {
            (s, 1.0)
        };
        for o in out.iter_mut().take(dims) {
            *o = 0.0;
        }
        let mut sum = 0.0;
        for i in 0..self.basis.len() {
            let psi = self.basis.psi(i, s_eval);
            if psi == 0.0 {
                continue;
            }
            sum += psi;
            let row = &self.weights[i * self.dims..i * self.dims + dims];
            for (o, w) in out.iter_mut().zip(row) {
                *o += psi * w;
            }
        }
        let k = if sum > 0.0 { s_eval * scale / sum } else { 0.0 };
        for o in out.iter_mut().take(dims) {
            *o *= k;
        }
    }
}

fn ridge_fit(
    basis: &GaussianBasis,
    dims: usize,
    phases: &[f64],
    targets: &[f64],
    ridge: f64,
) -> Result<Vec<f64>, DmpError> {
    use faer::linalg::solvers::Solve;
    use faer::Mat;
    if !(ridge.is_finite() && ridge >= 0.0) {
        return Err(DmpError::InvalidSetting {
            name: "ridge",
            value: ridge,
            requirement: "finite and ≥ 0",
        });
    }
    let n = basis.len();
    // normal equations ΦᵀΦ and ΦᵀF, accumulated over the few active kernels of each sample
    let mut ata = Mat::<f64>::zeros(n, n);
    let mut atb = Mat::<f64>::zeros(n, dims);
    let mut row = vec![0.0; n];
    for (k, &s) in phases.iter().enumerate() {
        basis.activations(s, &mut row);
        let lo = row.iter().position(|v| *v != 0.0).unwrap_or(n);
        let hi = row.iter().rposition(|v| *v != 0.0).map_or(lo, |i| i + 1);
        for i in lo..hi {
            let ri = row[i];
            for j in lo..hi {
                ata[(i, j)] += ri * row[j];
            }
            for d in 0..dims {
                atb[(i, d)] += ri * targets[k * dims + d];
            }
        }
    }
    let trace: f64 = (0..n).map(|i| ata[(i, i)]).sum();
    let lambda = ridge * trace / n as f64 + 1e-14 * trace / n as f64;
    for i in 0..n {
        ata[(i, i)] += lambda;
    }
    let llt = ata
        .llt(faer::Side::Lower)
        .map_err(|_| DmpError::RidgeFailed { size: n })?;
    let w = llt.solve(&atb);
    let mut out = vec![0.0; n * dims];
    for i in 0..n {
        for d in 0..dims {
            let v = w[(i, d)];
            if !v.is_finite() {
                return Err(DmpError::RidgeFailed { size: n });
            }
            out[i * dims + d] = v;
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn freezes_the_mean_after_the_end() {
        let basis = GaussianBasis::new(10, 5.0, 0.1).unwrap();
        let w: Vec<Vec<f64>> = (0..10).map(|i| vec![i as f64]).collect();
        let f = ForcingTerm::from_weights(basis, &w, (-5.0f64).exp()).unwrap();
        let (mut a, mut b) = ([0.0], [0.0]);
        f.eval(f.s_end(), &mut a);
        f.eval(f.s_end() / 4.0, &mut b);
        assert!((b[0] - a[0] / 4.0).abs() < 1e-15, "{a:?} {b:?}");
        f.eval(0.0, &mut b);
        assert_eq!(b[0], 0.0);
    }

    #[test]
    fn lwr_and_ridge_fit_a_smooth_target() {
        let phases: Vec<f64> = (0..400).map(|k| (-5.0 * k as f64 / 399.0).exp()).collect();
        let target = |s: f64| s * (3.0 * s).sin() * 10.0;
        let t: Vec<f64> = phases.iter().map(|&s| target(s)).collect();
        let worst = |fit: Fit| {
            let basis = GaussianBasis::new(30, 5.0, 0.1).unwrap();
            let f = ForcingTerm::fit(basis, 1, &phases, &t, fit, 1e-12).unwrap();
            let mut out = [0.0];
            phases
                .iter()
                .map(|&s| {
                    f.eval(s, &mut out);
                    (out[0] - target(s)).abs()
                })
                .fold(0.0, f64::max)
        };
        let (lwr, ridge) = (worst(Fit::Lwr), worst(Fit::Ridge));
        // amplitude of the target is 10·max(s·sin 3s) ≈ 1.4
        // normalised narrow kernels are coarse where they are sparse (s ≈ 1): measured 1.61 / 0.40
        assert!(
            ridge < 0.5 && lwr < 2.0 && ridge < lwr / 3.0,
            "lwr {lwr} ridge {ridge}"
        );
    }

    #[test]
    fn rejects_bad_settings() {
        assert!(GaussianBasis::new(1, 5.0, 0.1).is_err());
        assert!(GaussianBasis::new(5, -1.0, 0.1).is_err());
        assert!(GaussianBasis::new(5, 5.0, 1.0).is_err());
        let b = GaussianBasis::new(3, 5.0, 0.1).unwrap();
        assert!(ForcingTerm::from_weights(b.clone(), &[vec![1.0], vec![2.0]], 0.1).is_err());
        assert!(matches!(
            ForcingTerm::from_weights(b.clone(), &[vec![1.0], vec![f64::NAN], vec![0.0]], 0.1),
            Err(DmpError::NonFinite { index: 1, .. })
        ));
        assert!(ForcingTerm::fit(b, 1, &[1.0, 0.5], &[1.0], Fit::Ridge, 0.0).is_err());
    }
}
