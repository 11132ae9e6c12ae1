//! The run's material table: what the solver needs to know about each material index.

use super::eos::{Eos, EquationOfState};
use super::fracture::Weibull;
use super::interactions::ViscosityParams;
use super::material::SolidParams;
use super::strength::StrengthModel;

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
}

impl SolidMaterial {
    /// The strength part of a material's solid parameters (`None` without a strength model).
    pub fn from_params(solid: &SolidParams) -> Option<SolidMaterial> {
        solid.strength.as_ref().map(|strength| SolidMaterial {
            shear_modulus_pa: solid.shear_modulus_pa,
            strength: strength.clone(),
            damage: solid.initial_damage,
            fracture: solid.fracture,
        })
    }
}
