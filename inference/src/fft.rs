//! Minimal radix-2 FFT for autocorrelations (the only spectral need of the diagnostics); avoids a
//! dependency for ~100 lines.

/// A radix-2 Cooley–Tukey plan: precomputed twiddles for one power-of-two length, stored stage by
/// stage (the stage with half-length `h` uses `w[h − 1 .. 2h − 1]`) so the butterflies read them
/// contiguously.
struct Fft {
    n: usize,
    tw_re: Vec<f64>,
    tw_im: Vec<f64>,
}

impl Fft {
    fn new(n: usize) -> Self {
        debug_assert!(n.is_power_of_two());
        let mut tw_re = Vec::with_capacity(n);
        let mut tw_im = Vec::with_capacity(n);
        let mut h = 1;
        while h < n {
            for k in 0..h {
                let a = -std::f64::consts::PI * k as f64 / h as f64;
                tw_re.push(a.cos());
                tw_im.push(a.sin());
            }
            h <<= 1;
        }
        Fft { n, tw_re, tw_im }
    }

    /// In-place transform; the inverse is unnormalised (caller divides by n).
    fn transform(&self, re: &mut [f64], im: &mut [f64], inverse: bool) {
        let n = self.n;
        debug_assert!(re.len() == n && im.len() == n);
        let mut j = 0usize;
        for i in 1..n {
            let mut bit = n >> 1;
            while j & bit != 0 {
                j ^= bit;
                bit >>= 1;
            }
            j |= bit;
            if i < j {
                re.swap(i, j);
                im.swap(i, j);
            }
        }
        let sign = if inverse { -1.0 } else { 1.0 };
        let mut h = 1;
        while h < n {
            let (wr, wi) = (&self.tw_re[h - 1..2 * h - 1], &self.tw_im[h - 1..2 * h - 1]);
            for (block_re, block_im) in re.chunks_exact_mut(2 * h).zip(im.chunks_exact_mut(2 * h)) {
                let (a_re, b_re) = block_re.split_at_mut(h);
                let (a_im, b_im) = block_im.split_at_mut(h);
                for (((ar, ai), (br, bi)), (&c, &s)) in a_re
                    .iter_mut()
                    .zip(a_im.iter_mut())
                    .zip(b_re.iter_mut().zip(b_im.iter_mut()))
                    .zip(wr.iter().zip(wi))
                {
                    let s = sign * s;
                    let t_re = *br * c - *bi * s;
                    let t_im = *br * s + *bi * c;
                    *br = *ar - t_re;
                    *bi = *ai - t_im;
                    *ar += t_re;
                    *ai += t_im;
                }
            }
            h <<= 1;
        }
    }
}

/// Biased autocovariance `γ_t = (1/n) Σ_i (x_i − x̄)(x_{i+t} − x̄)` for `t = 0..n`, via zero-padded FFT.
pub(crate) fn autocovariance(x: &[f64]) -> Vec<f64> {
    let n = x.len();
    if n == 0 {
        return Vec::new();
    }
    let mean = x.iter().sum::<f64>() / n as f64;
    let m = (2 * n).next_power_of_two();
    let plan = Fft::new(m);
    let mut re = vec![0.0; m];
    let mut im = vec![0.0; m];
    for (r, &v) in re.iter_mut().zip(x) {
        *r = v - mean;
    }
    plan.transform(&mut re, &mut im, false);
    for (r, i) in re.iter_mut().zip(im.iter_mut()) {
        *r = *r * *r + *i * *i;
        *i = 0.0;
    }
    plan.transform(&mut re, &mut im, true);
    re.truncate(n);
    let scale = 1.0 / (m as f64 * n as f64);
    re.iter_mut().for_each(|v| *v *= scale);
    re
}

/// The autocorrelation function averaged over series, each normalised to 1 at lag 0 (emcee's
/// `integrated_time` recipe), for lags `0..=max_lag` (capped at `n − 1`, `n` the shortest series'
/// length). Constant series are skipped; returns `None` if all are constant.
///
/// Cost: the zero padding only needs to cover `max_lag` (wrapped terms then multiply zeros), two real
/// series share one complex FFT, and the normalised power spectra are summed before a single inverse
/// transform (the ACF is linear in the spectrum).
pub(crate) fn mean_normalised_acf(series: &[&[f64]], max_lag: usize) -> Option<Vec<f64>> {
    let n = series.iter().map(|s| s.len()).min()?;
    if n == 0 {
        return None;
    }
    let max_lag = max_lag.min(n - 1);
    let m = (n + max_lag).next_power_of_two();
    let plan = Fft::new(m);
    let mut power = vec![0.0; m];
    let mut re = vec![0.0; m];
    let mut im = vec![0.0; m];
    let mut used = 0usize;
    let centred = |s: &[f64], out: &mut [f64]| -> f64 {
        let mean = s[..n].iter().sum::<f64>() / n as f64;
        let mut ss = 0.0;
        for (o, &v) in out.iter_mut().zip(&s[..n]) {
            *o = v - mean;
            ss += *o * *o;
        }
        out[n..].iter_mut().for_each(|o| *o = 0.0);
        ss
    };
    for pair in series.chunks(2) {
        let ss_a = centred(pair[0], &mut re);
        let ss_b = match pair.get(1) {
            Some(b) => centred(b, &mut im),
            None => {
                im.iter_mut().for_each(|v| *v = 0.0);
                0.0
            }
        };
        plan.transform(&mut re, &mut im, false);
        // Separate the two real signals: A = (Z_k + conj Z_{m−k})/2, B = (Z_k − conj Z_{m−k})/(2i).
        // |A|²/ss_a has inverse transform m·ρ_a(t) (ρ_a(0) = 1, Parseval).
        let (wa, wb) = (
            if ss_a > 0.0 { 0.25 / ss_a } else { 0.0 },
            if ss_b > 0.0 { 0.25 / ss_b } else { 0.0 },
        );
        used += usize::from(ss_a > 0.0) + usize::from(ss_b > 0.0);
        for k in 0..m {
            let (zr, zi) = (re[k], im[k]);
            let r = (m - k) % m;
            let (wr, wi) = (re[r], im[r]);
            let pa = (zr + wr).powi(2) + (zi - wi).powi(2);
            let pb = (zr - wr).powi(2) + (zi + wi).powi(2);
            power[k] += wa * pa + wb * pb;
        }
    }
    if used == 0 {
        return None;
    }
    let mut zero = vec![0.0; m];
    plan.transform(&mut power, &mut zero, true);
    let scale = 1.0 / (m as f64 * used as f64);
    power.truncate(max_lag + 1);
    power.iter_mut().for_each(|v| *v *= scale);
    Some(power)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn series(len: usize, k: usize) -> Vec<f64> {
        (0..len)
            .map(|i| (((i * 7 + k * 3) % 11) as f64).sin() + 0.1 * i as f64 * (k as f64 - 1.0))
            .collect()
    }

    fn direct_acov(x: &[f64]) -> Vec<f64> {
        let n = x.len();
        let mean = x.iter().sum::<f64>() / n as f64;
        (0..n)
            .map(|t| {
                (0..n - t)
                    .map(|i| (x[i] - mean) * (x[i + t] - mean))
                    .sum::<f64>()
                    / n as f64
            })
            .collect()
    }

    #[test]
    fn fft_autocovariance_matches_direct_sum() {
        let x = series(37, 0);
        let acov = autocovariance(&x);
        for (t, d) in direct_acov(&x).iter().enumerate() {
            assert!((acov[t] - d).abs() < 1e-12, "lag {t}: {} vs {d}", acov[t]);
        }
    }

    #[test]
    fn mean_acf_matches_average_of_direct_normalised_acfs() {
        // Three series (an odd count exercises the unpaired path) plus a constant one (skipped).
        let xs: Vec<Vec<f64>> = (0..3).map(|k| series(50, k)).collect();
        let constant = vec![2.0; 50];
        let refs: Vec<&[f64]> = xs
            .iter()
            .map(Vec::as_slice)
            .chain(std::iter::once(constant.as_slice()))
            .collect();
        let acf = mean_normalised_acf(&refs, 49).unwrap();
        let short = mean_normalised_acf(&refs, 10).unwrap();
        assert_eq!(short.len(), 11);
        for (a, b) in short.iter().zip(&acf) {
            assert!((a - b).abs() < 1e-12);
        }
        let direct: Vec<Vec<f64>> = xs.iter().map(|x| direct_acov(x)).collect();
        for t in 0..50 {
            let want = direct.iter().map(|a| a[t] / a[0]).sum::<f64>() / 3.0;
            assert!(
                (acf[t] - want).abs() < 1e-12,
                "lag {t}: {} vs {want}",
                acf[t]
            );
        }
        assert!(mean_normalised_acf(&[constant.as_slice()], 10).is_none());
    }
}
