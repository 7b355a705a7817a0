//! A plain position DMP of any dimension (Ijspeert et al.), without corrective terms:
//! `ż/τ̄ = α_z(β_z(g − y) − z) + f(s)`, `ẏ/τ̄ = z`, `ṡ/τ̄ = −α_s s`, integrated like the
//! position part of [`crate::CartesianDmp`] (forcing at the start of the step, held over the
//! step; `z` and `y` integrated exactly under that constant acceleration).

use crate::demo::{check_times, same_len};
use crate::settings::SAMPLES_PER_SPAN;
use crate::{CanonicalSystem, DmpError, DmpSettings, ForcingTerm, GaussianBasis, LearnSettings};
use serde::Serialize;

/// A learned position DMP of dimension `d ≥ 1`.
///
/// # Examples
/// ```
/// use dmps::{DmpSettings, LearnSettings, PositionDmp};
/// // a 1 s, 2-D movement sampled at 200 Hz, at rest at both ends
/// let t: Vec<f64> = (0..=200).map(|k| k as f64 / 200.0).collect();
/// let pi = std::f64::consts::PI;
/// let y: Vec<Vec<f64>> = t.iter().map(|&t| vec![t * t * (3.0 - 2.0 * t), (pi * t).sin().powi(2)]).collect();
/// let learn = LearnSettings { n_basis: 30, ..LearnSettings::default() };
/// let dmp = PositionDmp::learn(&t, &y, &learn, &DmpSettings::default()).unwrap();
/// let mut state = dmp.start();
/// for k in 1..=200 {
///     dmp.step(&mut state, 1.0 / 200.0).unwrap();
///     assert!((state.y[0] - y[k][0]).abs() < 2e-3 && (state.y[1] - y[k][1]).abs() < 2e-3);
/// }
/// assert_eq!(dmp.goal(), &y[200][..]);
/// ```
/// Serialisable for inspection; not deserialisable (no unchecked way in).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PositionDmp {
    alpha_z: f64,
    beta_z: f64,
    canonical: CanonicalSystem,
    /// Time scaling τ̄ (1/s), initially `1/T_demo`.
    tau_bar: f64,
    start: Vec<f64>,
    goal: Vec<f64>,
    forcing: ForcingTerm,
}

/// State of a [`PositionDmp`] run; its vectors are sized once by [`PositionDmp::start`].
#[derive(Debug, Clone, PartialEq)]
pub struct PositionState {
    /// Time since the start (s).
    pub t_s: f64,
    /// Phase `s`.
    pub phase: f64,
    /// Position `y`.
    pub y: Vec<f64>,
    /// Scaled velocity `z = ẏ/τ̄`.
    pub z: Vec<f64>,
    /// Forcing scratch (no allocation while stepping).
    scratch: Vec<f64>,
}

impl PositionDmp {
    /// Learns from `times` (strictly increasing) and `positions[k]` (one `d`-vector per sample).
    pub fn learn(
        times: &[f64],
        positions: &[Vec<f64>],
        learn: &LearnSettings,
        settings: &DmpSettings,
    ) -> Result<Self, DmpError> {
        settings.validate()?;
        learn.validate()?;
        check_times(times)?;
        same_len("position", times.len(), positions.len())?;
        let required = learn.required_samples();
        if times.len() < required {
            return Err(DmpError::TooFewSamples {
                samples: times.len(),
                required,
                n_basis: learn.n_basis,
                per_span: SAMPLES_PER_SPAN,
            });
        }
        let dims = positions.first().map_or(0, Vec::len);
        if dims == 0 {
            return Err(DmpError::DimensionMismatch {
                field: "position",
                expected: 1,
                found: 0,
            });
        }
        for (index, p) in positions.iter().enumerate() {
            if p.len() != dims {
                return Err(DmpError::DimensionMismatch {
                    field: "position",
                    expected: dims,
                    found: p.len(),
                });
            }
            if let Some(&value) = p.iter().find(|v| !v.is_finite()) {
                return Err(DmpError::NonFinite {
                    field: "position",
                    index,
                    value,
                });
            }
        }
        let n = times.len();
        let (t0, tau) = (times[0], times[n - 1] - times[0]);
        let canonical = CanonicalSystem {
            alpha_s: settings.alpha_s,
        };
        let goal = positions[n - 1].clone();
        let d1 = |k: usize, f: &dyn Fn(usize) -> f64| {
            if k == n - 1 {
                return 0.0;
            }
            let (lo, hi) = (k.saturating_sub(1), (k + 1).min(n - 1));
            (f(hi) - f(lo)) / (times[hi] - times[lo])
        };
        let mut phases = Vec::with_capacity(n);
        let mut targets = Vec::with_capacity(n * dims);
        for (k, &t) in times.iter().enumerate() {
            phases.push(canonical.phase(t - t0, 1.0 / tau));
            for j in 0..dims {
                let y = |i: usize| positions[i][j];
                let v = d1(k, &y);
                let v_of = |i: usize| d1(i, &y);
                let a = d1(k, &v_of);
                let (az, bz) = (settings.alpha_z, settings.beta_z);
                targets.push(tau * tau * a - az * (bz * (goal[j] - y(k)) - tau * v));
            }
        }
        let basis = GaussianBasis::new(learn.n_basis, settings.alpha_s, learn.overlap)?;
        let fitted = ForcingTerm::fit(basis, dims, &phases, &targets, learn.fit, learn.ridge)?;
        let forcing = ForcingTerm::from_weights(
            fitted.basis().clone(),
            &fitted.weights(),
            canonical.final_phase(),
        )?;
        Ok(Self {
            alpha_z: settings.alpha_z,
            beta_z: settings.beta_z,
            canonical,
            tau_bar: 1.0 / tau,
            start: positions[0].clone(),
            goal,
            forcing,
        })
    }

    /// Dimension `d`.
    pub fn dims(&self) -> usize {
        self.goal.len()
    }

    /// Goal `g`.
    pub fn goal(&self) -> &[f64] {
        &self.goal
    }

    /// Time scaling τ̄ (1/s).
    pub fn tau_bar(&self) -> f64 {
        self.tau_bar
    }

    /// Sets τ̄ (> 0) for the next runs.
    pub fn set_tau_bar(&mut self, tau_bar: f64) -> Result<(), DmpError> {
        crate::settings::positive("tau_bar", tau_bar)?;
        self.tau_bar = tau_bar;
        Ok(())
    }

    /// Replaces the goal (same dimension, finite).
    pub fn set_goal(&mut self, goal: &[f64]) -> Result<(), DmpError> {
        if goal.len() != self.dims() {
            return Err(DmpError::DimensionMismatch {
                field: "goal",
                expected: self.dims(),
                found: goal.len(),
            });
        }
        if let Some((index, &value)) = goal.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(DmpError::NonFinite {
                field: "goal",
                index,
                value,
            });
        }
        self.goal.copy_from_slice(goal);
        Ok(())
    }

    /// The start state: the demonstration's start, at rest, phase 1.
    pub fn start(&self) -> PositionState {
        PositionState {
            t_s: 0.0,
            phase: 1.0,
            y: self.start.clone(),
            z: vec![0.0; self.dims()],
            scratch: vec![0.0; self.dims()],
        }
    }

    /// One step of `dt_s`; allocates nothing. A bad `dt_s` or a state of the wrong dimension
    /// returns an error and leaves the state untouched.
    pub fn step(&self, state: &mut PositionState, dt_s: f64) -> Result<(), DmpError> {
        if !(dt_s.is_finite() && dt_s > 0.0) {
            return Err(DmpError::InvalidTimeStep { dt_s });
        }
        let d = self.dims();
        for (field, len) in [
            ("state.y", state.y.len()),
            ("state.z", state.z.len()),
            ("state scratch", state.scratch.len()),
        ] {
            if len != d {
                return Err(DmpError::DimensionMismatch {
                    field,
                    expected: d,
                    found: len,
                });
            }
        }
        self.forcing.eval(state.phase, &mut state.scratch);
        let tb = self.tau_bar;
        for j in 0..d {
            let zdot = tb
                * (self.alpha_z * (self.beta_z * (self.goal[j] - state.y[j]) - state.z[j])
                    + state.scratch[j]);
            let z_new = state.z[j] + dt_s * zdot;
            state.y[j] += dt_s * tb * 0.5 * (state.z[j] + z_new);
            state.z[j] = z_new;
        }
        state.phase = self.canonical.step(state.phase, tb, dt_s);
        state.t_s += dt_s;
        Ok(())
    }
}
