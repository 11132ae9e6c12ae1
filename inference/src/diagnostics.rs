//! Convergence diagnostics: integrated autocorrelation time, rank-normalised split-R̂, bulk/tail ESS,
//! MCSE, warnings, and posterior mass outside a box.
//!
//! All functions take `chains: &[Vec<f64>]`, one series per walker (or chain), all the same length.
//! For an ensemble sampler the walkers are not independent chains, but treating them as such is the
//! usual practice (ArviZ on emcee output) and makes R̂ sensitive to walkers stuck apart.

use std::fmt;

use serde::Serialize;
use statrs::distribution::{ContinuousCDF, Normal};

use crate::fft::{autocovariance, mean_normalised_acf};

/// Integrated autocorrelation time with Sokal's automatic window.
///
/// As emcee's `integrated_time`: the normalised autocorrelation function is averaged over walkers,
/// `τ(M) = 1 + 2 Σ_{t=1}^{M} ρ̂_t`, and the window is the smallest `M ≥ c·τ(M)` (Sokal 1997; `c = 5`
/// is the usual choice). Returns NaN for fewer than 2 steps or when every walker is constant.
pub fn integrated_time(chains: &[Vec<f64>], c: f64) -> f64 {
    let refs: Vec<&[f64]> = chains.iter().map(Vec::as_slice).collect();
    integrated_time_of(&refs, c)
}

/// [`integrated_time`] on borrowed series.
pub fn integrated_time_of(chains: &[&[f64]], c: f64) -> f64 {
    let n = chains.iter().map(|s| s.len()).min().unwrap_or(0);
    if n < 2 {
        return f64::NAN;
    }
    // The window is usually far below n/4 (a chain of 50 τ has it near n/10): try the cheaper
    // short-lag transform first, and the full one only if the window was not reached.
    for max_lag in [n / 4, n - 1] {
        let Some(rho) = mean_normalised_acf(chains, max_lag) else {
            return f64::NAN;
        };
        let mut tau = 1.0;
        for (m, r) in rho.iter().enumerate().skip(1) {
            tau += 2.0 * r;
            if m as f64 >= c * tau {
                return tau;
            }
        }
        if max_lag >= n - 1 {
            return tau;
        }
    }
    f64::NAN
}

/// Splits every chain into its first and second halves (dropping the middle draw of an odd length).
/// Chains of unequal length are cut to the shortest, so every result has the same length.
fn split_chains(chains: &[Vec<f64>]) -> Vec<Vec<f64>> {
    let n = chains.iter().map(Vec::len).min().unwrap_or(0);
    let half = n / 2;
    let mut out = Vec::with_capacity(2 * chains.len());
    for ch in chains {
        out.push(ch[..half].to_vec());
        out.push(ch[n - half..n].to_vec());
    }
    out
}

/// Ranks (1-based, ties averaged) of all draws pooled over chains, mapped to normal scores
/// `Φ⁻¹((r − 3/8)/(S + 1/4))` (Blom; Vehtari et al. 2021 eq. 14).
fn rank_normalise(chains: &[Vec<f64>]) -> Vec<Vec<f64>> {
    let total: usize = chains.iter().map(Vec::len).sum();
    let mut idx: Vec<(f64, usize)> = chains
        .iter()
        .flatten()
        .copied()
        .enumerate()
        .map(|(i, v)| (v, i))
        .collect();
    idx.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut ranks = vec![0.0; total];
    let mut i = 0;
    while i < total {
        let mut j = i;
        while j + 1 < total && idx[j + 1].0 == idx[i].0 {
            j += 1;
        }
        let avg = (i + j) as f64 / 2.0 + 1.0;
        for item in &idx[i..=j] {
            ranks[item.1] = avg;
        }
        i = j + 1;
    }
    let std = Normal::standard();
    let s = total as f64;
    let mut out = Vec::with_capacity(chains.len());
    let mut k = 0;
    for ch in chains {
        out.push(
            (0..ch.len())
                .map(|t| std.inverse_cdf((ranks[k + t] - 0.375) / (s + 0.25)))
                .collect(),
        );
        k += ch.len();
    }
    out
}

/// Classic (Gelman–Rubin) R̂ of equal-length chains.
fn rhat_basic(chains: &[Vec<f64>]) -> f64 {
    let m = chains.len();
    let n = chains.first().map_or(0, Vec::len);
    if m < 2 || n < 2 {
        return f64::NAN;
    }
    let means: Vec<f64> = chains
        .iter()
        .map(|c| c.iter().sum::<f64>() / n as f64)
        .collect();
    let grand = means.iter().sum::<f64>() / m as f64;
    let b = n as f64 / (m - 1) as f64 * means.iter().map(|mu| (mu - grand).powi(2)).sum::<f64>();
    let w = chains
        .iter()
        .zip(&means)
        .map(|(c, mu)| c.iter().map(|x| (x - mu).powi(2)).sum::<f64>() / (n - 1) as f64)
        .sum::<f64>()
        / m as f64;
    let var_plus = (n - 1) as f64 / n as f64 * w + b / n as f64;
    (var_plus / w).sqrt()
}

/// Rank-normalised split-R̂: the maximum of the bulk and the folded (|θ − median|) versions
/// (Vehtari, Gelman, Simpson, Carpenter & Bürkner 2021). NaN for constant chains or < 4 draws.
pub fn rank_rhat(chains: &[Vec<f64>]) -> f64 {
    let split = split_chains(chains);
    if split.first().map_or(0, Vec::len) < 2 {
        return f64::NAN;
    }
    let bulk = rhat_basic(&rank_normalise(&split));
    let med = median(chains.iter().flatten().copied().collect());
    let folded: Vec<Vec<f64>> = split
        .iter()
        .map(|c| c.iter().map(|x| (x - med).abs()).collect())
        .collect();
    let tail = rhat_basic(&rank_normalise(&folded));
    if bulk.is_nan() || tail.is_nan() {
        f64::NAN
    } else {
        bulk.max(tail)
    }
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    quantile_sorted(&v, 0.5)
}

/// Linear-interpolation quantile of sorted data (numpy's default, "type 7"); NaN when empty.
pub fn quantile_sorted(sorted: &[f64], q: f64) -> f64 {
    let n = sorted.len();
    if n == 0 {
        return f64::NAN;
    }
    let h = (n - 1) as f64 * q.clamp(0.0, 1.0);
    let lo = h.floor() as usize;
    let hi = (lo + 1).min(n - 1);
    sorted[lo] + (h - lo as f64) * (sorted[hi] - sorted[lo])
}

/// Multi-chain effective sample size with Geyer's initial monotone sequence, as Stan/ArviZ `ess`.
fn ess_raw(chains: &[Vec<f64>]) -> f64 {
    let m = chains.len();
    let n = chains.first().map_or(0, Vec::len);
    if m == 0 || n < 4 {
        return f64::NAN;
    }
    let acovs: Vec<Vec<f64>> = chains.iter().map(|c| autocovariance(c)).collect();
    let mean_acov = |t: usize| acovs.iter().map(|a| a[t]).sum::<f64>() / m as f64;
    let nf = n as f64;
    let means: Vec<f64> = chains.iter().map(|c| c.iter().sum::<f64>() / nf).collect();
    let mean_var = mean_acov(0) * nf / (nf - 1.0);
    let mut var_plus = mean_var * (nf - 1.0) / nf;
    if m > 1 {
        let grand = means.iter().sum::<f64>() / m as f64;
        var_plus += means.iter().map(|mu| (mu - grand).powi(2)).sum::<f64>() / (m - 1) as f64;
    }
    if !(var_plus > 0.0 && var_plus.is_finite()) {
        return f64::NAN;
    }
    let rho_at = |t: usize| 1.0 - (mean_var - mean_acov(t)) / var_plus;
    let mut rho = vec![0.0; n];
    rho[0] = 1.0;
    let mut even = 1.0;
    let mut odd = rho_at(1);
    rho[1] = odd;
    let mut t = 1;
    while t < n - 3 && even + odd > 0.0 {
        even = rho_at(t + 1);
        odd = rho_at(t + 2);
        if even + odd >= 0.0 {
            rho[t + 1] = even;
            rho[t + 2] = odd;
        }
        t += 2;
    }
    let max_t = t;
    if even > 0.0 && max_t + 1 < n {
        rho[max_t + 1] = even;
    }
    // Geyer's initial monotone sequence: pair sums must not increase.
    let mut t = 1;
    while t + 2 <= max_t {
        if rho[t + 1] + rho[t + 2] > rho[t - 1] + rho[t] {
            let avg = (rho[t - 1] + rho[t]) / 2.0;
            rho[t + 1] = avg;
            rho[t + 2] = avg;
        }
        t += 2;
    }
    let total = (m * n) as f64;
    let tail = if max_t + 1 < n { rho[max_t + 1] } else { 0.0 };
    let tau =
        (-1.0 + 2.0 * rho[..=max_t.min(n - 1)].iter().sum::<f64>() + tail).max(1.0 / total.log10());
    total / tau
}

/// Bulk ESS: ESS of the rank-normalised split chains (Vehtari et al. 2021).
pub fn ess_bulk(chains: &[Vec<f64>]) -> f64 {
    ess_raw(&rank_normalise(&split_chains(chains)))
}

/// Tail ESS: the minimum ESS of the indicators `θ ≤ q₀.₀₅` and `θ ≤ q₀.₉₅` on split chains
/// (Vehtari et al. 2021).
pub fn ess_tail(chains: &[Vec<f64>]) -> f64 {
    let mut pooled: Vec<f64> = chains.iter().flatten().copied().collect();
    pooled.sort_by(f64::total_cmp);
    let split = split_chains(chains);
    let mut worst = f64::INFINITY;
    for q in [0.05, 0.95] {
        let cut = quantile_sorted(&pooled, q);
        let ind: Vec<Vec<f64>> = split
            .iter()
            .map(|c| c.iter().map(|&x| f64::from(u8::from(x <= cut))).collect())
            .collect();
        let e = ess_raw(&ind);
        if e.is_nan() {
            return f64::NAN;
        }
        worst = worst.min(e);
    }
    worst
}

/// ESS of the mean (split chains, no rank normalisation), used for the MCSE of the mean.
pub fn ess_mean(chains: &[Vec<f64>]) -> f64 {
    ess_raw(&split_chains(chains))
}

/// Monte-Carlo standard error of the posterior mean: `sd / √ESS_mean`.
pub fn mcse_mean(chains: &[Vec<f64>]) -> f64 {
    let all: Vec<f64> = chains.iter().flatten().copied().collect();
    let n = all.len() as f64;
    if n < 2.0 {
        return f64::NAN;
    }
    let mean = all.iter().sum::<f64>() / n;
    let var = all.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0);
    (var / ess_mean(chains)).sqrt()
}

/// Thresholds for [`warnings`]; the defaults follow Vehtari et al. 2021 and emcee.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct WarningThresholds {
    /// Flag R̂ above this (default 1.01).
    pub max_rhat: f64,
    /// Flag bulk or tail ESS below this (default 400).
    pub min_ess: f64,
    /// Flag chains shorter than this many τ (default 50).
    pub min_tau_multiple: f64,
    /// Flag a mean acceptance fraction outside this range (default 0.1–0.9).
    pub acceptance_range: (f64, f64),
}

impl Default for WarningThresholds {
    fn default() -> Self {
        WarningThresholds {
            max_rhat: 1.01,
            min_ess: 400.0,
            min_tau_multiple: 50.0,
            acceptance_range: (0.1, 0.9),
        }
    }
}

/// A convergence problem found by [`warnings`].
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum ConvergenceWarning {
    /// R̂ above the threshold (or NaN).
    RHat {
        /// Quantity name.
        name: String,
        /// R̂.
        value: f64,
        /// Threshold.
        threshold: f64,
    },
    /// Bulk or tail ESS below the threshold (or NaN).
    LowEss {
        /// Quantity name.
        name: String,
        /// "bulk" or "tail".
        which: &'static str,
        /// ESS.
        value: f64,
        /// Threshold.
        threshold: f64,
    },
    /// The chain is shorter than the required multiple of τ.
    ShortChain {
        /// Quantity name.
        name: String,
        /// Steps in the chain.
        n_steps: usize,
        /// τ of the quantity.
        tau: f64,
        /// Required multiple.
        multiple: f64,
    },
    /// Mean acceptance fraction outside the healthy range.
    Acceptance {
        /// Mean acceptance fraction.
        value: f64,
    },
}

impl fmt::Display for ConvergenceWarning {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ConvergenceWarning::RHat {
                name,
                value,
                threshold,
            } => write!(
                f,
                "{name}: R-hat = {value:.3} > {threshold} (not converged)"
            ),
            ConvergenceWarning::LowEss {
                name,
                which,
                value,
                threshold,
            } => write!(f, "{name}: {which} ESS = {value:.0} < {threshold:.0}"),
            ConvergenceWarning::ShortChain {
                name,
                n_steps,
                tau,
                multiple,
            } => write!(
                f,
                "{name}: chain of {n_steps} steps is shorter than {multiple} tau = {:.0} (tau = {tau:.1}); \
                 run longer",
                multiple * tau
            ),
            ConvergenceWarning::Acceptance { value } => {
                write!(
                    f,
                    "mean acceptance fraction {value:.3} is outside the healthy range"
                )
            }
        }
    }
}

/// Per-quantity inputs for [`warnings`].
#[derive(Debug, Clone, PartialEq)]
pub struct QuantityDiagnostics<'a> {
    /// Quantity name.
    pub name: &'a str,
    /// Rank-normalised split-R̂.
    pub r_hat: f64,
    /// Bulk ESS.
    pub ess_bulk: f64,
    /// Tail ESS.
    pub ess_tail: f64,
    /// τ in steps (NaN if unknown).
    pub tau: f64,
}

/// Lists every threshold violation. `n_steps` is the full chain length (in steps, before burn-in) that
/// τ is compared with, and `acceptance` the mean acceptance fraction.
pub fn warnings(
    quantities: &[QuantityDiagnostics<'_>],
    n_steps: usize,
    acceptance: f64,
    thresholds: &WarningThresholds,
) -> Vec<ConvergenceWarning> {
    let mut out = Vec::new();
    for q in quantities {
        // NaN diagnostics are flagged too.
        if q.r_hat.is_nan() || q.r_hat > thresholds.max_rhat {
            out.push(ConvergenceWarning::RHat {
                name: q.name.to_string(),
                value: q.r_hat,
                threshold: thresholds.max_rhat,
            });
        }
        for (which, value) in [("bulk", q.ess_bulk), ("tail", q.ess_tail)] {
            if value.is_nan() || value < thresholds.min_ess {
                out.push(ConvergenceWarning::LowEss {
                    name: q.name.to_string(),
                    which,
                    value,
                    threshold: thresholds.min_ess,
                });
            }
        }
        let needed = thresholds.min_tau_multiple * q.tau;
        if needed.is_nan() || (n_steps as f64) < needed {
            out.push(ConvergenceWarning::ShortChain {
                name: q.name.to_string(),
                n_steps,
                tau: q.tau,
                multiple: thresholds.min_tau_multiple,
            });
        }
    }
    let (lo, hi) = thresholds.acceptance_range;
    if !(acceptance >= lo && acceptance <= hi) {
        out.push(ConvergenceWarning::Acceptance { value: acceptance });
    }
    out
}

/// Fraction of samples outside `[lo, hi]`, per column (`columns[j]` = all samples of column j,
/// `bounds[j]` its box, e.g. the surrogate's training range). Columns without a box are skipped
/// by passing infinite bounds.
pub fn fraction_outside(columns: &[Vec<f64>], bounds: &[(f64, f64)]) -> Vec<f64> {
    columns
        .iter()
        .zip(bounds)
        .map(|(col, &(lo, hi))| {
            if col.is_empty() {
                return f64::NAN;
            }
            col.iter().filter(|&&x| !(x >= lo && x <= hi)).count() as f64 / col.len() as f64
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::rngs::StdRng;
    use rand::{RngExt, SeedableRng};
    use rand_distr::{Distribution, StandardNormal};

    fn ar1(phi: f64, n: usize, walkers: usize, seed: u64) -> Vec<Vec<f64>> {
        let mut rng = StdRng::seed_from_u64(seed);
        let s = (1.0 - phi * phi).sqrt();
        (0..walkers)
            .map(|_| {
                let mut x: f64 = StandardNormal.sample(&mut rng);
                (0..n)
                    .map(|_| {
                        let e: f64 = StandardNormal.sample(&mut rng);
                        x = phi * x + s * e;
                        x
                    })
                    .collect()
            })
            .collect()
    }

    #[test]
    fn tau_of_ar1_matches_analytic() {
        for (phi, seed) in [(0.0, 1), (0.5, 2), (0.9, 3)] {
            let chains = ar1(phi, 4000, 32, seed);
            let tau = integrated_time(&chains, 5.0);
            let want = (1.0 + phi) / (1.0 - phi);
            assert!(
                (tau - want).abs() < 0.08 * want + 0.05,
                "phi {phi}: tau {tau} vs {want}"
            );
        }
    }

    #[test]
    fn ess_of_ar1_matches_analytic() {
        let phi: f64 = 0.8;
        let chains = ar1(phi, 2000, 8, 11);
        let total = 16_000.0;
        let want = total * (1.0 - phi) / (1.0 + phi);
        let bulk = ess_bulk(&chains);
        let mean = ess_mean(&chains);
        assert!((bulk / want - 1.0).abs() < 0.15, "bulk {bulk} vs {want}");
        assert!((mean / want - 1.0).abs() < 0.15, "mean {mean} vs {want}");
        // Indicators decorrelate faster than the chain itself, so tail ESS ≥ bulk ESS here.
        let tail = ess_tail(&chains);
        assert!(tail > 0.9 * want && tail < 3.0 * want, "tail {tail}");
        let iid = ar1(0.0, 2000, 8, 12);
        let tail_iid = ess_tail(&iid);
        assert!((tail_iid / total - 1.0).abs() < 0.15, "iid tail {tail_iid}");
        // MCSE of the mean ≈ sd / √ESS.
        let mcse = mcse_mean(&chains);
        assert!(
            (mcse / (1.0 / want.sqrt()) - 1.0).abs() < 0.15,
            "mcse {mcse}"
        );
    }

    #[test]
    fn rhat_is_one_for_iid_and_flags_separated_chains() {
        let mut rng = StdRng::seed_from_u64(5);
        let iid: Vec<Vec<f64>> = (0..8)
            .map(|_| (0..1000).map(|_| StandardNormal.sample(&mut rng)).collect())
            .collect();
        let r = rank_rhat(&iid);
        assert!((r - 1.0).abs() < 0.01, "iid R-hat {r}");
        let apart: Vec<Vec<f64>> = iid
            .iter()
            .enumerate()
            .map(|(k, c)| c.iter().map(|x| x + 2.0 * k as f64).collect())
            .collect();
        assert!(rank_rhat(&apart) > 1.1);
        // Same location, different scales: only the folded R̂ catches it.
        let scales: Vec<Vec<f64>> = iid
            .iter()
            .enumerate()
            .map(|(k, c)| c.iter().map(|x| x * (1.0 + 2.0 * k as f64)).collect())
            .collect();
        assert!(rank_rhat(&scales) > 1.1);
        // A drifting single chain: split-R̂ notices the trend.
        let drift: Vec<Vec<f64>> = vec![
            (0..2000)
                .map(|i| i as f64 / 200.0 + rng.random::<f64>())
                .collect(),
        ];
        assert!(rank_rhat(&drift) > 1.1);
        // Ragged or tiny input gives numbers or NaN, never a panic.
        let ragged = vec![iid[0].clone(), iid[1][..500].to_vec()];
        assert!(rank_rhat(&ragged).is_finite());
        assert!(ess_bulk(&ragged).is_finite());
        assert!(rank_rhat(&[vec![1.0]]).is_nan());
        assert!(ess_tail(&[]).is_nan());
    }

    #[test]
    fn warnings_flag_each_threshold() {
        let q = [
            QuantityDiagnostics {
                name: "a",
                r_hat: 1.001,
                ess_bulk: 1000.0,
                ess_tail: 900.0,
                tau: 10.0,
            },
            QuantityDiagnostics {
                name: "b",
                r_hat: 1.05,
                ess_bulk: 100.0,
                ess_tail: f64::NAN,
                tau: 30.0,
            },
        ];
        let w = warnings(&q, 1000, 0.3, &WarningThresholds::default());
        assert_eq!(w.len(), 4, "{w:?}");
        assert!(matches!(&w[0], ConvergenceWarning::RHat { name, .. } if name == "b"));
        assert!(matches!(
            w[3],
            ConvergenceWarning::ShortChain { n_steps: 1000, .. }
        ));
        let w2 = warnings(&q[..1], 1000, 0.95, &WarningThresholds::default());
        assert_eq!(w2, vec![ConvergenceWarning::Acceptance { value: 0.95 }]);
        assert!(w[0].to_string().contains("R-hat"));
    }

    #[test]
    fn fraction_outside_counts_per_column() {
        let cols = vec![vec![0.0, 0.5, 1.5, 2.0], vec![-1.0, 0.0, 0.1, 0.2]];
        let f = fraction_outside(&cols, &[(0.0, 1.0), (0.0, f64::INFINITY)]);
        assert_eq!(f, vec![0.5, 0.25]);
    }
}
