//! Box bounds `θ_l ≤ θ ≤ θ_u`, their validation and the scaling of every coordinate to `[−1, 1]`.

use crate::GlispError;
use serde::{Deserialize, Serialize};

/// Validated box bounds: finite, `lower < upper` per coordinate, dimension ≥ 1.
///
/// All of GLISp works in scaled units `x = (θ − c) / h`, with `c` the centre and `h` the
/// half-width of the box, so that the box becomes `[−1, 1]ⁿ`.
///
/// # Examples
/// ```
/// use glis::Bounds;
/// let b = Bounds::new(vec![0.02, 0.3, 1.0], vec![0.1, 0.7, 1.5])?;
/// let x = b.scale(&[0.1, 0.5, 1.0])?;
/// assert_eq!(x, vec![1.0, 0.0, -1.0]);
/// let theta = b.unscale(&x)?;
/// assert!((theta[1] - 0.5).abs() < 1e-15);
/// assert!(Bounds::new(vec![1.0], vec![0.0]).is_err());
/// # Ok::<(), glis::GlispError>(())
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "RawBounds", into = "RawBounds")]
pub struct Bounds {
    lower: Vec<f64>,
    upper: Vec<f64>,
}

#[derive(Serialize, Deserialize)]
struct RawBounds {
    lower: Vec<f64>,
    upper: Vec<f64>,
}

impl TryFrom<RawBounds> for Bounds {
    type Error = GlispError;
    fn try_from(r: RawBounds) -> Result<Self, GlispError> {
        Bounds::new(r.lower, r.upper)
    }
}

impl From<Bounds> for RawBounds {
    fn from(b: Bounds) -> Self {
        RawBounds {
            lower: b.lower,
            upper: b.upper,
        }
    }
}

impl Bounds {
    /// Checks and stores the bounds.
    ///
    /// # Errors
    /// [`GlispError::EmptyBounds`], [`GlispError::BoundsLength`],
    /// [`GlispError::NonFiniteBound`] or [`GlispError::InvertedBound`].
    pub fn new(lower: Vec<f64>, upper: Vec<f64>) -> Result<Self, GlispError> {
        if lower.len() != upper.len() {
            return Err(GlispError::BoundsLength {
                lower: lower.len(),
                upper: upper.len(),
            });
        }
        if lower.is_empty() {
            return Err(GlispError::EmptyBounds);
        }
        for (index, (&lo, &hi)) in lower.iter().zip(&upper).enumerate() {
            if !lo.is_finite() || !hi.is_finite() {
                return Err(GlispError::NonFiniteBound {
                    index,
                    lower: lo,
                    upper: hi,
                });
            }
            // A box so thin that its half-width underflows cannot be scaled.
            if lo >= hi || (hi - lo) / 2.0 <= 0.0 || !((hi - lo) / 2.0).is_finite() {
                return Err(GlispError::InvertedBound {
                    index,
                    lower: lo,
                    upper: hi,
                });
            }
        }
        Ok(Bounds { lower, upper })
    }

    /// Number of coordinates `n`.
    pub fn dim(&self) -> usize {
        self.lower.len()
    }

    /// Lower bounds `θ_l`.
    pub fn lower(&self) -> &[f64] {
        &self.lower
    }

    /// Upper bounds `θ_u`.
    pub fn upper(&self) -> &[f64] {
        &self.upper
    }

    fn centre_half(&self, i: usize) -> (f64, f64) {
        let (lo, hi) = (self.lower[i], self.upper[i]);
        ((hi + lo) / 2.0, (hi - lo) / 2.0)
    }

    /// Checks that `theta` has the right dimension and finite coordinates.
    ///
    /// # Errors
    /// [`GlispError::DimensionMismatch`] or [`GlispError::NonFinitePoint`].
    pub fn check_point(&self, what: &'static str, theta: &[f64]) -> Result<(), GlispError> {
        if theta.len() != self.dim() {
            return Err(GlispError::DimensionMismatch {
                what,
                expected: self.dim(),
                got: theta.len(),
            });
        }
        if let Some((index, &value)) = theta.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(GlispError::NonFinitePoint { what, index, value });
        }
        Ok(())
    }

    /// Maps `θ` to scaled units `x = (θ − c)/h` (the box becomes `[−1, 1]ⁿ`).
    ///
    /// # Errors
    /// As [`Bounds::check_point`].
    pub fn scale(&self, theta: &[f64]) -> Result<Vec<f64>, GlispError> {
        self.check_point("point to scale", theta)?;
        Ok(self.scale_unchecked(theta))
    }

    /// Maps scaled `x` back to `θ = c + h x`.
    ///
    /// # Errors
    /// As [`Bounds::check_point`].
    pub fn unscale(&self, x: &[f64]) -> Result<Vec<f64>, GlispError> {
        self.check_point("point to unscale", x)?;
        Ok(self.unscale_unchecked(x))
    }

    pub(crate) fn scale_unchecked(&self, theta: &[f64]) -> Vec<f64> {
        theta
            .iter()
            .enumerate()
            .map(|(i, &t)| {
                let (c, h) = self.centre_half(i);
                (t - c) / h
            })
            .collect()
    }

    pub(crate) fn unscale_unchecked(&self, x: &[f64]) -> Vec<f64> {
        x.iter()
            .enumerate()
            .map(|(i, &s)| {
                let (c, h) = self.centre_half(i);
                // Clamp so that rounding never puts a returned point outside the box.
                (c + h * s).clamp(self.lower[i], self.upper[i])
            })
            .collect()
    }

    /// Whether `θ` lies in the box (inclusive).
    pub fn contains(&self, theta: &[f64]) -> bool {
        theta.len() == self.dim()
            && theta
                .iter()
                .zip(self.lower.iter().zip(&self.upper))
                .all(|(&t, (&lo, &hi))| t >= lo && t <= hi)
    }
}

/// Known linear constraints `A θ ≤ b` (unscaled units), validated.
///
/// # Examples
/// ```
/// use glis::LinearConstraints;
/// // θ₀ + θ₁ ≤ 1
/// let c = LinearConstraints::new(vec![vec![1.0, 1.0]], vec![1.0], 2)?;
/// assert!(c.violation(&[0.2, 0.3]) == 0.0);
/// assert!(c.violation(&[1.0, 1.0]) > 0.0);
/// # Ok::<(), glis::GlispError>(())
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LinearConstraints {
    a: Vec<Vec<f64>>,
    b: Vec<f64>,
}

impl LinearConstraints {
    /// Checks shapes (`A` is `m × dim`, `b` has `m` entries) and finiteness.
    ///
    /// # Errors
    /// [`GlispError::LinearConstraintRows`], [`GlispError::LinearConstraintShape`] or
    /// [`GlispError::NonFiniteConstraint`].
    pub fn new(a: Vec<Vec<f64>>, b: Vec<f64>, dim: usize) -> Result<Self, GlispError> {
        let c = LinearConstraints { a, b };
        c.validate(dim)?;
        Ok(c)
    }

    pub(crate) fn validate(&self, dim: usize) -> Result<(), GlispError> {
        if self.a.len() != self.b.len() {
            return Err(GlispError::LinearConstraintRows {
                a_rows: self.a.len(),
                b_rows: self.b.len(),
            });
        }
        for (row, (r, &bv)) in self.a.iter().zip(&self.b).enumerate() {
            if r.len() != dim {
                return Err(GlispError::LinearConstraintShape {
                    row,
                    got: r.len(),
                    expected: dim,
                    rows: self.b.len(),
                });
            }
            if let Some((col, &value)) = r.iter().enumerate().find(|(_, v)| !v.is_finite()) {
                return Err(GlispError::NonFiniteConstraint { row, col, value });
            }
            if !bv.is_finite() {
                return Err(GlispError::NonFiniteConstraint {
                    row,
                    col: dim,
                    value: bv,
                });
            }
        }
        Ok(())
    }

    /// `Σ max(Aθ − b, 0)²`: zero exactly when `θ` satisfies every row.
    pub fn violation(&self, theta: &[f64]) -> f64 {
        self.a
            .iter()
            .zip(&self.b)
            .map(|(r, &bv)| {
                let v = r.iter().zip(theta).map(|(a, t)| a * t).sum::<f64>() - bv;
                if v > 0.0 {
                    v * v
                } else {
                    0.0
                }
            })
            .sum()
    }
}
