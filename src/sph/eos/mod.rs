//! Equations of state: pressure and sound speed from density and specific internal energy.
//!
//! Each model lives in its own file; [`Eos`] is the run-time selectable union that scenario and
//! material files deserialise into (`type = "ideal-gas" | "tillotson" | "murnaghan"`).

mod ideal_gas;
mod murnaghan;
mod tillotson;

pub use ideal_gas::IdealGas;
pub use murnaghan::Murnaghan;
pub use tillotson::Tillotson;

/// Pressure and sound speed from density and specific internal energy.
pub trait EquationOfState {
    /// Returns `(pressure_pa, sound_speed_ms)` for density `density_kgm3` and specific internal
    /// energy `specific_energy_jkg`. Pressure is positive in compression; the sound speed is a
    /// speed (m/s), never its square, and never negative.
    fn pressure_sound_speed(&self, density_kgm3: f64, specific_energy_jkg: f64) -> (f64, f64);
}

/// A parameter of an equation of state that is outside its physical range.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EosError {
    /// A parameter is non-finite or outside the allowed interval.
    #[error("{model} parameter `{key}` = {value} is invalid: {requirement}")]
    InvalidParameter {
        /// EOS model name as written in TOML (`type`).
        model: &'static str,
        /// Parameter key as written in TOML.
        key: &'static str,
        /// Offending value.
        value: f64,
        /// What the value must satisfy.
        requirement: &'static str,
    },
}

/// Checks `value` with `ok` and builds the matching [`EosError`] otherwise; `ok` is only called
/// on finite values, so a NaN or infinity is always rejected.
pub(crate) fn check(
    model: &'static str,
    key: &'static str,
    value: f64,
    requirement: &'static str,
    ok: impl Fn(f64) -> bool,
) -> Result<(), EosError> {
    if value.is_finite() && ok(value) {
        Ok(())
    } else {
        Err(EosError::InvalidParameter {
            model,
            key,
            value,
            requirement,
        })
    }
}

/// Any of the supported equations of state, selected at run time by the `type` key.
#[derive(Clone, Debug, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(tag = "type", rename_all = "kebab-case", deny_unknown_fields)]
pub enum Eos {
    /// Ideal gas, `P = (γ − 1)ρe`.
    IdealGas(IdealGas),
    /// Tillotson (1962) solid EOS with compressed, expanded and partial-vaporisation branches.
    Tillotson(Tillotson),
    /// Murnaghan isentrope, `P = (K0/n)[(ρ/ρ0)^n − 1]` (n = 1 is the linear late-stage law).
    Murnaghan(Murnaghan),
}

impl Eos {
    /// Checks every parameter of the selected model (finite, in its physical range).
    pub fn validate(&self) -> Result<(), EosError> {
        match self {
            Eos::IdealGas(m) => m.validate(),
            Eos::Tillotson(m) => m.validate(),
            Eos::Murnaghan(m) => m.validate(),
        }
    }
}

impl Eos {
    /// The reference (zero-pressure) density ρ0 of a solid law; `None` for a gas.
    pub fn reference_density_kgm3(&self) -> Option<f64> {
        match self {
            Eos::Tillotson(m) => Some(m.rho0_kgm3),
            Eos::Murnaghan(m) => Some(m.rho0_kgm3),
            Eos::IdealGas(_) => None,
        }
    }

    /// False for laws in which u does not enter P (Murnaghan, the late-stage law): the
    /// time-step control then ignores the energy change.
    pub fn depends_on_internal_energy(&self) -> bool {
        !matches!(self, Eos::Murnaghan(_))
    }
}

impl EquationOfState for Eos {
    fn pressure_sound_speed(&self, density_kgm3: f64, specific_energy_jkg: f64) -> (f64, f64) {
        match self {
            Eos::IdealGas(m) => m.pressure_sound_speed(density_kgm3, specific_energy_jkg),
            Eos::Tillotson(m) => m.pressure_sound_speed(density_kgm3, specific_energy_jkg),
            Eos::Murnaghan(m) => m.pressure_sound_speed(density_kgm3, specific_energy_jkg),
        }
    }
}

#[cfg(test)]
pub(crate) mod test_util {
    /// Sound speed from central finite differences of `p(ρ, e)`:
    /// c² = ∂P/∂ρ|_e + (P/ρ²) ∂P/∂e|_ρ.
    pub fn fd_sound_speed(p: impl Fn(f64, f64) -> f64, rho: f64, e: f64) -> f64 {
        let dr = rho * 1e-6;
        let de = e.abs().max(1.0) * 1e-6;
        let dp_drho = (p(rho + dr, e) - p(rho - dr, e)) / (2.0 * dr);
        let dp_de = (p(rho, e + de) - p(rho, e - de)) / (2.0 * de);
        (dp_drho + p(rho, e) / (rho * rho) * dp_de).sqrt()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn toml_round_trip_every_variant() {
        let cases = [
            Eos::IdealGas(IdealGas { gamma: 1.4 }),
            Eos::Tillotson(Tillotson::basalt()),
            Eos::Murnaghan(Murnaghan {
                rho0_kgm3: 2860.0,
                k0_pa: 26.7e9,
                n: 5.5,
                rho_limit: 0.0,
            }),
        ];
        for eos in cases {
            let text = toml::to_string(&eos).unwrap();
            let back: Eos = toml::from_str(&text).unwrap();
            assert_eq!(back, eos, "round trip through\n{text}");
        }
    }

    #[test]
    fn toml_tagged_input_parses() {
        let eos: Eos =
            toml::from_str("type = \"ideal-gas\"\ngamma = 1.6666666666666667\n").unwrap();
        assert_eq!(eos, Eos::IdealGas(IdealGas { gamma: 5.0 / 3.0 }));

        let text = r#"
            type = "tillotson"
            rho0_kgm3 = 2700.0
            a_pa = 26.7e9
            b_pa = 26.7e9
            e0_jkg = 487e6
            eiv_jkg = 4.72e6
            ecv_jkg = 18.2e6
            small_a = 0.5
            small_b = 1.5
            alpha = 5.0
            beta = 5.0
            c_min_ms = 30.0
        "#;
        let eos: Eos = toml::from_str(text).unwrap();
        // rho_limit falls back to the documented default 0.9.
        assert_eq!(eos, Eos::Tillotson(Tillotson::basalt()));

        let eos: Eos =
            toml::from_str("type = \"murnaghan\"\nrho0_kgm3 = 2860.0\nk0_pa = 2.67e10\nn = 5.5\n")
                .unwrap();
        assert!(matches!(eos, Eos::Murnaghan(m) if m.n == 5.5 && m.rho_limit == 0.0));
    }

    #[test]
    fn toml_unknown_key_and_type_rejected() {
        let err = toml::from_str::<Eos>("type = \"ideal-gas\"\ngamma = 1.4\ngama = 1.4\n")
            .unwrap_err()
            .to_string();
        assert!(err.contains("gama"), "{err}");
        let err = toml::from_str::<Eos>("type = \"stiffened-gas\"\ngamma = 1.4\n")
            .unwrap_err()
            .to_string();
        assert!(err.contains("stiffened-gas"), "{err}");
        assert!(toml::from_str::<Eos>("gamma = 1.4\n").is_err());
    }

    #[test]
    fn validate_names_the_bad_key() {
        let err = Eos::IdealGas(IdealGas { gamma: 1.0 })
            .validate()
            .unwrap_err();
        assert!(err.to_string().contains("`gamma` = 1"), "{err}");
        let mut t = Tillotson::basalt();
        t.e0_jkg = f64::NAN;
        let err = Eos::Tillotson(t).validate().unwrap_err();
        assert!(err.to_string().contains("e0_jkg"), "{err}");
        assert!(Eos::Tillotson(Tillotson::aluminium()).validate().is_ok());
    }
}
