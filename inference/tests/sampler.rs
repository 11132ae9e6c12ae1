//! End-to-end checks of the ensemble sampler on targets with known answers.

use inference::diagnostics::{ess_bulk, ess_mean, quantile_sorted, rank_rhat};
use inference::summary::summarise_chain;
use inference::{
    Chain, EnsembleSampler, Evaluation, ForwardError, ForwardModel, Init, Likelihood, LogDensity,
    LogPosterior, Observation, Parameter, ParameterSpace, Predicted, Prior, SamplerConfig,
    SamplerError,
};
use rand::SeedableRng;
use rand::rngs::StdRng;
use rand_distr::{Distribution, StandardNormal};
use rayon::prelude::*;

/// Zero-mean Gaussian with a dense precision matrix.
struct Gaussian {
    mean: Vec<f64>,
    precision: Vec<Vec<f64>>,
}

impl LogDensity for Gaussian {
    fn dim(&self) -> usize {
        self.mean.len()
    }
    fn blob_names(&self) -> Vec<String> {
        vec!["x0_squared".into()]
    }
    fn evaluate(&self, x: &[f64], blobs: &mut [f64]) -> Result<Evaluation, ForwardError> {
        let d = self.mean.len();
        let mut q = 0.0;
        for i in 0..d {
            for j in 0..d {
                q += (x[i] - self.mean[i]) * self.precision[i][j] * (x[j] - self.mean[j]);
            }
        }
        blobs[0] = x[0] * x[0];
        Ok(Evaluation {
            ln_prior: 0.0,
            ln_likelihood: -0.5 * q,
            ln_posterior: -0.5 * q,
        })
    }
}

/// Inverse of a small SPD matrix by Gauss–Jordan elimination (test helper).
fn invert(a: &[Vec<f64>]) -> Vec<Vec<f64>> {
    let n = a.len();
    let mut m: Vec<Vec<f64>> = a
        .iter()
        .enumerate()
        .map(|(i, r)| {
            let mut row = r.clone();
            row.extend((0..n).map(|j| f64::from(u8::from(i == j))));
            row
        })
        .collect();
    for c in 0..n {
        let p = m[c][c];
        for v in m[c].iter_mut() {
            *v /= p;
        }
        for r in 0..n {
            if r != c {
                let f = m[r][c];
                let pivot = m[c].clone();
                for (v, pv) in m[r].iter_mut().zip(&pivot) {
                    *v -= f * pv;
                }
            }
        }
    }
    m.into_iter().map(|r| r[n..].to_vec()).collect()
}

fn correlated_gaussian() -> (Gaussian, Vec<Vec<f64>>) {
    let d = 5;
    let sd = [1.0, 2.0, 0.5, 3.0, 1.5];
    let mean = vec![1.0, -2.0, 0.5, 10.0, 0.0];
    let cov: Vec<Vec<f64>> = (0..d)
        .map(|i| {
            (0..d)
                .map(|j| sd[i] * sd[j] * 0.7f64.powi((i as i32 - j as i32).abs()))
                .collect()
        })
        .collect();
    (
        Gaussian {
            mean,
            precision: invert(&cov),
        },
        cov,
    )
}

#[test]
fn recovers_a_correlated_5d_gaussian() {
    let (target, cov) = correlated_gaussian();
    let config = SamplerConfig {
        n_walkers: 32,
        max_steps: 8000,
        seed: 42,
        ..SamplerConfig::default()
    };
    let init = Init::Ball {
        center: vec![0.0; 5],
        scale: vec![0.1; 5],
    };
    let chain = EnsembleSampler::new(config)
        .run(&target, &init, None)
        .unwrap();
    assert!(
        chain.converged,
        "tau {:?} after {} steps",
        chain.tau, chain.n_steps
    );
    eprintln!(
        "5-D Gaussian: {} steps, tau {:?}, burn {}, thin {}, acceptance {:.3}",
        chain.n_steps,
        chain.tau,
        chain.burn_in,
        chain.thin,
        chain.mean_acceptance()
    );
    let acc = chain.mean_acceptance();
    assert!(acc > 0.2 && acc < 0.7, "acceptance {acc}");
    let flat = chain.flat();
    let n = flat.len() as f64;
    for i in 0..5 {
        let chains = chain.param_chains(i);
        let ess = ess_mean(&chains);
        assert!(ess > 500.0, "ESS {ess}");
        let xs = &flat.params[i];
        let m = xs.iter().sum::<f64>() / n;
        let sd = cov[i][i].sqrt();
        // Mean within 4 Monte-Carlo standard errors.
        assert!(
            (m - target.mean[i]).abs() < 4.0 * sd / ess.sqrt(),
            "mean[{i}] = {m}, want {} ± {}",
            target.mean[i],
            sd / ess.sqrt()
        );
        for j in 0..=i {
            let (mi, mj) = (target.mean[i], target.mean[j]);
            let c = flat.params[i]
                .iter()
                .zip(&flat.params[j])
                .map(|(a, b)| (a - mi) * (b - mj))
                .sum::<f64>()
                / n;
            // Var of a sample covariance: (Σii Σjj + Σij²)/ESS.
            let se = ((cov[i][i] * cov[j][j] + cov[i][j].powi(2)) / ess).sqrt();
            assert!(
                (c - cov[i][j]).abs() < 4.0 * se,
                "cov[{i}][{j}] = {c}, want {} ± {se}",
                cov[i][j]
            );
        }
        assert!((rank_rhat(&chains) - 1.0).abs() < 0.02);
    }
    // Summaries cover the parameters, then the blobs; E[x0²] = Σ00 + μ0² = 2.
    let names: Vec<String> = (0..5).map(|i| format!("x{i}")).collect();
    let summaries = summarise_chain(&chain, &names);
    assert_eq!(summaries.len(), 6);
    assert_eq!(summaries[5].name, "x0_squared");
    assert!(
        (summaries[5].mean - 2.0).abs() < 0.15,
        "{}",
        summaries[5].mean
    );
    assert!((summaries[3].median - 10.0).abs() < 0.3);
    // Blob stored with each sample: x0².
    for (b, x) in flat.blobs[0].iter().zip(&flat.params[0]).take(100) {
        assert_eq!(*b, x * x);
    }
}

/// Twisted ("banana") Gaussian: x₁ ~ N(0, 1), x₂ − b(x₁² − 1) ~ N(0, 1).
struct Banana {
    b: f64,
}

impl LogDensity for Banana {
    fn dim(&self) -> usize {
        2
    }
    fn blob_names(&self) -> Vec<String> {
        Vec::new()
    }
    fn evaluate(&self, x: &[f64], _: &mut [f64]) -> Result<Evaluation, ForwardError> {
        let u = x[1] - self.b * (x[0] * x[0] - 1.0);
        let lp = -0.5 * (x[0] * x[0] + u * u);
        Ok(Evaluation {
            ln_prior: 0.0,
            ln_likelihood: lp,
            ln_posterior: lp,
        })
    }
}

#[test]
fn recovers_banana_marginal_moments() {
    let b = 1.0;
    let config = SamplerConfig {
        n_walkers: 32,
        max_steps: 10_000,
        seed: 7,
        ..SamplerConfig::default()
    };
    let init = Init::Ball {
        center: vec![0.0, 0.0],
        scale: vec![0.5, 0.5],
    };
    let chain = EnsembleSampler::new(config)
        .run(&Banana { b }, &init, None)
        .unwrap();
    let flat = chain.flat();
    let n = flat.len() as f64;
    let ess: f64 = (0..2)
        .map(|k| ess_mean(&chain.param_chains(k)))
        .fold(f64::INFINITY, f64::min);
    assert!(ess > 400.0, "ESS {ess}");
    eprintln!(
        "banana: {} steps, tau {:?}, min ESS {ess:.0}",
        chain.n_steps, chain.tau
    );
    let mean = |v: &[f64]| v.iter().sum::<f64>() / n;
    let var = |v: &[f64], m: f64| v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / n;
    let (m1, m2) = (mean(&flat.params[0]), mean(&flat.params[1]));
    // Known: E x₁ = E x₂ = 0, Var x₁ = 1, Var x₂ = 1 + 2b²; Var(x₂) estimate has sd ≈ √(Var(x₂²)/ESS).
    let v2 = 1.0 + 2.0 * b * b;
    assert!(m1.abs() < 4.0 / ess.sqrt(), "m1 {m1}");
    assert!(m2.abs() < 4.0 * (v2 / ess).sqrt(), "m2 {m2}");
    assert!((var(&flat.params[0], m1) - 1.0).abs() < 4.0 * (2.0 / ess).sqrt());
    // x₂ is heavy-tailed (kurtosis ≈ 9 for b = 1): allow a wide band.
    let v2_hat = var(&flat.params[1], m2);
    assert!(
        (v2_hat - v2).abs() < 4.0 * (8.0 * v2 * v2 / ess).sqrt(),
        "var x2 {v2_hat}"
    );
    // E[x₁² x₂] = b E[x₁⁴ − x₁²] = 2b.
    let m12: f64 = flat.params[0]
        .iter()
        .zip(&flat.params[1])
        .map(|(a, c)| a * a * c)
        .sum::<f64>()
        / n;
    assert!((m12 - 2.0 * b).abs() < 0.35, "E[x1² x2] = {m12}");
}

fn run_on_threads(threads: usize) -> Chain {
    let (target, _) = correlated_gaussian();
    let config = SamplerConfig {
        n_walkers: 16,
        max_steps: 300,
        seed: 99,
        stop_when_converged: false,
        ..SamplerConfig::default()
    };
    let init = Init::Ball {
        center: vec![0.0; 5],
        scale: vec![1.0; 5],
    };
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap()
        .install(|| EnsembleSampler::new(config).run(&target, &init, None))
        .unwrap()
}

#[test]
fn same_seed_gives_identical_chains_on_1_and_2_threads() {
    let one = run_on_threads(1);
    let two = run_on_threads(2);
    assert_eq!(one.positions, two.positions);
    assert_eq!(one.ln_posterior, two.ln_posterior);
    assert_eq!(one.blobs, two.blobs);
    assert_eq!(one.accepted, two.accepted);
    let other_seed = {
        let (target, _) = correlated_gaussian();
        let config = SamplerConfig {
            n_walkers: 16,
            max_steps: 300,
            seed: 100,
            stop_when_converged: false,
            ..SamplerConfig::default()
        };
        let init = Init::Ball {
            center: vec![0.0; 5],
            scale: vec![1.0; 5],
        };
        EnsembleSampler::new(config)
            .run(&target, &init, None)
            .unwrap()
    };
    assert_ne!(one.positions, other_seed.positions);
}

/// Toy forward model with a θ-dependent emulator variance.
struct Toy;

const SIGMA_OBS: f64 = 0.05;

fn emulator_sd(theta: &[f64]) -> f64 {
    0.04 * (1.0 + theta[0])
}

impl ForwardModel for Toy {
    fn quantity_names(&self) -> Vec<String> {
        vec!["q1".into(), "q2".into()]
    }
    fn predict(&self, p: &[f64], out: &mut [Predicted]) -> Result<(), ForwardError> {
        let v = emulator_sd(p).powi(2);
        out[0] = Predicted {
            mean: p[0] + 0.5 * p[1],
            variance: v,
        };
        out[1] = Predicted {
            mean: p[1] - 0.3 * p[0] * p[0],
            variance: v,
        };
        Ok(())
    }
}

fn sbc_coverage(use_emulator_variance: bool) -> (usize, usize, usize) {
    let space = ParameterSpace::new(vec![
        Parameter::new("theta1", Prior::uniform(0.0, 1.0).unwrap()).unwrap(),
        Parameter::new("theta2", Prior::uniform(-1.0, 1.0).unwrap()).unwrap(),
    ])
    .unwrap();
    // Datasets are drawn sequentially from one stream, then analysed in parallel.
    let mut rng = StdRng::seed_from_u64(2024);
    let datasets: Vec<(Vec<f64>, Vec<Observation>)> = (0..60)
        .map(|_| {
            let mut truth = vec![0.0; 2];
            space.sample_into(&mut rng, &mut truth);
            let mut pred = [Predicted::default(); 2];
            Toy.predict(&truth, &mut pred).unwrap();
            // Data = model + emulator error + observation error: the emulator variance is real.
            let obs = (0..2)
                .map(|q| {
                    let e1: f64 = StandardNormal.sample(&mut rng);
                    let e2: f64 = StandardNormal.sample(&mut rng);
                    Observation {
                        name: format!("q{}", q + 1),
                        quantity_index: q,
                        likelihood: Likelihood::Gaussian {
                            value: pred[q].mean + emulator_sd(&truth) * e1 + SIGMA_OBS * e2,
                            sigma: SIGMA_OBS,
                        },
                        model_sigma: 0.0,
                    }
                })
                .collect();
            (truth, obs)
        })
        .collect();
    let hits: Vec<(usize, usize)> = datasets
        .into_par_iter()
        .enumerate()
        .map(|(dataset, (truth, obs))| {
            let post = LogPosterior::new(space.clone(), obs, Toy)
                .unwrap()
                .with_emulator_variance(use_emulator_variance);
            let config = SamplerConfig {
                n_walkers: 16,
                max_steps: 600,
                seed: 1000 + dataset as u64,
                stop_when_converged: false,
                ..SamplerConfig::default()
            };
            let chain = EnsembleSampler::new(config)
                .run(&post, &Init::Prior(space.clone()), None)
                .unwrap();
            let flat = chain.flat();
            let (mut in68, mut in95) = (0, 0);
            for (col, t) in flat.params.iter().zip(&truth) {
                let mut s = col.clone();
                s.sort_by(f64::total_cmp);
                let q = |p: f64| quantile_sorted(&s, p);
                in68 += usize::from(*t >= q(0.16) && *t <= q(0.84));
                in95 += usize::from(*t >= q(0.025) && *t <= q(0.975));
            }
            (in68, in95)
        })
        .collect();
    let in68 = hits.iter().map(|h| h.0).sum();
    let in95 = hits.iter().map(|h| h.1).sum();
    (in68, in95, 2 * hits.len())
}

#[test]
fn simulation_based_calibration_with_emulator_variance() {
    let (in68, in95, total) = sbc_coverage(true);
    eprintln!("SBC with emulator variance: 68 % {in68}/{total}, 95 % {in95}/{total}");
    assert_eq!(total, 120);
    // 3σ binomial bands: 68 % → 81.6 ± 15.3, 95 % → 114 ± 7.2.
    assert!((67..=96).contains(&in68), "68 %: {in68}/{total}");
    assert!((107..=120).contains(&in95), "95 %: {in95}/{total}");
    // Dropping the emulator variance (here ~0.5–1.6× the observation σ) under-covers.
    let (off68, off95, _) = sbc_coverage(false);
    eprintln!("SBC without emulator variance: 68 % {off68}, 95 % {off95}");
    assert!(off68 < in68 && off95 < in95, "off: {off68}, {off95}");
}

#[test]
fn errors_are_typed_and_informative() {
    let (target, _) = correlated_gaussian();
    let few = SamplerConfig {
        n_walkers: 8,
        ..SamplerConfig::default()
    };
    let init = Init::Ball {
        center: vec![0.0; 5],
        scale: vec![1.0; 5],
    };
    assert!(matches!(
        EnsembleSampler::new(few).run(&target, &init, None),
        Err(SamplerError::Walkers { min: 10, .. })
    ));
    struct Nowhere;
    impl LogDensity for Nowhere {
        fn dim(&self) -> usize {
            1
        }
        fn blob_names(&self) -> Vec<String> {
            Vec::new()
        }
        fn evaluate(&self, _: &[f64], _: &mut [f64]) -> Result<Evaluation, ForwardError> {
            Ok(Evaluation::OUTSIDE)
        }
    }
    let cfg = SamplerConfig {
        n_walkers: 4,
        max_init_tries: 5,
        ..SamplerConfig::default()
    };
    let ball = Init::Ball {
        center: vec![0.0],
        scale: vec![1.0],
    };
    let err = EnsembleSampler::new(cfg.clone())
        .run(&Nowhere, &ball, None)
        .unwrap_err();
    assert!(matches!(
        err,
        SamplerError::Initialisation {
            walker: 0,
            tries: 5
        }
    ));
    struct Fails;
    impl LogDensity for Fails {
        fn dim(&self) -> usize {
            1
        }
        fn blob_names(&self) -> Vec<String> {
            Vec::new()
        }
        fn evaluate(&self, x: &[f64], _: &mut [f64]) -> Result<Evaluation, ForwardError> {
            if x[0] > 3.0 {
                return Err(ForwardError::Failed {
                    message: "outside emulator".into(),
                });
            }
            Ok(Evaluation {
                ln_prior: 0.0,
                ln_likelihood: 0.0,
                ln_posterior: 0.0,
            })
        }
    }
    let err = EnsembleSampler::new(cfg)
        .run(&Fails, &ball, None)
        .unwrap_err();
    assert!(matches!(err, SamplerError::Forward { .. }), "{err}");
    assert!(err.to_string().contains("outside emulator"));
}

#[test]
fn progress_callback_sees_every_step_and_burn_in_follows_tau() {
    let (target, _) = correlated_gaussian();
    let config = SamplerConfig {
        n_walkers: 16,
        max_steps: 500,
        seed: 5,
        stop_when_converged: false,
        ..SamplerConfig::default()
    };
    let init = Init::Ball {
        center: vec![0.0; 5],
        scale: vec![1.0; 5],
    };
    let mut steps = Vec::new();
    let mut cb = |p: &inference::Progress| steps.push(p.step);
    let chain = EnsembleSampler::new(config)
        .run(&target, &init, Some(&mut cb))
        .unwrap();
    assert_eq!(steps, (1..=500).collect::<Vec<_>>());
    let tmax = chain.tau.iter().copied().fold(0.0, f64::max);
    let tmin = chain.tau.iter().copied().fold(f64::INFINITY, f64::min);
    assert_eq!(chain.burn_in, ((2.0 * tmax).ceil() as usize).min(250));
    assert_eq!(chain.thin, ((tmin / 2.0).floor() as usize).max(1));
    assert!(!chain.converged);
    // Bulk ESS is finite and below the number of draws for a correlated chain.
    let e = ess_bulk(&chain.param_chains(0));
    let kept = chain.param_chains(0)[0].len() * 16;
    assert!(e > 10.0 && e < kept as f64 * 1.5, "{e} of {kept}");
}
