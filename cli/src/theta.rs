//! θ = [τ̄, k_s, k_m]: the paper's bounds and names once, the one conversion between
//! [`dmps::Theta`] and the optimiser's vector, and the one text format that every command
//! prints and `--theta` accepts (`TAU,KS,KM`, each number in full precision).

use crate::error::{Error, Result};
use dmps::Theta;

/// The names of θ's components, in the optimiser's order.
pub const NAMES: [&str; 3] = ["tau_bar", "k_s", "k_m"];
/// The paper's lower bounds of θ.
pub const LOWER: [f64; 3] = [0.02, 0.3, 1.0];
/// The paper's upper bounds of θ.
pub const UPPER: [f64; 3] = [0.1, 0.7, 1.5];
/// The shortest and longest run a θ may ask for (s): `1/τ̄` within this range, so that a
/// rollout never tries to hold more than a few million samples.
pub const DURATION_RANGE_S: (f64, f64) = (0.1, 1000.0);

/// The paper's box for the optimiser.
pub fn bounds() -> Result<glis::Bounds> {
    glis::Bounds::new(LOWER.to_vec(), UPPER.to_vec()).map_err(|e| Error::glis("the θ bounds", e))
}

/// `[τ̄, k_s, k_m]` of θ.
pub fn to_array(th: Theta) -> [f64; 3] {
    [th.tau_bar, th.k_s, th.k_m]
}

/// θ from the optimiser's vector; the value must have three finite components and a run
/// length `1/τ̄` within [`DURATION_RANGE_S`].
///
/// # Examples
/// ```
/// let th = copaint::theta::from_slice(&[0.05, 0.5, 1.2])?;
/// assert_eq!(copaint::theta::to_array(th), [0.05, 0.5, 1.2]);
/// assert!(copaint::theta::from_slice(&[1e-300, 0.5, 1.2]).is_err());
/// # Ok::<(), copaint::Error>(())
/// ```
pub fn from_slice(v: &[f64]) -> Result<Theta> {
    let th = Theta::from_slice(v)
        .map_err(|_| Error::invalid("θ", format(v), "expected three values TAU,KS,KM"))?;
    if v.iter().any(|x| !x.is_finite()) {
        return Err(Error::invalid("θ", format(v), "every value must be finite"));
    }
    let (lo, hi) = DURATION_RANGE_S;
    let t = 1.0 / th.tau_bar;
    if !(t >= lo && t <= hi) {
        return Err(Error::invalid(
            "θ",
            format(v),
            format!(
                "τ̄ must be in [{}, {}] (a run of {lo} to {hi} s)",
                1.0 / hi,
                1.0 / lo
            ),
        ));
    }
    Ok(th)
}

/// Parses `TAU,KS,KM` (what [`format()`] prints).
///
/// # Examples
/// ```
/// let th = copaint::theta::parse("0.04,0.3,1")?;
/// assert_eq!(copaint::theta::format(&copaint::theta::to_array(th)), "0.04,0.3,1");
/// assert!(copaint::theta::parse("0.04,x,1").is_err());
/// # Ok::<(), copaint::Error>(())
/// ```
pub fn parse(s: &str) -> Result<Theta> {
    let v = s
        .split(',')
        .map(|x| {
            x.trim()
                .parse::<f64>()
                .map_err(|_| Error::invalid("--theta", s, format!("{x:?} is not a number")))
        })
        .collect::<Result<Vec<f64>>>()?;
    from_slice(&v).map_err(|e| match e {
        Error::Invalid { reason, .. } => Error::invalid("--theta", s, reason),
        e => e,
    })
}

/// The one text form of a parameter vector: the values in full precision (they read back
/// exactly), comma separated, as `--theta` accepts them.
pub fn format(v: &[f64]) -> String {
    v.iter().map(f64::to_string).collect::<Vec<_>>().join(",")
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn format_then_parse_is_exact(t in 0.02f64..0.1, ks in 0.3f64..0.7, km in 1.0f64..1.5) {
            let th = parse(&format(&[t, ks, km])).unwrap();
            prop_assert_eq!(to_array(th), [t, ks, km]);
        }
    }

    #[test]
    fn rejects_what_would_allocate_or_is_not_a_number() {
        for bad in [
            "1e-300,0.5,1",
            "inf,0.5,1",
            "0.05,NaN,1",
            "0.05,0.5",
            "100,0.5,1",
        ] {
            assert!(parse(bad).is_err(), "{bad}");
        }
    }
}
