//! Cohesive–frictional (Drucker–Prager type) yield surface of a fully damaged granular
//! material: the "simple" model of physics.md §5, used for the Dimorphos matrix whose
//! cohesion Y0 and friction coefficient f are the inversion's free parameters.
//!
//! Y(P) = min(Y0 + f·P, Y_M) for P > 0; Y0 + P for −Y0 < P ≤ 0; 0 below; and the pressure is
//! capped at P ≥ −Y0 (the material cannot carry more tension than its cohesion).

use super::{ParameterError, YieldConvention, check_param};

/// The piecewise cohesive–frictional strength without an upper cap: `Y0 + f·P` for P > 0,
/// `Y0 + P` for −Y0 < P ≤ 0 and 0 below (physics.md §5, also the damaged branch of Collins).
/// The tensile branch has slope 1 so that Y falls continuously to 0 at P = −Y0.
#[inline]
pub fn cohesive_frictional_yield_pa(cohesion_pa: f64, friction: f64, pressure_pa: f64) -> f64 {
    if pressure_pa > 0.0 {
        cohesion_pa + friction * pressure_pa
    } else {
        (cohesion_pa + pressure_pa).max(0.0)
    }
}

/// Drucker–Prager parameters `(cohesion, friction)` under the √J2 convention that match a
/// Mohr–Coulomb material of cohesion `cohesion_pa` and friction angle `friction_angle_rad`
/// (compression-meridian fit, physics.md §5):
/// A = 6c·cos φ/(√3(3 − sin φ)), 3B = 6 sin φ/(√3(3 − sin φ)).
pub fn mohr_coulomb_fit(cohesion_pa: f64, friction_angle_rad: f64) -> (f64, f64) {
    let (s, c) = friction_angle_rad.sin_cos();
    let d = 3f64.sqrt() * (3.0 - s);
    (6.0 * cohesion_pa * c / d, 6.0 * s / d)
}

/// Cohesive–frictional strength of a fully damaged granular material.
#[derive(Clone, Copy, Debug, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct DruckerPrager {
    /// Cohesion Y0 (Pa): strength at zero pressure. Dimorphos matrix: 0–500 Pa.
    pub cohesion_pa: f64,
    /// Friction coefficient f = dY/dP (dimensionless). Dimorphos matrix: 0.4–0.7.
    pub friction: f64,
    /// Upper cap Y_M on the strength (Pa); physics.md §5 uses ~1 GPa for the matrix.
    pub yield_limit_pa: f64,
    /// Invariant compared with Y (default `sqrt-j2`).
    #[serde(default)]
    pub yield_convention: YieldConvention,
}

impl DruckerPrager {
    /// Yield strength Y(P) (Pa).
    #[inline]
    pub fn yield_strength_pa(&self, pressure_pa: f64) -> f64 {
        cohesive_frictional_yield_pa(self.cohesion_pa, self.friction, pressure_pa)
            .min(self.yield_limit_pa)
    }

    /// The pressure capped at P ≥ −Y0.
    #[inline]
    pub fn limit_pressure(&self, pressure_pa: f64) -> f64 {
        pressure_pa.max(-self.cohesion_pa)
    }

    /// Checks every parameter.
    pub fn validate(&self) -> Result<(), ParameterError> {
        const M: &str = "drucker-prager";
        check_param(M, "cohesion_pa", self.cohesion_pa, "finite and >= 0", |v| {
            v >= 0.0
        })?;
        check_param(M, "friction", self.friction, "finite and >= 0", |v| {
            v >= 0.0
        })?;
        check_param(
            M,
            "yield_limit_pa",
            self.yield_limit_pa,
            "finite and >= cohesion_pa",
            |v| v >= self.cohesion_pa,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const DP: DruckerPrager = DruckerPrager {
        cohesion_pa: 100.0,
        friction: 0.55,
        yield_limit_pa: 1e9,
        yield_convention: YieldConvention::SqrtJ2,
    };

    #[test]
    fn piecewise_yield_by_hand() {
        assert_eq!(DP.yield_strength_pa(0.0), 100.0);
        assert_eq!(DP.yield_strength_pa(1000.0), 650.0);
        assert_eq!(DP.yield_strength_pa(-40.0), 60.0);
        assert_eq!(DP.yield_strength_pa(-100.0), 0.0);
        assert_eq!(DP.yield_strength_pa(-1e6), 0.0);
        assert_eq!(DP.yield_strength_pa(1e10), 1e9);
        assert_eq!(DP.limit_pressure(-1e3), -100.0);
        assert_eq!(DP.limit_pressure(5.0), 5.0);
        // Continuous at P = 0 from both sides.
        assert!((DP.yield_strength_pa(1e-9) - DP.yield_strength_pa(-1e-9)).abs() < 1e-8);
        assert!(DP.validate().is_ok());
        let bad = DruckerPrager {
            friction: -0.1,
            ..DP
        };
        assert!(bad.validate().unwrap_err().to_string().contains("friction"));
    }

    #[test]
    fn mohr_coulomb_fit_at_30_degrees() {
        // sin 30° = ½: A = 6c(√3/2)/(√3·2.5) = 1.2c, 3B = 3/(√3·2.5) = 0.69282.
        let (a, f) = mohr_coulomb_fit(100.0, 30f64.to_radians());
        assert!((a - 120.0).abs() < 1e-10, "{a}");
        assert!((f - 3.0 / (3f64.sqrt() * 2.5)).abs() < 1e-14, "{f}");
    }
}
