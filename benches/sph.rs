//! Hydro step throughput: particle-steps per second of predictor–corrector steps (neighbour
//! lists + EOS + pair loop), ten consecutive steps per iteration, on a 3D lattice of ideal gas
//! under uniform compression (so the artificial viscosity is active), ~60 neighbours, for
//! N ≈ 1e4 and 1e5 on 1 and 2 threads.
//!
//! `cargo bench --bench sph` (add `-- --quick` for a fast look). Criterion reports the
//! throughput as elements/s = particle-steps/s. Set `SPH_BENCH_1E6=1` to include N = 1e6.
//!
//! The `solid_step` group times the full solid-physics step (deviatoric stress, Drucker–Prager
//! and Collins strength, P-α porosity, Grady–Kipp fracture) on N ≈ 1e5: a block of the
//! `regolith-matrix` library material hitting a block of `boulder-rock` at 20 m/s.

use std::hint::black_box;

use criterion::measurement::WallTime;
use criterion::{BenchmarkGroup, BenchmarkId, Criterion, Throughput};
use ejecta::sph::derivatives::{DensityMode, RhsConfig};
use ejecta::sph::eos::{Eos, IdealGas};
use ejecta::sph::integrator::Simulation;
use ejecta::sph::integrator::{SolverConfig, TimeStepConfig, h_factor_for_neighbours};
use ejecta::sph::interactions::ViscosityParams;
use ejecta::sph::kernel::{Kernel, KernelKind};
use ejecta::sph::material_table::SphMaterial;
use ejecta::sph::neighbours::find_neighbours;
use ejecta::sph::particles::Particles;
use ejecta::sph::scenario::Scenario;

fn lattice(side: usize) -> Simulation {
    let dx = 1.0 / side as f64;
    let eta = h_factor_for_neighbours(60.0, 3);
    let mut p = Particles::default();
    for k in 0..side {
        for j in 0..side {
            for i in 0..side {
                let x = [
                    (i as f64 + 0.5) * dx,
                    (j as f64 + 0.5) * dx,
                    (k as f64 + 0.5) * dx,
                ];
                let v = [-(x[0] - 0.5), -(x[1] - 0.5), -(x[2] - 0.5)];
                p.push(x, v, dx.powi(3), 1.0, 1.0, eta * dx, 0);
            }
        }
    }
    let config = SolverConfig {
        rhs: RhsConfig {
            kernel: Kernel::new(KernelKind::CubicSpline, 3),
            density_mode: DensityMode::Continuity,
            max_neighbours: 512,
            interfaces: Default::default(),
        },
        time_step: TimeStepConfig::default(),
        h_factor: eta,
        h_min_m: 0.1 * eta * dx,
        h_max_m: 10.0 * eta * dx,
        neighbour_skin: ejecta::sph::integrator::DEFAULT_NEIGHBOUR_SKIN,
    };
    let materials = vec![SphMaterial {
        name: "gas".into(),
        eos: Eos::IdealGas(IdealGas { gamma: 5.0 / 3.0 }),
        viscosity: ViscosityParams::default(),
    }];
    Simulation::new(p, materials, config).expect("lattice is valid")
}

/// Steps timed per iteration: the neighbour lists are searched afresh only when a particle
/// outruns their skin, so a single step would time either a search or none.
const STEPS: usize = 10;

/// `STEPS` consecutive steps of a copy of `sim` per iteration, on 1 and 2 threads, as
/// particle-steps/s.
fn bench_steps(group: &mut BenchmarkGroup<'_, WallTime>, sim: &Simulation) {
    let n = sim.particles.len();
    let pairs = sim.derivatives().pair_count as f64 / n as f64;
    let mut probe = sim.clone();
    let before = probe.neighbour_searches();
    for _ in 0..STEPS {
        probe.advance(f64::INFINITY).expect("probe step");
    }
    let searches = probe.neighbour_searches() - before;
    eprintln!(
        "N = {n}: {pairs:.1} neighbours per particle, {searches} neighbour searches in {STEPS} steps"
    );
    group.throughput(Throughput::Elements((n * STEPS) as u64));
    for threads in [1usize, 2] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("thread pool");
        group.bench_with_input(
            BenchmarkId::new(format!("{threads}-thread"), n),
            sim,
            |b, sim| {
                b.iter_batched_ref(
                    || sim.clone(),
                    |s| {
                        pool.install(|| {
                            for _ in 0..STEPS {
                                black_box(s.advance(f64::INFINITY).expect("bench step").dt_s);
                            }
                        })
                    },
                    criterion::BatchSize::LargeInput,
                )
            },
        );
    }
}

fn bench(c: &mut Criterion) {
    let mut sides = vec![22usize, 46];
    if std::env::var_os("SPH_BENCH_1E6").is_some() {
        sides.push(100);
    }
    let mut group = c.benchmark_group("hydro_step");
    group.sample_size(10);
    for side in sides {
        bench_steps(&mut group, &lattice(side));
    }
    group.finish();
}

/// The neighbour search alone (the part of the step that is not pair physics).
fn bench_neighbours(c: &mut Criterion) {
    let mut group = c.benchmark_group("neighbour_search");
    group.sample_size(10);
    let sim = lattice(46);
    let p = &sim.particles;
    let n = p.len();
    group.throughput(Throughput::Elements(n as u64));
    for threads in [1usize, 2] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("thread pool");
        group.bench_function(BenchmarkId::new(format!("{threads}-thread"), n), |b| {
            b.iter(|| {
                pool.install(|| {
                    black_box(find_neighbours(
                        &p.position_m,
                        &p.smoothing_length_m,
                        3,
                        512,
                    ))
                    .map(|l| l.total())
                })
            })
        });
    }
    group.finish();
}

/// Two blocks of 46 × 46 × 23 particles (spacing 1 m): porous granular matrix moving at
/// +10 m/s in z onto intact boulder rock moving at −10 m/s.
const SOLID_BLOCKS: &str = r#"
[run]
dimension = 3
end_time_s = 1.0

[materials.matrix]
library = "regolith-matrix"

[materials.rock]
library = "boulder-rock"

[[initial]]
type = "lattice"
material = "matrix"
region = { shape = "box", min_m = [0, 0, 0], max_m = [46, 46, 23] }
spacing_m = 1.0
density_kgm3 = 2100.0
internal_energy_jkg = 0.0
velocity_ms = [0, 0, 10]

[[initial]]
type = "lattice"
material = "rock"
region = { shape = "box", min_m = [0, 0, 23.2], max_m = [46, 46, 46.2] }
spacing_m = 1.0
density_kgm3 = 3150.0
internal_energy_jkg = 0.0
velocity_ms = [0, 0, -10]
"#;

/// The full solid-physics step at N ≈ 1e5, after 5 steps so the contact is loaded.
fn bench_solid(c: &mut Criterion) {
    let path = std::path::Path::new("solid-blocks.toml");
    let scenario = Scenario::from_toml(SOLID_BLOCKS, path).expect("bench scenario parses");
    let setup = scenario
        .build(path, std::path::Path::new("."))
        .expect("bench scenario builds");
    assert!(
        setup.solids.iter().all(Option::is_some),
        "both materials are solids"
    );
    let mut sim = setup.into_simulation().expect("bench scenario starts");
    assert!(
        sim.has_porosity() && sim.fracture().is_some(),
        "P-α and fracture are on"
    );
    for _ in 0..5 {
        sim.advance(f64::INFINITY).expect("warm-up step");
    }
    let mut group = c.benchmark_group("solid_step");
    group.sample_size(10);
    bench_steps(&mut group, &sim);
    group.finish();
}

fn main() {
    let mut c = Criterion::default().configure_from_args();
    bench(&mut c);
    bench_neighbours(&mut c);
    bench_solid(&mut c);
    c.final_summary();
}
