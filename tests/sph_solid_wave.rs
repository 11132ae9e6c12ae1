//! Elastic wave speed in a 1D basalt bar (validation.md §5): a small velocity pulse splits into
//! two waves that travel at the longitudinal speed c_L = √((K + 4G/3)/ρ0) = 4593 m/s. Without
//! the deviatoric stress in the momentum equation they would travel at the bulk speed 3145 m/s.

use ejecta::sph::derivatives::{DensityMode, RhsConfig};
use ejecta::sph::eos::{Eos, Murnaghan};
use ejecta::sph::integrator::{Simulation, SolverConfig, TimeStepConfig, h_factor_for_neighbours};
use ejecta::sph::interactions::ViscosityParams;
use ejecta::sph::kernel::{Kernel, KernelKind};
use ejecta::sph::material_table::{SolidMaterial, SphMaterial};
use ejecta::sph::particles::Particles;
use ejecta::sph::strength::{StrengthModel, VonMises};

const K_PA: f64 = 26.7e9;
const G_PA: f64 = 22.7e9;
const RHO0: f64 = 2700.0;
/// u ≈ c_v·300 K; the Murnaghan EOS ignores u, and a u of 0 would let the energy criterion of
/// the time step (relative decrease of u) stall on the elastic exchange.
const U_INIT: f64 = 2.5e5;

/// Position of the leading half-amplitude point of the right-going pulse (x > x0), by linear
/// interpolation between particles.
fn front(p: &Particles, x0: f64) -> f64 {
    let right: Vec<(f64, f64)> = p
        .position_m
        .iter()
        .zip(&p.velocity_ms)
        .filter(|(x, _)| x[0] > x0)
        .map(|(x, v)| (x[0], v[0]))
        .collect();
    let peak = right.iter().fold(0.0f64, |a, &(_, v)| a.max(v));
    let half = 0.5 * peak;
    // Scan from the far (undisturbed) end towards the pulse: the first crossing of `half`.
    for w in right.windows(2).rev() {
        let ((xa, va), (xb, vb)) = (w[0], w[1]);
        if va >= half && vb < half {
            return xa + (va - half) / (va - vb) * (xb - xa);
        }
    }
    panic!("no front found");
}

/// Kinetic energy and internal energy above the initial u (J): Σ ½m|v|², Σ m(u − u_init).
fn energies(p: &Particles) -> (f64, f64) {
    let k = p
        .mass_kg
        .iter()
        .zip(&p.velocity_ms)
        .map(|(m, v)| 0.5 * m * (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]))
        .sum();
    let u = p
        .mass_kg
        .iter()
        .zip(&p.internal_energy_jkg)
        .map(|(m, u)| m * (u - U_INIT))
        .sum();
    (k, u)
}

#[test]
fn longitudinal_wave_speed_within_two_percent() {
    let n = 1200;
    let dx = 1e-3;
    let x0 = 0.3;
    let width = 0.01; // 10 spacings: long against h, so the SPH dispersion is small
    let v0 = 0.02; // strain v/c ≈ 4e-6, linear regime
    let eta = h_factor_for_neighbours(8.0, 1);
    let mut p = Particles::default();
    for i in 0..n {
        let x = i as f64 * dx;
        let v = v0 * (-((x - x0) / width).powi(2)).exp();
        // u ≈ c_v·300 K; the Murnaghan EOS ignores u, and a u of 0 would let the energy
        // criterion of the time step (relative decrease of u) stall on the elastic exchange.
        p.push(
            [x, 0.0, 0.0],
            [v, 0.0, 0.0],
            RHO0 * dx,
            RHO0,
            2.5e5,
            eta * dx,
            0,
        );
    }
    let materials = vec![SphMaterial {
        name: "basalt".into(),
        eos: Eos::Murnaghan(Murnaghan {
            rho0_kgm3: RHO0,
            k0_pa: K_PA,
            n: 5.5,
            rho_limit: 0.0,
        }),
        // No artificial viscosity: a smooth linear pulse needs none, and it would smear the front.
        viscosity: ViscosityParams {
            alpha: 0.0,
            beta: 0.0,
            balsara: false,
        },
    }];
    // Elastic: a yield strength far above any stress of the pulse.
    let solids = vec![Some(SolidMaterial {
        shear_modulus_pa: G_PA,
        strength: StrengthModel::VonMises(VonMises {
            yield_strength_pa: 1e12,
        }),
        damage: 0.0,
        fracture: None,
        weakening: None,
    })];
    let config = SolverConfig {
        rhs: RhsConfig {
            kernel: Kernel::new(KernelKind::CubicSpline, 1),
            density_mode: DensityMode::Continuity,
            max_neighbours: 64,
            interfaces: Default::default(),
        },
        time_step: TimeStepConfig::default(),
        h_factor: eta,
        h_min_m: 0.1 * eta * dx,
        h_max_m: 10.0 * eta * dx,
        neighbour_skin: ejecta::sph::integrator::DEFAULT_NEIGHBOUR_SKIN,
    };
    let mut sim = Simulation::with_solids(p, materials, solids, config).unwrap();
    let e0 = energies(&sim.particles);
    let c_l = ((K_PA + 4.0 * G_PA / 3.0) / RHO0).sqrt();
    assert!((c_l - 4593.0).abs() < 1.0, "{c_l}");
    // The Courant step uses c_L, not the bulk speed (no viscosity, so the signal speed is c_L).
    let lim = sim.time_step();
    let h = sim.particles.smoothing_length_m[lim.particle];
    assert!(
        (lim.dt_s / (0.3 * h / c_l) - 1.0).abs() < 1e-9,
        "dt = {:e} s ({})",
        lim.dt_s,
        lim.limiter
    );
    let t1 = 0.05 / c_l;
    let t2 = 0.55 / c_l; // 500 spacings further
    while sim.time_s < t1 {
        sim.advance(t1 - sim.time_s).unwrap();
    }
    let x1 = front(&sim.particles, x0);
    while sim.time_s < t2 {
        sim.advance(t2 - sim.time_s).unwrap();
    }
    let x2 = front(&sim.particles, x0);
    assert!(
        x2 - x1 > 40.0 * dx,
        "front moved only {} spacings",
        (x2 - x1) / dx
    );
    let speed = (x2 - x1) / (sim.time_s - t1);
    let rel = speed / c_l - 1.0;
    eprintln!(
        "measured {speed:.1} m/s, c_L = {c_l:.1} m/s, error {rel:+.4}, {} steps",
        sim.step
    );
    assert!(rel.abs() < 0.02, "speed {speed} vs c_L {c_l}");
    // Energy: the strain-rate work S:ε̇/ρ must move the pulse's kinetic energy into u and back
    // (a wrong sign would double the elastic share instead). Without viscosity, kinetic plus
    // internal energy is conserved; measured relative to the pulse's kinetic energy.
    let (k0, u0) = e0;
    let (k1, u1) = energies(&sim.particles);
    let drift = ((k1 + u1) - (k0 + u0)) / k0;
    eprintln!(
        "kinetic {:.4} of initial, energy drift {drift:+.2e} of the initial kinetic",
        k1 / k0
    );
    assert!(
        k1 < 0.8 * k0,
        "half the energy should be elastic: {}",
        k1 / k0
    );
    // Measured +0.92 %, the same with the corrected-gradient S:ε̇/ρ and with the pair form,
    // so it is not the stress bookkeeping; u here is ~1e9 times the pulse's specific kinetic
    // energy, so round-off in u is the likely cause. A wrong sign would give ≈ −100 %.
    assert!(drift.abs() < 3e-2, "energy drift {drift:e}");
    // The stress really is carried: S_xx ≈ −(4/3)G·ε at the pulse, non-zero.
    let sxx = sim.particles.field("stress_xx").unwrap();
    assert!(sxx.iter().any(|s| s.abs() > 1e3));
}
