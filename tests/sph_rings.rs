//! Colliding elastic rings (Gray, Monaghan & Swift 2001, CMAME 190, 6641; validation.md §4):
//! two annuli (radii 3 and 4, ρ0 = 1, K = 1, G = 0.22) meet at ±0.059 c0, flatten against
//! each other and bounce apart. With the artificial stress of Monaghan (2000) each ring stays in
//! one piece; without it the tensile instability tears them into clumps, which proves the
//! no-fracture check can fail.
//!
//! The runs use `examples/rings.toml` at a coarser spacing (Δ = 0.2 instead of 0.1: 1 096
//! instead of 4 408 particles, 4 000 steps, 6–9 s per run on 2 cores) with the same initial
//! gap of 4Δ between the nearest particles. `cargo test --release --test sph_rings --
//! --ignored` runs the file's own spacing and draws `docs/figures/rings.png`; its numbers are
//! in `docs/physics.md` ("Colliding rings").

use std::path::{Path, PathBuf};

use ejecta::sph::eos::Eos;
use ejecta::sph::integrator::Simulation;
use ejecta::sph::particles::Particles;
use ejecta::sph::scenario::{InitialCondition, Region, Scenario};

/// Spacing of the CI runs: the coarsest at which the unprotected run still fragments (at
/// Δ = 0.25, four particles across the ring, both runs stay whole while in contact).
const CI_SPACING: f64 = 0.2;
/// Long enough for the rings to separate again (between t = 120 and 130 at Δ = 0.2).
const END_TIME: f64 = 140.0;
/// Diagnostics are taken every this many time units.
const SAMPLE_EVERY: f64 = 2.0;
/// Approach speed of each ring, in units of c0 = 1 (Gray et al. 2001).
const SPEED: f64 = 0.059;

fn example_path() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/rings.toml")
}

/// A ring run with the material constants the energy diagnostics need.
struct Rings {
    sim: Simulation,
    /// Particles `0..first_ring` are the left ring, the rest the right one.
    first_ring: usize,
    spacing: f64,
    initial_energy_jkg: Vec<f64>,
    bulk_modulus: f64,
    rho0: f64,
    shear_modulus: f64,
}

/// `examples/rings.toml` at `spacing`, ring centres at ±(4 + Δ) so that the nearest particles
/// start 4Δ apart (the file's ±4.1 at Δ = 0.1), with the artificial stress on or off.
fn rings(spacing: f64, artificial_stress: bool) -> Rings {
    let path = example_path();
    let mut scenario = Scenario::load(&path).unwrap();
    scenario.sph.artificial_stress.enabled = artificial_stress;
    for ic in &mut scenario.initial {
        let InitialCondition::Lattice(lattice) = ic else {
            panic!("the rings are lattice blocks");
        };
        lattice.spacing_m = spacing;
        let Region::Annulus {
            center_m,
            outer_radius_m,
            ..
        } = &mut lattice.region
        else {
            panic!("the rings are annuli");
        };
        center_m[0] = center_m[0].signum() * (*outer_radius_m + spacing);
    }
    let setup = scenario.build(&path, path.parent().unwrap()).unwrap();
    let Eos::Murnaghan(eos) = &setup.materials[0].eos else {
        panic!("the rings use the linear Murnaghan law");
    };
    assert_eq!(
        eos.n, 1.0,
        "the elastic energy below is for P = K(ρ/ρ0 − 1)"
    );
    let (bulk_modulus, rho0) = (eos.k0_pa, eos.rho0_kgm3);
    let shear_modulus = setup.solids[0].as_ref().unwrap().shear_modulus_pa;
    let first_ring = setup.particles.len() / 2;
    let initial_energy_jkg = setup.particles.internal_energy_jkg.clone();
    let sim = setup.into_simulation().unwrap();
    assert!(
        sim.particles.position_m[..first_ring]
            .iter()
            .all(|x| x[0] < 0.0)
    );
    assert!(
        sim.particles.position_m[first_ring..]
            .iter()
            .all(|x| x[0] > 0.0)
    );
    Rings {
        sim,
        first_ring,
        spacing,
        initial_energy_jkg,
        bulk_modulus,
        rho0,
        shear_modulus,
    }
}

/// Component label (the lowest member index) of each of `members` in the graph linking
/// particles closer than `link`.
fn labels(x: &[[f64; 3]], members: std::ops::Range<usize>, link: f64) -> Vec<usize> {
    fn root(parent: &mut [usize], mut i: usize) -> usize {
        while parent[i] != i {
            parent[i] = parent[parent[i]];
            i = parent[i];
        }
        i
    }
    let start = members.start;
    let n = members.len();
    let mut parent: Vec<usize> = (0..n).collect();
    for a in 0..n {
        for b in a + 1..n {
            let (p, q) = (x[start + a], x[start + b]);
            if (p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) < link * link {
                let (ra, rb) = (root(&mut parent, a), root(&mut parent, b));
                parent[ra.max(rb)] = ra.min(rb);
            }
        }
    }
    (0..n).map(|i| root(&mut parent, i)).collect()
}

/// Number of distinct labels.
fn count(labels: &[usize]) -> usize {
    let mut l = labels.to_vec();
    l.sort_unstable();
    l.dedup();
    l.len()
}

/// The most frequent label.
fn majority(labels: &[usize]) -> usize {
    let mut l = labels.to_vec();
    l.sort_unstable();
    l.chunk_by(|a, b| a == b)
        .max_by_key(|c| c.len())
        .map_or(usize::MAX, |c| c[0])
}

/// The diagnostics of one moment.
#[derive(Clone, Copy, Debug)]
struct Sample {
    time: f64,
    /// Components of the whole link graph (links r < 1.5Δ, validation.md §4).
    components: usize,
    /// Components of each ring's own link graph (1 = in one piece).
    pieces: [usize; 2],
    /// Particles of either ring in the component that holds most of the other ring
    /// (meaningful once the rings have separated).
    exchanged: usize,
    /// Centre-of-mass x velocity of each ring.
    velocity: [f64; 2],
    /// Σ ½m|v|².
    kinetic: f64,
    /// Σ m(u − u_init): what the energy equation has stored (elastic energy and heat).
    internal: f64,
    /// Elastic energy of the state: Σ m[K(ln(ρ/ρ0)/ρ0 + 1/ρ − 1/ρ0) + S:S/(4Gρ)], the
    /// integral of P/ρ² dρ for P = K(ρ/ρ0 − 1) plus the deviatoric strain energy.
    elastic: f64,
}

impl Sample {
    /// Kinetic plus internal: conserved by an energy-consistent scheme.
    fn total(&self) -> f64 {
        self.kinetic + self.internal
    }

    /// Kinetic plus elastic: can only fall (the artificial viscosity dissipates).
    fn mechanical(&self) -> f64 {
        self.kinetic + self.elastic
    }
}

fn sample(r: &Rings) -> Sample {
    let p: &Particles = &r.sim.particles;
    let n = p.len();
    let link = 1.5 * r.spacing;
    let s = p.deviatoric_stress();
    let (k, rho0, g) = (r.bulk_modulus, r.rho0, r.shear_modulus);
    let mut kinetic = 0.0;
    let mut internal = 0.0;
    let mut elastic = 0.0;
    for (i, s_i) in s.iter().enumerate() {
        let (m, v, rho) = (p.mass_kg[i], p.velocity_ms[i], p.density_kgm3[i]);
        kinetic += 0.5 * m * (v[0] * v[0] + v[1] * v[1]);
        internal += m * (p.internal_energy_jkg[i] - r.initial_energy_jkg[i]);
        let volumetric = k * ((rho / rho0).ln() / rho0 + 1.0 / rho - 1.0 / rho0);
        let ss: f64 = s_i.iter().flatten().map(|x| x * x).sum();
        elastic += m * (volumetric + ss / (4.0 * g * rho));
    }
    let ring_velocity = |range: std::ops::Range<usize>| {
        let mass: f64 = p.mass_kg[range.clone()].iter().sum();
        range
            .map(|i| p.mass_kg[i] * p.velocity_ms[i][0])
            .sum::<f64>()
            / mass
    };
    let all = labels(&p.position_m, 0..n, link);
    let (left, right) = all.split_at(r.first_ring);
    let (main_left, main_right) = (majority(left), majority(right));
    let exchanged = left.iter().filter(|&&l| l == main_right).count()
        + right.iter().filter(|&&l| l == main_left).count();
    Sample {
        time: r.sim.time_s,
        components: count(&all),
        pieces: [
            count(&labels(&p.position_m, 0..r.first_ring, link)),
            count(&labels(&p.position_m, r.first_ring..n, link)),
        ],
        exchanged,
        velocity: [
            ring_velocity(0..r.first_ring),
            ring_velocity(r.first_ring..n),
        ],
        kinetic,
        internal,
        elastic,
    }
}

/// Runs to `END_TIME`, sampling every `SAMPLE_EVERY` and at each of `snapshots` (copying the
/// positions there).
fn run(r: &mut Rings, snapshots: &[f64]) -> (Vec<Sample>, Vec<Vec<[f64; 3]>>) {
    let mut stops: Vec<f64> = (0..=(END_TIME / SAMPLE_EVERY).round() as usize)
        .map(|k| k as f64 * SAMPLE_EVERY)
        .chain(snapshots.iter().copied())
        .collect();
    stops.sort_by(f64::total_cmp);
    stops.dedup();
    let mut samples = Vec::new();
    let mut frames = Vec::new();
    for stop in stops {
        while r.sim.time_s < stop - 1e-9 {
            r.sim.advance(stop - r.sim.time_s).unwrap();
        }
        samples.push(sample(r));
        if snapshots.contains(&stop) {
            frames.push(r.sim.particles.position_m.clone());
        }
    }
    (samples, frames)
}

fn print(label: &str, r: &Rings, samples: &[Sample]) {
    let e0 = samples[0].total();
    let worst_total = samples
        .iter()
        .map(|s| s.total() / e0 - 1.0)
        .fold(0.0f64, |a, b| if b.abs() > a.abs() { b } else { a });
    let worst_mech = samples
        .iter()
        .map(|s| s.mechanical() / e0 - 1.0)
        .fold(f64::NEG_INFINITY, f64::max);
    let end = samples.last().unwrap();
    let most = samples.iter().map(|s| s.components).max().unwrap();
    eprintln!(
        "{label}: {} particles, {} steps; at t = {}: {} components (pieces {:?}, exchanged \
         {}; most {most}), ring velocities {:+.4} {:+.4} (of ∓{SPEED}); (K + U)/E0 − 1: \
         worst {worst_total:+.2e}, end {:+.2e}; (K + E_el)/E0 − 1: highest {worst_mech:+.4}, \
         end {:+.4}",
        r.sim.particles.len(),
        r.sim.step,
        end.time,
        end.components,
        end.pieces,
        end.exchanged,
        end.velocity[0],
        end.velocity[1],
        end.total() / e0 - 1.0,
        end.mechanical() / e0 - 1.0,
    );
}

#[test]
fn with_artificial_stress_the_rings_bounce_apart_in_one_piece() {
    let mut r = rings(CI_SPACING, true);
    let (samples, _) = run(&mut r, &[]);
    print("artificial stress on", &r, &samples);
    let end = samples.last().unwrap();
    // They touched (one linked cluster) and came apart again as exactly two bodies
    // (validation.md §4), each essentially one ring. Measured at Δ = 0.2: nothing exchanged,
    // and no sample shows a ring in more than one piece. (At Δ = 0.1 one particle of each
    // ring stays stuck to the other ring where they touched: SPH has no contact interface.)
    assert!(
        samples.iter().any(|s| s.components == 1),
        "never in contact"
    );
    assert_eq!(end.components, 2, "{end:?}");
    assert!(end.exchanged <= r.first_ring / 100, "{end:?}");
    assert!(samples.iter().all(|s| s.pieces == [1, 1]));
    // The rebound: the centre-of-mass velocities have reversed, to ≈ 70 % of the approach
    // speed (measured 0.041; the rest stays in ring vibration and viscous heat).
    assert!(
        end.velocity[0] < -0.5 * SPEED && end.velocity[1] > 0.5 * SPEED,
        "{end:?}"
    );
    // Momentum is conserved pairwise, so the two rings move symmetrically.
    assert!((end.velocity[0] + end.velocity[1]).abs() < 1e-9 * SPEED);

    // Energy, two ways.
    // 1. Kinetic plus the elastic energy of the state (from ρ and S) never exceeds the
    //    initial kinetic energy: the artificial viscosity only dissipates, so a gain would be
    //    energy made by the scheme. Measured: at most 0 (it falls to 0.72 E0 by t = 140, the
    //    difference being viscous heat). 1 % covers the error of the hypoelastic S:S/(4G)
    //    against the true strain energy.
    let e0 = samples[0].total();
    for s in &samples {
        assert!(s.mechanical() < 1.01 * e0, "{s:?}");
    }
    // 2. Kinetic plus internal energy, the solver's own bookkeeping (u gains P dρ/ρ², the
    //    stress and artificial-stress work in the pair form matching their forces, and the
    //    viscous heat). Validation.md §4 asks for < 1 % drift. Measured (Δ = 0.2): below
    //    5e-5 at every sample. (With the corrected-gradient S:ε̇/ρ and no artificial-stress
    //    work it reached +11.4 %; a sign error in either work gives tens of per cent.)
    for s in &samples {
        let drift = s.total() / e0 - 1.0;
        assert!(drift.abs() < 0.01, "{s:?}: drift {drift:+.6}");
    }
    // The stored internal energy is at least the elastic energy (the surplus is heat).
    for s in &samples {
        assert!(s.internal > s.elastic - 0.01 * e0, "{s:?}");
    }
}

#[test]
fn without_artificial_stress_the_rings_fragment() {
    let mut r = rings(CI_SPACING, false);
    let (samples, _) = run(&mut r, &[]);
    print("artificial stress off", &r, &samples);
    let end = samples.last().unwrap();
    // The no-fracture check of validation.md §4 fails: measured 8 components at t = 140
    // (Δ = 0.2), the tensile instability having torn clumps off where the rings are stretched.
    assert!(
        end.components >= 4,
        "only {} components: no tensile clumping",
        end.components
    );
    assert!(end.pieces.iter().all(|&k| k >= 2), "{end:?}");
}

/// The example file at its own spacing (Δ = 0.1, 4 400 particles; a few minutes): prints the
/// numbers of docs/physics.md and draws `docs/figures/rings.png`.
#[test]
#[ignore]
fn full_resolution_numbers_and_figure() {
    let times = [0.0, 40.0, 80.0, 140.0];
    let mut rows = Vec::new();
    for on in [true, false] {
        let mut r = rings(0.1, on);
        let start = std::time::Instant::now();
        let (samples, frames) = run(&mut r, &times);
        let label = if on {
            "artificial stress on"
        } else {
            "artificial stress off"
        };
        print(label, &r, &samples);
        eprintln!(
            "{} particles, {:.1} s wall",
            r.sim.particles.len(),
            start.elapsed().as_secs_f64()
        );
        for s in samples.iter().step_by(5) {
            eprintln!(
                "  t {:5.1}: components {:2}, pieces {:?}, exchanged {}, v {:+.4}, (K+U)/E0 {:.4}, \
                 (K+E_el)/E0 {:.4}",
                s.time,
                s.components,
                s.pieces,
                s.exchanged,
                s.velocity[0],
                s.total() / samples[0].total(),
                s.mechanical() / samples[0].total()
            );
        }
        rows.push((label, r.first_ring, frames));
    }
    let out = Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/figures/rings.png");
    figure::draw(&out, &times, &rows).unwrap();
    eprintln!("wrote {}", out.display());
}

mod figure {
    //! Ring snapshots: one row per run, one panel per time, each ring in its own colour.

    use std::path::Path;

    use plotters::prelude::*;

    type Row<'a> = (&'a str, usize, Vec<Vec<[f64; 3]>>);

    /// Draws the panels into `path` atomically (a `.tmp.png` renamed into place).
    pub fn draw(path: &Path, times: &[f64], rows: &[Row<'_>]) -> Result<(), String> {
        inference::plot::ensure_fonts().map_err(|e| e.to_string())?;
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir).map_err(|e| e.to_string())?;
        }
        let tmp = path.with_extension("tmp.png");
        let (w, h) = (360u32, 260u32);
        {
            let root = BitMapBackend::new(&tmp, (w * times.len() as u32, h * rows.len() as u32))
                .into_drawing_area();
            root.fill(&WHITE).map_err(|e| e.to_string())?;
            let panels = root.split_evenly((rows.len(), times.len()));
            for (r, (label, first_ring, frames)) in rows.iter().enumerate() {
                for (c, (t, x)) in times.iter().zip(frames).enumerate() {
                    let area = &panels[r * times.len() + c];
                    let mut chart = ChartBuilder::on(area)
                        .caption(format!("t = {t}, {label}"), ("sans-serif", 15))
                        .margin(6)
                        .x_label_area_size(22)
                        .y_label_area_size(28)
                        .build_cartesian_2d(-9.8..9.8, -7.0..7.0)
                        .map_err(|e| e.to_string())?;
                    chart
                        .configure_mesh()
                        .disable_mesh()
                        .x_labels(7)
                        .y_labels(5)
                        .label_style(("sans-serif", 11))
                        .draw()
                        .map_err(|e| e.to_string())?;
                    for (ring, colour) in [(0..*first_ring, BLUE), (*first_ring..x.len(), RED)] {
                        chart
                            .draw_series(
                                x[ring]
                                    .iter()
                                    .map(|p| Circle::new((p[0], p[1]), 1, colour.filled())),
                            )
                            .map_err(|e| e.to_string())?;
                    }
                }
            }
            root.present().map_err(|e| e.to_string())?;
        }
        std::fs::rename(&tmp, path).map_err(|e| e.to_string())
    }
}
