//! Late-stage fast integration (Raducan & Jutzi 2022; Jutzi et al. 2022; physics.md §8).
//!
//! After the shock has decayed, the crater flow is slow (≲ 1 m/s) but the Courant step is still
//! set by the kilometre-per-second sound speed. At the switch time t_s every material with a
//! solid EOS gets a soft linear law instead:
//! 1. the deviatoric stress is scaled by G_new/G_old (keeps the elastic strain);
//! 2. the EOS becomes P = K_new(ρ_s/ρ0 − 1) with no tension (`rho_limit` = 1, the published
//!    default; 0 keeps tension for the strength model to limit), i.e. a Murnaghan law
//!    with n = 1 and K_new = ρ0 c_new²; with P-α it acts on the matrix density αρ, giving the
//!    published porous form (K_new/α)(αρ/ρ0 − 1); u is still integrated but no longer enters P;
//! 3. the sound speed is √(K_new/ρ0) for solid and porous particles alike;
//! 4. G_new = 3K_new(1 − 2ν)/(2(1 + ν)) with the material's Poisson ratio ν (from K_old, G_old);
//! 5. strength parameters and gravity stay as they are; so does the artificial viscosity,
//!    unless the stage sets its own (`viscosity`, a numerical setting for the slow crater
//!    flow: it replaces the coefficients of the materials the stage changes, or of those
//!    named in `viscosity_materials`);
//! 6. compaction is frozen explicitly (a choice of physics.md §8): α keeps its value, unless
//!    `compaction = true` keeps the crush curve acting on the soft law's pressure.
//!
//! The switch is a change of the run's model tables plus the one-off stress scaling; on a
//! resume after t_s only the tables are switched again ([`LateStage::apply_tables`]).

use super::eos::{Eos, Murnaghan};
use super::integrator::{Simulation, SolverError};
use super::interactions::ViscosityParams;

/// `[late_stage]` of a scenario.
#[derive(Clone, Debug, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct LateStage {
    /// Switch time t_s after the start of the run (s).
    pub switch_time_s: f64,
    /// Reduced sound speed c_new (m/s); K_new = ρ0 c_new² per material.
    pub sound_speed_ms: f64,
    /// P = 0 where ρ_s/ρ0 < `rho_limit` (physics.md §8). 1, the published default, allows no
    /// tension after the switch; 0 keeps the tensile branch, so that tension is bounded only
    /// by each strength model's own tension limit (Drucker–Prager: −Y0; Collins: −Y0_d when
    /// damaged).
    #[serde(default = "no_tension")]
    pub rho_limit: f64,
    /// Keep P-α compaction on after the switch (the crush curve acting on the soft law's
    /// pressure). Off by default: α is frozen (physics.md §8, a choice). On is meant for a
    /// late stage that starts before the shock has been absorbed (the coarse DART preset starts
    /// at t = 0), where compaction is what dissipates the impact's energy in a porous target.
    #[serde(default)]
    pub compaction: bool,
    /// Artificial-viscosity coefficients from this switch on, for every material the stage
    /// changes (those with a solid EOS); `None` keeps each material's own (or an earlier
    /// stage's). Lets a run separate the viscosity's effect on the shock phase from its effect
    /// on the crater flow.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub viscosity: Option<ViscosityParams>,
    /// Names of the materials (`[materials.<name>]`) that `viscosity` applies to; `None` means
    /// every material the stage changes. Cutting the viscosity of a granular matrix's crater
    /// flow while intact boulders keep theirs: without it their elastic ringing grows
    /// (docs/validation.md §8, session 22).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub viscosity_materials: Option<Vec<String>>,
}

fn no_tension() -> f64 {
    1.0
}

/// Invalid late-stage settings.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LateStageError {
    /// A setting is out of range.
    #[error("late_stage.{key} = {value} is invalid: {requirement}")]
    Invalid {
        /// Key under `[late_stage]`.
        key: &'static str,
        /// Offending value.
        value: f64,
        /// What it must satisfy.
        requirement: &'static str,
    },
    /// `viscosity_materials` is unusable.
    #[error("late_stage.viscosity_materials {requirement}")]
    Names {
        /// What it must satisfy.
        requirement: &'static str,
    },
}

impl LateStage {
    /// Checks t_s ≥ 0, c_new > 0 (finite), 0 ≤ ρ_limit ≤ 1 and, when given, viscosity
    /// coefficients ≥ 0 (finite) and a non-empty `viscosity_materials` with a `viscosity`.
    /// The names themselves are checked against the scenario's materials by the scenario.
    pub fn validate(&self) -> Result<(), LateStageError> {
        if !(self.switch_time_s.is_finite() && self.switch_time_s >= 0.0) {
            return Err(LateStageError::Invalid {
                key: "switch_time_s",
                value: self.switch_time_s,
                requirement: "must be finite and >= 0",
            });
        }
        if !(self.sound_speed_ms.is_finite() && self.sound_speed_ms > 0.0) {
            return Err(LateStageError::Invalid {
                key: "sound_speed_ms",
                value: self.sound_speed_ms,
                requirement: "must be finite and > 0",
            });
        }
        if !(0.0..=1.0).contains(&self.rho_limit) {
            return Err(LateStageError::Invalid {
                key: "rho_limit",
                value: self.rho_limit,
                requirement: "must be in [0, 1]",
            });
        }
        if let Some(names) = &self.viscosity_materials {
            if self.viscosity.is_none() {
                return Err(LateStageError::Names {
                    requirement: "needs `viscosity`, the coefficients it applies",
                });
            }
            if names.is_empty() {
                return Err(LateStageError::Names {
                    requirement: "must name at least one material",
                });
            }
        }
        if let Some(v) = &self.viscosity {
            for (key, value) in [("viscosity.alpha", v.alpha), ("viscosity.beta", v.beta)] {
                if !(value.is_finite() && value >= 0.0) {
                    return Err(LateStageError::Invalid {
                        key,
                        value,
                        requirement: "must be finite and >= 0",
                    });
                }
            }
        }
        Ok(())
    }

    /// Reference density and bulk modulus of a solid EOS (`None` for a gas).
    /// Whether a stage replaces this EOS (and so the material's viscosity): every solid law
    /// does, an ideal gas does not.
    pub fn changes(eos: &Eos) -> bool {
        Self::solid_eos(eos).is_some()
    }

    fn solid_eos(eos: &Eos) -> Option<(f64, f64)> {
        match eos {
            Eos::Tillotson(t) => Some((t.rho0_kgm3, t.a_pa)),
            Eos::Murnaghan(m) => Some((m.rho0_kgm3, m.k0_pa)),
            Eos::IdealGas(_) => None,
        }
    }

    /// Switches the model tables of `sim` to the late-stage forms and returns, per material,
    /// the factor G_new/G_old (1 for materials left unchanged). A later switch acts on the
    /// tables of the earlier one (K_old is then the earlier K_new), so the stages of a run are
    /// applied in order, each once.
    pub fn apply_tables(&self, sim: &mut Simulation) -> Vec<f64> {
        let c2 = self.sound_speed_ms * self.sound_speed_ms;
        let mut factors = vec![1.0; sim.materials.len()];
        for (m, mat) in sim.materials.iter_mut().enumerate() {
            let Some((rho0, k_old)) = Self::solid_eos(&mat.eos) else {
                continue;
            };
            let k_new = rho0 * c2;
            mat.eos = Eos::Murnaghan(Murnaghan {
                rho0_kgm3: rho0,
                k0_pa: k_new,
                n: 1.0,
                rho_limit: self.rho_limit,
            });
            if let Some(v) = self.viscosity
                && self
                    .viscosity_materials
                    .as_ref()
                    .is_none_or(|names| names.contains(&mat.name))
            {
                mat.viscosity = v;
            }
            if let Some(Some(solid)) = sim.solids.get_mut(m)
                && solid.shear_modulus_pa > 0.0
            {
                let g_old = solid.shear_modulus_pa;
                let nu = (3.0 * k_old - 2.0 * g_old) / (2.0 * (3.0 * k_old + g_old));
                let g_new = 3.0 * k_new * (1.0 - 2.0 * nu) / (2.0 * (1.0 + nu));
                solid.shear_modulus_pa = g_new;
                factors[m] = g_new / g_old;
            }
            if let Some(Some(pa)) = sim.porosity.get_mut(m) {
                if !self.compaction {
                    // α_crush = α0 for every finite P: α = min(α_old, α0) = α_old (frozen).
                    pa.elastic_limit_pa = f64::INFINITY;
                    pa.full_compaction_pa = f64::INFINITY;
                }
                // The interpolated porous speed then returns the matrix value √(K_new/ρ0).
                pa.porous_sound_speed_ms = self.sound_speed_ms;
            }
        }
        factors
    }

    /// The switch itself at the current state of `sim`: tables, the stress scaling, and the
    /// derivatives re-evaluated with the new models.
    pub fn switch(&self, sim: &mut Simulation) -> Result<(), SolverError> {
        let factors = self.apply_tables(sim);
        if sim.has_strength() {
            let mut s = sim.particles.deviatoric_stress();
            for (si, &m) in s.iter_mut().zip(&sim.particles.material) {
                let f = factors[m as usize];
                for row in si.iter_mut() {
                    for v in row.iter_mut() {
                        *v *= f;
                    }
                }
            }
            sim.particles.set_deviatoric_stress(&s);
        }
        sim.update_eos();
        sim.refresh()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sph::derivatives::{DensityMode, RhsConfig};
    use crate::sph::eos::{EquationOfState, Tillotson};
    use crate::sph::integrator::{SolverConfig, TimeStepConfig};
    use crate::sph::kernel::{Kernel, KernelKind};
    use crate::sph::material_table::SphMaterial;
    use crate::sph::particles::Particles;

    #[test]
    fn validation_names_the_key() {
        let cases = [
            (-1.0, 10.0, 1.0, "switch_time_s"),
            (1.0, 0.0, 1.0, "sound_speed_ms"),
            (1.0, 10.0, 1.5, "rho_limit"),
        ];
        for (switch_time_s, sound_speed_ms, rho_limit, key) in cases {
            let bad = LateStage {
                switch_time_s,
                sound_speed_ms,
                rho_limit,
                compaction: false,
                viscosity: None,
                viscosity_materials: None,
            };
            let e = bad.validate().unwrap_err().to_string();
            assert!(e.contains(key), "{e}");
        }
        for (alpha, beta, key) in [
            (-0.5, 1.0, "viscosity.alpha"),
            (1.0, f64::NAN, "viscosity.beta"),
        ] {
            let bad = LateStage {
                switch_time_s: 1.0,
                sound_speed_ms: 10.0,
                rho_limit: 1.0,
                compaction: false,
                viscosity: Some(ViscosityParams {
                    alpha,
                    beta,
                    balsara: false,
                }),
                viscosity_materials: None,
            };
            let e = bad.validate().unwrap_err().to_string();
            assert!(e.contains(key), "{e}");
        }
        let names_without_viscosity = LateStage {
            switch_time_s: 1.0,
            sound_speed_ms: 10.0,
            rho_limit: 1.0,
            compaction: false,
            viscosity: None,
            viscosity_materials: Some(vec!["matrix".into()]),
        };
        let e = names_without_viscosity.validate().unwrap_err().to_string();
        assert!(
            e.contains("viscosity_materials") && e.contains("needs `viscosity`"),
            "{e}"
        );
        let no_names = LateStage {
            viscosity: Some(ViscosityParams::default()),
            viscosity_materials: Some(vec![]),
            ..names_without_viscosity
        };
        let e = no_names.validate().unwrap_err().to_string();
        assert!(e.contains("at least one material"), "{e}");
    }

    fn rock_sim() -> Simulation {
        let mut p = Particles::default();
        for i in 0..8 {
            let x = [(i % 2) as f64, ((i / 2) % 2) as f64, (i / 4) as f64];
            p.push(x, [0.0; 3], 2700.0, 2700.0 * 1.001, 0.0, 1.3, 0);
        }
        let mat = SphMaterial {
            name: "rock".into(),
            eos: Eos::Tillotson(Tillotson::basalt()),
            viscosity: Default::default(),
        };
        let config = SolverConfig {
            rhs: RhsConfig {
                kernel: Kernel::new(KernelKind::CubicSpline, 3),
                density_mode: DensityMode::Continuity,
                max_neighbours: 64,
                interfaces: Default::default(),
            },
            time_step: TimeStepConfig::default(),
            h_factor: 1.3,
            h_min_m: 0.1,
            h_max_m: 10.0,
            neighbour_skin: crate::sph::integrator::DEFAULT_NEIGHBOUR_SKIN,
        };
        Simulation::new(p, vec![mat], config).unwrap()
    }

    #[test]
    fn switch_gives_the_linear_law_without_tension() {
        let mut sim = rock_sim();
        let ls = LateStage {
            switch_time_s: 0.0,
            sound_speed_ms: 17.0,
            rho_limit: 1.0,
            compaction: false,
            viscosity: None,
            viscosity_materials: None,
        };
        ls.switch(&mut sim).unwrap();
        let rho0 = Tillotson::basalt().rho0_kgm3;
        let eos = &sim.materials[0].eos;
        let k = rho0 * 17.0 * 17.0;
        let (pr, c) = eos.pressure_sound_speed(1.01 * rho0, 1e6);
        assert!((pr - k * 0.01).abs() < 1e-9 * k, "{pr}");
        assert!((c - 17.0).abs() < 1e-12);
        // No tension after the switch.
        assert_eq!(eos.pressure_sound_speed(0.99 * rho0, 0.0).0, 0.0);
        assert!(
            sim.particles
                .sound_speed_ms
                .iter()
                .all(|&c| (c - 17.0).abs() < 1e-12)
        );
    }

    #[test]
    fn compaction_is_frozen_unless_asked_for() {
        use crate::sph::porosity::{CrushCurve, PAlpha};
        let pa = PAlpha {
            alpha0: 1.8,
            elastic_limit_pa: 1e3,
            full_compaction_pa: 1e7,
            crush_curve: CrushCurve::Quadratic,
            porous_sound_speed_ms: 1000.0,
        };
        for compaction in [false, true] {
            let mut sim = rock_sim();
            sim.porosity = vec![Some(pa)];
            let ls = LateStage {
                switch_time_s: 0.0,
                sound_speed_ms: 30.0,
                rho_limit: 0.0,
                compaction,
                viscosity: None,
                viscosity_materials: None,
            };
            ls.apply_tables(&mut sim);
            let after = sim.porosity[0].unwrap();
            assert_eq!(after.porous_sound_speed_ms, 30.0);
            if compaction {
                assert_eq!(after.elastic_limit_pa, 1e3);
                assert_eq!(after.full_compaction_pa, 1e7);
            } else {
                assert!(after.elastic_limit_pa.is_infinite());
                assert!(after.full_compaction_pa.is_infinite());
            }
            // rho_limit = 0 keeps the tensile branch.
            let rho0 = Tillotson::basalt().rho0_kgm3;
            let p = sim.materials[0]
                .eos
                .pressure_sound_speed(0.99 * rho0, 0.0)
                .0;
            assert!(p < 0.0, "{p}");
        }
    }

    #[test]
    fn stage_viscosity_replaces_the_solid_materials_coefficients_only() {
        use crate::sph::eos::IdealGas;
        let mut sim = rock_sim();
        let gas = SphMaterial {
            name: "gas".into(),
            eos: Eos::IdealGas(IdealGas { gamma: 1.4 }),
            viscosity: Default::default(),
        };
        sim.materials.push(gas);
        sim.solids.push(None);
        sim.porosity.push(None);
        let soft = ViscosityParams {
            alpha: 0.5,
            beta: 1.0,
            balsara: true,
        };
        let mut ls = LateStage {
            switch_time_s: 0.0,
            sound_speed_ms: 30.0,
            rho_limit: 1.0,
            compaction: false,
            viscosity: None,
            viscosity_materials: None,
        };
        // Without its own coefficients a stage keeps the materials'.
        ls.apply_tables(&mut sim);
        assert_eq!(sim.materials[0].viscosity, ViscosityParams::default());
        ls.viscosity = Some(soft);
        ls.apply_tables(&mut sim);
        assert_eq!(sim.materials[0].viscosity, soft);
        assert_eq!(sim.materials[1].viscosity, ViscosityParams::default());
        // With `viscosity_materials` a second solid gets the soft law but keeps its viscosity.
        let mut sim = rock_sim();
        let boulder = SphMaterial {
            name: "boulder".into(),
            ..sim.materials[0].clone()
        };
        sim.materials.push(boulder);
        sim.solids.push(None);
        sim.porosity.push(None);
        ls.viscosity_materials = Some(vec!["rock".into()]);
        ls.apply_tables(&mut sim);
        assert_eq!(sim.materials[0].viscosity, soft);
        assert_eq!(sim.materials[1].viscosity, ViscosityParams::default());
        assert!(matches!(sim.materials[1].eos, Eos::Murnaghan(_)));
    }
}
