//! Pressure- and damage-dependent strength after Collins, Melosh & Ivanov (2004), as used in
//! Bern SPH (Jutzi 2015); physics.md §5.
//!
//! - intact (Lundborg 1967): Y_i = Y0 + μ_i P/(1 + μ_i P/(Y_M − Y0)) for P > 0, Y0 for P ≤ 0;
//! - damaged (Drucker–Prager/Coulomb): Y_d = Y0_d + μ_d P for P > 0, Y0_d + P for
//!   −Y0_d < P ≤ 0, 0 below;
//! - mixture: Y = (1 − D)Y_i + D·Y_d, capped at Y_i;
//! - tension release: if P < −Y0_d then P ← min((1 − D)P, −Y0_d).

use super::drucker_prager::cohesive_frictional_yield_pa;
use super::{ParameterError, YieldConvention, check_param};

/// Collins et al. (2004) strength parameters (physics.md §5 table: porous basalt Y0 = 100 kPa,
/// μ_i = 1.5, Y_M = 1.5 GPa, Y0_d = 0, μ_d = 0.8).
#[derive(Clone, Copy, Debug, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct Collins {
    /// Intact cohesion Y0 (Pa): intact strength at zero pressure.
    pub cohesion_intact_pa: f64,
    /// Intact internal friction μ_i (dimensionless), the initial slope dY_i/dP.
    pub friction_intact: f64,
    /// Von Mises limit Y_M (Pa) that the intact strength approaches at high pressure.
    pub yield_limit_pa: f64,
    /// Damaged cohesion Y0_d (Pa).
    pub cohesion_damaged_pa: f64,
    /// Damaged friction coefficient μ_d (dimensionless).
    pub friction_damaged: f64,
    /// Invariant compared with Y (default `sqrt-j2`).
    #[serde(default)]
    pub yield_convention: YieldConvention,
}

impl Collins {
    /// Intact (Lundborg) strength Y_i(P) (Pa).
    #[inline]
    pub fn intact_yield_pa(&self, pressure_pa: f64) -> f64 {
        let y0 = self.cohesion_intact_pa;
        if pressure_pa > 0.0 {
            let mp = self.friction_intact * pressure_pa;
            y0 + mp / (1.0 + mp / (self.yield_limit_pa - y0))
        } else {
            y0
        }
    }

    /// Damaged (Drucker–Prager) strength Y_d(P) (Pa), not yet capped.
    #[inline]
    pub fn damaged_yield_pa(&self, pressure_pa: f64) -> f64 {
        cohesive_frictional_yield_pa(self.cohesion_damaged_pa, self.friction_damaged, pressure_pa)
    }

    /// Yield strength Y(P, D) = min((1 − D)Y_i + D·Y_d, Y_i) (Pa); `damage` is clamped to [0, 1].
    #[inline]
    pub fn yield_strength_pa(&self, pressure_pa: f64, damage: f64) -> f64 {
        let d = damage.clamp(0.0, 1.0);
        let yi = self.intact_yield_pa(pressure_pa);
        let yd = self.damaged_yield_pa(pressure_pa);
        ((1.0 - d) * yi + d * yd).min(yi)
    }

    /// Tension release: a pressure below −Y0_d becomes min((1 − D)P, −Y0_d), so fully damaged
    /// material holds at most its cohesion in tension while intact material keeps its tension.
    #[inline]
    pub fn release_tension(&self, pressure_pa: f64, damage: f64) -> f64 {
        let y0d = self.cohesion_damaged_pa;
        if pressure_pa < -y0d {
            ((1.0 - damage.clamp(0.0, 1.0)) * pressure_pa).min(-y0d)
        } else {
            pressure_pa
        }
    }

    /// Checks every parameter.
    pub fn validate(&self) -> Result<(), ParameterError> {
        const M: &str = "collins";
        let nonneg = |v: f64| v >= 0.0;
        check_param(
            M,
            "cohesion_intact_pa",
            self.cohesion_intact_pa,
            "finite and >= 0",
            nonneg,
        )?;
        check_param(
            M,
            "friction_intact",
            self.friction_intact,
            "finite and >= 0",
            nonneg,
        )?;
        check_param(
            M,
            "yield_limit_pa",
            self.yield_limit_pa,
            "finite and > cohesion_intact_pa",
            |v| v > self.cohesion_intact_pa,
        )?;
        check_param(
            M,
            "cohesion_damaged_pa",
            self.cohesion_damaged_pa,
            "finite and >= 0",
            nonneg,
        )?;
        check_param(
            M,
            "friction_damaged",
            self.friction_damaged,
            "finite and >= 0",
            nonneg,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const BASALT: Collins = Collins {
        cohesion_intact_pa: 100e3,
        friction_intact: 1.5,
        yield_limit_pa: 1.5e9,
        cohesion_damaged_pa: 0.0,
        friction_damaged: 0.8,
        yield_convention: YieldConvention::SqrtJ2,
    };

    #[test]
    fn lundborg_limits_and_hand_value() {
        // P = 0 gives Y0, P → ∞ gives Y_M (validation.md §6: both to 1e-10).
        assert_eq!(BASALT.intact_yield_pa(0.0), 100e3);
        assert_eq!(BASALT.intact_yield_pa(-5e6), 100e3);
        let high = BASALT.intact_yield_pa(1e20);
        assert!((high / 1.5e9 - 1.0).abs() < 1e-10, "{high}");
        // P = 1 GPa: μP = 1.5e9, Y_M − Y0 = 1.4999e9: Y = 1e5 + 1.5e9/(1 + 1.5e9/1.4999e9).
        let y = BASALT.intact_yield_pa(1e9);
        let by_hand = 1e5 + 1.5e9 / (1.0 + 1.5e9 / 1.4999e9);
        assert!((y - by_hand).abs() < 1e-6, "{y}");
        assert!(BASALT.validate().is_ok());
    }

    #[test]
    fn damage_mixes_between_the_branches_and_never_exceeds_intact() {
        for p in [-1e6, -1e3, 0.0, 1e3, 1e6, 1e8, 1e9, 1e10, 1e12] {
            let yi = BASALT.intact_yield_pa(p);
            let yd = BASALT.damaged_yield_pa(p).min(yi);
            for k in 0..=10 {
                let d = k as f64 / 10.0;
                let y = BASALT.yield_strength_pa(p, d);
                assert!(y <= yi * (1.0 + 1e-15), "P={p} D={d}: {y} > {yi}");
                assert!(y >= yd * (1.0 - 1e-15), "P={p} D={d}: {y} < {yd}");
            }
            assert_eq!(BASALT.yield_strength_pa(p, 0.0), yi);
        }
        // Fully damaged at 10 MPa: Y_d = 0.8·1e7 = 8 MPa (below Y_i, so uncapped).
        assert!((BASALT.yield_strength_pa(1e7, 1.0) - 8e6).abs() < 1e-6);
        // At 100 GPa Y_d = 80 GPa > Y_i ≈ 1.5 GPa, so the cap applies.
        let p = 1e11;
        assert_eq!(BASALT.yield_strength_pa(p, 1.0), BASALT.intact_yield_pa(p));
        // Damaged tension branch with cohesion: Y0_d + P.
        let c = Collins {
            cohesion_damaged_pa: 50.0,
            ..BASALT
        };
        assert_eq!(c.damaged_yield_pa(-20.0), 30.0);
        assert_eq!(c.damaged_yield_pa(-80.0), 0.0);
    }

    #[test]
    fn tension_release() {
        let c = Collins {
            cohesion_damaged_pa: 50.0,
            ..BASALT
        };
        // Intact keeps its tension; fully damaged is limited to −Y0_d; in between scaled.
        assert_eq!(c.release_tension(-1e6, 0.0), -1e6);
        assert_eq!(c.release_tension(-1e6, 1.0), -50.0);
        assert_eq!(c.release_tension(-1e6, 0.25), -0.75e6);
        assert_eq!(c.release_tension(-30.0, 1.0), -30.0);
        assert_eq!(c.release_tension(1e6, 1.0), 1e6);
    }
}
