//! Affine-invariant ensemble MCMC: the driver ([`ensemble`]) and its proposal moves ([`moves`]).

pub mod ensemble;
pub mod moves;
