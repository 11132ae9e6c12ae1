//! Analytic gradients against central finite differences: the log marginal likelihood (+ priors)
//! for each kernel and mean, and the predictive mean/variance through input and output transforms.
mod common;
use common::*;
use surrogates::fit::{Prepared, neg_log_posterior, theta_to_hyper};
use surrogates::gp::{GpData, GpModel};
use surrogates::{
    InputTransform, KernelKind, MeanKind, OutputTransform, Surrogate, TrainOptions, TrainingTable,
};

fn data(n: usize, d: usize, known: bool) -> GpData {
    let x = design(n, d, 8);
    let z = normals(n, 3);
    let y: Vec<f64> = x
        .iter()
        .zip(&z)
        .map(|(r, e)| (3.0 * r[0]).sin() + r[1] * r[d - 1] + 0.05 * e)
        .collect();
    let kn = if known {
        x.iter().map(|r| 1e-3 * (1.0 + r[0])).collect()
    } else {
        vec![0.0; n]
    };
    GpData {
        n,
        d,
        u: x.concat(),
        y,
        known_noise: kn,
    }
}

#[test]
fn log_marginal_likelihood_gradient_matches_finite_differences() {
    for kernel in [KernelKind::Matern52, KernelKind::SquaredExponential] {
        for mean in [MeanKind::Constant, MeanKind::Linear] {
            for known in [false, true] {
                let dat = data(40, 3, known);
                let prep = Prepared::new(&dat, kernel, mean);
                for theta in [
                    vec![-1.0, -0.3, 0.4, 0.2, -4.0],
                    vec![0.5, -1.5, -0.7, -0.8, -2.0],
                ] {
                    let (f, g) = neg_log_posterior(&prep, &theta).unwrap();
                    // Value agrees with the model assembly path (LML) plus the documented priors.
                    let hyp = theta_to_hyper(&theta);
                    let model = GpModel::assemble(
                        dat.clone(),
                        kernel,
                        mean,
                        hyp.clone(),
                        1e-10 * surrogates::gp::mean_diag(&dat, &hyp),
                    )
                    .unwrap();
                    let lp: f64 = theta[..3]
                        .iter()
                        .map(|t| -0.5 * ((t + std::f64::consts::LN_2) / 1.5).powi(2))
                        .sum::<f64>()
                        - 0.5 * (theta[3] / 3.0).powi(2);
                    let f_ref = -(model.log_marginal_likelihood() + lp) / 40.0;
                    assert!(
                        (f - f_ref).abs() < 1e-10 * f.abs().max(1.0),
                        "value {f} vs {f_ref}"
                    );
                    for k in 0..theta.len() {
                        let h = 1e-5;
                        let mut tp = theta.clone();
                        tp[k] += h;
                        let mut tm = theta.clone();
                        tm[k] -= h;
                        let fd = (neg_log_posterior(&prep, &tp).unwrap().0
                            - neg_log_posterior(&prep, &tm).unwrap().0)
                            / (2.0 * h);
                        let err = (g[k] - fd).abs();
                        assert!(
                            err < 1e-6 + 1e-5 * fd.abs(),
                            "{kernel:?} {mean:?} known={known} theta={theta:?} k={k}: analytic {} fd {fd}",
                            g[k]
                        );
                    }
                }
            }
        }
    }
}

fn model(kernel: KernelKind, mean: MeanKind) -> Surrogate {
    // Inputs: x1 in [0.5, 50] (log10 with offset 0.5), x2 linear in [-1, 1], x3 log10 in [1, 10].
    let u = design(40, 3, 4);
    let x: Vec<Vec<f64>> = u
        .iter()
        .map(|r| {
            vec![
                10f64.powf(2.0 * r[0]) * 0.5 - 0.0,
                2.0 * r[1] - 1.0,
                10f64.powf(r[2]),
            ]
        })
        .collect();
    let y: Vec<Vec<f64>> = u
        .iter()
        .map(|r| {
            let a = (2.0 * r[0]).sin() + r[1] * r[2];
            vec![a, (0.5 * a).exp(), 1.0 + (0.3 * a + r[1]).exp()]
        })
        .collect();
    let spec = surrogates::TableSpec {
        inputs: names("x", 3),
        outputs: vec!["lin".into(), "pos".into(), "beta".into()],
    };
    let t = TrainingTable::from_rows(&spec, None, x, y, None).unwrap();
    let opts = TrainOptions {
        kernel,
        mean,
        n_starts: 10,
        input_transforms: vec![
            InputTransform::Log10 { offset: 0.5 },
            InputTransform::Linear,
            InputTransform::Log10 { offset: 0.0 },
        ],
        output_transforms: vec![
            OutputTransform::Identity,
            OutputTransform::Log,
            OutputTransform::LogMinusOne,
        ],
        ..Default::default()
    };
    Surrogate::train(&t, &opts).unwrap().0
}

#[test]
fn prediction_gradients_match_finite_differences() {
    for kernel in [KernelKind::Matern52, KernelKind::SquaredExponential] {
        for mean in [MeanKind::Constant, MeanKind::Linear] {
            let s = model(kernel, mean);
            let pts = [
                vec![3.0, 0.2, 2.0],
                vec![20.0, -0.7, 7.5],
                vec![0.9, 0.9, 1.3],
            ];
            for x in &pts {
                let g = s.predict_with_gradients(x).unwrap();
                let simple = s.predict_with_gradient(x).unwrap();
                for j in 0..3 {
                    let h = 1e-4 * x[j].abs().max(1.0);
                    let mut xp = x.clone();
                    xp[j] += h;
                    let mut xm = x.clone();
                    xm[j] -= h;
                    let pp = s.predict(&xp).unwrap();
                    let pm = s.predict(&xm).unwrap();
                    for o in 0..3 {
                        let fd = |a: f64, b: f64| (a - b) / (2.0 * h);
                        let checks = [
                            ("mean", g[o].mean[j], fd(pp[o].mean, pm[o].mean)),
                            (
                                "variance",
                                g[o].variance[j],
                                fd(pp[o].variance, pm[o].variance),
                            ),
                            ("z_mean", g[o].z_mean[j], fd(pp[o].z_mean, pm[o].z_mean)),
                            (
                                "z_variance",
                                g[o].z_variance[j],
                                fd(pp[o].z_variance, pm[o].z_variance),
                            ),
                        ];
                        for (what, an, num) in checks {
                            let scale = an.abs().max(num.abs()).max(1e-3);
                            assert!(
                                (an - num).abs() < 2e-5 * scale,
                                "{kernel:?} {mean:?} x={x:?} j={j} output {o} {what}: analytic {an} fd {num}"
                            );
                        }
                        assert_eq!(simple[o].1[j].to_bits(), g[o].mean[j].to_bits());
                    }
                }
            }
        }
    }
}
