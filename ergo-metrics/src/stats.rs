//! Descriptive statistics: mean, standard deviation with a chosen `ddof`, and summaries.

use crate::error::MetricsError;

/// Arithmetic mean of a non-empty slice (two-pass corrected, so it matches numpy to rounding).
pub(crate) fn mean(values: &[f64]) -> f64 {
    let n = values.len() as f64;
    let m = values.iter().sum::<f64>() / n;
    // One correction pass removes most of the rounding error of the naive sum.
    let corr = values.iter().map(|v| v - m).sum::<f64>() / n;
    m + corr
}

/// Sum of squared deviations from the mean (the within-cluster sum of squares of one cluster).
pub(crate) fn sum_sq_dev(values: &[f64], mean: f64) -> f64 {
    values.iter().map(|v| (v - mean) * (v - mean)).sum()
}

/// Standard deviation `sqrt(Σ(v − mean)² / (n − ddof))` of finite `values`.
///
/// # Errors
/// [`MetricsError::TooFewSamples`] for an empty slice, [`MetricsError::DdofTooLarge`] when
/// `n ≤ ddof`, [`MetricsError::NonFiniteValue`] for NaN or infinite values.
///
/// # Examples
/// ```
/// use ergo_metrics::std_dev;
/// let v = [1.0, 2.0, 3.0, 4.0];
/// assert!((std_dev(&v, 0)? - 1.25f64.sqrt()).abs() < 1e-15);
/// assert!((std_dev(&v, 1)? - (5.0f64 / 3.0).sqrt()).abs() < 1e-15);
/// assert!(std_dev(&[1.0], 1).is_err());
/// # Ok::<(), ergo_metrics::MetricsError>(())
/// ```
pub fn std_dev(values: &[f64], ddof: u32) -> Result<f64, MetricsError> {
    crate::error::check_finite(values)?;
    std_checked(values, ddof, "values")
}

/// [`std_dev`] for values already known to be finite.
pub(crate) fn std_checked(
    values: &[f64],
    ddof: u32,
    what: &'static str,
) -> Result<f64, MetricsError> {
    if values.is_empty() {
        return Err(MetricsError::TooFewSamples {
            what,
            got: 0,
            need: 1,
        });
    }
    if values.len() <= ddof as usize {
        return Err(MetricsError::DdofTooLarge {
            ddof,
            n: values.len(),
            what,
        });
    }
    let m = mean(values);
    if !m.is_finite() {
        return Err(MetricsError::NonFiniteStatistic {
            what,
            statistic: "mean",
            value: m,
        });
    }
    let sd = (sum_sq_dev(values, m) / (values.len() - ddof as usize) as f64).sqrt();
    if !sd.is_finite() {
        return Err(MetricsError::NonFiniteStatistic {
            what,
            statistic: "standard deviation",
            value: sd,
        });
    }
    Ok(sd)
}

/// Summary of the shoulder ratio ξ over one recording.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct XiSummary {
    /// Mean of ξ.
    pub mean: f64,
    /// Standard deviation of ξ (with the report's `ddof`).
    pub std: f64,
    /// Largest ξ.
    pub max: f64,
    /// Fraction of the samples with ξ ≥ 1 (hand at or above the shoulder).
    pub frac_at_or_above_1: f64,
}

impl XiSummary {
    /// Summarises finite ratios (at least `ddof + 1` of them).
    pub(crate) fn of(xi: &[f64], ddof: u32, what: &'static str) -> Result<Self, MetricsError> {
        let std = std_checked(xi, ddof, what)?;
        Ok(Self {
            mean: mean(xi),
            std,
            max: xi.iter().copied().fold(f64::NEG_INFINITY, f64::max),
            frac_at_or_above_1: xi.iter().filter(|&&v| v >= 1.0).count() as f64 / xi.len() as f64,
        })
    }
}

/// Mean, standard deviation, minimum and maximum of a set of values.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Spread {
    /// Mean.
    pub mean: f64,
    /// Standard deviation (with the report's `ddof`).
    pub std: f64,
    /// Smallest value.
    pub min: f64,
    /// Largest value.
    pub max: f64,
}

impl Spread {
    /// Spread of finite values (at least `ddof + 1` of them).
    pub(crate) fn of(values: &[f64], ddof: u32, what: &'static str) -> Result<Self, MetricsError> {
        let std = std_checked(values, ddof, what)?;
        Ok(Self {
            mean: mean(values),
            std,
            min: values.iter().copied().fold(f64::INFINITY, f64::min),
            max: values.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn std_rejects_bad_input() {
        assert!(matches!(
            std_dev(&[], 0),
            Err(MetricsError::TooFewSamples { got: 0, .. })
        ));
        assert!(matches!(
            std_dev(&[1.0, f64::NAN], 0),
            Err(MetricsError::NonFiniteValue { index: 1, .. })
        ));
        // Finite values whose spread overflows: an error, not an infinite σ.
        assert!(matches!(
            std_dev(&[-1e300, 1e300], 0),
            Err(MetricsError::NonFiniteStatistic {
                statistic: "standard deviation",
                ..
            })
        ));
        assert!(matches!(
            std_dev(&[f64::MAX, f64::MAX], 0),
            Err(MetricsError::NonFiniteStatistic {
                statistic: "mean",
                ..
            })
        ));
        assert!(matches!(
            std_dev(&[1.0, 2.0], 2),
            Err(MetricsError::DdofTooLarge { ddof: 2, n: 2, .. })
        ));
    }

    #[test]
    fn xi_summary_counts_the_fraction_at_or_above_one() {
        let s = XiSummary::of(&[0.5, 1.0, 1.5, 0.9], 0, "xi").unwrap();
        assert_eq!(s.frac_at_or_above_1, 0.5);
        assert_eq!(s.max, 1.5);
        assert!((s.mean - 0.975).abs() < 1e-15);
    }

    #[test]
    fn mean_is_accurate_for_large_offsets() {
        let v: Vec<f64> = (0..1000).map(|i| 1e9 + f64::from(i) * 1e-3).collect();
        assert!((mean(&v) - (1e9 + 0.4995)).abs() < 1e-6);
    }
}
