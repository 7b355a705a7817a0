//! The answers: a [`Preference`], the [`Answer`] told for a query, the recorded
//! [`Comparison`], and the QP's view of one answered pair (`Pair`).
//!
//! Depends on nothing else in the crate, so the optimiser, the QP, its active-set solver and
//! the recalibration all import it without importing each other.

use serde::{Deserialize, Serialize};

/// How the candidate compared with the incumbent: `π(candidate, incumbent)`.
///
/// # Examples
/// ```
/// use glis::Preference;
/// assert_eq!(Preference::from_values(1.0, 2.0, 1e-4), Preference::Better);
/// assert_eq!(Preference::from_values(2.0, 2.0 + 1e-5, 1e-4), Preference::Same);
/// assert_eq!(Preference::Worse.as_int(), 1);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Preference {
    /// The candidate was better (`π = −1`).
    Better,
    /// As good (`π = 0`).
    Same,
    /// Worse (`π = +1`).
    Worse,
}

impl Preference {
    /// Synthetic preference from known values (lower is better): better if
    /// `f_candidate < f_incumbent − tol`, worse if `> f_incumbent + tol`, else as good.
    pub fn from_values(f_candidate: f64, f_incumbent: f64, tol: f64) -> Self {
        if f_candidate < f_incumbent - tol {
            Preference::Better
        } else if f_candidate > f_incumbent + tol {
            Preference::Worse
        } else {
            Preference::Same
        }
    }

    /// `π` as −1, 0, +1.
    pub fn as_int(self) -> i8 {
        match self {
            Preference::Better => -1,
            Preference::Same => 0,
            Preference::Worse => 1,
        }
    }
}

/// The answer to a [`Query`](crate::Query): the preference and optional C-GLISp labels of the candidate
/// (`None` counts as `true`). An infeasible candidate never becomes the best.
///
/// # Examples
/// ```
/// use glis::{Answer, Preference};
/// let a = Answer::new(Preference::Worse).infeasible();
/// assert_eq!(a.feasible, Some(false));
/// assert_eq!(a.satisfactory, None);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Answer {
    /// Candidate vs incumbent.
    pub preference: Preference,
    /// Did the candidate satisfy the unknown constraints (e.g. a kinematics check)?
    pub feasible: Option<bool>,
    /// Was the candidate satisfactory?
    pub satisfactory: Option<bool>,
}

impl Answer {
    /// An answer without labels.
    pub fn new(preference: Preference) -> Self {
        Answer {
            preference,
            feasible: None,
            satisfactory: None,
        }
    }

    /// The same answer, labelled infeasible.
    pub fn infeasible(self) -> Self {
        Answer {
            feasible: Some(false),
            ..self
        }
    }

    /// The same answer, labelled unsatisfactory.
    pub fn unsatisfactory(self) -> Self {
        Answer {
            satisfactory: Some(false),
            ..self
        }
    }
}

/// One answered comparison (indices into [`Glisp::samples`](crate::Glisp::samples)).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Comparison {
    /// Index of the candidate.
    pub candidate: usize,
    /// Index of the incumbent.
    pub incumbent: usize,
    /// `π(candidate, incumbent)`.
    pub preference: Preference,
}

/// Relative tolerance of [`Pair::predicted`].
const PREDICTION_TOL: f64 = 1e-6;

/// One answered comparison in sample indices: `first` compared with `second`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Pair {
    pub first: usize,
    pub second: usize,
    pub preference: Preference,
}

impl Pair {
    /// `(better, worse)` indices, or `None` for "as good".
    pub(crate) fn ordered(&self) -> Option<(usize, usize)> {
        match self.preference {
            Preference::Better => Some((self.first, self.second)),
            Preference::Worse => Some((self.second, self.first)),
            Preference::Same => None,
        }
    }

    /// Whether sample `k` is one of the two compared.
    pub(crate) fn involves(&self, k: usize) -> bool {
        self.first == k || self.second == k
    }

    /// The slack weight `c_h`: `best_pair_weight` if the pair contains the current best, else 1.
    pub(crate) fn slack_weight(&self, best: usize, best_pair_weight: f64) -> f64 {
        if self.involves(best) {
            best_pair_weight
        } else {
            1.0
        }
    }

    /// Whether surrogate values `f` (indexed by sample) reproduce this answer with margin `σ`,
    /// up to the QP's accuracy (`PREDICTION_TOL` relative to `σ`): a refit that puts the pair
    /// exactly on its margin predicts it, whichever way rounding falls.
    pub(crate) fn predicted(&self, f: &[f64], sigma: f64) -> bool {
        let tol = PREDICTION_TOL * sigma;
        match self.ordered() {
            Some((b, w)) => f[b] - f[w] <= -sigma + tol,
            None => (f[self.first] - f[self.second]).abs() <= sigma + tol,
        }
    }
}
