//! Sampler overhead per proposal on a cheap analytic target (a 5-D isotropic Gaussian), so the
//! number measures the ensemble machinery (moves, RNG, bookkeeping, chain storage, τ checks), not
//! the model.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use inference::{EnsembleSampler, Evaluation, ForwardError, Init, LogDensity, SamplerConfig};

struct Cheap;

impl LogDensity for Cheap {
    fn dim(&self) -> usize {
        5
    }
    fn blob_names(&self) -> Vec<String> {
        vec!["a".into(), "b".into(), "c".into()]
    }
    fn evaluate(&self, x: &[f64], blobs: &mut [f64]) -> Result<Evaluation, ForwardError> {
        let q: f64 = x.iter().map(|v| v * v).sum();
        blobs.copy_from_slice(&x[..3]);
        Ok(Evaluation {
            ln_prior: 0.0,
            ln_likelihood: -0.5 * q,
            ln_posterior: -0.5 * q,
        })
    }
}

fn run(walkers: usize, steps: usize, checks: bool) -> inference::Chain {
    let config = SamplerConfig {
        n_walkers: walkers,
        max_steps: steps,
        // With checks on but an unreachable τ stability, the run goes the full length while paying
        // for the convergence checks on their normal schedule.
        stop_when_converged: checks,
        tau_rel_tol: 0.0,
        seed: 1,
        ..SamplerConfig::default()
    };
    let init = Init::Ball {
        center: vec![0.0; 5],
        scale: vec![1.0; 5],
    };
    EnsembleSampler::new(config)
        .run(&Cheap, &init, None)
        .expect("valid configuration")
}

fn bench(c: &mut Criterion) {
    let (walkers, steps) = (64, 2000);
    let mut g = c.benchmark_group("ensemble_64x2000_5d");
    g.sample_size(10);
    g.throughput(Throughput::Elements((walkers * steps) as u64));
    g.bench_function("proposals_only", |b| b.iter(|| run(walkers, steps, false)));
    g.bench_function("with_tau_checks", |b| b.iter(|| run(walkers, steps, true)));
    g.finish();
    // The performance target's run length: 64 walkers × 10 000 steps.
    let mut g = c.benchmark_group("ensemble_64x10000_5d");
    g.sample_size(10);
    g.throughput(Throughput::Elements((walkers * 10_000) as u64));
    g.bench_function("with_tau_checks", |b| b.iter(|| run(walkers, 10_000, true)));
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
