//! Self-gravity coupled into the solver (validation.md §10): a homogeneous fluid sphere relaxed
//! with damping under its own gravity reaches rest, and its pressure follows the lithostatic
//! profile P(r) = (2π/3)Gρ²(R² − r²) within 10 % for r < 0.8R. Dimensionless units (G = 1,
//! ρ = 1, R = 1) with a stiff linear EOS (K = 200, so the compression is ~1 %).

use ejecta::sph::relaxation::{Relaxation, relax};
use ejecta::sph::scenario::Scenario;
use std::path::Path;

const SPHERE: &str = r#"
[run]
dimension = 3
end_time_s = 1.0

[sph]
target_neighbours = 60

[gravity]
type = "self"
opening_angle = 0.3
softening_m = 0.1
g = 1.0

[materials.fluid]
eos = { type = "murnaghan", rho0_kgm3 = 1.0, k0_pa = 200.0, n = 1.0 }
viscosity = { alpha = 1.0, beta = 2.0 }

[[initial]]
type = "lattice"
material = "fluid"
region = { shape = "sphere", center_m = [0.0, 0.0, 0.0], radius_m = 1.0 }
spacing_m = 0.125
density_kgm3 = 1.0
internal_energy_jkg = 0.0
"#;

#[test]
fn relaxed_sphere_is_lithostatic_and_at_rest() {
    let scenario = Scenario::from_toml(SPHERE, Path::new("sphere.toml")).unwrap();
    let setup = scenario
        .build(Path::new("sphere.toml"), Path::new("."))
        .unwrap();
    let mut sim = setup.into_simulation().unwrap();
    sim.gravity = scenario.gravity;
    // Sound crossing R/c = 1/√200 ≈ 0.07; τ = 0.4 damps the slow gravity modes (ω ~ 2.5)
    // near critically, 3 time units = 40 crossings.
    let r = Relaxation {
        duration_s: 3.0,
        damping_time_s: 0.4,
    };
    let report = relax(&mut sim, &r, |_| {}).unwrap();
    // The free-fall speed √(Gρ)R is 1 here (0.030 m/s for Dimorphos, R = 75.6 m, ρ = 2400).
    // A strengthless SPH fluid keeps a weak steady circulation against the damping (particle
    // disorder, ~1e-3 of g; the same with θ = 0.3, so not the tree): the largest speed left
    // is 3.6e-3, i.e. 1.1e-4 m/s at Dimorphos scale, at physics.md's 1e-4 m/s gate. The
    // Dimorphos target with its frictional matrix relaxes to 2e-9 m/s (docs/validation.md).
    assert!(report.residual_speed_ms < 5e-3, "{report:?}");
    let p = &sim.particles;
    let n = p.len();
    let rho: f64 = p.mass_kg.iter().sum::<f64>() / (4.0 / 3.0 * std::f64::consts::PI);
    let mut bins = [(0.0f64, 0usize); 4];
    for i in 0..n {
        let x = p.position_m[i];
        let rr = (x[0] * x[0] + x[1] * x[1] + x[2] * x[2]).sqrt();
        if rr < 0.8 {
            let b = ((rr / 0.2) as usize).min(3);
            let exact = 2.0 * std::f64::consts::PI / 3.0 * rho * rho * (1.0 - rr * rr);
            bins[b].0 += p.pressure_pa[i] / exact;
            bins[b].1 += 1;
        }
    }
    for (k, (sum, count)) in bins.iter().enumerate() {
        let ratio = sum / *count as f64;
        assert!(
            (ratio - 1.0).abs() < 0.10,
            "bin {k}: P/P_exact = {ratio:.3} over {count}"
        );
    }
    // The gravitational energy is that of a homogeneous sphere, −(3/5)GM²/R, within 5 %.
    let m: f64 = p.mass_kg.iter().sum();
    let e = sim.gravitational_energy_j();
    assert!(
        (e / (-0.6 * m * m) - 1.0).abs() < 0.05,
        "E_grav = {e}, M = {m}"
    );
}

#[test]
fn a_cached_field_is_renewed_on_both_its_step_and_its_time_schedule() {
    use ejecta::sph::gravity::{GRAVITY_FIELDS, GRAVITY_TIME_FIELD, GravityModel};
    let toml = SPHERE.replace(
        "g = 1.0\n",
        "g = 1.0\nupdate_every_steps = 3\nupdate_every_s = 0.01\n",
    );
    let scenario = Scenario::from_toml(&toml, Path::new("sphere.toml")).unwrap();
    let GravityModel::SelfGravity(settings) = scenario.gravity else {
        panic!("self-gravity expected");
    };
    assert_eq!(settings.update_every_s, 0.01);
    let setup = scenario
        .build(Path::new("sphere.toml"), Path::new("."))
        .unwrap();
    let mut sim = setup.into_simulation().unwrap();
    sim.gravity = scenario.gravity;
    sim.refresh().unwrap();
    let computed_at = |sim: &ejecta::sph::integrator::Simulation| {
        sim.particles.field(GRAVITY_TIME_FIELD).unwrap()[0]
    };
    assert_eq!(computed_at(&sim), 0.0);
    let (mut last, mut renewals, mut skipped_on_time) = (0.0, 0, 0);
    for _ in 0..60 {
        let (step, start) = (sim.step, sim.time_s);
        let fresh = sim
            .gravity
            .field(&sim.particles.position_m, &sim.particles.mass_kg, &[])
            .acceleration_ms2;
        sim.advance(f64::INFINITY).unwrap();
        let due = step % 3 == 0 && start - last >= 0.01;
        skipped_on_time += usize::from(step % 3 == 0 && !due);
        if due {
            renewals += 1;
            last = start;
            // Renewed with the field at the step's start.
            assert_eq!(sim.particles.vector_field(&GRAVITY_FIELDS).unwrap(), fresh);
        }
        assert_eq!(computed_at(&sim), last, "step {step} at t = {start}");
    }
    // Both schedules held it back: the time at some multiples of 3, the step count otherwise.
    assert!(
        renewals >= 3 && skipped_on_time >= 3,
        "{renewals} renewals, {skipped_on_time} skipped"
    );
}
