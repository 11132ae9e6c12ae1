//! `ejecta invert`: the observation file, derived quantities, and the surrogate as a forward model.

pub mod derived;
pub mod forward;
pub mod obsfile;
