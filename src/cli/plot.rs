//! `ejecta plot`: figures from files other commands wrote.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use clap::{Args, Subcommand};
use inference::plot::corner::{CornerOptions, Series, corner_plot};

/// Arguments of `ejecta plot`.
#[derive(Debug, Args)]
pub struct PlotArgs {
    /// Which figure.
    #[command(subcommand)]
    pub figure: Figure,
}

/// The figures.
#[derive(Debug, Subcommand)]
pub enum Figure {
    /// Corner plot of posterior samples (68 % and 95 % HPD contours, median and 16/84 % lines).
    Corner(CornerArgs),
}

/// Arguments of `ejecta plot corner`.
#[derive(Debug, Args)]
pub struct CornerArgs {
    /// Posterior samples (CSV with a header; `#` lines are comments), e.g. `results/dart/posterior.csv`.
    pub posterior: PathBuf,
    /// Columns to plot, comma-separated [default: every column except step, walker, log_likelihood,
    /// log_posterior].
    #[arg(long, value_delimiter = ',')]
    pub columns: Vec<String>,
    /// Reference values drawn as lines, `name=value,…`.
    #[arg(long, value_name = "NAME=VALUE,...")]
    pub truth: Option<String>,
    /// A second posterior over the same columns, drawn as outlines with a legend.
    #[arg(long, value_name = "OTHER.csv")]
    pub overlay: Option<PathBuf>,
    /// Legend label of the first posterior.
    #[arg(long, default_value = "posterior")]
    pub label: String,
    /// Legend label of the overlay.
    #[arg(long, default_value = "overlay")]
    pub overlay_label: String,
    /// Axis range of a column, `name=lo:hi`, repeatable [default: the samples' range].
    #[arg(long = "range", value_name = "NAME=LO:HI")]
    pub ranges: Vec<String>,
    /// Columns drawn on a log axis, comma-separated [default: positive columns spanning more than two
    /// decades].
    #[arg(long, value_delimiter = ',')]
    pub log: Option<Vec<String>>,
    /// Output PNG.
    #[arg(long, value_name = "F.png")]
    pub out: PathBuf,
}

/// Runs `ejecta plot`.
pub fn run(args: &PlotArgs) -> Result<()> {
    match &args.figure {
        Figure::Corner(c) => corner(c),
    }
}

const BOOKKEEPING: [&str; 4] = ["step", "walker", "log_likelihood", "log_posterior"];

fn corner(args: &CornerArgs) -> Result<()> {
    let mut inputs: Vec<&Path> = vec![&args.posterior];
    if let Some(o) = &args.overlay {
        inputs.push(o);
    }
    crate::provenance::ensure_distinct(&args.out, &inputs)?;
    let (header, data) = read_samples(&args.posterior)?;
    let names: Vec<String> = if args.columns.is_empty() {
        header
            .iter()
            .filter(|h| !BOOKKEEPING.contains(&h.as_str()))
            .cloned()
            .collect()
    } else {
        args.columns.clone()
    };
    super::check_unique_columns(Path::new("--columns"), names.iter().map(String::as_str))?;
    let pick = |header: &[String], data: &[Vec<f64>], file: &Path| -> Result<Vec<Vec<f64>>> {
        names
            .iter()
            .map(|n| {
                header
                    .iter()
                    .position(|h| h == n)
                    .map(|j| data[j].clone())
                    .with_context(|| {
                        format!(
                            "{}: no column `{n}` (columns: {})",
                            file.display(),
                            header.join(", ")
                        )
                    })
            })
            .collect()
    };
    let columns = pick(&header, &data, &args.posterior)?;
    let overlay = match &args.overlay {
        Some(p) => {
            let (h, d) = read_samples(p)?;
            Some(pick(&h, &d, p)?)
        }
        None => None,
    };
    let truths = match &args.truth {
        Some(t) => {
            let mut v = vec![None; names.len()];
            for (k, x) in parse_pairs(t, "--truth")? {
                let j = names
                    .iter()
                    .position(|n| *n == k)
                    .with_context(|| format!("--truth: `{k}` is not a plotted column"))?;
                if !x.is_finite() {
                    bail!("--truth: `{k}` = {x} is not a finite number");
                }
                let (lo, hi) = range_of(&columns[j]);
                if x < lo || x > hi {
                    eprintln!(
                        "warning: --truth {k} = {x} lies outside the samples' range [{lo}, {hi}]; \
                         widen it with --range to see the marker"
                    );
                }
                v[j] = Some(x);
            }
            Some(v)
        }
        None => None,
    };
    let mut ranges = vec![(f64::NAN, f64::NAN); names.len()];
    for r in &args.ranges {
        let (k, span) = r
            .split_once('=')
            .with_context(|| format!("--range `{r}`: expected NAME=LO:HI"))?;
        let (lo, hi) = span
            .split_once(':')
            .and_then(|(a, b)| Some((a.trim().parse::<f64>().ok()?, b.trim().parse::<f64>().ok()?)))
            .filter(|(a, b)| a < b)
            .with_context(|| format!("--range `{r}`: expected NAME=LO:HI with LO < HI"))?;
        let j = names
            .iter()
            .position(|n| n == k.trim())
            .with_context(|| format!("--range: `{k}` is not a plotted column"))?;
        ranges[j] = (lo, hi);
    }
    let log_scale: Vec<bool> = match &args.log {
        Some(list) => {
            for l in list {
                let Some(j) = names.iter().position(|n| n == l) else {
                    bail!("--log: `{l}` is not a plotted column");
                };
                if range_of(&columns[j]).0 <= 0.0 {
                    bail!("--log: column `{l}` has values ≤ 0, which a log axis cannot show");
                }
            }
            names.iter().map(|n| list.contains(n)).collect()
        }
        None => columns.iter().map(|c| spans_decades(c)).collect(),
    };
    for ((name, &(lo, _)), &log) in names.iter().zip(&ranges).zip(&log_scale) {
        if log && lo <= 0.0 {
            bail!(
                "--range {name}: the lower end must be > 0 on a log axis (use --log to choose the axes)"
            );
        }
    }
    corner_plot(
        &args.out,
        &names,
        &Series {
            label: &args.label,
            columns: &columns,
        },
        overlay
            .as_ref()
            .map(|c| Series {
                label: &args.overlay_label,
                columns: c,
            })
            .as_ref(),
        &CornerOptions {
            ranges: Some(ranges),
            log_scale,
            truths,
            title: Some(args.posterior.display().to_string()),
            ..CornerOptions::default()
        },
    )?;
    eprintln!("wrote {}", args.out.display());
    Ok(())
}

/// Positive samples whose range spans more than two decades read better on a log axis.
fn spans_decades(c: &[f64]) -> bool {
    let (lo, hi) = range_of(c);
    lo > 0.0 && hi / lo > 100.0
}

fn range_of(c: &[f64]) -> (f64, f64) {
    c.iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
            (a.min(v), b.max(v))
        })
}

/// `a=1,b=2` pairs.
fn parse_pairs(s: &str, flag: &str) -> Result<Vec<(String, f64)>> {
    s.split(',')
        .map(str::trim)
        .filter(|p| !p.is_empty())
        .map(|p| {
            let (k, v) = p
                .split_once('=')
                .with_context(|| format!("{flag}: `{p}` is not NAME=VALUE"))?;
            let v: f64 = v
                .trim()
                .parse()
                .with_context(|| format!("{flag}: `{p}`: not a number"))?;
            Ok((k.trim().to_string(), v))
        })
        .collect()
}

/// Header and columns of a samples CSV, naming the row and column of a bad value.
fn read_samples(path: &Path) -> Result<(Vec<String>, Vec<Vec<f64>>)> {
    let mut rdr = csv::ReaderBuilder::new()
        .comment(Some(b'#'))
        .trim(csv::Trim::All)
        .from_path(path)
        .with_context(|| format!("cannot read {}", path.display()))?;
    let header: Vec<String> = rdr
        .headers()
        .with_context(|| format!("{}: cannot read the header", path.display()))?
        .iter()
        .map(String::from)
        .collect();
    super::check_unique_columns(path, header.iter().map(String::as_str))?;
    let mut cols = vec![Vec::new(); header.len()];
    for (r, rec) in rdr.records().enumerate() {
        let rec =
            rec.with_context(|| format!("{}: data row {}: malformed CSV", path.display(), r + 1))?;
        for (j, v) in rec.iter().enumerate() {
            let x: f64 = v.parse().with_context(|| {
                format!(
                    "{}: data row {}, column `{}`: `{v}` is not a number",
                    path.display(),
                    r + 1,
                    header[j]
                )
            })?;
            cols[j].push(x);
        }
    }
    if cols.first().is_none_or(Vec::is_empty) {
        bail!("{}: no samples", path.display());
    }
    Ok((header, cols))
}
