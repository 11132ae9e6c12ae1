//! A tiny deterministic generator (SplitMix64) and a seeded Latin hypercube, so that the
//! multi-start design depends only on the seed (not on the version of an external RNG crate).

/// SplitMix64 (Steele, Lea & Flood 2014).
#[derive(Clone, Debug)]
pub struct SplitMix64(u64);

impl SplitMix64 {
    /// Seeded generator.
    pub fn new(seed: u64) -> Self {
        SplitMix64(seed)
    }
    /// Next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1).
    pub fn next_f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }
    /// Uniform integer in 0..n.
    pub fn below(&mut self, n: usize) -> usize {
        ((self.next_u64() as u128 * n as u128) >> 64) as usize
    }
}

/// `n` points of a Latin hypercube in `[0, 1)^dim`: in every dimension each of the `n` strata
/// `[k/n, (k+1)/n)` holds exactly one point.
pub fn latin_hypercube(n: usize, dim: usize, rng: &mut SplitMix64) -> Vec<Vec<f64>> {
    let mut pts = vec![vec![0.0; dim]; n];
    let mut perm: Vec<usize> = (0..n).collect();
    for j in 0..dim {
        for i in (1..n).rev() {
            let k = rng.below(i + 1);
            perm.swap(i, k);
        }
        for (i, p) in pts.iter_mut().enumerate() {
            p[j] = (perm[i] as f64 + rng.next_f64()) / n as f64;
        }
    }
    pts
}

/// Seeded "maximin" Latin hypercube: the best of `tries` random Latin hypercubes by the minimum
/// pairwise distance. Handy for test designs.
pub fn maximin_latin_hypercube(n: usize, dim: usize, tries: usize, seed: u64) -> Vec<Vec<f64>> {
    let mut rng = SplitMix64::new(seed);
    let mut best = Vec::new();
    let mut best_d = -1.0;
    for _ in 0..tries.max(1) {
        let p = latin_hypercube(n, dim, &mut rng);
        let mut dmin = f64::INFINITY;
        for a in 0..n {
            for b in 0..a {
                let d: f64 = (0..dim).map(|j| (p[a][j] - p[b][j]).powi(2)).sum();
                dmin = dmin.min(d);
            }
        }
        if dmin > best_d {
            best_d = dmin;
            best = p;
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lhs_strata() {
        let mut r = SplitMix64::new(7);
        let p = latin_hypercube(16, 3, &mut r);
        for j in 0..3 {
            let mut s: Vec<usize> = p.iter().map(|q| (q[j] * 16.0) as usize).collect();
            s.sort();
            assert_eq!(s, (0..16).collect::<Vec<_>>());
        }
        let mut r2 = SplitMix64::new(7);
        assert_eq!(p, latin_hypercube(16, 3, &mut r2));
    }
}
