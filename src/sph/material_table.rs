//! The run's material table: what the solver needs to know about each material index.

use super::eos::{Eos, EquationOfState};
use super::fracture::Weibull;
use super::interactions::ViscosityParams;
use super::material::SolidParams;
use super::strength::{LowDensityWeakening, StrengthModel};
use std::borrow::Cow;

/// One entry of the run's material table (particles refer to it by index).
#[derive(Clone, Debug, PartialEq)]
pub struct SphMaterial {
    /// Name as written in the scenario (`[materials.<name>]`), used in snapshots.
    pub name: String,
    /// Equation of state.
    pub eos: Eos,
    /// Artificial-viscosity coefficients.
    pub viscosity: ViscosityParams,
}

impl SphMaterial {
    /// Pressure (Pa) and sound speed (m/s) at density ρ and specific energy u.
    #[inline]
    pub fn pressure_sound_speed(&self, density_kgm3: f64, energy_jkg: f64) -> (f64, f64) {
        self.eos.pressure_sound_speed(density_kgm3, energy_jkg)
    }
}

/// Strength of one material of the run (physics.md §1, §5): present only for materials whose
/// scenario material has `solid` parameters with a `strength` model. Materials without it are
/// fluids (S = 0).
#[derive(Clone, Debug, PartialEq)]
pub struct SolidMaterial {
    /// Shear modulus G (Pa) of the Hooke rate dS/dt = 2G·dev ε̇ + Jaumann terms.
    pub shear_modulus_pa: f64,
    /// Yield strength model and its treatment of tension.
    pub strength: StrengthModel,
    /// Damage D ∈ [0, 1] entering Y(P, D): the material's initial damage. In a run with
    /// fracture each particle's D is the model field
    /// [`DAMAGE_FIELD`](super::fracture::damage::DAMAGE_FIELD), which starts here.
    pub damage: f64,
    /// Grady–Kipp tensile fracture (Weibull flaws); `None`: D stays at `damage`.
    pub fracture: Option<Weibull>,
    /// Low-density weakening of the cohesion; `None`: the strength does not depend on ρ.
    pub weakening: Option<Weakening>,
}

/// The low-density weakening of one material with the reference density its η is taken
/// against ([`crate::sph::strength::low_density`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Weakening {
    /// The curve w(η).
    pub curve: LowDensityWeakening,
    /// ρ_s0, the EOS reference density of the material's matrix (kg/m³), as built (before any
    /// late-stage law replaces the EOS).
    pub matrix_reference_density_kgm3: f64,
}

/// A material asks for low-density weakening but its EOS has no reference density.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error(
    "low_density_weakening needs a solid EOS with a reference density ρ0 (an ideal gas has none)"
)]
pub struct NoReferenceDensity;

impl SolidMaterial {
    /// The strength part of a material's solid parameters (`None` without a strength model),
    /// with `eos` the material's EOS as built (its ρ0 is the weakening's reference).
    pub fn from_params(
        solid: &SolidParams,
        eos: &Eos,
    ) -> Result<Option<SolidMaterial>, NoReferenceDensity> {
        let Some(strength) = &solid.strength else {
            return Ok(None);
        };
        let weakening = solid
            .low_density_weakening
            .map(|curve| {
                Ok(Weakening {
                    curve,
                    matrix_reference_density_kgm3: eos
                        .reference_density_kgm3()
                        .ok_or(NoReferenceDensity)?,
                })
            })
            .transpose()?;
        Ok(Some(SolidMaterial {
            shear_modulus_pa: solid.shear_modulus_pa,
            strength: strength.clone(),
            damage: solid.initial_damage,
            fracture: solid.fracture,
            weakening,
        }))
    }

    /// The strength model at bulk density `density_kgm3` and distension `distension` (1 for a
    /// dense material): the cohesion scaled by w(αρ/ρ_s0) when the material has low-density
    /// weakening, else the model itself.
    #[inline]
    pub fn strength_at(&self, density_kgm3: f64, distension: f64) -> Cow<'_, StrengthModel> {
        match &self.weakening {
            Some(w) => {
                let eta = distension * density_kgm3 / w.matrix_reference_density_kgm3;
                Cow::Owned(self.strength.with_cohesion_scaled(w.curve.factor(eta)))
            }
            None => Cow::Borrowed(&self.strength),
        }
    }
}
