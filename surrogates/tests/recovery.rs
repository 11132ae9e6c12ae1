//! The GP recovers a known smooth 5-D function with calibrated uncertainty.
mod common;
use common::*;
use surrogates::{InputTransform, KernelKind, MeanKind, OutputTransform, Surrogate, TrainOptions};

fn check(kernel: KernelKind, mean: MeanKind, rmse_max: f64) {
    // 100 maximin-LHS training points, 400 held-out points from an independent design.
    let x = design(100, 5, 11);
    let t = table(&x, &["f"], &[&f5]);
    let opts = TrainOptions {
        kernel,
        mean,
        seed: 3,
        ..Default::default()
    };
    let (s, rep) = Surrogate::train(&t, &opts).unwrap();
    let test = design(400, 5, 12345);
    let preds = s.predict_batch(&test).unwrap();
    let mut se = 0.0;
    let mut inside = 0;
    let mut z2 = 0.0;
    for (p, xt) in preds.iter().zip(&test) {
        let truth = f5(xt);
        z2 += (p[0].mean - truth).powi(2) / p[0].variance;
        se += (p[0].mean - truth).powi(2);
        let (lo, hi) = p[0].interval(0.95);
        if truth >= lo && truth <= hi {
            inside += 1;
        }
    }
    let rmse = (se / test.len() as f64).sqrt();
    let cov = inside as f64 / test.len() as f64;
    eprintln!(
        "{kernel:?} {mean:?}: rmse {rmse:.4e} coverage95 {cov:.3} mean z2 {:.3} report {:?}",
        z2 / test.len() as f64,
        rep.outputs[0]
    );
    assert!(rmse < rmse_max, "RMSE {rmse} >= {rmse_max}");
    assert!(
        (0.85..=1.0).contains(&cov),
        "95% coverage {cov} outside [0.85, 1]"
    );
    assert_eq!(rep.outputs[0].n_starts, 16);
}

#[test]
fn matern52_constant_mean_recovers_f5() {
    check(KernelKind::Matern52, MeanKind::Constant, 0.02);
}

#[test]
fn squared_exponential_linear_mean_recovers_f5() {
    check(KernelKind::SquaredExponential, MeanKind::Linear, 0.02);
}

/// Same function seen through transforms: inputs x' = 10^(2x) on [1, 100] (log10 transform
/// recovers the cube), output y = exp(f) (log transform recovers f).
#[test]
fn recovers_through_log_transforms() {
    let xu = design(100, 5, 21);
    let x: Vec<Vec<f64>> = xu
        .iter()
        .map(|r| r.iter().map(|v| 10f64.powf(2.0 * v)).collect())
        .collect();
    let g = |xo: &[f64]| -> f64 {
        let u: Vec<f64> = xo.iter().map(|v| v.log10() / 2.0).collect();
        f5(&u).exp()
    };
    let t = table(&x, &["y"], &[&g]);
    let opts = TrainOptions {
        input_transforms: vec![InputTransform::Log10 { offset: 0.0 }; 5],
        output_transforms: vec![OutputTransform::Log],
        ..Default::default()
    };
    let (s, _) = Surrogate::train(&t, &opts).unwrap();
    let test: Vec<Vec<f64>> = design(300, 5, 999)
        .iter()
        .map(|r| r.iter().map(|v| 10f64.powf(2.0 * v)).collect())
        .collect();
    let mut se = 0.0;
    let mut inside = 0;
    for xt in &test {
        let p = s.predict(xt).unwrap()[0];
        let truth = g(xt);
        se += ((p.median - truth) / truth).powi(2);
        let (lo, hi) = p.interval(0.95);
        inside += (truth >= lo && truth <= hi) as usize;
    }
    let rel_rmse = (se / test.len() as f64).sqrt();
    let cov = inside as f64 / test.len() as f64;
    eprintln!("log transforms: relative rmse {rel_rmse:.3e}, coverage {cov:.3}");
    assert!(rel_rmse < 0.03, "relative RMSE {rel_rmse}");
    assert!((0.85..=1.0).contains(&cov), "coverage {cov}");
}

/// With known heteroscedastic noise the model does not interpolate the noisy values and its
/// predictive intervals still cover the true function.
#[test]
fn noisy_data_with_known_sd() {
    let x = design(120, 5, 5);
    let z = normals(120, 77);
    let sd: Vec<f64> = x.iter().map(|r| 0.02 + 0.05 * r[0]).collect();
    let y: Vec<Vec<f64>> = x
        .iter()
        .zip(&z)
        .zip(&sd)
        .map(|((r, e), s)| vec![f5(r) + s * e])
        .collect();
    let t = surrogates::TrainingTable::from_rows(
        &spec(5, &["f"]),
        None,
        x.clone(),
        y,
        Some(vec![Some(sd)]),
    )
    .unwrap();
    let (s, rep) = Surrogate::train(&t, &TrainOptions::default()).unwrap();
    let test = design(300, 5, 4242);
    let mut se = 0.0;
    let mut inside = 0;
    for xt in &test {
        let p = s.predict(xt).unwrap()[0];
        se += (p.mean - f5(xt)).powi(2);
        let (lo, hi) = p.interval(0.95);
        inside += (f5(xt) >= lo && f5(xt) <= hi) as usize;
    }
    let rmse = (se / test.len() as f64).sqrt();
    let cov = inside as f64 / test.len() as f64;
    eprintln!(
        "noisy: rmse {rmse:.3e} coverage {cov:.3} {:?}",
        rep.outputs[0].warnings
    );
    assert!(rmse < 0.05, "rmse {rmse}");
    assert!((0.85..=1.0).contains(&cov), "coverage {cov}");
    let loo = s.loo();
    let c = loo.outputs[0].coverage95;
    assert!((0.85..=1.0).contains(&c), "LOO coverage {c}");
}

/// Hyperparameters at a bound are reported as warnings: an input the output does not depend on
/// (lengthscale at the upper bound) and noise-free data (noise at the lower bound).
#[test]
fn bound_hits_are_reported() {
    let x = design(40, 3, 2);
    let g = |r: &[f64]| (2.0 * r[0]).sin() + r[1];
    let t = table(&x, &["g"], &[&g]);
    let (_, rep) = Surrogate::train(
        &t,
        &TrainOptions {
            n_starts: 10,
            ..Default::default()
        },
    )
    .unwrap();
    let w = &rep.outputs[0].warnings;
    assert!(
        w.iter()
            .any(|m| m.contains("'x3'") && m.contains("upper bound")),
        "{w:?}"
    );
    assert!(!w.iter().any(|m| m.contains("'x1'")), "{w:?}");
    assert!(
        w.iter()
            .any(|m| m.contains("noise variance is at its lower bound")),
        "{w:?}"
    );
    let ls = &rep.outputs[0].lengthscales;
    assert!(ls[2] > 19.0 && ls[0] < 5.0, "{ls:?}");
}
