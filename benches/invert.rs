//! Benchmark of the inference path on surrogates of n training runs (5 inputs, 3 outputs):
//! surrogate fit, one prediction, one log-posterior evaluation, and a full 64-walker × 10 000-step
//! ensemble run. `cargo bench --bench invert`; numbers go to docs/benchmarks.md.
//!
//! A plain timing harness, not criterion: the full run takes seconds and is measured a few times.

use std::time::Instant;

use ejecta::invert::forward::GpForward;
use inference::{
    EnsembleSampler, Init, LogDensity, LogPosterior, Observation, Parameter, ParameterSpace, Prior,
    SamplerConfig,
};
use surrogates::{
    InputTransform, OutputTransform, Surrogate, TableSpec, TrainOptions, TrainingTable,
};

const NAMES: [&str; 5] = [
    "cohesion_pa",
    "friction",
    "porosity",
    "boulder_fraction",
    "grain_density_kgm3",
];
const RANGES: [(f64, f64); 5] = [
    (0.0, 500.0),
    (0.4, 0.7),
    (0.35, 0.65),
    (0.0, 0.5),
    (3200.0, 3500.0),
];

/// The stated smooth stand-in for SPH outputs (same as tests/common).
fn outputs(x: &[f64]) -> [f64; 3] {
    let (c, f, phi, b) = (x[0], x[1], x[2], x[3]);
    let beta =
        1.0 + 2.5 * (-c / 150.0).exp() * (1.0 - phi) / 0.55 * (1.2 - f) * (1.0 - 0.6 * b * b);
    [
        beta,
        150.0 - 0.05 * c - 20.0 * b,
        2e7 * (-c / 100.0).exp() * (1.0 + phi),
    ]
}

fn table(n: usize) -> TrainingTable {
    let mut s = 0x1234_5678_u64;
    let mut u = move || {
        s = s.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = s;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut csv = format!("{},beta,cone_angle_deg,ejecta_mass_kg\n", NAMES.join(","));
    for _ in 0..n {
        let x: Vec<f64> = RANGES
            .iter()
            .enumerate()
            .map(|(j, &(lo, hi))| {
                if j == 0 {
                    10f64.powf(u() * 501f64.log10()) - 1.0
                } else {
                    lo + (hi - lo) * u()
                }
            })
            .collect();
        let y = outputs(&x);
        let row: Vec<String> = x.iter().chain(&y).map(|v| v.to_string()).collect();
        csv.push_str(&row.join(","));
        csv.push('\n');
    }
    let spec = TableSpec {
        inputs: NAMES.iter().map(|s| s.to_string()).collect(),
        outputs: vec![
            "beta".into(),
            "cone_angle_deg".into(),
            "ejecta_mass_kg".into(),
        ],
    };
    TrainingTable::from_csv_reader(csv.as_bytes(), &spec).expect("valid table")
}

fn main() {
    let threads = rayon::current_num_threads();
    println!("threads: {threads}");
    println!(
        "| n | fit 3 outputs (s) | predict mean+var, 3 outputs (µs) | log-posterior evals/s | 64 × 10 000 run (s) |"
    );
    println!("|---|---|---|---|---|");
    for n in [50, 100, 200, 400] {
        let t = table(n);
        let opts = TrainOptions {
            input_transforms: vec![
                InputTransform::Log10 { offset: 1.0 },
                InputTransform::Linear,
                InputTransform::Linear,
                InputTransform::Linear,
                InputTransform::Linear,
            ],
            output_transforms: vec![
                OutputTransform::LogMinusOne,
                OutputTransform::Identity,
                OutputTransform::Log,
            ],
            seed: 1,
            ..TrainOptions::default()
        };
        let start = Instant::now();
        let (gp, _) = Surrogate::train(&t, &opts).expect("fit");
        let fit_s = start.elapsed().as_secs_f64();

        let x = [10.0, 0.55, 0.45, 0.2, 3300.0];
        let reps = 20_000;
        let start = Instant::now();
        let mut acc = 0.0;
        for i in 0..reps {
            let mut xi = x;
            xi[1] += 1e-6 * (i % 7) as f64;
            acc += gp.predict(&xi).expect("predict")[0].mean;
        }
        let pred_us = start.elapsed().as_secs_f64() / reps as f64 * 1e6;
        std::hint::black_box(acc);

        let space = ParameterSpace::new(
            NAMES
                .iter()
                .zip(RANGES)
                .map(|(n, (lo, hi))| {
                    let prior = if *n == "cohesion_pa" {
                        Prior::log_uniform(0.1, hi)
                    } else {
                        Prior::uniform(lo, hi)
                    };
                    Parameter::new(*n, prior.expect("prior")).expect("parameter")
                })
                .collect(),
        )
        .expect("space");
        let obs = vec![
            Observation {
                name: "beta".into(),
                quantity_index: 0,
                likelihood: inference::Likelihood::Gaussian {
                    value: 2.5,
                    sigma: 0.2,
                },
                model_sigma: 0.0,
            },
            Observation {
                name: "cone".into(),
                quantity_index: 1,
                likelihood: inference::Likelihood::Gaussian {
                    value: 140.0,
                    sigma: 4.0,
                },
                model_sigma: 0.0,
            },
            Observation {
                name: "mass".into(),
                quantity_index: 2,
                likelihood: inference::Likelihood::LowerBound {
                    value: 1.3e7,
                    sigma: 0.3e7,
                },
                model_sigma: 0.0,
            },
        ];
        let post = LogPosterior::new(space.clone(), obs, GpForward(gp)).expect("posterior");
        let mut blobs = vec![0.0; 3];
        let start = Instant::now();
        for i in 0..reps {
            let mut xi = x;
            xi[2] += 1e-6 * (i % 5) as f64;
            std::hint::black_box(post.evaluate(&xi, &mut blobs).expect("eval"));
        }
        let evals_per_s = reps as f64 / start.elapsed().as_secs_f64();

        let sampler = EnsembleSampler::new(SamplerConfig {
            n_walkers: 64,
            max_steps: 10_000,
            seed: 1,
            stop_when_converged: false,
            ..SamplerConfig::default()
        });
        let start = Instant::now();
        let chain = sampler.run(&post, &Init::Prior(space), None).expect("run");
        let run_s = start.elapsed().as_secs_f64();
        std::hint::black_box(chain.n_steps);
        println!("| {n} | {fit_s:.3} | {pred_us:.1} | {evals_per_s:.3e} | {run_s:.2} |");
    }
}
