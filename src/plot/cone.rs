//! Ejecta-cone figure of an impact run (the analogue of Fig. 3 of Raducan et al. 2024, Nat.
//! Astron. 8, 445): opening angle per ejecta-speed band at the last output, with the observed
//! ranges as shaded boxes, and the angle of the named bands against time.
//!
//! The input is the run's `diagnostics.csv` (`crate::impact::record`): a `time_s` column and one
//! `cone_LO_HI_deg` column per band, where an edge is `esc` (from the local escape speed), `inf`,
//! or a number with `p` for the decimal point (`0p1` = 0.1). The first three cone columns are the
//! bands of the named summary outputs `cone_angle_deg`, `cone_angle_0p1_1mps_deg` and
//! `cone_angle_1_10mps_deg`, in that order; the rest are the scenario's other bands.

use std::path::Path;

use anyhow::{Context, Result, bail};
use plotters::coord::Shift;
use plotters::coord::ranged1d::ValueFormatter;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;

use super::plot_err;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use crate::invert::obsfile::ObsFile;
use inference::Likelihood;

/// Names of the summary outputs behind the first three cone columns, in column order.
pub const NAMED_QUANTITIES: [&str; 3] = [
    "cone_angle_deg",
    "cone_angle_0p1_1mps_deg",
    "cone_angle_1_10mps_deg",
];

/// One ejecta-speed band (lo, hi] of a cone column.
#[derive(Clone, Debug, PartialEq)]
pub struct Band {
    /// The column label, e.g. `cone_esc_1_deg`.
    pub label: String,
    /// Lower edge (m/s); 0 means "from the local escape speed".
    pub lo_ms: f64,
    /// Upper edge (m/s), possibly infinite.
    pub hi_ms: f64,
}

impl Band {
    /// Parses a `cone_LO_HI_deg` column label; `None` for any other column.
    pub fn from_label(label: &str) -> Option<Band> {
        let inner = label.strip_prefix("cone_")?.strip_suffix("_deg")?;
        let (lo, hi) = inner.split_once('_')?;
        let edge = |s: &str| -> Option<f64> {
            match s {
                "esc" => Some(0.0),
                "inf" => Some(f64::INFINITY),
                _ => s
                    .replace('p', ".")
                    .parse::<f64>()
                    .ok()
                    .filter(|v| *v >= 0.0),
            }
        };
        let (lo_ms, hi_ms) = (edge(lo)?, edge(hi)?);
        (lo_ms < hi_ms && lo_ms.is_finite()).then(|| Band {
            label: label.to_string(),
            lo_ms,
            hi_ms,
        })
    }

    /// Human-readable range, e.g. `v_esc–1 m/s` or `> 10 m/s`.
    pub fn describe(&self) -> String {
        let lo = if self.lo_ms == 0.0 {
            "v_esc".to_string()
        } else {
            format!("{}", self.lo_ms)
        };
        if self.hi_ms.is_infinite() {
            format!("> {lo} m/s")
        } else {
            format!("{lo}–{} m/s", self.hi_ms)
        }
    }
}

/// The cone columns of a `diagnostics.csv`.
#[derive(Clone, Debug, PartialEq)]
pub struct ConeSeries {
    /// Output times (s).
    pub time_s: Vec<f64>,
    /// Bands, in column order (duplicates kept: the named bands may recur in the scenario list).
    pub bands: Vec<Band>,
    /// `angle_deg[row][band]`: full opening angle (degrees); NaN where the band is empty.
    pub angle_deg: Vec<Vec<f64>>,
}

impl ConeSeries {
    /// Reads the `time_s` and `cone_*_deg` columns of a `diagnostics.csv`; errors name the file,
    /// the data row and the column.
    pub fn read(path: &Path) -> Result<ConeSeries> {
        let (rdr, header) = super::open_csv(path)?;
        let time_col = header
            .iter()
            .position(|h| h == "time_s")
            .with_context(|| format!("{}: no `time_s` column", path.display()))?;
        let (cols, bands): (Vec<usize>, Vec<Band>) = header
            .iter()
            .enumerate()
            .filter_map(|(j, h)| Band::from_label(h).map(|b| (j, b)))
            .unzip();
        if bands.is_empty() {
            bail!(
                "{}: no ejecta-cone columns (`cone_LO_HI_deg`); columns: {}",
                path.display(),
                header.join(", ")
            );
        }
        let wanted: Vec<usize> = std::iter::once(time_col).chain(cols).collect();
        let rows = super::numeric_rows(path, rdr, &header, &wanted)?;
        let mut series = ConeSeries {
            time_s: Vec::new(),
            bands,
            angle_deg: Vec::new(),
        };
        for (r, mut row) in rows.into_iter().enumerate() {
            let t = row.remove(0);
            if !t.is_finite() {
                bail!(
                    "{}: data row {}, column `time_s`: {t} is not finite",
                    path.display(),
                    r + 1
                );
            }
            series.time_s.push(t);
            series.angle_deg.push(row);
        }
        if series.time_s.is_empty() {
            bail!("{}: no data rows", path.display());
        }
        Ok(series)
    }
}

/// An observed opening angle and the speed band it describes.
#[derive(Clone, Debug, PartialEq)]
pub struct ObservedCone {
    /// The observation's name in the observation file.
    pub name: String,
    /// The speed band (that of the model output the observation constrains).
    pub band: Band,
    /// Central value (degrees).
    pub value_deg: f64,
    /// Lower and upper end of the 1σ range (degrees).
    pub range_deg: (f64, f64),
}

/// The cone-angle observations of `obs` whose quantity is one of [`NAMED_QUANTITIES`], paired with
/// the band of the matching column of `series` (the first three cone columns). Bounds, which have
/// no range to shade, are left out with a note on stderr.
pub fn observed_cones(obs: &ObsFile, series: &ConeSeries) -> Vec<ObservedCone> {
    let mut out = Vec::new();
    for (o, _) in &obs.observations {
        let Some(k) = NAMED_QUANTITIES.iter().position(|q| *q == o.quantity) else {
            continue;
        };
        let Some(band) = series.bands.get(k) else {
            eprintln!(
                "note: diagnostics.csv has no column for `{}` (observation `{}`); not drawn",
                o.quantity, o.name
            );
            continue;
        };
        let (value_deg, range_deg) = match o.likelihood {
            Likelihood::Gaussian { value, sigma } => (value, (value - sigma, value + sigma)),
            Likelihood::AsymmetricGaussian {
                value,
                sigma_lower,
                sigma_upper,
            } => (value, (value - sigma_lower, value + sigma_upper)),
            Likelihood::Interval { min, max, .. } => (0.5 * (min + max), (min, max)),
            Likelihood::LowerBound { .. } | Likelihood::UpperBound { .. } => {
                eprintln!(
                    "note: observation `{}` is a bound, which the cone figure does not draw",
                    o.name
                );
                continue;
            }
        };
        out.push(ObservedCone {
            name: o.name.clone(),
            band: band.clone(),
            value_deg,
            range_deg,
        });
    }
    out
}

/// Figure size (pixels).
pub const CONE_FIGURE_SIZE: (u32, u32) = (1400, 620);

/// Draws the cone figure into the PNG `path` (atomically): left, the angle per band at the last row
/// of `series` against the band's speed (log axis; a point at the band centre, a bar over the
/// band); right, the named bands against time. `escape_speed_ms` places the lower end of `esc`
/// bands; without it they are drawn open to the left edge. Empty (NaN) bands are skipped with a
/// note on stderr. `title` heads the figure.
pub fn cone_figure(
    path: &Path,
    title: &str,
    series: &ConeSeries,
    observed: &[ObservedCone],
    escape_speed_ms: Option<f64>,
) -> Result<()> {
    super::draw_png(path, |tmp| {
        draw(tmp, title, series, observed, escape_speed_ms)
    })
}

/// Where a band's bar starts and ends and where its point sits on the speed axis.
struct Placed {
    lo: f64,
    hi: f64,
    centre: f64,
}

/// Speed-axis layout: open ends (an `esc` edge without an escape speed, an infinite edge) run to
/// the axis edge; their point sits a factor 3 inside the known edge.
struct SpeedAxis {
    min: f64,
    max: f64,
    escape_speed_ms: Option<f64>,
}

impl SpeedAxis {
    fn new(bands: &[&Band], escape_speed_ms: Option<f64>) -> SpeedAxis {
        let lows = bands.iter().map(|b| {
            if b.lo_ms == 0.0 {
                escape_speed_ms.unwrap_or(b.hi_ms / 10.0)
            } else {
                b.lo_ms
            }
        });
        let highs = bands.iter().map(|b| {
            if b.hi_ms.is_finite() {
                b.hi_ms
            } else {
                b.lo_ms * 10.0
            }
        });
        let min = lows.fold(f64::INFINITY, f64::min);
        let max = highs.fold(f64::NEG_INFINITY, f64::max);
        let (min, max) = if min.is_finite() && max.is_finite() && min > 0.0 && max > min {
            (min / 2.0, max * 2.0)
        } else {
            (0.01, 100.0)
        };
        SpeedAxis {
            min,
            max,
            escape_speed_ms,
        }
    }

    fn place(&self, b: &Band) -> Placed {
        let lo = match (b.lo_ms, self.escape_speed_ms) {
            (0.0, Some(v)) => Some(v),
            (0.0, None) => None,
            (v, _) => Some(v),
        };
        let hi = b.hi_ms.is_finite().then_some(b.hi_ms);
        let centre = match (lo, hi) {
            (Some(l), Some(h)) => (l * h).sqrt(),
            (Some(l), None) => l * 3.0,
            (None, Some(h)) => h / 3.0,
            (None, None) => (self.min * self.max).sqrt(),
        };
        Placed {
            lo: lo.unwrap_or(self.min).max(self.min),
            hi: hi.unwrap_or(self.max).min(self.max),
            centre,
        }
    }
}

const BAND_COLOURS: [RGBColor; 3] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
];
const OBS_COLOURS: [RGBColor; 3] = [
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
];

fn draw(
    path: &Path,
    title: &str,
    series: &ConeSeries,
    observed: &[ObservedCone],
    escape_speed_ms: Option<f64>,
) -> Result<()> {
    let root = BitMapBackend::new(path, CONE_FIGURE_SIZE).into_drawing_area();
    root.fill(&WHITE).map_err(plot_err)?;
    let root = root.titled(title, ("sans-serif", 20)).map_err(plot_err)?;
    let panels = root.split_evenly((1, 2));
    draw_bands(&panels[0], series, observed, escape_speed_ms)?;
    draw_history(&panels[1], series)?;
    root.present().map_err(plot_err)?;
    Ok(())
}

/// Left panel: the last row per band.
fn draw_bands(
    area: &DrawingArea<BitMapBackend, Shift>,
    series: &ConeSeries,
    observed: &[ObservedCone],
    escape_speed_ms: Option<f64>,
) -> Result<()> {
    let last = series.angle_deg.len() - 1;
    let t_last = series.time_s[last];
    // The named bands recur in the scenario list: draw each label once.
    let mut bands: Vec<(&Band, f64)> = Vec::new();
    for (b, &a) in series.bands.iter().zip(&series.angle_deg[last]) {
        if !bands.iter().any(|(seen, _)| seen.label == b.label) {
            bands.push((b, a));
        }
    }
    let all: Vec<&Band> = bands
        .iter()
        .map(|(b, _)| *b)
        .chain(observed.iter().map(|o| &o.band))
        .collect();
    let axis = SpeedAxis::new(&all, escape_speed_ms);
    let mut chart = ChartBuilder::on(area)
        .caption(
            format!(
                "Opening angle per ejecta-speed band, t = {} s",
                super::tick_label(t_last, 3, 1e-3, 1e5)
            ),
            ("sans-serif", 16),
        )
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(60)
        .build_cartesian_2d((axis.min..axis.max).log_scale(), 0.0..180.0)
        .map_err(plot_err)?;
    angle_mesh(
        &mut chart,
        "ejecta speed |v − v_cm| (m/s), log axis; bar = band",
    )?;
    for (k, o) in observed.iter().enumerate() {
        let c = OBS_COLOURS[k % OBS_COLOURS.len()];
        let p = axis.place(&o.band);
        chart
            .draw_series(std::iter::once(Rectangle::new(
                [(p.lo, o.range_deg.0), (p.hi, o.range_deg.1)],
                c.mix(0.2).filled(),
            )))
            .map_err(plot_err)?
            .label(format!(
                "{} ({}): {}° [{}, {}]",
                o.name,
                o.band.describe(),
                super::tick_label(o.value_deg, 3, 1e-3, 1e5),
                super::tick_label(o.range_deg.0, 3, 1e-3, 1e5),
                super::tick_label(o.range_deg.1, 3, 1e-3, 1e5)
            ))
            .legend(move |(x, y)| {
                Rectangle::new([(x, y - 5), (x + 14, y + 5)], c.mix(0.4).filled())
            });
        chart
            .draw_series(LineSeries::new(
                [(p.lo, o.value_deg), (p.hi, o.value_deg)],
                c.stroke_width(1),
            ))
            .map_err(plot_err)?;
    }
    let model = RGBColor(20, 20, 20);
    let mut drawn = 0;
    for (b, a) in &bands {
        if !a.is_finite() {
            eprintln!(
                "note: band {} ({}) is empty at t = {} s (NaN); not plotted",
                b.describe(),
                b.label,
                super::tick_label(t_last, 3, 1e-3, 1e5)
            );
            continue;
        }
        let p = axis.place(b);
        // Overlapping bands (1–5 and 1–10 m/s) are told apart by a label above each point.
        // Alternately above and below, so neighbouring bands' labels do not collide.
        let (dy, v) = if drawn % 2 == 0 {
            (2.5, VPos::Bottom)
        } else {
            (-2.5, VPos::Top)
        };
        chart
            .draw_series(std::iter::once(Text::new(
                b.describe(),
                (p.centre, *a + dy),
                ("sans-serif", 12)
                    .into_font()
                    .color(&model.mix(0.8))
                    .pos(Pos::new(HPos::Center, v)),
            )))
            .map_err(plot_err)?;
        chart
            .draw_series(std::iter::once(PathElement::new(
                [(p.lo, *a), (p.hi, *a)],
                model.stroke_width(2),
            )))
            .map_err(plot_err)?;
        let s = chart
            .draw_series(std::iter::once(Circle::new(
                (p.centre, *a),
                5,
                model.filled(),
            )))
            .map_err(plot_err)?;
        if drawn == 0 {
            s.label("SPH run (last output)")
                .legend(move |(x, y)| Circle::new((x + 7, y), 4, model.filled()));
        }
        drawn += 1;
    }
    if drawn == 0 {
        chart
            .draw_series(std::iter::once(Text::new(
                "no escaping ejecta in any band (all NaN)",
                ((axis.min * axis.max).sqrt() / 4.0, 30.0),
                ("sans-serif", 16),
            )))
            .map_err(plot_err)?;
    }
    if drawn > 0 || !observed.is_empty() {
        super::draw_legend(&mut chart, SeriesLabelPosition::LowerRight)?;
    }
    Ok(())
}

/// The grid and axis labels of both panels: an opening-angle y axis against `x_desc`.
fn angle_mesh<X, DB>(
    chart: &mut ChartContext<'_, DB, Cartesian2d<X, RangedCoordf64>>,
    x_desc: &str,
) -> Result<()>
where
    DB: DrawingBackend,
    X: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    chart
        .configure_mesh()
        .max_light_lines(0)
        .x_desc(x_desc)
        .y_desc("cone opening angle (°)")
        .x_label_formatter(&|v| super::tick_label(*v, 3, 1e-3, 1e5))
        .y_label_formatter(&|v| format!("{v:.0}"))
        .draw()
        .map_err(plot_err)?;
    Ok(())
}

/// Right panel: the named bands (the first three columns) against time, lines broken at NaN.
fn draw_history(area: &DrawingArea<BitMapBackend, Shift>, series: &ConeSeries) -> Result<()> {
    let (t0, t1) = super::time_axis(series.time_s.iter());
    let mut chart = ChartBuilder::on(area)
        .caption("Named bands against time", ("sans-serif", 16))
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(60)
        .build_cartesian_2d(t0..t1, 0.0..180.0)
        .map_err(plot_err)?;
    angle_mesh(&mut chart, "time (s)")?;
    let mut any = false;
    for k in 0..series.bands.len().min(NAMED_QUANTITIES.len()) {
        let c = BAND_COLOURS[k];
        let points: Vec<(f64, f64)> = series
            .time_s
            .iter()
            .zip(&series.angle_deg)
            .map(|(&t, row)| (t, row[k]))
            .collect();
        // Runs of consecutive finite values, so a gap (empty band) shows as a gap.
        let runs: Vec<Vec<(f64, f64)>> = points
            .split(|(_, a)| !a.is_finite())
            .filter(|r| !r.is_empty())
            .map(<[(f64, f64)]>::to_vec)
            .collect();
        if runs.is_empty() {
            continue;
        }
        any = true;
        for r in &runs {
            chart
                .draw_series(LineSeries::new(r.iter().copied(), c.stroke_width(2)))
                .map_err(plot_err)?;
        }
        chart
            .draw_series(
                runs.iter()
                    .flatten()
                    .map(|&p| Circle::new(p, 3, c.filled())),
            )
            .map_err(plot_err)?
            .label(format!(
                "{} ({})",
                NAMED_QUANTITIES[k],
                series.bands[k].describe()
            ))
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 16, y)], c.stroke_width(2)));
    }
    if any {
        super::draw_legend(&mut chart, SeriesLabelPosition::LowerRight)?;
    } else {
        chart
            .draw_series(std::iter::once(Text::new(
                "no escaping ejecta in the named bands at any output",
                (t0 + 0.05 * (t1 - t0), 30.0),
                ("sans-serif", 16),
            )))
            .map_err(plot_err)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn band_labels_parse() {
        let b = Band::from_label("cone_esc_1_deg").unwrap();
        assert_eq!((b.lo_ms, b.hi_ms), (0.0, 1.0));
        assert_eq!(b.describe(), "v_esc–1 m/s");
        let b = Band::from_label("cone_0p1_1_deg").unwrap();
        assert_eq!((b.lo_ms, b.hi_ms), (0.1, 1.0));
        let b = Band::from_label("cone_10_inf_deg").unwrap();
        assert_eq!((b.lo_ms, b.hi_ms), (10.0, f64::INFINITY));
        assert_eq!(b.describe(), "> 10 m/s");
        for bad in [
            "beta_a",
            "cone_1_deg",
            "cone_5_1_deg",
            "cone_x_1_deg",
            "cone_inf_inf_deg",
        ] {
            assert_eq!(Band::from_label(bad), None, "{bad}");
        }
    }

    #[test]
    fn axis_places_open_and_closed_bands() {
        let esc = Band::from_label("cone_esc_1_deg").unwrap();
        let mid = Band::from_label("cone_1_10_deg").unwrap();
        let top = Band::from_label("cone_10_inf_deg").unwrap();
        let axis = SpeedAxis::new(&[&esc, &mid, &top], Some(0.08));
        assert!((axis.min - 0.04).abs() < 1e-12 && (axis.max - 200.0).abs() < 1e-9);
        let p = axis.place(&esc);
        assert!((p.lo - 0.08).abs() < 1e-12 && p.hi == 1.0);
        assert!((p.centre - 0.08f64.sqrt()).abs() < 1e-12);
        let p = axis.place(&mid);
        assert!((p.centre - 10f64.sqrt()).abs() < 1e-12);
        let p = axis.place(&top);
        assert!(p.lo == 10.0 && p.hi == axis.max && p.centre == 30.0);
        // Without an escape speed the esc band runs to the left edge.
        let axis = SpeedAxis::new(&[&esc, &mid], None);
        let p = axis.place(&esc);
        assert!(p.lo == axis.min && (p.centre - 1.0 / 3.0).abs() < 1e-12);
    }
}
