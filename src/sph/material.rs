//! Materials library: named parameter sets selected at run time (miluphcuda-style), plus
//! materials written out in full in a scenario file.
//!
//! A material currently carries its equation of state and reference density; strength,
//! porosity and fracture parameters join it as those models are added. Artificial viscosity
//! is a numerical setting and is kept apart by the hydrodynamics core.

use crate::sph::eos::{Eos, EosError, IdealGas, Murnaghan, Tillotson};

/// Names accepted by [`Material::builtin`], in a stable order.
const BUILTIN_NAMES: &[&str] = &[
    "basalt",
    "aluminium",
    "basalt-murnaghan",
    "ideal-gas",
    "ideal-gas-monatomic",
];

/// A material could not be looked up or has invalid parameters.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MaterialError {
    /// No built-in material has this name.
    #[error("unknown material `{name}`; available built-in materials: {available}")]
    UnknownMaterial {
        /// The name that was asked for.
        name: String,
        /// Comma-separated list of the built-in names.
        available: String,
    },
    /// The reference density is not finite and positive.
    #[error("material `{name}`: reference_density_kgm3 = {value} must be finite and > 0")]
    InvalidReferenceDensity {
        /// Material name.
        name: String,
        /// Offending value.
        value: f64,
    },
    /// An EOS parameter is invalid.
    #[error("material `{name}`: {source}")]
    InvalidEos {
        /// Material name.
        name: String,
        /// What is wrong with the EOS.
        #[source]
        source: EosError,
    },
}

/// A material: its equation of state and the density it is built at.
#[derive(Clone, Debug, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct Material {
    /// Name used in scenario files and outputs.
    pub name: String,
    /// Equation of state (TOML table with a `type` key).
    pub eos: Eos,
    /// Density at which the material is laid out at rest (for solids the EOS ρ0, so P = 0).
    pub reference_density_kgm3: f64,
}

impl Material {
    /// Names of the built-in materials.
    pub fn builtin_names() -> &'static [&'static str] {
        BUILTIN_NAMES
    }

    /// The built-in material called `name`.
    ///
    /// - `basalt`, `aluminium`: Tillotson sets of physics.md §3 (Benz & Asphaug 1999; Melosh
    ///   1989; both quoted from a public material library, **unverified**).
    /// - `basalt-murnaghan`: Murnaghan with ρ0 = 2860 kg/m³ and n = 5.5 (physics.md §3); K0 is
    ///   the basalt bulk modulus 26.7 GPa of the same table (**choice**: physics.md pairs no K0
    ///   with this ρ0, n).
    /// - `ideal-gas` (γ = 1.4) and `ideal-gas-monatomic` (γ = 5/3): for the hydrodynamics
    ///   validation problems, whose reference density is 1 (they are non-dimensional).
    pub fn builtin(name: &str) -> Result<Material, MaterialError> {
        let (eos, reference_density_kgm3) = match name {
            "basalt" => (Eos::Tillotson(Tillotson::basalt()), 2700.0),
            "aluminium" => (Eos::Tillotson(Tillotson::aluminium()), 2700.0),
            "basalt-murnaghan" => (
                Eos::Murnaghan(Murnaghan {
                    rho0_kgm3: 2860.0,
                    k0_pa: 26.7e9,
                    n: 5.5,
                    rho_limit: 0.0,
                }),
                2860.0,
            ),
            "ideal-gas" => (Eos::IdealGas(IdealGas { gamma: 1.4 }), 1.0),
            "ideal-gas-monatomic" => (Eos::IdealGas(IdealGas { gamma: 5.0 / 3.0 }), 1.0),
            _ => {
                return Err(MaterialError::UnknownMaterial {
                    name: name.to_owned(),
                    available: BUILTIN_NAMES.join(", "),
                });
            }
        };
        Ok(Material {
            name: name.to_owned(),
            eos,
            reference_density_kgm3,
        })
    }

    /// Checks the reference density and every EOS parameter.
    pub fn validate(&self) -> Result<(), MaterialError> {
        let rho = self.reference_density_kgm3;
        if !(rho.is_finite() && rho > 0.0) {
            return Err(MaterialError::InvalidReferenceDensity {
                name: self.name.clone(),
                value: rho,
            });
        }
        self.eos
            .validate()
            .map_err(|source| MaterialError::InvalidEos {
                name: self.name.clone(),
                source,
            })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sph::eos::EquationOfState;

    #[test]
    fn every_builtin_is_valid_and_at_rest() {
        for name in Material::builtin_names() {
            let m = Material::builtin(name).unwrap();
            assert_eq!(m.name, *name);
            m.validate().unwrap();
            if !matches!(m.eos, Eos::IdealGas(_)) {
                // Solids are laid out at ρ0 with u = 0, i.e. at zero pressure.
                let (p, c) = m.eos.pressure_sound_speed(m.reference_density_kgm3, 0.0);
                assert_eq!(p, 0.0, "{name}");
                assert!(c > 1000.0, "{name}: c = {c}");
            }
        }
    }

    #[test]
    fn unknown_name_lists_the_available_ones() {
        let err = Material::builtin("granite").unwrap_err().to_string();
        assert!(err.contains("`granite`"), "{err}");
        for name in Material::builtin_names() {
            assert!(err.contains(name), "{err}");
        }
    }

    #[test]
    fn toml_round_trip_and_unknown_key() {
        let m = Material::builtin("aluminium").unwrap();
        let text = toml::to_string(&m).unwrap();
        assert!(text.contains("type = \"tillotson\""), "{text}");
        assert_eq!(toml::from_str::<Material>(&text).unwrap(), m);
        let bad = "name = \"gas\"\nreference_density_kgm3 = 1.0\ncolour = \"red\"\n\
                   [eos]\ntype = \"ideal-gas\"\ngamma = 1.4\n";
        let err = toml::from_str::<Material>(bad).unwrap_err().to_string();
        assert!(err.contains("colour"), "{err}");
    }

    #[test]
    fn validate_reports_material_and_key() {
        let mut m = Material::builtin("basalt").unwrap();
        m.reference_density_kgm3 = -1.0;
        assert!(matches!(
            m.validate(),
            Err(MaterialError::InvalidReferenceDensity { .. })
        ));
        m.reference_density_kgm3 = 2700.0;
        if let Eos::Tillotson(t) = &mut m.eos {
            t.ecv_jkg = 1.0;
        }
        let err = m.validate().unwrap_err().to_string();
        assert!(err.contains("basalt") && err.contains("ecv_jkg"), "{err}");
    }
}
