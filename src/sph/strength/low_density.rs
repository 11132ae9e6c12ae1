//! Low-density weakening of the cohesion (physics.md §5): material that has expanded below its
//! reference density loses cohesion, so bulked, excavated material flows as its friction alone
//! allows. The zero-pressure strength is multiplied by w(η), η = ρ_s/ρ_s0 the matrix density
//! over its reference:
//!
//! - w = 1 for η ≥ 1;
//! - w = ((η − η_l)/(1 − η_l))^a (1 − g) + g for η_l < η < 1;
//! - w = (η/η_l)^b g for η ≤ η_l.
//!
//! w is continuous (1 at η = 1, g at η = η_l) and falls to 0 as η → 0.
//!
//! For a porous material η uses the matrix density ρ_s = αρ (α the P-α distension) against the
//! EOS reference density ρ_s0, as the EOS's own η does (physics.md §3–§4). An uncompacted
//! porous particle at its built bulk density ρ_s0/α0 then has η = 1. **Choice**: physics.md
//! writes η = ρ/ρ0 without saying which density is meant for a porous material.

use super::{ParameterError, check_param};

/// Parameters of the weakening curve w(η). The defaults are physics.md §5's example
/// (η_l = 0.85, a = 0.2, b = 4, g = 0.5).
#[derive(Clone, Copy, Debug, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct LowDensityWeakening {
    /// η_l ∈ (0, 1): the density ratio below which the steep branch applies.
    pub density_ratio_limit: f64,
    /// a > 0: exponent of the branch η_l < η < 1.
    pub exponent_above_limit: f64,
    /// b > 0: exponent of the branch η ≤ η_l.
    pub exponent_below_limit: f64,
    /// g ∈ (0, 1]: the factor reached at η = η_l.
    pub factor_at_limit: f64,
}

impl Default for LowDensityWeakening {
    fn default() -> Self {
        LowDensityWeakening {
            density_ratio_limit: 0.85,
            exponent_above_limit: 0.2,
            exponent_below_limit: 4.0,
            factor_at_limit: 0.5,
        }
    }
}

impl LowDensityWeakening {
    /// The factor w(η) on the cohesion at density ratio `eta` (a non-finite or negative η
    /// gives 0: no cohesion).
    #[inline]
    pub fn factor(&self, eta: f64) -> f64 {
        let (eta_l, g) = (self.density_ratio_limit, self.factor_at_limit);
        if eta >= 1.0 {
            1.0
        } else if eta > eta_l {
            ((eta - eta_l) / (1.0 - eta_l)).powf(self.exponent_above_limit) * (1.0 - g) + g
        } else if eta > 0.0 {
            (eta / eta_l).powf(self.exponent_below_limit) * g
        } else {
            0.0
        }
    }

    /// Checks every parameter.
    pub fn validate(&self) -> Result<(), ParameterError> {
        const M: &str = "low_density_weakening";
        check_param(
            M,
            "density_ratio_limit",
            self.density_ratio_limit,
            "finite and in (0, 1)",
            |v| v > 0.0 && v < 1.0,
        )?;
        check_param(
            M,
            "exponent_above_limit",
            self.exponent_above_limit,
            "finite and > 0",
            |v| v > 0.0,
        )?;
        check_param(
            M,
            "exponent_below_limit",
            self.exponent_below_limit,
            "finite and > 0",
            |v| v > 0.0,
        )?;
        check_param(
            M,
            "factor_at_limit",
            self.factor_at_limit,
            "finite and in (0, 1]",
            |v| v > 0.0 && v <= 1.0,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn curve_by_hand_and_continuous() {
        let w = LowDensityWeakening::default();
        assert_eq!(w.factor(1.0), 1.0);
        assert_eq!(w.factor(1.3), 1.0);
        assert!((w.factor(0.85) - 0.5).abs() < 1e-15);
        // η = 0.9: (0.05/0.15)^0.2 · 0.5 + 0.5.
        let by_hand = (1.0f64 / 3.0).powf(0.2) * 0.5 + 0.5;
        assert!((w.factor(0.9) - by_hand).abs() < 1e-15);
        assert!((by_hand - 0.9013).abs() < 1e-4);
        // η = 0.425 = η_l/2: 0.5/16.
        assert!((w.factor(0.425) - 0.5 / 16.0).abs() < 1e-15);
        assert_eq!(w.factor(0.0), 0.0);
        assert_eq!(w.factor(f64::NAN), 0.0);
        // Continuous at both joins, and never increasing as η falls.
        for join in [1.0, 0.85] {
            assert!((w.factor(join - 1e-12) - w.factor(join + 1e-12)).abs() < 1e-2);
        }
        let mut last = 1.0;
        for k in 0..=1000 {
            let f = w.factor(1.0 - k as f64 * 1e-3);
            assert!(f <= last && f >= 0.0);
            last = f;
        }
    }

    #[test]
    fn parameters_are_checked_and_default_from_toml() {
        let w: LowDensityWeakening = toml::from_str("factor_at_limit = 0.25\n").unwrap();
        assert_eq!(w.factor_at_limit, 0.25);
        assert_eq!(w.density_ratio_limit, 0.85);
        assert!(w.validate().is_ok());
        let err = toml::from_str::<LowDensityWeakening>("limit = 0.9\n").unwrap_err();
        assert!(err.to_string().contains("limit"), "{err}");
        for bad in [
            LowDensityWeakening {
                density_ratio_limit: 1.0,
                ..Default::default()
            },
            LowDensityWeakening {
                factor_at_limit: 0.0,
                ..Default::default()
            },
            LowDensityWeakening {
                exponent_below_limit: f64::NAN,
                ..Default::default()
            },
        ] {
            assert!(bad.validate().is_err(), "{bad:?}");
        }
    }
}
