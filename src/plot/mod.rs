//! Figures drawn by the command line (PNG via plotters; fonts are embedded, so no system fonts are
//! needed — see `inference::plot::ensure_fonts`).

pub mod loo;
