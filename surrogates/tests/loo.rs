//! Closed-form leave-one-out equals brute-force refits with the hyperparameters (and jitter)
//! held fixed.
mod common;
use common::*;
use surrogates::gp::{GpData, GpModel, Hyperparameters};
use surrogates::{KernelKind, MeanKind, OutputTransform, Surrogate, TrainOptions, TrainingTable};

fn brute_force(model: &GpModel) -> (Vec<f64>, Vec<f64>) {
    let dat = model.data();
    let mut mean = Vec::new();
    let mut var = Vec::new();
    for i in 0..dat.n {
        let sub = GpModel::assemble(
            dat.without(i),
            model.kernel(),
            model.mean_kind(),
            model.hyper().clone(),
            model.jitter(),
        )
        .unwrap();
        let mut s = sub.scratch();
        let (m, v) = sub.predict(dat.row(i), &mut s);
        mean.push(m);
        var.push(v + model.point_noise(i));
    }
    (mean, var)
}

#[test]
fn closed_form_loo_equals_brute_force_gp_level() {
    let n = 20;
    let x = design(n, 3, 31);
    let z = normals(n, 9);
    let y: Vec<f64> = x
        .iter()
        .zip(&z)
        .map(|(r, e)| (4.0 * r[0]).cos() + r[1] - r[2] * r[2] + 0.1 * e)
        .collect();
    let kn: Vec<f64> = (0..n).map(|i| 0.002 * (i % 3) as f64).collect();
    let dat = GpData {
        n,
        d: 3,
        u: x.concat(),
        y,
        known_noise: kn,
    };
    let hyper = Hyperparameters {
        lengthscales: vec![0.4, 0.7, 1.1],
        signal_variance: 1.3,
        noise_variance: 0.01,
    };
    for kernel in [KernelKind::Matern52, KernelKind::SquaredExponential] {
        for mean in [MeanKind::Constant, MeanKind::Linear] {
            let model = GpModel::assemble(dat.clone(), kernel, mean, hyper.clone(), 1e-9).unwrap();
            let (cm, cv) = model.loo();
            let (bm, bv) = brute_force(&model);
            for i in 0..n {
                assert!(
                    (cm[i] - bm[i]).abs() < 1e-9 * (1.0 + bm[i].abs()),
                    "{kernel:?} {mean:?} mean {i}: {} vs {}",
                    cm[i],
                    bm[i]
                );
                assert!(
                    (cv[i] - bv[i]).abs() < 1e-9 * bv[i],
                    "{kernel:?} {mean:?} var {i}: {} vs {}",
                    cv[i],
                    bv[i]
                );
            }
        }
    }
}

#[test]
fn surrogate_loo_report_in_original_units() {
    let n = 24;
    let x = design(n, 2, 5);
    let y: Vec<Vec<f64>> = x
        .iter()
        .map(|r| vec![1.0 + (r[0] + 0.5 * r[1]).exp()])
        .collect();
    let t = TrainingTable::from_rows(&spec(2, &["beta"]), None, x, y.clone(), None).unwrap();
    let opts = TrainOptions {
        output_transforms: vec![OutputTransform::LogMinusOne],
        n_starts: 10,
        ..Default::default()
    };
    let (s, _) = Surrogate::train(&t, &opts).unwrap();
    let rep = s.loo();
    let o = &rep.outputs[0];
    let (bm, bv) = brute_force(s.gp(0));
    let sc = s.output_scalers()[0];
    for i in 0..n {
        let zm = sc.mean + sc.sd * bm[i];
        let zv = sc.sd * sc.sd * bv[i];
        // The fitted model interpolates (noise at its floor): the brute-force variance
        // σ² − vᵀv loses ~8 digits to cancellation, hence the looser tolerance here.
        assert!((o.z_mean[i] - zm).abs() < 1e-8 * (1.0 + zm.abs()));
        assert!((o.z_sd[i] - zv.sqrt()).abs() < 1e-6 * zv.sqrt());
        let (m, v) = OutputTransform::LogMinusOne.moments(zm, zv);
        assert!((o.mean[i] - m).abs() < 1e-8 * m.abs());
        assert!((o.sd[i] - v.sqrt()).abs() < 1e-6 * v.sqrt());
        let zi = (y[i][0] - 1.0).ln();
        assert!(
            (o.standardised[i] - (zi - zm) / zv.sqrt()).abs()
                < 1e-6 * (1.0 + o.standardised[i].abs())
        );
        assert_eq!(o.actual[i], y[i][0]);
    }
    let sse: f64 = (0..n).map(|i| (o.actual[i] - o.mean[i]).powi(2)).sum();
    let ybar = o.actual.iter().sum::<f64>() / n as f64;
    let sst: f64 = o.actual.iter().map(|a| (a - ybar).powi(2)).sum();
    assert!((o.rmse - (sse / n as f64).sqrt()).abs() < 1e-12);
    assert!((o.q2 - (1.0 - sse / sst)).abs() < 1e-12);
    assert!(o.q2 > 0.9, "Q2 {}", o.q2);
    let c95 = o
        .standardised
        .iter()
        .filter(|r| r.abs() <= 1.959963984540054)
        .count() as f64
        / n as f64;
    assert_eq!(o.coverage95, c95);
    assert_eq!(o.ids, s.training_ids());
}
