//! Grady–Kipp tensile fracture through the solver (physics.md §6, validation.md §9): a 1D
//! basalt rod whose end particles are driven apart at a prescribed speed v.
//!
//! Each end launches a tensile wave of stress ρc_L v, i.e. local strain ε_w = ρc_L v/E_Y. The
//! Weibull set is calibrated so that the weakest flaw of the rod activates at ε_1 = 1.5 ε_w:
//! no flaw can activate before the two waves meet in the middle (t_meet = L/(2c_L)), where
//! the strain doubles, so the first damage must appear there. The pulled rod then breaks:
//! D reaches 1 and the broken particles carry no tension, and the ends separate. Driving the
//! ends together instead gives the same strains in compression and no damage at all.

use ejecta::sph::derivatives::{DensityMode, RhsConfig};
use ejecta::sph::eos::{Eos, Murnaghan};
use ejecta::sph::fracture::grady_kipp::young_modulus_pa;
use ejecta::sph::fracture::{DAMAGE_FIELD, Weibull};
use ejecta::sph::integrator::{Simulation, SolverConfig, TimeStepConfig, h_factor_for_neighbours};
use ejecta::sph::interactions::ViscosityParams;
use ejecta::sph::kernel::{Kernel, KernelKind};
use ejecta::sph::material_table::{SolidMaterial, SphMaterial};
use ejecta::sph::particles::Particles;
use ejecta::sph::strength::{StrengthModel, VonMises, tensor};

const K_PA: f64 = 26.7e9;
const G_PA: f64 = 22.7e9;
const RHO0: f64 = 2700.0;
const N: usize = 200;
const DX_M: f64 = 5e-4;
/// Driven particles at each end (one kernel support, 2h = 4 dx).
const DRIVEN: usize = 4;
/// Pull speed of each end (m/s).
const V_MS: f64 = 0.5;
/// Weibull exponent (Benz & Asphaug 1999 basalt, physics.md §6).
const M_WEIBULL: f64 = 9.0;

fn c_l() -> f64 {
    ((K_PA + 4.0 * G_PA / 3.0) / RHO0).sqrt()
}

fn length_m() -> f64 {
    (N - 1) as f64 * DX_M
}

/// Strain of one end's wave, ρc_L v/E_Y.
fn wave_strain() -> f64 {
    RHO0 * c_l() * V_MS / young_modulus_pa(K_PA, G_PA)
}

/// The rod, its ends driven apart (`sign` = 1) or together (`sign` = −1), flaws from `seed`.
fn rod(sign: f64, seed: u64) -> Simulation {
    let eta = h_factor_for_neighbours(8.0, 1);
    let mut p = Particles::default();
    for i in 0..N {
        let v = if i < DRIVEN {
            -sign * V_MS
        } else if i >= N - DRIVEN {
            sign * V_MS
        } else {
            0.0
        };
        p.push(
            [i as f64 * DX_M, 0.0, 0.0],
            [v, 0.0, 0.0],
            RHO0 * DX_M,
            RHO0,
            2.5e5,
            eta * DX_M,
            0,
        );
    }
    let materials = vec![SphMaterial {
        name: "basalt".into(),
        eos: Eos::Murnaghan(Murnaghan {
            rho0_kgm3: RHO0,
            k0_pa: K_PA,
            n: 1.0,
            rho_limit: 0.0,
        }),
        viscosity: ViscosityParams::default(),
    }];
    let ey = young_modulus_pa(K_PA, G_PA);
    // 1D: the particle "volume" m/ρ0 is a length, the rod's total is N·dx.
    let weibull = Weibull {
        seed,
        ..Weibull::calibrated(1.5 * wave_strain() * ey, ey, N as f64 * DX_M, M_WEIBULL)
    };
    // Elastic until damaged: Y far above the stresses here, (1 − D)Y → 0 at D = 1.
    let solids = vec![Some(SolidMaterial {
        shear_modulus_pa: G_PA,
        strength: StrengthModel::VonMises(VonMises {
            yield_strength_pa: 1e10,
        }),
        damage: 0.0,
        fracture: Some(weibull),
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
        h_min_m: 0.1 * eta * DX_M,
        h_max_m: 10.0 * eta * DX_M,
        neighbour_skin: ejecta::sph::integrator::DEFAULT_NEIGHBOUR_SKIN,
    };
    let mut sim = Simulation::with_solids(p, materials, solids, config).unwrap();
    sim.fixed_velocity = (0..N).map(|i| !(DRIVEN..N - DRIVEN).contains(&i)).collect();
    sim
}

fn damage(sim: &Simulation) -> &[f64] {
    sim.particles.field(DAMAGE_FIELD).expect("damage field")
}

/// σ_xx (tension positive) of particle `i`.
fn sigma_xx(sim: &Simulation, s: &[tensor::Tensor3], i: usize) -> f64 {
    s[i][0][0] - sim.particles.pressure_pa[i]
}

#[test]
fn pulled_rod_cracks_in_the_middle_and_breaks() {
    let mut sim = rod(1.0, 11);
    let ey = young_modulus_pa(K_PA, G_PA);
    let eps1 = 1.5 * wave_strain();
    // Every particle holds at least one flaw, and the weakest is ε_1.
    let fr = sim.fracture().expect("fracture state");
    let weakest = (0..N)
        .map(|i| {
            let t = fr.thresholds(&sim.particles, i);
            assert!(!t.is_empty(), "particle {i} has no flaw");
            t[0]
        })
        .fold(f64::INFINITY, f64::min);
    assert!((weakest / eps1 - 1.0).abs() < 1e-12, "{weakest} vs {eps1}");
    assert!(damage(&sim).iter().all(|&d| d == 0.0));

    let t_meet = 0.5 * length_m() / c_l();
    let t_end = 8.0 * t_meet;
    let mut first: Option<(f64, usize)> = None;
    let mut broken_at = None;
    let mut damage_limited = 0;
    while sim.time_s < t_end {
        let lim = sim.advance(t_end - sim.time_s).unwrap();
        if lim.limiter.to_string() == "damage growth" {
            damage_limited += 1;
        }
        let d = damage(&sim);
        if first.is_none()
            && let Some(i) = (0..N).find(|&i| d[i] > 0.0)
        {
            first = Some((sim.time_s, i));
        }
        if broken_at.is_none() && d.contains(&1.0) {
            broken_at = Some(sim.time_s);
        }
        // Damage never heals, and is in [0, 1].
        assert!(d.iter().all(|&x| (0.0..=1.0).contains(&x)));
    }
    let (t_first, i_first) = first.expect("the rod never damaged");
    let x_first = sim.particles.position_m[i_first][0];
    let h = sim.particles.smoothing_length_m[i_first];
    let zone = c_l() * (t_first - t_meet).max(0.0) + 4.0 * h;
    eprintln!(
        "first damage at t = {:.3} t_meet, particle {i_first} (x = {:.4} m, L/2 = {:.4} m, \
         allowed zone ±{zone:.4} m); {} steps, {damage_limited} limited by damage growth",
        t_first / t_meet,
        x_first,
        0.5 * length_m(),
        sim.step
    );
    // No flaw can activate before the waves overlap (front smeared over ~2h): t ≥ 0.9 t_meet.
    assert!(
        t_first > 0.9 * t_meet,
        "damage at {} t_meet",
        t_first / t_meet
    );
    let x_mid = 0.5 * (N - 1) as f64 * DX_M;
    assert!(
        (x_first - x_mid).abs() < zone,
        "first damage at x = {x_first}, outside the doubled-strain zone"
    );
    let t_broken = broken_at.expect("D never reached 1");
    let d = damage(&sim);
    let cracked: Vec<usize> = (0..N).filter(|&i| d[i] == 1.0).collect();
    let x_crack: Vec<f64> = cracked
        .iter()
        .map(|&i| sim.particles.position_m[i][0])
        .collect();
    eprintln!(
        "D = 1 first at t = {:.3} t_meet; at the end {} particles fully damaged at x = {x_crack:.4?}",
        t_broken / t_meet,
        cracked.len()
    );
    assert!(
        damage_limited > 0,
        "the damage criterion never limited the step"
    );
    // Fully damaged particles carry no tension: P ≥ 0 and S = 0.
    let s = sim.particles.deviatoric_stress();
    for &i in &cracked {
        assert!(sim.particles.pressure_pa[i] >= 0.0, "particle {i}");
        assert_eq!(s[i], tensor::ZERO, "particle {i}");
    }
    // Broken: the imposed extension 2vt localises in the cracks. An intact rod would spread
    // it over all N − 1 gaps (1/199 each); here one gap next to a crack takes a large share.
    let extension = 2.0 * V_MS * sim.time_s;
    let (k_gap, opening) = sim
        .particles
        .position_m
        .windows(2)
        .map(|w| w[1][0] - w[0][0] - DX_M)
        .enumerate()
        .fold(
            (0, f64::NEG_INFINITY),
            |a, (k, g)| if g > a.1 { (k, g) } else { a },
        );
    eprintln!(
        "largest opening {:.3} of the imposed extension {extension:.3e} m, between particles \
         {k_gap} and {}",
        opening / extension,
        k_gap + 1
    );
    assert!(
        opening > 0.25 * extension,
        "largest opening only {} of the extension",
        opening / extension
    );
    assert!(
        cracked.iter().any(|&c| c.abs_diff(k_gap) <= 2),
        "the opening gap {k_gap} is not at a crack"
    );
    // Away from the crack the rod has unloaded: the tension left is below the strength.
    let crack_zone = |i: usize| cracked.iter().any(|&c| c.abs_diff(i) <= 4);
    let worst = (DRIVEN..N - DRIVEN)
        .filter(|&i| !crack_zone(i))
        .map(|i| sigma_xx(&sim, &s, i))
        .fold(f64::NEG_INFINITY, f64::max);
    eprintln!(
        "largest σ_xx away from the crack {worst:.3e} Pa (ε_1 E_Y = {:.3e} Pa)",
        eps1 * ey
    );
    assert!(worst < eps1 * ey, "rod still loaded: {worst}");
}

#[test]
fn compression_alone_does_not_damage() {
    let mut sim = rod(-1.0, 11);
    let ey = young_modulus_pa(K_PA, G_PA);
    let t_end = 3.0 * length_m() / c_l();
    let mut most_compressive = 0.0f64;
    while sim.time_s < t_end {
        sim.advance(t_end - sim.time_s).unwrap();
        let s = sim.particles.deviatoric_stress();
        for i in 0..N {
            most_compressive = most_compressive.min(sigma_xx(&sim, &s, i));
        }
        assert!(damage(&sim).iter().all(|&d| d == 0.0), "step {}", sim.step);
    }
    // The compressive strain exceeds the weakest flaw's, so a sign error would damage.
    let eps1 = 1.5 * wave_strain();
    eprintln!(
        "most compressive σ_xx = {most_compressive:.3e} Pa = {:.2} ε_1 E_Y",
        -most_compressive / (eps1 * ey)
    );
    assert!(-most_compressive > 1.2 * eps1 * ey);
}

/// Runs `steps` steps of the pulled rod.
fn run_steps(sim: &mut Simulation, steps: usize) {
    for _ in 0..steps {
        sim.advance(f64::INFINITY).unwrap();
    }
}

#[test]
fn resume_thread_count_and_neighbour_skin_are_bit_identical_with_fracture() {
    // Up to well into the damage growth (first damage at ≈ 1 t_meet ≈ 370 steps).
    let (before, after) = (600, 300);
    let pool = |k| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(k)
            .build()
            .unwrap()
    };
    let mut one = rod(1.0, 3);
    pool(1).install(|| run_steps(&mut one, before));
    let mut two = rod(1.0, 3);
    pool(2).install(|| run_steps(&mut two, before));
    assert!(
        damage(&one).iter().any(|&d| d > 0.0),
        "no damage yet at step {before}"
    );
    assert_eq!(one.particles, two.particles, "1 vs 2 threads differ");
    // Neighbour lists searched at every step instead of reused: the same bits.
    let mut direct = rod(1.0, 3);
    direct.config.neighbour_skin = 0.0;
    run_steps(&mut direct, before);
    assert!(direct.neighbour_searches() > one.neighbour_searches());
    assert_eq!(
        direct.particles, one.particles,
        "the skin changed the result"
    );

    // Resume from the state at `before` (what a checkpoint stores): the flaws are drawn again
    // from the seed, identical, and the continuation is bit-identical.
    let fresh = rod(1.0, 3);
    let mut resumed = Simulation::restore(
        one.particles.clone(),
        fresh.materials.clone(),
        fresh.solids.clone(),
        fresh.config,
        one.time_s,
        one.step,
        one.derivatives().clone(),
        fresh.porosity.clone(),
        fresh.artificial_stress,
    )
    .unwrap();
    resumed.fixed_velocity = fresh.fixed_velocity.clone();
    assert_eq!(resumed.fracture(), one.fracture());
    run_steps(&mut one, after);
    run_steps(&mut resumed, after);
    assert_eq!(resumed.step, one.step);
    assert_eq!(
        resumed.particles, one.particles,
        "resume is not bit-identical"
    );

    // Another seed gives other flaws and another damage pattern.
    let other = rod(1.0, 4);
    assert_ne!(other.fracture(), fresh.fracture());
}
