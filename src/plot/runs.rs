//! Scatter figure of a campaign's training table (`ejecta plot runs`): one column against another,
//! with optional error bars, colour by a third column and the β(ρB) band that the observed DART
//! deflection implies through the momentum balance (cf. Raducan et al. 2024, Fig. 1; Cheng et al.
//! 2023, Fig. 3).

use std::path::{Path, PathBuf};

use inference::{Likelihood, Prior};
use plotters::coord::Shift;
use plotters::coord::ranged1d::{AsRangedCoord, ValueFormatter};
use plotters::prelude::*;

use crate::invert::derived::MomentumBalance;
use crate::invert::forward::DELTA_V;
use crate::invert::obsfile::ObsFile;

/// What can go wrong reading a table, choosing its points or drawing them.
#[derive(Debug, thiserror::Error)]
pub enum RunsPlotError {
    /// The table cannot be opened or is not CSV.
    #[error("{path}: {message}")]
    Read {
        /// The table.
        path: PathBuf,
        /// What failed.
        message: String,
    },
    /// A requested column is not in the header.
    #[error("{path}: no column `{column}` (columns: {available})")]
    MissingColumn {
        /// The table.
        path: PathBuf,
        /// The column asked for.
        column: String,
        /// The header, comma-separated.
        available: String,
    },
    /// A cell of a plotted column is neither a number nor empty.
    #[error("{path}: data row {row}, column `{column}`: `{value}` is not a number")]
    NonNumeric {
        /// The table.
        path: PathBuf,
        /// 1-based data row.
        row: usize,
        /// The column.
        column: String,
        /// The cell.
        value: String,
    },
    /// No row survives the selection.
    #[error("{path}: nothing to plot ({why})")]
    NothingToPlot {
        /// The table.
        path: PathBuf,
        /// Why every row was skipped.
        why: String,
    },
    /// The observation file lacks what the β(ρB) band needs.
    #[error("{path}: {message}")]
    Band {
        /// The observation file.
        path: PathBuf,
        /// What is missing.
        message: String,
    },
    /// Plotters failed, or the PNG could not be written.
    #[error("{0}")]
    Draw(String),
}

/// A training table as text cells (a header row; `#` lines are comments).
#[derive(Debug, Clone)]
pub struct RunTable {
    /// Where it was read from.
    pub path: PathBuf,
    /// Column names.
    pub header: Vec<String>,
    /// Data rows, one cell per column.
    pub rows: Vec<Vec<String>>,
}

impl RunTable {
    /// Reads the table at `path`.
    pub fn read(path: &Path) -> Result<RunTable, RunsPlotError> {
        let read_err = |message: String| RunsPlotError::Read {
            path: path.to_path_buf(),
            message,
        };
        let mut rdr = csv::ReaderBuilder::new()
            .comment(Some(b'#'))
            .trim(csv::Trim::All)
            .from_path(path)
            .map_err(|e| read_err(format!("cannot read: {e}")))?;
        let header: Vec<String> = rdr
            .headers()
            .map_err(|e| read_err(format!("cannot read the header: {e}")))?
            .iter()
            .map(String::from)
            .collect();
        let mut rows = Vec::new();
        for (r, rec) in rdr.records().enumerate() {
            let rec =
                rec.map_err(|e| read_err(format!("data row {}: malformed CSV: {e}", r + 1)))?;
            rows.push(rec.iter().map(String::from).collect());
        }
        Ok(RunTable {
            path: path.to_path_buf(),
            header,
            rows,
        })
    }

    fn column(&self, name: &str) -> Result<usize, RunsPlotError> {
        self.header
            .iter()
            .position(|h| h == name)
            .ok_or_else(|| RunsPlotError::MissingColumn {
                path: self.path.clone(),
                column: name.to_string(),
                available: self.header.join(", "),
            })
    }
}

/// The columns of a figure.
#[derive(Debug, Clone, Copy)]
pub struct RunsColumns<'a> {
    /// Horizontal axis.
    pub x: &'a str,
    /// Vertical axis.
    pub y: &'a str,
    /// Half-length of the vertical error bars (e.g. `beta_sd`).
    pub yerr: Option<&'a str>,
    /// Colour of the points.
    pub color: Option<&'a str>,
}

/// The rows of a table that can be drawn.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RunPoints {
    /// Horizontal coordinates.
    pub x: Vec<f64>,
    /// Vertical coordinates.
    pub y: Vec<f64>,
    /// Error-bar half-lengths, when asked for.
    pub yerr: Option<Vec<f64>>,
    /// Colour values, when asked for.
    pub color: Option<Vec<f64>>,
    /// Skipped rows: a reason and how many rows it applies to, in first-seen order.
    pub skipped: Vec<(String, usize)>,
}

/// Picks the rows with status `ok` (every row when there is no `status` column) whose plotted cells
/// are finite numbers (and, on a log axis, positive). Empty, `NaN` and infinite cells skip the
/// row; any other non-number is an error naming the row and column.
pub fn select_points(
    table: &RunTable,
    cols: &RunsColumns,
    axes: LogAxes,
) -> Result<RunPoints, RunsPlotError> {
    let status = table.header.iter().position(|h| h == "status");
    let mut wanted = vec![
        (cols.x, table.column(cols.x)?),
        (cols.y, table.column(cols.y)?),
    ];
    for c in [cols.yerr, cols.color].into_iter().flatten() {
        wanted.push((c, table.column(c)?));
    }
    let mut points = RunPoints {
        yerr: cols.yerr.map(|_| Vec::new()),
        color: cols.color.map(|_| Vec::new()),
        ..RunPoints::default()
    };
    let mut skip = |reason: String| match points_skip(&mut points.skipped, &reason) {
        Some(n) => *n += 1,
        None => points.skipped.push((reason, 1)),
    };
    let mut kept: Vec<Vec<f64>> = Vec::new();
    'rows: for (r, row) in table.rows.iter().enumerate() {
        let cell = |j: usize| row.get(j).map_or("", String::as_str);
        if let Some(s) = status {
            let st = cell(s);
            if st != "ok" {
                skip(format!("status `{st}`"));
                continue;
            }
        }
        let mut values = Vec::with_capacity(wanted.len());
        for &(name, j) in &wanted {
            let text = cell(j);
            let v = if text.is_empty() {
                f64::NAN
            } else {
                text.parse::<f64>().map_err(|_| RunsPlotError::NonNumeric {
                    path: table.path.clone(),
                    row: r + 1,
                    column: name.to_string(),
                    value: text.to_string(),
                })?
            };
            if !v.is_finite() {
                skip(format!("`{name}` not finite"));
                continue 'rows;
            }
            values.push(v);
        }
        if axes.x && values[0] <= 0.0 {
            skip(format!("`{}` ≤ 0 on a log axis", cols.x));
            continue;
        }
        if axes.y && values[1] <= 0.0 {
            skip(format!("`{}` ≤ 0 on a log axis", cols.y));
            continue;
        }
        kept.push(values);
    }
    if kept.is_empty() {
        let why = if points.skipped.is_empty() {
            "no data rows".to_string()
        } else {
            describe_skipped(&points.skipped)
        };
        return Err(RunsPlotError::NothingToPlot {
            path: table.path.clone(),
            why,
        });
    }
    for v in kept {
        points.x.push(v[0]);
        points.y.push(v[1]);
        let mut k = 2;
        if let Some(e) = points.yerr.as_mut() {
            e.push(v[k].abs());
            k += 1;
        }
        if let Some(c) = points.color.as_mut() {
            c.push(v[k]);
        }
    }
    Ok(points)
}

fn points_skip<'a>(skipped: &'a mut [(String, usize)], reason: &str) -> Option<&'a mut usize> {
    skipped
        .iter_mut()
        .find(|(r, _)| r == reason)
        .map(|(_, n)| n)
}

/// "3 rows: status `pending`; 1 row: `beta` not finite".
pub fn describe_skipped(skipped: &[(String, usize)]) -> String {
    skipped
        .iter()
        .map(|(why, n)| format!("{n} row{}: {why}", if *n == 1 { "" } else { "s" }))
        .collect::<Vec<_>>()
        .join("; ")
}

/// β as a function of bulk density implied by an observed along-track Δv_T through the momentum
/// balance Δv_T = (m/M)[U_T + (β − 1)K], M = ρB V (Cheng et al. 2023, Eq. 1), with the constants,
/// the Δv_T observation and the mean volume of an observation file.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChengBand {
    /// The momentum-balance constants (`[impact]`).
    pub balance: MomentumBalance,
    /// Target volume V (m³): the mean of the volume nuisance prior.
    pub volume_m3: f64,
    /// Observed Δv_T (m/s, signed).
    pub delta_v_mps: f64,
    /// Its 1σ (m/s).
    pub sigma_mps: f64,
}

impl ChengBand {
    /// Takes the `[impact]` constants, the Gaussian `delta_v_along_track_mps` observation and the
    /// mean of the volume nuisance prior from `obs`.
    pub fn from_obs(obs: &ObsFile) -> Result<ChengBand, RunsPlotError> {
        let err = |message: String| RunsPlotError::Band {
            path: obs.path.clone(),
            message,
        };
        let imp = obs
            .impact
            .as_ref()
            .ok_or_else(|| err("no [impact] table (momentum-balance constants)".into()))?;
        let (delta_v_mps, sigma_mps) = obs
            .observations
            .iter()
            .find_map(|(o, _)| match o.likelihood {
                Likelihood::Gaussian { value, sigma } if o.quantity == DELTA_V => {
                    Some((value, sigma))
                }
                _ => None,
            })
            .ok_or_else(|| err(format!("no gaussian observation of `{DELTA_V}`")))?;
        let volume_name = obs
            .bulk_density
            .as_ref()
            .map_or("volume_m3", |b| b.volume_parameter.as_str());
        let volume_m3 = obs
            .nuisance
            .iter()
            .find(|(n, _)| n == volume_name)
            .and_then(|(_, p)| match *p {
                Prior::Normal { mean, .. } | Prior::TruncatedNormal { mean, .. } => Some(mean),
                _ => None,
            })
            .filter(|v| v.is_finite() && *v > 0.0)
            .ok_or_else(|| {
                err(format!(
                    "no normal nuisance prior `{volume_name}` with a positive mean (the volume)"
                ))
            })?;
        Ok(ChengBand {
            balance: MomentumBalance {
                spacecraft_mass_kg: *imp.spacecraft_mass_kg.get_ref(),
                u_along_track_m_s: imp.u_along_track_m_s,
                ejecta_geometry_k_m_s: imp.ejecta_geometry_k_m_s,
            },
            volume_m3,
            delta_v_mps,
            sigma_mps,
        })
    }

    /// β at bulk density `rho_kgm3` that reproduces Δv_T + `n_sigma`·σ. Δv_T is linear in β, so the
    /// balance evaluated at β = 1 and β = 2 inverts it exactly.
    pub fn beta(&self, rho_kgm3: f64, n_sigma: f64) -> f64 {
        let mass = rho_kgm3 * self.volume_m3;
        let dv = |b: f64| self.balance.delta_v_along_track(b, 0.0, mass, 0.0).0;
        let (at1, slope) = (dv(1.0), dv(2.0) - dv(1.0));
        1.0 + (self.delta_v_mps + n_sigma * self.sigma_mps - at1) / slope
    }

    /// The β interval at `rho_kgm3` for Δv_T ± `n_sigma`·σ, lower end first.
    pub fn interval(&self, rho_kgm3: f64, n_sigma: f64) -> (f64, f64) {
        let (a, b) = (self.beta(rho_kgm3, -n_sigma), self.beta(rho_kgm3, n_sigma));
        (a.min(b), a.max(b))
    }
}

/// Which axes are log-scaled.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct LogAxes {
    /// Horizontal axis.
    pub x: bool,
    /// Vertical axis.
    pub y: bool,
}

/// What `runs_figure` draws.
#[derive(Debug, Clone, Copy)]
pub struct RunsFigure<'a> {
    /// Title.
    pub title: &'a str,
    /// The columns (axis, colour-bar and legend labels).
    pub columns: RunsColumns<'a>,
    /// The points.
    pub points: &'a RunPoints,
    /// Log-scaled axes.
    pub log: LogAxes,
    /// β(ρB) band over the horizontal axis.
    pub band: Option<&'a ChengBand>,
}

/// Size of the PNG (pixels).
pub const FIGURE_SIZE: (u32, u32) = (900, 650);

/// Draws the figure into a PNG at `path`, atomically (a temporary file renamed onto `path`).
pub fn runs_figure(path: &Path, fig: &RunsFigure) -> Result<(), RunsPlotError> {
    super::draw_png(path, |tmp| draw(tmp, fig).map_err(anyhow::Error::from))
        .map_err(|e| RunsPlotError::Draw(format!("{e:#}")))
}

fn draw(path: &Path, fig: &RunsFigure) -> Result<(), RunsPlotError> {
    let root = BitMapBackend::new(path, FIGURE_SIZE).into_drawing_area();
    root.fill(&WHITE).map_err(draw_err)?;
    let root = root
        .titled(fig.title, ("sans-serif", 20))
        .map_err(draw_err)?;
    let (main, bar) = match &fig.points.color {
        Some(_) => {
            let (m, b) = root.split_horizontally(FIGURE_SIZE.0 - 110);
            (m, Some(b))
        }
        None => (root.clone(), None),
    };
    let crange = fig.points.color.as_deref().map(ColourScale::of);
    draw_main(&main, fig, crange)?;
    if let (Some(area), Some(cr), Some(name)) = (bar, crange, fig.columns.color) {
        if cr.log {
            draw_colour_bar(
                &area,
                cr,
                (cr.lo..cr.hi).log_scale(),
                &format!("{name} [log]"),
            )?;
        } else {
            draw_colour_bar(&area, cr, cr.lo..cr.hi, name)?;
        }
    }
    root.present()
        .map_err(|e| RunsPlotError::Draw(format!("cannot write {}: {e:?}", path.display())))
}

fn draw_err<E: std::fmt::Debug>(e: E) -> RunsPlotError {
    RunsPlotError::Draw(format!("plotting failed: {e:?}"))
}

fn range<'a>(v: impl Iterator<Item = &'a f64>) -> (f64, f64) {
    v.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
        (a.min(x), b.max(x))
    })
}

/// `(lo, hi)` widened by `pad` of its span, or by a unit-scale margin when it is a single value.
fn padded((lo, hi): (f64, f64), pad: f64) -> (f64, f64) {
    if hi - lo <= 0.0 {
        let m = 0.1 * lo.abs().max(1e-12);
        (lo - m, hi + m)
    } else {
        let p = pad * (hi - lo);
        (lo - p, hi + p)
    }
}

/// Viridis colour map (matplotlib), linear between five of its stops; `t` in [0, 1].
fn viridis(t: f64) -> RGBColor {
    const STOPS: [(f64, f64, f64); 5] = [
        (68.0, 1.0, 84.0),
        (59.0, 82.0, 139.0),
        (33.0, 145.0, 140.0),
        (94.0, 201.0, 98.0),
        (253.0, 231.0, 37.0),
    ];
    let s = t.clamp(0.0, 1.0) * 4.0;
    let k = (s.floor() as usize).min(3);
    let f = s - k as f64;
    let (a, b) = (STOPS[k], STOPS[k + 1]);
    let mix = |p: f64, q: f64| (p + f * (q - p)).round() as u8;
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

fn label(v: f64) -> String {
    super::tick_label(v, 3, 1e-2, 1e5)
}

fn draw_main(
    area: &DrawingArea<BitMapBackend, Shift>,
    fig: &RunsFigure,
    crange: Option<ColourScale>,
) -> Result<(), RunsPlotError> {
    let p = fig.points;
    // The horizontal range is padded, and the band sampled, evenly in the axis' own scale.
    let (tx, untx) = axis_maps(fig.log.x);
    let (mut xlo, mut xhi) = padded(
        range(p.x.iter().map(|v| tx(*v)).collect::<Vec<_>>().iter()),
        0.05,
    );
    if fig.log.x {
        (xlo, xhi) = whole_decades(xlo, xhi);
    }
    let samples: Vec<f64> = (0..=100)
        .map(|i| untx(xlo + (xhi - xlo) * f64::from(i) / 100.0))
        .collect();
    let band: Option<Vec<BandSample>> = fig.band.map(|b| {
        samples
            .iter()
            .map(|&rho| BandSample {
                x: rho,
                sigma2: b.interval(rho, 2.0),
                sigma1: b.interval(rho, 1.0),
                centre: b.beta(rho, 0.0),
            })
            .collect()
    });
    let mut ys: Vec<f64> = Vec::new();
    for i in 0..p.y.len() {
        let e = p.yerr.as_ref().map_or(0.0, |e| e[i]);
        ys.push(p.y[i] - e);
        ys.push(p.y[i] + e);
    }
    if let Some(b) = &band {
        ys.extend(b.iter().flat_map(|s| [s.sigma2.0, s.sigma2.1]));
    }
    let (ty, unty) = axis_maps(fig.log.y);
    // On a log axis the range is that of the points (error bars reaching zero or below are cut
    // at the axis, as is a band below the lowest point's decade).
    let yspan = if fig.log.y {
        let lo = p.y.iter().copied().fold(f64::INFINITY, f64::min);
        let ys: Vec<f64> = ys.iter().filter(|&&v| v >= lo).map(|v| ty(*v)).collect();
        let (a, b) = padded(range(ys.iter()), 0.05);
        whole_decades(a, b)
    } else {
        padded(range(ys.iter()), 0.05)
    };
    let fraction = |x: f64, y: f64| {
        (
            (tx(x) - xlo) / (xhi - xlo),
            (ty(y) - yspan.0) / (yspan.1 - yspan.0),
        )
    };
    let points: Vec<(f64, f64)> = (0..p.x.len()).map(|i| fraction(p.x[i], p.y[i])).collect();
    let curve: Vec<(f64, f64)> = band.as_ref().map_or_else(Vec::new, |b| {
        b.iter().map(|s| fraction(s.x, s.centre)).collect()
    });
    let legend = legend_corner(&points, &curve, if band.is_some() { 4 } else { 1 });
    let (ylo, yhi) = (unty(yspan.0), unty(yspan.1));
    let (xlo, xhi) = (untx(xlo), untx(xhi));
    let band = band.as_deref();
    let frame = Frame {
        y_floor: ylo,
        band,
        legend,
    };
    match (fig.log.x, fig.log.y) {
        (false, false) => draw_chart(area, fig, crange, xlo..xhi, ylo..yhi, frame),
        (true, false) => draw_chart(area, fig, crange, (xlo..xhi).log_scale(), ylo..yhi, frame),
        (false, true) => draw_chart(area, fig, crange, xlo..xhi, (ylo..yhi).log_scale(), frame),
        (true, true) => draw_chart(
            area,
            fig,
            crange,
            (xlo..xhi).log_scale(),
            (ylo..yhi).log_scale(),
            frame,
        ),
    }
}

/// What [`draw_chart`] draws besides the points: the lowest value of the vertical axis (where
/// error bars are cut), the Cheng band, and the legend's corner.
struct Frame<'a> {
    y_floor: f64,
    band: Option<&'a [BandSample]>,
    legend: SeriesLabelPosition,
}

/// The plot corner for a legend of `rows` entries with the fewest points under it, then the
/// fewest samples of the band's centre line (`curve`), from positions as fractions of the axes
/// (0 at the left and bottom), so that the legend hides no run where a free corner exists. The
/// legend box is taken as 45 % of the width and 6 % of the height per entry plus 4 %; ties go to
/// the first of upper left, upper right, lower left, lower right.
fn legend_corner(points: &[(f64, f64)], curve: &[(f64, f64)], rows: usize) -> SeriesLabelPosition {
    let (w, h) = (0.45, 0.06 * rows as f64 + 0.04);
    let count = |set: &[(f64, f64)], left: bool, upper: bool| {
        set.iter()
            .filter(|(fx, fy)| {
                (if left { *fx <= w } else { *fx >= 1.0 - w })
                    && (if upper { *fy >= 1.0 - h } else { *fy <= h })
            })
            .count()
    };
    let under = |left: bool, upper: bool| (count(points, left, upper), count(curve, left, upper));
    [
        (SeriesLabelPosition::UpperLeft, true, true),
        (SeriesLabelPosition::UpperRight, false, true),
        (SeriesLabelPosition::LowerLeft, true, false),
        (SeriesLabelPosition::LowerRight, false, false),
    ]
    .into_iter()
    .min_by_key(|&(_, left, upper)| under(left, upper))
    .map_or(SeriesLabelPosition::UpperLeft, |(corner, _, _)| corner)
}

/// The maps from a value to its axis-scale coordinate and back (log10 on a log axis).
fn axis_maps(log: bool) -> (AxisMap, AxisMap) {
    if log {
        (f64::log10, |v| 10f64.powf(v))
    } else {
        (|v| v, |v| v)
    }
}

/// A log axis labels only powers of ten: within less than a decade it would show none or one, so
/// an axis-scale range `(lo, hi)` narrower than a decade is widened to the enclosing decades.
fn whole_decades(lo: f64, hi: f64) -> (f64, f64) {
    if hi - lo < 1.0 {
        (lo.floor(), hi.ceil().max(lo.floor() + 1.0))
    } else {
        (lo, hi)
    }
}

/// A value to its axis-scale coordinate (log10 on a log axis), or back.
type AxisMap = fn(f64) -> f64;

/// Which interval of a band sample a shaded band spans.
type BandInterval = fn(&BandSample) -> (f64, f64);

/// The β(ρB) band at one bulk density.
struct BandSample {
    x: f64,
    sigma2: (f64, f64),
    sigma1: (f64, f64),
    centre: f64,
}

/// Draws the chart; `frame.y_floor` is the lower end of the vertical axis, where error bars that reach
/// below it are cut.
fn draw_chart<X, Y>(
    area: &DrawingArea<BitMapBackend, Shift>,
    fig: &RunsFigure,
    crange: Option<ColourScale>,
    x_axis: X,
    y_axis: Y,
    frame: Frame,
) -> Result<(), RunsPlotError>
where
    X: AsRangedCoord<Value = f64>,
    X::CoordDescType: Ranged<ValueType = f64> + ValueFormatter<f64>,
    Y: AsRangedCoord<Value = f64>,
    Y::CoordDescType: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    let p = fig.points;
    let Frame {
        y_floor,
        band,
        legend,
    } = frame;
    let xfmt = |v: &f64| label(*v);
    let yfmt = |v: &f64| label(*v);
    let scale = |log: bool| if log { " [log axis]" } else { "" };
    let mut chart = ChartBuilder::on(area)
        .margin(15)
        .x_label_area_size(50)
        .y_label_area_size(70)
        .build_cartesian_2d(x_axis, y_axis)
        .map_err(draw_err)?;
    chart
        .configure_mesh()
        .max_light_lines(0)
        .x_desc(format!("{}{}", fig.columns.x, scale(fig.log.x)))
        .y_desc(format!("{}{}", fig.columns.y, scale(fig.log.y)))
        .x_label_formatter(&xfmt)
        .y_label_formatter(&yfmt)
        .label_style(("sans-serif", 15))
        .axis_desc_style(("sans-serif", 17))
        .draw()
        .map_err(draw_err)?;
    if let Some(b) = band {
        let orange = RGBColor(230, 120, 20);
        let bands: [(f64, &str, BandInterval); 2] =
            [(0.15, "±2σ", |s| s.sigma2), (0.35, "±1σ", |s| s.sigma1)];
        for (alpha, name, interval) in bands {
            let mut poly: Vec<(f64, f64)> = b.iter().map(|s| (s.x, interval(s).0)).collect();
            poly.extend(b.iter().rev().map(|s| (s.x, interval(s).1)));
            chart
                .draw_series(std::iter::once(Polygon::new(
                    poly,
                    orange.mix(alpha).filled(),
                )))
                .map_err(draw_err)?
                .label(format!(
                    "β(ρB) from observed Δv_T {name} (Cheng et al. 2023)"
                ))
                .legend(move |(x, y)| {
                    Rectangle::new([(x, y - 6), (x + 18, y + 6)], orange.mix(alpha).filled())
                });
        }
        chart
            .draw_series(LineSeries::new(
                b.iter().map(|s| (s.x, s.centre)),
                orange.stroke_width(2),
            ))
            .map_err(draw_err)?
            .label("β(ρB) at the observed Δv_T")
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 18, y)], orange.stroke_width(2)));
    }
    let blue = RGBColor(31, 119, 180);
    // With a colour column the points' colours are on the colour bar; the legend shows grey.
    let legend_fill = if p.color.is_some() {
        RGBColor(150, 150, 150)
    } else {
        blue
    };
    let colour = |i: usize| -> RGBColor {
        match (&p.color, crange) {
            (Some(c), Some(scale)) => viridis(scale.fraction(c[i])),
            _ => blue,
        }
    };
    if let Some(e) = &p.yerr {
        // A vertical segment with 8-pixel caps at both ends.
        let style = BLACK.mix(0.6).stroke_width(1);
        let cap = move |x: f64, y: f64| {
            EmptyElement::at((x, y)) + PathElement::new([(-4, 0), (4, 0)], style)
        };
        let low = |i: usize| (p.y[i] - e[i]).max(y_floor);
        chart
            .draw_series((0..p.x.len()).map(|i| {
                let x = p.x[i];
                PathElement::new([(x, low(i)), (x, p.y[i] + e[i])], style)
            }))
            .map_err(draw_err)?;
        chart
            .draw_series((0..p.x.len()).flat_map(|i| {
                let x = p.x[i];
                [cap(x, low(i)), cap(x, p.y[i] + e[i])]
            }))
            .map_err(draw_err)?;
    }
    let n = p.x.len();
    let point_label = match fig.columns.yerr {
        Some(e) => format!("SPH runs ({n}), error bars ±{e}"),
        None => format!("SPH runs ({n})"),
    };
    chart
        .draw_series((0..n).map(|i| {
            EmptyElement::at((p.x[i], p.y[i]))
                + Circle::new((0, 0), 5, colour(i).filled())
                + Circle::new((0, 0), 5, BLACK.stroke_width(1))
        }))
        .map_err(draw_err)?
        .label(point_label)
        .legend(move |(x, y)| Circle::new((x + 9, y), 5, legend_fill.filled()));
    chart
        .configure_series_labels()
        .position(legend)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK.mix(0.4))
        .label_font(("sans-serif", 14))
        .draw()
        .map_err(draw_err)?;
    Ok(())
}

/// The colour column's range; positive values spanning more than two decades (e.g. cohesion,
/// sampled log-uniformly) are coloured by their logarithm.
#[derive(Debug, Clone, Copy)]
struct ColourScale {
    lo: f64,
    hi: f64,
    log: bool,
}

impl ColourScale {
    fn of(values: &[f64]) -> ColourScale {
        let (lo, hi) = padded(range(values.iter()), 0.0);
        ColourScale {
            lo,
            hi,
            log: lo > 0.0 && hi / lo > 100.0,
        }
    }

    /// Position of `v` on the colour map, 0 at `lo` and 1 at `hi`.
    fn fraction(&self, v: f64) -> f64 {
        if self.log {
            (v / self.lo).ln() / (self.hi / self.lo).ln()
        } else {
            (v - self.lo) / (self.hi - self.lo)
        }
    }

    /// The value at position `t` on the colour map.
    fn value(&self, t: f64) -> f64 {
        if self.log {
            self.lo * (self.hi / self.lo).powf(t)
        } else {
            self.lo + t * (self.hi - self.lo)
        }
    }
}

fn draw_colour_bar<Y>(
    area: &DrawingArea<BitMapBackend, Shift>,
    scale: ColourScale,
    y_axis: Y,
    name: &str,
) -> Result<(), RunsPlotError>
where
    Y: AsRangedCoord<Value = f64>,
    Y::CoordDescType: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    let mut chart = ChartBuilder::on(area)
        .margin_top(15)
        .margin_bottom(65)
        .margin_right(5)
        .y_label_area_size(60)
        .build_cartesian_2d(0.0..1.0, y_axis)
        .map_err(draw_err)?;
    let yfmt = |v: &f64| label(*v);
    chart
        .configure_mesh()
        .disable_x_mesh()
        .disable_x_axis()
        .max_light_lines(0)
        .y_desc(name)
        .y_label_formatter(&yfmt)
        .label_style(("sans-serif", 13))
        .axis_desc_style(("sans-serif", 15))
        .draw()
        .map_err(draw_err)?;
    let steps = 100;
    chart
        .draw_series((0..steps).map(|k| {
            let a = scale.value(f64::from(k) / f64::from(steps));
            let b = scale.value(f64::from(k + 1) / f64::from(steps));
            let t = (f64::from(k) + 0.5) / f64::from(steps);
            Rectangle::new([(0.0, a), (1.0, b)], viridis(t).filled())
        }))
        .map_err(draw_err)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn colour_scale_is_logarithmic_over_decades() {
        let log = ColourScale::of(&[0.1, 3.0, 1000.0]);
        assert!(log.log);
        // The geometric mean of the ends sits in the middle of the colour map.
        assert!((log.fraction(10.0) - 0.5).abs() < 1e-12);
        assert!((log.value(0.5) - 10.0).abs() < 1e-9);
        let lin = ColourScale::of(&[1.0, 50.0]);
        assert!(!lin.log);
        assert!((lin.fraction(25.5) - 0.5).abs() < 1e-12);
    }

    #[test]
    fn the_legend_goes_to_a_corner_without_points() {
        // A point in the upper left (as β of a run without boulders, highest at the left).
        let pts = [(0.0, 0.95), (0.3, 0.5), (0.9, 0.1)];
        assert_eq!(legend_corner(&pts, &[], 1), SeriesLabelPosition::UpperRight);
        // Points in both upper corners and the lower right.
        let pts = [(0.1, 0.95), (0.9, 0.95), (0.9, 0.05)];
        assert_eq!(legend_corner(&pts, &[], 1), SeriesLabelPosition::LowerLeft);
        // Four legend rows reach lower: a point at 0.75 of the height is under them.
        let pts = [(0.1, 0.75), (0.9, 0.95), (0.9, 0.05)];
        assert_eq!(legend_corner(&pts, &[], 1), SeriesLabelPosition::UpperLeft);
        assert_eq!(legend_corner(&pts, &[], 4), SeriesLabelPosition::LowerLeft);
        // Points everywhere: the fewest, first corner on ties.
        let pts = [(0.1, 0.9), (0.9, 0.9), (0.1, 0.1), (0.9, 0.1)];
        assert_eq!(legend_corner(&pts, &[], 1), SeriesLabelPosition::UpperLeft);
        // Among corners free of points, the one the band's centre line avoids.
        let line: Vec<(f64, f64)> = (0..=10).map(|i| (0.1 * i as f64, 0.1 * i as f64)).collect();
        let pts = [(0.9, 0.2), (0.3, 0.5)];
        assert_eq!(
            legend_corner(&pts, &line, 4),
            SeriesLabelPosition::UpperLeft
        );
        let pts = [(0.1, 0.9), (0.9, 0.2)];
        assert_eq!(
            legend_corner(&pts, &line, 4),
            SeriesLabelPosition::UpperRight
        );
    }

    #[test]
    fn viridis_ends_and_middle() {
        assert_eq!(viridis(0.0), RGBColor(68, 1, 84));
        assert_eq!(viridis(0.5), RGBColor(33, 145, 140));
        assert_eq!(viridis(1.0), RGBColor(253, 231, 37));
        assert_eq!(viridis(2.0), viridis(1.0));
    }
}
