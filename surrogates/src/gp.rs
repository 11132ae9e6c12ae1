//! One Gaussian process in standardised space: assembly from hyperparameters, prediction,
//! gradients, and the quantities the closed-form leave-one-out needs.
//!
//! # Model
//! `s(u) = h(u)ᵀβ + f(u)`, `f ~ GP(0, k)`, observations `s_i = s(u_i) + ε_i` with
//! `ε_i ~ N(0, σ_n² + τ_i² + δ)`: fitted noise (nugget) `σ_n²`, known per-run variance `τ_i²`
//! (from `<output>_sd`, see [`crate::transform`]) and the numerical jitter `δ`.
//! With `K = K_f + diag(σ_n² + τ² + δ) = L Lᵀ`, the GLS coefficients are
//! `β̂ = (Hᵀ K⁻¹ H)⁻¹ Hᵀ K⁻¹ s`, `α = K⁻¹ (s − Hβ̂)`, and at a new point with `k* = k(U, u*)`:
//!
//! ```text
//! mean     m(u*) = h*ᵀβ̂ + k*ᵀα
//! variance v(u*) = σ² − vᵀv + Rᵀ A⁻¹ R,   v = L⁻¹k*,  G = L⁻¹H,  A = GᵀG,  R = h* − Gᵀv
//! ```
//!
//! (R&W 2006 eqs. 2.25–2.26 and 2.42); `v(u*)` is the latent (noise-free) variance including the
//! uncertainty of β̂. The Cholesky factor, α, β̂, G and the Cholesky factor of A are precomputed so
//! that a prediction costs one kernel vector, one triangular solve (n²/2 multiply-adds) and
//! O(n p) more.
//!
//! # Log marginal likelihood (profiled over β)
//! `ln p(s | θ) = −½ (s − Hβ̂)ᵀ K⁻¹ (s − Hβ̂) − Σ ln L_ii − (n/2) ln 2π`.
//!
//! # Jitter
//! [`GpModel::assemble`] factorises with exactly the jitter it is given. The fit uses
//! [`assemble_escalating`]: jitter `δ_k = 10^k · 10⁻¹⁰ · mean(diag K)`, `k = 0, 1, …, 8`
//! (i.e. up to 10⁻² relative), and the first `δ_k` that factorises is recorded in the model, so
//! that a loaded model rebuilds the identical factor.

use faer::linalg::cholesky::llt::factor::{
    LltRegularization, cholesky_in_place, cholesky_in_place_scratch,
};
use faer::{MatMut, Par};

use crate::kernel::{KernelKind, MeanKind};

/// Training data of one GP in standardised space.
#[derive(Clone, Debug, PartialEq)]
pub struct GpData {
    /// Number of points.
    pub n: usize,
    /// Number of inputs.
    pub d: usize,
    /// Unit-cube inputs, `n × d` row-major.
    pub u: Vec<f64>,
    /// Standardised targets.
    pub y: Vec<f64>,
    /// Known noise variance per point in standardised units (0 if none).
    pub known_noise: Vec<f64>,
}

impl GpData {
    /// Row `i` of the inputs.
    #[inline]
    pub fn row(&self, i: usize) -> &[f64] {
        &self.u[i * self.d..(i + 1) * self.d]
    }
    /// The data without point `i` (for brute-force leave-one-out).
    pub fn without(&self, i: usize) -> GpData {
        let mut u = Vec::with_capacity((self.n - 1) * self.d);
        let mut y = Vec::with_capacity(self.n - 1);
        let mut kn = Vec::with_capacity(self.n - 1);
        for k in (0..self.n).filter(|&k| k != i) {
            u.extend_from_slice(self.row(k));
            y.push(self.y[k]);
            kn.push(self.known_noise[k]);
        }
        GpData {
            n: self.n - 1,
            d: self.d,
            u,
            y,
            known_noise: kn,
        }
    }
}

/// Kernel hyperparameters of one output (standardised, unit-cube units).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Hyperparameters {
    /// ARD lengthscales, unit-cube units.
    pub lengthscales: Vec<f64>,
    /// Signal variance σ² (standardised output units).
    pub signal_variance: f64,
    /// Fitted noise (nugget) variance σ_n² (standardised output units).
    pub noise_variance: f64,
}

/// Cholesky failed at the given jitter.
#[derive(Clone, Copy, Debug)]
pub struct NotPd {
    /// Jitter of the last attempt.
    pub jitter: f64,
    /// Mean diagonal of K without jitter.
    pub mean_diag: f64,
}

/// An assembled GP.
#[derive(Clone, Debug)]
pub struct GpModel {
    kernel: KernelKind,
    mean: MeanKind,
    n: usize,
    d: usize,
    p: usize,
    hyper: Hyperparameters,
    jitter: f64,
    inv_ell: Vec<f64>,
    us: Vec<f64>,
    l: Vec<f64>,
    alpha: Vec<f64>,
    beta: Vec<f64>,
    g: Vec<f64>,
    a_chol: Vec<f64>,
    lml: f64,
    data: GpData,
}

/// Scratch buffers for allocation-free prediction with one [`GpModel`] (or several of the same
/// size).
#[derive(Clone, Debug, Default)]
pub struct GpScratch {
    us: Vec<f64>,
    k: Vec<f64>,
    gk: Vec<f64>,
    v: Vec<f64>,
    w: Vec<f64>,
    h: Vec<f64>,
    r: Vec<f64>,
}

impl GpScratch {
    /// Scratch for `n` points, `d` inputs, `p` basis functions.
    pub fn new(n: usize, d: usize, p: usize) -> Self {
        GpScratch {
            us: vec![0.0; d],
            k: vec![0.0; n],
            gk: vec![0.0; n],
            v: vec![0.0; n],
            w: vec![0.0; n],
            h: vec![0.0; p],
            r: vec![0.0; p],
        }
    }
    fn ensure(&mut self, n: usize, d: usize, p: usize) {
        if self.k.len() < n || self.us.len() < d || self.h.len() < p {
            *self = GpScratch::new(
                n.max(self.k.len()),
                d.max(self.us.len()),
                p.max(self.h.len()),
            );
        }
    }
}

/// Dot product with four accumulators (fixed order: deterministic).
#[inline]
pub(crate) fn dot(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let mut acc = [0.0f64; 4];
    let ca = a.chunks_exact(4);
    let cb = b.chunks_exact(4);
    let (ra, rb) = (ca.remainder(), cb.remainder());
    for (x, y) in ca.zip(cb) {
        acc[0] += x[0] * y[0];
        acc[1] += x[1] * y[1];
        acc[2] += x[2] * y[2];
        acc[3] += x[3] * y[3];
    }
    let mut s = (acc[0] + acc[1]) + (acc[2] + acc[3]);
    for (x, y) in ra.iter().zip(rb) {
        s += x * y;
    }
    s
}

/// Solve `L x = b` in place; `l` is `n × n` column-major lower triangular.
///
/// Column-oriented (axpy) substitution. On x86-64 with AVX2 a copy compiled for AVX2 is used
/// (wider vectors, *no* FMA contraction), which performs exactly the same IEEE operations in the
/// same order, so results are bitwise identical on every machine.
#[inline]
pub(crate) fn forward_solve(l: &[f64], n: usize, x: &mut [f64]) {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU supports AVX2 (checked above).
            unsafe { forward_solve_avx2(l, n, x) };
            return;
        }
    }
    forward_solve_generic(l, n, x)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn forward_solve_avx2(l: &[f64], n: usize, x: &mut [f64]) {
    forward_solve_generic(l, n, x)
}

#[inline(always)]
fn forward_solve_generic(l: &[f64], n: usize, x: &mut [f64]) {
    assert!(l.len() >= n * n && x.len() >= n);
    for j in 0..n {
        let col = &l[j * n..(j + 1) * n];
        let xj = x[j] / col[j];
        x[j] = xj;
        let tail = &mut x[j + 1..n];
        for (t, &c) in tail.iter_mut().zip(&col[j + 1..]) {
            *t -= xj * c;
        }
    }
}

/// Solve `Lᵀ x = b` in place.
#[inline]
pub(crate) fn backward_solve(l: &[f64], n: usize, x: &mut [f64]) {
    for j in (0..n).rev() {
        let col = &l[j * n..(j + 1) * n];
        let s = dot(&col[j + 1..], &x[j + 1..n]);
        x[j] = (x[j] - s) / col[j];
    }
}

/// Cholesky of a small dense SPD matrix (row-major p × p); returns the lower factor.
pub(crate) fn small_cholesky(a: &[f64], p: usize) -> Option<Vec<f64>> {
    let mut l = vec![0.0; p * p];
    for i in 0..p {
        for j in 0..=i {
            let mut s = a[i * p + j];
            for k in 0..j {
                s -= l[i * p + k] * l[j * p + k];
            }
            if i == j {
                if !(s > 0.0) {
                    return None;
                }
                l[i * p + i] = s.sqrt();
            } else {
                l[i * p + j] = s / l[j * p + j];
            }
        }
    }
    Some(l)
}

/// Solve `(L Lᵀ) x = b` in place with a small row-major lower factor.
#[inline]
pub(crate) fn small_chol_solve(l: &[f64], p: usize, x: &mut [f64]) {
    for i in 0..p {
        let mut s = x[i];
        for k in 0..i {
            s -= l[i * p + k] * x[k];
        }
        x[i] = s / l[i * p + i];
    }
    for i in (0..p).rev() {
        let mut s = x[i];
        for k in i + 1..p {
            s -= l[k * p + i] * x[k];
        }
        x[i] = s / l[i * p + i];
    }
}

/// Factorise a column-major `n × n` matrix (lower triangle filled) in place with faer,
/// sequentially. Returns false if a pivot is not positive.
pub(crate) fn cholesky_seq(a: &mut [f64], n: usize, mem: &mut faer::dyn_stack::MemBuffer) -> bool {
    let mat = MatMut::from_column_major_slice_mut(a, n, n);
    let stack = faer::dyn_stack::MemStack::new(mem);
    cholesky_in_place(
        mat,
        LltRegularization::default(),
        Par::Seq,
        stack,
        Default::default(),
    )
    .is_ok()
}

pub(crate) fn cholesky_mem(n: usize) -> faer::dyn_stack::MemBuffer {
    faer::dyn_stack::MemBuffer::new(cholesky_in_place_scratch::<f64>(
        n,
        Par::Seq,
        Default::default(),
    ))
}

/// Mean of the diagonal of K without jitter.
pub fn mean_diag(data: &GpData, hyper: &Hyperparameters) -> f64 {
    hyper.signal_variance
        + hyper.noise_variance
        + data.known_noise.iter().sum::<f64>() / data.n as f64
}

/// First jitter tried: 10⁻¹⁰ × mean diagonal.
pub const JITTER_START_REL: f64 = 1e-10;
/// Number of ×10 escalations (last try 10⁻² relative).
pub const JITTER_ESCALATIONS: i32 = 8;

/// Jitter of attempt `k` (0-based) for a given mean diagonal.
#[inline]
pub fn jitter_attempt(mean_diag: f64, k: i32) -> f64 {
    JITTER_START_REL * mean_diag * 10f64.powi(k)
}

/// Assemble with escalating jitter (see the module docs).
pub fn assemble_escalating(
    data: GpData,
    kernel: KernelKind,
    mean: MeanKind,
    hyper: Hyperparameters,
) -> Result<GpModel, NotPd> {
    let md = mean_diag(&data, &hyper);
    let mut last = NotPd {
        jitter: 0.0,
        mean_diag: md,
    };
    for k in 0..=JITTER_ESCALATIONS {
        let jitter = jitter_attempt(md, k);
        match GpModel::assemble(data.clone(), kernel, mean, hyper.clone(), jitter) {
            Ok(m) => return Ok(m),
            Err(e) => last = e,
        }
    }
    Err(last)
}

impl GpModel {
    /// Build the model for given hyperparameters and exactly this jitter. This is the only
    /// function that builds a [`GpModel`]; it is used both after fitting and on loading, so the
    /// two give bit-identical models.
    pub fn assemble(
        data: GpData,
        kernel: KernelKind,
        mean: MeanKind,
        hyper: Hyperparameters,
        jitter: f64,
    ) -> Result<GpModel, NotPd> {
        let (n, d) = (data.n, data.d);
        let p = mean.n_basis(d);
        assert_eq!(hyper.lengthscales.len(), d, "one lengthscale per input");
        let inv_ell: Vec<f64> = hyper.lengthscales.iter().map(|l| 1.0 / l).collect();
        let mut us = vec![0.0; n * d];
        for i in 0..n {
            for j in 0..d {
                us[i * d + j] = data.u[i * d + j] * inv_ell[j];
            }
        }
        let sf2 = hyper.signal_variance;
        let mut l = vec![0.0; n * n];
        for c in 0..n {
            let uc = &us[c * d..(c + 1) * d];
            l[c * n + c] = sf2 + hyper.noise_variance + data.known_noise[c] + jitter;
            for r in c + 1..n {
                let ur = &us[r * d..(r + 1) * d];
                let mut r2 = 0.0;
                for j in 0..d {
                    let t = ur[j] - uc[j];
                    r2 += t * t;
                }
                l[c * n + r] = sf2 * kernel.corr(r2);
            }
        }
        let mut mem = cholesky_mem(n);
        let not_pd = NotPd {
            jitter,
            mean_diag: mean_diag(&data, &hyper),
        };
        if !cholesky_seq(&mut l, n, &mut mem) {
            return Err(not_pd);
        }
        // G = L⁻¹ H (column-major n × p), w = L⁻¹ s.
        let mut g = vec![0.0; n * p];
        let mut hrow = vec![0.0; p];
        for i in 0..n {
            mean.basis(data.row(i), &mut hrow);
            for a in 0..p {
                g[a * n + i] = hrow[a];
            }
        }
        for a in 0..p {
            forward_solve(&l, n, &mut g[a * n..(a + 1) * n]);
        }
        let mut w = data.y.clone();
        forward_solve(&l, n, &mut w);
        let mut amat = vec![0.0; p * p];
        let mut beta = vec![0.0; p];
        for a in 0..p {
            let ga = &g[a * n..(a + 1) * n];
            for b in 0..=a {
                let v = dot(ga, &g[b * n..(b + 1) * n]);
                amat[a * p + b] = v;
                amat[b * p + a] = v;
            }
            beta[a] = dot(ga, &w);
        }
        let a_chol = small_cholesky(&amat, p).ok_or(not_pd)?;
        small_chol_solve(&a_chol, p, &mut beta);
        // r̃ = w − Gβ̂, α = L⁻ᵀ r̃.
        for a in 0..p {
            let ga = &g[a * n..(a + 1) * n];
            for i in 0..n {
                w[i] -= ga[i] * beta[a];
            }
        }
        let quad = dot(&w, &w);
        let logdet: f64 = (0..n).map(|i| l[i * n + i].ln()).sum();
        let lml = -0.5 * quad - logdet - 0.5 * n as f64 * (2.0 * std::f64::consts::PI).ln();
        backward_solve(&l, n, &mut w);
        if !lml.is_finite() || w.iter().any(|v| !v.is_finite()) {
            return Err(not_pd);
        }
        Ok(GpModel {
            kernel,
            mean,
            n,
            d,
            p,
            hyper,
            jitter,
            inv_ell,
            us,
            l,
            alpha: w,
            beta,
            g,
            a_chol,
            lml,
            data,
        })
    }

    /// Number of training points.
    pub fn n(&self) -> usize {
        self.n
    }
    /// Number of inputs.
    pub fn d(&self) -> usize {
        self.d
    }
    /// Number of mean basis functions.
    pub fn n_basis(&self) -> usize {
        self.p
    }
    /// Hyperparameters.
    pub fn hyper(&self) -> &Hyperparameters {
        &self.hyper
    }
    /// Jitter used in the factorisation (absolute, standardised units).
    pub fn jitter(&self) -> f64 {
        self.jitter
    }
    /// Log marginal likelihood (standardised space, profiled over β).
    pub fn log_marginal_likelihood(&self) -> f64 {
        self.lml
    }
    /// GLS mean coefficients β̂ (standardised units; basis in unit-cube inputs).
    pub fn mean_coefficients(&self) -> &[f64] {
        &self.beta
    }
    /// Training data.
    pub fn data(&self) -> &GpData {
        &self.data
    }
    /// Kernel.
    pub fn kernel(&self) -> KernelKind {
        self.kernel
    }
    /// Mean kind.
    pub fn mean_kind(&self) -> MeanKind {
        self.mean
    }
    /// Observation-noise variance of training point `i` (nugget + known + jitter).
    pub fn point_noise(&self, i: usize) -> f64 {
        self.hyper.noise_variance + self.data.known_noise[i] + self.jitter
    }
    /// A scratch of the right size.
    pub fn scratch(&self) -> GpScratch {
        GpScratch::new(self.n, self.d, self.p)
    }

    #[inline]
    fn kernel_vector(&self, u: &[f64], s: &mut GpScratch, with_g: bool) {
        let (n, d) = (self.n, self.d);
        for j in 0..d {
            s.us[j] = u[j] * self.inv_ell[j];
        }
        let sf2 = self.hyper.signal_variance;
        let us = &s.us[..d];
        for i in 0..n {
            let row = &self.us[i * d..(i + 1) * d];
            let mut r2 = 0.0;
            for j in 0..d {
                let t = us[j] - row[j];
                r2 += t * t;
            }
            if with_g {
                let (c, g) = self.kernel.corr_and_g(r2);
                s.k[i] = sf2 * c;
                s.gk[i] = sf2 * g;
            } else {
                s.k[i] = sf2 * self.kernel.corr(r2);
            }
        }
    }

    /// Latent mean and variance at unit-cube point `u` (standardised units). Allocation-free.
    #[inline]
    pub fn predict(&self, u: &[f64], s: &mut GpScratch) -> (f64, f64) {
        s.ensure(self.n, self.d, self.p);
        self.kernel_vector(u, s, false);
        self.finish_prediction(u, s)
    }

    #[inline]
    fn finish_prediction(&self, u: &[f64], s: &mut GpScratch) -> (f64, f64) {
        let (n, p) = (self.n, self.p);
        self.mean.basis(u, &mut s.h[..p]);
        let mean = dot(&s.h[..p], &self.beta) + dot(&s.k[..n], &self.alpha);
        s.v[..n].copy_from_slice(&s.k[..n]);
        forward_solve(&self.l, n, &mut s.v[..n]);
        let mut var = self.hyper.signal_variance - dot(&s.v[..n], &s.v[..n]);
        for a in 0..p {
            s.r[a] = s.h[a] - dot(&self.g[a * n..(a + 1) * n], &s.v[..n]);
        }
        // var += Rᵀ A⁻¹ R; reuse h as the solve buffer.
        s.h[..p].copy_from_slice(&s.r[..p]);
        small_chol_solve(&self.a_chol, p, &mut s.h[..p]);
        var += dot(&s.r[..p], &s.h[..p]);
        (mean, var.max(0.0))
    }

    /// Latent mean and variance and their gradients with respect to the unit-cube inputs.
    pub fn predict_with_gradient(
        &self,
        u: &[f64],
        s: &mut GpScratch,
        dmean: &mut [f64],
        dvar: &mut [f64],
    ) -> (f64, f64) {
        s.ensure(self.n, self.d, self.p);
        let (n, d, p) = (self.n, self.d, self.p);
        self.kernel_vector(u, s, true);
        let (mean, var) = self.finish_prediction(u, s);
        // After finish_prediction: s.v = L⁻¹k, s.h = c = A⁻¹R.
        // w = L⁻ᵀ (v + G c).
        s.w[..n].copy_from_slice(&s.v[..n]);
        for a in 0..p {
            let ca = s.h[a];
            let ga = &self.g[a * n..(a + 1) * n];
            for i in 0..n {
                s.w[i] += ga[i] * ca;
            }
        }
        backward_solve(&self.l, n, &mut s.w[..n]);
        for j in 0..d {
            dmean[j] = 0.0;
            dvar[j] = 0.0;
        }
        for i in 0..n {
            let row = &self.us[i * d..(i + 1) * d];
            let a = -s.gk[i];
            let am = a * self.alpha[i];
            let av = a * s.w[i];
            for j in 0..d {
                let diff = (s.us[j] - row[j]) * self.inv_ell[j];
                dmean[j] += am * diff;
                dvar[j] += av * diff;
            }
        }
        for j in 0..d {
            dvar[j] *= -2.0;
        }
        if self.mean == MeanKind::Linear {
            for j in 0..d {
                dmean[j] += self.beta[j + 1];
                dvar[j] += 2.0 * s.h[j + 1];
            }
        }
        if var <= 0.0 {
            for v in dvar.iter_mut().take(d) {
                *v = 0.0;
            }
        }
        (mean, var)
    }

    /// Closed-form leave-one-out predictive mean and variance of each *observation* `s_i`
    /// (standardised units), with β̂ re-estimated without point `i` (Dubrule 1983):
    /// with `Q = K⁻¹ − K⁻¹H A⁻¹ HᵀK⁻¹` (so `Q s = α`), `μ_i = s_i − α_i / Q_ii`,
    /// `σ_i² = 1 / Q_ii`. For a constant mean `Q` differs from `K⁻¹` by the rank-one term that
    /// accounts for re-estimating the constant; with β known this reduces to R&W eq. 5.12.
    pub fn loo(&self) -> (Vec<f64>, Vec<f64>) {
        let (n, p) = (self.n, self.p);
        // L⁻¹ by forward solves of unit vectors, accumulating column norms of L⁻¹ from row i on:
        // [K⁻¹]_ii = Σ_k (L⁻¹)_{ki}².
        let mut linv = faer::Mat::<f64>::zeros(n, n);
        {
            let lmat = faer::MatRef::from_column_major_slice(&self.l, n, n);
            faer::linalg::triangular_inverse::invert_lower_triangular(
                linv.as_mut(),
                lmat,
                Par::Seq,
            );
        }
        let mut kinv_diag = vec![0.0; n];
        for i in 0..n {
            let col = linv.col(i);
            let mut s = 0.0;
            for k in i..n {
                s += col[k] * col[k];
            }
            kinv_diag[i] = s;
        }
        // K⁻¹H = L⁻ᵀ G.
        let mut kinv_h = self.g.clone();
        for a in 0..p {
            backward_solve(&self.l, n, &mut kinv_h[a * n..(a + 1) * n]);
        }
        let mut mean = vec![0.0; n];
        let mut var = vec![0.0; n];
        let mut hi = vec![0.0; p];
        let mut ci = vec![0.0; p];
        for i in 0..n {
            for a in 0..p {
                hi[a] = kinv_h[a * n + i];
            }
            ci.copy_from_slice(&hi);
            small_chol_solve(&self.a_chol, p, &mut ci);
            let q = kinv_diag[i] - dot(&hi, &ci);
            mean[i] = self.data.y[i] - self.alpha[i] / q;
            var[i] = 1.0 / q;
        }
        (mean, var)
    }
}
