//! The quaternion toolkit: the half-angle logarithm and exponential maps and Ude's distance.
//!
//! Conventions (Hamilton product, unit quaternions `q = (w, v)`):
//!
//! * `log(q)`: take the shortest arc (`q ← −q` if `w < 0`), then
//!   `log(q) = atan2(‖v‖, w) · v/‖v‖` and `log(1) = 0`. `2·log(q)` is the rotation vector
//!   `r = θ u` of the paper (angle `θ ∈ [0, π]`, unit axis `u`).
//! * `exp(v) = (cos‖v‖, sin‖v‖ · v/‖v‖)` for `v ∈ ℝ³`, the identity at `v = 0` (with a series
//!   near 0), so that `exp(log(q)) = ±q`.
//! * `distance(q1, q2) = 2‖log(q1 ⊗ q2*)‖ ∈ [0, π]`, a metric on rotations
//!   (`distance(q, −q) = 0`).
//!
//! `nalgebra`'s `UnitQuaternion::ln` is deliberately not used (in nalgebra 0.34 it returns the
//! full-angle scaled axis, not the half-angle logarithm).

use crate::DmpError;
use nalgebra::{Quaternion, UnitQuaternion, Vector3};

/// Accepted deviation of a quaternion's norm from 1 in inputs (`1 ± 1e-6`).
pub const UNIT_TOLERANCE: f64 = 1e-6;

/// Half-angle quaternion logarithm on the shortest arc, `log(q) ∈ ℝ³` with `‖log(q)‖ ≤ π/2`.
///
/// # Examples
/// ```
/// use dmps::quat::{exp, log};
/// use nalgebra::{UnitQuaternion, Vector3};
/// let q = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 0.8);
/// // 2·log(q) is the rotation vector θ·u.
/// assert!((2.0 * log(&q) - Vector3::new(0.0, 0.0, 0.8)).norm() < 1e-15);
/// // exp undoes log, and the sign of q does not matter.
/// let minus_q = UnitQuaternion::new_unchecked(-q.into_inner());
/// assert_eq!(log(&minus_q), log(&q));
/// assert!(exp(&log(&q)).angle_to(&q) < 1e-12);
/// ```
pub fn log(q: &UnitQuaternion<f64>) -> Vector3<f64> {
    let q = q.as_ref();
    let (w, v) = if q.w < 0.0 {
        (-q.w, -q.imag())
    } else {
        (q.w, q.imag())
    };
    let n = v.norm();
    if n == 0.0 {
        return Vector3::zeros();
    }
    // atan2 is accurate for tiny n (≈ n/w) and near π (w ≈ 0).
    v * (n.atan2(w) / n)
}

/// Quaternion exponential `exp(v) = (cos‖v‖, sin‖v‖ · v/‖v‖)`, the identity at `v = 0`.
///
/// # Examples
/// ```
/// use dmps::quat::exp;
/// use nalgebra::{UnitQuaternion, Vector3};
/// let q = exp(&Vector3::new(0.0, 0.0, 0.4)); // half of a 0.8 rad rotation about z
/// let expected = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 0.8);
/// assert!(q.angle_to(&expected) < 1e-14);
/// assert_eq!(exp(&Vector3::zeros()), UnitQuaternion::identity());
/// ```
pub fn exp(v: &Vector3<f64>) -> UnitQuaternion<f64> {
    let n = v.norm();
    let sinc = if n < 1e-4 {
        // sin(n)/n = 1 − n²/6 + n⁴/120 − …, exact to f64 precision for n < 1e-4.
        let n2 = n * n;
        1.0 - n2 / 6.0 + n2 * n2 / 120.0
    } else {
        n.sin() / n
    };
    let (w, s) = (n.cos(), sinc);
    UnitQuaternion::new_unchecked(Quaternion::new(w, s * v.x, s * v.y, s * v.z))
}

/// Ude's rotation distance `d(q1, q2) = 2‖log(q1 ⊗ q2*)‖ ∈ [0, π]` (rad).
///
/// # Examples
/// ```
/// use dmps::quat::distance;
/// use nalgebra::{UnitQuaternion, Vector3};
/// let a = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), 0.3);
/// let b = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), -0.2);
/// assert!((distance(&a, &b) - 0.5).abs() < 1e-14);
/// let minus_a = UnitQuaternion::new_unchecked(-a.into_inner());
/// assert_eq!(distance(&a, &minus_a), 0.0);
/// ```
pub fn distance(q1: &UnitQuaternion<f64>, q2: &UnitQuaternion<f64>) -> f64 {
    2.0 * log(&(q1 * q2.conjugate())).norm()
}

/// The rotation error `2 log(g ⊗ q*)` (shortest arc, base frame) that drives a quaternion DMP.
pub(crate) fn rotation_error(g: &UnitQuaternion<f64>, q: &UnitQuaternion<f64>) -> Vector3<f64> {
    2.0 * log(&(g * q.conjugate()))
}

/// Checks a quaternion given as `[qx, qy, qz, qw]` (scalar last) and normalises it.
///
/// Rejects non-finite components and norms outside `1 ± UNIT_TOLERANCE`; `field` and `index`
/// name the input in the error.
///
/// # Examples
/// ```
/// use dmps::quat::from_xyzw;
/// let q = from_xyzw([0.0, 0.0, 0.0, 1.0 + 1e-9], "q", 0).unwrap();
/// assert_eq!(q.w, 1.0);
/// assert!(from_xyzw([0.0, 0.0, 0.0, 1.1], "q", 3).is_err());
/// ```
pub fn from_xyzw(
    xyzw: [f64; 4],
    field: &'static str,
    index: usize,
) -> Result<UnitQuaternion<f64>, DmpError> {
    check_unit(
        &Quaternion::new(xyzw[3], xyzw[0], xyzw[1], xyzw[2]),
        field,
        index,
    )
}

/// Checks a quaternion given as `[qw, qx, qy, qz]` (scalar first, the order of
/// movement_primitives and pytransform3d) and normalises it; the same checks as
/// [`from_xyzw`].
///
/// # Examples
/// ```
/// use dmps::quat::{from_wxyz, from_xyzw};
/// let a = from_wxyz([0.8, 0.0, 0.0, 0.6], "q", 0).unwrap();
/// assert_eq!(a, from_xyzw([0.0, 0.0, 0.6, 0.8], "q", 0).unwrap());
/// assert_eq!((a.w, a.k), (0.8, 0.6));
/// assert!(from_wxyz([1.0, 0.0, 0.0, 0.1], "q", 3).is_err());
/// ```
pub fn from_wxyz(
    wxyz: [f64; 4],
    field: &'static str,
    index: usize,
) -> Result<UnitQuaternion<f64>, DmpError> {
    check_unit(
        &Quaternion::new(wxyz[0], wxyz[1], wxyz[2], wxyz[3]),
        field,
        index,
    )
}

/// Checks that `q` is finite and of norm `1 ± UNIT_TOLERANCE`, and returns it normalised.
///
/// # Examples
/// ```
/// use dmps::quat::check_unit;
/// use nalgebra::Quaternion;
/// assert!(check_unit(&Quaternion::new(1.0, 0.0, 0.0, 0.0), "q", 0).is_ok());
/// assert!(check_unit(&Quaternion::new(f64::NAN, 0.0, 0.0, 0.0), "q", 0).is_err());
/// ```
pub fn check_unit(
    q: &Quaternion<f64>,
    field: &'static str,
    index: usize,
) -> Result<UnitQuaternion<f64>, DmpError> {
    for value in [q.w, q.i, q.j, q.k] {
        if !value.is_finite() {
            return Err(DmpError::NonFinite {
                field,
                index,
                value,
            });
        }
    }
    let norm = q.norm();
    if (norm - 1.0).abs() > UNIT_TOLERANCE {
        return Err(DmpError::NonUnitQuaternion {
            field,
            index,
            norm,
            tolerance: UNIT_TOLERANCE,
        });
    }
    Ok(UnitQuaternion::new_unchecked(q / norm))
}

/// `[qx, qy, qz, qw]` of a unit quaternion (scalar last, as in the files).
///
/// # Examples
/// ```
/// use dmps::quat::to_xyzw;
/// use nalgebra::UnitQuaternion;
/// assert_eq!(to_xyzw(&UnitQuaternion::identity()), [0.0, 0.0, 0.0, 1.0]);
/// ```
pub fn to_xyzw(q: &UnitQuaternion<f64>) -> [f64; 4] {
    [q.i, q.j, q.k, q.w]
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;
    use std::f64::consts::PI;

    fn unit_quat() -> impl Strategy<Value = UnitQuaternion<f64>> {
        (-1.0..1.0f64, -1.0..1.0f64, -1.0..1.0f64, -1.0..1.0f64)
            .prop_filter("non-zero", |(a, b, c, d)| {
                a * a + b * b + c * c + d * d > 1e-3
            })
            .prop_map(|(a, b, c, d)| UnitQuaternion::from_quaternion(Quaternion::new(a, b, c, d)))
    }

    fn neg(q: &UnitQuaternion<f64>) -> UnitQuaternion<f64> {
        UnitQuaternion::new_unchecked(-q.into_inner())
    }

    /// `exp(log(q)) = ±q` to 1e-14 in every component.
    fn same_rotation(a: &UnitQuaternion<f64>, b: &UnitQuaternion<f64>, tol: f64) -> bool {
        let d1 = (a.into_inner() - b.into_inner()).norm();
        let d2 = (a.into_inner() + b.into_inner()).norm();
        d1.min(d2) < tol
    }

    proptest! {
        #[test]
        fn exp_log_round_trip(q in unit_quat()) {
            prop_assert!(same_rotation(&exp(&log(&q)), &q, 1e-14));
        }

        #[test]
        fn log_exp_round_trip_inside_half_pi(v in prop::array::uniform3(-0.9..0.9f64)) {
            // ‖v‖ < π/2 ⇒ log(exp(v)) = v
            let v = Vector3::from(v);
            prop_assert!((log(&exp(&v)) - v).norm() < 1e-14);
        }

        #[test]
        fn log_and_distance_ignore_the_sign(a in unit_quat(), b in unit_quat()) {
            if a.w == 0.0 {
                // exactly π: both ±π/2·u are shortest arcs
                prop_assert_eq!(log(&neg(&a)), -log(&a));
            } else {
                prop_assert_eq!(log(&neg(&a)), log(&a));
            }
            prop_assert!((distance(&neg(&a), &b) - distance(&a, &b)).abs() < 1e-15);
            prop_assert!(distance(&a, &neg(&a)) < 1e-15);
        }

        #[test]
        fn distance_is_a_metric(a in unit_quat(), b in unit_quat(), c in unit_quat()) {
            let (ab, ba) = (distance(&a, &b), distance(&b, &a));
            prop_assert!((0.0..=PI + 1e-12).contains(&ab));
            prop_assert!((ab - ba).abs() < 1e-12);
            prop_assert!(distance(&a, &a) < 1e-7);
            prop_assert!(distance(&a, &c) <= ab + distance(&b, &c) + 1e-12);
            // identity of indiscernibles (on rotations): the angle nalgebra computes agrees
            prop_assert!((ab - a.angle_to(&b)).abs() < 1e-7);
        }

        #[test]
        fn accurate_near_the_identity(axis in prop::array::uniform3(-1.0..1.0f64), e in -12.0..-3.0f64) {
            let axis = Vector3::from(axis);
            prop_assume!(axis.norm() > 1e-3);
            let angle = 10f64.powf(e);
            let r = axis.normalize() * angle;
            let q = UnitQuaternion::from_scaled_axis(r);
            // relative accuracy of the rotation vector, where 1 − cos loses everything
            prop_assert!((2.0 * log(&q) - r).norm() <= 1e-15 * angle.max(1e-300) * 4.0);
            prop_assert!((distance(&q, &UnitQuaternion::identity()) - angle).abs() <= 4e-15 * angle);
        }

        #[test]
        fn accurate_near_pi(axis in prop::array::uniform3(-1.0..1.0f64), e in -12.0..-3.0f64) {
            let axis = Vector3::from(axis);
            prop_assume!(axis.norm() > 1e-3);
            let angle = PI - 10f64.powf(e);
            let u = axis.normalize();
            let q = UnitQuaternion::from_axis_angle(&nalgebra::Unit::new_unchecked(u), angle);
            prop_assert!((2.0 * log(&q) - u * angle).norm() < 1e-14);
            // just past π the shortest arc turns the other way
            let past = UnitQuaternion::from_axis_angle(&nalgebra::Unit::new_unchecked(u), PI + 10f64.powf(e));
            prop_assert!((2.0 * log(&past) + u * angle).norm() < 1e-12);
        }
    }

    #[test]
    fn identity_and_exactly_pi() {
        assert_eq!(log(&UnitQuaternion::identity()), Vector3::zeros());
        let q = UnitQuaternion::new_unchecked(Quaternion::new(0.0, 0.0, 1.0, 0.0));
        assert!((2.0 * log(&q) - Vector3::new(0.0, PI, 0.0)).norm() < 1e-15);
        assert!((distance(&q, &UnitQuaternion::identity()) - PI).abs() < 1e-15);
    }

    #[test]
    fn rejects_bad_quaternions() {
        assert!(matches!(
            from_xyzw([0.0, 0.0, 0.0, 1.0 + 2e-6], "q", 7),
            Err(DmpError::NonUnitQuaternion { index: 7, .. })
        ));
        assert!(matches!(
            from_xyzw([0.0, f64::NAN, 0.0, 1.0], "q", 2),
            Err(DmpError::NonFinite {
                field: "q",
                index: 2,
                ..
            })
        ));
        assert!(matches!(
            from_wxyz([1.0 + 2e-6, 0.0, 0.0, 0.0], "hand", 4),
            Err(DmpError::NonUnitQuaternion {
                field: "hand",
                index: 4,
                ..
            })
        ));
        assert!(matches!(
            from_wxyz([1.0, 0.0, f64::INFINITY, 0.0], "hand", 1),
            Err(DmpError::NonFinite { index: 1, .. })
        ));
        let q = from_xyzw([0.0, 0.0, 0.6, 0.8 + 5e-7], "q", 0).unwrap();
        assert!((q.into_inner().norm() - 1.0).abs() < 1e-15);
        assert_eq!(to_xyzw(&q)[2], q.k);
    }
}
