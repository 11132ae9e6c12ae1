//! Deviatoric stress and yield strength of solids (physics.md §1 and §5).
//!
//! - [`hooke`]: the elastic deviatoric stress rate (Hooke's law with the Jaumann rotation
//!   terms) from a velocity gradient;
//! - [`collins`]: the pressure- and damage-dependent strength of Collins et al. (2004)
//!   (intact Lundborg, damaged Drucker–Prager, mixed by damage);
//! - [`drucker_prager`]: the simple cohesive–frictional yield surface of a fully damaged
//!   granular matrix (cohesion Y0, friction f), which is what the inversion varies;
//! - [`von_mises`]: constant yield strength (for elastic–plastic tests and metals);
//! - [`low_density`]: the weakening of the cohesion of material expanded below its reference
//!   density, a factor on any of the models above;
//! - [`tensor`]: 3×3 tensor helpers.
//!
//! The return onto the yield surface, [`radial_return`], is shared by all strength models.
//! Sign convention (physics.md): σ = −P·I + S, tension positive, P positive in compression.

pub mod collins;
pub mod drucker_prager;
pub mod hooke;
pub mod low_density;
pub mod tensor;
pub mod von_mises;

pub use collins::Collins;
pub use drucker_prager::DruckerPrager;
pub use low_density::LowDensityWeakening;
pub use tensor::Tensor3;
pub use von_mises::VonMises;

/// A parameter of a solid-physics model (strength, porosity, fracture) is out of range.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{model} parameter `{key}` = {value} is invalid: {requirement}")]
pub struct ParameterError {
    /// Model name as written in TOML (`type` or table name).
    pub model: &'static str,
    /// Parameter key as written in TOML.
    pub key: &'static str,
    /// Offending value.
    pub value: f64,
    /// What the value must satisfy.
    pub requirement: &'static str,
}

/// Checks `value` with `ok` (only called on finite values, so NaN and ±∞ always fail).
pub(crate) fn check_param(
    model: &'static str,
    key: &'static str,
    value: f64,
    requirement: &'static str,
    ok: impl Fn(f64) -> bool,
) -> Result<(), ParameterError> {
    if value.is_finite() && ok(value) {
        Ok(())
    } else {
        Err(ParameterError {
            model,
            key,
            value,
            requirement,
        })
    }
}

/// Which invariant is compared with the yield strength Y (physics.md §5: both are in use, so
/// the choice is an explicit material setting).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Deserialize, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum YieldConvention {
    /// `√J2 ≤ Y` (Collins, Drucker–Prager, Mohr–Coulomb; iSALE style). Default.
    #[default]
    SqrtJ2,
    /// `√(3J2) ≤ Y` (von Mises; Y is then the uniaxial yield stress).
    SqrtThreeJ2,
}

impl YieldConvention {
    /// The yield measure of a deviatoric stress: `√J2` or `√(3J2)`.
    #[inline]
    pub fn measure(self, s: &Tensor3) -> f64 {
        let j2 = tensor::j2(s);
        match self {
            YieldConvention::SqrtJ2 => j2.sqrt(),
            YieldConvention::SqrtThreeJ2 => (3.0 * j2).sqrt(),
        }
    }
}

/// Result of [`radial_return`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlasticReturn {
    /// Deviatoric stress on or inside the yield surface (Pa).
    pub stress: Tensor3,
    /// Scale factor f = min(1, Y/measure(S_trial)) that was applied.
    pub factor: f64,
    /// Equivalent plastic strain increment √(⅔ Δe_p:Δe_p) with Δe_p = (1 − f)S_trial/(2G).
    pub plastic_strain_increment: f64,
    /// Plastic work per unit mass of this return, S_new:Δe_p/ρ (J/kg).
    pub plastic_work_jkg: f64,
}

/// Radial return of a trial deviatoric stress onto the yield surface:
/// `S ← f·S_trial`, `f = min(1, Y/measure(S_trial))` (physics.md §5).
///
/// This is the exact projection, so a yielding stress ends *on* the surface (validation.md §6
/// asks for 10⁻⁸). physics.md quotes `min(1, Y²/(3J2))` for von Mises, a form some codes use
/// that lands inside the surface; it is deliberately not used here.
///
/// The plastic work is a diagnostic: when the energy equation uses S:ε̇ with the returned S
/// (physics.md §1), the dissipated work is already in u and must not be added a second time.
/// `shear_modulus_pa` and `density_kgm3` only enter the plastic strain and work; with G = 0
/// those are reported as 0.
pub fn radial_return(
    s_trial: &Tensor3,
    yield_strength_pa: f64,
    convention: YieldConvention,
    shear_modulus_pa: f64,
    density_kgm3: f64,
) -> PlasticReturn {
    let measure = convention.measure(s_trial);
    let y = yield_strength_pa.max(0.0);
    let factor = if measure > y { y / measure } else { 1.0 };
    let stress = tensor::scale(s_trial, factor);
    let (plastic_strain_increment, plastic_work_jkg) =
        if factor < 1.0 && shear_modulus_pa > 0.0 && density_kgm3 > 0.0 {
            let ss = tensor::double_dot(s_trial, s_trial);
            let de = (1.0 - factor) / (2.0 * shear_modulus_pa);
            (
                de * (2.0 / 3.0 * ss).sqrt(),
                factor * de * ss / density_kgm3,
            )
        } else {
            (0.0, 0.0)
        };
    PlasticReturn {
        stress,
        factor,
        plastic_strain_increment,
        plastic_work_jkg,
    }
}

/// Total stress σ = −P·I + S (tension positive).
#[inline]
pub fn total_stress(pressure_pa: f64, deviator: &Tensor3) -> Tensor3 {
    std::array::from_fn(|i| {
        std::array::from_fn(|j| deviator[i][j] - if i == j { pressure_pa } else { 0.0 })
    })
}

/// A strength model, selected at run time by the `type` key.
#[derive(Clone, Debug, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(tag = "type", rename_all = "kebab-case", deny_unknown_fields)]
pub enum StrengthModel {
    /// Constant yield strength, `√(3J2) ≤ (1 − D)Y`.
    VonMises(VonMises),
    /// Collins et al. (2004): intact Lundborg and damaged Drucker–Prager mixed by damage.
    Collins(Collins),
    /// Cohesive–frictional surface of a fully damaged granular material.
    DruckerPrager(DruckerPrager),
}

impl StrengthModel {
    /// Yield strength Y(P, D) in Pa for pressure `pressure_pa` and damage `damage` ∈ [0, 1].
    pub fn yield_strength_pa(&self, pressure_pa: f64, damage: f64) -> f64 {
        match self {
            StrengthModel::VonMises(m) => m.yield_strength_pa(damage),
            StrengthModel::Collins(m) => m.yield_strength_pa(pressure_pa, damage),
            StrengthModel::DruckerPrager(m) => m.yield_strength_pa(pressure_pa),
        }
    }

    /// The pressure after the model's treatment of tension (physics.md §5): the Collins
    /// tension release, the Drucker–Prager cap P ≥ −Y0; von Mises scales tension by the
    /// fracture damage, P < 0 → (1 − D)P (physics.md §6; unchanged at D = 0).
    pub fn limit_tension(&self, pressure_pa: f64, damage: f64) -> f64 {
        match self {
            StrengthModel::VonMises(_) => {
                crate::sph::fracture::grady_kipp::damaged_pressure_pa(pressure_pa, damage)
            }
            StrengthModel::Collins(m) => m.release_tension(pressure_pa, damage),
            StrengthModel::DruckerPrager(m) => m.limit_pressure(pressure_pa),
        }
    }

    /// The same model with its zero-pressure strength multiplied by `factor` (the low-density
    /// weakening, [`low_density`]): both cohesions of Collins, the cohesion of Drucker–Prager
    /// (and with it the tension cap P ≥ −Y0) and the yield strength of von Mises. The
    /// friction terms and the cap Y_M are kept.
    pub fn with_cohesion_scaled(&self, factor: f64) -> StrengthModel {
        match *self {
            StrengthModel::VonMises(m) => StrengthModel::VonMises(VonMises {
                yield_strength_pa: factor * m.yield_strength_pa,
            }),
            StrengthModel::Collins(m) => StrengthModel::Collins(Collins {
                cohesion_intact_pa: factor * m.cohesion_intact_pa,
                cohesion_damaged_pa: factor * m.cohesion_damaged_pa,
                ..m
            }),
            StrengthModel::DruckerPrager(m) => StrengthModel::DruckerPrager(DruckerPrager {
                cohesion_pa: factor * m.cohesion_pa,
                ..m
            }),
        }
    }

    /// Which invariant is compared with Y.
    pub fn convention(&self) -> YieldConvention {
        match self {
            StrengthModel::VonMises(_) => YieldConvention::SqrtThreeJ2,
            StrengthModel::Collins(m) => m.yield_convention,
            StrengthModel::DruckerPrager(m) => m.yield_convention,
        }
    }

    /// Returns a trial deviatoric stress onto this model's yield surface at (P, D).
    pub fn return_to_yield(
        &self,
        s_trial: &Tensor3,
        pressure_pa: f64,
        damage: f64,
        shear_modulus_pa: f64,
        density_kgm3: f64,
    ) -> PlasticReturn {
        radial_return(
            s_trial,
            self.yield_strength_pa(pressure_pa, damage),
            self.convention(),
            shear_modulus_pa,
            density_kgm3,
        )
    }

    /// Checks every parameter.
    pub fn validate(&self) -> Result<(), ParameterError> {
        match self {
            StrengthModel::VonMises(m) => m.validate(),
            StrengthModel::Collins(m) => m.validate(),
            StrengthModel::DruckerPrager(m) => m.validate(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn uniaxial_deviator(q: f64) -> Tensor3 {
        // Compression q along x (tension positive): σ_xx = −q, deviator diag(−2, 1, 1)q/3.
        tensor::deviator(&[[-q, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
    }

    #[test]
    fn return_lands_on_the_surface_and_accounts_work() {
        let s = [
            [2.0e6, 1.0e6, 0.0],
            [1.0e6, -0.5e6, 0.3e6],
            [0.0, 0.3e6, -1.5e6],
        ];
        let (g, rho) = (10e9, 2700.0);
        for conv in [YieldConvention::SqrtJ2, YieldConvention::SqrtThreeJ2] {
            let y = 0.4 * conv.measure(&s);
            let r = radial_return(&s, y, conv, g, rho);
            assert!((conv.measure(&r.stress) / y - 1.0).abs() < 1e-12);
            assert!((r.factor - 0.4).abs() < 1e-12);
            // Work = f(1 − f) S:S/(2Gρ); strain = (1 − f)√(⅔S:S)/(2G).
            let ss = tensor::double_dot(&s, &s);
            let work = 0.4 * 0.6 * ss / (2.0 * g * rho);
            assert!((r.plastic_work_jkg / work - 1.0).abs() < 1e-12);
            let eps = 0.6 * (2.0 / 3.0 * ss).sqrt() / (2.0 * g);
            assert!((r.plastic_strain_increment / eps - 1.0).abs() < 1e-12);
            // Inside the surface: untouched, no work.
            let r = radial_return(&s, 2.0 * conv.measure(&s), conv, g, rho);
            assert_eq!((r.stress, r.factor, r.plastic_work_jkg), (s, 1.0, 0.0));
        }
        // Y = 0 removes the whole deviator (a fluid).
        let r = radial_return(&s, 0.0, YieldConvention::SqrtJ2, g, rho);
        assert_eq!(r.stress, tensor::ZERO);
    }

    #[test]
    fn scaled_cohesion_keeps_the_friction() {
        let dp = StrengthModel::DruckerPrager(DruckerPrager {
            cohesion_pa: 100.0,
            friction: 0.55,
            yield_limit_pa: 1e9,
            yield_convention: YieldConvention::SqrtJ2,
        })
        .with_cohesion_scaled(0.5);
        assert_eq!(dp.yield_strength_pa(1000.0, 1.0), 600.0);
        assert_eq!(dp.yield_strength_pa(-20.0, 1.0), 30.0);
        assert_eq!(dp.limit_tension(-1e3, 1.0), -50.0);
        let collins = Collins {
            cohesion_intact_pa: 1e5,
            friction_intact: 1.5,
            yield_limit_pa: 1.5e9,
            cohesion_damaged_pa: 1e3,
            friction_damaged: 0.8,
            yield_convention: YieldConvention::SqrtJ2,
        };
        let scaled = StrengthModel::Collins(collins).with_cohesion_scaled(0.25);
        assert_eq!(scaled.yield_strength_pa(0.0, 0.0), 0.25e5);
        assert_eq!(scaled.yield_strength_pa(0.0, 1.0), 250.0);
        assert_eq!(scaled.limit_tension(-1e4, 1.0), -250.0);
        // The friction slope of the damaged branch is unchanged.
        let slope = scaled.yield_strength_pa(2e3, 1.0) - scaled.yield_strength_pa(1e3, 1.0);
        assert!((slope - 800.0).abs() < 1e-9, "{slope}");
        let vm = StrengthModel::VonMises(VonMises {
            yield_strength_pa: 1e8,
        })
        .with_cohesion_scaled(0.1);
        assert_eq!(vm.yield_strength_pa(5e6, 0.0), 1e7);
        // A factor of 1 is the model itself.
        let one = StrengthModel::Collins(collins).with_cohesion_scaled(1.0);
        assert_eq!(one, StrengthModel::Collins(collins));
    }

    #[test]
    fn von_mises_tension_is_reduced_by_damage() {
        let vm = StrengthModel::VonMises(VonMises {
            yield_strength_pa: 1e8,
        });
        assert_eq!(vm.limit_tension(-1e6, 0.0), -1e6);
        assert_eq!(vm.limit_tension(-1e6, 0.25), -0.75e6);
        assert_eq!(vm.limit_tension(-1e6, 1.0), 0.0);
        assert_eq!(vm.limit_tension(1e6, 1.0), 1e6);
    }

    #[test]
    fn total_stress_sign_convention() {
        let s = uniaxial_deviator(3.0);
        let sigma = total_stress(1.0, &s);
        // P = 1 (compression) and σ_xx = −3: compressive along x, zero laterally.
        assert!((sigma[0][0] + 3.0).abs() < 1e-15);
        assert!(sigma[1][1].abs() < 1e-15 && sigma[2][2].abs() < 1e-15);
    }

    /// Stress-controlled unconfined and triaxial compression against validation.md §6:
    /// σ_y = √3·Y0/(1 − f/√3) and q = √3(Y0 + f p_c)/(1 − f/√3).
    #[test]
    fn drucker_prager_uniaxial_and_triaxial_yield() {
        let analytic =
            |y0: f64, f: f64, pc: f64| 3f64.sqrt() * (y0 + f * pc) / (1.0 - f / 3f64.sqrt());
        let y0_253 = analytic(100.0, 0.55, 0.0);
        assert!((y0_253 - 253.8).abs() < 0.05, "{y0_253}");
        assert!((analytic(0.0, 0.55, 1.0) - 1.396).abs() < 5e-4);
        for (y0, f, pc) in [(100.0, 0.55, 0.0), (0.0, 0.55, 1e4), (500.0, 0.4, 2e3)] {
            let model = StrengthModel::DruckerPrager(DruckerPrager {
                cohesion_pa: y0,
                friction: f,
                yield_limit_pa: 1e9,
                yield_convention: YieldConvention::SqrtJ2,
            });
            // Increase the axial load q in small steps; P = p_c + q/3. The first load whose
            // trial deviator is cut back is the yield point.
            let expect = analytic(y0, f, pc);
            let dq = expect * 1e-5;
            let mut q = 0.0;
            loop {
                q += dq;
                let p = pc + q / 3.0;
                let r = model.return_to_yield(&uniaxial_deviator(q), p, 1.0, 1e9, 2000.0);
                if r.factor < 1.0 {
                    // On the surface after the return, to round-off.
                    let y = model.yield_strength_pa(p, 1.0);
                    assert!((YieldConvention::SqrtJ2.measure(&r.stress) - y).abs() <= 1e-10 * y);
                    break;
                }
                assert!(q < 2.0 * expect, "never yielded");
            }
            assert!((q / expect - 1.0).abs() < 2e-5, "{q} vs {expect}");
        }
    }

    #[test]
    fn toml_selects_the_model() {
        let m: StrengthModel = toml::from_str(
            "type = \"drucker-prager\"\ncohesion_pa = 100.0\nfriction = 0.55\nyield_limit_pa = 1e9\n",
        )
        .unwrap();
        assert_eq!(m.convention(), YieldConvention::SqrtJ2);
        assert_eq!(m.yield_strength_pa(1000.0, 1.0), 650.0);
        let m: StrengthModel =
            toml::from_str("type = \"von-mises\"\nyield_strength_pa = 3.5e9\n").unwrap();
        assert_eq!(m.convention(), YieldConvention::SqrtThreeJ2);
        let err = toml::from_str::<StrengthModel>("type = \"von-mises\"\nyield = 1.0\n")
            .unwrap_err()
            .to_string();
        assert!(err.contains("yield"), "{err}");
        let bad = StrengthModel::VonMises(VonMises {
            yield_strength_pa: -1.0,
        });
        assert!(
            bad.validate()
                .unwrap_err()
                .to_string()
                .contains("yield_strength_pa")
        );
    }

    /// Element test (validation.md §6): a homogeneous patch under a uniform strain rate
    /// (shear plus uniaxial stretch) at fixed pressure, Hooke + Jaumann rate by explicit Euler
    /// and a return after every step. √J2 ≤ Y after every step, and the stress path ends on
    /// the surface to 1e-8.
    #[test]
    fn element_test_never_above_the_surface() {
        let grad_v = [[2e-3, 1e-2, 0.0], [0.0, -1e-3, 0.0], [0.0, 3e-3, -1e-3]];
        let (g, rho) = (1e8, 2000.0);
        let models = [
            (
                StrengthModel::DruckerPrager(DruckerPrager {
                    cohesion_pa: 100.0,
                    friction: 0.55,
                    yield_limit_pa: 1e9,
                    yield_convention: YieldConvention::SqrtJ2,
                }),
                1e4,
                1.0,
            ),
            (
                StrengthModel::Collins(Collins {
                    cohesion_intact_pa: 1e5,
                    friction_intact: 1.5,
                    yield_limit_pa: 1.5e9,
                    cohesion_damaged_pa: 0.0,
                    friction_damaged: 0.8,
                    yield_convention: YieldConvention::SqrtJ2,
                }),
                1e6,
                0.3,
            ),
            (
                StrengthModel::VonMises(VonMises {
                    yield_strength_pa: 2e6,
                }),
                0.0,
                0.0,
            ),
        ];
        for (model, p, d) in models {
            let y = model.yield_strength_pa(p, d);
            let conv = model.convention();
            let mut s = tensor::ZERO;
            let dt = 1e-3;
            let mut work = 0.0;
            for _ in 0..20_000 {
                let rate = hooke::deviatoric_stress_rate(&s, &grad_v, g);
                let trial = tensor::add(&s, &tensor::scale(&rate, dt));
                let r = model.return_to_yield(&trial, p, d, g, rho);
                assert!(conv.measure(&r.stress) <= y * (1.0 + 1e-12));
                work += r.plastic_work_jkg;
                s = r.stress;
            }
            assert!((conv.measure(&s) / y - 1.0).abs() < 1e-8, "{model:?}");
            assert!(work > 0.0);
        }
    }

    /// Cost of the per-particle solid-physics work (not a check): Hooke + Jaumann rate, the
    /// Collins return, the principal axes (artificial stress), the principal values alone
    /// (fracture) and a
    /// compacting P-α update, in ns per particle.
    #[test]
    #[ignore = "timing, not a check"]
    fn time_solid_work_per_particle() {
        use crate::sph::eos::Tillotson;
        use crate::sph::porosity::{CrushCurve, PAlpha};
        use std::hint::black_box;
        use std::time::Instant;
        let n = 200_000;
        let grads: Vec<Tensor3> = (0..n)
            .map(|k| {
                let t = k as f64 * 1e-3;
                [
                    [t.sin(), 0.1, t.cos()],
                    [0.2, -t.sin(), 0.0],
                    [0.3, 0.1, 0.5],
                ]
            })
            .collect();
        let model = StrengthModel::Collins(Collins {
            cohesion_intact_pa: 1e5,
            friction_intact: 1.5,
            yield_limit_pa: 1.5e9,
            cohesion_damaged_pa: 0.0,
            friction_damaged: 0.8,
            yield_convention: YieldConvention::SqrtJ2,
        });
        let s0 = [[1e5, 2e4, 0.0], [2e4, -5e4, 1e4], [0.0, 1e4, -5e4]];
        let t = Instant::now();
        let mut acc = 0.0;
        for g in &grads {
            let rate = hooke::deviatoric_stress_rate(&s0, g, 22.7e9);
            let trial = tensor::add(&s0, &tensor::scale(&rate, 1e-6));
            acc += model
                .return_to_yield(&trial, 1e6, 0.5, 22.7e9, 2700.0)
                .factor;
        }
        let stress_ns = t.elapsed().as_secs_f64() * 1e9 / n as f64;
        let t = Instant::now();
        for g in &grads {
            acc += tensor::principal(&hooke::strain_rate(g)).0[0];
        }
        let eig_ns = t.elapsed().as_secs_f64() * 1e9 / n as f64;
        let t = Instant::now();
        for g in &grads {
            acc += tensor::principal_values(&hooke::strain_rate(g))[0];
        }
        let values_ns = t.elapsed().as_secs_f64() * 1e9 / n as f64;
        let pa = PAlpha {
            alpha0: 1.25,
            elastic_limit_pa: 200e6,
            full_compaction_pa: 2e9,
            crush_curve: CrushCurve::Quadratic,
            porous_sound_speed_ms: 1500.0,
        };
        let eos = Tillotson::basalt();
        let t = Instant::now();
        for k in 0..n {
            let rho = 2200.0 + 300.0 * (k as f64 / n as f64);
            acc += pa.update(1.25, rho, 1e3, &eos).alpha;
        }
        let palpha_ns = t.elapsed().as_secs_f64() * 1e9 / n as f64;
        black_box(acc);
        eprintln!(
            "per particle: stress rate + return {stress_ns:.0} ns, principal axes {eig_ns:.0} ns, principal values only {values_ns:.0} ns, \
             compacting P-α update {palpha_ns:.0} ns"
        );
    }
}
