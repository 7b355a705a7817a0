//! Settings of the optimiser, their documented defaults (the paper's, and the project's GLISp spec)
//! and their validation.

use crate::{GlispError, LinearConstraints};
use serde::{Deserialize, Serialize};

/// The radial basis function `φ` of the surrogate `Ĵ(θ) = Σ βᵢ φ(ε‖θ − θᵢ‖)`.
///
/// # Examples
/// ```
/// use glis::Rbf;
/// assert_eq!(Rbf::InverseQuadratic.phi(0.0), 1.0);
/// assert!((Rbf::Gaussian.phi(1.0) - (-1.0f64).exp()).abs() < 1e-15);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
#[non_exhaustive]
pub enum Rbf {
    /// `φ(r) = 1 / (1 + r²)` (the paper's choice and the default).
    #[default]
    InverseQuadratic,
    /// `φ(r) = exp(−r²)`.
    Gaussian,
    /// `φ(r) = 1 / √(1 + r²)`.
    InverseMultiquadric,
}

impl Rbf {
    /// `φ` as a function of `r² = ε² ‖θ − θᵢ‖²`.
    #[inline]
    pub fn phi(self, r2: f64) -> f64 {
        match self {
            Rbf::InverseQuadratic => 1.0 / (1.0 + r2),
            Rbf::Gaussian => (-r2).exp(),
            Rbf::InverseMultiquadric => 1.0 / (1.0 + r2).sqrt(),
        }
    }
}

/// How the QP for `β` is solved.
///
/// Both give the QP's unique optimum (it is strongly convex in `β`); they differ in speed.
///
/// # Examples
/// ```
/// assert_eq!(glis::Settings::default().qp_solver, glis::QpSolver::ActiveSet);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
#[non_exhaustive]
pub enum QpSolver {
    /// The default: an exact active-set method on the QP's dual, whose result is accepted
    /// only if it meets the QP's optimality conditions within 1e−8 (relative to `σ` plus the
    /// largest surrogate difference of an answered pair); clarabel solves every problem it does
    /// not certify (ill-conditioned `Φ` of a
    /// small `ε`, `λ = 0`). Leave-one-out refits start from the full problem's active set.
    #[default]
    ActiveSet,
    /// Every QP by clarabel's interior-point method.
    Clarabel,
}

/// Particle swarm settings for minimising the acquisition (scaled units).
///
/// The search stops after `max_iterations` sweeps, or earlier when the swarm's best value
/// has not improved by more than `stall_tolerance` for `stall_iterations` sweeps, or (if
/// `min_improvement > 0`, pyswarm's rule) at the first new best that gains no more than
/// `min_improvement · ΔĴ`; then, if `polish` is set, a compass search refines the best
/// particle. The defaults were chosen by
/// the benchmark in the README (the polish did not change the final gaps, so it is off).
///
/// # Examples
/// ```
/// let pso = glis::PsoSettings::default();
/// assert_eq!(pso.particles, 20);
/// assert!(!pso.polish);
/// assert_eq!(pso.min_improvement, 0.0); // pyswarm's rule off
/// assert!(glis::Settings { pso: glis::PsoSettings { min_improvement: -1.0, ..pso }, ..Default::default() }
///     .validate(2)
///     .is_err());
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct PsoSettings {
    /// Number of particles (default 20).
    pub particles: usize,
    /// Maximum number of sweeps (default 100).
    pub max_iterations: usize,
    /// Sweeps without improvement before stopping (default 10).
    pub stall_iterations: usize,
    /// Improvement below which a sweep counts as stalled (default 1e−9).
    pub stall_tolerance: f64,
    /// Inertia weight ω (default 0.5, as pyswarm).
    pub inertia: f64,
    /// Attraction to the particle's own best φ_p (default 0.5).
    pub cognitive: f64,
    /// Attraction to the swarm's best φ_g (default 0.5).
    pub social: f64,
    /// Refine the best particle with a compass search (default false).
    pub polish: bool,
    /// pyswarm's rule as the reference's GLISp sets it (`minfunc = ΔĴ · PSOminfunc`): stop as
    /// soon as a new swarm best improves on the previous one by no more than
    /// `min_improvement · ΔĴ` (acquisition units); 0 (the default) disables the rule.
    pub min_improvement: f64,
}

impl Default for PsoSettings {
    fn default() -> Self {
        PsoSettings {
            particles: 20,
            max_iterations: 100,
            stall_iterations: 10,
            stall_tolerance: 1e-9,
            inertia: 0.5,
            cognitive: 0.5,
            social: 0.5,
            polish: false,
            min_improvement: 0.0,
        }
    }
}

/// Explicit diversification of the active phase after stagnation (off by default; see the
/// README, *Multi-modal problems*, for what it gains and costs).
///
/// When the last `after` active samples in a row brought no new best (answered "as good" or
/// "worse", or infeasible), the next candidate minimises the acquisition among the points at
/// least `ρ = radius · 2 n^(−1/d)` (scaled units; `2 n^(−1/d)` is the side of a box of the
/// scaled domain's volume shared by `n` samples, the sample spacing) away from every sample,
/// instead of over the whole box: a candidate within the surrogate's resolution of a sample it
/// has already failed to improve on tells little (GLISp's remark on exploration), and the
/// stagnation says the exploitation is stuck in one basin. A new best ends it.
///
/// # Examples
/// ```
/// use glis::{Diversification, Settings};
/// let s = Settings { diversify: Some(Diversification { after: 5, radius: 0.25, until: 1.0 }), ..Default::default() };
/// assert!(s.validate(4).is_ok());
/// assert!(Settings::default().diversify.is_none());
/// let bad = Settings { diversify: Some(Diversification { after: 0, radius: 0.25, until: 1.0 }), ..Default::default() };
/// assert!(bad.validate(4).is_err());
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Diversification {
    /// Active samples in a row without a new best before the candidates diversify (≥ 1).
    pub after: usize,
    /// `ρ` as a fraction of the sample spacing `2 n^(−1/d)`, in `(0, 1]`.
    pub radius: f64,
    /// Diversify only while fewer than `until · N` samples have been taken (`N` the
    /// budget), exploiting in the rest, as C-GLISp's scaled exploration fades with the share
    /// of the budget spent; in `(0, 1]`, 1 (to the end of the budget) is the default and is not
    /// serialised.
    #[serde(default = "one", skip_serializing_if = "is_one")]
    pub until: f64,
}

fn one() -> f64 {
    1.0
}

fn is_one(u: &f64) -> bool {
    *u == 1.0
}

impl Diversification {
    /// Whether the candidate after `n` samples of a budget of `budget`, following a run of
    /// `stagnation` active samples without a new best, diversifies.
    pub fn diversifies(&self, stagnation: usize, n: usize, budget: usize) -> bool {
        stagnation >= self.after && (n as f64) < self.until * budget as f64
    }

    /// `ρ` for `n` samples in dimension `dim`.
    pub fn rho(&self, n: usize, dim: usize) -> f64 {
        self.radius * sample_spacing(n, dim)
    }
}

/// The sample spacing `s = 2 n^(−1/d)` of `n` samples in the scaled box `[−1, 1]^d` (the
/// unit of [`Diversification`]'s and [`Restart`]'s radii).
pub(crate) fn sample_spacing(n: usize, dim: usize) -> f64 {
    2.0 * (n.max(1) as f64).powf(-1.0 / dim.max(1) as f64)
}

/// A trust-region-style restart after near-copies of the best sample (`Settings::restart`,
/// off by default; [`Restart::COORDINATES`] is the default from 4 dimensions on through
/// [`Settings::restart_from_dim`]; see the README, *Multi-modal problems*, for what it gains
/// and costs).
///
/// When the last `after` samples are all active ones within `near · s` of `θ*` (scaled units,
/// `s = 2 n^(−1/d)` the sample spacing of [`Diversification`]), the exploitation is creeping
/// around `θ*` in steps the answers can hardly tell apart. The next candidate then minimises
/// the acquisition among the points at least `radius · s` away from `θ*` (a penalty on the
/// squared shortfall, with the known constraints' weight; the other samples are not
/// excluded). It takes precedence over [`Settings::diversify`] on the steps it triggers.
///
/// With `along_axes`, the restarting candidate instead changes one coordinate of `θ*` only:
/// the acquisition is minimised on each of the `d` lines through `θ*` parallel to a coordinate
/// axis, among the points of the line at least `radius · s` from `θ*`, and the best of the `d`
/// minimisers is taken (as LineBO's coordinate lines through the best point: Kirschner et al.,
/// *Adaptive and Safe Bayesian Optimization in High Dimensions via One-Dimensional Subspaces*,
/// ICML 2019). If that point is infeasible or too near a sample, the ball's rule applies.
///
/// # Examples
/// ```
/// use glis::{Restart, Settings};
/// let r = Restart { after: 1, near: 0.01, radius: 0.25, along_axes: false };
/// let s = Settings { restart: Some(r.clone()), ..Default::default() };
/// assert!(s.validate(4).is_ok());
/// assert!(Settings::default().restart.is_none());
/// let bad = Settings { restart: Some(Restart { near: 0.0, ..r }), ..Default::default() };
/// assert!(bad.validate(4).is_err());
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Restart {
    /// How many of the last samples must be near-copies of `θ*` (≥ 1).
    pub after: usize,
    /// "Near" as a fraction of the sample spacing, in `(0, 1]`.
    pub near: f64,
    /// The distance the restarting candidate keeps from `θ*`, as a fraction of the sample
    /// spacing, in `(0, 1]`.
    pub radius: f64,
    /// Move one coordinate of `θ*` only (default false; not serialised when false, so states
    /// with the three fields above are unchanged).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub along_axes: bool,
}

impl Restart {
    /// The coordinate restart [`Settings::restart_from_dim`] switches on:
    /// `Restart { after: 1, near: 0.01, radius: 0.25, along_axes: true }`.
    ///
    /// With `after: 1` it also fires on the ask after every new best: the best is then the
    /// last sample, which is a near-copy of itself, so that step moves one coordinate of the
    /// new best (not only the steps after a repeated near-copy).
    ///
    /// # Examples
    /// ```
    /// let r = glis::Restart::COORDINATES;
    /// assert!(r.along_axes && r.after == 1 && r.near == 0.01 && r.radius == 0.25);
    /// ```
    // Part of the saved-state contract: a state stores `restart_from_dim`, not this rule,
    // so a state saved by one version continues with the rule of the version that loads
    // it. Changing these values changes how every saved state from 4-D on continues; it
    // needs a state-format change (a new `format_version` or a stored rule) first.
    pub const COORDINATES: Restart = Restart {
        after: 1,
        near: 0.01,
        radius: 0.25,
        along_axes: true,
    };
}

/// Settings of [`crate::Glisp`]. `Default` gives the paper's values (Table I) and the
/// spec's defaults, with one addition: [`Settings::restart_from_dim`] is `Some(4)`, so from
/// 4 dimensions on the coordinate restart ([`Restart::COORDINATES`]) is used unless
/// [`Settings::restart`] or [`Settings::diversify`] is set (up to 3-D the paper's
/// configuration is unchanged). A settings document read without the `restart_from_dim`
/// field (an old state's, or any other) gets `None` for it, not `Some(4)`; the other
/// missing fields take the default's values.
///
/// # Examples
/// ```
/// let s = glis::Settings { budget: 20, ..Default::default() };
/// assert_eq!(s.initial_samples(3), 6); // 2·n when unset
/// assert!((s.sigma_value() - 1.0 / 20.0).abs() < 1e-15);
/// assert!(s.validate(3).is_ok());
/// assert!(glis::Settings { budget: 1, ..Default::default() }.validate(3).is_err());
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct Settings {
    /// `N`: number of tested parameter sets (samples); `N − 1` answers. Default 15.
    pub budget: usize,
    /// `N̄`: number of initial Latin hypercube samples; `None` means `2·n`.
    pub initial: Option<usize>,
    /// `δ_E`: exploration weight (default 0.5).
    pub delta_e: f64,
    /// RBF `φ` (default inverse quadratic).
    pub rbf: Rbf,
    /// Initial shape parameter `ε` (default 1).
    pub epsilon: f64,
    /// `λ`: ridge weight on `β` in the QP (default 1e−6).
    pub lambda: f64,
    /// `σ`: separation of preferences in the QP; `None` means `1/N`.
    pub sigma: Option<f64>,
    /// `c_h` of slacks of pairs that contain the current best (default 10; others 1).
    pub best_pair_weight: f64,
    /// Recalibrate `ε` by leave-one-out cross-validation at the sample counts `I` (default true).
    pub recalibrate: bool,
    /// Seed of the random generator (default 0).
    pub seed: u64,
    /// Random Latin hypercubes among which the maximin one is kept (default 20).
    pub lhs_designs: usize,
    /// `ρ`: penalty weight of known-constraint violation in the acquisition (default 1000).
    pub penalty: f64,
    /// Clarabel's iteration limit for the QP (default 100). A solve that fails is retried once
    /// from a cold start with ten times as many iterations before it is an error.
    pub qp_max_iter: u32,
    /// A new sample never lies closer than this (scaled units) to an existing one (default 1e−6).
    pub min_distance: f64,
    /// Known linear constraints `Aθ ≤ b` (unscaled units).
    pub linear: Option<LinearConstraints>,
    /// Particle swarm of the acquisition search.
    pub pso: PsoSettings,
    /// Threads that score the ten ε candidates of a recalibration; 0 (the default) means the
    /// machine's available parallelism. The result does not depend on it.
    pub threads: usize,
    /// How the QP is solved (default: certified active set, clarabel for the rest).
    pub qp_solver: QpSolver,
    /// Explicit diversification after stagnation (default off; not serialised when off, so
    /// the states of the default settings are unchanged).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub diversify: Option<Diversification>,
    /// Restart away from `θ*` after near-copies of it (default off; not serialised when off).
    /// When set it is used in every dimension; when off, [`Settings::restart_from_dim`] decides.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub restart: Option<Restart>,
    /// The dimension from which [`Restart::COORDINATES`] is used when [`Settings::restart`]
    /// is `None` (see [`Settings::restart_for`]); `None` turns it off, `Some(0)` is an error.
    /// An explicit [`Settings::diversify`] opts out of it (the two were never measured
    /// together): with `diversify` set and `restart` `None` there is no restart in any
    /// dimension.
    ///
    /// The rule it switches on has `after: 1`, so it also fires on the ask after every new
    /// best (the best is then the last sample).
    ///
    /// `Settings::default()` sets `Some(4)`: up to the paper's dimension (3, `θ = [τ̄, k_s,
    /// k_m]`) the paper's configuration (no restart) is kept, because on the benchmark's
    /// problems of 1–3 dimensions the coordinate restart was measured costlier (Branin's
    /// median 2×, the 1-D function's 1.28×, the paper's problem's 1.12×); from 4 on it is the
    /// measured rule (LineBO's coordinate lines, Kirschner et al., ICML 2019, are a method for
    /// higher dimensions). The threshold was chosen with that suite in view: every problem
    /// of the original suite has at most 3 dimensions, so they are untouched by construction,
    /// and nothing measured says that 4 is the best boundary (README, *Default from 4
    /// dimensions*).
    ///
    /// A state saved without this field (by a version before it) loads with `None`, so it
    /// continues as before; `Some` is serialised. The same holds for any settings document
    /// read without the field (the other missing fields take `Settings::default()`'s values,
    /// this one `None`): write `"restart_from_dim": 4` to get the default's rule.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub restart_from_dim: Option<usize>,
    /// C-GLISp's scaled exploration term (Zhu, Piga, Bemporad, IEEE TCST 2022; glis 2.0.2's
    /// `scale_delta`, off there by default): with `k = (n − 1)/N` for `n` samples,
    /// `z(x) = (1 − k) arctan(u(x) · w*) + k arctan(u(x))`, `u = 1/Σ_i d_i⁻²` and
    /// `w* = Σ_{i ≠ best} 1/‖x* − x_i‖²` in the scaled coordinates `x ∈ [−1, 1]ⁿ` (0 if a sample
    /// coincides with the best), instead of
    /// `arctan(u(x))`. Default off; not serialised when off.
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub scale_delta: bool,
}

impl Default for Settings {
    fn default() -> Self {
        Settings {
            budget: 15,
            initial: None,
            delta_e: 0.5,
            rbf: Rbf::InverseQuadratic,
            epsilon: 1.0,
            lambda: 1e-6,
            sigma: None,
            best_pair_weight: 10.0,
            recalibrate: true,
            seed: 0,
            lhs_designs: 20,
            penalty: 1000.0,
            qp_max_iter: 100,
            min_distance: 1e-6,
            linear: None,
            pso: PsoSettings::default(),
            threads: 0,
            qp_solver: QpSolver::ActiveSet,
            diversify: None,
            restart: None,
            restart_from_dim: Some(4),
            scale_delta: false,
        }
    }
}

fn bad(field: &'static str, value: f64, reason: &'static str) -> GlispError {
    GlispError::InvalidSetting {
        field,
        value,
        reason,
    }
}

fn check_nonneg(field: &'static str, v: f64) -> Result<(), GlispError> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err(bad(field, v, "must be finite and ≥ 0"))
    }
}

fn check_pos(field: &'static str, v: f64) -> Result<(), GlispError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(bad(field, v, "must be finite and > 0"))
    }
}

impl Settings {
    /// Worker threads of a recalibration: `threads`, or the available parallelism if 0.
    pub fn worker_threads(&self) -> usize {
        if self.threads > 0 {
            self.threads
        } else {
            std::thread::available_parallelism().map_or(1, |n| n.get())
        }
    }

    /// The restart rule used in dimension `dim`: [`Settings::restart`] if set, else none
    /// when [`Settings::diversify`] is set (an explicit diversification opts out of the
    /// dimension default), else [`Restart::COORDINATES`] when `restart_from_dim` is `Some(m)`
    /// with `dim ≥ m`, else none.
    ///
    /// # Examples
    /// ```
    /// use glis::{Restart, Settings};
    /// let s = Settings::default();
    /// assert_eq!(s.restart_for(3), None); // the paper's configuration up to 3-D
    /// assert_eq!(s.restart_for(4), Some(&Restart::COORDINATES));
    /// let off = Settings { restart_from_dim: None, ..Default::default() };
    /// assert_eq!(off.restart_for(6), None);
    /// let d = glis::Diversification { after: 5, radius: 0.25, until: 1.0 };
    /// let div = Settings { diversify: Some(d), ..Default::default() };
    /// assert_eq!(div.restart_for(6), None); // an explicit diversify opts out
    /// ```
    pub fn restart_for(&self, dim: usize) -> Option<&Restart> {
        match (&self.restart, self.restart_from_dim) {
            (Some(r), _) => Some(r),
            (None, _) if self.diversify.is_some() => None,
            (None, Some(m)) if dim >= m => Some(&Restart::COORDINATES),
            _ => None,
        }
    }

    /// `N̄` for a problem of dimension `dim`.
    pub fn initial_samples(&self, dim: usize) -> usize {
        self.initial.unwrap_or(2 * dim)
    }

    /// `σ` (`1/N` unless set).
    pub fn sigma_value(&self) -> f64 {
        self.sigma.unwrap_or(1.0 / self.budget.max(1) as f64)
    }

    /// The sample counts at which `ε` is recalibrated, eq. (I_set):
    /// `{N̄, N̄ + ⌊(N−N̄)/4⌋, N̄ + ⌊(N−N̄)/2⌋, N̄ + ⌊3(N−N̄)/4⌋}` (sorted, without repeats).
    ///
    /// # Examples
    /// ```
    /// let s = glis::Settings { budget: 15, initial: Some(6), ..Default::default() };
    /// assert_eq!(s.recalibration_points(3), vec![6, 8, 10, 12]);
    /// ```
    pub fn recalibration_points(&self, dim: usize) -> Vec<usize> {
        let nb = self.initial_samples(dim);
        let n = self.budget;
        let r = n.saturating_sub(nb);
        let mut v = vec![nb, nb + r / 4, nb + r / 2, nb + 3 * r / 4];
        v.dedup();
        v
    }

    /// Checks every field for a problem of dimension `dim`.
    ///
    /// # Errors
    /// [`GlispError::InvalidSetting`] naming the field, or an error of the linear constraints.
    pub fn validate(&self, dim: usize) -> Result<(), GlispError> {
        if self.budget < 2 {
            return Err(bad("budget", self.budget as f64, "must be ≥ 2"));
        }
        let nb = self.initial_samples(dim);
        if nb < 2 || nb > self.budget {
            return Err(bad("initial", nb as f64, "must be in [2, budget]"));
        }
        check_nonneg("delta_e", self.delta_e)?;
        check_pos("epsilon", self.epsilon)?;
        check_nonneg("lambda", self.lambda)?;
        check_pos("sigma", self.sigma_value())?;
        check_pos("best_pair_weight", self.best_pair_weight)?;
        if self.lhs_designs == 0 {
            return Err(bad("lhs_designs", 0.0, "must be ≥ 1"));
        }
        check_nonneg("penalty", self.penalty)?;
        if self.qp_max_iter == 0 {
            return Err(bad("qp_max_iter", 0.0, "must be ≥ 1"));
        }
        check_nonneg("min_distance", self.min_distance)?;
        if self.min_distance >= 1.0 {
            return Err(bad("min_distance", self.min_distance, "must be < 1"));
        }
        let p = &self.pso;
        if p.particles < 2 {
            return Err(bad("pso.particles", p.particles as f64, "must be ≥ 2"));
        }
        if p.max_iterations == 0 {
            return Err(bad("pso.max_iterations", 0.0, "must be ≥ 1"));
        }
        if p.stall_iterations == 0 {
            return Err(bad("pso.stall_iterations", 0.0, "must be ≥ 1"));
        }
        check_nonneg("pso.stall_tolerance", p.stall_tolerance)?;
        check_nonneg("pso.min_improvement", p.min_improvement)?;
        check_nonneg("pso.inertia", p.inertia)?;
        check_nonneg("pso.cognitive", p.cognitive)?;
        check_nonneg("pso.social", p.social)?;
        if let Some(dv) = &self.diversify {
            if dv.after == 0 {
                return Err(bad("diversify.after", 0.0, "must be ≥ 1"));
            }
            if !(dv.radius > 0.0 && dv.radius <= 1.0) {
                return Err(bad("diversify.radius", dv.radius, "must be in (0, 1]"));
            }
            if !(dv.until > 0.0 && dv.until <= 1.0) {
                return Err(bad("diversify.until", dv.until, "must be in (0, 1]"));
            }
        }
        if let Some(r) = &self.restart {
            if r.after == 0 {
                return Err(bad("restart.after", 0.0, "must be ≥ 1"));
            }
            if !(r.near > 0.0 && r.near <= 1.0) {
                return Err(bad("restart.near", r.near, "must be in (0, 1]"));
            }
            if !(r.radius > 0.0 && r.radius <= 1.0) {
                return Err(bad("restart.radius", r.radius, "must be in (0, 1]"));
            }
        }
        if self.restart_from_dim == Some(0) {
            return Err(bad(
                "restart_from_dim",
                0.0,
                "must be ≥ 1 (None turns the coordinate restart off)",
            ));
        }
        if let Some(l) = &self.linear {
            l.validate(dim)?;
        }
        Ok(())
    }
}
