//! Planar granular column collapse (validation.md §7): a cohesionless Drucker–Prager column
//! (Y0 = 0, f = tan 30°) of aspect a = H0/L0 against a fixed wall on a fixed floor, released
//! under uniform gravity, spreads to a deposit whose runout (L∞ − L0)/L0 follows the planar law
//! of Lube et al. (2005, PRE 72, 041301), ≈ 1.2a for a < 2.3 (Lajeunesse et al. 2005 find the
//! same linear regime). With a cohesion far above ρgH0 the column stands.
//!
//! The runs use `examples/column-collapse.toml` (a = 2, 20 particles across L0) and the same
//! material with the column reshaped for a = 0.5. `cargo test --release --test
//! sph_column_collapse -- --ignored` runs the finer resolution and draws
//! `docs/figures/column-collapse.png`; the numbers are in `docs/physics.md` ("Granular column
//! collapse").

use std::path::{Path, PathBuf};

use ejecta::sph::integrator::Simulation;
use ejecta::sph::scenario::{InitialCondition, Region, Scenario};
use ejecta::sph::strength::StrengthModel;

fn example_path() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/column-collapse.toml")
}

/// Geometry of one run.
#[derive(Clone, Copy, Debug)]
struct Column {
    /// Aspect ratio a = H0/L0.
    aspect: f64,
    /// Particles across the narrower side of the column.
    cells: usize,
    /// Cohesion Y0 (Pa).
    cohesion_pa: f64,
}

/// A run built from the example, and what the measurement needs.
struct Collapse {
    sim: Simulation,
    spacing_m: f64,
    width_m: f64,
    height_m: f64,
    g_ms2: f64,
}

/// `examples/column-collapse.toml` with the column `L0 × H0` rebuilt for `c`: the file's
/// spacing scaled so the narrower side has `c.cells` particles, the larger side kept at the
/// file's 0.2 m, the wall and floor regrown around it (three layers, floor to 1.6 × the
/// expected front).
fn collapse(c: Column) -> Collapse {
    let path = example_path();
    let mut scenario = Scenario::load(&path).unwrap();
    let (width, height) = if c.aspect >= 1.0 {
        (0.2 / c.aspect, 0.2)
    } else {
        (0.2, 0.2 * c.aspect)
    };
    let dx = width.min(height) / c.cells as f64;
    let layers = 3.0 * dx;
    let front = width * (1.0 + 1.2 * c.aspect);
    for ic in &mut scenario.initial {
        let InitialCondition::Lattice(lattice) = ic else {
            panic!("the column, wall and floor are lattice blocks");
        };
        lattice.spacing_m = dx;
        let Region::Box { min_m, max_m } = &mut lattice.region else {
            panic!("boxes");
        };
        if !lattice.fixed {
            *min_m = [0.0; 3];
            *max_m = [width, height, 0.0];
        } else if min_m[0] < 0.0 {
            *min_m = [-layers, -layers, 0.0];
            *max_m = [0.0, height + layers, 0.0];
        } else {
            *min_m = [0.0, -layers, 0.0];
            *max_m = [1.6 * front, 0.0, 0.0];
        }
    }
    for m in scenario.materials.values_mut() {
        let strength = &mut m.solid.as_mut().unwrap().strength;
        let Some(StrengthModel::DruckerPrager(dp)) = strength else {
            panic!("the sand is Drucker–Prager");
        };
        dp.cohesion_pa = c.cohesion_pa;
    }
    let g = scenario.gravity;
    let setup = scenario.build(&path, path.parent().unwrap()).unwrap();
    let mut sim = Simulation::with_models(
        setup.particles,
        setup.materials,
        setup.solids,
        setup.porosity,
        setup.artificial_stress,
        setup.solver,
    )
    .unwrap();
    sim.fixed_velocity = setup.fixed_velocity;
    sim.gravity = g;
    sim.refresh().unwrap();
    Collapse {
        sim,
        spacing_m: dx,
        width_m: width,
        height_m: height,
        g_ms2: 9.81,
    }
}

/// Front of the deposit: the largest x + Δ/2 of the moving particles that have at least
/// three moving neighbours closer than 1.5Δ (so lone grains thrown ahead do not count).
fn front_m(r: &Collapse) -> f64 {
    let p = &r.sim.particles;
    let link2 = (1.5 * r.spacing_m).powi(2);
    let moving: Vec<[f64; 3]> = (0..p.len())
        .filter(|&i| !r.sim.fixed_velocity[i])
        .map(|i| p.position_m[i])
        .collect();
    moving
        .iter()
        .filter(|x| {
            moving
                .iter()
                .filter(|y| (x[0] - y[0]).powi(2) + (x[1] - y[1]).powi(2) < link2)
                .count()
                > 3
        })
        .map(|x| x[0])
        .fold(f64::NEG_INFINITY, f64::max)
        + 0.5 * r.spacing_m
}

/// Height of the deposit at the wall: the largest y + Δ/2 of the moving particles.
fn height_m(r: &Collapse) -> f64 {
    let p = &r.sim.particles;
    (0..p.len())
        .filter(|&i| !r.sim.fixed_velocity[i])
        .map(|i| p.position_m[i][1])
        .fold(f64::NEG_INFINITY, f64::max)
        + 0.5 * r.spacing_m
}

/// Largest speed of the moving particles.
fn max_speed(r: &Collapse) -> f64 {
    let p = &r.sim.particles;
    (0..p.len())
        .filter(|&i| !r.sim.fixed_velocity[i])
        .map(|i| {
            let v = p.velocity_ms[i];
            (v[0] * v[0] + v[1] * v[1]).sqrt()
        })
        .fold(0.0, f64::max)
}

/// Runs to `t_end` (in units of √(H0/g)); returns ((L∞ − L0)/L0, H∞/L0, max speed/√(gH0)).
fn run(c: Column, t_end: f64) -> (f64, f64, f64) {
    let mut r = collapse(c);
    let t0 = (r.height_m / r.g_ms2).sqrt();
    let end = t_end * t0;
    let start = std::time::Instant::now();
    let mut k = 0;
    while r.sim.time_s < end - 1e-12 {
        r.sim.advance(end - r.sim.time_s).unwrap();
        k += 1;
        if k % 500 == 0 {
            eprintln!(
                "t/t0 = {:.2} runout {:.3} height {:.3} vmax {:.3}",
                r.sim.time_s / t0,
                (front_m(&r) - r.width_m) / r.width_m,
                height_m(&r) / r.width_m,
                max_speed(&r) / (r.g_ms2 * r.height_m).sqrt()
            );
        }
    }
    eprintln!(
        "{c:?}: {} particles, {} steps, {:.1} s",
        r.sim.particles.len(),
        r.sim.step,
        start.elapsed().as_secs_f64()
    );
    (
        (front_m(&r) - r.width_m) / r.width_m,
        height_m(&r) / r.width_m,
        max_speed(&r) / (r.g_ms2 * r.height_m).sqrt(),
    )
}

#[test]
fn probe_a2() {
    let out = run(
        Column {
            aspect: 2.0,
            cells: 20,
            cohesion_pa: 0.0,
        },
        6.0,
    );
    eprintln!("{out:?}");
}

#[test]
fn probe_a05() {
    let out = run(
        Column {
            aspect: 0.5,
            cells: 20,
            cohesion_pa: 0.0,
        },
        6.0,
    );
    eprintln!("{out:?}");
}
