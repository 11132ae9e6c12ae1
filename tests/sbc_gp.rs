//! Simulation-based calibration of the whole surrogate → likelihood → sampler chain: a GP trained here on
//! a stated 2-D function, data simulated from the true function, and the truth's coverage by the
//! posterior intervals checked against binomial bounds.

use ejecta::invert::forward::GpForward;
use inference::{
    EnsembleSampler, Init, Likelihood, LogPosterior, Observation, Parameter, ParameterSpace, Prior,
    SamplerConfig,
};
use surrogates::{Surrogate, TableSpec, TrainOptions, TrainingTable};

/// The "simulator": y1 = θ1 + 0.5 θ2², y2 = θ2 − 0.3 θ1 on the unit square.
fn simulator(t: &[f64]) -> [f64; 2] {
    [t[0] + 0.5 * t[1] * t[1], t[1] - 0.3 * t[0]]
}

/// SplitMix64 uniforms, so the datasets are reproducible.
fn uniforms(seed: u64) -> impl FnMut() -> f64 {
    let mut s = seed;
    move || {
        s = s.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = s;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
}

fn normal(u: &mut impl FnMut() -> f64) -> f64 {
    (-2.0 * u().max(1e-300).ln()).sqrt() * (2.0 * std::f64::consts::PI * u()).cos()
}

#[test]
fn truth_coverage_is_calibrated_with_a_trained_gp() {
    // 3 × 3 grid of training runs and a small observation error: coarse on purpose, so the emulator
    // variance is not negligible next to σ.
    let mut csv = String::from("t1,t2,y1,y2\n");
    for i in 0..3 {
        for j in 0..3 {
            let t = [i as f64 / 2.0, j as f64 / 2.0];
            let y = simulator(&t);
            csv.push_str(&format!("{},{},{},{}\n", t[0], t[1], y[0], y[1]));
        }
    }
    let spec = TableSpec {
        inputs: vec!["t1".into(), "t2".into()],
        outputs: vec!["y1".into(), "y2".into()],
    };
    let table = TrainingTable::from_csv_reader(csv.as_bytes(), &spec).unwrap();
    let opts = TrainOptions {
        n_starts: 10,
        seed: 3,
        ..TrainOptions::default()
    };
    let (gp, _) = Surrogate::train(&table, &opts).unwrap();
    let model = GpForward(gp);

    let sigma = 0.005;
    let n_sets = 60;
    let mut u = uniforms(2024);
    let (mut in68, mut in95, mut trials) = (0usize, 0usize, 0usize);
    for k in 0..n_sets {
        let truth = [u(), u()];
        let y = simulator(&truth);
        let observations = (0..2)
            .map(|q| Observation {
                name: format!("y{q}"),
                quantity_index: q,
                likelihood: Likelihood::Gaussian {
                    value: y[q] + sigma * normal(&mut u),
                    sigma,
                },
                model_sigma: 0.0,
            })
            .collect();
        let space = ParameterSpace::new(vec![
            Parameter::new("t1", Prior::uniform(0.0, 1.0).unwrap()).unwrap(),
            Parameter::new("t2", Prior::uniform(0.0, 1.0).unwrap()).unwrap(),
        ])
        .unwrap();
        let post = LogPosterior::new(space.clone(), observations, &model).unwrap();
        let sampler = EnsembleSampler::new(SamplerConfig {
            n_walkers: 16,
            max_steps: 1500,
            seed: 100 + k,
            stop_when_converged: false,
            ..SamplerConfig::default()
        });
        let chain = sampler.run(&post, &Init::Prior(space), None).unwrap();
        let flat = chain.flat();
        for (p, &t) in flat.params.iter().zip(&truth) {
            let mut s = p.clone();
            s.sort_by(f64::total_cmp);
            let q = |f: f64| s[((f * (s.len() - 1) as f64).round()) as usize];
            trials += 1;
            in68 += usize::from(q(0.16) <= t && t <= q(0.84));
            in95 += usize::from(q(0.025) <= t && t <= q(0.975));
        }
    }
    eprintln!("coverage 68: {in68}/{trials}, 95: {in95}/{trials}");
    // 3σ binomial bounds for `trials` draws.
    let bound = |p: f64| 3.0 * (p * (1.0 - p) / trials as f64).sqrt();
    let (c68, c95) = (in68 as f64 / trials as f64, in95 as f64 / trials as f64);
    assert!(
        (c68 - 0.68).abs() < bound(0.68),
        "68 % coverage {c68} over {trials}"
    );
    assert!(
        (c95 - 0.95).abs() < bound(0.95),
        "95 % coverage {c95} over {trials}"
    );
}
