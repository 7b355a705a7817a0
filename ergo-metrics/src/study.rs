//! The batch API: every participant's static and optimised recordings in, one serde report out.

use crate::error::MetricsError;
use crate::report::{HandSample, Report, Settings, Subject};
use crate::stats::Spread;

/// One participant of a study: measurements and the two recordings.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Participant {
    /// Identifier (e.g. `"P1"`).
    pub id: String,
    /// Body measurements.
    pub subject: Subject,
    /// Hand samples of the static test.
    pub static_samples: Vec<HandSample>,
    /// Hand samples of the optimised test.
    pub optimized_samples: Vec<HandSample>,
}

/// The report of one participant in a [`StudyReport`].
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ParticipantReport {
    /// Identifier.
    pub id: String,
    /// Body height h_P (m).
    pub height_m: f64,
    /// Base height above the floor (m).
    pub base_height_m: f64,
    /// The metrics.
    #[serde(flatten)]
    pub report: Report,
}

/// Across-participant summary of a study.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct StudySummary {
    /// Number of participants.
    pub participants: usize,
    /// λ_x over participants (σ with the study's ddof; 0 for a single participant).
    pub lambda_x: Spread,
    /// λ_z over participants.
    pub lambda_z: Spread,
    /// Participants with `lateral_improved`.
    pub lateral_improved: usize,
    /// Participants whose λ_x is above its baseline (`lambda_x_excess > 0`), i.e. lateral
    /// improvement beyond the metric's own bias.
    pub lateral_above_baseline: usize,
    /// Participants with `overhead_improved`.
    pub overhead_improved: usize,
    /// Participants with at least one optimised sample at or above the shoulder (ξ ≥ 1).
    pub above_shoulder_optimized: usize,
}

/// The report of a whole study.
///
/// # Examples
/// ```
/// use ergo_metrics::{HandSample, Participant, Settings, StudyReport, Subject};
/// let rec = |spread: f64, split: bool| -> Vec<HandSample> {
///     (0..20)
///         .map(|i| {
///             let c = if split && i % 2 == 0 { 0.3 } else { 0.0 };
///             let x = c + spread * ((i * 7 % 10) as f64 / 10.0 - 0.5);
///             HandSample::new(i as f64 / 30.0, [x, 0.6, 1.0 + spread * (i % 5) as f64 / 10.0])
///         })
///         .collect()
/// };
/// let p = |id: &str| Participant {
///     id: id.into(),
///     subject: Subject::new(1.75),
///     static_samples: rec(0.8, false),
///     optimized_samples: rec(0.1, true),
/// };
/// let study = StudyReport::compute(&[p("P1"), p("P2")], &Settings::default())?;
/// assert_eq!(study.participants.len(), 2);
/// assert_eq!(study.summary.lateral_improved, 2);
/// assert_eq!(study.summary.lateral_above_baseline, 2);
/// assert!(study.summary.lambda_z.mean > 0.8);
/// # Ok::<(), ergo_metrics::MetricsError>(())
/// ```
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct StudyReport {
    /// The ddof of every σ.
    pub ddof: u32,
    /// One report per participant, in input order.
    pub participants: Vec<ParticipantReport>,
    /// Across participants.
    pub summary: StudySummary,
}

impl StudyReport {
    /// Computes every participant's [`Report`] and the summary.
    ///
    /// # Errors
    /// [`MetricsError::TooFewSamples`] for an empty study; any error of [`Report::compute`],
    /// wrapped in [`MetricsError::Participant`] with the participant's id.
    pub fn compute(
        participants: &[Participant],
        settings: &Settings,
    ) -> Result<Self, MetricsError> {
        if participants.is_empty() {
            return Err(MetricsError::TooFewSamples {
                what: "study participants",
                got: 0,
                need: 1,
            });
        }
        let mut out = Vec::with_capacity(participants.len());
        for p in participants {
            let report = Report::compute(
                &p.static_samples,
                &p.optimized_samples,
                &p.subject,
                settings,
            )
            .map_err(|e| MetricsError::Participant {
                id: p.id.clone(),
                source: Box::new(e),
            })?;
            out.push(ParticipantReport {
                id: p.id.clone(),
                height_m: p.subject.height_m,
                base_height_m: p.subject.base_height_m,
                report,
            });
        }
        let summary = summarize(&out, settings.ddof)?;
        Ok(Self {
            ddof: settings.ddof,
            participants: out,
            summary,
        })
    }
}

fn summarize(reports: &[ParticipantReport], ddof: u32) -> Result<StudySummary, MetricsError> {
    let lx: Vec<f64> = reports.iter().map(|r| r.report.lambda_x).collect();
    let lz: Vec<f64> = reports.iter().map(|r| r.report.lambda_z).collect();
    // With a single participant a sample σ is undefined: fall back to 0 spread.
    let d = if reports.len() > ddof as usize {
        ddof
    } else {
        0
    };
    Ok(StudySummary {
        participants: reports.len(),
        lambda_x: Spread::of(&lx, d, "lambda_x over participants")?,
        lambda_z: Spread::of(&lz, d, "lambda_z over participants")?,
        lateral_improved: reports.iter().filter(|r| r.report.lateral_improved).count(),
        lateral_above_baseline: reports
            .iter()
            .filter(|r| r.report.lambda_x_excess.is_some_and(|e| e > 0.0))
            .count(),
        overhead_improved: reports
            .iter()
            .filter(|r| r.report.overhead_improved)
            .count(),
        above_shoulder_optimized: reports
            .iter()
            .filter(|r| r.report.xi.optimized.frac_at_or_above_1 > 0.0)
            .count(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn errors_name_the_participant_and_empty_study_is_rejected() {
        assert!(matches!(
            StudyReport::compute(&[], &Settings::default()),
            Err(MetricsError::TooFewSamples { got: 0, .. })
        ));
        let p = Participant {
            id: "P7".into(),
            subject: Subject::new(0.2),
            static_samples: vec![HandSample::new(0.0, [0.0; 3]); 10],
            optimized_samples: vec![HandSample::new(0.0, [0.0; 3]); 10],
        };
        let e = StudyReport::compute(&[p], &Settings::default()).unwrap_err();
        assert!(
            matches!(&e, MetricsError::Participant { id, source } if id == "P7"
                && matches!(**source, MetricsError::HeightNotAboveHead { .. })),
            "{e:?}"
        );
        assert!(e.to_string().contains("P7"));
    }
}
