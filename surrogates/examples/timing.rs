use std::time::Instant;
use surrogates::*;
fn f(x: &[f64]) -> [f64; 3] {
    let a = (3.0 * x[0]).sin() + x[1] * x[1] + 0.5 * x[2] * x[3] + (-x[4]).exp();
    [
        a,
        (1.0 + x[0] + 0.5 * x[4]).ln() + x[1] * x[2],
        2.0 + (x[3] - 0.5).powi(2) + 0.3 * x[0],
    ]
}
fn cpu() -> f64 {
    let s = std::fs::read_to_string("/proc/self/stat").unwrap();
    let f: Vec<&str> = s.rsplit_once(')').unwrap().1.split_whitespace().collect();
    (f[11].parse::<f64>().unwrap() + f[12].parse::<f64>().unwrap()) / 100.0
}
fn main() {
    let n: usize = std::env::args()
        .nth(1)
        .map(|s| s.parse().unwrap())
        .unwrap_or(200);
    let x = surrogates::rng::maximin_latin_hypercube(n, 5, 1, 1);
    let y: Vec<Vec<f64>> = x.iter().map(|r| f(r).to_vec()).collect();
    let spec = TableSpec {
        inputs: (1..=5).map(|i| format!("x{i}")).collect(),
        outputs: vec!["a".into(), "b".into(), "c".into()],
    };
    let t = TrainingTable::from_rows(&spec, None, x.clone(), y, None).unwrap();
    let screen: u64 = std::env::args().nth(2).map(|s| s.parse().unwrap()).unwrap_or(20);
    let pol: usize = std::env::args().nth(3).map(|s| s.parse().unwrap()).unwrap_or(3);
    let opts = TrainOptions { screen_iters: screen, n_polish: pol, ..Default::default() };
    let _ = Surrogate::train(&t, &opts).unwrap();
    let c0 = cpu();
    let t0 = Instant::now();
    let reps = 3;
    for _ in 0..reps-1 { let _ = Surrogate::train(&t, &opts).unwrap(); }
    let (s, rep) = Surrogate::train(&t, &opts).unwrap();
    println!("fit n={n}: wall {:.3} s, cpu {:.3} s per fit", t0.elapsed().as_secs_f64() / reps as f64, (cpu() - c0) / reps as f64);
    for o in &rep.outputs {
        println!(
            "{}: ell={:?} sf2={:.3e} sn2={:.3e} lml={:.2} conv={}/{} evals={} warn={:?} objs={:?}",
            o.name,
            o.lengthscales,
            o.signal_variance,
            o.noise_variance,
            o.log_marginal_likelihood,
            o.n_converged,
            o.n_starts,
            o.evaluations,
            o.warnings,
            o.start_objectives
                .iter()
                .map(|v| (v * 100.0).round() / 100.0)
                .collect::<Vec<_>>()
        );
    }
    let mut sc = s.scratch();
    let mut out = vec![s.predict(&x[0]).unwrap()[0]; 3];
    let pts = surrogates::rng::maximin_latin_hypercube(1000, 5, 1, 9);
    let t0 = Instant::now();
    let mut acc = 0.0;
    for _ in 0..10 {
        for p in &pts {
            s.predict_into(p, &mut sc, &mut out).unwrap();
            acc += out[0].mean;
        }
    }
    let dt = t0.elapsed().as_secs_f64() / 10000.0;
    println!(
        "predict: {:.2} us per point (3 outputs) = {:.2} us/output  [{acc:.1}]",
        dt * 1e6,
        dt * 1e6 / 3.0
    );
}
