//! Ideal-gas equation of state, used by the hydrodynamics validation problems (Sod, Sedov, Noh).

use super::{EosError, EquationOfState, check};

/// Ideal gas: `P = (γ − 1)ρe`, `c = √(γ(γ − 1)e)`.
///
/// A negative specific energy (possible transiently from time-integration error) is clamped to
/// zero so that neither P nor c can become negative or NaN.
#[derive(Clone, Copy, Debug, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct IdealGas {
    /// Adiabatic index γ (> 1): 1.4 for a diatomic gas, 5/3 for a monatomic one.
    pub gamma: f64,
}

impl IdealGas {
    /// Checks that γ is finite and > 1.
    pub fn validate(&self) -> Result<(), EosError> {
        check("ideal-gas", "gamma", self.gamma, "must be > 1", |g| g > 1.0)
    }
}

impl EquationOfState for IdealGas {
    fn pressure_sound_speed(&self, density_kgm3: f64, specific_energy_jkg: f64) -> (f64, f64) {
        let e = specific_energy_jkg.max(0.0);
        let rho = density_kgm3.max(0.0);
        let g1 = self.gamma - 1.0;
        (g1 * rho * e, (self.gamma * g1 * e).sqrt())
    }
}

#[cfg(test)]
mod tests {
    use super::super::test_util::fd_sound_speed;
    use super::*;

    #[test]
    fn closed_form_values() {
        let eos = IdealGas { gamma: 1.4 };
        // Sod left state: ρ = 1, P = 1 → e = P/((γ−1)ρ) = 2.5, c = √(γP/ρ) = √1.4.
        let (p, c) = eos.pressure_sound_speed(1.0, 2.5);
        assert!((p - 1.0).abs() < 1e-15);
        assert!((c - 1.4f64.sqrt()).abs() < 1e-15);
    }

    #[test]
    fn sound_speed_is_c_not_c_squared() {
        let eos = IdealGas { gamma: 5.0 / 3.0 };
        for (rho, e) in [(1.0, 2.5), (0.125, 2.0), (3.0e3, 7.0e5)] {
            let (_, c) = eos.pressure_sound_speed(rho, e);
            let c_fd = fd_sound_speed(|r, u| eos.pressure_sound_speed(r, u).0, rho, e);
            assert!((c - c_fd).abs() / c < 1e-6, "ρ={rho} e={e}: {c} vs {c_fd}");
        }
    }

    #[test]
    fn negative_energy_is_clamped() {
        let (p, c) = IdealGas { gamma: 1.4 }.pressure_sound_speed(1.0, -1.0);
        assert_eq!((p, c), (0.0, 0.0));
    }
}
