//! Generic Bayesian inference: priors, likelihoods with emulator variance, an affine-invariant ensemble
//! sampler (stretch + differential-evolution moves), convergence diagnostics (τ, rank-normalised R̂,
//! bulk/tail ESS), posterior summaries and corner/trace plots.
//!
//! The crate knows nothing about the application: parameter names, priors and observations come from the
//! caller, and the forward model is any [`ForwardModel`]. Derived quantities (functions of the parameters
//! and the forward predictions) are simply extra quantities returned by the caller's forward model; they
//! are stored per sample and summarised and plotted like any other column.
//!
//! Typical use:
//! 1. build a [`ParameterSpace`] of [`Parameter`]s with [`Prior`]s;
//! 2. implement [`ForwardModel`] (e.g. on a GP surrogate) and list [`Observation`]s;
//! 3. wrap them in a [`LogPosterior`] and run [`EnsembleSampler::run`];
//! 4. read [`Chain::flat`], compute [`summary::summarise_chain`] and [`diagnostics::warnings`], and draw
//!    [`plot::corner::corner_plot`] / [`plot::trace::trace_plot`].

#![warn(missing_docs)]

pub mod diagnostics;
mod fft;
pub mod forward;
pub mod likelihood;
pub mod params;
pub mod plot;
pub mod posterior;
pub mod reparam;
pub mod sampler;
pub mod summary;

pub use forward::{ForwardError, ForwardModel, Predicted};
pub use likelihood::{Likelihood, LikelihoodError, Observation, ln_normal_cdf};
pub use params::{Parameter, ParameterSpace, Prior, PriorError};
pub use posterior::{Evaluation, LogDensity, LogPosterior, PosteriorError};
pub use reparam::LogCoordinates;
pub use sampler::ensemble::{
    Chain, EnsembleSampler, FlatSamples, Init, Progress, SamplerConfig, SamplerError,
};
pub use sampler::moves::MoveConfig;
