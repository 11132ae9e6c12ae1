//! Materials library: named parameter sets selected at run time (miluphcuda-style), plus
//! materials written out in full in a scenario file.
//!
//! A material carries its equation of state and reference density and, for solids, optional
//! [`SolidParams`]: shear modulus, strength, P-α porosity and Weibull fracture parameters
//! (physics.md §4–§6). Artificial viscosity is a numerical setting and is kept apart by the
//! hydrodynamics core.

use crate::sph::eos::{Eos, EosError, IdealGas, Murnaghan, Tillotson};
use crate::sph::fracture::Weibull;
use crate::sph::fracture::grady_kipp::young_modulus_pa;
use crate::sph::porosity::{CrushCurve, PAlpha};
use crate::sph::strength::{
    Collins, DruckerPrager, LowDensityWeakening, ParameterError, StrengthModel, VonMises,
    YieldConvention, check_param,
};

/// Names accepted by [`Material::builtin`], in a stable order.
const BUILTIN_NAMES: &[&str] = &[
    "basalt",
    "aluminium",
    "basalt-murnaghan",
    "ideal-gas",
    "ideal-gas-monatomic",
    "regolith-matrix",
    "boulder-rock",
    "aluminium-projectile",
];

/// Basalt shear modulus G (Pa), physics.md §3 table (Benz & Asphaug 1999, **unverified**).
const BASALT_SHEAR_MODULUS_PA: f64 = 22.7e9;

/// Default grain density of the Dimorphos built-ins (kg/m³): the higher of the two values
/// Raducan et al. 2024 vary (3200 / 3500, their Table 1).
const DIMORPHOS_GRAIN_DENSITY_KGM3: f64 = 3500.0;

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
    /// A solid-physics parameter (shear modulus, strength, porosity, fracture, or a
    /// constructor argument) is invalid.
    #[error("material `{name}`: {source}")]
    InvalidSolid {
        /// Material name.
        name: String,
        /// What is wrong.
        #[source]
        source: ParameterError,
    },
}

/// Solid-body parameters of a material (all SI). Absent models are off: no `strength` means
/// a fluid (S = 0), no `porosity` a fully dense material, no `fracture` no tensile damage.
#[derive(Clone, Debug, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct SolidParams {
    /// Shear modulus G of the (matrix) solid (Pa).
    pub shear_modulus_pa: f64,
    /// Yield strength model (TOML table with a `type` key).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub strength: Option<StrengthModel>,
    /// P-α porosity of the matrix.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub porosity: Option<PAlpha>,
    /// Weibull flaws for Grady–Kipp tensile fracture.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fracture: Option<Weibull>,
    /// Damage D ∈ [0, 1] at the start (1 for an already fragmented granular matrix).
    #[serde(default)]
    pub initial_damage: f64,
    /// Low-density weakening of the strength model's cohesion (physics.md §5); absent: none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub low_density_weakening: Option<LowDensityWeakening>,
}

impl SolidParams {
    /// Checks every parameter of every model present.
    pub fn validate(&self) -> Result<(), ParameterError> {
        check_param(
            "solid",
            "shear_modulus_pa",
            self.shear_modulus_pa,
            "finite and >= 0",
            |v| v >= 0.0,
        )?;
        check_param(
            "solid",
            "initial_damage",
            self.initial_damage,
            "finite and in [0, 1]",
            |v| (0.0..=1.0).contains(&v),
        )?;
        if let Some(m) = &self.strength {
            m.validate()?;
        }
        if let Some(m) = &self.porosity {
            m.validate()?;
        }
        if let Some(m) = &self.fracture {
            m.validate()?;
        }
        if let Some(m) = &self.low_density_weakening {
            m.validate()?;
        }
        Ok(())
    }
}

/// A material: its equation of state and the density it is built at.
#[derive(Clone, Debug, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct Material {
    /// Name used in scenario files and outputs.
    pub name: String,
    /// Equation of state (TOML table with a `type` key).
    pub eos: Eos,
    /// Density at which the material is laid out at rest (for solids the EOS ρ0, so P = 0;
    /// for porous solids the bulk density ρ0/α0, where the matrix is at ρ0).
    pub reference_density_kgm3: f64,
    /// Solid-body parameters; absent for fluids and hydrodynamic runs.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub solid: Option<SolidParams>,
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
    /// - `regolith-matrix`: [`Material::regolith_matrix`] with porosity 0.40, Y0 = 1 Pa,
    ///   f = 0.55 and grain density 3500 kg/m³ (**choice**: near Raducan et al. 2024's best
    ///   match f = 0.55, Y0 < a few Pa, ρ_B ≈ 2200 kg/m³).
    /// - `boulder-rock`: [`Material::boulder_rock`] at grain density 3500 kg/m³.
    /// - `aluminium-projectile`: [`Material::aluminium_projectile`].
    pub fn builtin(name: &str) -> Result<Material, MaterialError> {
        let (eos, reference_density_kgm3) = match name {
            "regolith-matrix" => {
                return Material::regolith_matrix(0.40, 1.0, 0.55, DIMORPHOS_GRAIN_DENSITY_KGM3);
            }
            "boulder-rock" => return Material::boulder_rock(DIMORPHOS_GRAIN_DENSITY_KGM3),
            "aluminium-projectile" => return Ok(Material::aluminium_projectile()),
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
            solid: None,
        })
    }

    /// The solid-body parameters, if any.
    pub fn solid(&self) -> Option<&SolidParams> {
        self.solid.as_ref()
    }

    /// Bulk modulus K (Pa) at the reference state of the EOS: Tillotson A, Murnaghan K0;
    /// `None` for an ideal gas. Used for c_L, E_Y and the crack speed.
    pub fn bulk_modulus_pa(&self) -> Option<f64> {
        match &self.eos {
            Eos::Tillotson(t) => Some(t.a_pa),
            Eos::Murnaghan(m) => Some(m.k0_pa),
            Eos::IdealGas(_) => None,
        }
    }

    /// Granular matrix of a rubble pile (Dimorphos): fully damaged (D = 1) cohesive–frictional
    /// material with P-α porosity, parameterised by its macroporosity `porosity` ∈ [0, 1),
    /// cohesion Y0 `cohesion_pa` ≥ 0, friction coefficient f `friction` ≥ 0 and grain density
    /// `grain_density_kgm3` > 0 (physics.md §3–§5):
    ///
    /// - EOS: Tillotson basalt with ρ0 = grain density (physics.md §3 **choice**);
    /// - reference (bulk) density ρ_g(1 − φ), so the matrix starts at ρ0 and P = 0;
    /// - strength: √J2 ≤ min(Y0 + fP, Y_M), Y_M = 1 GPa (physics.md §5 matrix row);
    /// - porosity: quadratic crush curve, α0 = 1/(1 − φ), P_e = 1 kPa, P_s = 10 MPa (in the
    ///   physics.md §4 **choice** ranges 1–10 kPa and 1–100 MPa), c_e = 0.4√(A/ρ0) (range
    ///   0.3–0.5); no porosity model when φ = 0;
    /// - shear modulus of the basalt matrix 22.7 GPa (scaled by the P-α coupling).
    pub fn regolith_matrix(
        porosity: f64,
        cohesion_pa: f64,
        friction: f64,
        grain_density_kgm3: f64,
    ) -> Result<Material, MaterialError> {
        const NAME: &str = "regolith-matrix";
        let invalid = |source| MaterialError::InvalidSolid {
            name: NAME.to_owned(),
            source,
        };
        check_param(NAME, "porosity", porosity, "finite and in [0, 1)", |v| {
            (0.0..1.0).contains(&v)
        })
        .map_err(invalid)?;
        check_param(
            NAME,
            "grain_density_kgm3",
            grain_density_kgm3,
            "finite and > 0",
            |v| v > 0.0,
        )
        .map_err(invalid)?;
        let eos = Tillotson {
            rho0_kgm3: grain_density_kgm3,
            ..Tillotson::basalt()
        };
        let porosity_model = (porosity > 0.0).then(|| PAlpha {
            alpha0: 1.0 / (1.0 - porosity),
            elastic_limit_pa: 1e3,
            full_compaction_pa: 10e6,
            crush_curve: CrushCurve::Quadratic,
            porous_sound_speed_ms: 0.4 * (eos.a_pa / grain_density_kgm3).sqrt(),
        });
        let material = Material {
            name: NAME.to_owned(),
            eos: Eos::Tillotson(eos),
            reference_density_kgm3: grain_density_kgm3 * (1.0 - porosity),
            solid: Some(SolidParams {
                shear_modulus_pa: BASALT_SHEAR_MODULUS_PA,
                strength: Some(StrengthModel::DruckerPrager(DruckerPrager {
                    cohesion_pa,
                    friction,
                    yield_limit_pa: 1e9,
                    yield_convention: YieldConvention::SqrtJ2,
                })),
                porosity: porosity_model,
                fracture: None,
                initial_damage: 1.0,
                low_density_weakening: None,
            }),
        };
        material.validate()?;
        Ok(material)
    }

    /// Intact boulder rock, basalt-like with 10 % microporosity and ≈ 10 MPa tensile strength
    /// at boulder scale (Raducan et al. 2024, Table 1; physics.md §4–§6), at grain density
    /// `grain_density_kgm3`:
    ///
    /// - EOS: Tillotson basalt with ρ0 = grain density; bulk density 0.9ρ0;
    /// - porosity: quadratic, α0 = 1/0.9, P_e = 100 MPa, P_s = 1 GPa (physics.md §4 boulder
    ///   row, **choice**), c_e = ½√(A/ρ0) (physics.md's default);
    /// - strength: Collins with Y0 = 30 MPa, μ_i = 1.5, Y_M = 2.5 GPa, Y0_d = 0, μ_d = 0.6
    ///   (inside the physics.md §5 boulder ranges 10–100 MPa, 1.2–2.0, 1.5–3.5 GPa;
    ///   **choice, unverified**);
    /// - fracture: Weibull m = 16 (Nakamura et al. 2007; physics.md §6 finds m ≈ 16 matches
    ///   20 MPa at 2 cm and ≈ 10 MPa at boulder scale) with k calibrated so that a 2.5 m
    ///   diameter boulder has a static strength of 10 MPa with E_Y of basalt;
    /// - shear modulus 22.7 GPa (basalt).
    pub fn boulder_rock(grain_density_kgm3: f64) -> Result<Material, MaterialError> {
        const NAME: &str = "boulder-rock";
        check_param(
            NAME,
            "grain_density_kgm3",
            grain_density_kgm3,
            "finite and > 0",
            |v| v > 0.0,
        )
        .map_err(|source| MaterialError::InvalidSolid {
            name: NAME.to_owned(),
            source,
        })?;
        let eos = Tillotson {
            rho0_kgm3: grain_density_kgm3,
            ..Tillotson::basalt()
        };
        let boulder_volume_m3 = std::f64::consts::PI / 6.0 * 2.5f64.powi(3);
        let fracture = Weibull::calibrated(
            10e6,
            young_modulus_pa(eos.a_pa, BASALT_SHEAR_MODULUS_PA),
            boulder_volume_m3,
            16.0,
        );
        let material = Material {
            name: NAME.to_owned(),
            reference_density_kgm3: 0.9 * grain_density_kgm3,
            solid: Some(SolidParams {
                shear_modulus_pa: BASALT_SHEAR_MODULUS_PA,
                strength: Some(StrengthModel::Collins(Collins {
                    cohesion_intact_pa: 30e6,
                    friction_intact: 1.5,
                    yield_limit_pa: 2.5e9,
                    cohesion_damaged_pa: 0.0,
                    friction_damaged: 0.6,
                    yield_convention: YieldConvention::SqrtJ2,
                })),
                porosity: Some(PAlpha {
                    alpha0: 1.0 / 0.9,
                    elastic_limit_pa: 100e6,
                    full_compaction_pa: 1e9,
                    crush_curve: CrushCurve::Quadratic,
                    porous_sound_speed_ms: 0.5 * (eos.a_pa / grain_density_kgm3).sqrt(),
                }),
                fracture: Some(fracture),
                initial_damage: 0.0,
                low_density_weakening: None,
            }),
            eos: Eos::Tillotson(eos),
        };
        material.validate()?;
        Ok(material)
    }

    /// Aluminium projectile (the DART spacecraft is modelled as solid aluminium): Tillotson
    /// aluminium (Melosh 1989, physics.md §3), G = 26.5 GPa (physics.md §3, **unverified**),
    /// von Mises Y = 276 MPa (nominal yield of Al 6061-T6, a handbook value that is not in the
    /// reference material: **choice, unverified**); no porosity, no fracture.
    pub fn aluminium_projectile() -> Material {
        Material {
            name: "aluminium-projectile".to_owned(),
            eos: Eos::Tillotson(Tillotson::aluminium()),
            reference_density_kgm3: 2700.0,
            solid: Some(SolidParams {
                shear_modulus_pa: 26.5e9,
                strength: Some(StrengthModel::VonMises(VonMises {
                    yield_strength_pa: 276e6,
                })),
                porosity: None,
                fracture: None,
                initial_damage: 0.0,
                low_density_weakening: None,
            }),
        }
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
            })?;
        if let Some(solid) = &self.solid {
            solid
                .validate()
                .map_err(|source| MaterialError::InvalidSolid {
                    name: self.name.clone(),
                    source,
                })?;
        }
        Ok(())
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
            if let Some(pa) = m.solid().and_then(|s| s.porosity.as_ref()) {
                // Porous solids are laid out at ρ0/α0 with u = 0: matrix at ρ0, P = 0.
                let st = pa.update(pa.alpha0, m.reference_density_kgm3, 0.0, &m.eos);
                assert_eq!(st.alpha, pa.alpha0, "{name}");
                assert!(
                    st.pressure_pa.abs() < 1e-3,
                    "{name}: P = {}",
                    st.pressure_pa
                );
                assert!(
                    st.sound_speed_ms > 500.0,
                    "{name}: c = {}",
                    st.sound_speed_ms
                );
            } else if !matches!(m.eos, Eos::IdealGas(_)) {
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

    #[test]
    fn solid_builtins_match_their_sources() {
        let m = Material::builtin("regolith-matrix").unwrap();
        assert!((m.reference_density_kgm3 - 2100.0).abs() < 1e-9);
        let s = m.solid().unwrap();
        assert_eq!(s.initial_damage, 1.0);
        let pa = s.porosity.unwrap();
        assert!((pa.alpha0 - 1.0 / 0.6).abs() < 1e-12);
        // Drucker–Prager with Y0 = 1 Pa, f = 0.55: Y(1 kPa) = 551 Pa.
        let y = s.strength.as_ref().unwrap().yield_strength_pa(1e3, 1.0);
        assert!((y - 551.0).abs() < 1e-9);
        assert_eq!(m.bulk_modulus_pa(), Some(26.7e9));

        // Boulders: the calibrated flaws give 10 MPa at 2.5 m diameter.
        let b = Material::builtin("boulder-rock").unwrap();
        let w = b.solid().unwrap().fracture.unwrap();
        let ey = young_modulus_pa(26.7e9, 22.7e9);
        let v = std::f64::consts::PI / 6.0 * 2.5f64.powi(3);
        assert!((w.static_strength_pa(ey, v) / 10e6 - 1.0).abs() < 1e-12);
        assert_eq!(w.m, 16.0);
        assert!((w.k_per_m3 / 4.828e58 - 1.0).abs() < 1e-3, "{}", w.k_per_m3);
        assert!((b.reference_density_kgm3 - 3150.0).abs() < 1e-9);

        let a = Material::builtin("aluminium-projectile").unwrap();
        assert_eq!(a.solid().unwrap().shear_modulus_pa, 26.5e9);
        assert!(Material::builtin("basalt").unwrap().solid().is_none());
    }

    #[test]
    fn regolith_constructor_rejects_bad_arguments() {
        let err = Material::regolith_matrix(1.0, 0.0, 0.5, 3500.0)
            .unwrap_err()
            .to_string();
        assert!(err.contains("porosity"), "{err}");
        let err = Material::regolith_matrix(0.4, -1.0, 0.5, 3500.0)
            .unwrap_err()
            .to_string();
        assert!(err.contains("cohesion_pa"), "{err}");
        let err = Material::regolith_matrix(0.4, 10.0, 0.5, 0.0)
            .unwrap_err()
            .to_string();
        assert!(err.contains("grain_density_kgm3"), "{err}");
        // Dense matrix: no porosity model.
        let m = Material::regolith_matrix(0.0, 10.0, 0.5, 3200.0).unwrap();
        assert!(m.solid().unwrap().porosity.is_none());
    }

    #[test]
    fn solid_toml_round_trip_and_optional_table() {
        for name in ["regolith-matrix", "boulder-rock", "aluminium-projectile"] {
            let m = Material::builtin(name).unwrap();
            let text = toml::to_string(&m).unwrap();
            assert_eq!(toml::from_str::<Material>(&text).unwrap(), m, "{text}");
        }
        // A hand-written solid table; omitted models default to off.
        let text = "name = \"rock\"\nreference_density_kgm3 = 2700.0\n\
                    [eos]\ntype = \"murnaghan\"\nrho0_kgm3 = 2700.0\nk0_pa = 1e10\nn = 1.0\n\
                    [solid]\nshear_modulus_pa = 5e9\n\
                    [solid.strength]\ntype = \"von-mises\"\nyield_strength_pa = 1e8\n";
        let m: Material = toml::from_str(text).unwrap();
        let s = m.solid().unwrap();
        assert!(s.porosity.is_none() && s.fracture.is_none() && s.initial_damage == 0.0);
        m.validate().unwrap();
        let bad = text.replace("shear_modulus_pa = 5e9", "shear_modulus_pa = -5e9");
        let err = toml::from_str::<Material>(&bad)
            .unwrap()
            .validate()
            .unwrap_err();
        assert!(err.to_string().contains("shear_modulus_pa"), "{err}");
    }
}
