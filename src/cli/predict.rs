//! `ejecta predict`: evaluate a trained surrogate at new input points.

use std::fmt::Write as _;
use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use clap::Args;
use surrogates::Surrogate;

use crate::provenance;

/// Arguments of `ejecta predict`.
#[derive(Debug, Args)]
#[command(group(clap::ArgGroup::new("where").required(true).args(["points", "at"])))]
pub struct PredictArgs {
    /// Surrogate written by `ejecta train`.
    #[arg(long, value_name = "MODEL.json")]
    pub model: PathBuf,
    /// CSV with a header naming (at least) the model's input columns, one point per row.
    #[arg(long, value_name = "POINTS.csv", requires = "out")]
    pub points: Option<PathBuf>,
    /// Output CSV: the input columns, then `<output>_mean` and `<output>_sd` for every output
    /// (required with --points; with --at, the row goes to this file instead of stdout).
    #[arg(long, value_name = "PRED.csv")]
    pub out: Option<PathBuf>,
    /// One point as `name=value,…` (every model input); prints one CSV row with header to stdout.
    #[arg(long, value_name = "NAME=VALUE,...", conflicts_with = "points")]
    pub at: Option<String>,
}

/// Runs `ejecta predict`.
pub fn run(args: &PredictArgs) -> Result<()> {
    let model = Surrogate::load(&args.model)
        .with_context(|| format!("cannot load surrogate {}", args.model.display()))?;
    let inputs = model.input_names().to_vec();
    if let Some(o) = &args.out {
        let mut ins: Vec<&std::path::Path> = vec![&args.model];
        if let Some(p) = &args.points {
            ins.push(p);
        }
        provenance::ensure_distinct(o, &ins)?;
    }
    let points = match (&args.at, &args.points, &args.out) {
        (Some(at), _, _) => vec![parse_at(at, &inputs)?],
        (None, Some(p), Some(_)) => read_points(p, &inputs)?,
        _ => bail!("give --points with --out, or --at"),
    };
    let out = args.out.as_ref();
    warn_outside(&model, &points);
    let preds = match model.predict_batch(&points) {
        Ok(p) => p,
        Err(e) => {
            // Name the first point that fails (data rows counted from 1, as `train` does).
            let row = points.iter().position(|x| model.predict(x).is_err());
            match row {
                Some(r) if args.points.is_some() => bail!("data row {}: {e}", r + 1),
                _ => bail!("prediction failed: {e}"),
            }
        }
    };
    let mut s = String::new();
    if let Some(o) = out {
        let _ = writeln!(
            s,
            "# predictions of {} (sha256 {}); ejecta {} commit {}; {}",
            args.model.display(),
            provenance::sha256_file(&args.model)?,
            provenance::VERSION,
            provenance::GIT_COMMIT,
            provenance::now_utc_rfc3339()
        );
        write_rows(&mut s, &model, &points, &preds);
        provenance::write_atomic(o, s.as_bytes())?;
        eprintln!("wrote {} predictions to {}", points.len(), o.display());
    } else {
        write_rows(&mut s, &model, &points, &preds);
        print!("{s}");
    }
    Ok(())
}

fn write_rows(
    s: &mut String,
    model: &Surrogate,
    points: &[Vec<f64>],
    preds: &[Vec<surrogates::Prediction>],
) {
    let mut header: Vec<String> = model.input_names().to_vec();
    for o in model.output_names() {
        header.push(format!("{o}_mean"));
        header.push(format!("{o}_sd"));
    }
    s.push_str(&header.join(","));
    s.push('\n');
    for (x, p) in points.iter().zip(preds) {
        let mut row: Vec<String> = x.iter().map(|v| v.to_string()).collect();
        for q in p {
            row.push(q.mean.to_string());
            row.push(q.variance.max(0.0).sqrt().to_string());
        }
        s.push_str(&row.join(","));
        s.push('\n');
    }
}

/// `a=1,b=2` → values in the model's input order; every input exactly once, nothing else.
fn parse_at(at: &str, inputs: &[String]) -> Result<Vec<f64>> {
    let mut x = vec![None; inputs.len()];
    for part in at.split(',').map(str::trim).filter(|p| !p.is_empty()) {
        let (k, v) = part
            .split_once('=')
            .with_context(|| format!("--at: `{part}` is not NAME=VALUE"))?;
        let k = k.trim();
        let i = inputs.iter().position(|n| n == k).with_context(|| {
            format!(
                "--at: `{k}` is not a model input (inputs: {})",
                inputs.join(", ")
            )
        })?;
        let v: f64 = v
            .trim()
            .parse()
            .ok()
            .filter(|v: &f64| v.is_finite())
            .with_context(|| format!("--at: `{k}` = `{}` is not a finite number", v.trim()))?;
        if x[i].replace(v).is_some() {
            bail!("--at: `{k}` given twice");
        }
    }
    let missing: Vec<&str> = inputs
        .iter()
        .zip(&x)
        .filter(|(_, v)| v.is_none())
        .map(|(n, _)| n.as_str())
        .collect();
    if !missing.is_empty() {
        bail!("--at: missing input(s) {}", missing.join(", "));
    }
    Ok(x.into_iter().flatten().collect())
}

/// Reads the input columns of a points file, naming the row and column of any bad value.
fn read_points(path: &std::path::Path, inputs: &[String]) -> Result<Vec<Vec<f64>>> {
    let mut rdr = csv::ReaderBuilder::new()
        .comment(Some(b'#'))
        .trim(csv::Trim::All)
        .from_path(path)
        .with_context(|| format!("cannot read points file {}", path.display()))?;
    let header = rdr
        .headers()
        .with_context(|| format!("{}: cannot read the header row", path.display()))?
        .clone();
    super::check_unique_columns(path, header.iter())?;
    let cols = inputs
        .iter()
        .map(|n| {
            header.iter().position(|h| h == n).with_context(|| {
                format!(
                    "{}: no column `{n}` (model inputs: {}; file has: {})",
                    path.display(),
                    inputs.join(", "),
                    header.iter().collect::<Vec<_>>().join(", ")
                )
            })
        })
        .collect::<Result<Vec<_>>>()?;
    let mut points = Vec::new();
    for (r, rec) in rdr.records().enumerate() {
        let row = r + 1;
        let rec =
            rec.with_context(|| format!("{}: data row {row}: malformed CSV", path.display()))?;
        let x = cols
            .iter()
            .zip(inputs)
            .map(|(&c, n)| {
                let raw = rec.get(c).unwrap_or("");
                raw.parse::<f64>()
                    .ok()
                    .filter(|v| v.is_finite())
                    .with_context(|| {
                        format!(
                            "{}: data row {row}, column `{n}`: `{raw}` is not a finite number",
                            path.display()
                        )
                    })
            })
            .collect::<Result<Vec<_>>>()?;
        points.push(x);
    }
    if points.is_empty() {
        bail!("{}: no data rows", path.display());
    }
    Ok(points)
}

/// Warns (stderr) when points lie outside the training box, where the surrogate extrapolates.
fn warn_outside(model: &Surrogate, points: &[Vec<f64>]) {
    let bounds = model.input_bounds();
    let n = points
        .iter()
        .filter(|x| x.iter().zip(&bounds).any(|(v, (lo, hi))| v < lo || v > hi))
        .count();
    if n > 0 {
        eprintln!(
            "warning: {n} of {} point(s) lie outside the training range; predictions there extrapolate",
            points.len()
        );
    }
}
