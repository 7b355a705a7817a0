//! The demo's tables: the per-participant summary and the paper's findings, each computed from
//! the studies' reports (never written by hand), with *reproduced / not reproduced* against
//! the criterion stated in the table.

use crate::explain;
use crate::study::{percent, ParticipantReport, StudyReport};
use crate::theta::format as theta;
use serde::Serialize;
use std::fmt::Write as _;

/// The per-participant summary table (markdown), λ_x with its baseline.
pub fn summary_table(report: &StudyReport) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "| participant | height (m) | pace (s) | θ* = τ̄,k_s,k_m | λ_x (baseline) | λ_z | ξ_opt max | painted | cost static → θ* |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|");
    for p in &report.participants {
        let _ = writeln!(
            s,
            "| {} | {:.2} | {:.0} | {} | {:.1} % ({}) | {:.1} % | {:.2} | {:.0} % | {:.3} → {:.3} |",
            p.id,
            p.height_m,
            p.pace_s,
            theta(&p.theta_star),
            100.0 * p.lambda_x,
            percent(p.lambda_x_baseline),
            100.0 * p.lambda_z,
            p.xi.optimized.max,
            100.0 * p.painted_fraction,
            p.static_cost.total,
            p.optimized_cost.total
        );
    }
    for i in &report.incomplete {
        let _ = writeln!(
            s,
            "\n{} (height {:.2} m) is not in the table or the findings: {}.",
            i.id, i.height_m, i.reason
        );
    }
    if let Some(c) = &report.placement {
        let _ = writeln!(
            s,
            "\nScene check (dry runs of every participant's hand at the fastest τ̄): placement {:.2?} {} ({} dry runs; the hands reached {:.0}° at up to {:.2} rad/s; peak joint speed {:.2} rad/s).",
            c.placement_m,
            if c.passed { "passed" } else { "did not pass; run anyway (--unvalidated-scene)" },
            c.dry_runs,
            c.max_hand_tilt_rad.to_degrees(),
            c.max_hand_rate_rad_s,
            c.peak_joint_speed_rad_s,
        );
        for why in &c.refused {
            let _ = writeln!(s, "- refused: {why}");
        }
    }
    if let Some(q) = questionnaire_table(report) {
        s.push_str(&q);
    }
    s
}

/// The virtual participants' questionnaire (Q1–Q3 after every executed run, the ergonomic
/// model's answers): per run of the protocol, each question's mean ± SEM over the participants
/// who answered, as `copaint metrics study` reports a real study; `None` when nobody answered.
pub fn questionnaire_table(report: &StudyReport) -> Option<String> {
    let n_runs = report
        .participants
        .iter()
        .map(|p| p.iterations.len())
        .max()?;
    let mut answers = Vec::new();
    for p in &report.participants {
        let runs = std::iter::once(p.questionnaire_static)
            .chain(p.iterations.iter().map(|i| i.questionnaire))
            .chain((p.iterations.len()..n_runs).map(|_| None))
            .chain(std::iter::once(p.questionnaire_optimized));
        for (k, q) in runs.enumerate() {
            for (question, score) in q.into_iter().flatten().enumerate() {
                answers.push(ergo_metrics::Answer {
                    participant: p.id.clone(),
                    iteration: k,
                    question,
                    score,
                });
            }
        }
    }
    if answers.is_empty() {
        return None;
    }
    let trends = match ergo_metrics::question_trends(&answers, 3, n_runs + 2) {
        Ok(t) => t,
        Err(e) => {
            return Some(format!(
                "\nQuestionnaire of the virtual participants: not computed ({e}).\n"
            ))
        }
    };
    let mut s = String::from(
        "\nQuestionnaire of the virtual participants (1 = not satisfied at all … 5 = completely satisfied; mean ± SEM over the participants who answered):\n\n| run | Q1 time | Q2 robot assistance | Q3 comfort |\n|---|---|---|---|\n",
    );
    for k in 0..n_runs + 2 {
        let label = match k {
            0 => "static".to_string(),
            k if k == n_runs + 1 => "optimised".to_string(),
            k => format!("run {k}"),
        };
        let cell = |q: usize| {
            let p = &trends.points[q][k];
            match (p.mean, p.sem) {
                (Some(m), Some(e)) => format!("{m:.2} ± {e:.2} ({})", p.answered),
                (Some(m), None) => format!("{m:.2} ({})", p.answered),
                _ => "-".to_string(),
            }
        };
        let _ = writeln!(s, "| {label} | {} | {} | {} |", cell(0), cell(1), cell(2));
    }
    Some(s)
}

/// One of the paper's findings, as the cohort shows it.
#[derive(Debug, Clone, Serialize)]
pub struct Finding {
    /// What the paper found.
    pub finding: &'static str,
    /// The paper's figure.
    pub paper: &'static str,
    /// The criterion for *reproduced*.
    pub criterion: &'static str,
    /// The cohort's figure.
    pub cohort: String,
    /// Whether the criterion holds (`None` when it cannot be computed).
    pub reproduced: Option<bool>,
    /// When it is not reproduced: what the same runs show of why, one line computed by
    /// [`crate::explain`] (`None` otherwise, or when there is nothing to measure).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub explanation: Option<String>,
}

/// Pearson's correlation of `(x, y)` pairs (`None` below 3 pairs or for a constant column).
pub fn correlation(pairs: &[(f64, f64)]) -> Option<f64> {
    let n = pairs.len() as f64;
    if pairs.len() < 3 {
        return None;
    }
    let (mx, my) = (
        pairs.iter().map(|p| p.0).sum::<f64>() / n,
        pairs.iter().map(|p| p.1).sum::<f64>() / n,
    );
    let (mut sxy, mut sxx, mut syy) = (0.0, 0.0, 0.0);
    for (x, y) in pairs {
        sxy += (x - mx) * (y - my);
        sxx += (x - mx) * (x - mx);
        syy += (y - my) * (y - my);
    }
    let r = sxy / (sxx * syy).sqrt();
    r.is_finite().then_some(r)
}

/// The paper's findings over the participant studies of `reports` (one study per seed).
///
/// # Examples
/// ```
/// assert!(copaint::summary::findings(&[]).iter().all(|f| f.reproduced.is_none()));
/// ```
pub fn findings(reports: &[StudyReport]) -> Vec<Finding> {
    let ps: Vec<_> = reports.iter().flat_map(|r| &r.participants).collect();
    let n = ps.len();
    let share = |k: usize| format!("{k} of {n} ({:.0} %)", 100.0 * k as f64 / n.max(1) as f64);
    let at_least = |k: usize, f: f64| (n > 0).then_some(k as f64 >= f * n as f64);
    let count = |f: &dyn Fn(&ParticipantReport) -> bool| ps.iter().filter(|p| f(p)).count();
    let excess = count(&|p: &ParticipantReport| p.lambda_x_excess.is_some_and(|e| e > 0.0));
    let lz = count(&|p: &ParticipantReport| p.lambda_z > 0.0);
    let lz_mean = ps.iter().map(|p| p.lambda_z).sum::<f64>() / n.max(1) as f64;
    let xi = count(&|p: &ParticipantReport| p.xi.optimized.max < 1.0);
    let helps = count(&|p: &ParticipantReport| p.optimized_cost.total <= p.static_cost.total);
    let corr = |f: &dyn Fn(&ParticipantReport) -> (f64, f64)| {
        correlation(&ps.iter().map(|p| f(p)).collect::<Vec<_>>())
    };
    let c_km = corr(&|p: &ParticipantReport| (p.height_m, p.theta_star[2]));
    let c_ks = corr(&|p: &ParticipantReport| (p.height_m, p.theta_star[1]));
    let c_t = corr(&|p: &ParticipantReport| (p.pace_s, 1.0 / p.theta_star[0]));
    let t_star: Vec<f64> = ps.iter().map(|p| 1.0 / p.theta_star[0]).collect();
    let (t_lo, t_hi) = t_star
        .iter()
        .fold((f64::INFINITY, 0.0_f64), |(a, b), &t| (a.min(t), b.max(t)));
    let (mut executed, mut stopped) = (0, 0);
    for p in &ps {
        for it in p.iterations.iter().filter(|it| it.executed) {
            executed += 1;
            stopped += usize::from(!it.feasible);
        }
    }
    let fmt_corr = |c: Option<f64>| c.map_or_else(|| "n/a".to_string(), |c| format!("{c:+.2}"));
    // Each finding's line of why is computed with it, only when it is not reproduced.
    fn why<T: std::fmt::Display>(
        reproduced: Option<bool>,
        explain: impl FnOnce() -> Option<T>,
    ) -> Option<String> {
        (reproduced == Some(false))
            .then(explain)
            .flatten()
            .map(|e| e.to_string())
    }
    let r = reports;
    let mut findings = Vec::new();
    let reproduced = at_least(excess, 0.7);
    findings.push(Finding {
        finding: "λ_x > 0 beyond its baseline (the static trace against itself)",
        paper: "λ_x 29–73 %, > 0 for all 15 (no baseline reported)",
        criterion: "≥ 70 % of participants",
        cohort: share(excess),
        reproduced,
        explanation: why(reproduced, || explain::baseline_gap(r)),
    });
    let reproduced = at_least(lz, 0.7);
    findings.push(Finding {
        finding: "λ_z > 0",
        paper: "13 of 15, mean ≈ +31 %",
        criterion: "≥ 70 % of participants",
        cohort: format!("{}, mean {:+.1} %", share(lz), 100.0 * lz_mean),
        reproduced,
        explanation: why(reproduced, || explain::lambda_z_halves(r)),
    });
    let reproduced = at_least(xi, 0.7);
    findings.push(Finding {
        finding: "ξ_opt < 1 (hand below the shoulder in the optimised test)",
        paper: "14 of 15",
        criterion: "≥ 70 % of participants",
        cohort: share(xi),
        reproduced,
        explanation: why(reproduced, || explain::overhead_excursions(r)),
    });
    let reproduced = c_km.map(|c| c <= -0.4);
    findings.push(Finding {
        finding: "short participants pick high k_m",
        paper: "shoulder below the piece: high k_m; tall: k_m ≈ 1",
        criterion: "corr(height, k_m*) ≤ −0.4",
        cohort: format!("corr = {}", fmt_corr(c_km)),
        reproduced,
        explanation: why(reproduced, || explain::gain_split(r, 2)),
    });
    let reproduced = c_ks.map(|c| c <= -0.4);
    findings.push(Finding {
        finding: "short participants pick high k_s",
        paper: "shoulder below the piece: high k_s",
        criterion: "corr(height, k_s*) ≤ −0.4",
        cohort: format!("corr = {}", fmt_corr(c_ks)),
        reproduced,
        explanation: why(reproduced, || explain::gain_split(r, 1)),
    });
    let reproduced = c_t.map(|c| c >= 0.4);
    findings.push(Finding {
        finding: "the run length 1/τ̄* follows each participant's pace",
        paper: "≈ 14 to ≈ 50 s, each by their own pace",
        criterion: "corr(pace, 1/τ̄*) ≥ 0.4",
        cohort: format!("1/τ̄* {t_lo:.0}–{t_hi:.0} s, corr = {}", fmt_corr(c_t)),
        reproduced,
        explanation: why(reproduced, || explain::pace_range(r)),
    });
    let reproduced = (n > 0).then_some(helps == n);
    findings.push(Finding {
        finding: "the robot helps: θ* no worse than the static test",
        paper: "yes (all participants)",
        criterion: "latent cost θ* ≤ static for every participant",
        cohort: share(helps),
        reproduced,
        explanation: why(reproduced, || explain::costlier_terms(r)),
    });
    let reproduced = (executed > 0).then_some(stopped as f64 <= 0.02 * executed as f64);
    findings.push(Finding {
        finding: "runs stopped at a limit",
        paper: "1 of 225 (0.4 %)",
        criterion: "≤ 2 % of the executed runs",
        cohort: format!(
            "{stopped} of {executed} ({:.1} %)",
            100.0 * stopped as f64 / executed.max(1) as f64
        ),
        reproduced,
        explanation: why(reproduced, || explain::stopped_kinds(r)),
    });
    findings
}

/// The findings as a markdown table, then, for those not reproduced, what the runs show of
/// why ([`Finding::explanation`]), one line each (an explanation on a finding that is
/// reproduced or cannot be judged is not shown).
pub fn findings_table(findings: &[Finding]) -> String {
    let mut s =
        String::from("| finding | paper | criterion | this cohort | |\n|---|---|---|---|---|\n");
    for f in findings {
        let verdict = match f.reproduced {
            Some(true) => "reproduced",
            Some(false) => "not reproduced",
            None => "n/a",
        };
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {verdict} |",
            f.finding, f.paper, f.criterion, f.cohort
        );
    }
    let why: Vec<_> = findings
        .iter()
        .filter(|f| f.reproduced == Some(false))
        .filter_map(|f| Some((f.finding, f.explanation.as_ref()?)))
        .collect();
    if !why.is_empty() {
        s.push_str("\nWhy not reproduced, measured from the same runs:\n\n");
        for (finding, e) in why {
            let _ = writeln!(s, "- {finding}: {e}.");
        }
    }
    s
}

/// What `copaint demo` prints at the end: the participants' table, the findings, the runs and
/// where the report is (`report_md`).
pub fn demo_text(
    report: &StudyReport,
    findings: &[Finding],
    report_md: &std::path::Path,
) -> String {
    format!(
        "{}\n{}\n{} runs on the simulated UR5e ({:.0} s of robot time) in {:.1} s; report in {}",
        summary_table(report),
        findings_table(findings),
        report.runs_executed,
        report.robot_time_s,
        report.wall_s,
        report_md.display()
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_the_findings_not_reproduced_carry_an_explanation() {
        use crate::explain::tests::{cost, participant, study};
        let mut worse = participant("P2", 1.7);
        worse.optimized_cost = cost(0.6, 1.0);
        let ps = vec![participant("P1", 1.6), worse, participant("P3", 1.9)];
        let f = findings(&[study(ps)]);
        let helps = &f[6];
        assert_eq!(helps.reproduced, Some(false));
        let why = helps.explanation.as_deref().unwrap();
        assert!(
            why.contains("for the 1 whose θ*") && why.contains("unpainted +0.60"),
            "{why}"
        );
        // λ_x, λ_z, ξ_opt and the stopped runs are reproduced: no explanation.
        for k in [0, 1, 2, 7] {
            assert_eq!(f[k].reproduced, Some(true), "{:?}", f[k]);
            assert!(f[k].explanation.is_none(), "{:?}", f[k]);
        }
        let table = findings_table(&f);
        let tail = &table[table.find("Why not reproduced").unwrap()..];
        assert!(
            tail.contains("- the robot helps") && !tail.contains("- λ_z"),
            "{tail}"
        );
    }

    /// Each finding's explanation is the one of its own measure, whatever the order.
    #[test]
    fn each_explanation_belongs_to_its_finding() {
        use crate::explain::tests::{participant, study};
        let mut p = participant("P1", 1.6);
        (p.lambda_x_baseline, p.lambda_x_excess) = (Some(0.6), Some(-0.1));
        p.lambda_z = -0.2;
        p.xi.optimized.max = 1.2;
        let f = findings(&[study(vec![
            p,
            participant("P2", 1.7),
            participant("P3", 1.9),
        ])]);
        for (name, marker) in [
            ("λ_x > 0 beyond", "λ_x ≤ its baseline"),
            ("λ_z > 0", "λ_z ≤ 0"),
            ("ξ_opt < 1", "ξ_opt ≥ 1"),
        ] {
            let x = f.iter().find(|x| x.finding.starts_with(name)).unwrap();
            assert_eq!(x.reproduced, Some(false), "{x:?}");
            let e = x.explanation.as_deref().unwrap();
            assert!(e.contains(marker), "{name}: {e}");
        }
    }

    #[test]
    fn an_explanation_on_a_finding_reproduced_is_not_shown() {
        let f = Finding {
            finding: "F",
            paper: "p",
            criterion: "c",
            cohort: "x".into(),
            reproduced: Some(true),
            explanation: Some("stale".into()),
        };
        let table = findings_table(std::slice::from_ref(&f));
        assert!(
            !table.contains("stale") && !table.contains("Why not"),
            "{table}"
        );
        let not = Finding {
            reproduced: Some(false),
            ..f
        };
        assert!(findings_table(&[not]).contains("- F: stale."));
    }

    #[test]
    fn correlation_of_lines_and_constants() {
        let up: Vec<(f64, f64)> = (0..5).map(|i| (i as f64, 2.0 * i as f64 + 1.0)).collect();
        assert!((correlation(&up).unwrap() - 1.0).abs() < 1e-12);
        let down: Vec<(f64, f64)> = up.iter().map(|&(x, y)| (x, -y)).collect();
        assert!((correlation(&down).unwrap() + 1.0).abs() < 1e-12);
        assert_eq!(correlation(&[(1.0, 2.0), (2.0, 2.0), (3.0, 2.0)]), None);
        assert_eq!(correlation(&up[..2]), None);
    }
}
