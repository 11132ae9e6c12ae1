//! Proposal moves of the ensemble sampler.
//!
//! Each walker of the active half proposes from the positions of the complementary half, which are
//! fixed during the half-step; both moves below satisfy detailed balance with respect to the target
//! conditional on the complement, so a per-walker random mixture of them does too.
//! - Stretch move (Goodman & Weare 2010, eq. 7): `y = c + z (x − c)` with `c` a random complementary
//!   walker and `z ~ g(z) ∝ 1/√z` on `[1/a, a]`; acceptance factor `z^(d−1)`.
//! - Differential evolution (ter Braak 2006; emcee's `DEMove`): `y = x + γ (c₁ − c₂)` with two distinct
//!   complementary walkers, `γ = γ₀ (1 + σ ε)`, `ε ~ N(0, 1)`, `γ₀ = 2.38/√(2d)`; symmetric, factor 1.

use rand::RngExt;
use rand::rngs::StdRng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

/// Move settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MoveConfig {
    /// Stretch scale `a > 1` (emcee default 2).
    pub stretch_a: f64,
    /// Probability that a walker uses the differential-evolution move instead of the stretch move.
    pub de_probability: f64,
    /// DE scale γ₀; `None` = 2.38/√(2d) (ter Braak 2006).
    pub de_gamma: Option<f64>,
    /// Relative jitter σ of γ (emcee default 1e-5).
    pub de_sigma: f64,
}

impl Default for MoveConfig {
    fn default() -> Self {
        MoveConfig {
            stretch_a: 2.0,
            de_probability: 0.2,
            de_gamma: None,
            de_sigma: 1e-5,
        }
    }
}

/// Writes a proposal for walker position `x` into `out`, drawing partners from `complement`
/// (`n_comp` positions of length `x.len()`, accessed through `partner(i)`), and returns the log of the
/// proposal's acceptance factor.
pub(crate) fn propose<'c>(
    cfg: &MoveConfig,
    x: &[f64],
    n_comp: usize,
    partner: impl Fn(usize) -> &'c [f64],
    rng: &mut StdRng,
    out: &mut [f64],
) -> f64 {
    let d = x.len();
    if n_comp >= 2 && rng.random::<f64>() < cfg.de_probability {
        let i = rng.random_range(0..n_comp);
        let mut j = rng.random_range(0..n_comp - 1);
        if j >= i {
            j += 1;
        }
        let (c1, c2) = (partner(i), partner(j));
        let g0 = cfg.de_gamma.unwrap_or(2.38 / (2.0 * d as f64).sqrt());
        let eps: f64 = StandardNormal.sample(rng);
        let gamma = g0 * (1.0 + cfg.de_sigma * eps);
        for k in 0..d {
            out[k] = x[k] + gamma * (c1[k] - c2[k]);
        }
        0.0
    } else {
        let c = partner(rng.random_range(0..n_comp));
        let a = cfg.stretch_a;
        let u: f64 = rng.random();
        let z = ((a - 1.0) * u + 1.0).powi(2) / a;
        for k in 0..d {
            out[k] = c[k] + z * (x[k] - c[k]);
        }
        (d as f64 - 1.0) * z.ln()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn stretch_factor_follows_g_of_z() {
        // With x − c = 1 in 1-D the proposal is c + z, so z is observable; E[z] for g ∝ 1/√z on
        // [1/a, a] with a = 2 is (a^{3/2} − a^{−3/2}) / (3 (√a − 1/√a)) = 7/6.
        let cfg = MoveConfig {
            de_probability: 0.0,
            ..MoveConfig::default()
        };
        let mut rng = StdRng::seed_from_u64(1);
        let c = [0.0];
        let mut out = [0.0];
        let n = 100_000;
        let mut sum = 0.0;
        for _ in 0..n {
            let f = propose(&cfg, &[1.0], 1, |_| &c[..], &mut rng, &mut out);
            assert_eq!(f, 0.0); // d = 1 → factor z⁰
            assert!((0.5..=2.0).contains(&out[0]));
            sum += out[0];
        }
        let mean = sum / n as f64;
        assert!((mean - 7.0 / 6.0).abs() < 0.005, "{mean}");
    }

    #[test]
    fn de_move_uses_two_distinct_partners() {
        let cfg = MoveConfig {
            de_probability: 1.0,
            de_gamma: Some(1.0),
            de_sigma: 0.0,
            ..MoveConfig::default()
        };
        let comp = [[0.0, 0.0], [1.0, 0.0], [0.0, 3.0]];
        let mut rng = StdRng::seed_from_u64(2);
        let mut out = [0.0; 2];
        for _ in 0..1000 {
            let f = propose(&cfg, &[5.0, 5.0], 3, |i| &comp[i][..], &mut rng, &mut out);
            assert_eq!(f, 0.0);
            // The difference of two distinct partners is never zero.
            assert!(out != [5.0, 5.0]);
        }
    }
}
