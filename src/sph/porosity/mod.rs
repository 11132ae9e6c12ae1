//! Sub-resolution porosity models. [`p_alpha`]: the P-α model of Jutzi, Benz & Michel (2008)
//! (physics.md §4).

pub mod p_alpha;

pub use p_alpha::{
    AlphaRate, CrushCurve, PAlpha, PAlphaState, alpha_time_step_limit, compaction_damage,
    deviatoric_rate,
};
