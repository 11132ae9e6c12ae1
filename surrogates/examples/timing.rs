use std::time::Instant;
use surrogates::*;
fn f(x: &[f64]) -> Vec<f64> {
    vec![
        (3.0 * x[0]).sin() + x[1] * x[1] + 0.5 * x[2] * x[3] + (-x[4]).exp(),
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
    for n in [50usize, 100, 200, 400] {
        let x = surrogates::rng::maximin_latin_hypercube(n, 5, 5, n as u64);
        let y: Vec<Vec<f64>> = x.iter().map(|r| f(r)).collect();
        let spec = TableSpec { inputs: (1..=5).map(|i| format!("x{i}")).collect(), outputs: vec!["a".into(), "b".into(), "c".into()] };
        let t = TrainingTable::from_rows(&spec, None, x, y, None).unwrap();
        let reps = if n >= 400 { 2 } else { 4 };
        let c0 = cpu();
        let t0 = Instant::now();
        let mut res = None;
        for _ in 0..reps { res = Some(Surrogate::train(&t, &TrainOptions::default()).unwrap()); }
        let (s, rep) = res.unwrap();
        let evals: usize = rep.outputs.iter().map(|o| o.evaluations).sum();
        let wall = t0.elapsed().as_secs_f64() / reps as f64;
        let c = (cpu() - c0) / reps as f64;
        let mut sc = s.scratch();
        let mut out = s.predict(&[0.5; 5]).unwrap();
        let pts = surrogates::rng::maximin_latin_hypercube(1000, 5, 1, 9);
        let t0 = Instant::now();
        for _ in 0..20 { for p in &pts { s.predict_into(p, &mut sc, &mut out).unwrap(); } }
        let us = t0.elapsed().as_secs_f64() / 20000.0 * 1e6;
        println!("n={n}: fit wall {wall:.3} s, cpu {c:.3} s, {evals} objective evaluations ({:.3} ms cpu each); predict {us:.2} us/point = {:.2} us/output", c / evals as f64 * 1e3, us / 3.0);
    }
}
