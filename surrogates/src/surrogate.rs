//! The multi-output surrogate: training, prediction, gradients, persistence.

use std::path::Path;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::error::SurrogateError;
use crate::fit::{self, FitSettings, OutputFit};
use crate::gp::{self, GpData, GpModel, GpScratch, Hyperparameters};
use crate::kernel::{KernelKind, MeanKind};
use crate::model_file::{
    FORMAT_NAME, FORMAT_VERSION, InputRecord, ModelFile, OutputRecord, Provenance, TrainingRecord,
};
use crate::table::{FailedRun, MergedDuplicate, MissingOutput, TrainingTable};
use crate::transform::{
    InputScaler, InputTransform, OutputScaler, OutputTransform, normal_quantile,
};

/// Training options.
#[derive(Clone, Debug)]
pub struct TrainOptions {
    /// Kernel (default Matérn 5/2).
    pub kernel: KernelKind,
    /// Mean function (default constant).
    pub mean: MeanKind,
    /// Seed of the multi-start design (recorded in the provenance).
    pub seed: u64,
    /// Optimiser starts per output (default 16).
    pub n_starts: usize,
    /// One per input column, same order as the spec; empty = all [`InputTransform::Linear`].
    pub input_transforms: Vec<InputTransform>,
    /// One per output column; empty = all [`OutputTransform::Identity`].
    pub output_transforms: Vec<OutputTransform>,
    /// One per input (may be empty strings); empty vector = no units.
    pub input_units: Vec<String>,
    /// One per output; empty vector = no units.
    pub output_units: Vec<String>,
    /// Provenance stored in the model file.
    pub provenance: Provenance,
    /// L-BFGS iteration limit per start (default 200), see [`crate::fit::fit_all`].
    pub max_iters: u64,
    /// Iterations of the screening phase run by every start (default 15).
    pub screen_iters: u64,
    /// Best unconverged starts polished after screening (default 3).
    pub n_polish: usize,
}

impl Default for TrainOptions {
    fn default() -> Self {
        TrainOptions {
            kernel: KernelKind::Matern52,
            mean: MeanKind::Constant,
            seed: 0,
            n_starts: 16,
            input_transforms: Vec::new(),
            output_transforms: Vec::new(),
            input_units: Vec::new(),
            output_units: Vec::new(),
            provenance: Provenance::default(),
            max_iters: 200,
            screen_iters: 15,
            n_polish: 3,
        }
    }
}

/// Prediction of one output at one point.
///
/// `mean` and `variance` are the moments of the back-transformed predictive distribution in
/// original units (see [`crate::transform`] for the lognormal formulas); `z_*` are the Gaussian
/// predictive moments in transformed space. `variance` is the latent (noise-free) variance,
/// including the uncertainty of the GLS mean coefficients; use [`Prediction::with_noise`] to add
/// the fitted noise variance.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Prediction {
    /// Predictive mean, original units.
    pub mean: f64,
    /// Predictive variance, original units.
    pub variance: f64,
    /// Predictive median, original units (`g⁻¹(z_mean)`).
    pub median: f64,
    /// Mean in transformed space.
    pub z_mean: f64,
    /// Variance in transformed space.
    pub z_variance: f64,
    /// Fitted noise variance in transformed space (not included in `variance`).
    pub z_noise_variance: f64,
    /// The output transform.
    pub transform: OutputTransform,
}

impl Prediction {
    /// Build from the transformed-space Gaussian.
    pub fn from_transformed(
        transform: OutputTransform,
        z_mean: f64,
        z_variance: f64,
        z_noise_variance: f64,
    ) -> Self {
        let (mean, variance) = transform.moments(z_mean, z_variance);
        Prediction {
            mean,
            variance,
            median: transform.inverse(z_mean),
            z_mean,
            z_variance,
            z_noise_variance,
            transform,
        }
    }
    /// Predictive standard deviation, original units.
    pub fn sd(&self) -> f64 {
        self.variance.sqrt()
    }
    /// The `p` quantile in original units: `g⁻¹(z_mean + √z_variance Φ⁻¹(p))` (exact for the
    /// monotone transforms).
    pub fn quantile(&self, p: f64) -> f64 {
        self.transform
            .inverse(self.z_mean + self.z_variance.sqrt() * normal_quantile(p))
    }
    /// Central interval with probability `level` (e.g. 0.95), original units.
    pub fn interval(&self, level: f64) -> (f64, f64) {
        let a = 0.5 * (1.0 - level);
        (self.quantile(a), self.quantile(1.0 - a))
    }
    /// The predictive distribution of a new *observation*: the fitted noise variance added in
    /// transformed space.
    pub fn with_noise(&self) -> Prediction {
        Prediction::from_transformed(
            self.transform,
            self.z_mean,
            self.z_variance + self.z_noise_variance,
            self.z_noise_variance,
        )
    }
}

/// A prediction with gradients with respect to the original inputs.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PredictionGradient {
    /// The prediction.
    pub prediction: Prediction,
    /// ∂ mean / ∂ x (back-transformed mean, original units).
    pub mean: Vec<f64>,
    /// ∂ variance / ∂ x (back-transformed variance).
    pub variance: Vec<f64>,
    /// ∂ z_mean / ∂ x (transformed-space mean).
    pub z_mean: Vec<f64>,
    /// ∂ z_variance / ∂ x.
    pub z_variance: Vec<f64>,
}

/// Fit summary of one output.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct OutputFitReport {
    /// Output name.
    pub name: String,
    /// Training points of this output (the points that have a value of it).
    pub n_train: usize,
    /// Lengthscales in unit-cube units, one per input.
    pub lengthscales: Vec<f64>,
    /// Signal variance (standardised units).
    pub signal_variance: f64,
    /// Fitted noise variance (standardised units).
    pub noise_variance: f64,
    /// Fitted noise variance in transformed (unstandardised) units.
    pub noise_variance_transformed: f64,
    /// Jitter (absolute, standardised units).
    pub jitter: f64,
    /// Jitter relative to the mean diagonal of K.
    pub jitter_relative: f64,
    /// Log marginal likelihood at the optimum (standardised space).
    pub log_marginal_likelihood: f64,
    /// Log posterior (log marginal likelihood + log priors, up to the priors' constants) at the optimum.
    pub log_posterior: f64,
    /// GLS mean coefficients (standardised units).
    pub mean_coefficients: Vec<f64>,
    /// Number of optimiser starts.
    pub n_starts: usize,
    /// Starts for which L-BFGS reported convergence.
    pub n_converged: usize,
    /// Index of the best start.
    pub best_start: usize,
    /// Final objective (negative log posterior) of every start (∞ if it failed).
    pub start_objectives: Vec<f64>,
    /// Total objective evaluations.
    pub evaluations: usize,
    /// Warnings: hyperparameters at bounds, failed starts, jitter escalation.
    pub warnings: Vec<String>,
}

/// Fit summary.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FitReport {
    /// Per output.
    pub outputs: Vec<OutputFitReport>,
    /// Training points used (the union over outputs; each output's own count is
    /// [`OutputFitReport::n_train`]).
    pub n_train: usize,
    /// Failed runs excluded from every output.
    pub failed_runs: Vec<FailedRun>,
    /// Per output, the runs lacking it (excluded from that output only).
    pub missing_outputs: Vec<MissingOutput>,
    /// Duplicates merged.
    pub merged_duplicates: Vec<MergedDuplicate>,
}

/// Reusable buffers for [`Surrogate::predict_into`].
#[derive(Clone, Debug)]
pub struct PredictScratch {
    u: Vec<f64>,
    gp: GpScratch,
}

/// A trained multi-output GP surrogate (one independent GP per output).
#[derive(Clone, Debug)]
pub struct Surrogate {
    file: ModelFile,
    inputs: Vec<InputScaler>,
    outputs: Vec<OutputScaler>,
    gps: Vec<GpModel>,
    input_names: Vec<String>,
    output_names: Vec<String>,
}

fn bad_model(path: &Path, message: impl Into<String>) -> SurrogateError {
    SurrogateError::ModelFile {
        path: path.to_path_buf(),
        message: message.into(),
    }
}

/// Standardised GP data of output `o` from a model file (shared by training and loading).
fn gp_data(
    file: &ModelFile,
    inputs: &[InputScaler],
    outputs: &[OutputScaler],
    o: usize,
    path: &Path,
) -> Result<GpData, SurrogateError> {
    let t = &file.training;
    let points = &t.output_points[o];
    let n = points.len();
    let d = inputs.len();
    let mut u = Vec::with_capacity(n * d);
    for &i in points {
        let row = &t.x[i];
        for j in 0..d {
            let v = inputs[j].to_unit(row[j]).ok_or_else(|| {
                bad_model(
                    path,
                    format!(
                        "training point {} outside the domain of input '{}'",
                        t.ids[i], file.inputs[j].name
                    ),
                )
            })?;
            u.push(v);
        }
    }
    let sc = outputs[o];
    let mut y = Vec::with_capacity(n);
    for (&i, &v) in points.iter().zip(&t.y[o]) {
        y.push(sc.standardise(v).ok_or_else(|| {
            bad_model(
                path,
                format!(
                    "training point {} outside the domain of output '{}'",
                    t.ids[i], file.outputs[o].name
                ),
            )
        })?);
    }
    let known_noise = match &t.y_sd[o] {
        Some(sd) => t.y[o]
            .iter()
            .zip(sd)
            .map(|(&yv, &s)| sc.known_variance(yv, s))
            .collect(),
        None => vec![0.0; n],
    };
    Ok(GpData {
        n,
        d,
        u,
        y,
        known_noise,
    })
}

impl Surrogate {
    /// Train one GP per output, each on its own training points
    /// ([`TrainingTable::output_points`]); the unit-cube scaling and the training range of the
    /// inputs ([`Surrogate::input_bounds`]) come from all points (the union over outputs).
    /// Checks the transform domains (typed errors naming row and column), standardises, fits
    /// hyperparameters (multi-start L-BFGS, see [`crate::fit`]) in parallel over outputs ×
    /// starts, and builds the final model through the same path as [`Surrogate::load`].
    pub fn train(
        table: &TrainingTable,
        opts: &TrainOptions,
    ) -> Result<(Surrogate, FitReport), SurrogateError> {
        let in_names = table.input_names().to_vec();
        let out_names = table.output_names().to_vec();
        let (d, m) = (in_names.len(), out_names.len());
        let n = table.n_used();
        let check_len = |what: &str, got: usize, want: usize| -> Result<(), SurrogateError> {
            if got != 0 && got != want {
                return Err(SurrogateError::InvalidOptions(format!(
                    "{got} {what} given for {want} columns"
                )));
            }
            Ok(())
        };
        check_len("input transforms", opts.input_transforms.len(), d)?;
        check_len("output transforms", opts.output_transforms.len(), m)?;
        check_len("input units", opts.input_units.len(), d)?;
        check_len("output units", opts.output_units.len(), m)?;
        if opts.n_starts == 0 {
            return Err(SurrogateError::InvalidOptions(
                "n_starts must be at least 1".into(),
            ));
        }
        let in_tf = |j: usize| opts.input_transforms.get(j).copied().unwrap_or_default();
        let out_tf = |o: usize| opts.output_transforms.get(o).copied().unwrap_or_default();
        let unit = |v: &[String], k: usize| v.get(k).cloned().unwrap_or_default();
        let (x, points, y, y_sd) = table.parts();
        let first_row = |i: usize| table.source_rows()[i][0];

        let mut input_records = Vec::with_capacity(d);
        for j in 0..d {
            let tf = in_tf(j);
            let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
            let (mut mn, mut mx) = (f64::INFINITY, f64::NEG_INFINITY);
            for i in 0..n {
                let v = x[i][j];
                let t = tf
                    .forward(v)
                    .ok_or_else(|| SurrogateError::NonPositiveUnderLog {
                        row: first_row(i),
                        id: table.ids()[i].clone(),
                        column: in_names[j].clone(),
                        value: v,
                        offset: match tf {
                            InputTransform::Log10 { offset } => offset,
                            InputTransform::Linear => 0.0,
                        },
                    })?;
                lo = lo.min(t);
                hi = hi.max(t);
                mn = mn.min(v);
                mx = mx.max(v);
            }
            if !(hi > lo) || !(hi - lo).is_finite() {
                return Err(SurrogateError::ConstantInput {
                    column: in_names[j].clone(),
                    value: mn,
                    n_used: n,
                });
            }
            input_records.push(InputRecord {
                name: in_names[j].clone(),
                unit: unit(&opts.input_units, j),
                transform: tf,
                lo,
                hi,
                train_min: mn,
                train_max: mx,
            });
        }
        let mut output_records = Vec::with_capacity(m);
        for o in 0..m {
            let tf = out_tf(o);
            let n_o = points[o].len();
            let mut z = Vec::with_capacity(n_o);
            for (&i, &v) in points[o].iter().zip(&y[o]) {
                z.push(
                    tf.forward(v)
                        .ok_or_else(|| SurrogateError::OutputOutOfDomain {
                            row: first_row(i),
                            id: table.ids()[i].clone(),
                            column: out_names[o].clone(),
                            value: v,
                            transform: tf.name(),
                            requirement: tf.requirement(),
                        })?,
                );
            }
            let mean = z.iter().sum::<f64>() / n_o as f64;
            let sd =
                (z.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n_o as f64 - 1.0)).sqrt();
            if !(sd > 0.0) || !sd.is_finite() {
                return Err(SurrogateError::ConstantOutput {
                    column: out_names[o].clone(),
                    n_used: n_o,
                });
            }
            output_records.push(OutputRecord {
                name: out_names[o].clone(),
                unit: unit(&opts.output_units, o),
                transform: tf,
                mean,
                sd,
                hyperparameters: Hyperparameters {
                    lengthscales: vec![0.5; d],
                    signal_variance: 1.0,
                    noise_variance: 1e-4,
                },
                jitter: 0.0,
                log_marginal_likelihood: f64::NAN,
                mean_coefficients: Vec::new(),
            });
        }
        let mut provenance = opts.provenance.clone();
        provenance.seed = opts.seed;
        let mut file = ModelFile {
            format: FORMAT_NAME.to_string(),
            format_version: FORMAT_VERSION,
            kernel: opts.kernel,
            mean: opts.mean,
            inputs: input_records,
            outputs: output_records,
            training: TrainingRecord {
                ids: table.ids().to_vec(),
                x: x.to_vec(),
                output_points: points.to_vec(),
                y: y.to_vec(),
                y_sd: y_sd.to_vec(),
                failed_runs: table.failed_runs().to_vec(),
                missing_outputs: table.missing_outputs().to_vec(),
                merged_duplicates: table.merged_duplicates().to_vec(),
            },
            provenance,
        };
        let (in_sc, out_sc) = scalers(&file);
        let here = Path::new("<training>");
        let datas: Vec<GpData> = (0..m)
            .map(|o| gp_data(&file, &in_sc, &out_sc, o, here))
            .collect::<Result<_, _>>()?;

        let settings = FitSettings {
            kernel: opts.kernel,
            mean: opts.mean,
            n_starts: opts.n_starts,
            seed: opts.seed,
            max_iters: opts.max_iters,
            screen_iters: opts.screen_iters,
            n_polish: opts.n_polish,
        };
        let fits = fit_outputs(&datas, &settings, &out_names, &in_names)?;

        let mut reports = Vec::with_capacity(m);
        for (o, (fit, data)) in fits.into_iter().zip(datas).enumerate() {
            let md = gp::mean_diag(&data, &fit.hyper);
            let model = gp::assemble_escalating(data, opts.kernel, opts.mean, fit.hyper.clone())
                .map_err(|e| SurrogateError::NotPositiveDefinite {
                    output: out_names[o].clone(),
                    jitter: e.jitter,
                    relative: e.jitter / e.mean_diag,
                })?;
            let rec = &mut file.outputs[o];
            rec.hyperparameters = fit.hyper.clone();
            rec.jitter = model.jitter();
            rec.log_marginal_likelihood = model.log_marginal_likelihood();
            rec.mean_coefficients = model.mean_coefficients().to_vec();
            let mut warnings = fit.warnings.clone();
            let rel = model.jitter() / md;
            if rel > 1.5 * gp::JITTER_START_REL {
                warnings.push(format!(
                    "jitter escalated to {:.1e} relative to the mean diagonal (ill-conditioned covariance)",
                    rel
                ));
            }
            reports.push(OutputFitReport {
                name: out_names[o].clone(),
                n_train: points[o].len(),
                lengthscales: fit.hyper.lengthscales.clone(),
                signal_variance: fit.hyper.signal_variance,
                noise_variance: fit.hyper.noise_variance,
                noise_variance_transformed: fit.hyper.noise_variance * rec.sd * rec.sd,
                jitter: model.jitter(),
                jitter_relative: rel,
                log_marginal_likelihood: model.log_marginal_likelihood(),
                log_posterior: fit.log_posterior,
                mean_coefficients: model.mean_coefficients().to_vec(),
                n_starts: fit.starts.len(),
                n_converged: fit.starts.iter().filter(|s| s.converged).count(),
                best_start: fit.best_start,
                start_objectives: fit.starts.iter().map(|s| s.objective).collect(),
                evaluations: fit.starts.iter().map(|s| s.evaluations).sum(),
                warnings,
            });
        }
        let surrogate = Surrogate::from_model_file(file, here)?;
        let report = FitReport {
            outputs: reports,
            n_train: n,
            failed_runs: table.failed_runs().to_vec(),
            missing_outputs: table.missing_outputs().to_vec(),
            merged_duplicates: table.merged_duplicates().to_vec(),
        };
        Ok((surrogate, report))
    }

    /// Rebuild a surrogate from a model file (validates shapes and values). `path` is used in
    /// messages only.
    pub fn from_model_file(file: ModelFile, path: &Path) -> Result<Surrogate, SurrogateError> {
        let d = file.inputs.len();
        let m = file.outputs.len();
        let t = &file.training;
        let n = t.x.len();
        if d == 0 || m == 0 {
            return Err(bad_model(path, "no inputs or no outputs"));
        }
        if t.ids.len() != n || t.y.len() != m || t.y_sd.len() != m || t.output_points.len() != m {
            return Err(bad_model(path, "training data sizes are inconsistent"));
        }
        if n < d + 2 {
            return Err(bad_model(
                path,
                format!("{n} training points for {d} inputs"),
            ));
        }
        if t.x
            .iter()
            .any(|r| r.len() != d || r.iter().any(|v| !v.is_finite()))
        {
            return Err(bad_model(
                path,
                "training inputs have the wrong length or non-finite values",
            ));
        }
        for o in 0..m {
            let pts = &t.output_points[o];
            let n_o = pts.len();
            if n_o < d + 2 || pts.windows(2).any(|w| w[0] >= w[1]) || pts.iter().any(|&i| i >= n) {
                return Err(bad_model(
                    path,
                    format!(
                        "training points of output {o} are invalid ({n_o} points, \
                         need at least {} increasing indices below {n})",
                        d + 2
                    ),
                ));
            }
            if t.y[o].len() != n_o || t.y[o].iter().any(|v| !v.is_finite()) {
                return Err(bad_model(
                    path,
                    format!("training values of output {o} are invalid"),
                ));
            }
            if let Some(sd) = &t.y_sd[o]
                && (sd.len() != n_o || sd.iter().any(|v| !v.is_finite() || *v < 0.0))
            {
                return Err(bad_model(
                    path,
                    format!("known sds of output {o} are invalid"),
                ));
            }
            let r = &file.outputs[o];
            let h = &r.hyperparameters;
            if !(r.sd > 0.0)
                || !r.mean.is_finite()
                || h.lengthscales.len() != d
                || h.lengthscales.iter().any(|l| !(*l > 0.0) || !l.is_finite())
                || !(h.signal_variance > 0.0)
                || !(h.noise_variance >= 0.0)
                || !(r.jitter >= 0.0)
            {
                return Err(bad_model(
                    path,
                    format!("parameters of output '{}' are invalid", r.name),
                ));
            }
        }
        for r in &file.inputs {
            if !(r.hi > r.lo) || !r.lo.is_finite() || !r.hi.is_finite() {
                return Err(bad_model(
                    path,
                    format!("unit-cube bounds of input '{}' are invalid", r.name),
                ));
            }
        }
        let (inputs, outputs) = scalers(&file);
        let mut gps = Vec::with_capacity(m);
        for o in 0..m {
            let data = gp_data(&file, &inputs, &outputs, o, path)?;
            let r = &file.outputs[o];
            let model = GpModel::assemble(
                data,
                file.kernel,
                file.mean,
                r.hyperparameters.clone(),
                r.jitter,
            )
            .map_err(|e| SurrogateError::NotPositiveDefinite {
                output: r.name.clone(),
                jitter: e.jitter,
                relative: e.jitter / e.mean_diag,
            })?;
            gps.push(model);
        }
        Ok(Surrogate {
            input_names: file.inputs.iter().map(|r| r.name.clone()).collect(),
            output_names: file.outputs.iter().map(|r| r.name.clone()).collect(),
            file,
            inputs,
            outputs,
            gps,
        })
    }

    /// Input names.
    pub fn input_names(&self) -> &[String] {
        &self.input_names
    }
    /// Output names.
    pub fn output_names(&self) -> &[String] {
        &self.output_names
    }
    /// Number of inputs.
    pub fn n_inputs(&self) -> usize {
        self.inputs.len()
    }
    /// Number of outputs.
    pub fn n_outputs(&self) -> usize {
        self.outputs.len()
    }
    /// Training min/max per input, original units, over all training points (the union over
    /// outputs).
    pub fn input_bounds(&self) -> Vec<(f64, f64)> {
        self.file
            .inputs
            .iter()
            .map(|r| (r.train_min, r.train_max))
            .collect()
    }
    /// Input units.
    pub fn input_units(&self) -> Vec<&str> {
        self.file.inputs.iter().map(|r| r.unit.as_str()).collect()
    }
    /// Output units.
    pub fn output_units(&self) -> Vec<&str> {
        self.file.outputs.iter().map(|r| r.unit.as_str()).collect()
    }
    /// Input transforms.
    pub fn input_transforms(&self) -> Vec<InputTransform> {
        self.file.inputs.iter().map(|r| r.transform).collect()
    }
    /// Output transforms.
    pub fn output_transforms(&self) -> Vec<OutputTransform> {
        self.file.outputs.iter().map(|r| r.transform).collect()
    }
    /// Kernel.
    pub fn kernel(&self) -> KernelKind {
        self.file.kernel
    }
    /// Mean function.
    pub fn mean_kind(&self) -> MeanKind {
        self.file.mean
    }
    /// Hyperparameters of output `o`.
    pub fn hyperparameters(&self, o: usize) -> &Hyperparameters {
        &self.file.outputs[o].hyperparameters
    }
    /// The underlying GP of output `o` (standardised space).
    pub fn gp(&self, o: usize) -> &GpModel {
        &self.gps[o]
    }
    /// Input scalers.
    pub fn input_scalers(&self) -> &[InputScaler] {
        &self.inputs
    }
    /// Output scalers.
    pub fn output_scalers(&self) -> &[OutputScaler] {
        &self.outputs
    }
    /// The serialisable model.
    pub fn model_file(&self) -> &ModelFile {
        &self.file
    }
    /// Provenance.
    pub fn provenance(&self) -> &Provenance {
        &self.file.provenance
    }
    /// Number of training points (the union over outputs).
    pub fn n_train(&self) -> usize {
        self.file.training.x.len()
    }
    /// Training ids (the union over outputs).
    pub fn training_ids(&self) -> &[String] {
        &self.file.training.ids
    }
    /// Training points of output `o`: indices into [`Surrogate::training_ids`] and the training
    /// inputs.
    pub fn output_points(&self, o: usize) -> &[usize] {
        &self.file.training.output_points[o]
    }
    /// Ids of the training points of output `o`.
    pub fn output_training_ids(&self, o: usize) -> Vec<String> {
        let t = &self.file.training;
        t.output_points[o]
            .iter()
            .map(|&i| t.ids[i].clone())
            .collect()
    }

    /// A scratch for [`Surrogate::predict_into`].
    pub fn scratch(&self) -> PredictScratch {
        // Sized for the output with the most points; the others use a prefix.
        let n = self
            .file
            .training
            .output_points
            .iter()
            .map(Vec::len)
            .max()
            .unwrap_or(0);
        let d = self.n_inputs();
        PredictScratch {
            u: vec![0.0; d],
            gp: GpScratch::new(n, d, self.file.mean.n_basis(d)),
        }
    }

    fn to_unit(&self, x: &[f64], u: &mut [f64]) -> Result<(), SurrogateError> {
        if x.len() != self.inputs.len() {
            return Err(SurrogateError::DimensionMismatch {
                expected: self.inputs.len(),
                got: x.len(),
            });
        }
        for (j, (&v, sc)) in x.iter().zip(&self.inputs).enumerate() {
            if !v.is_finite() {
                return Err(SurrogateError::InvalidPredictionInput {
                    column: self.input_names[j].clone(),
                    value: v,
                    reason: "not finite".into(),
                });
            }
            u[j] = sc
                .to_unit(v)
                .ok_or_else(|| SurrogateError::InvalidPredictionInput {
                    column: self.input_names[j].clone(),
                    value: v,
                    reason: "x + offset <= 0 under the log10 transform".into(),
                })?;
        }
        Ok(())
    }

    /// Predict all outputs at `x` into `out` without allocating (the hot path: one kernel
    /// vector and one triangular solve per output). `out` must hold at least
    /// [`Surrogate::n_outputs`] elements; `scratch` comes from [`Surrogate::scratch`] (a scratch
    /// of another model is resized on first use).
    pub fn predict_into(
        &self,
        x: &[f64],
        scratch: &mut PredictScratch,
        out: &mut [Prediction],
    ) -> Result<(), SurrogateError> {
        assert!(
            out.len() >= self.n_outputs(),
            "predict_into: output slice holds {} predictions, the model has {} outputs",
            out.len(),
            self.n_outputs()
        );
        if scratch.u.len() < self.n_inputs() {
            scratch.u.resize(self.n_inputs(), 0.0);
        }
        self.to_unit(x, &mut scratch.u)?;
        for (o, gp) in self.gps.iter().enumerate() {
            let (ms, vs) = gp.predict(&scratch.u, &mut scratch.gp);
            out[o] = self.to_prediction(o, ms, vs);
        }
        Ok(())
    }

    #[inline]
    fn to_prediction(&self, o: usize, ms: f64, vs: f64) -> Prediction {
        let sc = &self.outputs[o];
        let sd2 = sc.sd * sc.sd;
        Prediction::from_transformed(
            sc.transform,
            sc.mean + sc.sd * ms,
            sd2 * vs,
            sd2 * self.file.outputs[o].hyperparameters.noise_variance,
        )
    }

    /// Predict all outputs at one point (original units).
    pub fn predict(&self, x: &[f64]) -> Result<Vec<Prediction>, SurrogateError> {
        let mut s = self.scratch();
        let mut out = vec![
            Prediction::from_transformed(OutputTransform::Identity, 0.0, 0.0, 0.0);
            self.n_outputs()
        ];
        self.predict_into(x, &mut s, &mut out)?;
        Ok(out)
    }

    /// Predict many points in parallel (rayon); bitwise identical to one-at-a-time prediction.
    pub fn predict_batch(&self, xs: &[Vec<f64>]) -> Result<Vec<Vec<Prediction>>, SurrogateError> {
        xs.par_iter()
            .map_init(
                || self.scratch(),
                |s, x| {
                    let mut out =
                        vec![
                            Prediction::from_transformed(OutputTransform::Identity, 0.0, 0.0, 0.0);
                            self.n_outputs()
                        ];
                    self.predict_into(x, s, &mut out).map(|_| out)
                },
            )
            .collect()
    }

    /// Predictions with the gradient of the (back-transformed) mean with respect to the original
    /// inputs.
    pub fn predict_with_gradient(
        &self,
        x: &[f64],
    ) -> Result<Vec<(Prediction, Vec<f64>)>, SurrogateError> {
        Ok(self
            .predict_with_gradients(x)?
            .into_iter()
            .map(|g| (g.prediction, g.mean))
            .collect())
    }

    /// Predictions with gradients of the mean and variance in original and transformed space,
    /// with respect to the original inputs (chain rule through the input transform, the
    /// standardisation and the output back-transform; see
    /// [`OutputTransform::moment_gradients`]).
    pub fn predict_with_gradients(
        &self,
        x: &[f64],
    ) -> Result<Vec<PredictionGradient>, SurrogateError> {
        let d = self.n_inputs();
        let mut s = self.scratch();
        self.to_unit(x, &mut s.u)?;
        let du: Vec<f64> = x
            .iter()
            .zip(&self.inputs)
            .map(|(&v, sc)| sc.du_dx(v))
            .collect();
        let mut dm = vec![0.0; d];
        let mut dv = vec![0.0; d];
        let mut res = Vec::with_capacity(self.n_outputs());
        for (o, gp) in self.gps.iter().enumerate() {
            let (ms, vs) = gp.predict_with_gradient(&s.u, &mut s.gp, &mut dm, &mut dv);
            let pred = self.to_prediction(o, ms, vs);
            let sc = &self.outputs[o];
            let zm: Vec<f64> = (0..d).map(|j| sc.sd * dm[j] * du[j]).collect();
            let zv: Vec<f64> = (0..d).map(|j| sc.sd * sc.sd * dv[j] * du[j]).collect();
            let (mut gm, mut gv) = (vec![0.0; d], vec![0.0; d]);
            for j in 0..d {
                let (a, b) =
                    sc.transform
                        .moment_gradients(pred.z_mean, pred.z_variance, zm[j], zv[j]);
                gm[j] = a;
                gv[j] = b;
            }
            res.push(PredictionGradient {
                prediction: pred,
                mean: gm,
                variance: gv,
                z_mean: zm,
                z_variance: zv,
            });
        }
        Ok(res)
    }

    /// Closed-form leave-one-out diagnostics (see [`crate::loo`]).
    pub fn loo(&self) -> crate::loo::LooReport {
        crate::loo::loo(self)
    }

    /// Save atomically as JSON.
    pub fn save(&self, path: &Path) -> Result<(), SurrogateError> {
        self.file.save(path)
    }

    /// Load a model saved by [`Surrogate::save`].
    pub fn load(path: &Path) -> Result<Surrogate, SurrogateError> {
        let file = ModelFile::load(path)?;
        Surrogate::from_model_file(file, path)
    }
}

fn scalers(file: &ModelFile) -> (Vec<InputScaler>, Vec<OutputScaler>) {
    (
        file.inputs
            .iter()
            .map(|r| InputScaler {
                transform: r.transform,
                lo: r.lo,
                hi: r.hi,
            })
            .collect(),
        file.outputs
            .iter()
            .map(|r| OutputScaler {
                transform: r.transform,
                mean: r.mean,
                sd: r.sd,
            })
            .collect(),
    )
}

fn fit_outputs(
    datas: &[GpData],
    settings: &FitSettings,
    out_names: &[String],
    in_names: &[String],
) -> Result<Vec<OutputFit>, SurrogateError> {
    fit::fit_all(datas, settings, out_names, in_names)
        .into_iter()
        .enumerate()
        .map(|(o, r)| {
            r.map_err(|message| SurrogateError::OptimisationFailed {
                output: out_names[o].clone(),
                n_starts: settings.n_starts,
                message,
            })
        })
        .collect()
}
