//! The observation file (`data/dart.toml`): schema, parsing and validation.
//!
//! Every error names the file, the line and the key at fault. Unknown keys are rejected.

use std::collections::BTreeMap;
use std::fmt;
use std::path::{Path, PathBuf};

use inference::{Likelihood, Prior};
use serde::Deserialize;
use toml::Spanned;

/// An error in an observation file, with the location of the fault.
#[derive(Debug, thiserror::Error)]
pub enum ObsFileError {
    /// The file could not be read.
    #[error("cannot read observation file {path}: {source}")]
    Read {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// TOML syntax, a missing key, a wrong type or an unknown key.
    #[error("{path}: {message}")]
    Parse {
        /// The file.
        path: PathBuf,
        /// The TOML parser's message, which names line, column and key.
        message: String,
    },
    /// A value that parses but makes no sense (sigma ≤ 0, min ≥ max, …).
    #[error("{path}:{line}: key `{key}`: {message}")]
    Invalid {
        /// The file.
        path: PathBuf,
        /// 1-based line of the offending value.
        line: usize,
        /// Dotted key of the offending value.
        key: String,
        /// What is wrong.
        message: String,
    },
}

/// A prior as written in the file.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PriorSpec {
    /// `uniform`, `log-uniform`, `normal` or `truncated-normal`.
    pub prior: Spanned<String>,
    /// Lower bound (uniform, log-uniform, truncated-normal).
    pub min: Option<Spanned<f64>>,
    /// Upper bound (uniform, log-uniform, truncated-normal).
    pub max: Option<Spanned<f64>>,
    /// Mean (normal, truncated-normal).
    pub mean: Option<Spanned<f64>>,
    /// Standard deviation (normal, truncated-normal).
    pub sd: Option<Spanned<f64>>,
    /// Where the prior comes from.
    pub source: Option<String>,
}

/// The `[surrogate]` table.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SurrogateSpec {
    /// Path of the surrogate model, relative to the observation file.
    pub path: String,
}

/// The `[impact]` table: constants of the momentum balance of Cheng et al. 2023 (Eq. 1).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ImpactSpec {
    /// Spacecraft mass m (kg).
    pub spacecraft_mass_kg: Spanned<f64>,
    /// Along-track component of the impact velocity, U_T (m/s, signed along the orbit direction).
    pub u_along_track_m_s: f64,
    /// Along-track component of the ejecta-momentum geometry, (Ê·U)·Ê_T (m/s, signed).
    pub ejecta_geometry_k_m_s: f64,
    /// Impact speed |U| (m/s), for reference.
    pub impact_speed_m_s: Option<f64>,
    /// Where the numbers come from.
    pub source: Option<String>,
}

/// The `[bulk_density]` table: how `bulk_density_kgm3` is derived when the surrogate lacks it.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BulkDensitySpec {
    /// Microporosity of the boulders φ_b (0–1).
    pub boulder_porosity: Spanned<f64>,
    /// Parameter holding the grain density ρg (kg/m³).
    #[serde(default = "default_grain_density_param")]
    pub grain_density_parameter: String,
    /// Parameter holding the matrix porosity φ (0–1).
    #[serde(default = "default_porosity_param")]
    pub porosity_parameter: String,
    /// Parameter holding the boulder volume fraction f_b (0–1).
    #[serde(default = "default_boulder_param")]
    pub boulder_fraction_parameter: String,
    /// Parameter holding the volume V (m³), for `mass_kg`.
    #[serde(default = "default_volume_param")]
    pub volume_parameter: String,
    /// Where the numbers come from.
    pub source: Option<String>,
}

fn default_grain_density_param() -> String {
    "grain_density_kgm3".into()
}
fn default_porosity_param() -> String {
    "porosity".into()
}
fn default_boulder_param() -> String {
    "boulder_fraction".into()
}
fn default_volume_param() -> String {
    "volume_m3".into()
}

/// One `[[observations]]` entry as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObservationSpec {
    /// Name for tables and plots.
    pub name: String,
    /// A surrogate output or a derived quantity.
    pub quantity: Spanned<String>,
    /// `gaussian`, `asymmetric-gaussian`, `lower-bound`, `upper-bound` or `interval`.
    pub likelihood: Spanned<String>,
    /// Observed value (gaussian, asymmetric-gaussian) or bound (lower-bound, upper-bound).
    pub value: Option<Spanned<f64>>,
    /// 1σ (gaussian, bounds: the softness of the bound; interval: softness of its edges, 0 = hard).
    pub sigma: Option<Spanned<f64>>,
    /// 1σ below the value (asymmetric-gaussian).
    pub sigma_lower: Option<Spanned<f64>>,
    /// 1σ above the value (asymmetric-gaussian).
    pub sigma_upper: Option<Spanned<f64>>,
    /// Lower edge (interval).
    pub min: Option<Spanned<f64>>,
    /// Upper edge (interval).
    pub max: Option<Spanned<f64>>,
    /// Extra model-error σ added in quadrature.
    pub model_sigma: Option<Spanned<f64>>,
    /// Citation.
    pub source: Option<String>,
    /// Set to false to keep an entry in the file without using it.
    #[serde(default = "yes")]
    pub enabled: bool,
}

fn yes() -> bool {
    true
}

/// A validated observation.
#[derive(Debug, Clone, PartialEq)]
pub struct Observation {
    /// Name.
    pub name: String,
    /// The quantity it constrains.
    pub quantity: String,
    /// Its likelihood.
    pub likelihood: Likelihood,
    /// Model-error σ (0 when absent).
    pub model_sigma: f64,
    /// Citation.
    pub source: Option<String>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawFile {
    surrogate: SurrogateSpec,
    #[serde(default)]
    parameters: BTreeMap<String, PriorSpec>,
    #[serde(default)]
    nuisance: BTreeMap<String, PriorSpec>,
    impact: Option<ImpactSpec>,
    bulk_density: Option<BulkDensitySpec>,
    #[serde(default)]
    observations: Vec<ObservationSpec>,
    description: Option<String>,
}

/// A validated observation file.
#[derive(Debug, Clone)]
pub struct ObsFile {
    /// Where it was read from.
    pub path: PathBuf,
    /// Its bytes' SHA-256.
    pub sha256: String,
    /// Free text.
    pub description: Option<String>,
    /// Surrogate path resolved against the file's folder.
    pub surrogate_path: PathBuf,
    /// Priors of the surrogate inputs, by name, with the line they were declared on.
    pub parameters: Vec<(String, Prior, usize)>,
    /// Priors of nuisance parameters.
    pub nuisance: Vec<(String, Prior)>,
    /// Momentum-balance constants, if given.
    pub impact: Option<ImpactSpec>,
    /// Bulk-density derivation, if given.
    pub bulk_density: Option<BulkDensitySpec>,
    /// Enabled observations, with the line of their `quantity` key (for later errors).
    pub observations: Vec<(Observation, usize)>,
}

/// Location helper: maps byte offsets to 1-based lines.
struct Locator<'a> {
    path: &'a Path,
    text: &'a str,
}

impl Locator<'_> {
    fn line(&self, offset: usize) -> usize {
        crate::toml_span::line_of(self.text, offset)
    }
    fn invalid<T>(
        &self,
        offset: usize,
        key: &str,
        message: impl fmt::Display,
    ) -> Result<T, ObsFileError> {
        Err(ObsFileError::Invalid {
            path: self.path.to_path_buf(),
            line: self.line(offset),
            key: key.to_string(),
            message: message.to_string(),
        })
    }
    /// A required numeric field, or an error at `at` (the table's anchor) naming the key.
    fn need(
        &self,
        v: &Option<Spanned<f64>>,
        at: usize,
        key: &str,
        why: &str,
    ) -> Result<f64, ObsFileError> {
        match v {
            Some(s) if s.get_ref().is_finite() => Ok(*s.get_ref()),
            Some(s) => self.invalid(s.span().start, key, "must be a finite number"),
            None => self.invalid(at, key, format!("missing (required for {why})")),
        }
    }
    fn positive(
        &self,
        v: &Option<Spanned<f64>>,
        at: usize,
        key: &str,
        why: &str,
    ) -> Result<f64, ObsFileError> {
        let x = self.need(v, at, key, why)?;
        if x <= 0.0 {
            let off = v.as_ref().map_or(at, |s| s.span().start);
            return self.invalid(off, key, format!("must be > 0, got {x}"));
        }
        Ok(x)
    }
    fn unused(&self, v: &Option<Spanned<f64>>, key: &str, kind: &str) -> Result<(), ObsFileError> {
        match v {
            Some(s) => self.invalid(
                s.span().start,
                key,
                format!("not used by `{kind}`; remove it"),
            ),
            None => Ok(()),
        }
    }
}

impl ObsFile {
    /// Reads and validates an observation file.
    pub fn load(path: &Path) -> Result<ObsFile, ObsFileError> {
        let text = std::fs::read_to_string(path).map_err(|source| ObsFileError::Read {
            path: path.to_path_buf(),
            source,
        })?;
        Self::parse(path, &text)
    }

    /// Parses and validates observation-file text; `path` locates errors and relative paths.
    pub fn parse(path: &Path, text: &str) -> Result<ObsFile, ObsFileError> {
        let raw: RawFile = toml::from_str(text).map_err(|e| ObsFileError::Parse {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
        let loc = Locator { path, text };
        let mut parameters = Vec::new();
        for (name, spec) in &raw.parameters {
            let prior = validate_prior(&loc, &format!("parameters.{name}"), spec)?;
            parameters.push((name.clone(), prior, loc.line(spec.prior.span().start)));
        }
        let mut nuisance = Vec::new();
        for (name, spec) in &raw.nuisance {
            if raw.parameters.contains_key(name) {
                return loc.invalid(
                    spec.prior.span().start,
                    &format!("nuisance.{name}"),
                    "also declared under [parameters]",
                );
            }
            nuisance.push((
                name.clone(),
                validate_prior(&loc, &format!("nuisance.{name}"), spec)?,
            ));
        }
        if let Some(imp) = &raw.impact {
            let m = *imp.spacecraft_mass_kg.get_ref();
            if !(m.is_finite() && m > 0.0) {
                return loc.invalid(
                    imp.spacecraft_mass_kg.span().start,
                    "impact.spacecraft_mass_kg",
                    format!("must be > 0, got {m}"),
                );
            }
        }
        if let Some(bd) = &raw.bulk_density {
            let p = *bd.boulder_porosity.get_ref();
            if !(0.0..1.0).contains(&p) {
                return loc.invalid(
                    bd.boulder_porosity.span().start,
                    "bulk_density.boulder_porosity",
                    format!("must be in [0, 1), got {p}"),
                );
            }
        }
        let mut observations = Vec::new();
        let mut names = std::collections::BTreeSet::new();
        for (i, spec) in raw.observations.iter().enumerate() {
            let key = format!("observations[{}]", i + 1);
            if spec.name.trim().is_empty() {
                return loc.invalid(
                    spec.quantity.span().start,
                    &format!("{key}.name"),
                    "must not be empty",
                );
            }
            if !names.insert(spec.name.clone()) {
                return loc.invalid(
                    spec.quantity.span().start,
                    &format!("{key}.name"),
                    format!("duplicate observation name `{}`", spec.name),
                );
            }
            let obs = validate_observation(&loc, &key, spec)?;
            if spec.enabled {
                observations.push((obs, loc.line(spec.quantity.span().start)));
            }
        }
        if observations.is_empty() {
            return loc.invalid(
                text.len(),
                "observations",
                "no enabled [[observations]] entry",
            );
        }
        let base = path.parent().unwrap_or_else(|| Path::new("."));
        Ok(ObsFile {
            path: path.to_path_buf(),
            sha256: crate::provenance::sha256_hex(text.as_bytes()),
            description: raw.description,
            surrogate_path: base.join(&raw.surrogate.path),
            parameters,
            nuisance,
            impact: raw.impact,
            bulk_density: raw.bulk_density,
            observations,
        })
    }

    /// Line on which parameter `name` is declared (for errors found after loading the surrogate).
    pub fn parameter_line(&self, name: &str) -> Option<usize> {
        self.parameters
            .iter()
            .find(|(n, _, _)| n == name)
            .map(|(_, _, l)| *l)
    }
}

fn validate_prior(loc: &Locator, key: &str, s: &PriorSpec) -> Result<Prior, ObsFileError> {
    let at = s.prior.span().start;
    let kind = s.prior.get_ref().as_str();
    let bounds = |loc: &Locator| -> Result<(f64, f64), ObsFileError> {
        let min = loc.need(&s.min, at, &format!("{key}.min"), kind)?;
        let max = loc.need(&s.max, at, &format!("{key}.max"), kind)?;
        if min >= max {
            let off = s.max.as_ref().map_or(at, |m| m.span().start);
            return loc.invalid(
                off,
                &format!("{key}.max"),
                format!("min ({min}) must be < max ({max})"),
            );
        }
        Ok((min, max))
    };
    let prior = match kind {
        "uniform" => {
            loc.unused(&s.mean, &format!("{key}.mean"), kind)?;
            loc.unused(&s.sd, &format!("{key}.sd"), kind)?;
            let (min, max) = bounds(loc)?;
            Prior::Uniform { min, max }
        }
        "log-uniform" => {
            loc.unused(&s.mean, &format!("{key}.mean"), kind)?;
            loc.unused(&s.sd, &format!("{key}.sd"), kind)?;
            let (min, max) = bounds(loc)?;
            if min <= 0.0 {
                let off = s.min.as_ref().map_or(at, |m| m.span().start);
                return loc.invalid(
                    off,
                    &format!("{key}.min"),
                    format!("log-uniform needs min > 0, got {min}"),
                );
            }
            Prior::LogUniform { min, max }
        }
        "normal" => {
            loc.unused(&s.min, &format!("{key}.min"), kind)?;
            loc.unused(&s.max, &format!("{key}.max"), kind)?;
            let mean = loc.need(&s.mean, at, &format!("{key}.mean"), kind)?;
            let sd = loc.positive(&s.sd, at, &format!("{key}.sd"), kind)?;
            Prior::Normal { mean, sd }
        }
        "truncated-normal" => {
            let mean = loc.need(&s.mean, at, &format!("{key}.mean"), kind)?;
            let sd = loc.positive(&s.sd, at, &format!("{key}.sd"), kind)?;
            let (min, max) = bounds(loc)?;
            Prior::TruncatedNormal { mean, sd, min, max }
        }
        other => {
            return loc.invalid(
                at,
                &format!("{key}.prior"),
                format!("unknown prior `{other}` (expected uniform, log-uniform, normal or truncated-normal)"),
            );
        }
    };
    Ok(prior)
}

fn validate_observation(
    loc: &Locator,
    key: &str,
    s: &ObservationSpec,
) -> Result<Observation, ObsFileError> {
    let at = s.likelihood.span().start;
    let kind = s.likelihood.get_ref().as_str();
    let k = |f: &str| format!("{key}.{f}");
    let likelihood = match kind {
        "gaussian" | "lower-bound" | "upper-bound" => {
            for (v, f) in [
                (&s.sigma_lower, "sigma_lower"),
                (&s.sigma_upper, "sigma_upper"),
                (&s.min, "min"),
                (&s.max, "max"),
            ] {
                loc.unused(v, &k(f), kind)?;
            }
            let value = loc.need(&s.value, at, &k("value"), kind)?;
            let sigma = loc.positive(&s.sigma, at, &k("sigma"), kind)?;
            match kind {
                "gaussian" => Likelihood::Gaussian { value, sigma },
                "lower-bound" => Likelihood::LowerBound { value, sigma },
                _ => Likelihood::UpperBound { value, sigma },
            }
        }
        "asymmetric-gaussian" => {
            for (v, f) in [(&s.sigma, "sigma"), (&s.min, "min"), (&s.max, "max")] {
                loc.unused(v, &k(f), kind)?;
            }
            Likelihood::AsymmetricGaussian {
                value: loc.need(&s.value, at, &k("value"), kind)?,
                sigma_lower: loc.positive(&s.sigma_lower, at, &k("sigma_lower"), kind)?,
                sigma_upper: loc.positive(&s.sigma_upper, at, &k("sigma_upper"), kind)?,
            }
        }
        "interval" => {
            for (v, f) in [
                (&s.value, "value"),
                (&s.sigma_lower, "sigma_lower"),
                (&s.sigma_upper, "sigma_upper"),
            ] {
                loc.unused(v, &k(f), kind)?;
            }
            let min = loc.need(&s.min, at, &k("min"), kind)?;
            let max = loc.need(&s.max, at, &k("max"), kind)?;
            if min >= max {
                let off = s.max.as_ref().map_or(at, |m| m.span().start);
                return loc.invalid(off, &k("max"), format!("min ({min}) must be < max ({max})"));
            }
            let sigma = match &s.sigma {
                None => 0.0,
                Some(v) if *v.get_ref() >= 0.0 && v.get_ref().is_finite() => *v.get_ref(),
                Some(v) => {
                    return loc.invalid(
                        v.span().start,
                        &k("sigma"),
                        "must be ≥ 0 (0 = hard edges)",
                    );
                }
            };
            Likelihood::Interval { min, max, sigma }
        }
        other => {
            return loc.invalid(
                at,
                &k("likelihood"),
                format!(
                    "unknown likelihood `{other}` (expected gaussian, asymmetric-gaussian, lower-bound, upper-bound or interval)"
                ),
            );
        }
    };
    let model_sigma = match &s.model_sigma {
        None => 0.0,
        Some(v) if *v.get_ref() >= 0.0 && v.get_ref().is_finite() => *v.get_ref(),
        Some(v) => return loc.invalid(v.span().start, &k("model_sigma"), "must be ≥ 0"),
    };
    Ok(Observation {
        name: s.name.clone(),
        quantity: s.quantity.get_ref().clone(),
        likelihood,
        model_sigma,
        source: s.source.clone(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const GOOD: &str = r#"
[surrogate]
path = "surrogates/x.json"

[parameters.a]
prior = "uniform"
min = 0.0
max = 1.0

[parameters.b]
prior = "log-uniform"
min = 0.1
max = 500.0

[nuisance.v]
prior = "normal"
mean = 10.0
sd = 1.0

[[observations]]
name = "o1"
quantity = "y"
likelihood = "gaussian"
value = 1.0
sigma = 0.5
"#;

    fn parse(t: &str) -> Result<ObsFile, ObsFileError> {
        ObsFile::parse(Path::new("dir/obs.toml"), t)
    }

    #[test]
    fn good_file_parses() {
        let f = parse(GOOD).unwrap();
        assert_eq!(f.surrogate_path, Path::new("dir/surrogates/x.json"));
        assert_eq!(f.parameters.len(), 2);
        assert_eq!(
            f.parameters[1].1,
            Prior::LogUniform {
                min: 0.1,
                max: 500.0
            }
        );
        assert_eq!(f.parameter_line("a"), Some(6));
        assert_eq!(
            f.nuisance[0].1,
            Prior::Normal {
                mean: 10.0,
                sd: 1.0
            }
        );
        assert_eq!(
            f.observations[0].0.likelihood,
            Likelihood::Gaussian {
                value: 1.0,
                sigma: 0.5
            }
        );
    }

    fn invalid(t: &str) -> (usize, String, String) {
        match parse(t).unwrap_err() {
            ObsFileError::Invalid {
                line, key, message, ..
            } => (line, key, message),
            e => panic!("expected Invalid, got {e}"),
        }
    }

    #[test]
    fn sigma_not_positive_names_line_and_key() {
        let (line, key, _) = invalid(&GOOD.replace("sigma = 0.5", "sigma = 0.0"));
        assert_eq!((line, key.as_str()), (25, "observations[1].sigma"));
    }

    #[test]
    fn min_not_below_max() {
        let (line, key, msg) = invalid(&GOOD.replace("max = 1.0", "max = 0.0"));
        assert_eq!((line, key.as_str()), (8, "parameters.a.max"));
        assert!(msg.contains("must be <"), "{msg}");
    }

    #[test]
    fn missing_key_and_unknown_prior() {
        let (_, key, msg) = invalid(&GOOD.replace("sd = 1.0\n", ""));
        assert_eq!(key, "nuisance.v.sd");
        assert!(msg.contains("missing"));
        let (line, key, _) = invalid(&GOOD.replace("\"log-uniform\"", "\"cauchy\""));
        assert_eq!((line, key.as_str()), (11, "parameters.b.prior"));
    }

    #[test]
    fn unknown_key_and_wrong_type_are_parse_errors_with_line() {
        for (bad, line, word) in [
            (
                GOOD.replace("sigma = 0.5", "sigma = 0.5\nsigmaa = 1.0"),
                26,
                "sigmaa",
            ),
            (GOOD.replace("value = 1.0", "value = \"one\""), 24, "value"),
        ] {
            match parse(&bad).unwrap_err() {
                ObsFileError::Parse { message, .. } => {
                    assert!(message.contains(&format!("line {line},")), "{message}");
                    assert!(message.contains(word), "{message}");
                }
                e => panic!("expected Parse, got {e}"),
            }
        }
    }
}
