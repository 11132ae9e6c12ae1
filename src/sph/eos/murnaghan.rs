//! Murnaghan isentropic equation of state (no energy dependence).
//!
//! With n = 1 it is the linear law `P = K(ρ/ρ0 − 1)` that the late-stage fast integration of
//! Raducan & Jutzi (2022) switches to; `rho_limit` then gives its "no tension below ρ_limit·ρ0"
//! rule (physics.md §8).

use super::{EosError, EquationOfState, check};

/// Murnaghan EOS: `P = (K0/n)[(ρ/ρ0)^n − 1]`, `c = √((K0/ρ0)(ρ/ρ0)^(n−1))`.
///
/// The sound speed is the exact `√(dP/dρ)`; it is not clamped below `rho_limit` so that the
/// time step still resolves the stiff response when cut-off material is recompressed.
#[derive(Clone, Copy, Debug, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct Murnaghan {
    /// Reference (zero-pressure) density ρ0.
    pub rho0_kgm3: f64,
    /// Bulk modulus at zero pressure K0.
    pub k0_pa: f64,
    /// Pressure derivative of the bulk modulus n = dK/dP (≥ 1; n = 1 is the linear law).
    pub n: f64,
    /// P = 0 where ρ/ρ0 < `rho_limit` (a ratio; 0, the default, keeps the tensile branch).
    #[serde(default)]
    pub rho_limit: f64,
}

impl Murnaghan {
    /// Checks ρ0 > 0, K0 > 0, n ≥ 1 and 0 ≤ `rho_limit` ≤ 1.
    pub fn validate(&self) -> Result<(), EosError> {
        const M: &str = "murnaghan";
        check(M, "rho0_kgm3", self.rho0_kgm3, "must be > 0", |v| v > 0.0)?;
        check(M, "k0_pa", self.k0_pa, "must be > 0", |v| v > 0.0)?;
        check(M, "n", self.n, "must be >= 1", |v| v >= 1.0)?;
        check(M, "rho_limit", self.rho_limit, "must be in [0, 1]", |v| {
            (0.0..=1.0).contains(&v)
        })
    }
}

impl EquationOfState for Murnaghan {
    fn pressure_sound_speed(&self, density_kgm3: f64, _specific_energy_jkg: f64) -> (f64, f64) {
        let eta = (density_kgm3 / self.rho0_kgm3).max(0.0);
        let c = (self.k0_pa / self.rho0_kgm3 * eta.powf(self.n - 1.0)).sqrt();
        let p = if eta < self.rho_limit {
            0.0
        } else {
            self.k0_pa / self.n * (eta.powf(self.n) - 1.0)
        };
        (p, c)
    }
}

#[cfg(test)]
mod tests {
    use super::super::test_util::fd_sound_speed;
    use super::*;

    fn basalt() -> Murnaghan {
        Murnaghan {
            rho0_kgm3: 2860.0,
            k0_pa: 26.7e9,
            n: 5.5,
            rho_limit: 0.0,
        }
    }

    #[test]
    fn closed_form_values() {
        let m = basalt();
        let (p0, c0) = m.pressure_sound_speed(2860.0, 123.0);
        assert_eq!(p0, 0.0);
        assert!((c0 - (26.7e9f64 / 2860.0).sqrt()).abs() < 1e-9);
        // 1.1ρ0: P = (K0/n)(1.1^5.5 − 1); 1.1^5.5 = e^{5.5 ln 1.1} = 1.689117...
        let (p, c) = m.pressure_sound_speed(1.1 * 2860.0, 0.0);
        let expected = 26.7e9 / 5.5 * (1.1f64.powf(5.5) - 1.0);
        assert!((p - expected).abs() / expected < 1e-12);
        assert!((1.1f64.powf(5.5) - 1.689_117_138).abs() < 1e-9);
        let c_expected = (26.7e9 / 2860.0 * 1.1f64.powf(4.5)).sqrt();
        assert!((c - c_expected).abs() / c_expected < 1e-12);
    }

    #[test]
    fn sound_speed_matches_finite_difference() {
        let m = basalt();
        for rho in [2500.0, 2860.0, 3300.0] {
            let (_, c) = m.pressure_sound_speed(rho, 0.0);
            let c_fd = fd_sound_speed(|r, u| m.pressure_sound_speed(r, u).0, rho, 0.0);
            assert!((c - c_fd).abs() / c < 1e-5, "ρ={rho}: {c} vs {c_fd}");
        }
    }

    #[test]
    fn linear_law_and_tension_cut() {
        let m = Murnaghan {
            rho0_kgm3: 2700.0,
            k0_pa: 7.8e5,
            n: 1.0,
            rho_limit: 1.0,
        };
        let (p, c) = m.pressure_sound_speed(2700.0 * 1.01, 0.0);
        assert!((p - 7.8e5 * 0.01).abs() < 1e-6);
        // physics.md §8 example: c_new = √(K_new/ρ0) ≈ 17 m/s.
        assert!((c - 17.0).abs() < 0.1);
        let (p, c) = m.pressure_sound_speed(2700.0 * 0.99, 0.0);
        assert_eq!(p, 0.0);
        assert!((c - (7.8e5f64 / 2700.0).sqrt()).abs() < 1e-12);
    }

    #[test]
    fn validation() {
        assert!(basalt().validate().is_ok());
        let mut m = basalt();
        m.n = 0.5;
        assert!(m.validate().unwrap_err().to_string().contains("`n`"));
    }
}
