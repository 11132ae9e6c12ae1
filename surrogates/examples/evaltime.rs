use std::time::Instant;
use surrogates::fit::*;
use surrogates::*;
fn main() {
    let n: usize = std::env::args()
        .nth(1)
        .map(|s| s.parse().unwrap())
        .unwrap_or(200);
    let x = surrogates::rng::maximin_latin_hypercube(n, 5, 1, 1);
    let y: Vec<f64> = x.iter().map(|r| (3.0 * r[0]).sin() + r[1] * r[1]).collect();
    let data = surrogates::gp::GpData {
        n,
        d: 5,
        u: x.concat(),
        y,
        known_noise: vec![0.0; n],
    };
    let prep = Prepared::new(&data, KernelKind::Matern52, MeanKind::Constant);
    let theta = vec![-0.5, -0.3, 0.0, 0.2, 0.1, 0.0, -6.0];
    let t0 = Instant::now();
    let k = 200;
    let mut s = 0.0;
    for _ in 0..k {
        s += neg_log_posterior(&prep, &theta).unwrap().0;
    }
    println!(
        "eval (incl. alloc): {:.3} ms  [{s}]",
        t0.elapsed().as_secs_f64() * 1e3 / k as f64
    );
    // Cholesky + inverse alone with faer
    use faer::{Mat, MatMut, MatRef, Par};
    let mut a = vec![0.0; n * n];
    for c in 0..n {
        for r in 0..n {
            let dd: f64 = (0..5).map(|j| (x[r][j] - x[c][j]).powi(2)).sum();
            a[c * n + r] = (-dd / 0.5).exp() + if r == c { 1e-3 } else { 0.0 };
        }
    }
    let mut mem = faer::dyn_stack::MemBuffer::new(
        faer::linalg::cholesky::llt::factor::cholesky_in_place_scratch::<f64>(
            n,
            Par::Seq,
            Default::default(),
        ),
    );
    let t0 = Instant::now();
    let mut l = a.clone();
    for _ in 0..k {
        l.copy_from_slice(&a);
        let m = MatMut::from_column_major_slice_mut(&mut l, n, n);
        let st = faer::dyn_stack::MemStack::new(&mut mem);
        faer::linalg::cholesky::llt::factor::cholesky_in_place(
            m,
            Default::default(),
            Par::Seq,
            st,
            Default::default(),
        )
        .unwrap();
    }
    println!(
        "cholesky: {:.3} ms",
        t0.elapsed().as_secs_f64() * 1e3 / k as f64
    );
    let mut memi = faer::dyn_stack::MemBuffer::new(
        faer::linalg::cholesky::llt::inverse::inverse_scratch::<f64>(n, Par::Seq),
    );
    let mut out = vec![0.0; n * n];
    let t0 = Instant::now();
    for _ in 0..k {
        let o = MatMut::from_column_major_slice_mut(&mut out, n, n);
        let lr = MatRef::from_column_major_slice(&l, n, n);
        let st = faer::dyn_stack::MemStack::new(&mut memi);
        faer::linalg::cholesky::llt::inverse::inverse(o, lr, Par::Seq, st);
    }
    println!(
        "inverse: {:.3} ms",
        t0.elapsed().as_secs_f64() * 1e3 / k as f64
    );
    let t0 = Instant::now();
    let mut acc = 0.0;
    for i in 0..k * 20000 {
        acc += ((i as f64) * 1e-6).sqrt().exp();
    }
    println!(
        "20000 sqrt+exp: {:.3} ms [{acc}]",
        t0.elapsed().as_secs_f64() * 1e3 / k as f64
    );
    let _ = Mat::<f64>::zeros(1, 1);
}
