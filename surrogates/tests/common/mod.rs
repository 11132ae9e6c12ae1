#![allow(dead_code)]
use surrogates::rng::{SplitMix64, maximin_latin_hypercube};
use surrogates::{TableSpec, TrainingTable};

/// The smooth 5-D test function on [0, 1]^5:
/// f(x) = sin(3 x1) + x2² + 0.5 x3 x4 + exp(−x5).
pub fn f5(x: &[f64]) -> f64 {
    (3.0 * x[0]).sin() + x[1] * x[1] + 0.5 * x[2] * x[3] + (-x[4]).exp()
}

pub fn names(prefix: &str, k: usize) -> Vec<String> {
    (1..=k).map(|i| format!("{prefix}{i}")).collect()
}

pub fn spec(d: usize, outputs: &[&str]) -> TableSpec {
    TableSpec {
        inputs: names("x", d),
        outputs: outputs.iter().map(|s| s.to_string()).collect(),
    }
}

pub fn design(n: usize, d: usize, seed: u64) -> Vec<Vec<f64>> {
    maximin_latin_hypercube(n, d, 20, seed)
}

/// Table of one or more outputs computed by `fs` at the design points.
pub type Func<'a> = &'a dyn Fn(&[f64]) -> f64;

pub fn table(x: &[Vec<f64>], outputs: &[&str], fs: &[Func<'_>]) -> TrainingTable {
    let d = x[0].len();
    let y: Vec<Vec<f64>> = x
        .iter()
        .map(|r| fs.iter().map(|f| f(r)).collect())
        .collect();
    TrainingTable::from_rows(&spec(d, outputs), None, x.to_vec(), y, None).unwrap()
}

/// Standard normal draws (Box–Muller on SplitMix64).
pub fn normals(n: usize, seed: u64) -> Vec<f64> {
    let mut r = SplitMix64::new(seed);
    let mut out = Vec::with_capacity(n);
    while out.len() < n {
        let u1 = r.next_f64().max(1e-300);
        let u2 = r.next_f64();
        let rad = (-2.0 * u1.ln()).sqrt();
        out.push(rad * (2.0 * std::f64::consts::PI * u2).cos());
        out.push(rad * (2.0 * std::f64::consts::PI * u2).sin());
    }
    out.truncate(n);
    out
}
