//! Smoothed-particle hydrodynamics solver.

pub mod eos;
pub mod gravity;
pub mod material;
