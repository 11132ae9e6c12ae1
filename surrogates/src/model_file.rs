//! The model file: JSON with everything needed to rebuild the surrogate bit for bit.
//!
//! Contents: format name and version, kernel and mean, inputs (name, unit, transform, unit-cube
//! bounds in transformed space, training range in original units), outputs (name, unit,
//! transform, standardisation, hyperparameters, jitter, and for information the log marginal
//! likelihood and the GLS mean coefficients), the training data (ids, inputs, per output its
//! training points, values and known sds, failed runs, missing outputs and merged duplicates) and
//! the caller's [`Provenance`].
//!
//! # Versions
//! * 2 (written): each output has its own training points, `training.output_points[o]` (indices
//!   into the shared `training.x`); `training.y[o]` and `training.y_sd[o]` hold that output's
//!   values at those points only. `training.missing_outputs` lists the runs lacking each output.
//! * 1 (read): every output used every point. A version-1 file is read as version 2 with all
//!   points for every output and no missing outputs, so it loads and predicts as before (and is
//!   saved as version 2).
//!
//! Loading rebuilds the derived quantities (Cholesky factor, α, β̂) from the stored data,
//! hyperparameters and jitter with [`crate::gp::GpModel::assemble`], the same function that built
//! the in-memory model after fitting; `serde_json`'s `float_roundtrip` feature makes the f64
//! round trip exact, so predictions from a loaded model are bit-identical to the in-memory ones.
//!
//! Unknown format versions are rejected with [`SurrogateError::UnsupportedVersion`] before the
//! rest of the file is interpreted. Saving is atomic: a temporary file in the same directory is
//! written, synced and renamed over the target.

use std::io::{Read, Write};
use std::path::Path;

use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use crate::error::SurrogateError;
use crate::gp::Hyperparameters;
use crate::kernel::{KernelKind, MeanKind};
use crate::table::{FailedRun, MergedDuplicate, MissingOutput};
use crate::transform::{InputTransform, OutputTransform};

/// Value of the `format` field.
pub const FORMAT_NAME: &str = "surrogates-gp";
/// Format version written by this build.
pub const FORMAT_VERSION: u32 = 2;
/// Oldest format version this build reads (see the module docs for the upgrade).
pub const OLDEST_READABLE_VERSION: u32 = 1;

/// Where a model came from; supplied by the caller and stored verbatim (except `seed`, which
/// [`crate::Surrogate::train`] sets to the training seed).
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
pub struct Provenance {
    /// Path of the training table as given.
    pub table_path: String,
    /// SHA-256 (hex) of the training table file.
    pub table_sha256: String,
    /// Version of the tool that trained the model.
    pub tool_version: String,
    /// Git commit of the tool, if known.
    pub git_commit: Option<String>,
    /// Creation time, UTC (ISO 8601).
    pub created_utc: String,
    /// Seed of the hyperparameter multi-start design.
    pub seed: u64,
}

/// One input.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct InputRecord {
    /// Column name.
    pub name: String,
    /// Unit (may be empty).
    pub unit: String,
    /// Transform.
    pub transform: InputTransform,
    /// Unit-cube lower bound (training min of the transformed input).
    pub lo: f64,
    /// Unit-cube upper bound (training max of the transformed input).
    pub hi: f64,
    /// Training minimum, original units.
    pub train_min: f64,
    /// Training maximum, original units.
    pub train_max: f64,
}

/// One output.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct OutputRecord {
    /// Column name.
    pub name: String,
    /// Unit (may be empty).
    pub unit: String,
    /// Transform.
    pub transform: OutputTransform,
    /// Mean of the transformed training outputs.
    pub mean: f64,
    /// Sample sd of the transformed training outputs.
    pub sd: f64,
    /// Kernel hyperparameters (standardised units, unit-cube lengthscales).
    pub hyperparameters: Hyperparameters,
    /// Jitter added to the diagonal (absolute, standardised units).
    pub jitter: f64,
    /// Log marginal likelihood at the hyperparameters (informational).
    pub log_marginal_likelihood: f64,
    /// GLS mean coefficients (informational; recomputed on load).
    pub mean_coefficients: Vec<f64>,
}

/// Training data (after excluding failed runs and merging duplicates).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrainingRecord {
    /// Run ids, one per point.
    pub ids: Vec<String>,
    /// Inputs, one row per point, original units (the union over outputs).
    pub x: Vec<Vec<f64>>,
    /// Per output, its training points: increasing indices into `x` (absent in version 1,
    /// where every output used every point).
    #[serde(default)]
    pub output_points: Vec<Vec<usize>>,
    /// Outputs: one vector per output, its values at `output_points[o]`, original units.
    pub y: Vec<Vec<f64>>,
    /// Known sds per output at `output_points[o]` (original units), if any.
    pub y_sd: Vec<Option<Vec<f64>>>,
    /// Runs excluded from the fit of every output.
    pub failed_runs: Vec<FailedRun>,
    /// Per output, the runs lacking it (absent in version 1).
    #[serde(default)]
    pub missing_outputs: Vec<MissingOutput>,
    /// Duplicate groups merged.
    pub merged_duplicates: Vec<MergedDuplicate>,
}

/// The serialised model.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ModelFile {
    /// Always [`FORMAT_NAME`].
    pub format: String,
    /// Always [`FORMAT_VERSION`] when written by this build.
    pub format_version: u32,
    /// Kernel.
    pub kernel: KernelKind,
    /// Mean function.
    pub mean: MeanKind,
    /// Inputs.
    pub inputs: Vec<InputRecord>,
    /// Outputs.
    pub outputs: Vec<OutputRecord>,
    /// Training data.
    pub training: TrainingRecord,
    /// Provenance.
    pub provenance: Provenance,
}

#[derive(Deserialize)]
struct Header {
    format: Option<String>,
    format_version: Option<serde_json::Value>,
}

impl ModelFile {
    /// Serialise to pretty JSON.
    pub fn to_json(&self) -> Result<String, SurrogateError> {
        Ok(serde_json::to_string_pretty(self)?)
    }

    /// Parse JSON, checking format name and version first. `path` is used in messages.
    pub fn from_json(text: &str, path: &Path) -> Result<ModelFile, SurrogateError> {
        let header: Header = serde_json::from_str(text).map_err(|e| SurrogateError::ModelFile {
            path: path.to_path_buf(),
            message: format!("not a JSON object: {e}"),
        })?;
        match header.format.as_deref() {
            Some(FORMAT_NAME) => {}
            Some(other) => {
                return Err(SurrogateError::ModelFile {
                    path: path.to_path_buf(),
                    message: format!("format is '{other}', expected '{FORMAT_NAME}'"),
                });
            }
            None => {
                return Err(SurrogateError::ModelFile {
                    path: path.to_path_buf(),
                    message: format!("no 'format' field: not a {FORMAT_NAME} model file"),
                });
            }
        }
        let version = match &header.format_version {
            Some(serde_json::Value::Number(v))
                if v.as_u64().is_some_and(|v| {
                    (OLDEST_READABLE_VERSION as u64..=FORMAT_VERSION as u64).contains(&v)
                }) =>
            {
                v.as_u64().unwrap_or_default()
            }
            Some(v) => {
                return Err(SurrogateError::UnsupportedVersion {
                    path: path.to_path_buf(),
                    found: v.to_string(),
                    supported: FORMAT_VERSION,
                });
            }
            None => {
                return Err(SurrogateError::ModelFile {
                    path: path.to_path_buf(),
                    message: "no 'format_version' field".into(),
                });
            }
        };
        let mut file: ModelFile =
            serde_json::from_str(text).map_err(|e| SurrogateError::ModelFile {
                path: path.to_path_buf(),
                message: format!("invalid model: {e}"),
            })?;
        if version == 1 {
            let t = &mut file.training;
            if !t.output_points.is_empty() || !t.missing_outputs.is_empty() {
                return Err(SurrogateError::ModelFile {
                    path: path.to_path_buf(),
                    message: "version 1 file with version 2 fields (output_points)".into(),
                });
            }
            t.output_points = vec![(0..t.x.len()).collect(); t.y.len()];
            t.missing_outputs = file
                .outputs
                .iter()
                .map(|r| MissingOutput {
                    output: r.name.clone(),
                    ids: Vec::new(),
                    rows: Vec::new(),
                })
                .collect();
            file.format_version = FORMAT_VERSION;
        }
        Ok(file)
    }

    /// Write atomically (temporary file + rename).
    pub fn save(&self, path: &Path) -> Result<(), SurrogateError> {
        let text = self.to_json()?;
        write_atomic(path, text.as_bytes())
    }

    /// Read a model file.
    pub fn load(path: &Path) -> Result<ModelFile, SurrogateError> {
        let mut text = String::new();
        std::fs::File::open(path)
            .and_then(|mut f| f.read_to_string(&mut text))
            .map_err(|e| SurrogateError::io(path, e))?;
        Self::from_json(&text, path)
    }
}

/// Write `bytes` to `path` atomically: `<path>.<pid>.tmp` in the same directory, fsync, rename.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), SurrogateError> {
    let file_name = path
        .file_name()
        .ok_or_else(|| SurrogateError::io(path, std::io::Error::other("path has no file name")))?;
    let mut tmp_name = file_name.to_os_string();
    tmp_name.push(format!(".{}.tmp", std::process::id()));
    let tmp = path.with_file_name(tmp_name);
    let result = (|| -> std::io::Result<()> {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        drop(f);
        std::fs::rename(&tmp, path)
    })();
    if let Err(e) = result {
        let _ = std::fs::remove_file(&tmp);
        return Err(SurrogateError::io(path, e));
    }
    Ok(())
}

/// SHA-256 of a file, lowercase hex.
pub fn sha256_file(path: &Path) -> Result<String, SurrogateError> {
    let mut f = std::fs::File::open(path).map_err(|e| SurrogateError::io(path, e))?;
    let mut h = Sha256::new();
    let mut buf = vec![0u8; 1 << 16];
    loop {
        let k = f.read(&mut buf).map_err(|e| SurrogateError::io(path, e))?;
        if k == 0 {
            break;
        }
        h.update(&buf[..k]);
    }
    Ok(h.finalize().iter().map(|b| format!("{b:02x}")).collect())
}
