//! The one error type of the crate: every rejection names the field, the index and the value.

/// What went wrong, with the offending field, sample index and value.
///
/// Every fallible function of the crate returns this type; nothing panics on bad input.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum DmpError {
    /// The demonstration has fewer samples than the basis needs.
    #[error(
        "demonstration has {samples} samples but {required} are needed \
         ({per_span} per basis span with {n_basis} basis functions)"
    )]
    TooFewSamples {
        /// Samples given.
        samples: usize,
        /// Samples required.
        required: usize,
        /// Basis functions asked for.
        n_basis: usize,
        /// Samples required between two neighbouring kernel centres.
        per_span: usize,
    },
    /// Two columns of a demonstration do not have the same length.
    #[error("`{field}` has {found} entries but `t` has {expected}")]
    LengthMismatch {
        /// The column.
        field: &'static str,
        /// Length of `t`.
        expected: usize,
        /// Length of `field`.
        found: usize,
    },
    /// A value is NaN or infinite.
    #[error("`{field}` at sample {index} is not finite ({value})")]
    NonFinite {
        /// The column (`t`, `x`, `qw`, …) or input name.
        field: &'static str,
        /// Sample index (0-based).
        index: usize,
        /// The value found.
        value: f64,
    },
    /// Time does not strictly increase.
    #[error("time is not strictly increasing at sample {index}: {value} s after {previous} s")]
    NonIncreasingTime {
        /// Sample index (0-based) of the offending time stamp.
        index: usize,
        /// The time stamp before it.
        previous: f64,
        /// The offending time stamp.
        value: f64,
    },
    /// A quaternion is not of unit norm within the tolerance.
    #[error("quaternion `{field}` at sample {index} has norm {norm}, not 1 ± {tolerance}")]
    NonUnitQuaternion {
        /// Which input (`q` of the demonstration, `hand_q`, `q0_hand`, …).
        field: &'static str,
        /// Sample index (0 for single inputs).
        index: usize,
        /// Its norm.
        norm: f64,
        /// The accepted deviation from 1.
        tolerance: f64,
    },
    /// A setting or parameter is outside its valid range.
    #[error("setting `{name}` = {value} is invalid: must be {requirement}")]
    InvalidSetting {
        /// The setting.
        name: &'static str,
        /// Its value.
        value: f64,
        /// The accepted range, in words.
        requirement: &'static str,
    },
    /// `k_s` at or above the stability bound of the responsiveness term.
    #[error(
        "k_s = {k_s} violates the stability bound k_s < {bound}: the effective damping \
         α_z (1 − k_s σ_s) must stay positive for every distance to the goal"
    )]
    UnstableResponsiveness {
        /// The value given.
        k_s: f64,
        /// The bound (1).
        bound: f64,
    },
    /// `k_m` outside the range where the scaled angle σ_r(θ)·θ is monotone on [0, π].
    #[error(
        "k_m = {k_m} is outside [{min}, {max}], the range where the scaled angle σ_r(θ)·θ \
         increases monotonically on [0, π] for a_d = {a_d}, δ_d = {delta_d}"
    )]
    NonMonotoneAmplification {
        /// The value given.
        k_m: f64,
        /// Lowest admissible k_m.
        min: f64,
        /// Highest admissible k_m.
        max: f64,
        /// Steepness a_d of σ_r.
        a_d: f64,
        /// Centre δ_d of σ_r (rad).
        delta_d: f64,
    },
    /// A time step that is not finite and positive.
    #[error("time step dt_s = {dt_s} must be finite and > 0")]
    InvalidTimeStep {
        /// The value given (s).
        dt_s: f64,
    },
    /// Input of the wrong dimension.
    #[error("`{field}` has dimension {found}, expected {expected}")]
    DimensionMismatch {
        /// The input.
        field: &'static str,
        /// Expected dimension.
        expected: usize,
        /// Dimension given.
        found: usize,
    },
    /// The ridge normal equations could not be factorised (non-finite targets).
    #[error(
        "ridge least squares failed: the {size}×{size} normal matrix is not positive definite"
    )]
    RidgeFailed {
        /// Number of basis functions.
        size: usize,
    },
    /// A model file written by an incompatible version of the crate.
    #[error("model format_version {found} is not supported (this crate reads {supported})")]
    UnsupportedFormatVersion {
        /// Version in the file.
        found: u32,
        /// Version this crate reads and writes.
        supported: u32,
    },
    /// A file could not be read.
    #[error("cannot read {file}: {message}")]
    Io {
        /// The file.
        file: String,
        /// The operating system's error kind.
        kind: std::io::ErrorKind,
        /// The operating system's message.
        message: String,
    },
    /// The header of a demonstration CSV lacks a required column.
    #[error(
        "{file}: line 1: no column `{column}` in the header \
         (need t,x,y,z,qx,qy,qz,qw in any order; extra columns are ignored)"
    )]
    CsvMissingColumn {
        /// The file.
        file: String,
        /// The missing column.
        column: &'static str,
    },
    /// A required column appears twice in the header of a demonstration CSV.
    #[error("{file}: line 1: column `{column}` appears twice (columns {first} and {second})")]
    CsvDuplicateColumn {
        /// The file.
        file: String,
        /// The repeated column.
        column: &'static str,
        /// Its first position (1-based).
        first: usize,
        /// Its second position (1-based).
        second: usize,
    },
    /// A row of a demonstration CSV has fewer fields than the required columns need.
    #[error("{file}: line {line}: {found} fields, but the header's columns need {needed}")]
    CsvShortRow {
        /// The file.
        file: String,
        /// Line number (1-based; the header is line 1).
        line: usize,
        /// Fields found.
        found: usize,
        /// Fields needed.
        needed: usize,
    },
    /// A field of a demonstration CSV is not a finite number.
    #[error("{file}: line {line}, column {column_number} (`{column}`): `{value}` is not a finite number")]
    CsvNotANumber {
        /// The file.
        file: String,
        /// Line number (1-based; the header is line 1).
        line: usize,
        /// The column's name.
        column: &'static str,
        /// The column's position (1-based).
        column_number: usize,
        /// The field as written.
        value: String,
    },
    /// A row of a demonstration CSV is rejected by the demonstration's checks (time that
    /// does not increase, a quaternion that is not of unit norm).
    #[error("{file}: line {line}, column `{column}`: {reason}")]
    CsvInvalidSample {
        /// The file.
        file: String,
        /// Line number (1-based; the header is line 1).
        line: usize,
        /// The column(s) at fault.
        column: &'static str,
        /// The demonstration's rejection.
        reason: Box<DmpError>,
    },
    /// A demonstration CSV has too few data rows.
    #[error("{file}: {rows} data rows, a demonstration needs at least {required}")]
    CsvTooFewRows {
        /// The file.
        file: String,
        /// Data rows found.
        rows: usize,
        /// Rows required.
        required: usize,
    },
}
