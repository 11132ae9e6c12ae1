//! P-α compaction through the solver (validation.md §8): a quasi-static 1D compaction. Every
//! particle of a porous column has the prescribed velocity v = −ε̇(x − x_c), so the column
//! shortens uniformly while the solver integrates ρ by continuity and projects the distension
//! onto the crush curve at every evaluation. The interior must follow the crush curve α(P)
//! and the independent quasi-static solution at the exact bulk density ρ0/(1 − ε̇t) within
//! 2 %, reach full compaction, and α may never increase in any particle on any step. A run
//! resumed from a checkpoint and a run on one thread must repeat the run bit for bit.

use ejecta::sph::artificial_stress::ArtificialStress;
use ejecta::sph::derivatives::{DensityMode, RhsConfig};
use ejecta::sph::eos::{Eos, EquationOfState, Murnaghan};
use ejecta::sph::integrator::{Simulation, SolverConfig, TimeStepConfig, h_factor_for_neighbours};
use ejecta::sph::interactions::ViscosityParams;
use ejecta::sph::io::checkpoint::{self, Checkpoint};
use ejecta::sph::kernel::{Kernel, KernelKind};
use ejecta::sph::material_table::{SolidMaterial, SphMaterial};
use ejecta::sph::particles::{DISTENSION_FIELD, Particles};
use ejecta::sph::porosity::{CrushCurve, PAlpha};
use ejecta::sph::strength::{StrengthModel, VonMises};

/// Matrix: basalt-like Murnaghan (K0 = 26.7 GPa, n = 5.5).
const RHO_S0: f64 = 2700.0;
const K0_PA: f64 = 26.7e9;
const N_MURN: f64 = 5.5;
const N_PART: usize = 60;
const DX_M: f64 = 0.01;
/// Total engineering strain: past full compaction (≈ 0.25 for these parameters).
const STRAIN_END: f64 = 0.3;
const T_END_S: f64 = 2.0e-3;

/// Porous basalt of physics.md §4 (α0 = 1.25, P_e = 200 MPa, P_s = 2 GPa, c_e = 1500 m/s).
fn porous_basalt() -> PAlpha {
    PAlpha {
        alpha0: 1.25,
        elastic_limit_pa: 200e6,
        full_compaction_pa: 2e9,
        crush_curve: CrushCurve::Quadratic,
        porous_sound_speed_ms: 1500.0,
    }
}

fn matrix() -> Eos {
    Eos::Murnaghan(Murnaghan {
        rho0_kgm3: RHO_S0,
        k0_pa: K0_PA,
        n: N_MURN,
        rho_limit: 0.0,
    })
}

fn column(solids: Vec<Option<SolidMaterial>>) -> Simulation {
    let pa = porous_basalt();
    let rho0 = RHO_S0 / pa.alpha0;
    let eta = h_factor_for_neighbours(4.0, 1);
    let centre = 0.5 * (N_PART - 1) as f64 * DX_M;
    let rate = STRAIN_END / T_END_S;
    let mut p = Particles::default();
    for i in 0..N_PART {
        let x = i as f64 * DX_M;
        let v = -rate * (x - centre);
        p.push(
            [x, 0.0, 0.0],
            [v, 0.0, 0.0],
            rho0 * DX_M,
            rho0,
            1.0e3,
            eta * DX_M,
            0,
        );
    }
    let materials = vec![SphMaterial {
        name: "porous-basalt".into(),
        eos: matrix(),
        viscosity: ViscosityParams::default(),
    }];
    let config = SolverConfig {
        rhs: RhsConfig {
            kernel: Kernel::new(KernelKind::CubicSpline, 1),
            density_mode: DensityMode::Continuity,
            max_neighbours: 64,
            interfaces: Default::default(),
        },
        time_step: TimeStepConfig::default(),
        h_factor: eta,
        h_min_m: 0.01 * eta * DX_M,
        h_max_m: 10.0 * eta * DX_M,
        neighbour_skin: ejecta::sph::integrator::DEFAULT_NEIGHBOUR_SKIN,
    };
    let mut sim = Simulation::with_models(
        p,
        materials,
        solids,
        vec![Some(pa)],
        ArtificialStress::default(),
        config,
    )
    .unwrap();
    sim.fixed_velocity = vec![true; N_PART];
    sim
}

/// The quasi-static state at bulk density ρ, solved here by plain bisection (independent of
/// the model's Illinois solver): α = α_crush(P_s(αρ)/α), or α0 while P stays below P_e.
fn quasi_static_alpha(pa: &PAlpha, rho: f64) -> f64 {
    let eos = matrix();
    let g = |a: f64| a - pa.crush_alpha(eos.pressure_sound_speed(a * rho, 1.0e3).0 / a);
    if g(pa.alpha0) <= 0.0 {
        return pa.alpha0;
    }
    let (mut lo, mut hi) = (1.0, pa.alpha0);
    if g(lo) >= 0.0 {
        return 1.0;
    }
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if g(mid) > 0.0 {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    0.5 * (lo + hi)
}

fn alpha(sim: &Simulation) -> Vec<f64> {
    sim.particles.field(DISTENSION_FIELD).unwrap().to_vec()
}

#[test]
fn quasi_static_compaction_follows_the_crush_curve_and_never_reopens_pores() {
    let pa = porous_basalt();
    let rho0 = RHO_S0 / pa.alpha0;
    let rate = STRAIN_END / T_END_S;
    let mut sim = column(Vec::new());
    assert!(alpha(&sim).iter().all(|&a| a == pa.alpha0));
    // Interior: full kernel support (2h = 4 dx here) at the start, and still after shortening.
    let interior: Vec<usize> = (5..N_PART - 5).collect();
    let (mut worst_curve, mut worst_qs, mut worst_rho) = (0.0f64, 0.0f64, 0.0f64);
    let (mut steps, mut compacting, mut min_alpha) = (0, 0, f64::INFINITY);
    let mut checkpoint_bytes = None;
    while sim.time_s < T_END_S {
        let before = alpha(&sim);
        sim.advance(T_END_S - sim.time_s).unwrap();
        steps += 1;
        let after = alpha(&sim);
        for (i, (a0, a1)) in before.iter().zip(&after).enumerate() {
            assert!(a1 <= a0, "step {steps}: particle {i} α rose {a0} → {a1}");
            assert!(*a1 >= 1.0, "step {steps}: particle {i} α = {a1} < 1");
        }
        let rho_exact = rho0 / (1.0 - rate * sim.time_s);
        for &i in &interior {
            let (a, pr, rho) = (
                after[i],
                sim.particles.pressure_pa[i],
                sim.particles.density_kgm3[i],
            );
            min_alpha = min_alpha.min(a);
            worst_rho = worst_rho.max((rho / rho_exact - 1.0).abs());
            // Compacting states sit on the crush curve (relative to the porous excess α − 1
            // while α > 1, so the check does not vanish as α → 1).
            if pr > pa.elastic_limit_pa && a > 1.0 {
                compacting += 1;
                let dev = (a - pa.crush_alpha(pr)).abs() / (pa.alpha0 - 1.0);
                worst_curve = worst_curve.max(dev);
            }
            let a_qs = quasi_static_alpha(&pa, rho_exact);
            worst_qs = worst_qs.max((a - a_qs).abs() / (pa.alpha0 - 1.0));
        }
        if steps == 200 {
            checkpoint_bytes = Some(checkpoint::encode(&Checkpoint {
                scenario_sha256: [0; 32],
                step: sim.step,
                time_s: sim.time_s,
                next_output: 0,
                h_min_m: sim.config.h_min_m,
                h_max_m: sim.config.h_max_m,
                initial: Default::default(),
                particles: sim.particles.clone(),
                derivatives: sim.derivatives().clone(),
            }));
        }
    }
    eprintln!(
        "{steps} steps, {compacting} compacting samples: crush-curve deviation {worst_curve:.2e}, \
         quasi-static α deviation {worst_qs:.2e}, bulk density {worst_rho:.2e} (of (α0 − 1) and ρ), \
         final interior α_min = {min_alpha}"
    );
    assert!(compacting > 100, "too few compacting samples: {compacting}");
    assert!(worst_curve < 0.02, "off the crush curve by {worst_curve}");
    assert!(
        worst_qs < 0.02,
        "off the quasi-static solution by {worst_qs}"
    );
    assert!(worst_rho < 0.02, "bulk density off by {worst_rho}");
    assert_eq!(min_alpha, 1.0, "the column never fully compacted");

    // Resume from the checkpoint at step 200: bit-identical end state.
    let ck = checkpoint::decode(&checkpoint_bytes.unwrap()).unwrap();
    let fresh = column(Vec::new());
    let mut resumed = Simulation::restore(
        ck.particles,
        fresh.materials.clone(),
        fresh.solids.clone(),
        fresh.config,
        ck.time_s,
        ck.step,
        ck.derivatives,
        fresh.porosity.clone(),
        fresh.artificial_stress,
    )
    .unwrap();
    resumed.fixed_velocity = vec![true; N_PART];
    while resumed.time_s < T_END_S {
        resumed.advance(T_END_S - resumed.time_s).unwrap();
    }
    assert_eq!(resumed.step, sim.step);
    assert_eq!(
        resumed.particles, sim.particles,
        "resume is not bit-identical"
    );

    // One thread: bit-identical end state.
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let serial = pool.install(|| {
        let mut s = column(Vec::new());
        while s.time_s < T_END_S {
            s.advance(T_END_S - s.time_s).unwrap();
        }
        s
    });
    assert_eq!(
        serial.particles, sim.particles,
        "1 thread differs from N threads"
    );
}

/// The same column as a von Mises solid (G = 22.7 GPa, Y = 100 MPa). In 1D uniaxial strain
/// ∇v = −ε̇/(1 − ε̇t) and no compaction below P_e, the porous rate (f/α)·2G·dev ε̇ with f = 1,
/// α = α0 integrates to S_xx = (4/3)(G/α0)·ln(1 − ε̇t); it yields at |S_xx| = 2Y/3 (before
/// P reaches P_e) and stays there while the pores crush. The crush curve is unaffected (the
/// bulk P does not depend on S), and no particle may sit above the surface on any step.
#[test]
fn porous_solid_loads_with_the_porous_modulus_and_compacts_at_yield() {
    const G_PA: f64 = 22.7e9;
    const Y_PA: f64 = 100e6;
    let pa = porous_basalt();
    let rho0 = RHO_S0 / pa.alpha0;
    let rate = STRAIN_END / T_END_S;
    let strength = StrengthModel::VonMises(VonMises {
        yield_strength_pa: Y_PA,
    });
    let mut sim = column(vec![Some(SolidMaterial {
        shear_modulus_pa: G_PA,
        strength: strength.clone(),
        damage: 0.0,
        fracture: None,
        weakening: None,
    })]);
    let interior: Vec<usize> = (5..N_PART - 5).collect();
    let (mut worst_elastic, mut worst_plastic, mut worst_qs) = (0.0f64, 0.0f64, 0.0f64);
    let (mut elastic_samples, mut plastic_samples) = (0, 0);
    let mut steps = 0;
    while sim.time_s < T_END_S {
        let before = alpha(&sim);
        sim.advance(T_END_S - sim.time_s).unwrap();
        steps += 1;
        let after = alpha(&sim);
        assert!(before.iter().zip(&after).all(|(a0, a1)| a1 <= a0));
        let s = sim.particles.deviatoric_stress();
        for (i, si) in s.iter().enumerate() {
            let m = strength.convention().measure(si);
            let y = strength.yield_strength_pa(sim.particles.pressure_pa[i], 0.0);
            assert!(
                m <= y * (1.0 + 1e-12),
                "step {steps}: particle {i} {m} > {y}"
            );
        }
        let s_elastic = 4.0 / 3.0 * (G_PA / pa.alpha0) * (1.0 - rate * sim.time_s).ln();
        let rho_exact = rho0 / (1.0 - rate * sim.time_s);
        for &i in &interior {
            let sxx = s[i][0][0];
            if s_elastic.abs() < 0.9 * (2.0 / 3.0) * Y_PA {
                elastic_samples += 1;
                worst_elastic = worst_elastic.max((sxx / s_elastic - 1.0).abs());
            } else if s_elastic.abs() > 1.1 * (2.0 / 3.0) * Y_PA {
                plastic_samples += 1;
                worst_plastic = worst_plastic.max((sxx / (-2.0 / 3.0 * Y_PA) - 1.0).abs());
            }
            let a_qs = quasi_static_alpha(&pa, rho_exact);
            worst_qs = worst_qs.max((after[i] - a_qs).abs() / (pa.alpha0 - 1.0));
        }
    }
    eprintln!(
        "{steps} steps: elastic S_xx within {worst_elastic:.2e} of (4/3)(G/α0)ln(1 − ε̇t) \
         ({elastic_samples} samples), plastic S_xx within {worst_plastic:.2e} of −2Y/3 \
         ({plastic_samples}), α within {worst_qs:.2e}·(α0 − 1) of the quasi-static state"
    );
    assert!(elastic_samples > 100 && plastic_samples > 100);
    assert!(worst_elastic < 0.02, "elastic S off by {worst_elastic}");
    assert!(worst_plastic < 1e-6, "plastic S off by {worst_plastic}");
    assert!(
        worst_qs < 0.02,
        "α off the quasi-static state by {worst_qs}"
    );
    assert_eq!(
        alpha(&sim)[N_PART / 2],
        1.0,
        "the column never fully compacted"
    );
}
