//! Why a finding of [`crate::summary::findings`] is not reproduced: for each finding, a few
//! numbers measured from the same runs as the finding itself (never a sentence typed by hand),
//! rendered as one line by each result's `Display`.
//!
//! - [`costlier_terms`] (the robot helps): the weighted cost terms of θ* against the static
//!   test, for the participants whose θ* costs more;
//! - [`lambda_z_halves`] (λ_z > 0): the hand height's spread within the two halves of each run
//!   against the whole run ([`split_variance`]), for the participants with λ_z ≤ 0;
//! - [`overhead_excursions`] (ξ_opt < 1): how long and when the optimised hand is at or above
//!   the shoulder, for the participants with ξ_opt ≥ 1;
//! - [`baseline_gap`] (λ_x beyond its baseline);
//! - [`gain_split`] (height and k_m* or k_s*): the latent cost of the tested θ with a high
//!   gain against a low one, for the shorter and the taller half of the cohort;
//! - [`pace_range`] (the run length and the pace);
//! - [`stopped_kinds`] (runs stopped at a limit).
//!
//! The halves of a run are its halves in time (split at the middle of its first and last
//! sample): the piece's two patches as the simple participant paints them (it switches at
//! `T/2`), and near the ergonomic participant's switch (when the piece passes the middle of the
//! demonstrated path; in the static test at half the pace, which is `T/2` there).

use crate::feasibility::ViolationKind;
use crate::study::{ParticipantReport, StudyReport};
use std::fmt;

fn mean(v: impl IntoIterator<Item = f64>) -> Option<f64> {
    let (mut s, mut n) = (0.0, 0usize);
    for x in v {
        s += x;
        n += 1;
    }
    (n > 0).then(|| s / n as f64).filter(|m| m.is_finite())
}

fn range(v: impl IntoIterator<Item = f64>) -> Option<(f64, f64)> {
    v.into_iter().fold(None, |r, x| match r {
        None => Some((x, x)),
        Some((a, b)) => Some((x.min(a), x.max(b))),
    })
}

/// `v` with its sign, `decimals` after the point, the minus sign typeset.
fn signed(v: f64, decimals: usize) -> String {
    format!("{v:+.decimals$}").replace('-', "−")
}

/// The population variance of two groups pooled, split into its within-group and
/// between-group parts (`total = within + between`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VarianceSplit {
    /// The variance of both groups pooled.
    pub total: f64,
    /// The sample-weighted mean of the groups' own variances.
    pub within: f64,
    /// The sample-weighted variance of the groups' means about the pooled mean.
    pub between: f64,
    /// The second group's mean minus the first's.
    pub step: f64,
}

/// The [`VarianceSplit`] of `first` and `second` (population variances, `ddof` 0); `None`
/// when a group is empty or a value is not finite.
///
/// # Examples
/// ```
/// let s = copaint::explain::split_variance(&[0.0, 2.0], &[4.0, 6.0]).unwrap();
/// assert_eq!((s.within, s.between, s.total, s.step), (1.0, 4.0, 5.0, 4.0));
/// ```
pub fn split_variance(first: &[f64], second: &[f64]) -> Option<VarianceSplit> {
    let m1 = mean(first.iter().copied())?;
    let m2 = mean(second.iter().copied())?;
    let (n1, n2) = (first.len() as f64, second.len() as f64);
    let n = n1 + n2;
    let m = (n1 * m1 + n2 * m2) / n;
    let ss = |v: &[f64], c: f64| v.iter().map(|x| (x - c) * (x - c)).sum::<f64>();
    let split = VarianceSplit {
        total: (ss(first, m) + ss(second, m)) / n,
        within: (ss(first, m1) + ss(second, m2)) / n,
        between: (n1 * (m1 - m) * (m1 - m) + n2 * (m2 - m) * (m2 - m)) / n,
        step: m2 - m1,
    };
    [split.total, split.within, split.between]
        .iter()
        .all(|v| v.is_finite())
        .then_some(split)
}

/// A trace's spread over the whole run and within its two halves in time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HalvesSpread {
    /// Standard deviation over the run (m).
    pub sigma_m: f64,
    /// `√within` of [`split_variance`] of the halves (m).
    pub within_m: f64,
    /// The second half's mean minus the first's (m).
    pub step_m: f64,
}

/// The [`HalvesSpread`] of the values `z` at times `t`, split at the middle of `t`'s span
/// (samples before it are the first half); `None` for traces of different lengths, a half
/// without samples or values that are not finite.
///
/// # Examples
/// ```
/// // Two halves of a run, each at its own height, 0.2 m apart: no spread within them.
/// let t = [0.0, 1.0, 2.0, 3.0];
/// let h = copaint::explain::halves_spread(&t, &[0.5, 0.5, 0.3, 0.3]).unwrap();
/// assert!((h.sigma_m - 0.1).abs() < 1e-12 && h.within_m == 0.0 && (h.step_m + 0.2).abs() < 1e-12);
/// ```
pub fn halves_spread(t: &[f64], z: &[f64]) -> Option<HalvesSpread> {
    if t.len() != z.len() {
        return None;
    }
    let (t0, t1) = range(t.iter().copied())?;
    let middle = 0.5 * (t0 + t1);
    let (mut first, mut second) = (Vec::new(), Vec::new());
    for (&ti, &zi) in t.iter().zip(z) {
        if ti < middle {
            first.push(zi);
        } else {
            second.push(zi);
        }
    }
    let s = split_variance(&first, &second)?;
    Some(HalvesSpread {
        sigma_m: s.total.sqrt(),
        within_m: s.within.sqrt(),
        step_m: s.step,
    })
}

fn mean_spread(v: &[HalvesSpread]) -> Option<HalvesSpread> {
    Some(HalvesSpread {
        sigma_m: mean(v.iter().map(|h| h.sigma_m))?,
        within_m: mean(v.iter().map(|h| h.within_m))?,
        step_m: mean(v.iter().map(|h| h.step_m))?,
    })
}

fn participants(
    reports: &[StudyReport],
) -> impl Iterator<Item = (&StudyReport, &ParticipantReport)> + '_ {
    reports
        .iter()
        .flat_map(|r| r.participants.iter().map(move |p| (r, p)))
}

/// The mean weighted cost terms of θ* against the static test, for the participants whose θ*
/// costs more than their static test.
#[derive(Debug, Clone, PartialEq)]
pub struct TermGap {
    /// How many participants.
    pub participants: usize,
    /// Each term's mean difference θ* − static (cost units), the largest first.
    pub terms: Vec<(&'static str, f64)>,
    /// The mean difference of the totals.
    pub total: f64,
    /// Their mean painted fraction with θ* (0..1).
    pub painted_optimized: f64,
    /// Their mean painted fraction in the static test.
    pub painted_static: f64,
}

/// The [`TermGap`] of the participants whose optimised test costs more than the static test
/// (`None` when there are none), each cost split with its study's model and weights
/// ([`crate::operator::RunCost::weighted_terms`]).
pub fn costlier_terms(reports: &[StudyReport]) -> Option<TermGap> {
    let worse: Vec<_> = participants(reports)
        .filter(|(_, p)| p.optimized_cost.total > p.static_cost.total)
        .collect();
    let mut sums: Vec<(&'static str, f64)> = Vec::new();
    for (r, p) in &worse {
        let o = p.optimized_cost.weighted_terms(r.operator, &r.weights);
        let s = p.static_cost.weighted_terms(r.operator, &r.weights);
        for ((name, a), (_, b)) in o.into_iter().zip(s) {
            match sums.iter_mut().find(|t| t.0 == name) {
                Some(t) => t.1 += a - b,
                None => sums.push((name, a - b)),
            }
        }
    }
    let n = worse.len() as f64;
    let mut terms: Vec<_> = sums.into_iter().map(|(k, v)| (k, v / n)).collect();
    terms.sort_by(|a, b| b.1.total_cmp(&a.1));
    Some(TermGap {
        participants: worse.len(),
        terms,
        total: mean(
            worse
                .iter()
                .map(|(_, p)| p.optimized_cost.total - p.static_cost.total),
        )?,
        painted_optimized: mean(worse.iter().map(|(_, p)| p.optimized_cost.painted_fraction))?,
        painted_static: mean(worse.iter().map(|(_, p)| p.static_cost.painted_fraction))?,
    })
}

impl fmt::Display for TermGap {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let terms: Vec<_> = self
            .terms
            .iter()
            .map(|(k, v)| format!("{k} {}", signed(*v, 2)))
            .collect();
        write!(
            f,
            "for the {} whose θ* costs more than their static test, θ* − static per weighted term (mean, cost units): {} (total {}); painted {:.0} % with θ* against {:.0} % static",
            self.participants,
            terms.join(", "),
            signed(self.total, 2),
            100.0 * self.painted_optimized,
            100.0 * self.painted_static
        )
    }
}

/// The hand height's spread of the optimised and the static tests ([`HalvesSpread`], means
/// over the participants), for the participants with λ_z ≤ 0.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HeightHalves {
    /// How many participants.
    pub participants: usize,
    /// The optimised tests.
    pub optimized: HalvesSpread,
    /// The static tests.
    pub static_: HalvesSpread,
}

/// The [`HeightHalves`] of the participants with λ_z ≤ 0 (`None` when there are none or a
/// trace cannot be split).
pub fn lambda_z_halves(reports: &[StudyReport]) -> Option<HeightHalves> {
    let (mut o, mut s) = (Vec::new(), Vec::new());
    for (_, p) in participants(reports).filter(|(_, p)| p.lambda_z <= 0.0) {
        o.push(halves_spread(&p.opt_t, &p.opt_z)?);
        s.push(halves_spread(&p.static_t, &p.static_z)?);
    }
    Some(HeightHalves {
        participants: o.len(),
        optimized: mean_spread(&o)?,
        static_: mean_spread(&s)?,
    })
}

impl fmt::Display for HeightHalves {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let (o, s) = (&self.optimized, &self.static_);
        write!(
            f,
            "for the {} with λ_z ≤ 0 (means): hand σz over the run {:.3} m with θ* against {:.3} m static, within the run's two halves {:.3} m against {:.3} m; the second half's mean hand height minus the first's {} m with θ*, {} m static",
            self.participants,
            o.sigma_m,
            s.sigma_m,
            o.within_m,
            s.within_m,
            signed(o.step_m, 3),
            signed(s.step_m, 3)
        )
    }
}

/// How the optimised hand reached the shoulder, for the participants with ξ_opt ≥ 1.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Excursions {
    /// How many participants.
    pub participants: usize,
    /// The mean fraction of the optimised test's samples with ξ ≥ 1.
    pub share_mean: f64,
    /// The largest such fraction.
    pub share_max: f64,
    /// When ξ reached its maximum, as a fraction of the run (mean).
    pub peak_at_mean: f64,
    /// The earliest and latest of those.
    pub peak_at: (f64, f64),
}

/// The [`Excursions`] of the participants with ξ_opt ≥ 1 (`None` when there are none).
pub fn overhead_excursions(reports: &[StudyReport]) -> Option<Excursions> {
    let (mut share, mut peak) = (Vec::new(), Vec::new());
    for (_, p) in participants(reports).filter(|(_, p)| p.xi.optimized.max >= 1.0) {
        let (xi, t) = (&p.opt_xi, &p.opt_t);
        let (k, _) = xi
            .iter()
            .enumerate()
            .fold(None, |best: Option<(usize, f64)>, (k, &v)| match best {
                Some((_, b)) if b >= v => best,
                _ => Some((k, v)),
            })?;
        let (t0, t1) = range(t.iter().copied())?;
        let at = t.get(k).map(|&tk| (tk - t0) / (t1 - t0))?;
        share.push(xi.iter().filter(|&&v| v >= 1.0).count() as f64 / xi.len() as f64);
        peak.push(at);
    }
    Some(Excursions {
        participants: share.len(),
        share_mean: mean(share.iter().copied())?,
        share_max: range(share.iter().copied())?.1,
        peak_at_mean: mean(peak.iter().copied())?,
        peak_at: range(peak.iter().copied())?,
    })
}

impl fmt::Display for Excursions {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "for the {} with ξ_opt ≥ 1: the hand at or above the shoulder in {:.1} % of the optimised test's samples (mean; at most {:.1} %), its highest at {:.0}–{:.0} % of the run (mean {:.0} %)",
            self.participants,
            100.0 * self.share_mean,
            100.0 * self.share_max,
            100.0 * self.peak_at.0,
            100.0 * self.peak_at.1,
            100.0 * self.peak_at_mean
        )
    }
}

/// λ_x and its baseline, for the participants whose λ_x is not beyond it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BaselineGap {
    /// How many participants with a baseline.
    pub participants: usize,
    /// How many more without one (their static trace too short or constant).
    pub without_baseline: usize,
    /// Their mean λ_x.
    pub lambda_x: f64,
    /// Their mean baseline.
    pub baseline: f64,
}

/// The [`BaselineGap`] of the participants with λ_x ≤ its baseline (`None` when every
/// participant's λ_x is beyond it).
pub fn baseline_gap(reports: &[StudyReport]) -> Option<BaselineGap> {
    let short: Vec<_> = participants(reports)
        .map(|(_, p)| p)
        .filter(|p| !p.lambda_x_excess.is_some_and(|e| e > 0.0))
        .collect();
    let with: Vec<_> = short
        .iter()
        .filter_map(|p| p.lambda_x_baseline.map(|b| (p.lambda_x, b)))
        .collect();
    if short.is_empty() {
        return None;
    }
    Some(BaselineGap {
        participants: with.len(),
        without_baseline: short.len() - with.len(),
        lambda_x: mean(with.iter().map(|w| w.0)).unwrap_or(f64::NAN),
        baseline: mean(with.iter().map(|w| w.1)).unwrap_or(f64::NAN),
    })
}

impl fmt::Display for BaselineGap {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.participants > 0 {
            write!(
                f,
                "for the {} with λ_x ≤ its baseline: mean λ_x {:.1} % against a mean baseline of {:.1} %",
                self.participants,
                100.0 * self.lambda_x,
                100.0 * self.baseline
            )?;
        }
        match (self.participants, self.without_baseline) {
            (_, 0) => Ok(()),
            (0, k) => write!(f, "{k} without a baseline"),
            (_, k) => write!(f, "; {k} more without a baseline"),
        }
    }
}

/// The tested θ's latent cost with a high gain against a low one in one half of the cohort.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GainHalf {
    /// How many participants tested both a high and a low gain.
    pub participants: usize,
    /// Their mean latent cost of the tested θ with the gain at or above the split.
    pub high: f64,
    /// … below it.
    pub low: f64,
}

/// [`GainHalf`] for the shorter and the taller half of the cohort.
#[derive(Debug, Clone, PartialEq)]
pub struct GainSplit {
    /// The gain's name (`k_m`, `k_s`).
    pub gain: &'static str,
    /// Where the gain is split: the middle of the paper's bounds.
    pub split: f64,
    /// The cohort's median height (m): the shorter half below it, the taller at or above.
    pub median_height_m: f64,
    /// The participants below the median height.
    pub short: GainHalf,
    /// The participants at or above it.
    pub tall: GainHalf,
}

/// The [`GainSplit`] of θ's component `component` (1 = k_s, 2 = k_m): per participant, the
/// mean latent cost of their tested θ (executed and feasible) with the gain at or above the
/// middle of its bounds and below it; those means averaged over the participants with both,
/// in each half of the cohort split at the median height. `None` for another component or an
/// empty cohort.
pub fn gain_split(reports: &[StudyReport], component: usize) -> Option<GainSplit> {
    let gain = *[None, Some("k_s"), Some("k_m")].get(component)?.as_ref()?;
    let split = 0.5 * (crate::theta::LOWER[component] + crate::theta::UPPER[component]);
    let mut heights: Vec<f64> = participants(reports).map(|(_, p)| p.height_m).collect();
    heights.sort_by(f64::total_cmp);
    let n = heights.len();
    let median = match n {
        0 => return None,
        n if n % 2 == 1 => heights[n / 2],
        n => 0.5 * (heights[n / 2 - 1] + heights[n / 2]),
    };
    let half = |tall: bool| {
        let mut pairs = Vec::new();
        for (_, p) in participants(reports).filter(|(_, p)| (p.height_m >= median) == tall) {
            let costs = |high: bool| {
                mean(p.iterations.iter().filter_map(|it| {
                    let c = it.latent_cost?;
                    let g = *it.theta.get(component)?;
                    ((g >= split) == high).then_some(c)
                }))
            };
            if let (Some(h), Some(l)) = (costs(true), costs(false)) {
                pairs.push((h, l));
            }
        }
        GainHalf {
            participants: pairs.len(),
            high: mean(pairs.iter().map(|p| p.0)).unwrap_or(f64::NAN),
            low: mean(pairs.iter().map(|p| p.1)).unwrap_or(f64::NAN),
        }
    };
    Some(GainSplit {
        gain,
        split,
        median_height_m: median,
        short: half(false),
        tall: half(true),
    })
}

impl fmt::Display for GainSplit {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let half = |h: &GainHalf| {
            if h.participants == 0 {
                return "no participant tested both".to_string();
            }
            format!(
                "{:.3} against {:.3} (Δ {}, {} participants)",
                h.high,
                h.low,
                signed(h.high - h.low, 2),
                h.participants
            )
        };
        write!(
            f,
            "mean latent cost of the tested θ with {g} ≥ {s} against {g} < {s} (per participant, then averaged): below the median height {m:.2} m {}; at or above it {}",
            half(&self.short),
            half(&self.tall),
            g = self.gain,
            s = self.split,
            m = self.median_height_m
        )
    }
}

/// The range of the optimised run lengths `1/τ̄*` against the range of the paces (s).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PaceRange {
    /// Shortest and longest `1/τ̄*` (s).
    pub run_s: (f64, f64),
    /// Shortest and longest pace (s).
    pub pace_s: (f64, f64),
}

/// The [`PaceRange`] of the cohort (`None` when it is empty).
pub fn pace_range(reports: &[StudyReport]) -> Option<PaceRange> {
    let ps: Vec<_> = participants(reports).map(|(_, p)| p).collect();
    Some(PaceRange {
        run_s: range(
            ps.iter()
                .filter_map(|p| p.theta_star.first().map(|t| 1.0 / t)),
        )?,
        pace_s: range(ps.iter().map(|p| p.pace_s))?,
    })
}

impl fmt::Display for PaceRange {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let (r, p) = (self.run_s, self.pace_s);
        write!(
            f,
            "1/τ̄* spans {:.0}–{:.0} s ({:.0} s) while the paces span {:.0}–{:.0} s ({:.0} s)",
            r.0,
            r.1,
            r.1 - r.0,
            p.0,
            p.1,
            p.1 - p.0
        )
    }
}

/// The executed runs stopped at a limit, counted by what was broken.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct StoppedKinds(pub Vec<(&'static str, usize)>);

/// The [`StoppedKinds`] of the cohort's executed runs (`None` when none was stopped).
pub fn stopped_kinds(reports: &[StudyReport]) -> Option<StoppedKinds> {
    let mut counts: Vec<(&'static str, usize)> = Vec::new();
    for (_, p) in participants(reports) {
        for it in p.iterations.iter().filter(|it| it.executed && !it.feasible) {
            let name = match it.violation.as_ref().map(|v| v.kind) {
                Some(ViolationKind::Unreachable) => "unreachable",
                Some(ViolationKind::Position) => "joint position",
                Some(ViolationKind::Velocity) => "joint speed",
                Some(ViolationKind::Acceleration) => "joint acceleration",
                Some(ViolationKind::IkBranchJump) => "ik branch jump",
                Some(ViolationKind::Braking) => "braking",
                Some(ViolationKind::Recorded) | None => "other",
            };
            match counts.iter_mut().find(|c| c.0 == name) {
                Some(c) => c.1 += 1,
                None => counts.push((name, 1)),
            }
        }
    }
    counts.sort_by_key(|c| std::cmp::Reverse(c.1));
    (!counts.is_empty()).then_some(StoppedKinds(counts))
}

impl fmt::Display for StoppedKinds {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let parts: Vec<_> = self.0.iter().map(|(k, n)| format!("{k} {n}")).collect();
        write!(
            f,
            "the stopped runs by the limit reached: {}",
            parts.join(", ")
        )
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::operator::{CostWeights, GunAim, OperatorModel, RunCost};
    use crate::study::IterationReport;
    use ergo_metrics::{XiPair, XiSummary};
    use proptest::prelude::*;

    pub(crate) fn cost(painted: f64, arm: f64) -> RunCost {
        let mut c = RunCost {
            hand_dispersion_m: 0.3,
            mean_wrist_rad: 0.2,
            overhead_fraction: 0.0,
            painted_fraction: painted,
            pace_mismatch: 0.1,
            upper_arm_points: arm,
            wrist_points: 0.4,
            trunk_points: 0.0,
            total: 0.0,
        };
        let w = CostWeights::default();
        c.total = c
            .weighted_terms(OperatorModel::Ergonomic, &w)
            .iter()
            .map(|t| t.1)
            .sum();
        c
    }

    fn xi(max: f64) -> XiSummary {
        XiSummary {
            mean: 0.8,
            std: 0.1,
            max,
            frac_at_or_above_1: 0.0,
        }
    }

    pub(crate) fn iteration(theta: [f64; 3], cost: Option<f64>) -> IterationReport {
        IterationReport {
            theta: theta.to_vec(),
            answer: None,
            feasible: true,
            violation: None,
            executed: true,
            painted_fraction: 0.8,
            latent_cost: cost,
            best: theta.to_vec(),
            missed_cycles: 0,
            questionnaire: None,
        }
    }

    /// A participant whose every measure is set by hand: the robot helps (θ* cheaper), λ_x
    /// beyond its baseline, λ_z > 0, the hand below the shoulder; the traces are flat.
    pub(crate) fn participant(id: &str, height_m: f64) -> ParticipantReport {
        let t: Vec<f64> = (0..10).map(f64::from).collect();
        ParticipantReport {
            id: id.into(),
            height_m,
            pace_s: 20.0,
            gun: GunAim::Free,
            iterations: vec![iteration([0.05, 0.5, 1.0], Some(4.0))],
            theta_star: vec![0.05, 0.5, 1.0],
            lambda_x: 0.5,
            lambda_x_baseline: Some(0.3),
            lambda_x_excess: Some(0.2),
            lambda_z: 0.1,
            xi: XiPair {
                static_: xi(0.9),
                optimized: xi(0.9),
            },
            clusters: Vec::new(),
            lateral_improved: true,
            overhead_improved: true,
            static_cost: cost(0.8, 1.0),
            optimized_cost: cost(0.8, 0.5),
            best_initial_cost: 4.0,
            painted_fraction: 0.8,
            questionnaire_static: None,
            questionnaire_optimized: None,
            wall_s: 0.0,
            static_x: vec![0.0; 10],
            opt_x: vec![0.0; 10],
            static_xi: vec![0.8; 10],
            opt_xi: vec![0.8; 10],
            static_t: t.clone(),
            opt_t: t,
            static_z: vec![0.4; 10],
            opt_z: vec![0.4; 10],
            trajectory: Vec::new(),
        }
    }

    pub(crate) fn study(participants: Vec<ParticipantReport>) -> StudyReport {
        StudyReport {
            participants,
            budget: 1,
            initial: 1,
            seed: 0,
            runs_executed: 0,
            robot_time_s: 0.0,
            wall_s: 0.0,
            incomplete: Vec::new(),
            placement: None,
            operator: OperatorModel::Ergonomic,
            weights: CostWeights::default(),
        }
    }

    #[test]
    fn a_theta_worse_only_by_its_unpainted_term_names_that_term() {
        let mut p = participant("P", 1.7);
        p.optimized_cost = cost(0.6, 1.0);
        let good = participant("Q", 1.8);
        let g = costlier_terms(&[study(vec![p, good])]).unwrap();
        assert_eq!(g.participants, 1);
        // 3 × (0.8 − 0.6) = 0.6 more, every other term the same.
        assert_eq!(g.terms[0].0, "unpainted");
        assert!((g.terms[0].1 - 0.6).abs() < 1e-12, "{g:?}");
        assert!(g.terms[1..].iter().all(|t| t.1.abs() < 1e-12), "{g:?}");
        assert!((g.total - 0.6).abs() < 1e-12);
        assert_eq!((g.painted_optimized, g.painted_static), (0.6, 0.8));
        let line = g.to_string();
        assert!(
            line.contains("unpainted +0.60") && line.contains("painted 60 %"),
            "{line}"
        );
        assert!(costlier_terms(&[study(vec![participant("Q", 1.8)])]).is_none());
    }

    #[test]
    fn two_halves_at_different_heights_give_the_between_part() {
        // First half at 0.5 ± 0.1 m, second at 0.2 ± 0.1 m: within variance 0.01 m², the
        // halves' means 0.3 m apart add (0.15 m)² = 0.0225 m², σ = √0.0325 m.
        let t = [0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0];
        let z = [0.4, 0.6, 0.4, 0.6, 0.1, 0.3, 0.1, 0.3];
        let h = halves_spread(&t, &z).unwrap();
        assert!((h.within_m - 0.1).abs() < 1e-12, "{h:?}");
        assert!((h.sigma_m - 0.0325_f64.sqrt()).abs() < 1e-12, "{h:?}");
        assert!((h.step_m + 0.3).abs() < 1e-12, "{h:?}");
        let mut p = participant("P", 1.6);
        p.lambda_z = -0.2;
        p.opt_t = t.to_vec();
        p.opt_z = z.to_vec();
        let q = participant("Q", 1.9);
        let s = lambda_z_halves(&[study(vec![p, q])]).unwrap();
        assert_eq!(s.participants, 1);
        assert_eq!(s.optimized, h);
        assert_eq!((s.static_.sigma_m, s.static_.step_m), (0.0, 0.0));
        assert!(s.to_string().contains("−0.300 m with θ*"), "{s}");
        assert_eq!(halves_spread(&t, &z[1..]), None);
        assert_eq!(halves_spread(&[1.0], &[1.0]), None);
    }

    #[test]
    fn a_brief_excursion_is_told_from_a_run_spent_overhead() {
        let mut p = participant("P", 1.6);
        p.xi.optimized.max = 1.2;
        p.opt_xi = vec![0.8, 0.8, 1.2, 0.8, 0.8, 0.8, 0.8, 0.8, 0.8, 0.8];
        let e = overhead_excursions(&[study(vec![p, participant("Q", 1.9)])]).unwrap();
        assert_eq!(e.participants, 1);
        assert!((e.share_mean - 0.1).abs() < 1e-12, "{e:?}");
        // t = 2 of 0 … 9.
        assert!((e.peak_at_mean - 2.0 / 9.0).abs() < 1e-12, "{e:?}");
        let mut q = participant("R", 1.6);
        q.xi.optimized.max = 1.1;
        q.opt_xi = vec![1.05, 1.05, 1.05, 1.05, 1.05, 1.05, 1.05, 1.05, 1.05, 1.1];
        let e = overhead_excursions(&[study(vec![q])]).unwrap();
        assert_eq!((e.share_mean, e.peak_at), (1.0, (1.0, 1.0)));
    }

    #[test]
    fn baseline_gain_and_pace_are_the_cohorts() {
        let mut p = participant("P", 1.6);
        (p.lambda_x, p.lambda_x_baseline, p.lambda_x_excess) = (0.4, Some(0.6), Some(-0.2));
        let mut q = participant("Q", 1.6);
        (q.lambda_x_baseline, q.lambda_x_excess) = (None, None);
        let g = baseline_gap(&[study(vec![p.clone(), q, participant("R", 1.9)])]).unwrap();
        assert_eq!((g.participants, g.without_baseline), (1, 1));
        assert_eq!((g.lambda_x, g.baseline), (0.4, 0.6));
        assert!(baseline_gap(&[study(vec![participant("R", 1.9)])]).is_none());

        // The short one gains 0.5 from k_m ≥ 1.25, the tall one 0.2.
        p.iterations = vec![
            iteration([0.05, 0.5, 1.0], Some(4.5)),
            iteration([0.05, 0.5, 1.4], Some(4.0)),
            iteration([0.05, 0.5, 1.1], None),
        ];
        let mut tall = participant("T", 1.9);
        tall.iterations = vec![
            iteration([0.05, 0.5, 1.2], Some(3.6)),
            iteration([0.05, 0.5, 1.3], Some(3.4)),
        ];
        tall.pace_s = 30.0;
        tall.theta_star[0] = 0.04;
        let reports = [study(vec![p, tall])];
        let s = gain_split(&reports, 2).unwrap();
        assert_eq!((s.gain, s.split), ("k_m", 1.25));
        assert!((s.median_height_m - 1.75).abs() < 1e-12, "{s:?}");
        assert_eq!(
            (s.short.participants, s.short.high, s.short.low),
            (1, 4.0, 4.5)
        );
        assert_eq!(
            (s.tall.participants, s.tall.high, s.tall.low),
            (1, 3.4, 3.6)
        );
        assert!(s.to_string().contains("Δ −0.50"), "{s}");
        // Every k_s is 0.5, the middle: nobody tested a low one.
        let ks = gain_split(&reports, 1).unwrap();
        assert_eq!(ks.short.participants, 0);
        assert!(
            ks.to_string().contains("no participant tested both"),
            "{ks}"
        );
        assert!(gain_split(&reports, 0).is_none() && gain_split(&[], 2).is_none());
        let r = pace_range(&reports).unwrap();
        assert!(
            (r.run_s.0 - 20.0).abs() < 1e-9 && (r.run_s.1 - 25.0).abs() < 1e-9,
            "{r:?}"
        );
        assert_eq!(r.pace_s, (20.0, 30.0));
        assert!(r.to_string().contains("20–25 s (5 s)"), "{r}");
        assert!(stopped_kinds(&reports).is_none());
    }

    #[test]
    fn stopped_runs_are_counted_by_the_limit_reached() {
        use crate::feasibility::{Stage, Violation};
        let stop = |kind| {
            let mut it = iteration([0.05, 0.5, 1.0], None);
            it.feasible = false;
            it.violation = Some(Violation {
                stage: Stage::Run,
                time_s: 1.0,
                joint: Some(0),
                kind,
                value: None,
                limit: None,
                note: None,
            });
            it
        };
        let mut p = participant("P", 1.6);
        p.iterations = vec![
            stop(ViolationKind::IkBranchJump),
            stop(ViolationKind::Velocity),
            stop(ViolationKind::IkBranchJump),
            iteration([0.05, 0.5, 1.0], Some(4.0)),
        ];
        let k = stopped_kinds(&[study(vec![p])]).unwrap();
        assert_eq!(k.0, vec![("ik branch jump", 2), ("joint speed", 1)]);
        assert!(
            k.to_string().ends_with("ik branch jump 2, joint speed 1"),
            "{k}"
        );
    }

    proptest! {
        #[test]
        fn within_and_between_add_up_to_the_total(
            a in prop::collection::vec(-3.0..3.0f64, 1..40),
            b in prop::collection::vec(-3.0..3.0f64, 1..40),
        ) {
            let s = split_variance(&a, &b).unwrap();
            let all: Vec<f64> = a.iter().chain(&b).copied().collect();
            let m = all.iter().sum::<f64>() / all.len() as f64;
            let var = all.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / all.len() as f64;
            prop_assert!((s.within + s.between - s.total).abs() <= 1e-9 * (1.0 + s.total));
            prop_assert!((s.total - var).abs() <= 1e-9 * (1.0 + var));
            prop_assert!(s.within >= 0.0 && s.between >= 0.0);
        }
    }
}
