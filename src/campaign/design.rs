//! Space-filling designs on the unit cube: maximin Latin hypercube and scrambled Sobol.
//!
//! Both are deterministic functions of (runs, dimensions, seed). The maximin Latin hypercube is
//! the best of [`MAXIMIN_CANDIDATES`] random Latin hypercubes by the smallest pairwise distance
//! (Morris & Mitchell 1995's maximin criterion, searched by random restarts instead of their
//! annealing); the Sobol design uses Burley 2020's Owen-scrambled Sobol sequence
//! (`sobol_burley`), its scrambling seed derived from the campaign seed.

use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};

/// Random Latin hypercubes tried by the maximin design.
pub const MAXIMIN_CANDIDATES: usize = 100;

/// Dimensions the Sobol design supports.
pub const SOBOL_MAX_DIMENSIONS: usize = sobol_burley::NUM_DIMENSIONS as usize;

/// Which design.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DesignKind {
    /// Best of [`MAXIMIN_CANDIDATES`] random Latin hypercubes by minimum pairwise distance.
    MaximinLhs,
    /// Owen-scrambled Sobol sequence, points 0 … n − 1.
    Sobol,
}

impl std::str::FromStr for DesignKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "maximin-lhs" => Ok(DesignKind::MaximinLhs),
            "sobol" => Ok(DesignKind::Sobol),
            _ => Err(format!(
                "unknown design `{s}` (expected `maximin-lhs` or `sobol`)"
            )),
        }
    }
}

impl std::fmt::Display for DesignKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            DesignKind::MaximinLhs => "maximin-lhs",
            DesignKind::Sobol => "sobol",
        })
    }
}

/// SplitMix64 finaliser: decorrelates seeds derived from one another.
pub fn mix_seed(x: u64) -> u64 {
    let mut z = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// `n` points of a design in [0, 1)^`dim`, row per point.
pub fn unit_design(kind: DesignKind, n: usize, dim: usize, seed: u64) -> Vec<Vec<f64>> {
    match kind {
        DesignKind::MaximinLhs => maximin_lhs(n, dim, seed, MAXIMIN_CANDIDATES),
        DesignKind::Sobol => sobol(n, dim, seed),
    }
}

/// A random Latin hypercube: in every dimension, exactly one point per stratum
/// [k/n, (k+1)/n), placed uniformly inside it.
pub fn latin_hypercube(n: usize, dim: usize, rng: &mut StdRng) -> Vec<Vec<f64>> {
    let mut points = vec![vec![0.0; dim]; n];
    let mut strata: Vec<usize> = (0..n).collect();
    for d in 0..dim {
        // Fisher–Yates shuffle.
        for i in (1..n).rev() {
            let j = rng.random_range(0..=i);
            strata.swap(i, j);
        }
        for (p, &k) in points.iter_mut().zip(&strata) {
            let u: f64 = rng.random();
            p[d] = (k as f64 + u) / n as f64;
        }
    }
    points
}

/// Smallest pairwise Euclidean distance of a point set (+∞ for fewer than two points).
pub fn min_distance(points: &[Vec<f64>]) -> f64 {
    let mut best = f64::INFINITY;
    for (i, a) in points.iter().enumerate() {
        for b in &points[i + 1..] {
            let d2: f64 = a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum();
            best = best.min(d2);
        }
    }
    best.sqrt()
}

/// The best of `candidates` random Latin hypercubes by [`min_distance`] (the first one wins
/// ties), all drawn from one generator seeded with `seed`.
pub fn maximin_lhs(n: usize, dim: usize, seed: u64, candidates: usize) -> Vec<Vec<f64>> {
    let mut rng = StdRng::seed_from_u64(seed);
    let mut best = latin_hypercube(n, dim, &mut rng);
    let mut best_d = min_distance(&best);
    for _ in 1..candidates {
        let c = latin_hypercube(n, dim, &mut rng);
        let d = min_distance(&c);
        if d > best_d {
            best = c;
            best_d = d;
        }
    }
    best
}

/// Points 0 … n − 1 of the Owen-scrambled Sobol sequence. Rows have
/// min(`dim`, [`SOBOL_MAX_DIMENSIONS`]) coordinates; campaign files with more parameters are
/// rejected when read.
pub fn sobol(n: usize, dim: usize, seed: u64) -> Vec<Vec<f64>> {
    let h = mix_seed(seed);
    let scramble = (h ^ (h >> 32)) as u32;
    (0..n)
        .map(|i| {
            (0..dim.min(SOBOL_MAX_DIMENSIONS))
                .map(|d| f64::from(sobol_burley::sample(i as u32, d as u32, scramble)))
                .collect()
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn one_point_per_stratum(points: &[Vec<f64>]) -> bool {
        let n = points.len();
        (0..points[0].len()).all(|d| {
            let mut seen = vec![false; n];
            for p in points {
                let k = (p[d] * n as f64).floor() as usize;
                if k >= n || seen[k] {
                    return false;
                }
                seen[k] = true;
            }
            true
        })
    }

    #[test]
    fn lhs_has_one_point_per_stratum() {
        let mut rng = StdRng::seed_from_u64(3);
        for n in [1, 2, 7, 32] {
            assert!(one_point_per_stratum(&latin_hypercube(n, 5, &mut rng)));
            assert!(one_point_per_stratum(&maximin_lhs(n, 5, 11, 20)));
        }
    }

    #[test]
    fn maximin_beats_a_single_random_lhs() {
        let maximin = min_distance(&maximin_lhs(20, 5, 42, MAXIMIN_CANDIDATES));
        // Compare with the mean over 50 independent single hypercubes.
        let mut rng = StdRng::seed_from_u64(99);
        let mean: f64 = (0..50)
            .map(|_| min_distance(&latin_hypercube(20, 5, &mut rng)))
            .sum::<f64>()
            / 50.0;
        assert!(
            maximin > 1.2 * mean,
            "maximin {maximin} vs mean single {mean}"
        );
        // And never worse than the first candidate it started from.
        let mut rng = StdRng::seed_from_u64(42);
        let first = min_distance(&latin_hypercube(20, 5, &mut rng));
        assert!(maximin >= first);
    }

    #[test]
    fn designs_are_deterministic_per_seed() {
        for kind in [DesignKind::MaximinLhs, DesignKind::Sobol] {
            let a = unit_design(kind, 16, 4, 5);
            assert_eq!(a, unit_design(kind, 16, 4, 5), "{kind}");
            assert_ne!(a, unit_design(kind, 16, 4, 6), "{kind}");
        }
    }

    #[test]
    fn sobol_is_in_range_and_stratified() {
        let pts = sobol(64, 3, 1);
        assert!(pts.iter().flatten().all(|&u| (0.0..1.0).contains(&u)));
        // A (t, m, s)-net in base 2: the first 2^m points put one point in each of the 2^m
        // elementary intervals of every single dimension.
        assert!(one_point_per_stratum(&pts));
        assert!(one_point_per_stratum(&pts[..16]));
    }

    #[test]
    fn design_names_round_trip() {
        for k in [DesignKind::MaximinLhs, DesignKind::Sobol] {
            assert_eq!(k.to_string().parse::<DesignKind>(), Ok(k));
        }
        assert!("lhs".parse::<DesignKind>().is_err());
    }
}
