//! Posterior summaries per quantity and a human-readable formatter.

use rayon::prelude::*;
use serde::Serialize;

use crate::diagnostics::{ess_bulk, ess_tail, mcse_mean, quantile_sorted, rank_rhat};
use crate::sampler::ensemble::Chain;

/// Summary statistics of one quantity's posterior samples.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct QuantitySummary {
    /// Quantity name.
    pub name: String,
    /// Number of samples summarised.
    pub n_samples: usize,
    /// Mean.
    pub mean: f64,
    /// Standard deviation.
    pub sd: f64,
    /// Median.
    pub median: f64,
    /// 2.5 % quantile.
    pub q2_5: f64,
    /// 5 % quantile (one-sided 95 % lower limit).
    pub q5: f64,
    /// 16 % quantile.
    pub q16: f64,
    /// 84 % quantile.
    pub q84: f64,
    /// 95 % quantile (one-sided 95 % upper limit).
    pub q95: f64,
    /// 97.5 % quantile.
    pub q97_5: f64,
    /// Shortest interval holding 68 % of the samples.
    pub hpd68: [f64; 2],
    /// Shortest interval holding 95 % of the samples.
    pub hpd95: [f64; 2],
    /// Rank-normalised split-R̂.
    pub r_hat: f64,
    /// Bulk effective sample size.
    pub ess_bulk: f64,
    /// Tail effective sample size.
    pub ess_tail: f64,
    /// Monte-Carlo standard error of the mean.
    pub mcse_mean: f64,
}

/// Shortest interval of sorted samples containing a fraction `p` of them.
pub fn hpd_interval(sorted: &[f64], p: f64) -> [f64; 2] {
    let n = sorted.len();
    if n == 0 {
        return [f64::NAN, f64::NAN];
    }
    let k = ((p * n as f64).ceil() as usize).clamp(1, n);
    let mut best = (f64::INFINITY, 0);
    for i in 0..=n - k {
        let w = sorted[i + k - 1] - sorted[i];
        if w < best.0 {
            best = (w, i);
        }
    }
    [sorted[best.1], sorted[best.1 + k - 1]]
}

/// Summarises one quantity from per-walker chains (already burnt in and thinned).
pub fn summarise(name: &str, chains: &[Vec<f64>]) -> QuantitySummary {
    let mut all: Vec<f64> = chains.iter().flatten().copied().collect();
    all.sort_by(f64::total_cmp);
    let n = all.len();
    let mean = all.iter().sum::<f64>() / n as f64;
    let sd = if n > 1 {
        (all.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt()
    } else {
        f64::NAN
    };
    let q = |p: f64| quantile_sorted(&all, p);
    QuantitySummary {
        name: name.to_string(),
        n_samples: n,
        mean,
        sd,
        median: q(0.5),
        q2_5: q(0.025),
        q5: q(0.05),
        q16: q(0.16),
        q84: q(0.84),
        q95: q(0.95),
        q97_5: q(0.975),
        hpd68: hpd_interval(&all, 0.68),
        hpd95: hpd_interval(&all, 0.95),
        r_hat: rank_rhat(chains),
        ess_bulk: ess_bulk(chains),
        ess_tail: ess_tail(chains),
        mcse_mean: mcse_mean(chains),
    }
}

/// Summaries of every parameter (named `param_names`, in order) followed by every blob of the chain,
/// after the chain's recorded burn-in and thinning.
pub fn summarise_chain(chain: &Chain, param_names: &[String]) -> Vec<QuantitySummary> {
    let n_params = chain.dim.min(param_names.len());
    (0..n_params + chain.blob_names.len())
        .into_par_iter()
        .map(|i| {
            if i < n_params {
                summarise(&param_names[i], &chain.param_chains(i))
            } else {
                let b = i - n_params;
                summarise(&chain.blob_names[b], &chain.blob_chains(b))
            }
        })
        .collect()
}

/// Fraction of the prior range within which a 2.5 %/97.5 % quantile counts as "at the bound".
pub const BOUND_TOLERANCE: f64 = 0.02;

/// `x` with `sig` significant digits, in scientific notation outside [1e-3, 1e5).
fn fmt_sig(x: f64, sig: usize) -> String {
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    let e = x.abs().log10().floor() as i32;
    if (-3..5).contains(&e) {
        let decimals = (sig as i32 - 1 - e).max(0) as usize;
        format!("{x:.decimals$}")
    } else {
        format!("{:.*e}", sig.saturating_sub(1), x)
    }
}

/// One line per quantity, e.g. `bulk_density_kgm3   2213 +118 −91` (median with the 16/84 % quantiles)
/// or, when the posterior piles up at a prior bound, a one-sided 95 % limit such as
/// `cohesion_pa   < 4.1 (95 %)`.
///
/// Rule: with `bounds = Some((lo, hi))` (the prior range), if `q2.5 − lo < 0.02 (hi − lo)` and the
/// upper tail is not also at its bound, the 95 % upper limit `q95` is reported; symmetrically
/// `> q5` at the upper bound. The errors get two significant digits and the median the same decimal
/// place; values of magnitude ≥ 1e5 or < 1e-3 are written as `(m +u −d)eN`.
pub fn format_summary(s: &QuantitySummary, bounds: Option<(f64, f64)>) -> String {
    if let Some((lo, hi)) = bounds.filter(|(lo, hi)| lo.is_finite() && hi.is_finite() && hi > lo) {
        let tol = BOUND_TOLERANCE * (hi - lo);
        let at_lo = s.q2_5 - lo < tol;
        let at_hi = hi - s.q97_5 < tol;
        if at_lo && !at_hi {
            return format!("{:<24} < {} (95 %)", s.name, fmt_sig(s.q95, 2));
        }
        if at_hi && !at_lo {
            return format!("{:<24} > {} (95 %)", s.name, fmt_sig(s.q5, 2));
        }
    }
    let (m, up, down) = (s.median, s.q84 - s.median, s.median - s.q16);
    let err = up.min(down);
    if !(err > 0.0 && m.is_finite()) {
        return format!("{:<24} {}", s.name, fmt_sig(m, 4));
    }
    let scale_exp = if m != 0.0 {
        let e = m.abs().log10().floor() as i32;
        if (-3..5).contains(&e) { 0 } else { e }
    } else {
        0
    };
    let f = 10f64.powi(-scale_exp);
    // Decimals from the error in original units (exact powers of ten stay exact).
    let decimals = (1 - err.log10().floor() as i32 + scale_exp).max(0) as usize;
    let body = format!(
        "{:.d$} +{:.d$} \u{2212}{:.d$}",
        m * f,
        up * f,
        down * f,
        d = decimals
    );
    if scale_exp == 0 {
        format!("{:<24} {body}", s.name)
    } else {
        format!("{:<24} ({body})e{scale_exp}", s.name)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand::rngs::StdRng;
    use rand_distr::{Distribution, Exp, StandardNormal};

    fn dummy(name: &str, median: f64, q16: f64, q84: f64) -> QuantitySummary {
        QuantitySummary {
            name: name.into(),
            n_samples: 1000,
            mean: median,
            sd: 1.0,
            median,
            q2_5: q16 - 1.0,
            q5: q16 - 0.5,
            q16,
            q84,
            q95: q84 + 0.5,
            q97_5: q84 + 1.0,
            hpd68: [q16, q84],
            hpd95: [q16 - 1.0, q84 + 1.0],
            r_hat: 1.0,
            ess_bulk: 1000.0,
            ess_tail: 1000.0,
            mcse_mean: 0.01,
        }
    }

    #[test]
    fn summary_of_normal_samples_matches_theory() {
        let mut rng = StdRng::seed_from_u64(9);
        let chains: Vec<Vec<f64>> = (0..4)
            .map(|_| {
                (0..5000)
                    .map(|_| {
                        let z: f64 = StandardNormal.sample(&mut rng);
                        2.0 + 3.0 * z
                    })
                    .collect()
            })
            .collect();
        let s = summarise("x", &chains);
        assert!((s.mean - 2.0).abs() < 0.1);
        assert!((s.sd - 3.0).abs() < 0.1);
        assert!((s.q16 - (2.0 - 3.0 * 0.994_457_883)).abs() < 0.12);
        assert!((s.q97_5 - (2.0 + 3.0 * 1.959_963_985)).abs() < 0.2);
        // The HPD of a symmetric density is the central interval.
        assert!((s.hpd95[0] - (2.0 - 3.0 * 1.96)).abs() < 0.2);
        assert!((s.hpd68[1] - s.hpd68[0] - 6.0 * 0.994_457_883).abs() < 0.2);
        assert!((s.r_hat - 1.0).abs() < 0.01);
        assert!(s.ess_bulk > 15_000.0 && s.ess_tail > 10_000.0, "{s:?}");
    }

    #[test]
    fn hpd_of_exponential_starts_at_zero() {
        let mut rng = StdRng::seed_from_u64(4);
        let exp = Exp::new(1.0).unwrap();
        let mut x: Vec<f64> = (0..20_000).map(|_| exp.sample(&mut rng)).collect();
        x.sort_by(f64::total_cmp);
        let [lo, hi] = hpd_interval(&x, 0.95);
        assert!(lo < 0.01);
        // Exact shortest 95 % interval of Exp(1) is [0, ln 20] = [0, 2.996].
        assert!((hi - 20f64.ln()).abs() < 0.1, "{hi}");
    }

    #[test]
    fn formatter_reports_two_sided_and_one_sided_values() {
        let s = dummy("bulk_density_kgm3", 2213.4, 2122.0, 2331.0);
        let line = format_summary(&s, Some((1000.0, 4000.0)));
        assert!(line.ends_with("2213 +118 \u{2212}91"), "{line}");
        let mut c = dummy("cohesion_pa", 1.5, 0.6, 2.8);
        c.q2_5 = 0.05;
        c.q95 = 4.1234;
        let line = format_summary(&c, Some((0.0, 100.0)));
        assert!(line.ends_with("< 4.1 (95 %)"), "{line}");
        let mut h = dummy("phi", 0.58, 0.55, 0.595);
        h.q97_5 = 0.599;
        h.q2_5 = 0.5;
        h.q5 = 0.5234;
        assert!(format_summary(&h, Some((0.1, 0.6))).ends_with("> 0.52 (95 %)"));
        let m = dummy("ejecta_mass_kg", 2.2e7, 2.1e7, 2.35e7);
        let line = format_summary(&m, None);
        assert!(line.ends_with("(2.20 +0.15 \u{2212}0.10)e7"), "{line}");
        let small = dummy("x", 0.123_456, 0.120_001, 0.129_9);
        assert!(format_summary(&small, None).ends_with("0.1235 +0.0064 \u{2212}0.0035"));
    }
}
