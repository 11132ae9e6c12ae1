//! Figures drawn by the command line (PNG via plotters; fonts are embedded, so no system fonts are
//! needed — see `inference::plot::ensure_fonts`).

pub mod cone;
pub mod energy;
pub mod history;
pub mod launch;
pub mod loo;
pub mod runs;
pub mod slice;

use std::path::{Path, PathBuf};

use plotters::chart::{ChartContext, SeriesLabelPosition};
use plotters::coord::CoordTranslate;
use plotters::coord::cartesian::Cartesian2d;
use plotters::coord::ranged1d::{Ranged, ValueFormatter};
use plotters::prelude::{BLACK, Color, DrawingBackend, WHITE};

/// A plotters error as an `anyhow` error.
pub(crate) fn plot_err<E: std::fmt::Debug>(e: E) -> anyhow::Error {
    anyhow::anyhow!("plotting failed: {e:?}")
}

/// The legend box of the run figures: series labels at `position` on a light background.
pub(crate) fn draw_legend<'a, DB, CT>(
    chart: &mut ChartContext<'a, DB, CT>,
    position: SeriesLabelPosition,
) -> anyhow::Result<()>
where
    DB: DrawingBackend + 'a,
    CT: CoordTranslate,
{
    chart
        .configure_series_labels()
        .position(position)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK.mix(0.5))
        .label_font(("sans-serif", 13))
        .draw()
        .map_err(plot_err)
}

/// The mesh of a panel against time after impact, with the run figures' tick labels.
pub(crate) fn time_mesh<DB: DrawingBackend, X, Y>(
    chart: &mut ChartContext<'_, DB, Cartesian2d<X, Y>>,
    y_desc: &str,
) -> anyhow::Result<()>
where
    X: Ranged<ValueType = f64> + ValueFormatter<f64>,
    Y: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    chart
        .configure_mesh()
        .max_light_lines(0)
        .x_desc("time after impact (s)")
        .y_desc(y_desc)
        .x_label_formatter(&|v| tick_label(*v, 3, 1e-3, 1e5))
        .y_label_formatter(&|v| tick_label(*v, 3, 1e-2, 1e4))
        .draw()
        .map_err(plot_err)
}

/// The temporary file a figure is drawn to before the rename onto `path`; it keeps the `.png`
/// extension, from which plotters picks the encoder.
fn temp_png(path: &Path) -> PathBuf {
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    path.with_file_name(format!("{stem}.tmp.png"))
}

/// Finishes an atomic figure write: on success renames `tmp` onto `path`; on failure (of the
/// drawing, `drawn`, or of the rename) removes `tmp`, so no half-written figure is left behind.
fn commit_png(tmp: &Path, path: &Path, drawn: anyhow::Result<()>) -> anyhow::Result<()> {
    let result = drawn.and_then(|()| {
        std::fs::rename(tmp, path)
            .map_err(|e| anyhow::anyhow!("cannot write {}: {e}", path.display()))
    });
    if result.is_err() {
        let _ = std::fs::remove_file(tmp);
    }
    result
}

/// Draws a figure into the PNG `path` atomically: embeds the fonts, lets `draw` write the
/// temporary file it is given, and renames that onto `path` (removing it on failure).
pub(crate) fn draw_png(
    path: &Path,
    draw: impl FnOnce(&Path) -> anyhow::Result<()>,
) -> anyhow::Result<()> {
    inference::plot::ensure_fonts()?;
    let tmp = temp_png(path);
    let drawn = draw(&tmp);
    commit_png(&tmp, path, drawn)
}

/// Tick or legend label of `v` with `decimals` decimals and trailing zeros trimmed, or in exponent
/// form when |v| lies outside [`small`, `large`).
pub(crate) fn tick_label(v: f64, decimals: usize, small: f64, large: f64) -> String {
    let a = v.abs();
    if a != 0.0 && !(small..large).contains(&a) {
        format!("{v:.1e}")
    } else {
        format!("{v:.decimals$}")
            .trim_end_matches('0')
            .trim_end_matches('.')
            .to_string()
    }
}

/// Opens a CSV file for figures (`#` comment lines, trimmed cells) and reads its header; errors
/// name the file.
pub(crate) fn open_csv(path: &Path) -> anyhow::Result<(csv::Reader<std::fs::File>, Vec<String>)> {
    use anyhow::Context;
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
    Ok((rdr, header))
}

/// The indices in `header` of the columns `names`; an error names the file, the missing
/// column and the columns there are.
pub(crate) fn column_indices(
    path: &Path,
    header: &[String],
    names: &[&str],
) -> anyhow::Result<Vec<usize>> {
    names
        .iter()
        .map(|name| {
            header.iter().position(|h| h == name).ok_or_else(|| {
                anyhow::anyhow!(
                    "{}: no `{name}` column (columns: {})",
                    path.display(),
                    header.join(", ")
                )
            })
        })
        .collect()
}

/// Checks that the time `t` of data row `row` (1-based) is finite and later than `previous`;
/// the error names the file, the row and the column.
pub(crate) fn check_time(
    path: &Path,
    row: usize,
    column: &str,
    t: f64,
    previous: f64,
) -> anyhow::Result<()> {
    if !t.is_finite() {
        anyhow::bail!(
            "{}: data row {row}, column `{column}`: {t} is not finite",
            path.display()
        );
    }
    if t <= previous {
        anyhow::bail!(
            "{}: data row {row}: {column} = {t} does not increase",
            path.display()
        );
    }
    Ok(())
}

/// The cells of columns `cols` (indices into `header`) of every data row of `rdr`, as numbers
/// (`NaN` and `inf` accepted), row by row; errors name the file, the data row and the column.
pub(crate) fn numeric_rows(
    path: &Path,
    mut rdr: csv::Reader<std::fs::File>,
    header: &[String],
    cols: &[usize],
) -> anyhow::Result<Vec<Vec<f64>>> {
    use anyhow::Context;
    let mut rows = Vec::new();
    for (r, rec) in rdr.records().enumerate() {
        let rec =
            rec.with_context(|| format!("{}: data row {}: malformed CSV", path.display(), r + 1))?;
        let row = cols
            .iter()
            .map(|&j| {
                let text = rec.get(j).unwrap_or("");
                text.parse::<f64>().map_err(|_| {
                    anyhow::anyhow!(
                        "{}: data row {}, column `{}`: `{text}` is not a number",
                        path.display(),
                        r + 1,
                        header[j]
                    )
                })
            })
            .collect::<anyhow::Result<Vec<f64>>>()?;
        rows.push(row);
    }
    Ok(rows)
}

/// The smallest and largest finite values (`(inf, -inf)` when there are none).
pub(crate) fn finite_range<'a>(v: impl Iterator<Item = &'a f64>) -> (f64, f64) {
    v.filter(|x| x.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
            (a.min(x), b.max(x))
        })
}

/// A time axis over the output times `t` with 3 % margins (1 s wide for a single time).
pub(crate) fn time_axis<'a>(t: impl Iterator<Item = &'a f64>) -> (f64, f64) {
    let (lo, hi) = finite_range(t);
    let hi = if hi > lo { hi } else { lo + 1.0 };
    (lo - 0.03 * (hi - lo), hi + 0.03 * (hi - lo))
}
