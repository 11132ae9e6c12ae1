//! Closed-form leave-one-out (LOO) cross-validation.
//!
//! For each training point `i` the predictive distribution of the observed value `s_i` given all
//! other points, with the hyperparameters held fixed (Rasmussen & Williams 2006 §5.4.2), and with
//! the GLS mean coefficients re-estimated without point `i` (Dubrule 1983). With
//! `Q = K⁻¹ − K⁻¹H (HᵀK⁻¹H)⁻¹ HᵀK⁻¹` (note `Q s = α`):
//!
//! ```text
//! μ_i = s_i − α_i / Q_ii,      σ_i² = 1 / Q_ii
//! ```
//!
//! which is R&W eq. 5.12 (`μ_i = y_i − [K⁻¹y]_i / [K⁻¹]_ii`, `σ_i² = 1/[K⁻¹]_ii`) with the mean
//! handled consistently. `σ_i²` is the variance of the *observation* (latent + that run's noise),
//! which is what the held-out value should be compared with.
//!
//! Each output's LOO runs over its own training points ([`Surrogate::output_points`]).
//!
//! Reported per output:
//! * `mean`, `sd`: back-transformed LOO predictive moments in original units
//!   (lognormal formulas of [`crate::transform`]);
//! * `standardised`: `(z_i − μ_z,i) / σ_z,i` in transformed space, where the predictive is
//!   Gaussian (≈ N(0, 1) for a calibrated model);
//! * `coverage68`, `coverage95`: fractions with `|standardised| ≤ 1` and `≤ 1.959964` (the
//!   central 68.27 % and 95 % intervals; identical in original units since the transforms are
//!   monotone);
//! * `rmse = sqrt(mean (y_i − mean_i)²)` and `q2 = 1 − Σ(y_i − mean_i)² / Σ(y_i − ȳ)²` in original
//!   units, and `z_rmse`, `z_q2` in transformed space.

use serde::{Deserialize, Serialize};

use crate::surrogate::Surrogate;

/// LOO diagnostics of one output.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct OutputLoo {
    /// Output name.
    pub name: String,
    /// Ids of this output's training points.
    pub ids: Vec<String>,
    /// Observed values, original units.
    pub actual: Vec<f64>,
    /// LOO predictive means, original units.
    pub mean: Vec<f64>,
    /// LOO predictive sds, original units.
    pub sd: Vec<f64>,
    /// Standardised residuals (transformed space).
    pub standardised: Vec<f64>,
    /// LOO predictive means, transformed space.
    pub z_mean: Vec<f64>,
    /// LOO predictive sds, transformed space.
    pub z_sd: Vec<f64>,
    /// RMSE, original units.
    pub rmse: f64,
    /// Q², original units.
    pub q2: f64,
    /// RMSE, transformed space.
    pub z_rmse: f64,
    /// Q², transformed space.
    pub z_q2: f64,
    /// Fraction inside the central 68.27 % interval.
    pub coverage68: f64,
    /// Fraction inside the central 95 % interval.
    pub coverage95: f64,
}

/// LOO diagnostics of all outputs.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LooReport {
    /// Per output.
    pub outputs: Vec<OutputLoo>,
}

/// 97.5 % standard normal quantile.
pub const Z95: f64 = 1.959_963_984_540_054;

fn rmse_q2(actual: &[f64], pred: &[f64]) -> (f64, f64) {
    let n = actual.len() as f64;
    let mean = actual.iter().sum::<f64>() / n;
    let sse: f64 = actual.iter().zip(pred).map(|(a, p)| (a - p).powi(2)).sum();
    let sst: f64 = actual.iter().map(|a| (a - mean).powi(2)).sum();
    ((sse / n).sqrt(), 1.0 - sse / sst)
}

pub(crate) fn loo(s: &Surrogate) -> LooReport {
    let file = s.model_file();
    let mut outputs = Vec::with_capacity(s.n_outputs());
    for o in 0..s.n_outputs() {
        let gp = s.gp(o);
        let sc = s.output_scalers()[o];
        let (ms, vs) = gp.loo();
        let n = ms.len();
        let actual = file.training.y[o].clone();
        let mut mean = Vec::with_capacity(n);
        let mut sd = Vec::with_capacity(n);
        let mut z_mean = Vec::with_capacity(n);
        let mut z_sd = Vec::with_capacity(n);
        let mut standardised = Vec::with_capacity(n);
        let mut z_actual = Vec::with_capacity(n);
        for i in 0..n {
            let zm = sc.mean + sc.sd * ms[i];
            let zv = sc.sd * sc.sd * vs[i];
            let (m, v) = sc.transform.moments(zm, zv);
            let z = sc
                .transform
                .forward(actual[i])
                .expect("training values are in the transform domain");
            mean.push(m);
            sd.push(v.sqrt());
            z_mean.push(zm);
            z_sd.push(zv.sqrt());
            standardised.push((z - zm) / zv.sqrt());
            z_actual.push(z);
        }
        let (rmse, q2) = rmse_q2(&actual, &mean);
        let (z_rmse, z_q2) = rmse_q2(&z_actual, &z_mean);
        let cov = |k: f64| standardised.iter().filter(|r| r.abs() <= k).count() as f64 / n as f64;
        outputs.push(OutputLoo {
            name: s.output_names()[o].clone(),
            ids: s.output_training_ids(o),
            actual,
            coverage68: cov(1.0),
            coverage95: cov(Z95),
            mean,
            sd,
            standardised,
            z_mean,
            z_sd,
            rmse,
            q2,
            z_rmse,
            z_q2,
        });
    }
    LooReport { outputs }
}
