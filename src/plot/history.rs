//! Time-series figure of one or more impact runs (`ejecta plot history`): β by both methods and
//! the ejected mass against time, and, with two runs or more, their differences from the first
//! run at common output times against a tolerance — the figure behind a resolution study or a
//! gate such as "β and the ejected mass change by < 5 % when the reduced sound speed is doubled"
//! (issue #5 §4).
//!
//! The input is each run's `diagnostics.csv` (`crate::impact::record`): the columns `time_s`,
//! `beta_a`, `beta_b` and `ejecta_mass_kg`. Rows at t ≤ 0 are left out: at the impact instant the
//! deposited momentum is not yet ejecta, and β_A, β_B there mean nothing.

use std::path::Path;

use anyhow::{Result, bail};
use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;

use super::plot_err;

/// The diagnostics of one run that the figure draws.
#[derive(Clone, Debug, PartialEq)]
pub struct History {
    /// Legend label.
    pub label: String,
    /// Output times (s), increasing, all > 0.
    pub time_s: Vec<f64>,
    /// β by method A (ejecta momentum) at each time.
    pub beta_a: Vec<f64>,
    /// β by method B (bound body's momentum) at each time.
    pub beta_b: Vec<f64>,
    /// Ejected mass above escape speed (kg) at each time.
    pub ejecta_mass_kg: Vec<f64>,
}

/// The columns read from `diagnostics.csv`, in the order of the fields of [`History`].
const COLUMNS: [&str; 4] = ["time_s", "beta_a", "beta_b", "ejecta_mass_kg"];

impl History {
    /// Reads a run's `diagnostics.csv`, keeping the rows at t > 0 from `from_s` on; errors name
    /// the file, the data row and the column.
    pub fn read(path: &Path, label: &str, from_s: f64) -> Result<History> {
        let (rdr, header) = super::open_csv(path)?;
        let cols = super::column_indices(path, &header, &COLUMNS)?;
        let rows = super::numeric_rows(path, rdr, &header, &cols)?;
        let mut h = History {
            label: label.to_string(),
            time_s: Vec::new(),
            beta_a: Vec::new(),
            beta_b: Vec::new(),
            ejecta_mass_kg: Vec::new(),
        };
        // Times must increase over the whole file, not only among the rows kept.
        let mut previous_s = f64::NEG_INFINITY;
        for (r, row) in rows.iter().enumerate() {
            let t = row[0];
            super::check_time(path, r + 1, "time_s", t, previous_s)?;
            previous_s = t;
            if t <= 0.0 || t < from_s {
                continue;
            }
            h.time_s.push(t);
            h.beta_a.push(row[1]);
            h.beta_b.push(row[2]);
            h.ejecta_mass_kg.push(row[3]);
        }
        if h.time_s.is_empty() {
            bail!(
                "{}: no output after t = {} s",
                path.display(),
                from_s.max(0.0)
            );
        }
        Ok(h)
    }

    /// β as the mean of the two methods at row `i` (the value the summary reports).
    fn beta(&self, i: usize) -> f64 {
        0.5 * (self.beta_a[i] + self.beta_b[i])
    }
}

/// The differences of a run from the reference at one common output time.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Difference {
    /// The output time (s).
    pub time_s: f64,
    /// 100 (β / β_ref − 1), β the mean of the two methods.
    pub beta_pct: f64,
    /// 100 (M / M_ref − 1) for the ejected mass; NaN where the reference has none.
    pub ejecta_mass_pct: f64,
}

/// The differences of `run` from `reference` at the output times both have (equal to 1e-9
/// relative), in time order.
pub fn differences(reference: &History, run: &History) -> Vec<Difference> {
    let pct = |v: f64, r: f64| {
        if r != 0.0 && r.is_finite() && v.is_finite() {
            100.0 * (v / r - 1.0)
        } else {
            f64::NAN
        }
    };
    let mut out = Vec::new();
    let mut j = 0;
    for (i, &t) in reference.time_s.iter().enumerate() {
        while j < run.time_s.len() && run.time_s[j] < t - 1e-9 * t.abs().max(1.0) {
            j += 1;
        }
        if j < run.time_s.len() && (run.time_s[j] - t).abs() <= 1e-9 * t.abs().max(1.0) {
            out.push(Difference {
                time_s: t,
                beta_pct: pct(run.beta(j), reference.beta(i)),
                ejecta_mass_pct: pct(run.ejecta_mass_kg[j], reference.ejecta_mass_kg[i]),
            });
        }
    }
    out
}

/// Figure size (pixels) for one run (one row of panels) and for several (two rows).
pub const HISTORY_FIGURE_SIZE: [(u32, u32); 2] = [(1400, 560), (1400, 1060)];

/// Draws the history figure of `runs` into the PNG `path` (atomically): top, β (the band between
/// the two methods, the line at their mean) and the ejected mass against time; with two runs or
/// more, below, each later run's differences from the first with the band ± `tolerance_pct`.
pub fn history_figure(
    path: &Path,
    title: &str,
    runs: &[History],
    tolerance_pct: f64,
) -> Result<()> {
    if runs.is_empty() {
        bail!("no runs to draw");
    }
    super::draw_png(path, |tmp| draw(tmp, title, runs, tolerance_pct))
}

/// Line colours, one per run (matplotlib's tab10).
const RUN_COLOURS: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
];

/// The line colour of run `k` (shared by the run figures).
pub(crate) fn colour(k: usize) -> RGBColor {
    RUN_COLOURS[k % RUN_COLOURS.len()]
}

type Area<'a> = DrawingArea<BitMapBackend<'a>, Shift>;
type Chart<'a, 'b> =
    ChartContext<'a, BitMapBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

fn draw(path: &Path, title: &str, runs: &[History], tolerance_pct: f64) -> Result<()> {
    let size = HISTORY_FIGURE_SIZE[usize::from(runs.len() > 1)];
    let root = BitMapBackend::new(path, size).into_drawing_area();
    root.fill(&WHITE).map_err(plot_err)?;
    let root = root.titled(title, ("sans-serif", 20)).map_err(plot_err)?;
    let rows = if runs.len() > 1 { 2 } else { 1 };
    let panels = root.split_evenly((rows, 2));
    // The time axis shared by all panels.
    let (t0, t1) = super::time_axis(runs.iter().flat_map(|r| r.time_s.iter()));
    draw_beta(&panels[0], runs, (t0, t1))?;
    draw_mass(&panels[1], runs, (t0, t1))?;
    if runs.len() > 1 {
        let diffs: Vec<Vec<Difference>> =
            runs[1..].iter().map(|r| differences(&runs[0], r)).collect();
        let pick_beta = |d: &Difference| d.beta_pct;
        let pick_mass = |d: &Difference| d.ejecta_mass_pct;
        draw_differences(
            &panels[2],
            runs,
            &diffs,
            (t0, t1),
            tolerance_pct,
            ("β", &pick_beta),
        )?;
        draw_differences(
            &panels[3],
            runs,
            &diffs,
            (t0, t1),
            tolerance_pct,
            ("ejected mass", &pick_mass),
        )?;
    }
    root.present().map_err(plot_err)?;
    Ok(())
}

/// A value axis over the finite `values` with 5 % margins (`floor_zero`: from 0 when all ≥ 0).
fn value_range<'a>(values: impl Iterator<Item = &'a f64>, floor_zero: bool) -> (f64, f64) {
    let (lo, hi) = super::finite_range(values);
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    let lo = if floor_zero && lo >= 0.0 { 0.0 } else { lo };
    let span = if hi > lo { hi - lo } else { hi.abs().max(1.0) };
    (lo - 0.05 * span, hi + 0.05 * span)
}

fn chart<'a, 'b>(
    area: &'a Area<'b>,
    caption: &str,
    (t0, t1): (f64, f64),
    (y0, y1): (f64, f64),
    y_desc: &str,
) -> Result<Chart<'a, 'b>> {
    let mut chart = ChartBuilder::on(area)
        .caption(caption, ("sans-serif", 16))
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(70)
        .build_cartesian_2d(t0..t1, y0..y1)
        .map_err(plot_err)?;
    super::time_mesh(&mut chart, y_desc)?;
    Ok(chart)
}

/// β against time: per run, the band between methods A and B and the line at their mean.
fn draw_beta(area: &Area<'_>, runs: &[History], t: (f64, f64)) -> Result<()> {
    let all = runs.iter().flat_map(|r| r.beta_a.iter().chain(&r.beta_b));
    let mut chart = chart(
        area,
        "β (line: mean of methods A and B; band: between them)",
        t,
        value_range(all, false),
        "momentum enhancement β",
    )?;
    for (k, r) in runs.iter().enumerate() {
        let c = colour(k);
        let finite: Vec<usize> = (0..r.time_s.len())
            .filter(|&i| r.beta_a[i].is_finite() && r.beta_b[i].is_finite())
            .collect();
        let band: Vec<(f64, f64)> = finite
            .iter()
            .map(|&i| (r.time_s[i], r.beta_a[i]))
            .chain(finite.iter().rev().map(|&i| (r.time_s[i], r.beta_b[i])))
            .collect();
        chart
            .draw_series(std::iter::once(Polygon::new(band, c.mix(0.2).filled())))
            .map_err(plot_err)?;
        chart
            .draw_series(LineSeries::new(
                finite.iter().map(|&i| (r.time_s[i], r.beta(i))),
                c.stroke_width(2),
            ))
            .map_err(plot_err)?
            .label(r.label.clone())
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 16, y)], c.stroke_width(2)));
        // Markers at the outputs, so that a run with a single output shows too.
        chart
            .draw_series(
                finite
                    .iter()
                    .map(|&i| Circle::new((r.time_s[i], r.beta(i)), 2, c.filled())),
            )
            .map_err(plot_err)?;
    }
    super::draw_legend(&mut chart, SeriesLabelPosition::LowerRight)
}

/// The ejected mass against time.
fn draw_mass(area: &Area<'_>, runs: &[History], t: (f64, f64)) -> Result<()> {
    let all = runs.iter().flat_map(|r| r.ejecta_mass_kg.iter());
    let mut chart = chart(
        area,
        "Ejected mass (faster than the local escape speed)",
        t,
        value_range(all, true),
        "ejected mass (kg)",
    )?;
    for (k, r) in runs.iter().enumerate() {
        let c = colour(k);
        let points: Vec<(f64, f64)> = r
            .time_s
            .iter()
            .zip(&r.ejecta_mass_kg)
            .map(|(&t, &m)| (t, m))
            .filter(|(_, m)| m.is_finite())
            .collect();
        chart
            .draw_series(points.iter().map(|&p| Circle::new(p, 2, c.filled())))
            .map_err(plot_err)?;
        chart
            .draw_series(LineSeries::new(points, c.stroke_width(2)))
            .map_err(plot_err)?
            .label(r.label.clone())
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 16, y)], c.stroke_width(2)));
    }
    super::draw_legend(&mut chart, SeriesLabelPosition::LowerRight)
}

/// One quantity's differences from the first run (`diffs[k]` for run k + 1), with the zero line
/// and the band ± `tolerance_pct`.
fn draw_differences(
    area: &Area<'_>,
    runs: &[History],
    diffs: &[Vec<Difference>],
    t: (f64, f64),
    tolerance_pct: f64,
    (name, pick): (&str, &dyn Fn(&Difference) -> f64),
) -> Result<()> {
    let extent = diffs
        .iter()
        .flatten()
        .map(|d| pick(d).abs())
        .filter(|v| v.is_finite())
        .fold(tolerance_pct, f64::max);
    let mut chart = chart(
        area,
        &format!("{name}: difference from {}", runs[0].label),
        t,
        (-1.15 * extent, 1.15 * extent),
        &format!("{name} − reference (%)"),
    )?;
    let grey = RGBColor(90, 90, 90);
    chart
        .draw_series(std::iter::once(Rectangle::new(
            [(t.0, -tolerance_pct), (t.1, tolerance_pct)],
            grey.mix(0.12).filled(),
        )))
        .map_err(plot_err)?
        .label(format!(
            "± {} %",
            super::tick_label(tolerance_pct, 2, 1e-2, 1e4)
        ))
        .legend(move |(x, y)| {
            Rectangle::new([(x, y - 5), (x + 14, y + 5)], grey.mix(0.3).filled())
        });
    chart
        .draw_series(LineSeries::new(
            [(t.0, 0.0), (t.1, 0.0)],
            grey.stroke_width(1),
        ))
        .map_err(plot_err)?;
    for (k, d) in diffs.iter().enumerate() {
        let c = colour(k + 1);
        let points: Vec<(f64, f64)> = d.iter().map(|d| (d.time_s, pick(d))).collect();
        for segment in points
            .split(|(_, v)| !v.is_finite())
            .filter(|s| !s.is_empty())
        {
            chart
                .draw_series(LineSeries::new(segment.iter().copied(), c.stroke_width(2)))
                .map_err(plot_err)?;
        }
        chart
            .draw_series(
                points
                    .iter()
                    .filter(|(_, v)| v.is_finite())
                    .map(|&p| Circle::new(p, 3, c.filled())),
            )
            .map_err(plot_err)?
            .label(runs[k + 1].label.clone())
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 16, y)], c.stroke_width(2)));
    }
    super::draw_legend(&mut chart, SeriesLabelPosition::LowerRight)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(label: &str, t: &[f64], beta: &[f64], m: &[f64]) -> History {
        History {
            label: label.to_string(),
            time_s: t.to_vec(),
            beta_a: beta.iter().map(|b| b + 0.01).collect(),
            beta_b: beta.iter().map(|b| b - 0.01).collect(),
            ejecta_mass_kg: m.to_vec(),
        }
    }

    #[test]
    fn differences_pair_common_times_only() {
        let a = run("a", &[20.0, 40.0, 60.0], &[1.0, 2.0, 2.0], &[0.0, 1e6, 2e6]);
        let b = run(
            "b",
            &[20.0, 30.0, 60.0, 80.0],
            &[1.1, 9.0, 1.9, 9.0],
            &[5.0, 9.0, 2.2e6, 9.0],
        );
        let d = differences(&a, &b);
        assert_eq!(d.len(), 2);
        assert_eq!(d[0].time_s, 20.0);
        assert!((d[0].beta_pct - 10.0).abs() < 1e-9);
        // No ejected mass in the reference: no relative difference.
        assert!(d[0].ejecta_mass_pct.is_nan());
        assert_eq!(d[1].time_s, 60.0);
        assert!((d[1].beta_pct + 5.0).abs() < 1e-9);
        assert!((d[1].ejecta_mass_pct - 10.0).abs() < 1e-9);
    }

    #[test]
    fn times_must_increase_also_before_the_rows_kept() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("diagnostics.csv");
        let header = "time_s,beta_a,beta_b,ejecta_mass_kg\n";
        // Row 3 goes back in time; with --from-s 25 it is also one of the rows not kept.
        std::fs::write(
            &path,
            format!("{header}0,1,1,0\n20,2,2,1\n10,2,2,1\n30,2,2,1\n"),
        )
        .unwrap();
        for from_s in [0.0, 25.0] {
            let err = History::read(&path, "r", from_s).unwrap_err().to_string();
            assert!(
                err.contains("data row 3") && err.contains("does not increase"),
                "{err}"
            );
        }
        // A repeated t = 0 row is caught as well.
        std::fs::write(&path, format!("{header}0,1,1,0\n0,1,1,0\n20,2,2,1\n")).unwrap();
        let err = History::read(&path, "r", 0.0).unwrap_err().to_string();
        assert!(err.contains("data row 2"), "{err}");
        std::fs::write(&path, format!("{header}0,1,1,0\n20,2,2,1\n30,2,2,1\n")).unwrap();
        let h = History::read(&path, "r", 25.0).unwrap();
        assert_eq!(h.time_s, [30.0]);
    }

    #[test]
    fn value_axes_cover_the_data() {
        let (lo, hi) = value_range([1.0, f64::NAN, 3.0].iter(), false);
        assert!(lo < 1.0 && lo > 0.8 && hi > 3.0 && hi < 3.2);
        let (lo, _) = value_range([1.0, 3.0].iter(), true);
        assert!(lo < 0.0);
        assert_eq!(value_range([f64::NAN].iter(), true), (0.0, 1.0));
    }
}
