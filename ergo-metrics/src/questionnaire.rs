//! Questionnaire statistics (paper Sec. V-E): per question and iteration, the mean score over
//! participants and the standard error of the mean, with missing answers counted explicitly.

use crate::error::MetricsError;
use std::collections::BTreeSet;

/// One answer: participant, iteration and question (both 0-based), and the score 1..=5, or
/// `None` for a question the participant did not answer.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Answer {
    /// Participant id.
    pub participant: String,
    /// Iteration (0-based).
    pub iteration: usize,
    /// Question (0-based: Q1 is 0).
    pub question: usize,
    /// Score 1 (not satisfied at all) ..= 5 (completely satisfied), `None` if not answered.
    pub score: Option<u8>,
}

/// Statistics of one question at one iteration.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TrendPoint {
    /// Mean score over the participants who answered; `None` if nobody did.
    pub mean: Option<f64>,
    /// Standard error of the mean `s / √n` (s with ddof = 1); `None` for fewer than 2 answers.
    pub sem: Option<f64>,
    /// Participants who answered.
    pub answered: usize,
    /// Participants of the study who did not (no row, or a row with no score).
    pub missing: usize,
}

/// The trends of every question: `points[q][k]` for question `q` at iteration `k`.
///
/// # Examples
/// ```
/// use ergo_metrics::{question_trends, Answer};
/// let a = |p: &str, k, s| Answer { participant: p.into(), iteration: k, question: 0, score: s };
/// let t = question_trends(&[a("P1", 0, Some(3)), a("P2", 0, Some(5)), a("P2", 1, Some(4))], 1, 2)?;
/// assert_eq!(t.points[0][0].mean, Some(4.0));
/// assert_eq!(t.points[0][0].sem, Some(1.0));
/// assert_eq!((t.points[0][1].answered, t.points[0][1].missing), (1, 1));
/// assert_eq!(t.points[0][1].sem, None);
/// # Ok::<(), ergo_metrics::MetricsError>(())
/// ```
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct QuestionTrends {
    /// Participants seen in the answers (sorted ids).
    pub participants: Vec<String>,
    /// `points[question][iteration]`.
    pub points: Vec<Vec<TrendPoint>>,
}

/// Computes [`QuestionTrends`] for `questions` questions over `iterations` iterations.
///
/// # Errors
/// [`MetricsError::AnswerOutOfRange`] for an iteration or question index outside the declared
/// ranges, [`MetricsError::ScoreOutOfRange`] for a score outside 1..=5,
/// [`MetricsError::DuplicateAnswer`] for the same cell answered twice.
pub fn question_trends(
    answers: &[Answer],
    questions: usize,
    iterations: usize,
) -> Result<QuestionTrends, MetricsError> {
    let participants: BTreeSet<&str> = answers.iter().map(|a| a.participant.as_str()).collect();
    let mut seen: BTreeSet<(&str, usize, usize)> = BTreeSet::new();
    let mut scores: Vec<Vec<Vec<f64>>> = vec![vec![Vec::new(); iterations]; questions];
    for a in answers {
        if a.iteration >= iterations || a.question >= questions {
            return Err(MetricsError::AnswerOutOfRange {
                participant: a.participant.clone(),
                iteration: a.iteration,
                question: a.question,
                iterations,
                questions,
            });
        }
        if !seen.insert((a.participant.as_str(), a.iteration, a.question)) {
            return Err(MetricsError::DuplicateAnswer {
                participant: a.participant.clone(),
                iteration: a.iteration,
                question: a.question,
            });
        }
        if let Some(score) = a.score {
            if !(1..=5).contains(&score) {
                return Err(MetricsError::ScoreOutOfRange {
                    participant: a.participant.clone(),
                    iteration: a.iteration,
                    question: a.question,
                    score,
                });
            }
            scores[a.question][a.iteration].push(f64::from(score));
        }
    }
    let total = participants.len();
    let points = scores
        .iter()
        .map(|per_iter| {
            per_iter
                .iter()
                .map(|v| {
                    let n = v.len();
                    let mean = (n > 0).then(|| crate::stats::mean(v));
                    let sem = match (n >= 2, mean) {
                        (true, Some(m)) => Some(
                            (crate::stats::sum_sq_dev(v, m) / (n - 1) as f64).sqrt()
                                / (n as f64).sqrt(),
                        ),
                        _ => None,
                    };
                    TrendPoint {
                        mean,
                        sem,
                        answered: n,
                        missing: total - n,
                    }
                })
                .collect()
        })
        .collect();
    Ok(QuestionTrends {
        participants: participants.into_iter().map(String::from).collect(),
        points,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn a(p: &str, k: usize, q: usize, s: Option<u8>) -> Answer {
        Answer {
            participant: p.into(),
            iteration: k,
            question: q,
            score: s,
        }
    }

    #[test]
    fn mean_and_sem_match_hand_computation_with_missing() {
        let answers = [
            a("P1", 0, 2, Some(2)),
            a("P2", 0, 2, Some(4)),
            a("P3", 0, 2, Some(5)),
            a("P4", 0, 2, None),
        ];
        let t = question_trends(&answers, 3, 1).unwrap();
        let p = t.points[2][0];
        assert!((p.mean.unwrap() - 11.0 / 3.0).abs() < 1e-15);
        // s² = ((2−11/3)² + (4−11/3)² + (5−11/3)²)/2 = 7/3
        assert!((p.sem.unwrap() - (7.0f64 / 3.0 / 3.0).sqrt()).abs() < 1e-15);
        assert_eq!((p.answered, p.missing), (3, 1));
        assert_eq!(t.points[0][0].mean, None);
        assert_eq!(t.points[0][0].missing, 4);
    }

    #[test]
    fn rejections() {
        assert!(matches!(
            question_trends(&[a("P1", 0, 0, Some(6))], 1, 1),
            Err(MetricsError::ScoreOutOfRange { score: 6, .. })
        ));
        assert!(matches!(
            question_trends(&[a("P1", 0, 0, Some(0))], 1, 1),
            Err(MetricsError::ScoreOutOfRange { score: 0, .. })
        ));
        assert!(matches!(
            question_trends(&[a("P1", 1, 0, Some(3))], 1, 1),
            Err(MetricsError::AnswerOutOfRange { iteration: 1, .. })
        ));
        assert!(matches!(
            question_trends(&[a("P1", 0, 0, Some(3)), a("P1", 0, 0, None)], 1, 1),
            Err(MetricsError::DuplicateAnswer { .. })
        ));
    }
}
