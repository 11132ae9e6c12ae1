//! Drucker–Prager through the solver (validation.md §6): an element test. Every particle of a
//! block has the prescribed velocity v = ε̇(−x, νy, νz) about the centre (ν the Poisson ratio,
//! so the lateral stress stays zero while elastic), so the block deforms homogeneously while
//! the solver evaluates ρ, P, ∇v, S and the return. The interior (full kernel support) must
//! load with Young's modulus, yield at the closed form σ_y = √3·Y0/(1 − f/√3), and no particle
//! may sit above the yield surface after the return on any step.

mod common;

use ejecta::sph::eos::{Eos, Murnaghan};
use ejecta::sph::integrator::{Simulation, h_factor_for_neighbours};
use ejecta::sph::interactions::ViscosityParams;
use ejecta::sph::material_table::{SolidMaterial, SphMaterial};
use ejecta::sph::particles::Particles;
use ejecta::sph::strength::{DruckerPrager, StrengthModel, YieldConvention};

const K_PA: f64 = 26.7e9;
const G_PA: f64 = 22.7e9;
const RHO0: f64 = 2700.0;
const Y0_PA: f64 = 1.0e6;
const FRICTION: f64 = 0.55;

#[test]
fn unconfined_compression_yields_at_the_closed_form_and_never_above_the_surface() {
    let side = 10;
    let dx = 0.01;
    let eta = h_factor_for_neighbours(60.0, 3);
    let centre = 0.5 * (side - 1) as f64 * dx;
    let nu = (3.0 * K_PA - 2.0 * G_PA) / (2.0 * (3.0 * K_PA + G_PA));
    let young = 9.0 * K_PA * G_PA / (3.0 * K_PA + G_PA);
    let sigma_y = 3f64.sqrt() * Y0_PA / (1.0 - FRICTION / 3f64.sqrt());
    assert!((sigma_y / 2.538e6 - 1.0).abs() < 1e-3);
    let eps_y = sigma_y / young;
    let t_end = 3.0e-4;
    let rate = 2.5 * eps_y / t_end; // yield at 40 % of the run
    let grad = [-rate, nu * rate, nu * rate];

    let mut p = Particles::default();
    let mut interior = Vec::new();
    for k in 0..side {
        for j in 0..side {
            for i in 0..side {
                // Full kernel support (2h ≈ 2.4 dx) inside the block: 3 layers from each face.
                if [i, j, k].iter().all(|&c| (3..side - 3).contains(&c)) {
                    interior.push(p.len());
                }
                let x = [i as f64 * dx, j as f64 * dx, k as f64 * dx];
                let v = std::array::from_fn(|a| grad[a] * (x[a] - centre));
                p.push(x, v, RHO0 * dx.powi(3), RHO0, 2.5e5, eta * dx, 0);
            }
        }
    }
    let n = p.len();
    let dp = DruckerPrager {
        cohesion_pa: Y0_PA,
        friction: FRICTION,
        yield_limit_pa: 1e9,
        yield_convention: YieldConvention::SqrtJ2,
    };
    let strength = StrengthModel::DruckerPrager(dp);
    let solids = vec![Some(SolidMaterial {
        shear_modulus_pa: G_PA,
        strength: strength.clone(),
        damage: 1.0,
        fracture: None,
        weakening: None,
    })];
    let materials = vec![SphMaterial {
        name: "rock".into(),
        eos: Eos::Murnaghan(Murnaghan {
            rho0_kgm3: RHO0,
            k0_pa: K_PA,
            n: 5.5,
            rho_limit: 0.0,
        }),
        viscosity: ViscosityParams::default(),
    }];
    let config = common::element_test_config(3, eta, dx, 512);
    let mut sim = Simulation::with_solids(p, materials, solids, config).unwrap();
    sim.fixed_velocity = vec![true; n];

    let mut first_yield: Vec<Option<(f64, f64)>> = vec![None; interior.len()];
    let mut worst_e = 0.0f64;
    let mut steps = 0;
    while sim.time_s < t_end {
        sim.advance(t_end - sim.time_s).unwrap();
        steps += 1;
        // Every particle, every step: on or below the surface after the return.
        let s = sim.particles.deviatoric_stress();
        for (i, si) in s.iter().enumerate() {
            let pr = sim.particles.pressure_pa[i];
            let y = strength.yield_strength_pa(pr, 1.0);
            let m = YieldConvention::SqrtJ2.measure(si);
            assert!(
                m <= y * (1.0 + 1e-12),
                "step {steps}: particle {i} has √J2 = {m} > Y = {y}"
            );
        }
        let strain = rate * sim.time_s;
        for (k, &i) in interior.iter().enumerate() {
            let pr = sim.particles.pressure_pa[i];
            let axial = pr - s[i][0][0]; // compression positive
            let lateral = pr - s[i][1][1];
            let on_surface = YieldConvention::SqrtJ2.measure(&s[i])
                >= strength.yield_strength_pa(pr, 1.0) * (1.0 - 1e-9);
            if on_surface {
                first_yield[k].get_or_insert((axial, lateral));
            } else if first_yield[k].is_none() && strain > 0.2 * eps_y {
                // Elastic branch: Young's modulus and no lateral stress.
                let e = axial / strain;
                worst_e = worst_e.max((e / young - 1.0).abs());
                assert!(
                    lateral.abs() < 0.02 * axial,
                    "lateral {lateral} axial {axial}"
                );
            }
        }
    }
    let mut worst = 0.0f64;
    for (k, fy) in first_yield.iter().enumerate() {
        let (axial, lateral) = fy.unwrap_or_else(|| panic!("interior particle {k} never yielded"));
        worst = worst.max((axial / sigma_y - 1.0).abs());
        assert!(lateral.abs() < 0.02 * sigma_y, "lateral {lateral}");
    }
    eprintln!(
        "{steps} steps; elastic modulus within {worst_e:.2e} of E; first yield at σ_axial \
         within {worst:.2e} of σ_y = {sigma_y:.4e} Pa"
    );
    assert!(worst_e < 0.02, "Young's modulus off by {worst_e}");
    assert!(worst < 0.02, "yield stress off by {worst}");
}
