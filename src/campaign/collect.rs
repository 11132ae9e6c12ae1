//! `ejecta campaign collect`: the training table, one row per run.
//!
//! Columns: `id` (the run folder name), the parameters (from `design.csv`), the outputs (read
//! from each finished run's `summary.toml` by the campaign's key paths), `status` (`ok`,
//! `failed`, `pending`), `error` (for a failed run its error; for a corrupt `summary.toml` the
//! path and what is wrong), and provenance: `ejecta_version`, `git_commit`, `particles`,
//! `spacing_m` (the resolution: the target's particle spacing, empty for runs without a
//! target), `seed`, `wall_time_s` (of the run's last invocation). Failed and pending rows keep their
//! parameters and leave the outputs empty, so `ejecta train` reports and excludes them.
//! There is no comment line: the table reader of `ejecta train` does not skip comments.

use std::path::Path;

use toml::Value;

use super::plan::CampaignDir;
use super::runner::{RunState, SUMMARY_FILE, SummaryFile, read_summary, run_state};
use super::spec::Campaign;
use super::{CampaignError, keypath, run_dir, run_id, write_atomic};

/// The provenance columns, after the outputs, `status` and `error`.
pub const PROVENANCE_COLUMNS: [&str; 6] = [
    "ejecta_version",
    "git_commit",
    "particles",
    "spacing_m",
    "seed",
    "wall_time_s",
];

/// A collected table.
#[derive(Clone, Debug, PartialEq)]
pub struct Table {
    /// Column names.
    pub header: Vec<String>,
    /// Cells, one row per run in index order.
    pub rows: Vec<Vec<String>>,
    /// Rows with status `ok`.
    pub ok: usize,
    /// Rows with status `failed`.
    pub failed: usize,
    /// Rows with status `pending`.
    pub pending: usize,
}

/// A summary value as a table cell: numbers and strings as written, anything else none.
pub(super) fn cell(v: &Value) -> Option<String> {
    match v {
        Value::Float(x) => Some(format!("{x}")),
        Value::Integer(i) => Some(i.to_string()),
        Value::String(s) => Some(s.clone()),
        _ => None,
    }
}

/// The outputs of run `index` read from its summary `s` (the file `path`), in the campaign's
/// output order. A missing or non-numeric key is an error naming the summary, the run, the
/// output, its key path and the campaign file's line.
pub fn output_values(
    c: &Campaign,
    s: &toml::Table,
    path: &Path,
    index: usize,
) -> Result<Vec<f64>, CampaignError> {
    c.outputs
        .iter()
        .map(|o| {
            keypath::get_number(s, &o.key).map_err(|message| CampaignError::KeyPath {
                path: path.to_path_buf(),
                key: o.key.clone(),
                message: format!(
                    "run {}, output `{}` ({}:{}): {message}",
                    run_id(index),
                    o.name,
                    c.path.display(),
                    o.line
                ),
            })
        })
        .collect()
}

/// Builds the table from the run folders; each `id` is `id_prefix` followed by the run folder
/// name, so that tables of several campaigns can be concatenated with unique ids.
pub fn collect(cd: &CampaignDir, id_prefix: &str) -> Result<Table, CampaignError> {
    let c = &cd.campaign;
    let mut header = vec!["id".to_string()];
    header.extend(c.parameters.iter().map(|p| p.name.clone()));
    header.extend(c.outputs.iter().map(|o| o.name.clone()));
    header.extend(["status", "error"].map(String::from));
    header.extend(PROVENANCE_COLUMNS.map(String::from));
    let mut table = Table {
        header,
        rows: Vec::new(),
        ok: 0,
        failed: 0,
        pending: 0,
    };
    for r in &cd.runs {
        let dir = run_dir(&cd.dir, r.index);
        let mut row = vec![format!("{id_prefix}{}", run_id(r.index))];
        row.extend(r.values.iter().map(|v| format!("{v}")));
        let mut provenance = [
            String::new(),
            String::new(),
            String::new(),
            String::new(),
            r.seed.to_string(),
            String::new(),
        ];
        // The summary decides first: a run with a report is `ok` whatever else its folder holds.
        let summary = read_summary(&dir);
        let state = match &summary {
            SummaryFile::Report(_) => RunState::Finished,
            SummaryFile::Corrupt(e) => RunState::Corrupt(e.clone()),
            SummaryFile::Missing => run_state(&dir),
        };
        match (&state, &summary) {
            (RunState::Finished, SummaryFile::Report(s)) => {
                let values = output_values(c, s, &dir.join(SUMMARY_FILE), r.index)?;
                row.extend(values.iter().map(|x| format!("{x}")));
                row.extend(["ok".to_string(), String::new()]);
                let read = |key: &str| keypath::get(s, key).ok().and_then(cell).unwrap_or_default();
                provenance[0] = read("provenance.ejecta_version");
                provenance[1] = read("provenance.git_commit");
                provenance[2] = read("run.particles");
                provenance[3] = read("target.spacing_m");
                provenance[5] = read("run.wall_time_s");
                table.ok += 1;
            }
            (RunState::Failed(e) | RunState::Corrupt(e), _) => {
                row.extend(c.outputs.iter().map(|_| String::new()));
                // One line per cell keeps the table greppable.
                row.extend(["failed".to_string(), e.replace(['\n', '\r'], "; ")]);
                table.failed += 1;
            }
            _ => {
                row.extend(c.outputs.iter().map(|_| String::new()));
                row.extend(["pending".to_string(), String::new()]);
                table.pending += 1;
            }
        }
        row.extend(provenance);
        table.rows.push(row);
    }
    Ok(table)
}

/// The table as CSV text.
pub fn render(table: &Table) -> Result<Vec<u8>, CampaignError> {
    let to_err = |e: &dyn std::fmt::Display| CampaignError::Write {
        path: "(training table)".into(),
        message: e.to_string(),
    };
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(&table.header).map_err(|e| to_err(&e))?;
    for row in &table.rows {
        w.write_record(row).map_err(|e| to_err(&e))?;
    }
    w.into_inner().map_err(|e| to_err(&e))
}

/// Collects the table (see [`collect`]) and writes it atomically to `out`.
pub fn write_table(cd: &CampaignDir, id_prefix: &str, out: &Path) -> Result<Table, CampaignError> {
    let table = collect(cd, id_prefix)?;
    write_atomic(out, &render(&table)?)?;
    Ok(table)
}
