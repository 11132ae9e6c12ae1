//! Hyperparameter estimation: maximum a posteriori over log-parameters with multi-start L-BFGS.
//!
//! # Parameters and priors
//! `θ = (ln ℓ_1 … ln ℓ_d, ln σ², ln σ_n²)` in standardised-output, unit-cube-input units.
//! The objective maximised is
//!
//! ```text
//! ln p(s | θ) + Σ_j ln N(ln ℓ_j; ln 0.5, 1.5²) + ln N(ln σ²; 0, 3²)
//! ```
//!
//! (weak log-normal priors on the lengthscales, centred on half the unit cube, and a very weak
//! one on the signal variance; flat in `ln σ_n²` within its bounds). The log marginal likelihood
//! is profiled over the mean coefficients (GLS, see [`crate::kernel::MeanKind`]); by the envelope
//! theorem its gradient is the fixed-β one,
//! `∂/∂θ_k ln p = ½ tr((ααᵀ − K⁻¹) ∂K/∂θ_k)`, computed from one `K⁻¹` per evaluation (analytic,
//! no finite differences).
//!
//! # Bounds
//! [`BOUNDS`]: `ℓ ∈ [0.01, 20]` (unit cube), `σ² ∈ [10⁻⁴, 10²]`, `σ_n² ∈ [10⁻⁶, 4]`
//! (standardised outputs; the noise floor 10⁻⁶, i.e. an sd of 10⁻³ output sds, keeps K well
//! conditioned for deterministic simulators). L-BFGS is unbounded, so it works on
//! `φ = logit((θ − lo)/(hi − lo))`, i.e. `θ = lo + (hi − lo) σ(φ)`, a smooth bijection of ℝ onto
//! the box (a clamp-and-penalise scheme puts a kink at the bound, which stalls the More–Thuente
//! line search exactly where deterministic data put the noise). Gradients are chained through
//! `dθ/dφ = (hi − lo) σ(φ)(1 − σ(φ))`. A result within 0.01 (in log units) of a bound is
//! reported as a warning in the fit report.
//!
//! # Multi-start
//! Start 0 is `ℓ = 0.5, σ² = 1, σ_n² = 10⁻⁴`; the others are a seeded Latin hypercube in the
//! start box `ln ℓ ∈ [ln 0.05, ln 3]`, `ln σ² ∈ [ln 0.2, ln 5]`, `ln σ_n² ∈ [ln 10⁻⁵, ln 0.3]`.
//! Screening and polishing phases: see [`fit_all`].
//! Starts (and outputs) run in parallel with rayon, each single-threaded (`faer::Par::Seq`); the
//! best start is chosen by objective value (ties: lowest start index), so the result does not
//! depend on the thread count.

use std::cell::RefCell;

use argmin::core::{
    CostFunction, Error as ArgminError, Executor, Gradient, State, TerminationReason,
};
use argmin::solver::linesearch::MoreThuenteLineSearch;
use argmin::solver::quasinewton::LBFGS;
use faer::{MatMut, MatRef, Par};

use crate::gp::{
    GpData, Hyperparameters, JITTER_ESCALATIONS, backward_solve, cholesky_mem, cholesky_seq, dot,
    forward_solve, jitter_attempt, small_chol_solve, small_cholesky,
};
use crate::kernel::{KernelKind, MeanKind};
use crate::rng::{SplitMix64, latin_hypercube};

/// Box bounds (natural units) of lengthscale, signal variance and noise variance.
pub const BOUNDS: Bounds = Bounds {
    lengthscale: (0.01, 20.0),
    signal_variance: (1e-4, 1e2),
    noise_variance: (1e-6, 4.0),
};

/// Box bounds in natural units.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bounds {
    /// Lengthscale (unit cube).
    pub lengthscale: (f64, f64),
    /// Signal variance (standardised).
    pub signal_variance: (f64, f64),
    /// Noise variance (standardised).
    pub noise_variance: (f64, f64),
}

/// Prior mean of ln ℓ.
pub const LENGTHSCALE_PRIOR_MEAN_LN: f64 = -std::f64::consts::LN_2;
/// Prior sd of ln ℓ.
pub const LENGTHSCALE_PRIOR_SD_LN: f64 = 1.5;
/// Prior sd of ln σ² (mean 0).
pub const SIGNAL_PRIOR_SD_LN: f64 = 3.0;

const BOUND_TOL: f64 = 0.01;

/// Optimiser settings.
#[derive(Clone, Debug)]
pub struct FitSettings {
    /// Kernel.
    pub kernel: KernelKind,
    /// Mean function.
    pub mean: MeanKind,
    /// Number of starts (≥ 1).
    pub n_starts: usize,
    /// Seed of the start design.
    pub seed: u64,
    /// Maximum L-BFGS iterations per start (screening + polishing).
    pub max_iters: u64,
    /// L-BFGS iterations of the screening phase (every start).
    pub screen_iters: u64,
    /// Number of best unconverged starts polished after screening.
    pub n_polish: usize,
}

/// One optimiser start.
#[derive(Clone, Debug)]
pub struct StartResult {
    /// Initial log-parameters.
    pub theta0: Vec<f64>,
    /// Best log-parameters found (clamped), if any evaluation succeeded.
    pub theta: Option<Vec<f64>>,
    /// Negative log posterior at `theta` (not divided by n).
    pub objective: f64,
    /// Whether L-BFGS reported convergence.
    pub converged: bool,
    /// Termination reason.
    pub reason: String,
    /// Objective evaluations.
    pub evaluations: usize,
}

/// Result for one output.
#[derive(Clone, Debug)]
pub struct OutputFit {
    /// Best hyperparameters.
    pub hyper: Hyperparameters,
    /// Best log-parameters.
    pub theta: Vec<f64>,
    /// Log posterior (= −objective) at the optimum.
    pub log_posterior: f64,
    /// Index of the best start.
    pub best_start: usize,
    /// All starts.
    pub starts: Vec<StartResult>,
    /// Bound hits etc.
    pub warnings: Vec<String>,
}

/// Log-parameter bounds, in θ order.
pub fn theta_bounds(d: usize) -> (Vec<f64>, Vec<f64>) {
    let b = BOUNDS;
    let mut lo = vec![b.lengthscale.0.ln(); d];
    let mut hi = vec![b.lengthscale.1.ln(); d];
    lo.push(b.signal_variance.0.ln());
    hi.push(b.signal_variance.1.ln());
    lo.push(b.noise_variance.0.ln());
    hi.push(b.noise_variance.1.ln());
    (lo, hi)
}

/// Hyperparameters from log-parameters.
pub fn theta_to_hyper(theta: &[f64]) -> Hyperparameters {
    let d = theta.len() - 2;
    Hyperparameters {
        lengthscales: theta[..d].iter().map(|t| t.exp()).collect(),
        signal_variance: theta[d].exp(),
        noise_variance: theta[d + 1].exp(),
    }
}

/// Log-parameters from hyperparameters.
pub fn hyper_to_theta(h: &Hyperparameters) -> Vec<f64> {
    let mut t: Vec<f64> = h.lengthscales.iter().map(|l| l.ln()).collect();
    t.push(h.signal_variance.ln());
    t.push(h.noise_variance.ln());
    t
}

/// Data shared by all starts of one output: pairwise squared differences and the basis matrix.
pub struct Prepared<'a> {
    data: &'a GpData,
    kernel: KernelKind,
    p: usize,
    d2: Vec<f64>,
    h: Vec<f64>,
}

impl<'a> Prepared<'a> {
    /// Precompute for `data`.
    pub fn new(data: &'a GpData, kernel: KernelKind, mean: MeanKind) -> Self {
        let (n, d) = (data.n, data.d);
        let p = mean.n_basis(d);
        let mut d2 = Vec::with_capacity(n * (n - 1) / 2 * d);
        for c in 0..n {
            let uc = data.row(c);
            for r in c + 1..n {
                let ur = data.row(r);
                for j in 0..d {
                    let t = ur[j] - uc[j];
                    d2.push(t * t);
                }
            }
        }
        let mut h = vec![0.0; n * p];
        let mut row = vec![0.0; p];
        for i in 0..n {
            mean.basis(data.row(i), &mut row);
            for a in 0..p {
                h[a * n + i] = row[a];
            }
        }
        Prepared {
            data,
            kernel,
            p,
            d2,
            h,
        }
    }
}

struct Workspace {
    kbuf: Vec<f64>,
    gbuf: Vec<f64>,
    l: Vec<f64>,
    kinv: Vec<f64>,
    w: Vec<f64>,
    g: Vec<f64>,
    mem_chol: faer::dyn_stack::MemBuffer,
    mem_inv: faer::dyn_stack::MemBuffer,
}

impl Workspace {
    fn new(n: usize, p: usize) -> Self {
        let pairs = n * (n - 1) / 2;
        Workspace {
            kbuf: vec![0.0; pairs],
            gbuf: vec![0.0; pairs],
            l: vec![0.0; n * n],
            kinv: vec![0.0; n * n],
            w: vec![0.0; n],
            g: vec![0.0; n * p],
            mem_chol: cholesky_mem(n),
            mem_inv: faer::dyn_stack::MemBuffer::new(
                faer::linalg::cholesky::llt::inverse::inverse_scratch::<f64>(n, Par::Seq),
            ),
        }
    }
}

/// Negative log posterior and its gradient (both divided by n) at log-parameters `theta`,
/// without bounds handling. `Err` if K is not positive definite even with the largest jitter.
pub fn neg_log_posterior(prep: &Prepared<'_>, theta: &[f64]) -> Result<(f64, Vec<f64>), String> {
    let mut ws = Workspace::new(prep.data.n, prep.p);
    eval_inner(prep, &mut ws, theta)
}

fn eval_inner(
    prep: &Prepared<'_>,
    ws: &mut Workspace,
    theta: &[f64],
) -> Result<(f64, Vec<f64>), String> {
    let data = prep.data;
    let (n, d, p) = (data.n, data.d, prep.p);
    let inv_ell2: Vec<f64> = theta[..d].iter().map(|t| (-2.0 * t).exp()).collect();
    let sf2 = theta[d].exp();
    let sn2 = theta[d + 1].exp();
    let kernel = prep.kernel;
    let d2 = &prep.d2;
    // Kernel values and G-factors for all pairs (column order of the lower triangle).
    {
        let (kbuf, gbuf) = (&mut ws.kbuf, &mut ws.gbuf);
        for (idx, (kb, gb)) in kbuf.iter_mut().zip(gbuf.iter_mut()).enumerate() {
            let dd = &d2[idx * d..(idx + 1) * d];
            let mut r2 = 0.0;
            for j in 0..d {
                r2 += dd[j] * inv_ell2[j];
            }
            let (c, g) = kernel.corr_and_g(r2);
            *kb = sf2 * c;
            *gb = sf2 * g;
        }
    }
    let md = sf2 + sn2 + data.known_noise.iter().sum::<f64>() / n as f64;
    let mut ok = false;
    for k in 0..=JITTER_ESCALATIONS {
        let jitter = jitter_attempt(md, k);
        let mut idx = 0;
        for c in 0..n {
            let col = &mut ws.l[c * n..(c + 1) * n];
            col[c] = sf2 + sn2 + data.known_noise[c] + jitter;
            let m = n - c - 1;
            col[c + 1..].copy_from_slice(&ws.kbuf[idx..idx + m]);
            idx += m;
        }
        if cholesky_seq(&mut ws.l, n, &mut ws.mem_chol) {
            ok = true;
            break;
        }
    }
    if !ok {
        return Err("covariance not positive definite at the largest jitter".into());
    }
    let l = &ws.l;
    // GLS mean.
    ws.w.copy_from_slice(&data.y);
    forward_solve(l, n, &mut ws.w);
    ws.g.copy_from_slice(&prep.h);
    for a in 0..p {
        forward_solve(l, n, &mut ws.g[a * n..(a + 1) * n]);
    }
    let mut amat = vec![0.0; p * p];
    let mut beta = vec![0.0; p];
    for a in 0..p {
        for b in 0..=a {
            let v = dot(&ws.g[a * n..(a + 1) * n], &ws.g[b * n..(b + 1) * n]);
            amat[a * p + b] = v;
            amat[b * p + a] = v;
        }
        beta[a] = dot(&ws.g[a * n..(a + 1) * n], &ws.w);
    }
    let ach = small_cholesky(&amat, p).ok_or("singular GLS system")?;
    small_chol_solve(&ach, p, &mut beta);
    for a in 0..p {
        for i in 0..n {
            ws.w[i] -= ws.g[a * n + i] * beta[a];
        }
    }
    let quad = dot(&ws.w, &ws.w);
    let logdet: f64 = (0..n).map(|i| l[i * n + i].ln()).sum();
    let lml = -0.5 * quad - logdet - 0.5 * n as f64 * (2.0 * std::f64::consts::PI).ln();
    backward_solve(l, n, &mut ws.w);
    let alpha = &ws.w;
    // K⁻¹ (lower triangle).
    {
        let out = MatMut::from_column_major_slice_mut(&mut ws.kinv, n, n);
        let lref = MatRef::from_column_major_slice(&ws.l, n, n);
        let stack = faer::dyn_stack::MemStack::new(&mut ws.mem_inv);
        faer::linalg::cholesky::llt::inverse::inverse(out, lref, Par::Seq, stack);
    }
    // Gradient: ½ tr(W ∂K), W = ααᵀ − K⁻¹.
    let mut acc_ell = vec![0.0; d];
    let mut acc_sf = 0.0;
    let mut trace_w = 0.0;
    let mut idx = 0;
    for c in 0..n {
        let kcol = &ws.kinv[c * n..(c + 1) * n];
        let ac = alpha[c];
        trace_w += ac * ac - kcol[c];
        for r in c + 1..n {
            let w = alpha[r] * ac - kcol[r];
            acc_sf += w * ws.kbuf[idx];
            let gw = w * ws.gbuf[idx];
            let dd = &d2[idx * d..(idx + 1) * d];
            for j in 0..d {
                acc_ell[j] += gw * dd[j];
            }
            idx += 1;
        }
    }
    let mut grad = vec![0.0; d + 2];
    for j in 0..d {
        grad[j] = acc_ell[j] * inv_ell2[j];
    }
    grad[d] = acc_sf + 0.5 * sf2 * trace_w;
    grad[d + 1] = 0.5 * sn2 * trace_w;
    // Priors.
    let mut lp = 0.0;
    for j in 0..d {
        let z = (theta[j] - LENGTHSCALE_PRIOR_MEAN_LN) / LENGTHSCALE_PRIOR_SD_LN;
        lp -= 0.5 * z * z;
        grad[j] -= z / LENGTHSCALE_PRIOR_SD_LN;
    }
    {
        let z = theta[d] / SIGNAL_PRIOR_SD_LN;
        lp -= 0.5 * z * z;
        grad[d] -= z / SIGNAL_PRIOR_SD_LN;
    }
    let nf = n as f64;
    let f = -(lml + lp) / nf;
    for g in grad.iter_mut() {
        *g = -*g / nf;
    }
    if !f.is_finite() || grad.iter().any(|g| !g.is_finite()) {
        return Err("non-finite objective".into());
    }
    Ok((f, grad))
}

/// A cached evaluation: (φ, objective, gradient).
type Evaluation = (Vec<f64>, f64, Vec<f64>);

struct Tracker {
    best: Option<(Vec<f64>, f64)>,
    evals: usize,
    last_error: Option<String>,
}

struct Objective<'p, 'a> {
    prep: &'p Prepared<'a>,
    lo: Vec<f64>,
    hi: Vec<f64>,
    ws: RefCell<Workspace>,
    cache: RefCell<Option<Evaluation>>,
    tracker: &'p RefCell<Tracker>,
}

impl Objective<'_, '_> {
    /// Map unconstrained φ to θ inside the box: θ = lo + (hi − lo)·σ(φ); also returns dθ/dφ.
    fn to_theta(&self, phi: &[f64]) -> (Vec<f64>, Vec<f64>) {
        let mut t = Vec::with_capacity(phi.len());
        let mut dt = Vec::with_capacity(phi.len());
        for (j, &p) in phi.iter().enumerate() {
            let s = 1.0 / (1.0 + (-p).exp());
            let w = self.hi[j] - self.lo[j];
            t.push((self.lo[j] + w * s).clamp(self.lo[j], self.hi[j]));
            dt.push(w * s * (1.0 - s));
        }
        (t, dt)
    }

    fn eval(&self, phi: &[f64]) -> Result<(f64, Vec<f64>), ArgminError> {
        if let Some((t, f, g)) = self.cache.borrow().as_ref()
            && t.as_slice() == phi
        {
            return Ok((*f, g.clone()));
        }
        if phi.iter().any(|v| !v.is_finite()) {
            return Err(ArgminError::msg("non-finite parameters"));
        }
        let (theta, dtheta) = self.to_theta(phi);
        let res = eval_inner(self.prep, &mut self.ws.borrow_mut(), &theta);
        let mut tr = self.tracker.borrow_mut();
        tr.evals += 1;
        let (f, mut g) = match res {
            Ok(v) => v,
            Err(e) => {
                tr.last_error = Some(e.clone());
                return Err(ArgminError::msg(e));
            }
        };
        if tr.best.as_ref().is_none_or(|(_, bf)| f < *bf) {
            tr.best = Some((theta, f));
        }
        for (gj, dj) in g.iter_mut().zip(&dtheta) {
            *gj *= dj;
        }
        *self.cache.borrow_mut() = Some((phi.to_vec(), f, g.clone()));
        Ok((f, g))
    }
}

impl CostFunction for Objective<'_, '_> {
    type Param = Vec<f64>;
    type Output = f64;
    fn cost(&self, p: &Vec<f64>) -> Result<f64, ArgminError> {
        self.eval(p).map(|(f, _)| f)
    }
}

impl Gradient for Objective<'_, '_> {
    type Param = Vec<f64>;
    type Gradient = Vec<f64>;
    fn gradient(&self, p: &Vec<f64>) -> Result<Vec<f64>, ArgminError> {
        self.eval(p).map(|(_, g)| g)
    }
}

/// Start points (log-parameters) for `d` inputs.
pub fn start_design(d: usize, n_starts: usize, seed: u64) -> Vec<Vec<f64>> {
    let mut starts = Vec::with_capacity(n_starts);
    let mut first = vec![0.5f64.ln(); d];
    first.push(0.0);
    first.push(1e-4f64.ln());
    starts.push(first);
    if n_starts > 1 {
        let mut rng = SplitMix64::new(seed);
        let lhs = latin_hypercube(n_starts - 1, d + 2, &mut rng);
        let (l0, l1) = (0.05f64.ln(), 3.0f64.ln());
        let (s0, s1) = (0.2f64.ln(), 5.0f64.ln());
        let (n0, n1) = (1e-5f64.ln(), 0.3f64.ln());
        for q in lhs {
            let mut t: Vec<f64> = q[..d].iter().map(|v| l0 + v * (l1 - l0)).collect();
            t.push(s0 + q[d] * (s1 - s0));
            t.push(n0 + q[d + 1] * (n1 - n0));
            starts.push(t);
        }
    }
    starts.truncate(n_starts);
    starts
}

/// Convergence tolerances of L-BFGS (on the objective divided by n, in φ coordinates).
#[derive(Clone, Copy, Debug)]
pub struct Tolerances {
    /// Gradient-norm tolerance.
    pub grad: f64,
    /// Tolerance on the change of the objective between iterations.
    pub cost: f64,
}

/// Default tolerances.
pub const TOLERANCES: Tolerances = Tolerances {
    grad: 1e-5,
    cost: 1e-9,
};

/// Run one L-BFGS start from log-parameters `theta0`.
pub fn run_start(
    prep: &Prepared<'_>,
    theta0: &[f64],
    max_iters: u64,
    tol: Tolerances,
) -> StartResult {
    let (lo, hi) = theta_bounds(prep.data.d);
    let phi0: Vec<f64> = theta0
        .iter()
        .zip(lo.iter().zip(&hi))
        .map(|(t, (l, h))| {
            let q = ((t - l) / (h - l)).clamp(1e-12, 1.0 - 1e-12);
            (q / (1.0 - q)).ln()
        })
        .collect();
    let tracker = RefCell::new(Tracker {
        best: None,
        evals: 0,
        last_error: None,
    });
    let obj = Objective {
        prep,
        lo,
        hi,
        ws: RefCell::new(Workspace::new(prep.data.n, prep.p)),
        cache: RefCell::new(None),
        tracker: &tracker,
    };
    let (converged, reason) = match LBFGS::new(MoreThuenteLineSearch::new(), 7)
        .with_tolerance_grad(tol.grad)
        .and_then(|s| s.with_tolerance_cost(tol.cost))
    {
        Err(e) => (false, e.to_string()),
        Ok(solver) => {
            let res = Executor::new(obj, solver)
                .configure(|s| s.param(phi0).max_iters(max_iters))
                .timer(false)
                .ctrlc(false)
                .run();
            match res {
                Ok(r) => match r.state.get_termination_reason() {
                    Some(TerminationReason::SolverConverged) => (true, "converged".to_string()),
                    // A line search that cannot find a descent direction means the optimiser is
                    // at the noise level of the objective: as good as converged.
                    Some(TerminationReason::SolverExit(msg))
                        if msg.contains("descent direction") =>
                    {
                        (true, "converged (no further descent direction)".to_string())
                    }
                    Some(other) => (false, other.text().to_string()),
                    None => (false, "unknown".to_string()),
                },
                Err(e) => (false, format!("error: {e}")),
            }
        }
    };
    let t = tracker.into_inner();
    let reason = match (&t.best, t.last_error) {
        (None, Some(e)) => format!("{reason}; {e}"),
        _ => reason,
    };
    let nf = prep.data.n as f64;
    StartResult {
        theta0: theta0.to_vec(),
        objective: t
            .best
            .as_ref()
            .map(|(_, f)| f * nf)
            .unwrap_or(f64::INFINITY),
        theta: t.best.map(|(th, _)| th),
        converged,
        reason,
        evaluations: t.evals,
    }
}

/// Bound-hit warnings for a result.
pub fn bound_warnings(theta: &[f64], input_names: &[String]) -> Vec<String> {
    let d = theta.len() - 2;
    let (lo, hi) = theta_bounds(d);
    let mut w = Vec::new();
    for j in 0..d {
        if theta[j] - lo[j] < BOUND_TOL {
            w.push(format!(
                "lengthscale of input '{}' is at its lower bound ({} in unit-cube units): the output varies \
                 faster than the design resolves along this input",
                input_names[j], BOUNDS.lengthscale.0
            ));
        } else if hi[j] - theta[j] < BOUND_TOL {
            w.push(format!(
                "lengthscale of input '{}' is at its upper bound ({} in unit-cube units): the output is \
                 nearly constant or linear along this input",
                input_names[j], BOUNDS.lengthscale.1
            ));
        }
    }
    if theta[d] - lo[d] < BOUND_TOL {
        w.push(format!(
            "signal variance is at its lower bound ({:e} of the output variance)",
            BOUNDS.signal_variance.0
        ));
    } else if hi[d] - theta[d] < BOUND_TOL {
        w.push(format!(
            "signal variance is at its upper bound ({:e} x the output variance): the output is very smooth and \
             lengthscales and signal variance are poorly identified (a linear mean may help)",
            BOUNDS.signal_variance.1
        ));
    }
    if theta[d + 1] - lo[d + 1] < BOUND_TOL {
        w.push(format!(
            "noise variance is at its lower bound ({:e} of the output variance): the GP interpolates the \
             training data (expected for a deterministic simulator)",
            BOUNDS.noise_variance.0
        ));
    } else if hi[d + 1] - theta[d + 1] < BOUND_TOL {
        w.push(format!(
            "noise variance is at its upper bound ({} x the output variance): the output looks like noise",
            BOUNDS.noise_variance.1
        ));
    }
    w
}

/// Pick the best of a set of start results (ties: lowest index).
pub fn select_best(
    starts: Vec<StartResult>,
    output: &str,
    input_names: &[String],
) -> Result<OutputFit, String> {
    let mut best: Option<usize> = None;
    for (i, s) in starts.iter().enumerate() {
        if s.theta.is_some() && best.is_none_or(|b| s.objective < starts[b].objective) {
            best = Some(i);
        }
    }
    let Some(b) = best else {
        return Err(starts.last().map(|s| s.reason.clone()).unwrap_or_default());
    };
    let theta = starts[b].theta.clone().expect("best has theta");
    let mut warnings = bound_warnings(&theta, input_names);
    let n_ok = starts.iter().filter(|s| s.theta.is_some()).count();
    if n_ok < starts.len() {
        warnings.push(format!(
            "{} of {} optimiser starts failed",
            starts.len() - n_ok,
            starts.len()
        ));
    }
    if !starts[b].converged && starts[b].reason.contains("Maximum number of iterations") {
        warnings.push(format!(
            "output '{output}': the best optimiser start hit the iteration limit"
        ));
    }
    Ok(OutputFit {
        hyper: theta_to_hyper(&theta),
        log_posterior: -starts[b].objective,
        theta,
        best_start: b,
        starts,
        warnings,
    })
}

/// Fit all outputs. Phase 1 ("screening"): every start of every output runs L-BFGS for at most
/// `screen_iters` iterations; phase 2 ("polishing"): the `n_polish` best starts of each output
/// that have not converged continue (fresh L-BFGS memory) from their best point for up to
/// `max_iters − screen_iters` iterations. Every (output, start) pair is one rayon task with
/// single-threaded linear algebra; results are independent of the thread count.
pub fn fit_all(
    datas: &[GpData],
    settings: &FitSettings,
    out_names: &[String],
    in_names: &[String],
) -> Vec<Result<OutputFit, String>> {
    use rayon::prelude::*;
    let m = datas.len();
    let d = datas[0].d;
    let preps: Vec<Prepared<'_>> = datas
        .par_iter()
        .map(|dat| Prepared::new(dat, settings.kernel, settings.mean))
        .collect();
    let designs: Vec<Vec<Vec<f64>>> = (0..m)
        .map(|o| {
            start_design(
                d,
                settings.n_starts,
                settings.seed ^ (o as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15),
            )
        })
        .collect();
    let screen = settings.screen_iters.min(settings.max_iters).max(1);
    let jobs: Vec<(usize, usize)> = (0..m)
        .flat_map(|o| (0..settings.n_starts).map(move |s| (o, s)))
        .collect();
    let results: Vec<StartResult> = jobs
        .par_iter()
        .map(|&(o, s)| run_start(&preps[o], &designs[o][s], screen, TOLERANCES))
        .collect();
    let mut per_output: Vec<Vec<StartResult>> = vec![Vec::new(); m];
    for ((o, _), r) in jobs.iter().zip(results) {
        per_output[*o].push(r);
    }
    // Polishing.
    let rest = settings.max_iters.saturating_sub(screen);
    if rest > 0 && settings.n_polish > 0 {
        let mut polish: Vec<(usize, usize)> = Vec::new();
        for (o, starts) in per_output.iter().enumerate() {
            let mut idx: Vec<usize> = (0..starts.len())
                .filter(|&i| starts[i].theta.is_some())
                .collect();
            idx.sort_by(|&a, &b| {
                starts[a]
                    .objective
                    .total_cmp(&starts[b].objective)
                    .then(a.cmp(&b))
            });
            polish.extend(
                idx.into_iter()
                    .take(settings.n_polish)
                    .filter(|&i| !starts[i].converged)
                    .map(|i| (o, i)),
            );
        }
        let polished: Vec<StartResult> = polish
            .par_iter()
            .map(|&(o, i)| {
                let th = per_output[o][i].theta.as_ref().expect("filtered on theta");
                run_start(&preps[o], th, rest, TOLERANCES)
            })
            .collect();
        for ((o, i), p) in polish.into_iter().zip(polished) {
            let r = &mut per_output[o][i];
            r.evaluations += p.evaluations;
            r.converged = p.converged;
            r.reason = format!("{} (after polishing)", p.reason);
            if p.theta.is_some() && p.objective <= r.objective {
                r.objective = p.objective;
                r.theta = p.theta;
            }
        }
    }
    per_output
        .into_iter()
        .enumerate()
        .map(|(o, starts)| select_best(starts, &out_names[o], in_names))
        .collect()
}
