//! Low-density weakening of the cohesion through the solver (physics.md §5): a porous
//! Drucker–Prager block whose particles sit at matrix density ratios η = αρ/ρ_s0 from 0.5 to 1.05,
//! with a deviatoric stress far above any yield surface. After `update_eos` every particle must
//! be on the surface of the weakened cohesion, Y = Y0·w(η) + f·P, where w is the stated curve
//! (written out here, not taken from the library), and α must come from the distension field.

mod common;

use ejecta::sph::artificial_stress::ArtificialStress;
use ejecta::sph::eos::{Eos, Murnaghan};
use ejecta::sph::integrator::{Simulation, h_factor_for_neighbours};
use ejecta::sph::interactions::ViscosityParams;
use ejecta::sph::material_table::{SolidMaterial, SphMaterial, Weakening};
use ejecta::sph::particles::{DISTENSION_FIELD, Particles};
use ejecta::sph::porosity::{CrushCurve, PAlpha};
use ejecta::sph::strength::{DruckerPrager, LowDensityWeakening, StrengthModel, YieldConvention};

const RHO_S0: f64 = 3200.0;
const ALPHA0: f64 = 1.8;
const Y0_PA: f64 = 500.0;
const FRICTION: f64 = 0.55;

/// physics.md §5 with η_l = 0.85, a = 0.2, b = 4, g = 0.5.
fn w_stated(eta: f64) -> f64 {
    if eta >= 1.0 {
        1.0
    } else if eta > 0.85 {
        ((eta - 0.85) / 0.15).powf(0.2) * 0.5 + 0.5
    } else {
        (eta / 0.85).powi(4) * 0.5
    }
}

/// The block's √J2 and P after one `update_eos`, with and without the weakening.
fn returned(weakening: Option<Weakening>, etas: &[f64]) -> Vec<(f64, f64)> {
    let dx: f64 = 1.0;
    let h_factor = h_factor_for_neighbours(60.0, 3);
    let mut p = Particles::default();
    for (k, &eta) in etas.iter().enumerate() {
        let x = [(k % 4) as f64, ((k / 4) % 4) as f64, (k / 16) as f64];
        let rho = eta * RHO_S0 / ALPHA0;
        p.push(x, [0.0; 3], rho * dx.powi(3), rho, 0.0, h_factor * dx, 0);
    }
    let solids = vec![Some(SolidMaterial {
        shear_modulus_pa: 1e9,
        strength: StrengthModel::DruckerPrager(DruckerPrager {
            cohesion_pa: Y0_PA,
            friction: FRICTION,
            yield_limit_pa: 1e9,
            yield_convention: YieldConvention::SqrtJ2,
        }),
        damage: 1.0,
        fracture: None,
        weakening,
    })];
    let materials = vec![SphMaterial {
        name: "matrix".into(),
        // No tension below ρ_s0, so the expanded particles sit at P = 0 and Y = Y0·w.
        eos: Eos::Murnaghan(Murnaghan {
            rho0_kgm3: RHO_S0,
            k0_pa: 1e6,
            n: 1.0,
            rho_limit: 1.0,
        }),
        viscosity: ViscosityParams::default(),
    }];
    // No compaction at these pressures: α stays α0.
    let porosity = vec![Some(PAlpha {
        alpha0: ALPHA0,
        elastic_limit_pa: 1e9,
        full_compaction_pa: 2e9,
        crush_curve: CrushCurve::Quadratic,
        porous_sound_speed_ms: 100.0,
    })];
    let config = common::element_test_config(3, h_factor, dx, 512);
    let mut sim = Simulation::with_models(
        p,
        materials,
        solids,
        porosity,
        ArtificialStress::default(),
        config,
    )
    .unwrap();
    let big = 1e6;
    let s = vec![[[big, 0.0, 0.0], [0.0, -big, 0.0], [0.0, 0.0, 0.0]]; etas.len()];
    sim.particles.set_deviatoric_stress(&s);
    sim.update_eos();
    let alpha = sim.particles.field(DISTENSION_FIELD).unwrap();
    assert!(
        alpha.iter().all(|&a| (a - ALPHA0).abs() < 1e-12),
        "{alpha:?}"
    );
    sim.particles
        .deviatoric_stress()
        .iter()
        .zip(&sim.particles.pressure_pa)
        .map(|(s, &p)| (YieldConvention::SqrtJ2.measure(s), p))
        .collect()
}

#[test]
fn expanded_particles_lose_cohesion_as_stated() {
    let etas: Vec<f64> = (0..32).map(|k| 0.5 + 0.55 * k as f64 / 31.0).collect();
    let weakening = Weakening {
        curve: LowDensityWeakening::default(),
        matrix_reference_density_kgm3: RHO_S0,
    };
    let weak = returned(Some(weakening), &etas);
    let plain = returned(None, &etas);
    for (k, &eta) in etas.iter().enumerate() {
        let (sj2, p) = weak[k];
        assert!(p >= 0.0 && (eta < 1.0) == (p == 0.0), "η = {eta}: P = {p}");
        let expect = Y0_PA * w_stated(eta) + FRICTION * p;
        assert!(
            (sj2 / expect - 1.0).abs() < 1e-12,
            "η = {eta}: √J2 = {sj2}, weakened Y = {expect}"
        );
        // Without the weakening only the friction term differs from Y0.
        let (sj2, p) = plain[k];
        assert!(
            (sj2 / (Y0_PA + FRICTION * p) - 1.0).abs() < 1e-12,
            "η = {eta}"
        );
    }
    // The curve bites: half the cohesion at η = η_l, a sixteenth at η_l/2.
    assert!(w_stated(0.85) == 0.5 && (w_stated(0.425) - 1.0 / 32.0).abs() < 1e-15);
}
