//! The corrective terms: the goal orientation from the hand (σ_r, k_m) and the responsiveness
//! term (σ_s, k_s), with their bounds.
//!
//! * Hand rotation since the start, in the base frame: `r = 2 log(q_H ⊗ q_0*)`, `θ = ‖r‖`.
//! * Amplification `σ_r(θ) = 1 + (k_m − 1)/(1 + exp(−a_d (θ − δ_d)))` (≈ k_m for small θ and
//!   → 1 for large θ when `a_d < 0`); scaled rotation `r̄ = σ_r r`; goal
//!   `ḡ_o = exp(r̄/2) ⊗ q_ref`.
//! * Responsiveness `γ_s = α_z k_s σ_s η` with
//!   `σ_s = 1/(1 + exp(a_s (d(ḡ_o, q) − δ_s)))`; the effective damping is `α_z (1 − k_s σ_s)`.
//! * Bounds: `V = ½ α_z β_z ‖e‖² + ½ ‖η‖²` (`e = 2 log(ḡ_o ⊗ q*)`) is non-increasing for a
//!   fixed goal without forcing iff `k_s σ_s < 1` everywhere, hence `k_s < 1`
//!   ([`STABILITY_BOUND_KS`]); the scaled angle `σ_r(θ)·θ` must increase on `[0, π]`, which
//!   bounds `k_m` ([`km_limits`]).

use crate::quat;
use nalgebra::UnitQuaternion;

/// `k_s` must stay strictly below this bound (the damping `α_z (1 − k_s σ_s)` stays positive).
pub const STABILITY_BOUND_KS: f64 = 1.0;

/// `σ_r(θ) = 1 + (k_m − 1)/(1 + exp(−a_d (θ − δ_d)))`.
///
/// # Examples
/// ```
/// use dmps::coupling::sigma_r;
/// // paper defaults a_d = −10, δ_d = 0.35 rad: ≈ k_m for small angles, → 1 for large ones
/// assert!((sigma_r(0.0, 1.5, -10.0, 0.35) - 1.5).abs() < 0.02);
/// assert!((sigma_r(3.0, 1.5, -10.0, 0.35) - 1.0).abs() < 1e-9);
/// assert_eq!(sigma_r(0.7, 1.0, -10.0, 0.35), 1.0);
/// ```
pub fn sigma_r(theta: f64, k_m: f64, a_d: f64, delta_d: f64) -> f64 {
    1.0 + (k_m - 1.0) * logistic(a_d * (theta - delta_d))
}

/// `σ_s(d) = 1/(1 + exp(a_s (d − δ_s)))`.
///
/// # Examples
/// ```
/// use dmps::coupling::sigma_s;
/// assert!((sigma_s(0.0, -10.0, 0.35) - 0.029).abs() < 1e-3);
/// assert!((sigma_s(0.35, -10.0, 0.35) - 0.5).abs() < 1e-15);
/// assert!(sigma_s(2.0, -10.0, 0.35) > 0.9999);
/// ```
pub fn sigma_s(d: f64, a_s: f64, delta_s: f64) -> f64 {
    logistic(-a_s * (d - delta_s))
}

/// `1/(1 + e^{−x})`, evaluated without overflow.
fn logistic(x: f64) -> f64 {
    if x >= 0.0 {
        1.0 / (1.0 + (-x).exp())
    } else {
        let e = x.exp();
        e / (1.0 + e)
    }
}

/// The goal orientation `ḡ_o = exp(σ_r r/2) ⊗ q_ref` with `r = 2 log(q_H ⊗ q_0*)`; also
/// returns `σ_r`.
///
/// # Examples
/// ```
/// use dmps::coupling::goal_from_hand;
/// use dmps::quat::distance;
/// use nalgebra::{UnitQuaternion, Vector3};
/// let q0 = UnitQuaternion::identity();
/// let hand = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 1.0);
/// let q_ref = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), 0.5);
/// // k_m = 1: the goal turns exactly as the hand did
/// let (g, s) = goal_from_hand(&hand, &q0, &q_ref, 1.0, -10.0, 0.35);
/// assert_eq!(s, 1.0);
/// assert!(distance(&g, &(hand * q_ref)) < 1e-14);
/// ```
pub fn goal_from_hand(
    q_hand: &UnitQuaternion<f64>,
    q0_hand: &UnitQuaternion<f64>,
    q_ref: &UnitQuaternion<f64>,
    k_m: f64,
    a_d: f64,
    delta_d: f64,
) -> (UnitQuaternion<f64>, f64) {
    let r = quat::rotation_error(q_hand, q0_hand);
    let sr = sigma_r(r.norm(), k_m, a_d, delta_d);
    (quat::exp(&(r * (0.5 * sr))) * q_ref, sr)
}

/// The admissible `[k_m_min, k_m_max]` for which `σ_r(θ)·θ` is non-decreasing on `[0, π]`.
///
/// `d/dθ (σ_r θ) = 1 + (k_m − 1)·h(θ)` with `h = L + θ L'`, `L(θ) = 1/(1 + e^{−a_d(θ−δ_d)})`,
/// so `k_m ≤ 1 − 1/min h` (when `min h < 0`) and `k_m ≥ 1 − 1/max h` (when `max h > 0`).
/// With the paper's `a_d = −10`, `δ_d = 0.35` the upper limit is ≈ 2.62.
///
/// # Examples
/// ```
/// use dmps::coupling::km_limits;
/// let (lo, hi) = km_limits(-10.0, 0.35);
/// assert!((hi - 2.62).abs() < 0.01, "{hi}");
/// assert!(lo <= 0.0 + 1e-12);
/// ```
pub fn km_limits(a_d: f64, delta_d: f64) -> (f64, f64) {
    let h = |theta: f64| {
        let l = logistic(a_d * (theta - delta_d));
        l + theta * a_d * l * (1.0 - l)
    };
    // dense scan, then golden-section refinement around the extrema
    const N: usize = 4000;
    let pi = std::f64::consts::PI;
    let grid = |i: usize| pi * i as f64 / N as f64;
    let (mut i_min, mut i_max) = (0, 0);
    for i in 0..=N {
        if h(grid(i)) < h(grid(i_min)) {
            i_min = i;
        }
        if h(grid(i)) > h(grid(i_max)) {
            i_max = i;
        }
    }
    // golden-section search for the minimum of sign·h around grid point i
    let refine = |i: usize, sign: f64| {
        let (mut a, mut b) = (grid(i.saturating_sub(1)), grid((i + 1).min(N)));
        let g = (5f64.sqrt() - 1.0) / 2.0;
        for _ in 0..80 {
            let c = b - g * (b - a);
            let d = a + g * (b - a);
            if sign * h(c) < sign * h(d) {
                b = d;
            } else {
                a = c;
            }
        }
        sign * (sign * h(0.5 * (a + b))).min(sign * h(grid(i)))
    };
    let h_min = refine(i_min, 1.0);
    let h_max = refine(i_max, -1.0);
    let hi = if h_min < 0.0 {
        1.0 - 1.0 / h_min
    } else {
        f64::INFINITY
    };
    let lo = if h_max > 0.0 {
        1.0 - 1.0 / h_max
    } else {
        f64::NEG_INFINITY
    };
    (lo, hi)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn km_limit_matches_a_brute_force_check() {
        let (_, hi) = km_limits(-10.0, 0.35);
        let scaled = |k_m: f64, th: f64| sigma_r(th, k_m, -10.0, 0.35) * th;
        let monotone = |k_m: f64| {
            (0..20000).all(|i| {
                let a = std::f64::consts::PI * i as f64 / 20000.0;
                let b = std::f64::consts::PI * (i + 1) as f64 / 20000.0;
                scaled(k_m, b) >= scaled(k_m, a) - 1e-12
            })
        };
        assert!(monotone(hi - 1e-3), "just below the limit {hi}");
        assert!(!monotone(hi + 0.05), "above the limit {hi}");
        // the scaled angle exceeds π only far beyond the limit (≈ 16.2)
        assert!(scaled(16.0, 0.2) < std::f64::consts::PI);
        assert!(scaled(16.5, 0.2) > std::f64::consts::PI || scaled(16.5, 0.25) > 3.0);
    }

    #[test]
    fn logistic_saturates_without_overflow() {
        assert_eq!(logistic(1e4), 1.0);
        assert_eq!(logistic(-1e4), 0.0);
    }
}
