//! The canonical system `ṡ/τ̄ = −α_s s`, `s(0) = 1`, that drives every forcing term.
//!
//! Closed form `s(t) = exp(−α_s τ̄ t)`; a movement of duration `T = 1/τ̄` ends at phase
//! `s(T) = exp(−α_s)`. Steps use the exact decay `s ← s·exp(−α_s τ̄ dt)`, so stepping and the
//! closed form agree to rounding.

use serde::{Deserialize, Serialize};

/// The canonical (phase) system with decay rate `α_s`.
///
/// # Examples
/// ```
/// use dmps::CanonicalSystem;
/// let cs = CanonicalSystem { alpha_s: 5.0 };
/// let tau_bar = 1.0 / 8.0; // an 8 s movement
/// assert_eq!(cs.phase(0.0, tau_bar), 1.0);
/// assert!((cs.phase(8.0, tau_bar) - (-5.0f64).exp()).abs() < 1e-15);
/// assert!((cs.step(1.0, tau_bar, 8.0) - cs.phase(8.0, tau_bar)).abs() < 1e-15);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CanonicalSystem {
    /// Decay rate `α_s` (> 0).
    pub alpha_s: f64,
}

impl CanonicalSystem {
    /// `s(t) = exp(−α_s τ̄ t)`.
    pub fn phase(&self, t_s: f64, tau_bar: f64) -> f64 {
        (-self.alpha_s * tau_bar * t_s).exp()
    }

    /// The phase at the end of the movement, `s(1/τ̄) = exp(−α_s)`.
    pub fn final_phase(&self) -> f64 {
        (-self.alpha_s).exp()
    }

    /// One exact step `s ← s·exp(−α_s τ̄ dt)`.
    pub fn step(&self, s: f64, tau_bar: f64, dt_s: f64) -> f64 {
        s * (-self.alpha_s * tau_bar * dt_s).exp()
    }
}
