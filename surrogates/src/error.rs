//! Typed errors. Every error that concerns the training table names the data row and/or the
//! column, so that a user can find the offending cell.
//!
//! Row numbers: `row` is the 1-based number of the data record after the header (the first
//! run is row 1). Without quoted newlines in the file, row `r` sits on file line `r + 1`.

use std::path::PathBuf;

use thiserror::Error;

/// Everything that can go wrong in this crate.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum SurrogateError {
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },

    /// The CSV is malformed (ragged row, bad quoting, invalid UTF-8, missing header).
    /// `row` 0 means the header.
    #[error("malformed CSV at data row {row}{}: {message}", line.map(|l| format!(" (line {l})")).unwrap_or_default())]
    MalformedCsv {
        /// 1-based data row (0 = header).
        row: usize,
        /// File line if known.
        line: Option<u64>,
        /// What is wrong.
        message: String,
    },

    /// A cell of a used column does not parse as a number.
    #[error("data row {row}, column '{column}': '{value}' is not a number")]
    NonNumeric {
        /// 1-based data row.
        row: usize,
        /// Column name.
        column: String,
        /// The raw cell text.
        value: String,
    },

    /// A requested column is not in the header.
    #[error("unknown column '{column}'; available columns: {}", available.join(", "))]
    UnknownColumn {
        /// The requested name.
        column: String,
        /// The header's column names.
        available: Vec<String>,
    },

    /// A column name occurs twice in the header (or a name is used twice in the spec).
    #[error("column '{column}' occurs more than once {context}")]
    DuplicateColumn {
        /// Column name.
        column: String,
        /// "in the header" / "in the table specification".
        context: &'static str,
    },

    /// The table specification is unusable (no inputs, no outputs, ...).
    #[error("invalid table specification: {0}")]
    InvalidSpec(String),

    /// An input column takes a single value over the usable runs.
    #[error(
        "input column '{column}' is constant (= {value}) over the {n_used} usable runs; \
         a constant input carries no information: remove it from the inputs"
    )]
    ConstantInput {
        /// Column name.
        column: String,
        /// The constant value.
        value: f64,
        /// Number of usable runs.
        n_used: usize,
    },

    /// An output column takes a single value over the usable runs.
    #[error("output column '{column}' is constant over the {n_used} usable runs; nothing to fit")]
    ConstantOutput {
        /// Column name.
        column: String,
        /// Number of usable runs.
        n_used: usize,
    },

    /// Not enough usable runs.
    #[error(
        "only {usable} usable runs (after excluding {failed} failed runs and merging duplicates), \
         but at least {required} are needed ({n_inputs} inputs + 2)"
    )]
    TooFewRows {
        /// Usable rows.
        usable: usize,
        /// Required rows.
        required: usize,
        /// Number of inputs.
        n_inputs: usize,
        /// Failed rows excluded.
        failed: usize,
    },

    /// Not enough usable runs have a value of one output.
    #[error(
        "output column '{column}' has only {usable} usable runs ({missing} runs lack it), \
         but at least {required} are needed ({n_inputs} inputs + 2)"
    )]
    TooFewOutputRows {
        /// Output column.
        column: String,
        /// Training points with a value of this output.
        usable: usize,
        /// Required points.
        required: usize,
        /// Number of inputs.
        n_inputs: usize,
        /// Runs whose cell of this output is empty or NaN.
        missing: usize,
    },

    /// An input cell of a usable run is empty, NaN or infinite.
    #[error(
        "data row {row} (run '{id}'), input column '{column}': value '{value}' is missing or not finite"
    )]
    NonFiniteInput {
        /// 1-based data row.
        row: usize,
        /// Run id.
        id: String,
        /// Column name.
        column: String,
        /// Raw cell text.
        value: String,
    },

    /// A `<output>_sd` cell of a usable run is empty, NaN, infinite or negative.
    #[error(
        "data row {row} (run '{id}'), column '{column}': standard deviation '{value}' must be a finite number >= 0"
    )]
    InvalidSd {
        /// 1-based data row.
        row: usize,
        /// Run id.
        id: String,
        /// Column name.
        column: String,
        /// Raw cell text.
        value: String,
    },

    /// Two rows carry the same run id.
    #[error("run id '{id}' occurs in data rows {first} and {second}; ids must be unique")]
    DuplicateId {
        /// The id.
        id: String,
        /// First row.
        first: usize,
        /// Second row.
        second: usize,
    },

    /// x + offset ≤ 0 for an input under a `Log10` transform.
    #[error(
        "data row {row} (run '{id}'), input column '{column}': value {value} + offset {offset} = {} <= 0; \
         cannot apply the log10 transform (choose a larger offset or a linear transform)", value + offset
    )]
    NonPositiveUnderLog {
        /// 1-based data row.
        row: usize,
        /// Run id.
        id: String,
        /// Column name.
        column: String,
        /// The value.
        value: f64,
        /// The transform's offset.
        offset: f64,
    },

    /// y outside the domain of the output transform (y ≤ 0 under `Log`, y ≤ 1 under `LogMinusOne`).
    #[error(
        "data row {row} (run '{id}'), output column '{column}': value {value} is outside the domain of the \
         {transform} transform (needs {requirement})"
    )]
    OutputOutOfDomain {
        /// 1-based data row.
        row: usize,
        /// Run id.
        id: String,
        /// Column name.
        column: String,
        /// The value.
        value: f64,
        /// Transform name.
        transform: &'static str,
        /// "y > 0" / "y > 1".
        requirement: String,
    },

    /// Training options inconsistent with the table.
    #[error("invalid training options: {0}")]
    InvalidOptions(String),

    /// Cholesky failed even at the largest allowed jitter.
    #[error(
        "output '{output}': covariance matrix not positive definite even with jitter {jitter:e} \
         (relative {relative:e}); the inputs may contain near-duplicate runs"
    )]
    NotPositiveDefinite {
        /// Output name.
        output: String,
        /// Absolute jitter of the last attempt.
        jitter: f64,
        /// Jitter relative to the mean diagonal.
        relative: f64,
    },

    /// All optimiser starts failed.
    #[error(
        "output '{output}': hyperparameter optimisation failed in all {n_starts} starts: {message}"
    )]
    OptimisationFailed {
        /// Output name.
        output: String,
        /// Number of starts.
        n_starts: usize,
        /// Last failure.
        message: String,
    },

    /// A prediction point has the wrong dimension.
    #[error("expected {expected} input values, got {got}")]
    DimensionMismatch {
        /// Number of model inputs.
        expected: usize,
        /// Number given.
        got: usize,
    },

    /// A prediction point is invalid (not finite, or outside the log domain).
    #[error("input '{column}' = {value}: {reason}")]
    InvalidPredictionInput {
        /// Input name.
        column: String,
        /// Value.
        value: f64,
        /// Why.
        reason: String,
    },

    /// The model file has a format version this build does not read.
    #[error(
        "model file {path}: unsupported format version {found} (this build reads versions 1 to {supported}); \
         retrain the surrogate or use a matching tool version"
    )]
    UnsupportedVersion {
        /// File.
        path: PathBuf,
        /// Version found.
        found: String,
        /// Newest version supported (versions 1 to it are read).
        supported: u32,
    },

    /// The model file is inconsistent or not a surrogate model.
    #[error("model file {path}: {message}")]
    ModelFile {
        /// File.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },

    /// JSON (de)serialisation failed.
    #[error("JSON: {0}")]
    Json(#[from] serde_json::Error),
}

impl SurrogateError {
    pub(crate) fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        SurrogateError::Io {
            path: path.into(),
            source,
        }
    }
}
