//! The run's material table: what the solver needs to know about each material index.

use super::eos::{Eos, EquationOfState};
use super::interactions::ViscosityParams;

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
