//! Elastic energy at a density interface (docs/validation.md §6): an elastic sphere of dense
//! "boulder" (ρ = 3150 kg/m³), pre-compressed by 0.1 %, inside a shell of weak porous-like
//! matrix (ρ = 1250 kg/m³, Drucker–Prager with Y0 = 1 Pa), both in the DART late-stage form
//! (Murnaghan n = 1 at c = 30 m/s), no gravity, no projectile. The only energy in the system is
//! the boulder's elastic energy E_el; the kinetic energy can never exceed it.
//!
//! With the velocity gradient weighted by m_j/ρ_j (the form before session 4) the boulder's
//! surface particles gained energy from nothing at every step: the kinetic energy passed E_el
//! after 5 s and reached 700 E_el by 8 s while u went negative, the runaway of the weak DART
//! targets with boulders. With m_j/ρ_i (`strength::hooke::velocity_gradient_term`) it peaks at
//! ≈ 0.2 E_el and decays.

use std::path::Path;

use ejecta::sph::scenario::Scenario;

const RHO_BOULDER: f64 = 3150.0;
const K_BOULDER_PA: f64 = 2.835e6; // ρ0 c², c = 30 m/s
const COMPRESSION: f64 = 1.001;

const SCENARIO: &str = r#"
[run]
dimension = 3
end_time_s = 6.0

[sph]
density = "continuity"
target_neighbours = 60

[materials.matrix]
eos = { type = "murnaghan", rho0_kgm3 = 1250.0, k0_pa = 1.125e6, n = 1.0, rho_limit = 0.0 }
solid = { shear_modulus_pa = 1.2e6, initial_damage = 1.0, strength = { type = "drucker-prager", cohesion_pa = 1.0, friction = 0.5, yield_limit_pa = 1e9 } }

[materials.boulder]
eos = { type = "murnaghan", rho0_kgm3 = 3150.0, k0_pa = 2.835e6, n = 1.0, rho_limit = 0.0 }
solid = { shear_modulus_pa = 3.0e6, strength = { type = "von-mises", yield_strength_pa = 1e9 } }

[[initial]]
type = "lattice"
material = "boulder"
region = { shape = "sphere", center_m = [0, 0, 0], radius_m = 4.0 }
spacing_m = 1.0
density_kgm3 = 3153.15
internal_energy_jkg = 0.0

[[initial]]
type = "lattice"
material = "matrix"
region = { shape = "annulus", center_m = [0, 0, 0], inner_radius_m = 4.0, outer_radius_m = 8.0 }
spacing_m = 1.0
density_kgm3 = 1250.0
internal_energy_jkg = 0.0
"#;

/// Murnaghan n = 1 strain energy per unit mass at density ρ: ∫_{ρ0}^{ρ} P/ρ'² dρ'
/// = (K/ρ0)(ln(ρ/ρ0) + ρ0/ρ − 1).
fn strain_energy_jkg(rho: f64) -> f64 {
    let x = rho / RHO_BOULDER;
    K_BOULDER_PA / RHO_BOULDER * (x.ln() + 1.0 / x - 1.0)
}

#[test]
fn kinetic_energy_never_exceeds_the_stored_elastic_energy() {
    let path = Path::new("interface.toml");
    let setup = Scenario::from_toml(SCENARIO, path)
        .unwrap()
        .build(path, Path::new("."))
        .unwrap();
    let mut sim = setup.into_simulation().unwrap();
    let p = &sim.particles;
    let boulder: Vec<usize> = (0..p.len())
        .filter(|&i| p.density_kgm3[i] > 2000.0)
        .collect();
    let e_el: f64 = boulder
        .iter()
        .map(|&i| p.mass_kg[i] * strain_energy_jkg(p.density_kgm3[i]))
        .sum();
    // Every boulder particle starts at ρ0·COMPRESSION (the scenario's 3153.15 kg/m³).
    let boulder_mass: f64 = boulder.iter().map(|&i| p.mass_kg[i]).sum();
    let expect = boulder_mass * strain_energy_jkg(RHO_BOULDER * COMPRESSION);
    assert!(
        e_el > 100.0 && (e_el - expect).abs() <= 1e-9 * expect,
        "E_el = {e_el} J, expected {expect} J"
    );
    let mut peak = 0.0f64;
    while sim.time_s < 6.0 {
        sim.advance(6.0 - sim.time_s).unwrap();
        let k = sim.conserved().kinetic_energy_j;
        peak = peak.max(k);
        assert!(
            k <= e_el,
            "t = {:.2} s: kinetic energy {k:.3e} J exceeds the stored elastic energy {e_el:.3e} J",
            sim.time_s
        );
    }
    // The boulder does release its energy into motion (the check is not vacuous).
    assert!(
        peak > 1e-3 * e_el,
        "peak kinetic energy {peak:.3e} J of E_el {e_el:.3e} J"
    );
}
