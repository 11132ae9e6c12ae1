//! Constant (von Mises) yield strength, `√(3J2) ≤ (1 − D)·Y` (physics.md §5, §6).
//!
//! Used for metals and for the elastic–plastic validation problems (rings with Y = 0.003,
//! the tensile rod with Y = 0.03, basalt with Y = 3.5 GPa in the Nakamura–Fujiwara test).
//! Without Collins strength, damage scales the strength by (1 − D) (physics.md §6).

use super::{ParameterError, check_param};

/// Von Mises yield strength.
#[derive(Clone, Copy, Debug, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct VonMises {
    /// Uniaxial yield stress Y (Pa).
    pub yield_strength_pa: f64,
}

impl VonMises {
    /// Yield strength (1 − D)·Y (Pa) at damage `damage` ∈ [0, 1].
    #[inline]
    pub fn yield_strength_pa(&self, damage: f64) -> f64 {
        (1.0 - damage.clamp(0.0, 1.0)) * self.yield_strength_pa
    }

    /// Checks every parameter.
    pub fn validate(&self) -> Result<(), ParameterError> {
        check_param(
            "von-mises",
            "yield_strength_pa",
            self.yield_strength_pa,
            "finite and >= 0",
            |v| v >= 0.0,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::super::{YieldConvention, radial_return, tensor};
    use super::*;

    #[test]
    fn uniaxial_and_shear_yield() {
        let vm = VonMises {
            yield_strength_pa: 3.5e9,
        };
        assert_eq!(vm.yield_strength_pa(0.0), 3.5e9);
        assert_eq!(vm.yield_strength_pa(0.5), 1.75e9);
        assert_eq!(vm.yield_strength_pa(1.0), 0.0);
        // Uniaxial stress σ: √(3J2) = |σ|, so σ_y = Y. Pure shear τ: √(3J2) = √3τ, τ_y = Y/√3.
        let uni = tensor::deviator(&[[4e9, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]);
        let r = radial_return(&uni, 3.5e9, YieldConvention::SqrtThreeJ2, 22.7e9, 2700.0);
        assert!((r.factor - 3.5 / 4.0).abs() < 1e-14);
        let tau = 3.5e9 / 3f64.sqrt();
        let shear = [[0.0, tau, 0.0], [tau, 0.0, 0.0], [0.0, 0.0, 0.0]];
        let r = radial_return(&shear, 3.5e9, YieldConvention::SqrtThreeJ2, 22.7e9, 2700.0);
        assert!((r.factor - 1.0).abs() < 1e-14);
    }
}
