//! A validated demonstration (times, positions, unit quaternions) and the finite differences
//! used to learn from it.
//!
//! Derivatives are central differences on the (possibly non-uniform) time stamps, one-sided
//! at the ends, with the final velocity and acceleration set to 0. The angular velocity is
//! `ω_k = 2 log(q_{k+1} ⊗ q*_{k−1}) / (t_{k+1} − t_{k−1})` in the base frame, which does not
//! depend on the signs of the demonstration's quaternions.

use crate::{quat, DmpError};
use nalgebra::{UnitQuaternion, Vector3};

/// One taught Cartesian movement: strictly increasing finite times (s), finite positions (m)
/// and unit quaternions, all of the same length.
///
/// Read it from a file with [`Demonstration::from_csv_path`], or build it from arrays with
/// [`Demonstration::from_xyzw`]. Learning differentiates it by central differences on the
/// (possibly non-uniform) time stamps, one-sided at the ends, with the final velocity and
/// acceleration set to 0; the angular velocity `ω_k = 2 log(q_{k+1} ⊗ q*_{k−1}) /
/// (t_{k+1} − t_{k−1})` is in the base frame and does not depend on the quaternions' signs.
///
/// # Examples
/// ```
/// use dmps::Demonstration;
/// let t = [0.0, 0.1, 0.2, 0.3];
/// let p = [[0.0, 0.0, 0.0], [0.1, 0.0, 0.0], [0.2, 0.0, 0.0], [0.3, 0.0, 0.0]];
/// let q = [[0.0, 0.0, 0.0, 1.0]; 4]; // qx, qy, qz, qw
/// let demo = Demonstration::from_xyzw(&t, &p, &q).unwrap();
/// assert_eq!(demo.len(), 4);
/// assert!((demo.duration_s() - 0.3).abs() < 1e-15);
/// // time that goes backwards is rejected, naming the sample
/// let bad = Demonstration::from_xyzw(&[0.0, 0.2, 0.1, 0.3], &p, &q);
/// assert!(bad.unwrap_err().to_string().contains("sample 2"));
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Demonstration {
    times: Vec<f64>,
    positions: Vec<Vector3<f64>>,
    orientations: Vec<UnitQuaternion<f64>>,
}

impl Demonstration {
    /// Fewest samples any demonstration may have.
    pub const MIN_SAMPLES: usize = 3;

    /// Validates and builds a demonstration from `[x, y, z]` and `[qx, qy, qz, qw]` rows.
    ///
    /// Quaternions within `1 ± 1e-6` of unit norm are normalised; others are rejected.
    pub fn from_xyzw(
        times: &[f64],
        positions: &[[f64; 3]],
        quaternions_xyzw: &[[f64; 4]],
    ) -> Result<Self, DmpError> {
        check_times(times)?;
        same_len("position", times.len(), positions.len())?;
        same_len("quaternion", times.len(), quaternions_xyzw.len())?;
        let mut pos = Vec::with_capacity(times.len());
        for (index, p) in positions.iter().enumerate() {
            for (field, &value) in ["x", "y", "z"].into_iter().zip(p) {
                if !value.is_finite() {
                    return Err(DmpError::NonFinite {
                        field,
                        index,
                        value,
                    });
                }
            }
            pos.push(Vector3::from(*p));
        }
        let orientations = quaternions_xyzw
            .iter()
            .enumerate()
            .map(|(i, q)| quat::from_xyzw(*q, "q", i))
            .collect::<Result<Vec<_>, _>>()?;
        Ok(Self {
            times: times.to_vec(),
            positions: pos,
            orientations,
        })
    }

    /// Builds a demonstration from nalgebra values (the quaternions' norms are re-checked).
    pub fn new(
        times: Vec<f64>,
        positions: Vec<Vector3<f64>>,
        orientations: Vec<UnitQuaternion<f64>>,
    ) -> Result<Self, DmpError> {
        let p: Vec<[f64; 3]> = positions.iter().map(|p| [p.x, p.y, p.z]).collect();
        let q: Vec<[f64; 4]> = orientations.iter().map(quat::to_xyzw).collect();
        Self::from_xyzw(&times, &p, &q)
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.times.len()
    }

    /// Always false: a demonstration has at least [`Demonstration::MIN_SAMPLES`] samples.
    pub fn is_empty(&self) -> bool {
        self.times.is_empty()
    }

    /// Time stamps (s).
    pub fn times(&self) -> &[f64] {
        &self.times
    }

    /// Positions (m).
    pub fn positions(&self) -> &[Vector3<f64>] {
        &self.positions
    }

    /// Orientations.
    pub fn orientations(&self) -> &[UnitQuaternion<f64>] {
        &self.orientations
    }

    /// `T_demo = t_last − t_first` (s).
    pub fn duration_s(&self) -> f64 {
        match (self.times.first(), self.times.last()) {
            (Some(a), Some(b)) => b - a,
            _ => 0.0,
        }
    }

    /// Linear velocities and accelerations by central differences.
    pub(crate) fn linear_derivatives(&self) -> (Vec<Vector3<f64>>, Vec<Vector3<f64>>) {
        let v = gradient(&self.times, &self.positions);
        let a = gradient(&self.times, &v);
        (v, zero_last(a))
    }

    /// Angular velocities (base frame) and accelerations by central differences.
    pub(crate) fn angular_derivatives(&self) -> (Vec<Vector3<f64>>, Vec<Vector3<f64>>) {
        let n = self.len();
        let t = &self.times;
        let q = &self.orientations;
        let w = (0..n)
            .map(|k| {
                let (lo, hi) = (k.saturating_sub(1), (k + 1).min(n - 1));
                quat::rotation_error(&q[hi], &q[lo]) / (t[hi] - t[lo])
            })
            .collect();
        let w = zero_last(w);
        let a = gradient(t, &w);
        (w, zero_last(a))
    }
}

/// Central differences on non-uniform times, one-sided at the ends; the last value is 0.
fn gradient(t: &[f64], y: &[Vector3<f64>]) -> Vec<Vector3<f64>> {
    let n = y.len();
    let d = (0..n)
        .map(|k| {
            let (lo, hi) = (k.saturating_sub(1), (k + 1).min(n - 1));
            (y[hi] - y[lo]) / (t[hi] - t[lo])
        })
        .collect();
    zero_last(d)
}

fn zero_last(mut v: Vec<Vector3<f64>>) -> Vec<Vector3<f64>> {
    if let Some(last) = v.last_mut() {
        *last = Vector3::zeros();
    }
    v
}

pub(crate) fn check_times(times: &[f64]) -> Result<(), DmpError> {
    if times.len() < Demonstration::MIN_SAMPLES {
        return Err(DmpError::TooFewSamples {
            samples: times.len(),
            required: Demonstration::MIN_SAMPLES,
            n_basis: 0,
            per_span: 0,
        });
    }
    for (index, &value) in times.iter().enumerate() {
        if !value.is_finite() {
            return Err(DmpError::NonFinite {
                field: "t",
                index,
                value,
            });
        }
        if index > 0 && value <= times[index - 1] {
            return Err(DmpError::NonIncreasingTime {
                index,
                previous: times[index - 1],
                value,
            });
        }
    }
    Ok(())
}

pub(crate) fn same_len(field: &'static str, expected: usize, found: usize) -> Result<(), DmpError> {
    if expected == found {
        Ok(())
    } else {
        Err(DmpError::LengthMismatch {
            field,
            expected,
            found,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rows(n: usize) -> (Vec<f64>, Vec<[f64; 3]>, Vec<[f64; 4]>) {
        let t = (0..n).map(|k| k as f64 * 0.01).collect();
        (t, vec![[0.0; 3]; n], vec![[0.0, 0.0, 0.0, 1.0]; n])
    }

    #[test]
    fn one_rejection_per_defect() {
        let (t, p, q) = rows(5);
        assert!(Demonstration::from_xyzw(&t, &p, &q).is_ok());
        assert!(matches!(
            Demonstration::from_xyzw(&t[..2], &p[..2], &q[..2]),
            Err(DmpError::TooFewSamples { samples: 2, .. })
        ));
        let mut bad_t = t.clone();
        bad_t[3] = f64::NAN;
        assert!(matches!(
            Demonstration::from_xyzw(&bad_t, &p, &q),
            Err(DmpError::NonFinite {
                field: "t",
                index: 3,
                ..
            })
        ));
        bad_t[3] = bad_t[2];
        assert!(matches!(
            Demonstration::from_xyzw(&bad_t, &p, &q),
            Err(DmpError::NonIncreasingTime { index: 3, .. })
        ));
        let mut bad_p = p.clone();
        bad_p[4][1] = f64::INFINITY;
        assert!(matches!(
            Demonstration::from_xyzw(&t, &bad_p, &q),
            Err(DmpError::NonFinite {
                field: "y",
                index: 4,
                ..
            })
        ));
        let mut bad_q = q.clone();
        bad_q[1] = [0.0, 0.0, 0.1, 1.0];
        assert!(matches!(
            Demonstration::from_xyzw(&t, &p, &bad_q),
            Err(DmpError::NonUnitQuaternion { index: 1, .. })
        ));
        bad_q[1] = [0.0, f64::NAN, 0.0, 1.0];
        assert!(matches!(
            Demonstration::from_xyzw(&t, &p, &bad_q),
            Err(DmpError::NonFinite {
                field: "q",
                index: 1,
                ..
            })
        ));
        assert!(matches!(
            Demonstration::from_xyzw(&t, &p[..4], &q),
            Err(DmpError::LengthMismatch {
                field: "position",
                expected: 5,
                found: 4
            })
        ));
    }

    #[test]
    fn angular_velocity_of_a_constant_rotation() {
        let n = 20;
        let t: Vec<f64> = (0..n).map(|k| k as f64 * 0.1).collect();
        let axis = Vector3::new(1.0, 2.0, -0.5).normalize();
        let q: Vec<UnitQuaternion<f64>> = t
            .iter()
            .map(|&t| UnitQuaternion::from_scaled_axis(axis * (0.7 * t)))
            .collect();
        // flip some signs: must not matter
        let q: Vec<UnitQuaternion<f64>> = q
            .into_iter()
            .enumerate()
            .map(|(k, q)| {
                if k % 3 == 0 {
                    UnitQuaternion::new_unchecked(-q.into_inner())
                } else {
                    q
                }
            })
            .collect();
        let demo = Demonstration::new(t, vec![Vector3::zeros(); n], q).unwrap();
        let (w, a) = demo.angular_derivatives();
        for (k, w) in w.iter().enumerate().take(n - 1) {
            assert!((w - axis * 0.7).norm() < 1e-12, "{k}: {w}");
        }
        assert_eq!(w[n - 1], Vector3::zeros());
        assert!(a[5].norm() < 1e-10);
    }
}
