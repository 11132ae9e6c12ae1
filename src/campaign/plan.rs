//! `ejecta campaign plan`: the design table and one scenario file per run.
//!
//! Each run's scenario is the base scenario with every parameter's key path set to the run's
//! value, and every integer `seed` key (at any depth) set to the run's seed, derived from the
//! campaign seed and the run index. Relative particle-file paths (`[[initial]] type = "file"`)
//! are made absolute, since the run's scenario lives in another folder.

use std::path::{Path, PathBuf};

use toml::{Table, Value};

use super::design::{mix_seed, unit_design};
use super::spec::Campaign;
use super::{CAMPAIGN_FILE, CampaignError, DESIGN_FILE, keypath, read_text, run_dir, write_atomic};
use crate::sph::conservation::Conserved;
use crate::sph::scenario::Scenario;

/// One row of the design.
#[derive(Clone, Debug, PartialEq)]
pub struct PlannedRun {
    /// Run index (0-based; the folder is `runs/NNNN`).
    pub index: usize,
    /// Seed given to the run's scenario `seed` keys (< 2^63, a TOML integer).
    pub seed: u64,
    /// Parameter values, in the campaign's parameter order.
    pub values: Vec<f64>,
}

/// A planned campaign folder: its campaign file and design.
#[derive(Clone, Debug)]
pub struct CampaignDir {
    /// The folder.
    pub dir: PathBuf,
    /// `DIR/campaign.toml`.
    pub campaign: Campaign,
    /// `DIR/design.csv`.
    pub runs: Vec<PlannedRun>,
}

/// What planning did.
#[derive(Clone, Debug)]
pub struct PlanReport {
    /// The planned folder.
    pub planned: CampaignDir,
    /// True when the folder already held this very plan (nothing but `campaign.toml` rewritten).
    pub already_planned: bool,
    /// Runs whose scenario the scenario checks reject, with the reason: they will be recorded
    /// as failed when run (a parameter box may contain invalid corners).
    pub invalid_runs: Vec<(usize, String)>,
}

/// The seed of run `index` of a campaign with seed `campaign_seed` (63 bits).
pub fn run_seed(campaign_seed: u64, index: usize) -> u64 {
    mix_seed(campaign_seed ^ mix_seed(index as u64)) >> 1
}

/// The design of a campaign: unit-cube points mapped onto the parameter box.
pub fn design(campaign: &Campaign) -> Vec<PlannedRun> {
    let unit = unit_design(
        campaign.design,
        campaign.runs,
        campaign.parameters.len(),
        campaign.seed,
    );
    unit.into_iter()
        .enumerate()
        .map(|(index, u)| PlannedRun {
            index,
            seed: run_seed(campaign.seed, index),
            values: campaign
                .parameters
                .iter()
                .zip(&u)
                .map(|(p, &x)| p.from_unit(x))
                .collect(),
        })
        .collect()
}

/// `design.csv`: `index,seed,<parameters…>`, one row per run; values in shortest round-trip form.
pub fn render_design(campaign: &Campaign, runs: &[PlannedRun]) -> String {
    let mut s = String::from("index,seed");
    for p in &campaign.parameters {
        s.push(',');
        s.push_str(&p.name);
    }
    s.push('\n');
    for r in runs {
        s.push_str(&format!("{},{}", r.index, r.seed));
        for v in &r.values {
            s.push_str(&format!(",{v}"));
        }
        s.push('\n');
    }
    s
}

/// Reads `design.csv` of a campaign folder and checks it against the campaign file.
pub fn read_design(path: &Path, campaign: &Campaign) -> Result<Vec<PlannedRun>, CampaignError> {
    let text = read_text(path)?;
    let bad = |row: usize, message: String| CampaignError::Design {
        path: path.to_path_buf(),
        row,
        message,
    };
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap_or("").split(',').collect();
    let mut want = vec!["index", "seed"];
    want.extend(campaign.parameters.iter().map(|p| p.name.as_str()));
    if header != want {
        return Err(bad(
            0,
            format!(
                "header `{}` does not match the campaign's parameters (`{}`)",
                header.join(","),
                want.join(",")
            ),
        ));
    }
    let mut runs = Vec::new();
    for (i, line) in lines.enumerate() {
        let row = i + 1;
        let cells: Vec<&str> = line.split(',').collect();
        if cells.len() != want.len() {
            return Err(bad(
                row,
                format!("{} fields, expected {}", cells.len(), want.len()),
            ));
        }
        let index: usize = cells[0]
            .parse()
            .map_err(|_| bad(row, format!("index `{}` is not an integer", cells[0])))?;
        if index != i {
            return Err(bad(row, format!("index {index}, expected {i}")));
        }
        let seed: u64 = cells[1]
            .parse()
            .map_err(|_| bad(row, format!("seed `{}` is not an integer", cells[1])))?;
        let values = cells[2..]
            .iter()
            .zip(&want[2..])
            .map(|(c, name)| {
                c.parse::<f64>()
                    .ok()
                    .filter(|v| v.is_finite())
                    .ok_or_else(|| bad(row, format!("`{name}` = `{c}` is not a finite number")))
            })
            .collect::<Result<_, _>>()?;
        runs.push(PlannedRun {
            index,
            seed,
            values,
        });
    }
    if runs.len() != campaign.runs {
        return Err(bad(
            runs.len(),
            format!(
                "{} runs, but the campaign file has runs = {}",
                runs.len(),
                campaign.runs
            ),
        ));
    }
    Ok(runs)
}

impl CampaignDir {
    /// Opens a planned campaign folder.
    pub fn open(dir: &Path) -> Result<Self, CampaignError> {
        let campaign = Campaign::load(&dir.join(CAMPAIGN_FILE))?;
        let runs = read_design(&dir.join(DESIGN_FILE), &campaign)?;
        Ok(CampaignDir {
            dir: dir.to_path_buf(),
            campaign,
            runs,
        })
    }

    /// The planned run `index`.
    pub fn run(&self, index: usize) -> Result<&PlannedRun, CampaignError> {
        self.runs.get(index).ok_or(CampaignError::NoSuchRun {
            index,
            runs: self.runs.len(),
        })
    }
}

/// Sets every integer `seed` key of `t`, at any depth, to `seed`.
fn set_seeds(t: &mut Table, seed: u64) {
    fn walk(v: &mut Value, seed: u64) {
        match v {
            Value::Table(t) => set_seeds(t, seed),
            Value::Array(a) => a.iter_mut().for_each(|x| walk(x, seed)),
            _ => {}
        }
    }
    for (k, x) in t.iter_mut() {
        if k == "seed" && x.is_integer() {
            *x = Value::Integer(seed as i64);
        } else {
            walk(x, seed);
        }
    }
}

/// Makes relative `path`s of `[[initial]] type = "file"` blocks absolute against `base_dir`.
fn absolutise_particle_files(doc: &mut Table, base_dir: &Path) {
    let Some(Value::Array(initial)) = doc.get_mut("initial") else {
        return;
    };
    for block in initial.iter_mut() {
        let Value::Table(t) = block else { continue };
        if t.get("type").and_then(Value::as_str) != Some("file") {
            continue;
        }
        if let Some(Value::String(p)) = t.get_mut("path") {
            let path = Path::new(p.as_str());
            if path.is_relative() {
                let joined = base_dir.join(path);
                let abs = joined.canonicalize().unwrap_or(joined);
                *p = abs.display().to_string();
            }
        }
    }
}

/// The scenario text of one run.
pub fn run_scenario(
    base: &Table,
    base_path: &Path,
    campaign: &Campaign,
    run: &PlannedRun,
) -> Result<String, CampaignError> {
    let mut doc = base.clone();
    for (p, &v) in campaign.parameters.iter().zip(&run.values) {
        keypath::set_number(&mut doc, &p.key, v).map_err(|message| {
            invalid_parameter(campaign, p, base_path, &format!("cannot be set: {message}"))
        })?;
    }
    set_seeds(&mut doc, run.seed);
    absolutise_particle_files(&mut doc, base_path.parent().unwrap_or(Path::new(".")));
    let body = toml::to_string(&doc).map_err(|e| CampaignError::Write {
        path: base_path.to_path_buf(),
        message: e.to_string(),
    })?;
    Ok(format!(
        "# Run {} of campaign {} (seed {}), written by `ejecta campaign plan`.\n{body}",
        super::run_id(run.index),
        campaign.path.display(),
        run.seed
    ))
}

/// Refuses a parameter whose key the solver reads as an integer (a particle count, a step
/// count): the design gives every run a real value there, so every run would fail. The base
/// scenario's literal alone cannot tell (`cohesion_pa = 0` is a real quantity written as an
/// integer), so a non-integral probe value inside the range is put at the key and the scenario
/// schema decides.
fn check_parameter_types(
    base: &Table,
    base_path: &Path,
    campaign: &Campaign,
) -> Result<(), CampaignError> {
    for p in &campaign.parameters {
        if !matches!(keypath::get(base, &p.key), Ok(Value::Integer(_))) {
            continue;
        }
        // 1/π of the way up the range: not an integer for any range with round-number ends.
        let probe = p.min + (p.max - p.min) / std::f64::consts::PI;
        let mut doc = base.clone();
        keypath::set_number(&mut doc, &p.key, probe)
            .map_err(|message| invalid_parameter(campaign, p, base_path, &message))?;
        if let Err(e) = Value::Table(doc).try_into::<Scenario>() {
            return Err(invalid_parameter(
                campaign,
                p,
                base_path,
                &format!(
                    "the solver reads it as an integer, but a design gives it real values \
                     (e.g. {probe}), so every run would fail ({})",
                    super::one_line(&e.to_string())
                ),
            ));
        }
    }
    Ok(())
}

fn invalid_parameter(
    campaign: &Campaign,
    p: &super::spec::Parameter,
    base_path: &Path,
    message: &str,
) -> CampaignError {
    CampaignError::Invalid {
        path: campaign.path.clone(),
        line: p.line,
        key: format!("parameters.{}.key", p.name),
        message: format!(
            "`{}` in the base scenario {}: {message}",
            p.key,
            base_path.display()
        ),
    }
}

/// Checks the output key paths that can be checked before any run has finished, against what
/// the solver will write in each `summary.toml`: `settings.…` (the run's scenario, which has the
/// structure of the base scenario) and `run.initial.…` / `run.last.…` (the conservation
/// diagnostics). Other paths (`run.steps`, `provenance.…`, sections a solver version adds) are
/// checked against the summary of the first run that finishes (see
/// [`super::runner::run_one`]).
fn check_output_keys(campaign: &Campaign, base: &Scenario) -> Result<(), CampaignError> {
    let to_table = |v: Result<Table, toml::ser::Error>| {
        v.map_err(|e| CampaignError::Write {
            path: campaign.base_scenario_path.clone(),
            message: format!("cannot serialise the summary's schema: {e}"),
        })
    };
    let settings = to_table(Table::try_from(base))?;
    let conserved = to_table(Table::try_from(Conserved::default()))?;
    let mut run = Table::new();
    run.insert("initial".into(), Value::Table(conserved.clone()));
    run.insert("last".into(), Value::Table(conserved));
    let mut known = Table::new();
    known.insert("settings".into(), Value::Table(settings));
    known.insert("run".into(), Value::Table(run));
    for o in &campaign.outputs {
        let checkable = o.key.starts_with("settings.")
            || o.key.starts_with("settings[")
            || ["run.initial", "run.last"].iter().any(|p| {
                o.key
                    .strip_prefix(p)
                    .is_some_and(|rest| rest.is_empty() || rest.starts_with(['.', '[']))
            });
        if !checkable {
            continue;
        }
        keypath::get_number(&known, &o.key).map_err(|message| CampaignError::Invalid {
            path: campaign.path.clone(),
            line: o.line,
            key: format!("outputs.{}", o.name),
            message: format!(
                "`{}` will not be a number in the runs' summary.toml: {message}",
                o.key
            ),
        })?;
    }
    Ok(())
}

/// Writes `text` to `path` unless the file already holds it; a different content is a
/// [`CampaignError::PlanMismatch`]. Returns whether the file already existed.
fn write_unless_same(path: &Path, text: &str) -> Result<bool, CampaignError> {
    match std::fs::read_to_string(path) {
        Ok(old) if old == text => Ok(true),
        Ok(_) => Err(CampaignError::PlanMismatch {
            path: path.to_path_buf(),
        }),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            write_atomic(path, text.as_bytes())?;
            Ok(false)
        }
        Err(source) => Err(CampaignError::Read {
            path: path.to_path_buf(),
            source,
        }),
    }
}

/// Plans the campaign of `campaign_path` into `out_dir`. Re-planning the same campaign into
/// the same folder is harmless (runs already done are kept); a different design or base
/// scenario is refused.
pub fn plan(campaign_path: &Path, out_dir: &Path) -> Result<PlanReport, CampaignError> {
    let text = read_text(campaign_path)?;
    let campaign = Campaign::from_toml(&text, campaign_path)?;
    let base_path = &campaign.base_scenario_path;
    let base_text = read_text(base_path)?;
    let base_scenario = Scenario::from_toml(&base_text, base_path)?;
    let base: Table = toml::from_str(&base_text).map_err(|e| CampaignError::Parse {
        path: base_path.clone(),
        message: e.to_string().trim_end().to_string(),
    })?;
    check_parameter_types(&base, base_path, &campaign)?;
    check_output_keys(&campaign, &base_scenario)?;

    let runs = design(&campaign);
    let design_text = render_design(&campaign, &runs);
    let design_path = out_dir.join(DESIGN_FILE);
    // Refuse a different plan before touching anything.
    match std::fs::read_to_string(&design_path) {
        Ok(old) if old != design_text => {
            return Err(CampaignError::PlanMismatch { path: design_path });
        }
        _ => {}
    }

    let mut invalid_runs = Vec::new();
    let mut all_existed = true;
    // Scenarios first and the design last: a folder with a design always has all its scenarios.
    for r in &runs {
        let scenario = run_scenario(&base, base_path, &campaign, r)?;
        let path = run_dir(out_dir, r.index).join("scenario.toml");
        all_existed &= write_unless_same(&path, &scenario)?;
        if let Err(e) = Scenario::from_toml(&scenario, &path) {
            invalid_runs.push((r.index, e.to_string()));
        }
    }
    let abs = |p: &Path| p.canonicalize().unwrap_or_else(|_| p.to_path_buf());
    let copy = format!(
        "# Copied by `ejecta campaign plan` from {} on {}; base_scenario was {}.\n{text}",
        abs(campaign_path).display(),
        crate::provenance::now_utc_rfc3339(),
        abs(base_path).display()
    );
    write_atomic(&out_dir.join(CAMPAIGN_FILE), copy.as_bytes())?;
    all_existed &= write_unless_same(&design_path, &design_text)?;

    Ok(PlanReport {
        planned: CampaignDir {
            dir: out_dir.to_path_buf(),
            campaign,
            runs,
        },
        already_planned: all_existed,
        invalid_runs,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn design_round_trips_through_csv() {
        let c = Campaign::from_toml(
            "base_scenario = \"s.toml\"\nseed = 3\nruns = 5\n\
             [parameters.a]\nkey = \"x.a\"\nmin = 0\nmax = 500\nscale = \"log10-offset\"\noffset = 1\n\
             [parameters.b]\nkey = \"x.b\"\nmin = -1\nmax = 1e-3\n",
            Path::new("c.toml"),
        )
        .unwrap();
        let runs = design(&c);
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("design.csv");
        std::fs::write(&path, render_design(&c, &runs)).unwrap();
        assert_eq!(read_design(&path, &c).unwrap(), runs);
        assert!(runs.iter().all(|r| (0.0..=500.0).contains(&r.values[0])));
        assert!(runs.iter().all(|r| (-1.0..=1e-3).contains(&r.values[1])));
        assert_ne!(runs[0].seed, runs[1].seed);
        assert!(runs.iter().all(|r| r.seed < 1 << 63));
    }

    #[test]
    fn seeds_are_set_at_any_depth() {
        let mut t: Table =
            toml::from_str("seed = 1\n[[initial]]\nseed = 2\nname = \"seed\"\n").unwrap();
        set_seeds(&mut t, 77);
        assert_eq!(t["seed"].as_integer(), Some(77));
        assert_eq!(t["initial"][0]["seed"].as_integer(), Some(77));
        assert_eq!(t["initial"][0]["name"].as_str(), Some("seed"));
    }
}
