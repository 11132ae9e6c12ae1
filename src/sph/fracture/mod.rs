//! Tensile fracture. [`grady_kipp`]: Weibull flaws and crack-speed-limited damage growth after
//! Grady & Kipp (1980) and Benz & Asphaug (1994, 1995) (physics.md §6).

pub mod grady_kipp;

pub use grady_kipp::{FlawError, Flaws, Weibull};
