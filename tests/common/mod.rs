//! Helpers shared by the integration tests: run the binary, make synthetic training tables.

#![allow(dead_code)] // each test binary uses a different subset

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use ejecta::sph::run::RunOptions;

/// Runs the `ejecta` binary with `args` in `dir`.
pub fn ejecta(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_ejecta"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("the ejecta binary runs")
}

/// Asserts success and returns stdout.
pub fn ok(out: &Output) -> String {
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        out.status.success(),
        "ejecta failed\nstdout:\n{stdout}\nstderr:\n{stderr}"
    );
    stdout
}

/// Asserts a clean failure (non-zero exit, no panic) and returns stderr.
pub fn fails(out: &Output) -> String {
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(!out.status.success(), "expected failure, stderr:\n{stderr}");
    assert!(!stderr.contains("panicked"), "panicked:\n{stderr}");
    assert_eq!(out.status.code(), Some(1), "exit code, stderr:\n{stderr}");
    stderr
}

/// Deterministic pseudo-random numbers in [0, 1) (SplitMix64), so tables are reproducible.
pub struct Rng(u64);

impl Rng {
    /// A generator from a seed.
    pub fn new(seed: u64) -> Self {
        Rng(seed)
    }
    /// Next uniform in [0, 1).
    pub fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// The DART input columns and their ranges (Raducan et al. 2024, Table 1).
pub const INPUTS: [(&str, f64, f64); 5] = [
    ("cohesion_pa", 0.0, 500.0),
    ("friction", 0.4, 0.7),
    ("porosity", 0.35, 0.65),
    ("boulder_fraction", 0.0, 0.5),
    ("grain_density_kgm3", 3200.0, 3500.0),
];

/// A smooth stand-in for the SPH outputs, stated here so the tests know the truth:
/// β = 1 + 2.5·exp(−c/150)·(1 − φ)/0.55·(1.2 − f)·(1 − 0.6 b²), cone = 150 − 0.05 c − 20 b,
/// ejecta mass = 2e7·exp(−c/100)·(1 + φ) kg, with c = cohesion, f = friction, φ = porosity,
/// b = boulder fraction.
pub fn outputs(x: &[f64]) -> [f64; 3] {
    let (c, f, phi, b) = (x[0], x[1], x[2], x[3]);
    let beta =
        1.0 + 2.5 * (-c / 150.0).exp() * (1.0 - phi) / 0.55 * (1.2 - f) * (1.0 - 0.6 * b * b);
    let cone = 150.0 - 0.05 * c - 20.0 * b;
    let mass = 2e7 * (-c / 100.0).exp() * (1.0 + phi);
    [beta, cone, mass]
}

/// A training table of `n` runs at Latin-hypercube points of the DART box (cohesion stratified in
/// log10(Y0 + 1)), with a `beta_sd` column.
pub fn dart_like_table(n: usize, seed: u64) -> String {
    let mut rng = Rng::new(seed);
    let mut s = String::from(
        "id,cohesion_pa,friction,porosity,boulder_fraction,grain_density_kgm3,beta,beta_sd,cone_angle_deg,ejecta_mass_kg,status\n",
    );
    // Latin hypercube: each column a shuffled set of strata.
    let cols: Vec<Vec<f64>> = INPUTS
        .iter()
        .map(|&(_, lo, hi)| {
            let mut strata: Vec<usize> = (0..n).collect();
            for i in (1..n).rev() {
                let j = (rng.next() * (i + 1) as f64) as usize;
                strata.swap(i, j);
            }
            strata
                .iter()
                .map(|&k| (k as f64 + rng.next()) / n as f64)
                .map(|u| {
                    if lo == 0.0 && hi == 500.0 {
                        // cohesion: designed in log10(Y0 + 1 Pa), as the DART campaign does
                        10f64.powf(u * 501f64.log10()) - 1.0
                    } else {
                        lo + (hi - lo) * u
                    }
                })
                .collect()
        })
        .collect();
    for i in 0..n {
        let x: Vec<f64> = cols.iter().map(|c| c[i]).collect();
        let [beta, cone, mass] = outputs(&x);
        s.push_str(&format!(
            "run{i:03},{},{},{},{},{},{beta},0.01,{cone},{mass},ok\n",
            x[0], x[1], x[2], x[3], x[4]
        ));
    }
    s
}

/// Options of a quiet single-threaded SPH run into `out`.
pub fn opts(out: &Path, resume: bool) -> RunOptions {
    RunOptions {
        out_dir: out.to_path_buf(),
        resume,
        format: None,
        progress: false,
        threads: 1,
        resolution: None,
    }
}

/// Runs `f` in a rayon pool of `threads` workers.
pub fn in_pool<T: Send>(threads: usize, f: impl FnOnce() -> T + Send) -> T {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap()
        .install(f)
}

/// Path and bytes of the last snapshot a run wrote into `out`.
pub fn last_snapshot(out: &Path) -> (PathBuf, Vec<u8>) {
    let mut snaps: Vec<PathBuf> = std::fs::read_dir(out.join("snapshots"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    snaps.sort();
    let last = snaps.pop().unwrap();
    let bytes = std::fs::read(&last).unwrap();
    (last, bytes)
}

/// A 1D shock-tube scenario with `particles_left` particles on the left, checkpointing every 25
/// steps (a few tenths of a second per run): the campaign tests' base scenario.
pub fn shock_tube_scenario(particles_left: usize) -> String {
    format!(
        r#"
[run]
dimension = 1
end_time_s = 0.1

[sph]
density = "summation"
target_neighbours = 8

[output]
format = "csv"
checkpoint_every_steps = 25
{}"#,
        sod_tube_blocks(particles_left)
    )
}

/// The gas material and `[[initial]]` block of the standard Sod tube (validation.md §1):
/// ρ = 1, u = 2.5 left of x = 0.5 and ρ = 0.125, u = 2 right of it, γ = 1.4, x in [−0.5, 1.5].
pub fn sod_tube_blocks(particles_left: usize) -> String {
    format!(
        r#"
[materials.gas]
eos = {{ type = "ideal-gas", gamma = 1.4 }}

[[initial]]
type = "shock-tube"
material = "gas"
x_min_m = -0.5
x_interface_m = 0.5
x_max_m = 1.5
particles_left = {particles_left}
left = {{ density_kgm3 = 1.0, internal_energy_jkg = 2.5 }}
right = {{ density_kgm3 = 0.125, internal_energy_jkg = 2.0 }}
"#
    )
}

/// Width and height from a PNG's IHDR chunk.
pub fn png_size(path: &Path) -> (u32, u32) {
    let b = std::fs::read(path).unwrap();
    assert_eq!(
        &b[..8],
        b"\x89PNG\r\n\x1a\n",
        "{} is not a PNG",
        path.display()
    );
    assert!(b.len() > 10_000, "{} is nearly empty", path.display());
    let be = |o: usize| u32::from_be_bytes([b[o], b[o + 1], b[o + 2], b[o + 3]]);
    (be(16), be(20))
}

/// Solver settings of the solid-physics element tests: cubic spline, continuity density, default
/// time-step control, smoothing lengths between 0.1 and 10 times `h_factor · spacing_m`.
pub fn element_test_config(
    dimension: usize,
    h_factor: f64,
    spacing_m: f64,
    max_neighbours: usize,
) -> ejecta::sph::integrator::SolverConfig {
    use ejecta::sph::derivatives::{DensityMode, RhsConfig};
    use ejecta::sph::kernel::{Kernel, KernelKind};
    ejecta::sph::integrator::SolverConfig {
        rhs: RhsConfig {
            kernel: Kernel::new(KernelKind::CubicSpline, dimension),
            density_mode: DensityMode::Continuity,
            max_neighbours,
            interfaces: Default::default(),
        },
        time_step: ejecta::sph::integrator::TimeStepConfig::default(),
        h_factor,
        h_min_m: 0.1 * h_factor * spacing_m,
        h_max_m: 10.0 * h_factor * spacing_m,
        neighbour_skin: ejecta::sph::integrator::DEFAULT_NEIGHBOUR_SKIN,
    }
}
