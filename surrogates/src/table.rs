//! The training table: one row per simulation run, inputs and outputs chosen by column name.
//!
//! # CSV layout
//! * A header row, then one row per run. Cells are trimmed of surrounding whitespace.
//! * Inputs and outputs are chosen by name with a [`TableSpec`]; other columns are ignored
//!   (but every row must have as many fields as the header).
//! * Optional `id` column (name matched case-insensitively): the run id. Without it, the id is
//!   the 1-based data row number. Ids must be unique.
//! * Optional `status` column (case-insensitive name): a row whose status is not `ok`
//!   (case-insensitive) is a **failed run**.
//! * A usable row (status `ok`) whose output cell is empty or `NaN` is **missing that output
//!   only**: the row is excluded from that output's GP and kept for the others (a speed band with
//!   no escaping ejecta has no cone angle, but the run still measures β and the ejected mass).
//!   Missing cells are reported per output by [`TrainingTable::missing_outputs`] (ids and rows).
//!   Each output's training points are [`TrainingTable::output_points`].
//! * A usable row with **all** outputs empty/`NaN`, or with any **infinite** output (`inf`,
//!   `-inf`: a diverged run, not an absent quantity), is a failed run.
//!   Failed runs are excluded from every output and reported by [`TrainingTable::failed_runs`]
//!   (id, row and reason); they are never silently dropped. Their input cells are not parsed.
//! * Optional `<output>_sd` column per output: the known standard deviation of that output for
//!   that run (e.g. a resolution or stochastic error estimate), in the output's units. It becomes
//!   heteroscedastic noise in the GP (see [`crate::transform::OutputTransform::sd_to_transformed`]
//!   for the delta-method conversion to the transformed space). Cells must be finite and ≥ 0 on
//!   usable rows, except where the output itself is missing (the sd cell is then ignored).
//!
//! # Duplicates
//! Usable rows with **exactly** equal input values (all inputs) are **merged** into one training
//! point: the merged output is the arithmetic mean of the m runs (original units), and its known
//! variance is
//!
//! ```text
//! sd²_merged = Σ_k sd_k² / m²  +  s² / m
//! ```
//!
//! i.e. the variance of the mean from the known per-run noise plus the variance of the mean
//! estimated from the scatter `s²` (sample variance, m − 1 denominator) of the duplicates. This is
//! conservative when the known sd already explains the scatter. The merged point's id is the
//! member ids joined with `+`; the merge is reported by [`TrainingTable::merged_duplicates`].
//! Per output, only the members that have that output are averaged (`m` counts them; with one,
//! its value and known sd are taken as they are); a merged point none of whose members has an
//! output is missing it.
//!
//! # Checks (typed errors naming row and column)
//! ragged or malformed CSV, non-numeric cells in used columns, unknown columns (the error lists
//! the available ones), duplicate column names, empty/NaN/infinite inputs on usable rows,
//! invalid sd cells, duplicate ids, constant input columns (over all usable points), fewer than
//! `inputs + 2` usable points, and per output fewer than `inputs + 2` points or a constant
//! value. Transform-domain checks (log of a non-positive value) happen at training time, when the
//! transforms are known.

use std::collections::HashMap;
use std::io::Read;
use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::SurrogateError;

/// Which columns are inputs and outputs.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct TableSpec {
    /// Input column names, in model order.
    pub inputs: Vec<String>,
    /// Output column names, in model order.
    pub outputs: Vec<String>,
}

/// A run excluded from the fit.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct FailedRun {
    /// Run id.
    pub id: String,
    /// 1-based data row.
    pub row: usize,
    /// Why it was excluded.
    pub reason: String,
}

/// A group of runs with identical inputs that were merged into one training point.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct MergedDuplicate {
    /// Ids of the merged runs (in file order).
    pub ids: Vec<String>,
    /// Their 1-based data rows.
    pub rows: Vec<usize>,
    /// Id of the merged training point (`ids` joined with `+`).
    pub merged_id: String,
}

/// The runs that lack one output (empty or `NaN` cell on an otherwise usable row; failed runs are
/// not listed). Listed per run: a merged duplicate point still has the output if any of its
/// members has it.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct MissingOutput {
    /// Output name.
    pub output: String,
    /// Ids of the runs missing it (file order).
    pub ids: Vec<String>,
    /// Their 1-based data rows.
    pub rows: Vec<usize>,
}

/// Validated training data.
#[derive(Clone, Debug)]
pub struct TrainingTable {
    input_names: Vec<String>,
    output_names: Vec<String>,
    ids: Vec<String>,
    rows: Vec<Vec<usize>>,
    x: Vec<Vec<f64>>,
    points: Vec<Vec<usize>>,
    y: Vec<Vec<f64>>,
    y_sd: Vec<Option<Vec<f64>>>,
    failed: Vec<FailedRun>,
    missing: Vec<MissingOutput>,
    merged: Vec<MergedDuplicate>,
    n_rows_read: usize,
}

fn is_missing(s: &str) -> bool {
    s.is_empty() || s.eq_ignore_ascii_case("nan")
}

impl TrainingTable {
    /// Read a CSV file.
    pub fn from_csv_path(path: &Path, spec: &TableSpec) -> Result<TrainingTable, SurrogateError> {
        let f = std::fs::File::open(path).map_err(|e| SurrogateError::io(path, e))?;
        Self::from_csv_reader(std::io::BufReader::new(f), spec)
    }

    /// Read CSV from any reader. Lines starting with `#` are comments (provenance headers).
    pub fn from_csv_reader<R: Read>(
        r: R,
        spec: &TableSpec,
    ) -> Result<TrainingTable, SurrogateError> {
        validate_spec(spec)?;
        let mut rdr = csv::ReaderBuilder::new()
            .has_headers(true)
            .trim(csv::Trim::All)
            .flexible(false)
            .comment(Some(b'#'))
            .from_reader(r);
        let header: Vec<String> = rdr
            .headers()
            .map_err(|e| csv_error(0, e))?
            .iter()
            .map(|s| s.to_string())
            .collect();
        if header.is_empty() || (header.len() == 1 && header[0].is_empty()) {
            return Err(SurrogateError::MalformedCsv {
                row: 0,
                line: Some(1),
                message: "empty header".into(),
            });
        }
        for (i, h) in header.iter().enumerate() {
            if header[..i].contains(h) {
                return Err(SurrogateError::DuplicateColumn {
                    column: h.clone(),
                    context: "in the header",
                });
            }
        }
        let find = |name: &str| -> Result<usize, SurrogateError> {
            header
                .iter()
                .position(|h| h == name)
                .ok_or_else(|| SurrogateError::UnknownColumn {
                    column: name.to_string(),
                    available: header.clone(),
                })
        };
        let in_cols: Vec<usize> = spec
            .inputs
            .iter()
            .map(|n| find(n))
            .collect::<Result<_, _>>()?;
        let out_cols: Vec<usize> = spec
            .outputs
            .iter()
            .map(|n| find(n))
            .collect::<Result<_, _>>()?;
        let sd_cols: Vec<Option<usize>> = spec
            .outputs
            .iter()
            .map(|n| {
                let want = format!("{n}_sd");
                header.iter().position(|h| *h == want)
            })
            .collect();
        let id_col = header.iter().position(|h| h.eq_ignore_ascii_case("id"));
        let status_col = header.iter().position(|h| h.eq_ignore_ascii_case("status"));

        let mut raw = RawRows::default();
        let mut seen_ids: HashMap<String, usize> = HashMap::new();
        let mut n_rows = 0usize;
        for (i, rec) in rdr.records().enumerate() {
            let row = i + 1;
            let rec = rec.map_err(|e| csv_error(row, e))?;
            n_rows = row;
            let id = match id_col {
                Some(c) if !rec[c].is_empty() => rec[c].to_string(),
                _ => row.to_string(),
            };
            if let Some(&first) = seen_ids.get(&id) {
                return Err(SurrogateError::DuplicateId {
                    id,
                    first,
                    second: row,
                });
            }
            seen_ids.insert(id.clone(), row);

            if let Some(c) = status_col {
                let st = &rec[c];
                if !st.eq_ignore_ascii_case("ok") {
                    let reason = if st.is_empty() {
                        "status is empty (not 'ok')".to_string()
                    } else {
                        format!("status '{st}'")
                    };
                    raw.failed.push(FailedRun { id, row, reason });
                    continue;
                }
            }
            // Outputs first: all missing or any infinite makes a failed run, whatever the inputs
            // hold. A missing cell is NaN in `ys` until `finish` splits the outputs.
            let mut ys = Vec::with_capacity(out_cols.len());
            let mut fail_reason = None;
            for (o, &c) in out_cols.iter().enumerate() {
                let cell = &rec[c];
                if is_missing(cell) {
                    ys.push(f64::NAN);
                    continue;
                }
                let v: f64 = cell.parse().map_err(|_| SurrogateError::NonNumeric {
                    row,
                    column: spec.outputs[o].clone(),
                    value: cell.to_string(),
                })?;
                if v.is_infinite() {
                    fail_reason = Some(format!(
                        "output '{}' is not finite ('{cell}')",
                        spec.outputs[o]
                    ));
                    break;
                }
                // A signed NaN spelling (`-nan`) that `parse` accepts is missing too.
                ys.push(v);
            }
            if fail_reason.is_none() && ys.iter().all(|v| v.is_nan()) {
                fail_reason = Some(all_missing_reason(spec));
            }
            if let Some(reason) = fail_reason {
                raw.failed.push(FailedRun { id, row, reason });
                continue;
            }
            let mut xs = Vec::with_capacity(in_cols.len());
            for (j, &c) in in_cols.iter().enumerate() {
                let cell = &rec[c];
                let bad = || SurrogateError::NonFiniteInput {
                    row,
                    id: id.clone(),
                    column: spec.inputs[j].clone(),
                    value: cell.to_string(),
                };
                if is_missing(cell) {
                    return Err(bad());
                }
                let v: f64 = cell.parse().map_err(|_| SurrogateError::NonNumeric {
                    row,
                    column: spec.inputs[j].clone(),
                    value: cell.to_string(),
                })?;
                if !v.is_finite() {
                    return Err(bad());
                }
                xs.push(v);
            }
            let mut sds = Vec::with_capacity(out_cols.len());
            for (o, sc) in sd_cols.iter().enumerate() {
                let Some(c) = *sc else {
                    sds.push(None);
                    continue;
                };
                if ys[o].is_nan() {
                    sds.push(None);
                    continue;
                }
                let cell = &rec[c];
                let column = format!("{}_sd", spec.outputs[o]);
                let bad = || SurrogateError::InvalidSd {
                    row,
                    id: id.clone(),
                    column: column.clone(),
                    value: cell.to_string(),
                };
                if is_missing(cell) {
                    return Err(bad());
                }
                let v: f64 = cell.parse().map_err(|_| SurrogateError::NonNumeric {
                    row,
                    column: column.clone(),
                    value: cell.to_string(),
                })?;
                if !v.is_finite() || v < 0.0 {
                    return Err(bad());
                }
                sds.push(Some(v));
            }
            raw.ids.push(id);
            raw.rows.push(row);
            raw.x.push(xs);
            raw.y.push(ys);
            raw.sd.push(sds);
        }
        let has_sd: Vec<bool> = sd_cols.iter().map(|c| c.is_some()).collect();
        Self::finish(spec, raw, &has_sd, n_rows)
    }

    /// Build a table from in-memory data (tests, benchmarks, programmatic use). Runs the same
    /// validation, duplicate merging and checks as the CSV reader.
    ///
    /// * `ids`: run ids (`None`: 1-based row numbers).
    /// * `x`: one row of input values per run.
    /// * `y`: one row of output values per run. NaN marks a missing output (all NaN: a failed
    ///   run); an infinite value makes a failed run.
    /// * `y_sd`: per output, optionally the known sd of every run.
    pub fn from_rows(
        spec: &TableSpec,
        ids: Option<Vec<String>>,
        x: Vec<Vec<f64>>,
        y: Vec<Vec<f64>>,
        y_sd: Option<Vec<Option<Vec<f64>>>>,
    ) -> Result<TrainingTable, SurrogateError> {
        validate_spec(spec)?;
        let n = x.len();
        let (d, m) = (spec.inputs.len(), spec.outputs.len());
        if y.len() != n {
            return Err(SurrogateError::InvalidSpec(format!(
                "{n} input rows but {} output rows",
                y.len()
            )));
        }
        let ids = ids.unwrap_or_else(|| (1..=n).map(|r| r.to_string()).collect());
        if ids.len() != n {
            return Err(SurrogateError::InvalidSpec(format!(
                "{n} rows but {} ids",
                ids.len()
            )));
        }
        let y_sd = y_sd.unwrap_or_else(|| vec![None; m]);
        if y_sd.len() != m {
            return Err(SurrogateError::InvalidSpec(format!(
                "{m} outputs but {} sd entries",
                y_sd.len()
            )));
        }
        let mut raw = RawRows::default();
        let mut seen: HashMap<&str, usize> = HashMap::new();
        for i in 0..n {
            let row = i + 1;
            let id = ids[i].clone();
            if let Some(&first) = seen.get(ids[i].as_str()) {
                return Err(SurrogateError::DuplicateId {
                    id,
                    first,
                    second: row,
                });
            }
            seen.insert(&ids[i], row);
            if x[i].len() != d || y[i].len() != m {
                return Err(SurrogateError::MalformedCsv {
                    row,
                    line: None,
                    message: format!(
                        "expected {d} inputs and {m} outputs, got {} and {}",
                        x[i].len(),
                        y[i].len()
                    ),
                });
            }
            if let Some(o) = y[i].iter().position(|v| v.is_infinite()) {
                raw.failed.push(FailedRun {
                    id,
                    row,
                    reason: format!("output '{}' is not finite ({})", spec.outputs[o], y[i][o]),
                });
                continue;
            }
            if y[i].iter().all(|v| v.is_nan()) {
                raw.failed.push(FailedRun {
                    id,
                    row,
                    reason: all_missing_reason(spec),
                });
                continue;
            }
            if let Some(j) = x[i].iter().position(|v| !v.is_finite()) {
                return Err(SurrogateError::NonFiniteInput {
                    row,
                    id,
                    column: spec.inputs[j].clone(),
                    value: x[i][j].to_string(),
                });
            }
            let mut sds = Vec::with_capacity(m);
            for o in 0..m {
                match &y_sd[o] {
                    None => sds.push(None),
                    // The sd of a missing output is ignored, like the value.
                    Some(_) if y[i][o].is_nan() => sds.push(None),
                    Some(v) => {
                        let s = *v.get(i).ok_or_else(|| {
                            SurrogateError::InvalidSpec(format!(
                                "sd of output '{}' has too few rows",
                                spec.outputs[o]
                            ))
                        })?;
                        if !s.is_finite() || s < 0.0 {
                            return Err(SurrogateError::InvalidSd {
                                row,
                                id,
                                column: format!("{}_sd", spec.outputs[o]),
                                value: s.to_string(),
                            });
                        }
                        sds.push(Some(s));
                    }
                }
            }
            raw.ids.push(id);
            raw.rows.push(row);
            raw.x.push(x[i].clone());
            raw.y.push(y[i].clone());
            raw.sd.push(sds);
        }
        let has_sd: Vec<bool> = y_sd.iter().map(|s| s.is_some()).collect();
        Self::finish(spec, raw, &has_sd, n)
    }

    fn finish(
        spec: &TableSpec,
        raw: RawRows,
        has_sd: &[bool],
        n_rows_read: usize,
    ) -> Result<Self, SurrogateError> {
        let d = spec.inputs.len();
        let m = spec.outputs.len();
        // Group exact duplicates (bitwise-equal inputs, with -0.0 == 0.0), in first-occurrence order.
        let mut groups: Vec<Vec<usize>> = Vec::new();
        let mut index: HashMap<Vec<u64>, usize> = HashMap::new();
        for (i, xs) in raw.x.iter().enumerate() {
            let key: Vec<u64> = xs
                .iter()
                .map(|v| if *v == 0.0 { 0u64 } else { v.to_bits() })
                .collect();
            match index.get(&key) {
                Some(&g) => groups[g].push(i),
                None => {
                    index.insert(key, groups.len());
                    groups.push(vec![i]);
                }
            }
        }
        let mut ids = Vec::with_capacity(groups.len());
        let mut rows = Vec::with_capacity(groups.len());
        let mut x = Vec::with_capacity(groups.len());
        let mut points: Vec<Vec<usize>> = vec![Vec::with_capacity(groups.len()); m];
        let mut y: Vec<Vec<f64>> = vec![Vec::with_capacity(groups.len()); m];
        let any_merge = groups.iter().any(|g| g.len() > 1);
        let mut y_sd: Vec<Option<Vec<f64>>> = (0..m)
            .map(|o| {
                if has_sd[o] || any_merge {
                    Some(Vec::with_capacity(groups.len()))
                } else {
                    None
                }
            })
            .collect();
        let mut merged = Vec::new();
        for (p, g) in groups.iter().enumerate() {
            let first = g[0];
            x.push(raw.x[first].clone());
            rows.push(g.iter().map(|&i| raw.rows[i]).collect::<Vec<_>>());
            for o in 0..m {
                // Only the members that have output `o` enter its merged value.
                let have: Vec<usize> = g
                    .iter()
                    .copied()
                    .filter(|&i| !raw.y[i][o].is_nan())
                    .collect();
                if have.is_empty() {
                    continue;
                }
                points[o].push(p);
                let sd_of = |i: usize| raw.sd[i][o].unwrap_or(0.0);
                if have.len() == 1 {
                    y[o].push(raw.y[have[0]][o]);
                    if let Some(s) = y_sd[o].as_mut() {
                        s.push(sd_of(have[0]));
                    }
                } else {
                    let mf = have.len() as f64;
                    let mean = have.iter().map(|&i| raw.y[i][o]).sum::<f64>() / mf;
                    let scatter = have
                        .iter()
                        .map(|&i| (raw.y[i][o] - mean).powi(2))
                        .sum::<f64>()
                        / (mf - 1.0);
                    let known = have.iter().map(|&i| sd_of(i).powi(2)).sum::<f64>() / (mf * mf);
                    y[o].push(mean);
                    y_sd[o]
                        .as_mut()
                        .expect("sd vector exists when merging")
                        .push((known + scatter / mf).sqrt());
                }
            }
            if g.len() == 1 {
                ids.push(raw.ids[first].clone());
            } else {
                let member_ids: Vec<String> = g.iter().map(|&i| raw.ids[i].clone()).collect();
                let merged_id = member_ids.join("+");
                merged.push(MergedDuplicate {
                    ids: member_ids,
                    rows: g.iter().map(|&i| raw.rows[i]).collect(),
                    merged_id: merged_id.clone(),
                });
                ids.push(merged_id);
            }
        }
        let missing: Vec<MissingOutput> = (0..m)
            .map(|o| {
                let lacking: Vec<usize> =
                    (0..raw.y.len()).filter(|&i| raw.y[i][o].is_nan()).collect();
                MissingOutput {
                    output: spec.outputs[o].clone(),
                    ids: lacking.iter().map(|&i| raw.ids[i].clone()).collect(),
                    rows: lacking.iter().map(|&i| raw.rows[i]).collect(),
                }
            })
            .collect();
        let n_used = x.len();
        let required = d + 2;
        if n_used < required {
            return Err(SurrogateError::TooFewRows {
                usable: n_used,
                required,
                n_inputs: d,
                failed: raw.failed.len(),
            });
        }
        for j in 0..d {
            let v0 = x[0][j];
            if x.iter().all(|r| r[j] == v0) {
                return Err(SurrogateError::ConstantInput {
                    column: spec.inputs[j].clone(),
                    value: v0,
                    n_used,
                });
            }
        }
        for o in 0..m {
            let n_o = points[o].len();
            if n_o < required {
                return Err(SurrogateError::TooFewOutputRows {
                    column: spec.outputs[o].clone(),
                    usable: n_o,
                    required,
                    n_inputs: d,
                    missing: missing[o].rows.len(),
                });
            }
            let v0 = y[o][0];
            if y[o].iter().all(|v| *v == v0) {
                return Err(SurrogateError::ConstantOutput {
                    column: spec.outputs[o].clone(),
                    n_used: n_o,
                });
            }
        }
        Ok(TrainingTable {
            input_names: spec.inputs.clone(),
            output_names: spec.outputs.clone(),
            ids,
            rows,
            x,
            points,
            y,
            y_sd,
            failed: raw.failed,
            missing,
            merged,
            n_rows_read,
        })
    }

    /// Number of training points (after excluding failed runs and merging duplicates): the
    /// union over outputs; output `o` uses [`TrainingTable::output_points`]`(o)` of them.
    pub fn n_used(&self) -> usize {
        self.x.len()
    }
    /// Number of data rows read (all runs, failed included).
    pub fn n_rows_read(&self) -> usize {
        self.n_rows_read
    }
    /// Failed runs, excluded from the fit.
    pub fn failed_runs(&self) -> &[FailedRun] {
        &self.failed
    }
    /// Groups of exact-duplicate runs that were merged.
    pub fn merged_duplicates(&self) -> &[MergedDuplicate] {
        &self.merged
    }
    /// Input column names.
    pub fn input_names(&self) -> &[String] {
        &self.input_names
    }
    /// Output column names.
    pub fn output_names(&self) -> &[String] {
        &self.output_names
    }
    /// Ids of the training points.
    pub fn ids(&self) -> &[String] {
        &self.ids
    }
    /// Data rows behind each training point (several for merged duplicates).
    pub fn source_rows(&self) -> &[Vec<usize>] {
        &self.rows
    }
    /// Input values, one row per training point (original units).
    pub fn x(&self) -> &[Vec<f64>] {
        &self.x
    }
    /// Training points of output `o`: indices into [`TrainingTable::x`], increasing. All points
    /// unless some runs lack that output.
    pub fn output_points(&self, o: usize) -> &[usize] {
        &self.points[o]
    }
    /// Runs lacking each output (one entry per output, in model order; empty lists where none
    /// is missing).
    pub fn missing_outputs(&self) -> &[MissingOutput] {
        &self.missing
    }
    /// Values of output `o` at its training points [`TrainingTable::output_points`] (original
    /// units).
    pub fn y(&self, o: usize) -> &[f64] {
        &self.y[o]
    }
    /// Known sd of output `o` at its training points, if the table had a `<output>_sd` column or
    /// duplicates were merged.
    pub fn y_sd(&self, o: usize) -> Option<&[f64]> {
        self.y_sd[o].as_deref()
    }
    pub(crate) fn parts(&self) -> TableParts<'_> {
        (&self.x, &self.points, &self.y, &self.y_sd)
    }
}

/// (inputs, per-output point indices, per-output values, per-output known sds) of a table.
pub(crate) type TableParts<'a> = (
    &'a [Vec<f64>],
    &'a [Vec<usize>],
    &'a [Vec<f64>],
    &'a [Option<Vec<f64>>],
);

#[derive(Default)]
struct RawRows {
    ids: Vec<String>,
    rows: Vec<usize>,
    x: Vec<Vec<f64>>,
    y: Vec<Vec<f64>>,
    sd: Vec<Vec<Option<f64>>>,
    failed: Vec<FailedRun>,
}

fn all_missing_reason(spec: &TableSpec) -> String {
    if spec.outputs.len() == 1 {
        format!("output '{}' is missing or NaN", spec.outputs[0])
    } else {
        format!(
            "all outputs ({}) are missing or NaN",
            spec.outputs.join(", ")
        )
    }
}

fn validate_spec(spec: &TableSpec) -> Result<(), SurrogateError> {
    if spec.inputs.is_empty() {
        return Err(SurrogateError::InvalidSpec("no input columns given".into()));
    }
    if spec.outputs.is_empty() {
        return Err(SurrogateError::InvalidSpec(
            "no output columns given".into(),
        ));
    }
    let all: Vec<&String> = spec.inputs.iter().chain(spec.outputs.iter()).collect();
    for (i, c) in all.iter().enumerate() {
        if all[..i].contains(c) {
            return Err(SurrogateError::DuplicateColumn {
                column: (*c).clone(),
                context: "in the table specification (inputs and outputs must be distinct)",
            });
        }
    }
    Ok(())
}

fn csv_error(row: usize, e: csv::Error) -> SurrogateError {
    let line = e.position().map(|p| p.line());
    let message = match e.kind() {
        csv::ErrorKind::UnequalLengths {
            expected_len, len, ..
        } => {
            format!("row has {len} fields but the header has {expected_len}")
        }
        csv::ErrorKind::Utf8 { err, .. } => format!("invalid UTF-8: {err}"),
        _ => e.to_string(),
    };
    SurrogateError::MalformedCsv { row, line, message }
}
