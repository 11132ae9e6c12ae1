//! Fit and prediction time for n = 50, 100, 200, 400 runs × 5 inputs × 3 outputs.
//!
//! Targets: fit of n = 200 × 3 outputs < 1 s on 2 cores; one mean+variance prediction < 10 µs
//! per output at n = 200. `cargo bench -p surrogates --bench gp`.

use std::hint::black_box;
use std::time::Duration;

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use surrogates::rng::maximin_latin_hypercube;
use surrogates::{Surrogate, TableSpec, TrainOptions, TrainingTable};

const SIZES: [usize; 4] = [50, 100, 200, 400];

/// Three smooth outputs of five inputs on the unit cube.
fn outputs(x: &[f64]) -> Vec<f64> {
    vec![
        (3.0 * x[0]).sin() + x[1] * x[1] + 0.5 * x[2] * x[3] + (-x[4]).exp(),
        (1.0 + x[0] + 0.5 * x[4]).ln() + x[1] * x[2],
        2.0 + (x[3] - 0.5).powi(2) + 0.3 * x[0],
    ]
}

fn table(n: usize) -> TrainingTable {
    let x = maximin_latin_hypercube(n, 5, 5, n as u64);
    let y: Vec<Vec<f64>> = x.iter().map(|r| outputs(r)).collect();
    let spec = TableSpec {
        inputs: (1..=5).map(|i| format!("x{i}")).collect(),
        outputs: vec!["a".into(), "b".into(), "c".into()],
    };
    TrainingTable::from_rows(&spec, None, x, y, None).unwrap()
}

fn bench_fit(c: &mut Criterion) {
    let mut g = c.benchmark_group("fit_5in_3out");
    g.sample_size(10)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(8));
    for n in SIZES {
        let t = table(n);
        g.bench_with_input(BenchmarkId::from_parameter(n), &t, |b, t| {
            b.iter(|| black_box(Surrogate::train(t, &TrainOptions::default()).unwrap()))
        });
    }
    g.finish();
}

fn bench_predict(c: &mut Criterion) {
    let mut g = c.benchmark_group("predict_mean_var_3out");
    let pts = maximin_latin_hypercube(256, 5, 1, 7);
    for n in SIZES {
        let (s, _) = Surrogate::train(&table(n), &TrainOptions::default()).unwrap();
        let mut scratch = s.scratch();
        let mut out = s.predict(&pts[0]).unwrap();
        // One element = one point, all 3 outputs: divide by 3 for the per-output time.
        g.throughput(Throughput::Elements(1));
        let mut k = 0usize;
        g.bench_function(BenchmarkId::new("single_point", n), |b| {
            b.iter(|| {
                k = (k + 1) % pts.len();
                s.predict_into(black_box(&pts[k]), &mut scratch, &mut out)
                    .unwrap();
                black_box(&out);
            })
        });
        g.bench_function(BenchmarkId::new("with_gradient", n), |b| {
            b.iter(|| {
                k = (k + 1) % pts.len();
                black_box(s.predict_with_gradients(black_box(&pts[k])).unwrap());
            })
        });
    }
    g.finish();
    let mut g = c.benchmark_group("predict_batch_1000_3out");
    let many = maximin_latin_hypercube(1000, 5, 1, 8);
    let n = 200usize;
    let (s, _) = Surrogate::train(&table(n), &TrainOptions::default()).unwrap();
    g.throughput(Throughput::Elements(1000));
    g.bench_function(BenchmarkId::from_parameter(n), |b| {
        b.iter(|| black_box(s.predict_batch(&many).unwrap()))
    });
    g.finish();
}

criterion_group!(benches, bench_predict, bench_fit);
criterion_main!(benches);
