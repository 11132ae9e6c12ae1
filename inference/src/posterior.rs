//! The log-posterior: priors + observations + forward model, and the generic [`LogDensity`] interface
//! the sampler runs on.

use thiserror::Error;

use crate::forward::{ForwardError, ForwardModel, Predicted};
use crate::likelihood::{LikelihoodError, Observation};
use crate::params::{ParameterSpace, PriorError};

/// The value of a log density at one point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Evaluation {
    /// ln prior (−∞ outside the support).
    pub ln_prior: f64,
    /// ln likelihood (−∞ when not evaluated because the point is outside the support).
    pub ln_likelihood: f64,
    /// ln posterior = ln prior + ln likelihood (unnormalised).
    pub ln_posterior: f64,
}

impl Evaluation {
    /// The value for a point outside the prior support.
    pub const OUTSIDE: Evaluation = Evaluation {
        ln_prior: f64::NEG_INFINITY,
        ln_likelihood: f64::NEG_INFINITY,
        ln_posterior: f64::NEG_INFINITY,
    };
}

/// A target density the ensemble sampler can run on.
///
/// `blobs` are extra per-sample values stored alongside the chain (for a [`LogPosterior`]: the
/// predicted mean of every forward-model quantity). Must depend only on `x` (not on call order).
pub trait LogDensity: Sync {
    /// Dimension of the parameter vector.
    fn dim(&self) -> usize;

    /// Names of the stored per-sample values (may be empty).
    fn blob_names(&self) -> Vec<String>;

    /// Evaluates the density at `x` and fills `blobs` (length `blob_names().len()`); blobs may be left
    /// as NaN when the point is outside the support.
    fn evaluate(&self, x: &[f64], blobs: &mut [f64]) -> Result<Evaluation, ForwardError>;
}

/// Why a [`LogPosterior`] could not be built.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum PosteriorError {
    /// An observation is invalid.
    #[error(transparent)]
    Observation(#[from] LikelihoodError),
    /// A prior is invalid.
    #[error(transparent)]
    Prior(#[from] PriorError),
}

/// Independent priors × product of per-observation likelihoods evaluated on a forward model.
#[derive(Debug, Clone)]
pub struct LogPosterior<M> {
    space: ParameterSpace,
    observations: Vec<Observation>,
    model: M,
    n_quantities: usize,
    use_emulator_variance: bool,
}

impl<M: ForwardModel> LogPosterior<M> {
    /// Combines the pieces; every observation is validated against the model's quantity count.
    /// The emulator variance is included in the likelihood (see [`Self::with_emulator_variance`]).
    pub fn new(
        space: ParameterSpace,
        observations: Vec<Observation>,
        model: M,
    ) -> Result<Self, PosteriorError> {
        let n_quantities = model.quantity_names().len();
        for o in &observations {
            o.validate(n_quantities)?;
        }
        Ok(LogPosterior {
            space,
            observations,
            model,
            n_quantities,
            use_emulator_variance: true,
        })
    }

    /// Switches the emulator variance in σ_tot on (default) or off.
    pub fn with_emulator_variance(mut self, on: bool) -> Self {
        self.use_emulator_variance = on;
        self
    }

    /// Whether the emulator variance enters σ_tot.
    pub fn uses_emulator_variance(&self) -> bool {
        self.use_emulator_variance
    }

    /// The parameter space.
    pub fn space(&self) -> &ParameterSpace {
        &self.space
    }

    /// The observations.
    pub fn observations(&self) -> &[Observation] {
        &self.observations
    }

    /// The forward model.
    pub fn model(&self) -> &M {
        &self.model
    }

    /// Evaluates the posterior at `x`, writing the forward predictions into `predicted`
    /// (length = number of model quantities; untouched when `x` is outside the support).
    pub fn evaluate_with_predictions(
        &self,
        x: &[f64],
        predicted: &mut [Predicted],
    ) -> Result<Evaluation, ForwardError> {
        let ln_prior = self.space.ln_prior(x).map_err(|e| ForwardError::Failed {
            message: e.to_string(),
        })?;
        if ln_prior == f64::NEG_INFINITY {
            return Ok(Evaluation::OUTSIDE);
        }
        self.model.predict(x, predicted)?;
        let ln_likelihood: f64 = self
            .observations
            .iter()
            .map(|o| o.ln_likelihood(&predicted[o.quantity_index], self.use_emulator_variance))
            .sum();
        let ln_posterior = ln_prior + ln_likelihood;
        Ok(Evaluation {
            ln_prior,
            ln_likelihood,
            ln_posterior: if ln_posterior.is_nan() {
                f64::NEG_INFINITY
            } else {
                ln_posterior
            },
        })
    }
}

/// Predictions are kept on the stack up to this many quantities, so the hot loop does not allocate.
const STACK_QUANTITIES: usize = 32;

impl<M: ForwardModel> LogDensity for LogPosterior<M> {
    fn dim(&self) -> usize {
        self.space.dim()
    }

    fn blob_names(&self) -> Vec<String> {
        self.model.quantity_names()
    }

    fn evaluate(&self, x: &[f64], blobs: &mut [f64]) -> Result<Evaluation, ForwardError> {
        let mut stack = [Predicted::default(); STACK_QUANTITIES];
        let mut heap = Vec::new();
        let predicted: &mut [Predicted] = if self.n_quantities <= STACK_QUANTITIES {
            &mut stack[..self.n_quantities]
        } else {
            heap.resize(self.n_quantities, Predicted::default());
            &mut heap
        };
        let e = self.evaluate_with_predictions(x, predicted)?;
        if e.ln_prior == f64::NEG_INFINITY {
            blobs.iter_mut().for_each(|b| *b = f64::NAN);
        } else {
            for (b, p) in blobs.iter_mut().zip(predicted.iter()) {
                *b = p.mean;
            }
        }
        Ok(e)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::likelihood::Likelihood;
    use crate::params::{Parameter, Prior};
    use approx::assert_relative_eq;

    struct Linear;
    impl ForwardModel for Linear {
        fn quantity_names(&self) -> Vec<String> {
            vec!["y".into(), "twice_y".into()]
        }
        fn predict(&self, p: &[f64], out: &mut [Predicted]) -> Result<(), ForwardError> {
            out[0] = Predicted {
                mean: p[0],
                variance: 0.09,
            };
            out[1] = Predicted {
                mean: 2.0 * p[0],
                variance: 0.0,
            };
            Ok(())
        }
    }

    #[test]
    fn posterior_combines_prior_likelihood_and_reports_predictions() {
        let space = ParameterSpace::new(vec![
            Parameter::new("x", Prior::uniform(0.0, 10.0).unwrap()).unwrap(),
        ])
        .unwrap();
        let obs = vec![Observation {
            name: "y".into(),
            quantity_index: 0,
            likelihood: Likelihood::Gaussian {
                value: 3.0,
                sigma: 0.4,
            },
            model_sigma: 0.0,
        }];
        let post = LogPosterior::new(space.clone(), obs.clone(), Linear).unwrap();
        let mut blobs = [0.0; 2];
        let e = post.evaluate(&[4.0], &mut blobs).unwrap();
        // σ_tot = √(0.16 + 0.09) = 0.5, r = 2.
        let ln2pi = (2.0 * std::f64::consts::PI).ln();
        let want_ll = -2.0 - 0.5f64.ln() - 0.5 * ln2pi;
        assert_relative_eq!(e.ln_likelihood, want_ll, epsilon = 1e-13);
        assert_relative_eq!(e.ln_posterior, want_ll - 10.0f64.ln(), epsilon = 1e-13);
        assert_eq!(blobs, [4.0, 8.0]);
        let off = LogPosterior::new(space.clone(), obs.clone(), Linear)
            .unwrap()
            .with_emulator_variance(false);
        let e_off = off.evaluate(&[4.0], &mut blobs).unwrap();
        assert_relative_eq!(
            e_off.ln_likelihood,
            -0.5 * 6.25 - 0.4f64.ln() - 0.5 * ln2pi,
            epsilon = 1e-13
        );
        let outside = post.evaluate(&[11.0], &mut blobs).unwrap();
        assert_eq!(outside, Evaluation::OUTSIDE);
        assert!(blobs.iter().all(|b| b.is_nan()));
        let bad = vec![Observation {
            quantity_index: 2,
            ..obs[0].clone()
        }];
        assert!(matches!(
            LogPosterior::new(space, bad, Linear),
            Err(PosteriorError::Observation(
                LikelihoodError::QuantityIndex { .. }
            ))
        ));
    }
}
