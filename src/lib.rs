//! `ejecta`: infer Dimorphos' material properties from the DART impact.
//!
//! The pipeline is SPH run → run summary → campaign table → surrogate → posterior → figures.
//! This crate holds the SPH solver and the command-line glue; the generic Gaussian-process
//! and MCMC layers live in the `surrogates` and `inference` crates.

pub mod campaign;
pub mod cli;
pub mod diagnostics;
pub mod impact;
pub mod invert;
pub mod plot;
pub mod provenance;
pub mod sph;
pub mod target;
pub mod toml_span;
