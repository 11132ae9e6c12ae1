//! The campaign file: base scenario, design, parameter box, outputs (the schema of
//! `ejecta campaign plan`).
//!
//! ```toml
//! base_scenario = "sod.toml"              # relative to the campaign file
//! seed = 42
//! design = "maximin-lhs"                  # or "sobol"; default maximin-lhs
//! runs = 16
//! [parameters.cohesion_pa]                # one table per varied parameter, in design order
//! key = "materials.matrix.cohesion_pa"    # dotted key path in the scenario
//! min = 0.0
//! max = 500.0
//! scale = "log10-offset"                  # linear (default) | log10-offset
//! offset = 1.0
//! [outputs]                               # table column = dotted key path in summary.toml
//! steps = "run.steps"
//! [run]
//! threads_per_run = 1
//! ```
//!
//! Every table rejects unknown keys. Schema errors carry the parser's line and column;
//! semantic errors name the file, the line and the key.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::Deserialize;
use toml::Spanned;

use super::CampaignError;
use super::design::DesignKind;
use super::keypath;

/// Column names of the training table that parameters and outputs may not take.
pub const RESERVED_COLUMNS: &[&str] = &[
    "id",
    "index",
    "seed",
    "status",
    "error",
    "ejecta_version",
    "git_commit",
    "particles",
    "spacing_m",
    "wall_time_s",
];

/// Most runs a campaign may have (run folders are `runs/0000` … `runs/9999`).
pub const MAX_RUNS: usize = 10_000;

/// How a parameter's unit-cube coordinate maps onto its range.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Scale {
    /// Uniform in the value.
    Linear,
    /// Uniform in log10(value + offset): for ranges that start at zero but span decades, such
    /// as cohesion designed in log10(Y0 + 1 Pa).
    Log10Offset {
        /// Added before the logarithm, in the parameter's units; min + offset must be > 0.
        offset: f64,
    },
}

/// One varied parameter.
#[derive(Clone, Debug, PartialEq)]
pub struct Parameter {
    /// Column name in `design.csv` and the training table.
    pub name: String,
    /// Dotted key path in the scenario that receives the value.
    pub key: String,
    /// Lower end of the range.
    pub min: f64,
    /// Upper end of the range (> min).
    pub max: f64,
    /// Design scale.
    pub scale: Scale,
    /// 1-based line of the parameter's `key` in the campaign file, for errors found later
    /// (a key path missing from the base scenario).
    pub line: usize,
}

impl Parameter {
    /// Maps `u` ∈ [0, 1] onto [min, max] with the parameter's scale (clamped, so round-off
    /// never leaves the range).
    pub fn from_unit(&self, u: f64) -> f64 {
        let x = match self.scale {
            Scale::Linear => self.min + u * (self.max - self.min),
            Scale::Log10Offset { offset } => {
                let lo = (self.min + offset).log10();
                let hi = (self.max + offset).log10();
                10f64.powf(lo + u * (hi - lo)) - offset
            }
        };
        x.clamp(self.min, self.max)
    }
}

/// One output column: a number read from each run's `summary.toml`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Output {
    /// Column name in the training table.
    pub name: String,
    /// Dotted key path in `summary.toml`.
    pub key: String,
    /// 1-based line of the output in the campaign file, for errors found later (a key path
    /// that the runs' summaries do not have).
    pub line: usize,
}

/// A validated campaign file.
#[derive(Clone, Debug, PartialEq)]
pub struct Campaign {
    /// The campaign file this was read from.
    pub path: PathBuf,
    /// `base_scenario` as written in the file.
    pub base_scenario: String,
    /// The base scenario resolved against the campaign file's folder (not checked to exist:
    /// only planning reads it).
    pub base_scenario_path: PathBuf,
    /// Seed of the design and of the per-run seeds.
    pub seed: u64,
    /// Space-filling design.
    pub design: DesignKind,
    /// Number of runs.
    pub runs: usize,
    /// Varied parameters, in file order (the design's dimension order).
    pub parameters: Vec<Parameter>,
    /// Output columns, in file order.
    pub outputs: Vec<Output>,
    /// Worker threads per run (`[run] threads_per_run`), if set.
    pub threads_per_run: Option<usize>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawCampaign {
    base_scenario: Spanned<String>,
    seed: u64,
    design: Option<Spanned<String>>,
    runs: Spanned<i64>,
    parameters: BTreeMap<String, RawParameter>,
    #[serde(default)]
    outputs: BTreeMap<String, Spanned<String>>,
    #[serde(default)]
    run: RawRun,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawParameter {
    key: Spanned<String>,
    min: Spanned<f64>,
    max: Spanned<f64>,
    scale: Option<Spanned<String>>,
    offset: Option<Spanned<f64>>,
}

#[derive(Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawRun {
    threads_per_run: Option<Spanned<i64>>,
}

struct Locator<'a> {
    path: &'a Path,
    text: &'a str,
}

impl Locator<'_> {
    fn line(&self, offset: usize) -> usize {
        crate::toml_span::line_of(self.text, offset)
    }

    fn err(&self, offset: usize, key: &str, message: impl Into<String>) -> CampaignError {
        CampaignError::Invalid {
            path: self.path.to_path_buf(),
            line: self.line(offset),
            key: key.to_string(),
            message: message.into(),
        }
    }
}

/// Checks that `name` can be a CSV column name (no quoting needed, not reserved).
fn check_column(name: &str) -> Result<(), String> {
    let ok = |c: char| c.is_ascii_alphanumeric() || c == '_' || c == '-' || c == '.';
    if name.is_empty() || !name.chars().all(ok) {
        return Err(format!(
            "`{name}` is not a usable column name (letters, digits, `_`, `-`, `.`)"
        ));
    }
    if RESERVED_COLUMNS
        .iter()
        .any(|r| r.eq_ignore_ascii_case(name))
    {
        return Err(format!(
            "`{name}` is a reserved column of the training table ({})",
            RESERVED_COLUMNS.join(", ")
        ));
    }
    Ok(())
}

impl Campaign {
    /// Reads and validates a campaign file.
    pub fn load(path: &Path) -> Result<Self, CampaignError> {
        let text = super::read_text(path)?;
        Self::from_toml(&text, path)
    }

    /// Parses campaign text; `path` names the file in errors and anchors `base_scenario`.
    pub fn from_toml(text: &str, path: &Path) -> Result<Self, CampaignError> {
        let raw: RawCampaign = toml::from_str(text).map_err(|e| CampaignError::Parse {
            path: path.to_path_buf(),
            message: e.to_string().trim_end().to_string(),
        })?;
        let loc = Locator { path, text };

        let base = raw.base_scenario.get_ref().trim();
        if base.is_empty() {
            return Err(loc.err(raw.base_scenario.span().start, "base_scenario", "is empty"));
        }
        let dir = path.parent().unwrap_or(Path::new(""));
        let base_scenario_path = dir.join(base);

        let design = match &raw.design {
            None => DesignKind::MaximinLhs,
            Some(d) => d
                .get_ref()
                .parse()
                .map_err(|m: String| loc.err(d.span().start, "design", m))?,
        };
        let runs = *raw.runs.get_ref();
        if !(1..=MAX_RUNS as i64).contains(&runs) {
            return Err(loc.err(
                raw.runs.span().start,
                "runs",
                format!("must be between 1 and {MAX_RUNS}, got {runs}"),
            ));
        }
        let runs = runs as usize;

        let mut parameters = Vec::new();
        for (name, p) in &raw.parameters {
            let at = |field: &str| format!("parameters.{name}.{field}");
            check_column(name).map_err(|m| loc.err(p.key.span().start, &at("key"), m))?;
            keypath::validate(p.key.get_ref())
                .map_err(|m| loc.err(p.key.span().start, &at("key"), m))?;
            if let Some((other, _)) = raw
                .parameters
                .iter()
                .find(|(o, q)| *o != name && q.key.get_ref() == p.key.get_ref())
            {
                return Err(loc.err(
                    p.key.span().start,
                    &at("key"),
                    format!(
                        "`{}` is also the key of parameter `{other}`: each scenario key can be varied by one parameter only",
                        p.key.get_ref()
                    ),
                ));
            }
            let (min, max) = (*p.min.get_ref(), *p.max.get_ref());
            if !min.is_finite() {
                return Err(loc.err(p.min.span().start, &at("min"), "must be finite"));
            }
            if !max.is_finite() {
                return Err(loc.err(p.max.span().start, &at("max"), "must be finite"));
            }
            if min >= max {
                return Err(loc.err(
                    p.max.span().start,
                    &at("max"),
                    format!("must be greater than min = {min}, got {max}"),
                ));
            }
            let scale = match p.scale.as_ref().map(|s| (s.get_ref().as_str(), s.span())) {
                None | Some(("linear", _)) => {
                    if let Some(o) = &p.offset {
                        return Err(loc.err(
                            o.span().start,
                            &at("offset"),
                            "only used with scale = \"log10-offset\"",
                        ));
                    }
                    Scale::Linear
                }
                Some(("log10-offset", span)) => {
                    let offset = p.offset.as_ref().map_or(0.0, |o| *o.get_ref());
                    let off_at = p.offset.as_ref().map_or(span.start, |o| o.span().start);
                    if !offset.is_finite() || min + offset <= 0.0 {
                        return Err(loc.err(
                            off_at,
                            &at("offset"),
                            format!(
                                "min + offset must be > 0 for a log10 scale, got {min} + {offset}"
                            ),
                        ));
                    }
                    Scale::Log10Offset { offset }
                }
                Some((other, span)) => {
                    return Err(loc.err(
                        span.start,
                        &at("scale"),
                        format!("unknown scale `{other}` (expected `linear` or `log10-offset`)"),
                    ));
                }
            };
            parameters.push((
                p.key.span().start,
                Parameter {
                    name: name.clone(),
                    key: p.key.get_ref().clone(),
                    min,
                    max,
                    scale,
                    line: loc.line(p.key.span().start),
                },
            ));
        }
        if parameters.is_empty() {
            return Err(loc.err(0, "parameters", "at least one parameter table is needed"));
        }
        // File order, so that the design columns follow the campaign file.
        parameters.sort_by_key(|(at, _)| *at);
        let parameters: Vec<Parameter> = parameters.into_iter().map(|(_, p)| p).collect();
        if design == DesignKind::Sobol && parameters.len() > super::design::SOBOL_MAX_DIMENSIONS {
            return Err(loc.err(
                0,
                "parameters",
                format!(
                    "a Sobol design has at most {} dimensions, got {}",
                    super::design::SOBOL_MAX_DIMENSIONS,
                    parameters.len()
                ),
            ));
        }

        let mut outputs = Vec::new();
        for (name, key) in &raw.outputs {
            let at = format!("outputs.{name}");
            check_column(name).map_err(|m| loc.err(key.span().start, &at, m))?;
            if parameters.iter().any(|p| p.name == *name) {
                return Err(loc.err(
                    key.span().start,
                    &at,
                    format!("`{name}` is also a parameter name"),
                ));
            }
            keypath::validate(key.get_ref()).map_err(|m| loc.err(key.span().start, &at, m))?;
            outputs.push((
                key.span().start,
                Output {
                    name: name.clone(),
                    key: key.get_ref().clone(),
                    line: loc.line(key.span().start),
                },
            ));
        }
        outputs.sort_by_key(|(at, _)| *at);
        let outputs = outputs.into_iter().map(|(_, o)| o).collect();

        let threads_per_run = match &raw.run.threads_per_run {
            None => None,
            Some(t) if *t.get_ref() >= 1 => Some(*t.get_ref() as usize),
            Some(t) => {
                return Err(loc.err(
                    t.span().start,
                    "run.threads_per_run",
                    format!("must be ≥ 1, got {}", t.get_ref()),
                ));
            }
        };

        Ok(Campaign {
            path: path.to_path_buf(),
            base_scenario: base.to_string(),
            base_scenario_path,
            seed: raw.seed,
            design,
            runs,
            parameters,
            outputs,
            threads_per_run,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const GOOD: &str = r#"
base_scenario = "sod.toml"
seed = 7
runs = 4
[parameters.zeta]
key = "initial[0].left.density_kgm3"
min = 0.5
max = 2
[parameters.alpha]
key = "materials.gas.viscosity.alpha"
min = 0
max = 500
scale = "log10-offset"
offset = 1
[outputs]
steps = "run.steps"
energy = "run.last.total_energy_j"
"#;

    #[test]
    fn parses_in_file_order_with_defaults() {
        let c = Campaign::from_toml(GOOD, Path::new("dir/c.toml")).unwrap();
        assert_eq!(c.design, DesignKind::MaximinLhs);
        assert_eq!(c.base_scenario_path, Path::new("dir/sod.toml"));
        let names: Vec<_> = c.parameters.iter().map(|p| p.name.as_str()).collect();
        assert_eq!(names, ["zeta", "alpha"]);
        let outs: Vec<_> = c.outputs.iter().map(|o| o.name.as_str()).collect();
        assert_eq!(outs, ["steps", "energy"]);
        assert_eq!(c.parameters[1].scale, Scale::Log10Offset { offset: 1.0 });
        assert_eq!(c.threads_per_run, None);
    }

    #[test]
    fn log10_offset_maps_unit_interval_onto_range() {
        let p = Parameter {
            name: "c".into(),
            key: "k".into(),
            min: 0.0,
            max: 500.0,
            scale: Scale::Log10Offset { offset: 1.0 },
            line: 1,
        };
        assert!((p.from_unit(0.0) - 0.0).abs() < 1e-12);
        assert!((p.from_unit(1.0) - 500.0).abs() < 1e-9);
        // Midpoint in log10(x + 1): sqrt(501) − 1.
        assert!((p.from_unit(0.5) - (501f64.sqrt() - 1.0)).abs() < 1e-9);
        let mut last = -1.0;
        for i in 0..=100 {
            let x = p.from_unit(i as f64 / 100.0);
            assert!((0.0..=500.0).contains(&x) && x > last);
            last = x;
        }
        let lin = Parameter {
            scale: Scale::Linear,
            min: 2.0,
            max: 4.0,
            ..p
        };
        assert_eq!(lin.from_unit(0.25), 2.5);
    }

    fn error(text: &str) -> String {
        Campaign::from_toml(text, Path::new("c.toml"))
            .unwrap_err()
            .to_string()
    }

    #[test]
    fn semantic_errors_name_line_and_key() {
        let e = error(&GOOD.replace("max = 2\n", "max = 0.5\n"));
        assert!(e.starts_with("c.toml:8: key `parameters.zeta.max`"), "{e}");
        let e = error(&GOOD.replace("runs = 4", "runs = 4\ndesign = \"grid\""));
        assert!(e.contains(":5: key `design`: unknown design `grid`"), "{e}");
        let e = error(&GOOD.replace("log10-offset", "log"));
        assert!(
            e.contains("key `parameters.alpha.scale`: unknown scale"),
            "{e}"
        );
        let e = error(&GOOD.replace("offset = 1\n", ""));
        assert!(e.contains("min + offset must be > 0"), "{e}");
        let e = error(&GOOD.replace("[outputs]\n", "[outputs]\nseed = \"x\"\n"));
        assert!(e.contains("reserved column"), "{e}");
        let e = error(&GOOD.replace("runs = 4", "runs = 0"));
        assert!(e.contains("key `runs`: must be between 1 and 10000"), "{e}");
        let e = error(&GOOD.replace(
            "materials.gas.viscosity.alpha",
            "initial[0].left.density_kgm3",
        ));
        assert!(e.contains("is also the key of parameter"), "{e}");
    }

    #[test]
    fn unknown_keys_are_schema_errors_with_a_line() {
        let e = error(&GOOD.replace("seed = 7", "seed = 7\nsede = 8"));
        assert!(e.contains("sede") && e.contains("line 4"), "{e}");
        let e = error(&GOOD.replace("min = 0.5", "min = 0.5\nmni = 1"));
        assert!(e.contains("mni"), "{e}");
    }
}
