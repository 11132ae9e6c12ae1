//! Tensile damage of a run (Grady–Kipp / Benz & Asphaug 1994, 1995; physics.md §6): the flaws
//! of every particle of a fracturing material, and the growth of its damage D.
//!
//! - D is the model field [`DAMAGE_FIELD`], so snapshots and checkpoints carry it. It starts
//!   at the material's `initial_damage` (a given field, e.g. from a particle file or a
//!   checkpoint, is kept), and the strength models read it: the tension limit of P and the
//!   yield strength Y(P, D) of every particle use its own D.
//! - Flaws are drawn once per fracturing material over that material's particles, by the
//!   reference volume V_i = m_i α0/ρ0 (ρ0 of the EOS, α0 of the P-α model or 1): the volume
//!   the particle has when laid out at rest. It depends only on masses and material
//!   constants, so a resumed run regenerates exactly the flaws of the original one from the
//!   recorded seed ([`Weibull::seed`]) instead of storing them.
//! - Each step, before the predictor (so that P and S of the step are limited with the D the
//!   step ends with), d = D^{1/3} grows by n_act·c_g/R_s·Δt with n_act, c_g from the state at
//!   the start of the step (explicit Euler), capped at (n_act/n_flaws)^{1/3}, never
//!   decreasing. The same rate gives the damage limit of the time step (physics.md §2).
//! - The local strain is ε = σ1/((1 − D)E_Y) with σ = −P·I + S from the stored (already
//!   damage-limited) P and S; E_Y and the crack speed use the EOS reference bulk modulus
//!   (Tillotson A, Murnaghan K0) and the material's shear modulus; R_s = h.

use rayon::prelude::*;

use super::grady_kipp::{
    FlawError, Flaws, Weibull, advance_damage_cuberoot, crack_speed_ms, damage_rate,
    damage_time_step_limit, local_strain, max_damage_cuberoot, max_principal_stress_pa,
    young_modulus_pa,
};
use crate::sph::eos::Eos;
use crate::sph::material_table::{SolidMaterial, SphMaterial};
use crate::sph::particles::Particles;
use crate::sph::porosity::PAlpha;
use crate::sph::strength::total_stress;

/// Model-field name of the damage D ∈ [0, 1] (physics.md §6).
pub const DAMAGE_FIELD: &str = "damage";

/// Per-material seed offset (2⁶⁴/φ): material k draws from `seed + k·SEED_STRIDE`.
const SEED_STRIDE: u64 = 0x9E37_79B9_7F4A_7C15;

/// Why the flaws of a run could not be set up.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FractureError {
    /// Fracture needs an elastic EOS for E_Y and the crack speed.
    #[error(
        "material `{material}`: fracture needs an EOS with a bulk modulus (tillotson or \
         murnaghan)"
    )]
    NoBulkModulus {
        /// Material name.
        material: String,
    },
    /// The shear modulus is zero, so E_Y = 0 and the local strain is undefined.
    #[error("material `{material}`: fracture needs shear_modulus_pa > 0")]
    NoShearModulus {
        /// Material name.
        material: String,
    },
    /// The flaws could not be drawn (the particle index is the index within the material).
    #[error("material `{material}`: {source}")]
    Flaws {
        /// Material name.
        material: String,
        /// What is wrong.
        #[source]
        source: FlawError,
    },
}

/// The constants of one fracturing material.
#[derive(Clone, Debug, PartialEq)]
struct Constants {
    weibull: Weibull,
    bulk_modulus_pa: f64,
    shear_modulus_pa: f64,
    young_modulus_pa: f64,
}

/// One particle's damage growth over a step, at the current state
/// ([`FractureState::growth`]); it serves both the step limit and the damage update.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Growth {
    d_cuberoot: f64,
    active: usize,
    flaws: usize,
    crack_speed_ms: f64,
    crack_radius_m: f64,
}

impl Growth {
    /// Damage limit of the time step (physics.md §2): Δt ≤ min(0.7(d + 0.15)/ḋ, 0.15/ḋ);
    /// ∞ where d does not grow.
    pub fn time_step_limit(&self) -> f64 {
        if self.d_cuberoot < max_damage_cuberoot(self.active, self.flaws) {
            let rate = damage_rate(self.active, self.crack_speed_ms, self.crack_radius_m);
            damage_time_step_limit(self.d_cuberoot, rate)
        } else {
            f64::INFINITY
        }
    }
}

/// The flaws of every particle of the fracturing materials of a run.
#[derive(Clone, Debug, PartialEq)]
pub struct FractureState {
    /// Per material index (`None`: no fracture).
    constants: Vec<Option<Constants>>,
    /// Flaws per material index, over that material's particles in index order.
    flaws: Vec<Option<Flaws>>,
    /// Index of each particle within its material's [`Flaws`] (unused for other materials).
    local: Vec<usize>,
}

/// Reference bulk modulus of an EOS (Pa): Tillotson A, Murnaghan K0; `None` for a gas.
fn bulk_modulus_pa(eos: &Eos) -> Option<f64> {
    match eos {
        Eos::Tillotson(t) => Some(t.a_pa),
        Eos::Murnaghan(m) => Some(m.k0_pa),
        Eos::IdealGas(_) => None,
    }
}

/// Reference density ρ0 of an EOS (kg/m³).
fn reference_density_kgm3(eos: &Eos) -> Option<f64> {
    match eos {
        Eos::Tillotson(t) => Some(t.rho0_kgm3),
        Eos::Murnaghan(m) => Some(m.rho0_kgm3),
        Eos::IdealGas(_) => None,
    }
}

impl FractureState {
    /// Draws the flaws of every material whose strength entry has a `fracture` model;
    /// `Ok(None)` when none has. `solids` and `porosity` are indexed by material (either may
    /// be empty). Deterministic: the same particles, materials and seeds give the same flaws.
    pub fn new(
        particles: &Particles,
        materials: &[SphMaterial],
        solids: &[Option<SolidMaterial>],
        porosity: &[Option<PAlpha>],
    ) -> Result<Option<Self>, FractureError> {
        let fracture_of = |k: usize| {
            solids
                .get(k)
                .and_then(Option::as_ref)
                .and_then(|s| s.fracture.map(|w| (s, w)))
        };
        if !(0..materials.len()).any(|k| fracture_of(k).is_some()) {
            return Ok(None);
        }
        let mut constants = Vec::with_capacity(materials.len());
        let mut flaws = Vec::with_capacity(materials.len());
        let mut local = vec![0usize; particles.len()];
        for (k, material) in materials.iter().enumerate() {
            let Some((solid, weibull)) = fracture_of(k) else {
                constants.push(None);
                flaws.push(None);
                continue;
            };
            let name = || material.name.clone();
            let (Some(bulk), Some(rho0)) = (
                bulk_modulus_pa(&material.eos),
                reference_density_kgm3(&material.eos),
            ) else {
                return Err(FractureError::NoBulkModulus { material: name() });
            };
            if !solid.shear_modulus_pa.is_finite() || solid.shear_modulus_pa <= 0.0 {
                return Err(FractureError::NoShearModulus { material: name() });
            }
            let alpha0 = porosity
                .get(k)
                .and_then(Option::as_ref)
                .map_or(1.0, |pa| pa.alpha0);
            let members: Vec<usize> = (0..particles.len())
                .filter(|&i| particles.material[i] as usize == k)
                .collect();
            let volumes: Vec<f64> = members
                .iter()
                .map(|&i| particles.mass_kg[i] * alpha0 / rho0)
                .collect();
            for (j, &i) in members.iter().enumerate() {
                local[i] = j;
            }
            let seed = weibull
                .seed
                .wrapping_add((k as u64).wrapping_mul(SEED_STRIDE));
            // A fracturing material without particles needs no flaws.
            let drawn = if members.is_empty() {
                None
            } else {
                Some(weibull.distribute_flaws(&volumes, seed).map_err(|source| {
                    FractureError::Flaws {
                        material: name(),
                        source,
                    }
                })?)
            };
            constants.push(Some(Constants {
                weibull,
                bulk_modulus_pa: bulk,
                shear_modulus_pa: solid.shear_modulus_pa,
                young_modulus_pa: young_modulus_pa(bulk, solid.shear_modulus_pa),
            }));
            flaws.push(drawn);
        }
        Ok(Some(FractureState {
            constants,
            flaws,
            local,
        }))
    }

    /// Activation strains of particle `i`, ascending (empty for a non-fracturing material).
    pub fn thresholds(&self, particles: &Particles, i: usize) -> &[f64] {
        let k = particles.material[i] as usize;
        match self.flaws.get(k).and_then(Option::as_ref) {
            Some(f) => f.thresholds(self.local[i]),
            None => &[],
        }
    }

    /// Registers [`DAMAGE_FIELD`] at each material's initial damage (0 for fluids) when the
    /// particles lack it, else clamps given values into [0, 1].
    pub fn init_damage(particles: &mut Particles, solids: &[Option<SolidMaterial>]) {
        let given = particles.field(DAMAGE_FIELD).is_some();
        let initial: Vec<f64> = particles
            .material
            .iter()
            .map(|&m| {
                solids
                    .get(m as usize)
                    .and_then(Option::as_ref)
                    .map_or(0.0, |s| s.damage)
            })
            .collect();
        let d = particles.field_mut(DAMAGE_FIELD);
        for (d, d0) in d.iter_mut().zip(initial) {
            *d = if given { d.clamp(0.0, 1.0) } else { d0 };
        }
    }

    /// Damage growth of every particle at the stored state (P, ρ, h and D) with deviatoric
    /// stresses `s` (the particles' own, [`Particles::deviatoric_stress`]): `None` where not
    /// fracturing, fully damaged, or flagged in `skip` (removed from the SPH).
    pub fn growth(
        &self,
        particles: &Particles,
        s: &[[[f64; 3]; 3]],
        skip: &[bool],
    ) -> Vec<Option<Growth>> {
        let n = particles.len();
        let Some(damage) = particles.field(DAMAGE_FIELD) else {
            return vec![None; n];
        };
        (0..n)
            .into_par_iter()
            .map(|i| {
                if skip.get(i).copied().unwrap_or(false) {
                    None
                } else {
                    self.growth_of(particles, damage, &s[i], i)
                }
            })
            .collect()
    }

    /// Damage growth of particle `i` with deviatoric stress `s`.
    fn growth_of(
        &self,
        p: &Particles,
        damage: &[f64],
        s: &[[f64; 3]; 3],
        i: usize,
    ) -> Option<Growth> {
        let k = p.material[i] as usize;
        let c = self.constants.get(k)?.as_ref()?;
        let flaws = self.flaws.get(k)?.as_ref()?;
        let d = damage[i];
        if d >= 1.0 {
            return None;
        }
        let sigma1 = max_principal_stress_pa(&total_stress(p.pressure_pa[i], s));
        let strain = local_strain(sigma1, d, c.young_modulus_pa);
        let j = self.local[i];
        Some(Growth {
            d_cuberoot: d.cbrt(),
            active: flaws.active(j, strain),
            flaws: flaws.count(j),
            crack_speed_ms: crack_speed_ms(
                c.weibull.crack_speed_fraction,
                c.bulk_modulus_pa,
                c.shear_modulus_pa,
                d,
                p.density_kgm3[i],
            ),
            crack_radius_m: p.smoothing_length_m[i],
        })
    }

    /// Grows the damage of every particle over a step `dt` by its `growth` (from
    /// [`growth`](Self::growth) at the same state; `None` leaves D alone).
    pub fn advance(&self, particles: &mut Particles, growth: &[Option<Growth>], dt: f64) {
        let Some(damage) = particles.field(DAMAGE_FIELD) else {
            return;
        };
        // By index, so a short `growth` leaves the rest alone instead of truncating D.
        let grown: Vec<f64> = damage
            .par_iter()
            .enumerate()
            .map(|(i, &d)| match growth.get(i).copied().flatten() {
                Some(g) if g.active > 0 => {
                    let d3 = advance_damage_cuberoot(
                        g.d_cuberoot,
                        g.active,
                        g.flaws,
                        g.crack_speed_ms,
                        g.crack_radius_m,
                        dt,
                    );
                    // d³ of a non-decreasing d can still round 1 ulp below D: never heal.
                    (d3 * d3 * d3).clamp(d, 1.0)
                }
                _ => d,
            })
            .collect();
        *particles.field_mut(DAMAGE_FIELD) = grown;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sph::eos::Murnaghan;
    use crate::sph::interactions::ViscosityParams;
    use crate::sph::strength::{StrengthModel, VonMises};

    const K: f64 = 26.7e9;
    const G: f64 = 22.7e9;

    fn setup(n: usize, seed: u64) -> (Particles, Vec<SphMaterial>, Vec<Option<SolidMaterial>>) {
        let mut p = Particles::default();
        for i in 0..n {
            // Material 0 and 1 alternate; masses vary so that the draw by volume matters.
            let m = 1e-3 * (1.0 + (i % 3) as f64);
            p.push(
                [i as f64, 0.0, 0.0],
                [0.0; 3],
                m,
                2700.0,
                0.0,
                1e-2,
                (i % 2) as u16,
            );
        }
        let eos = Eos::Murnaghan(Murnaghan {
            rho0_kgm3: 2700.0,
            k0_pa: K,
            n: 1.0,
            rho_limit: 0.0,
        });
        let mats = (0..2)
            .map(|k| SphMaterial {
                name: format!("rock{k}"),
                eos: eos.clone(),
                viscosity: ViscosityParams::default(),
            })
            .collect();
        let solid = SolidMaterial {
            shear_modulus_pa: G,
            strength: StrengthModel::VonMises(VonMises {
                yield_strength_pa: 1e9,
            }),
            damage: 0.0,
            fracture: Some(Weibull {
                seed,
                ..Weibull::calibrated(1e7, young_modulus_pa(K, G), 1e-3, 9.0)
            }),
            weakening: None,
        };
        (p, mats, vec![Some(solid.clone()), Some(solid)])
    }

    #[test]
    fn flaws_follow_the_seed_and_the_material() {
        let (p, mats, solids) = setup(40, 5);
        let a = FractureState::new(&p, &mats, &solids, &[])
            .unwrap()
            .unwrap();
        let b = FractureState::new(&p, &mats, &solids, &[])
            .unwrap()
            .unwrap();
        assert_eq!(a, b);
        // Same seed, two materials of the same layout: still different flaws.
        assert_ne!(a.thresholds(&p, 0), a.thresholds(&p, 1));
        // Material 0 uses the seed itself.
        let vols: Vec<f64> = (0..40).step_by(2).map(|i| p.mass_kg[i] / 2700.0).collect();
        let direct = solids[0]
            .as_ref()
            .unwrap()
            .fracture
            .unwrap()
            .distribute_flaws(&vols, 5)
            .unwrap();
        for (j, i) in (0..40).step_by(2).enumerate() {
            assert_eq!(a.thresholds(&p, i), direct.thresholds(j));
        }
        let (_, _, other) = setup(40, 6);
        let c = FractureState::new(&p, &mats, &other, &[]).unwrap().unwrap();
        assert_ne!(a, c);
        // No fracture model: nothing to set up.
        let none: Vec<Option<SolidMaterial>> = solids
            .iter()
            .map(|s| {
                s.clone().map(|s| SolidMaterial {
                    fracture: None,
                    ..s
                })
            })
            .collect();
        assert_eq!(FractureState::new(&p, &mats, &none, &[]), Ok(None));
    }

    #[test]
    fn setup_errors_name_the_material() {
        let (mut p, mut mats, solids) = setup(6, 1);
        mats[1].eos = Eos::IdealGas(crate::sph::eos::IdealGas { gamma: 1.4 });
        let e = FractureState::new(&p, &mats, &solids, &[]).unwrap_err();
        assert!(e.to_string().contains("`rock1`"), "{e}");
        mats[1].eos = mats[0].eos.clone();
        p.mass_kg[2] = 0.0;
        let e = FractureState::new(&p, &mats, &solids, &[]).unwrap_err();
        let msg = e.to_string();
        assert!(
            msg.contains("`rock0`") && msg.contains("particle 1"),
            "{msg}"
        );
    }

    /// One particle under uniaxial tension σ_xx = σ: the growth step and the Δt limit follow
    /// the closed forms; compression of any size leaves D = 0.
    #[test]
    fn growth_and_time_step_limit_match_the_closed_forms() {
        let (mut p, mats, solids) = setup(2, 3);
        let state = FractureState::new(&p, &mats, &solids, &[])
            .unwrap()
            .unwrap();
        FractureState::init_damage(&mut p, &solids);
        assert_eq!(p.field(DAMAGE_FIELD), Some(&[0.0, 0.0][..]));
        let t = state.thresholds(&p, 0).to_vec();
        let ey = young_modulus_pa(K, G);
        // Tension between the 1st and 2nd flaw of particle 0 (P = 0, S = deviator of σ).
        let sigma = 0.5 * (t[0] + t.get(1).copied().unwrap_or(2.0 * t[0])) * ey;
        let dev = crate::sph::strength::tensor::deviator(&[
            [sigma, 0.0, 0.0],
            [0.0, 0.0, 0.0],
            [0.0, 0.0, 0.0],
        ]);
        p.pressure_pa[0] = -sigma / 3.0;
        p.set_deviatoric_stress(&[dev, crate::sph::strength::tensor::ZERO]);
        let cg = 0.4 * ((K + 4.0 * G / 3.0) / 2700.0).sqrt();
        let rate = cg / 1e-2;
        let growth = state.growth(&p, &p.deviatoric_stress(), &[]);
        let lim = growth[0].unwrap().time_step_limit();
        assert!((lim / (0.105 / rate) - 1.0).abs() < 1e-12, "{lim}");
        let dt = 1e-8;
        state.advance(&mut p, &growth, dt);
        let d = p.field(DAMAGE_FIELD).unwrap();
        let expect = (rate * dt).min(max_damage_cuberoot(1, t.len())).powi(3);
        assert!((d[0] / expect - 1.0).abs() < 1e-12, "{} vs {expect}", d[0]);
        assert_eq!(d[1], 0.0);
        // Removed particles are skipped.
        let before = d[0];
        let growth = state.growth(&p, &p.deviatoric_stress(), &[true, false]);
        assert_eq!(growth[0], None);
        state.advance(&mut p, &growth, dt);
        assert_eq!(p.field(DAMAGE_FIELD).unwrap()[0], before);
        // Compression of 10 GPa: no growth, no limit.
        let (mut q, _, _) = setup(2, 3);
        FractureState::init_damage(&mut q, &solids);
        q.pressure_pa[0] = 1e10;
        let growth = state.growth(&q, &q.deviatoric_stress(), &[]);
        assert_eq!(growth[0].unwrap().time_step_limit(), f64::INFINITY);
        state.advance(&mut q, &growth, 1.0);
        assert_eq!(q.field(DAMAGE_FIELD).unwrap()[0], 0.0);
    }
}
