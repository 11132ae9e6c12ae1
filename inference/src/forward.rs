//! The forward-model interface: parameters → predicted quantities with an emulator variance.
//!
//! Derived quantities (functions of the parameters and of other predictions, e.g. a bulk density
//! computed from grain density and porosity) are just additional entries of the model's output: the
//! caller's implementation computes them, gives them a name in [`ForwardModel::quantity_names`], and
//! they are then available to observations, stored per sample, summarised and plotted.

use thiserror::Error;

/// One predicted quantity: the model's mean and its (emulator) variance.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Predicted {
    /// Predicted value.
    pub mean: f64,
    /// Variance of the prediction (e.g. the GP predictive variance); 0 for an exact model.
    pub variance: f64,
}

/// Why the forward model could not produce a prediction.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ForwardError {
    /// The output slice has the wrong length.
    #[error("forward model writes {expected} quantities, output slice has {got}")]
    OutputLength {
        /// Number of quantities the model produces.
        expected: usize,
        /// Length of the slice passed.
        got: usize,
    },
    /// The parameter vector has the wrong length.
    #[error("forward model takes {expected} parameters, got {got}")]
    InputLength {
        /// Number of parameters the model takes.
        expected: usize,
        /// Length passed.
        got: usize,
    },
    /// Any other failure, described by the model.
    #[error("forward model failed: {message}")]
    Failed {
        /// What went wrong.
        message: String,
    },
}

/// A deterministic map from a parameter vector to predicted quantities.
///
/// `Sync` because the sampler evaluates walkers in parallel; implementations must not rely on call
/// order (results must depend only on `params`) so that chains are identical on any thread count.
pub trait ForwardModel: Sync {
    /// Names of the predicted quantities, in output order (includes any derived quantities).
    fn quantity_names(&self) -> Vec<String>;

    /// Writes the predictions for `params` into `out` (length = `quantity_names().len()`).
    fn predict(&self, params: &[f64], out: &mut [Predicted]) -> Result<(), ForwardError>;
}

impl<T: ForwardModel + ?Sized> ForwardModel for &T {
    fn quantity_names(&self) -> Vec<String> {
        (**self).quantity_names()
    }

    fn predict(&self, params: &[f64], out: &mut [Predicted]) -> Result<(), ForwardError> {
        (**self).predict(params, out)
    }
}
