//! Gaussian-process surrogates of simulation outputs with honest predictive variance.
//!
//! A generic crate: a training table of simulation runs (CSV, inputs and outputs chosen by column
//! name) → one GP per output → predictions with mean, variance and gradients in original units,
//! leave-one-out diagnostics, and a JSON model file that reloads bit-identically.
//!
//! Pipeline and where each piece is documented:
//!
//! 1. [`table`]: CSV reading, failed runs (`status` ≠ `ok`, missing outputs) reported and
//!    excluded, duplicates merged, typed errors naming row and column.
//! 2. [`transform`]: inputs to the unit cube (linear or log10 with offset), outputs transformed
//!    (identity, ln y, ln(y − 1)) and standardised; back-transformed predictive moments
//!    (lognormal formulas) and quantiles; delta method for known per-run noise.
//! 3. [`kernel`]: ARD Matérn 5/2 (default) or squared exponential; constant or linear GLS mean.
//! 4. [`gp`]: assembly from hyperparameters (Cholesky with escalating jitter), prediction,
//!    gradients.
//! 5. [`fit`]: MAP hyperparameters (log marginal likelihood + weak log-normal priors) with
//!    multi-start L-BFGS (argmin) and analytic gradients; warnings at bounds.
//! 6. [`loo`]: closed-form leave-one-out, coverage, RMSE, Q².
//! 7. [`model_file`]: versioned JSON, provenance, SHA-256 helper, atomic save.
//!
//! ```no_run
//! use surrogates::{Surrogate, TableSpec, TrainOptions, TrainingTable, OutputTransform};
//! let spec = TableSpec { inputs: vec!["a".into(), "b".into()], outputs: vec!["beta".into()] };
//! let table = TrainingTable::from_csv_path("runs.csv".as_ref(), &spec)?;
//! let opts = TrainOptions { output_transforms: vec![OutputTransform::LogMinusOne], ..Default::default() };
//! let (model, report) = Surrogate::train(&table, &opts)?;
//! let p = model.predict(&[0.3, 2.0])?;
//! println!("beta = {} ± {}", p[0].mean, p[0].sd());
//! model.save("model.json".as_ref())?;
//! # Ok::<(), surrogates::SurrogateError>(())
//! ```

#![warn(missing_docs)]
// Numerical kernels index several arrays with one loop variable, and `!(x > 0.0)` is used on
// purpose so that NaN fails the check.
#![allow(clippy::needless_range_loop, clippy::neg_cmp_op_on_partial_ord)]

pub mod error;
pub mod fit;
pub mod gp;
pub mod kernel;
pub mod loo;
pub mod model_file;
pub mod rng;
pub mod surrogate;
pub mod table;
pub mod transform;

pub use error::SurrogateError;
pub use gp::Hyperparameters;
pub use kernel::{KernelKind, MeanKind};
pub use loo::{LooReport, OutputLoo};
pub use model_file::{FORMAT_VERSION, ModelFile, OLDEST_READABLE_VERSION, Provenance, sha256_file};
pub use surrogate::{
    FitReport, OutputFitReport, PredictScratch, Prediction, PredictionGradient, Surrogate,
    TrainOptions,
};
pub use table::{FailedRun, MergedDuplicate, MissingOutput, TableSpec, TrainingTable};
pub use transform::{InputTransform, OutputTransform};
