//! The crate's error type: every fallible public function returns [`GlispError`].

use clarabel::solver::SolverStatus;

/// Everything that can go wrong in `glis`. Each variant says what was wrong and where
/// (coordinate, field, row, value).
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum GlispError {
    /// The bounds have no coordinate.
    #[error("bounds: dimension must be at least 1, got 0 coordinates")]
    EmptyBounds,
    /// Lower and upper bounds have different lengths.
    #[error("bounds: {lower} lower bounds but {upper} upper bounds")]
    BoundsLength {
        /// Number of lower bounds.
        lower: usize,
        /// Number of upper bounds.
        upper: usize,
    },
    /// A bound is NaN or infinite.
    #[error("bounds: coordinate {index}: bounds [{lower}, {upper}] are not finite")]
    NonFiniteBound {
        /// Coordinate (0-based).
        index: usize,
        /// Lower bound given.
        lower: f64,
        /// Upper bound given.
        upper: f64,
    },
    /// A lower bound is not strictly below its upper bound.
    #[error("bounds: coordinate {index}: lower bound {lower} is not below upper bound {upper}")]
    InvertedBound {
        /// Coordinate (0-based).
        index: usize,
        /// Lower bound given.
        lower: f64,
        /// Upper bound given.
        upper: f64,
    },
    /// A settings field is out of its valid range.
    #[error("settings: `{field}` = {value} is invalid: {reason}")]
    InvalidSetting {
        /// Name of the field.
        field: &'static str,
        /// Value given (integers are converted).
        value: f64,
        /// What the valid range is.
        reason: &'static str,
    },
    /// A point has the wrong number of coordinates.
    #[error("{what}: expected {expected} coordinates, got {got}")]
    DimensionMismatch {
        /// Which input.
        what: &'static str,
        /// Expected dimension.
        expected: usize,
        /// Dimension given.
        got: usize,
    },
    /// A point has a NaN or infinite coordinate.
    #[error("{what}: coordinate {index} is not finite ({value})")]
    NonFinitePoint {
        /// Which input.
        what: &'static str,
        /// Coordinate (0-based).
        index: usize,
        /// Value given.
        value: f64,
    },
    /// The linear constraint `A θ ≤ b` has inconsistent shape.
    #[error("linear constraints: row {row} of A has {got} columns, expected {expected} (b has {rows} rows)")]
    LinearConstraintShape {
        /// Row of `A` at fault (0-based).
        row: usize,
        /// Columns found in that row.
        got: usize,
        /// Columns expected (the dimension).
        expected: usize,
        /// Number of entries of `b`.
        rows: usize,
    },
    /// `A` and `b` have different numbers of rows.
    #[error("linear constraints: A has {a_rows} rows but b has {b_rows}")]
    LinearConstraintRows {
        /// Rows of `A`.
        a_rows: usize,
        /// Entries of `b`.
        b_rows: usize,
    },
    /// A linear constraint coefficient is NaN or infinite.
    #[error("linear constraints: entry ({row}, {col}) is not finite ({value}); col = n means b")]
    NonFiniteConstraint {
        /// Row (0-based).
        row: usize,
        /// Column (0-based; the dimension for `b`).
        col: usize,
        /// Value given.
        value: f64,
    },
    /// The nonlinear constraint callback returned NaN or infinity.
    #[error("nonlinear constraint g: component {index} is not finite ({value}) at {theta:?}")]
    NonFiniteNonlinear {
        /// Component of `g` (0-based).
        index: usize,
        /// Value returned.
        value: f64,
        /// Point at which it was evaluated (unscaled).
        theta: Vec<f64>,
    },
    /// The state was created with a nonlinear constraint, which must be attached again
    /// with [`crate::Glisp::with_nonlinear_constraint`] after loading.
    #[error("the state uses a nonlinear constraint g(θ) ≤ 0: attach it with with_nonlinear_constraint before ask")]
    MissingNonlinearConstraint,
    /// The initial design could not find enough points satisfying the known constraints.
    #[error("initial design: only {found} of {needed} points satisfy the known constraints after {tried} random samples")]
    InfeasibleInitialDesign {
        /// Feasible points found.
        found: usize,
        /// Points needed (`N̄`).
        needed: usize,
        /// Points tried.
        tried: usize,
    },
    /// The acquisition search found no point satisfying the known constraints.
    #[error("acquisition: no candidate satisfies the known constraints after {attempts} searches (iteration {iteration})")]
    NoFeasibleCandidate {
        /// Searches made.
        attempts: usize,
        /// Iteration (candidate's sample number).
        iteration: usize,
    },
    /// Clarabel could not set up the surrogate's QP.
    #[error("surrogate QP setup ({samples} samples, {answers} answers): {source}")]
    QpSetup {
        /// Samples (RBF centres).
        samples: usize,
        /// Answers (comparisons).
        answers: usize,
        /// Clarabel's error.
        #[source]
        source: clarabel::solver::SolverError,
    },
    /// Clarabel did not solve the surrogate's QP.
    #[error("surrogate QP ({samples} samples, {answers} answers, epsilon {epsilon}) not solved: clarabel status {status:?}")]
    QpSolver {
        /// Clarabel's termination status.
        status: SolverStatus,
        /// Samples (RBF centres).
        samples: usize,
        /// Answers (comparisons).
        answers: usize,
        /// RBF shape parameter used.
        epsilon: f64,
    },
    /// `tell` was called while no query is pending (before any `ask`).
    #[error("tell without a pending query: call ask first (answers so far: {answers})")]
    NoPendingQuery {
        /// Answers so far.
        answers: usize,
    },
    /// [`crate::Glisp::mark_incumbent_infeasible`] outside the first comparison (`θ_1` is the
    /// only sample that is never a candidate, so the only one labelled this way).
    #[error(
        "the incumbent can be marked infeasible only while the first query (θ_2 vs θ_1) is \
         pending (answers so far: {answers}, query pending: {pending})"
    )]
    NotFirstComparison {
        /// Answers so far.
        answers: usize,
        /// Whether a query was pending.
        pending: bool,
    },
    /// `tell` was called a second time for the same query.
    #[error("query {iteration} was already answered: call ask for the next one")]
    AlreadyAnswered {
        /// Iteration of the answered query.
        iteration: usize,
    },
    /// `ask` or `tell` after the budget of `N` samples (`N − 1` answers) is used up.
    #[error("budget exhausted: all {budget} samples were tested ({answers} answers)")]
    BudgetExhausted {
        /// The budget `N`.
        budget: usize,
        /// Answers given.
        answers: usize,
    },
    /// The answer is for a different query than the pending one.
    #[error("answer for query {got} but the pending query is {expected}")]
    WrongQuery {
        /// Iteration of the pending query.
        expected: usize,
        /// Iteration the answer claims.
        got: usize,
    },
    /// A saved state has another format version.
    #[error("state format_version {found} is not supported (this build reads version {expected})")]
    FormatVersion {
        /// Version found in the state.
        found: u64,
        /// Version this build reads.
        expected: u64,
    },
    /// A saved state is not valid JSON or does not have the expected fields.
    #[error("state JSON, line {line}, column {column}: {message}")]
    StateJson {
        /// Line (1-based).
        line: usize,
        /// Column (1-based).
        column: usize,
        /// What serde_json said.
        message: String,
    },
    /// A saved state is internally inconsistent.
    #[error("state: field `{field}` is inconsistent: {reason}")]
    StateInconsistent {
        /// Field at fault.
        field: &'static str,
        /// What is wrong.
        reason: String,
    },
}

impl From<serde_json::Error> for GlispError {
    fn from(e: serde_json::Error) -> Self {
        GlispError::StateJson {
            line: e.line(),
            column: e.column(),
            message: e.to_string(),
        }
    }
}
