//! The one error type of the crate: what was wrong with the input, and where.

use std::fmt;

/// Which recording of a participant a value comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Recording {
    /// The static test (robot still at `p_A`).
    Static,
    /// The test with the optimised parameters θ*.
    Optimized,
}

impl fmt::Display for Recording {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Recording::Static => "static",
            Recording::Optimized => "optimized",
        })
    }
}

/// A field of a hand sample.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SampleField {
    /// Time stamp `t` (s).
    T,
    /// `x` (m, base frame).
    X,
    /// `y` (m, base frame).
    Y,
    /// `z` (m, base frame).
    Z,
}

impl fmt::Display for SampleField {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            SampleField::T => "t",
            SampleField::X => "x",
            SampleField::Y => "y",
            SampleField::Z => "z",
        })
    }
}

/// The coordinate a λ is computed on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Axis {
    /// Lateral: the `x` coordinate (λ_x).
    X,
    /// Overhead: the shoulder ratio ξ from `z` (λ_z).
    Z,
}

impl fmt::Display for Axis {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Axis::X => "x",
            Axis::Z => "z (xi)",
        })
    }
}

/// Everything that can be wrong with the input of this crate.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum MetricsError {
    /// A data value (by position in its slice) is NaN or infinite.
    #[error("value {index} is not finite ({value})")]
    NonFiniteValue {
        /// Position in the input slice.
        index: usize,
        /// The offending value.
        value: f64,
    },
    /// Finite data whose statistic is not finite (e.g. coordinates near 1e300, whose squared
    /// deviations overflow): the metric would be NaN or infinite.
    #[error("{what}: the {statistic} is not finite ({value}); are the values in metres?")]
    NonFiniteStatistic {
        /// The data (e.g. `"static recording"`).
        what: &'static str,
        /// Which statistic (`"mean"`, `"standard deviation"`).
        statistic: &'static str,
        /// Its value.
        value: f64,
    },
    /// A field of a hand sample is NaN or infinite.
    #[error("{recording} recording, sample {index}: field `{field}` is not finite ({value})")]
    NonFiniteSample {
        /// Which recording.
        recording: Recording,
        /// Position of the sample (0-based).
        index: usize,
        /// Which field.
        field: SampleField,
        /// The offending value.
        value: f64,
    },
    /// Not enough data for what was asked.
    #[error("{what}: {got} value(s), at least {need} needed")]
    TooFewSamples {
        /// What was too short (e.g. `"optimized recording"`).
        what: &'static str,
        /// How many there were.
        got: usize,
        /// How many are needed.
        need: usize,
    },
    /// `k` clusters cannot be made from the data.
    #[error("cannot make {k} cluster(s) from {distinct} distinct value(s) ({n} in all)")]
    TooFewDistinct {
        /// Clusters asked for.
        k: usize,
        /// Distinct values in the data.
        distinct: usize,
        /// Values in the data.
        n: usize,
    },
    /// `k = 0` clusters asked for.
    #[error("the number of clusters must be at least 1, got {k}")]
    ZeroClusters {
        /// The k asked for.
        k: usize,
    },
    /// A cluster of the optimised x split is too small for a standard deviation.
    #[error(
        "cluster {cluster} of the optimized x split has {size} sample(s), at least {need} needed"
    )]
    ClusterTooSmall {
        /// Index of the cluster (0 = lower mean).
        cluster: usize,
        /// Its size.
        size: usize,
        /// The minimum size.
        need: usize,
    },
    /// The static test has zero spread, so λ on that axis is undefined.
    #[error("the static recording has zero standard deviation in {axis}: lambda is undefined")]
    ZeroStaticVariance {
        /// Which λ.
        axis: Axis,
    },
    /// A body measurement is not a finite positive number.
    #[error("{field} must be finite{positive}, got {value}", positive = if *.must_be_positive { " and > 0" } else { "" })]
    InvalidMeasurement {
        /// The field (`"height_m"`, `"head_height_m"`, `"base_height_m"`).
        field: &'static str,
        /// The value given.
        value: f64,
        /// Whether the value must also be positive.
        must_be_positive: bool,
    },
    /// The participant's height is not above the head height δ_H, so there is no shoulder.
    #[error("height {height_m} m is not above the head height delta_H = {head_height_m} m")]
    HeightNotAboveHead {
        /// h_P (m).
        height_m: f64,
        /// δ_H (m).
        head_height_m: f64,
    },
    /// `ddof` leaves no degrees of freedom.
    #[error("ddof = {ddof} needs more than {ddof} value(s) in {what}, got {n}")]
    DdofTooLarge {
        /// The ddof asked for.
        ddof: u32,
        /// How many values there were.
        n: usize,
        /// Where.
        what: &'static str,
    },
    /// A Lloyd / k-means++ setting is out of range.
    #[error("setting `{name}` = {value} is invalid: {expected}")]
    InvalidSetting {
        /// Setting name.
        name: &'static str,
        /// Value given.
        value: f64,
        /// What is allowed.
        expected: &'static str,
    },
    /// A point of a multi-dimensional data set has another dimension than the first.
    #[error("point {index} has dimension {got}, expected {expected}")]
    DimensionMismatch {
        /// Position of the point.
        index: usize,
        /// Dimension of the first point.
        expected: usize,
        /// Its dimension.
        got: usize,
    },
    /// A coordinate of a multi-dimensional point is not finite.
    #[error("point {index}, coordinate {coord} is not finite ({value})")]
    NonFinitePoint {
        /// Position of the point.
        index: usize,
        /// Coordinate index.
        coord: usize,
        /// The offending value.
        value: f64,
    },
    /// A questionnaire score is outside 1..=5.
    #[error("participant {participant:?}, iteration {iteration}, question {question}: score {score} is outside 1..=5")]
    ScoreOutOfRange {
        /// Participant id.
        participant: String,
        /// Iteration (0-based).
        iteration: usize,
        /// Question (0-based).
        question: usize,
        /// The score given.
        score: u8,
    },
    /// A questionnaire answer refers to an iteration or question outside the declared ranges.
    #[error("participant {participant:?}: iteration {iteration} / question {question} outside {iterations} iteration(s) x {questions} question(s)")]
    AnswerOutOfRange {
        /// Participant id.
        participant: String,
        /// Iteration (0-based).
        iteration: usize,
        /// Question (0-based).
        question: usize,
        /// Declared iterations.
        iterations: usize,
        /// Declared questions.
        questions: usize,
    },
    /// The same (participant, iteration, question) answered twice.
    #[error(
        "participant {participant:?}, iteration {iteration}, question {question}: answered twice"
    )]
    DuplicateAnswer {
        /// Participant id.
        participant: String,
        /// Iteration (0-based).
        iteration: usize,
        /// Question (0-based).
        question: usize,
    },
    /// An error of one participant of a batch.
    #[error("participant {id:?}: {source}")]
    Participant {
        /// Participant id.
        id: String,
        /// What was wrong.
        source: Box<MetricsError>,
    },
}

/// Checks that every value is finite.
pub(crate) fn check_finite(values: &[f64]) -> Result<(), MetricsError> {
    match values.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(MetricsError::NonFiniteValue {
            index,
            value: values[index],
        }),
        None => Ok(()),
    }
}
