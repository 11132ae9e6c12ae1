//! Derived quantities of the observation model, computed from parameters and surrogate outputs.
//!
//! Variances are propagated to first order (delta method), treating the surrogate's outputs as
//! independent (one GP per output).

/// Bulk density of a rubble pile of boulders in a porous matrix (kg/m³):
/// ρB = ρg [(1 − φb)·fb + (1 − φ)(1 − fb)], with grain density ρg, boulder microporosity φb,
/// boulder volume fraction fb and matrix porosity φ (Raducan et al. 2024, Methods).
pub fn bulk_density_kgm3(
    grain_density_kgm3: f64,
    boulder_porosity: f64,
    boulder_fraction: f64,
    matrix_porosity: f64,
) -> f64 {
    grain_density_kgm3
        * ((1.0 - boulder_porosity) * boulder_fraction
            + (1.0 - matrix_porosity) * (1.0 - boulder_fraction))
}

/// Constants of the along-track momentum balance (Cheng et al. 2023, Eq. 1).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MomentumBalance {
    /// Spacecraft mass m (kg).
    pub spacecraft_mass_kg: f64,
    /// Along-track impact velocity U_T (m/s, signed).
    pub u_along_track_m_s: f64,
    /// Along-track ejecta geometry K = (Ê·U)·Ê_T (m/s, signed).
    pub ejecta_geometry_k_m_s: f64,
}

impl MomentumBalance {
    /// Along-track velocity change Δv_T = (m/M)[U_T + (β − 1)K] (m/s) and its variance, given β with
    /// variance `beta_var` and a target mass M with variance `mass_var`.
    pub fn delta_v_along_track(
        &self,
        beta: f64,
        beta_var: f64,
        mass_kg: f64,
        mass_var: f64,
    ) -> (f64, f64) {
        let m = self.spacecraft_mass_kg;
        let dv = m / mass_kg * (self.u_along_track_m_s + (beta - 1.0) * self.ejecta_geometry_k_m_s);
        let d_beta = m * self.ejecta_geometry_k_m_s / mass_kg;
        let d_mass = -dv / mass_kg;
        (dv, d_beta * d_beta * beta_var + d_mass * d_mass * mass_var)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bulk_density_limits() {
        // No boulders: grain density times solid fraction of the matrix.
        assert!((bulk_density_kgm3(3300.0, 0.1, 0.0, 0.45) - 1815.0).abs() < 1e-9);
        // Only boulders.
        assert!((bulk_density_kgm3(3300.0, 0.1, 1.0, 0.45) - 2970.0).abs() < 1e-9);
    }

    /// With the DART constants, Δv_T reproduces Cheng et al. 2023's β(ρB) line: β − 1 = 1.5e-3 ρB − 1.03
    /// for |Δv_T| = 2.70 mm/s, V = 1.81e6 m³, m = 579.4 kg.
    #[test]
    fn momentum_balance_inverts_cheng_line() {
        let mb = MomentumBalance {
            spacecraft_mass_kg: 579.4,
            u_along_track_m_s: -5792.0,
            ejecta_geometry_k_m_s: -5623.0,
        };
        for rho in [1500.0, 2400.0, 3300.0] {
            let beta = 1.0 + 1.5e-3 * rho - 1.030;
            let (dv, var) = mb.delta_v_along_track(beta, 0.0, rho * 1.81e6, 0.0);
            assert!((dv + 2.70e-3).abs() < 0.01e-3, "rho {rho}: dv {dv}");
            assert_eq!(var, 0.0);
        }
    }

    #[test]
    fn variance_matches_finite_difference() {
        let mb = MomentumBalance {
            spacecraft_mass_kg: 500.0,
            u_along_track_m_s: -6000.0,
            ejecta_geometry_k_m_s: -5000.0,
        };
        let (beta, mass) = (3.0, 4e9);
        let h = 1e-4;
        let f = |b: f64, m: f64| mb.delta_v_along_track(b, 0.0, m, 0.0).0;
        let db = (f(beta + h, mass) - f(beta - h, mass)) / (2.0 * h);
        let dm = (f(beta, mass * (1.0 + h)) - f(beta, mass * (1.0 - h))) / (2.0 * h * mass);
        let (_, var) = mb.delta_v_along_track(beta, 0.04, mass, 1e16);
        let expect = db * db * 0.04 + dm * dm * 1e16;
        assert!((var - expect).abs() < 1e-6 * expect, "{var} vs {expect}");
    }
}
