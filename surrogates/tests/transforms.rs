//! Back-transformed predictive moments: analytic lognormal moments and a Monte Carlo check;
//! quantiles; delta-method noise.
mod common;
use common::normals;
use surrogates::{OutputTransform, Prediction};

#[test]
fn lognormal_moments_match_monte_carlo() {
    let z = normals(400_000, 2024);
    for (m, v) in [(0.3f64, 0.04f64), (-1.0, 0.5), (2.0, 0.01)] {
        for t in [
            OutputTransform::Log,
            OutputTransform::LogMinusOne,
            OutputTransform::Identity,
        ] {
            let samples: Vec<f64> = z.iter().map(|e| t.inverse(m + v.sqrt() * e)).collect();
            let n = samples.len() as f64;
            let mean = samples.iter().sum::<f64>() / n;
            let var = samples.iter().map(|s| (s - mean).powi(2)).sum::<f64>() / (n - 1.0);
            let (am, av) = t.moments(m, v);
            // Monte Carlo standard errors: sd/√n for the mean, ≈ sd²·√((κ−1)/n) for the variance.
            let se_m = (av / n).sqrt();
            assert!(
                (mean - am).abs() < 5.0 * se_m,
                "{t:?} m={m} v={v}: MC mean {mean} vs {am}"
            );
            let kurt = samples.iter().map(|s| (s - mean).powi(4)).sum::<f64>() / n / (var * var);
            let se_v = var * ((kurt - 1.0) / n).sqrt();
            assert!(
                (var - av).abs() < 5.0 * se_v,
                "{t:?} m={m} v={v}: MC var {var} vs {av}"
            );
        }
    }
}

#[test]
fn lognormal_moments_analytic() {
    let (m, v) = (0.7, 0.3);
    let (mean, var) = OutputTransform::Log.moments(m, v);
    assert!((mean - (m + v / 2.0f64).exp()).abs() < 1e-15);
    assert!((var - (v.exp() - 1.0) * (2.0 * m + v).exp()).abs() < 1e-12);
    let (mean1, var1) = OutputTransform::LogMinusOne.moments(m, v);
    assert!((mean1 - 1.0 - mean).abs() < 1e-15);
    assert_eq!(var1, var);
    assert_eq!(OutputTransform::Identity.moments(m, v), (m, v));
}

#[test]
fn quantiles_median_interval_and_noise() {
    let p = Prediction::from_transformed(OutputTransform::LogMinusOne, 0.5, 0.09, 0.01);
    assert!((p.median - (1.0 + 0.5f64.exp())).abs() < 1e-14);
    assert!((p.quantile(0.5) - p.median).abs() < 1e-12);
    let (lo, hi) = p.interval(0.95);
    assert!((lo - (1.0 + (0.5 - 1.959963984540054 * 0.3f64).exp())).abs() < 1e-9);
    assert!((hi - (1.0 + (0.5 + 1.959963984540054 * 0.3f64).exp())).abs() < 1e-9);
    assert!(p.mean > p.median, "lognormal mean exceeds median");
    let q = p.with_noise();
    assert!((q.z_variance - 0.10).abs() < 1e-15);
    assert!(q.variance > p.variance);
    assert_eq!(p.sd(), p.variance.sqrt());
}

#[test]
fn delta_method_known_noise() {
    assert_eq!(OutputTransform::Identity.sd_to_transformed(5.0, 0.2), 0.2);
    assert!((OutputTransform::Log.sd_to_transformed(5.0, 0.2) - 0.04).abs() < 1e-15);
    assert!((OutputTransform::LogMinusOne.sd_to_transformed(3.0, 0.2) - 0.1).abs() < 1e-15);
}
