use std::time::Instant;
use surrogates::fit::*;
use surrogates::*;
fn main() {
    let n: usize = std::env::args()
        .nth(1)
        .map(|s| s.parse().unwrap())
        .unwrap_or(200);
    let iters: u64 = std::env::args()
        .nth(2)
        .map(|s| s.parse().unwrap())
        .unwrap_or(200);
    let x = surrogates::rng::maximin_latin_hypercube(n, 5, 1, 1);
    for o in 0..3 {
        let y: Vec<f64> = x
            .iter()
            .map(|r| match o {
                0 => (3.0 * r[0]).sin() + r[1] * r[1] + 0.5 * r[2] * r[3] + (-r[4]).exp(),
                1 => (1.0 + r[0] + 0.5 * r[4]).ln() + r[1] * r[2],
                _ => 2.0 + (r[3] - 0.5).powi(2) + 0.3 * r[0],
            })
            .collect();
        let mean = y.iter().sum::<f64>() / n as f64;
        let sd = (y.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n as f64 - 1.0)).sqrt();
        let y = y.iter().map(|v| (v - mean) / sd).collect();
        let data = surrogates::gp::GpData {
            n,
            d: 5,
            u: x.concat(),
            y,
            known_noise: vec![0.0; n],
        };
        let prep = Prepared::new(&data, KernelKind::Matern52, MeanKind::Constant);
        let starts = start_design(5, 16, 0);
        let t0 = Instant::now();
        for (i, s) in starts.iter().enumerate() {
            let r = run_start(&prep, s, iters, TOLERANCES);
            println!(
                "out {o} start {i}: obj {:.3} evals {} conv {} {} theta {:?}",
                r.objective,
                r.evaluations,
                r.converged,
                r.reason,
                r.theta
                    .unwrap()
                    .iter()
                    .map(|v| (v * 100.0).round() / 100.0)
                    .collect::<Vec<_>>()
            );
        }
        println!("{:.3} s", t0.elapsed().as_secs_f64());
    }
}
