//! Corner plot: 1-D marginal histograms on the diagonal, 2-D highest-density contours below it.
//!
//! - Diagonal: histogram, median (solid) and 16/84 % quantiles (dashed), title `name = m +u −d`.
//! - Below the diagonal: a 2-D histogram smoothed with a Gaussian kernel, shaded and contoured at the
//!   68 % and 95 % highest-density levels (the smallest regions holding that much of the *2-D* mass;
//!   the figure states which levels are drawn, because corner.py's σ-style defaults confuse users).
//!   With fewer than `scatter_below` samples the points are drawn instead.
//! - Optional second posterior (contours and outlines only) with a legend, truth markers, per-column
//!   log axes (the data are plotted in log₁₀ with ticks labelled in original units) and axis ranges
//!   (typically the prior bounds).

use std::path::Path;

use plotters::coord::Shift;
use plotters::element::DashedPathElement;
use plotters::prelude::*;

use crate::diagnostics::quantile_sorted;
use crate::plot::{PlotError, drawing_error, ensure_fonts, finish, temp_path, tick};

/// One posterior to draw: a legend label and one sample column per plotted quantity.
#[derive(Debug, Clone, Copy)]
pub struct Series<'a> {
    /// Legend label (e.g. "with emulator variance").
    pub label: &'a str,
    /// `columns[j]` = all samples of quantity j.
    pub columns: &'a [Vec<f64>],
}

/// Corner plot settings.
#[derive(Debug, Clone, PartialEq)]
pub struct CornerOptions {
    /// Axis range per column (e.g. prior bounds); `None` or a non-finite entry = data range.
    pub ranges: Option<Vec<(f64, f64)>>,
    /// Log₁₀ axis per column (missing entries = linear).
    pub log_scale: Vec<bool>,
    /// Reference ("truth") value per column, drawn as lines and markers.
    pub truths: Option<Vec<Option<f64>>>,
    /// Bins of the 1-D histograms.
    pub bins_1d: usize,
    /// Bins per axis of the 2-D histograms.
    pub bins_2d: usize,
    /// Gaussian smoothing of the 2-D histograms, in bins (0 = none).
    pub smooth_bins: f64,
    /// Draw points instead of contours below this many samples.
    pub scatter_below: usize,
    /// Side of one panel in pixels.
    pub panel_px: u32,
    /// Figure title.
    pub title: Option<String>,
}

impl Default for CornerOptions {
    fn default() -> Self {
        CornerOptions {
            ranges: None,
            log_scale: Vec::new(),
            truths: None,
            bins_1d: 40,
            bins_2d: 30,
            smooth_bins: 1.0,
            scatter_below: 200,
            panel_px: 240,
            title: None,
        }
    }
}

const PRIMARY: RGBColor = RGBColor(31, 90, 170);
const OVERLAY: RGBColor = RGBColor(214, 60, 40);
const TRUTH: RGBColor = RGBColor(20, 150, 60);
const HPD_LEVELS: [f64; 2] = [0.68, 0.95];
const TOP_PX: u32 = 40;

/// Columns in plotting coordinates (log₁₀ where requested; non-positive values dropped there).
fn transform(columns: &[Vec<f64>], log: &[bool]) -> Vec<Vec<f64>> {
    columns
        .iter()
        .enumerate()
        .map(|(j, c)| {
            if log.get(j).copied().unwrap_or(false) {
                c.iter().filter(|&&v| v > 0.0).map(|v| v.log10()).collect()
            } else {
                c.iter().copied().filter(|v| v.is_finite()).collect()
            }
        })
        .collect()
}

/// The (median, 16 %, 84 %) of a column.
fn quantiles(col: &[f64]) -> (f64, f64, f64) {
    let mut s = col.to_vec();
    s.sort_by(f64::total_cmp);
    (
        quantile_sorted(&s, 0.5),
        quantile_sorted(&s, 0.16),
        quantile_sorted(&s, 0.84),
    )
}

/// "m +u −d" with two significant digits in the smaller error.
fn title_value(m: f64, lo: f64, hi: f64) -> String {
    let (up, down) = (hi - m, m - lo);
    let err = up.min(down);
    if err.is_nan() || err <= 0.0 {
        return format!("{m:.3}");
    }
    let e = m.abs().log10().floor() as i32;
    if m != 0.0 && !(-3..5).contains(&e) {
        let f = 10f64.powi(-e);
        let d = (1 - err.log10().floor() as i32 + e).max(0) as usize;
        return format!(
            "({:.d$} +{:.d$} \u{2212}{:.d$})e{e}",
            m * f,
            up * f,
            down * f
        );
    }
    let d = (1 - err.log10().floor() as i32).max(0) as usize;
    format!("{m:.d$} +{up:.d$} \u{2212}{down:.d$}")
}

/// Smoothed 2-D histogram on `n × n` bins; `grid[ix][iy]`.
fn histogram_2d(
    x: &[f64],
    y: &[f64],
    rx: (f64, f64),
    ry: (f64, f64),
    n: usize,
    smooth: f64,
) -> Vec<Vec<f64>> {
    let mut g = vec![vec![0.0; n]; n];
    for (&a, &b) in x.iter().zip(y) {
        let ix = ((a - rx.0) / (rx.1 - rx.0) * n as f64).floor();
        let iy = ((b - ry.0) / (ry.1 - ry.0) * n as f64).floor();
        if ix >= 0.0 && iy >= 0.0 && (ix as usize) < n && (iy as usize) < n {
            g[ix as usize][iy as usize] += 1.0;
        }
    }
    if smooth <= 0.0 {
        return g;
    }
    let r = (3.0 * smooth).ceil() as i64;
    let kernel: Vec<f64> = (-r..=r)
        .map(|k| (-0.5 * (k as f64 / smooth).powi(2)).exp())
        .collect();
    // Separable convolution, x then y; mass beyond the edge is dropped (the range is the prior box).
    let conv = |src: &Vec<Vec<f64>>, along_x: bool| {
        let mut out = vec![vec![0.0; n]; n];
        for (i, row) in out.iter_mut().enumerate() {
            for (j, o) in row.iter_mut().enumerate() {
                let mut s = 0.0;
                for (k, w) in kernel.iter().enumerate() {
                    let off = k as i64 - r;
                    let (ii, jj) = if along_x {
                        (i as i64 + off, j as i64)
                    } else {
                        (i as i64, j as i64 + off)
                    };
                    if ii >= 0 && jj >= 0 && (ii as usize) < n && (jj as usize) < n {
                        s += w * src[ii as usize][jj as usize];
                    }
                }
                *o = s;
            }
        }
        out
    };
    conv(&conv(&g, true), false)
}

/// Density thresholds enclosing each fraction of the grid's mass (highest cells first).
fn hpd_thresholds(grid: &[Vec<f64>], levels: &[f64]) -> Vec<f64> {
    let mut v: Vec<f64> = grid.iter().flatten().copied().collect();
    v.sort_by(|a, b| b.total_cmp(a));
    let total: f64 = v.iter().sum();
    levels
        .iter()
        .map(|&p| {
            let mut acc = 0.0;
            for &c in &v {
                acc += c;
                if acc >= p * total {
                    return c;
                }
            }
            v.last().copied().unwrap_or(0.0)
        })
        .collect()
}

/// Marching squares on cell-centre values: line segments of the `level` contour.
fn contour_segments(
    grid: &[Vec<f64>],
    level: f64,
    rx: (f64, f64),
    ry: (f64, f64),
) -> Vec<[(f64, f64); 2]> {
    let n = grid.len();
    let (dx, dy) = ((rx.1 - rx.0) / n as f64, (ry.1 - ry.0) / n as f64);
    let centre = |i: usize, j: usize| (rx.0 + (i as f64 + 0.5) * dx, ry.0 + (j as f64 + 0.5) * dy);
    let mut segs = Vec::new();
    for i in 0..n.saturating_sub(1) {
        for j in 0..n.saturating_sub(1) {
            // Corners counter-clockwise from bottom-left.
            let c = [(i, j), (i + 1, j), (i + 1, j + 1), (i, j + 1)];
            let mut pts = Vec::with_capacity(4);
            for e in 0..4 {
                let (a, b) = (c[e], c[(e + 1) % 4]);
                let (va, vb) = (grid[a.0][a.1], grid[b.0][b.1]);
                if (va >= level) != (vb >= level) {
                    let t = (level - va) / (vb - va);
                    let (pa, pb) = (centre(a.0, a.1), centre(b.0, b.1));
                    pts.push((pa.0 + t * (pb.0 - pa.0), pa.1 + t * (pb.1 - pa.1)));
                }
            }
            match pts.len() {
                2 => segs.push([pts[0], pts[1]]),
                4 => {
                    // Saddle: connect according to the centre value.
                    let mid = c.iter().map(|p| grid[p.0][p.1]).sum::<f64>() / 4.0;
                    let inside0 = grid[i][j] >= level;
                    if (mid >= level) == inside0 {
                        segs.push([pts[0], pts[3]]);
                        segs.push([pts[1], pts[2]]);
                    } else {
                        segs.push([pts[0], pts[1]]);
                        segs.push([pts[2], pts[3]]);
                    }
                }
                _ => {}
            }
        }
    }
    segs
}

/// Draws a corner plot of `names.len()` columns to `path` (PNG). `overlay` is an optional second
/// posterior over the same columns.
pub fn corner_plot(
    path: &Path,
    names: &[String],
    primary: &Series<'_>,
    overlay: Option<&Series<'_>>,
    opts: &CornerOptions,
) -> Result<(), PlotError> {
    let k = names.len();
    if k == 0 {
        return Err(PlotError::Input("no columns to plot".into()));
    }
    for s in std::iter::once(primary).chain(overlay) {
        if s.columns.len() != k {
            return Err(PlotError::Input(format!(
                "series `{}` has {} columns, expected {k}",
                s.label,
                s.columns.len()
            )));
        }
    }
    if opts.bins_1d == 0 || opts.bins_2d < 2 || opts.panel_px < 60 {
        return Err(PlotError::Input(
            "bins_1d must be > 0, bins_2d >= 2 and panel_px >= 60".into(),
        ));
    }
    ensure_fonts()?;
    let log: Vec<bool> = (0..k)
        .map(|j| opts.log_scale.get(j).copied().unwrap_or(false))
        .collect();
    let prim = transform(primary.columns, &log);
    let over = overlay.map(|s| transform(s.columns, &log));
    // Axis ranges in plotting coordinates.
    let ranges: Vec<(f64, f64)> = (0..k)
        .map(|j| {
            let given = opts.ranges.as_ref().and_then(|r| r.get(j)).copied();
            let given = given.map(|(a, b)| {
                if log[j] {
                    (a.log10(), b.log10())
                } else {
                    (a, b)
                }
            });
            match given {
                Some((a, b)) if a.is_finite() && b.is_finite() && b > a => (a, b),
                _ => {
                    let all = prim[j].iter().chain(over.iter().flat_map(|o| o[j].iter()));
                    let (lo, hi) = all.fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &v| {
                        (l.min(v), h.max(v))
                    });
                    if lo.is_finite() && hi > lo {
                        let pad = 0.03 * (hi - lo);
                        (lo - pad, hi + pad)
                    } else if lo.is_finite() {
                        (lo - 0.5, lo + 0.5)
                    } else {
                        (0.0, 1.0)
                    }
                }
            }
        })
        .collect();
    let truths: Vec<Option<f64>> = (0..k)
        .map(|j| {
            opts.truths
                .as_ref()
                .and_then(|t| t.get(j).copied().flatten())
                .and_then(|v| {
                    if log[j] {
                        (v > 0.0).then(|| v.log10())
                    } else {
                        Some(v)
                    }
                })
        })
        .collect();

    let side = opts.panel_px * k as u32;
    let tmp = temp_path(path);
    let err = drawing_error(path);
    {
        let root = BitMapBackend::new(&tmp, (side + 20, side + TOP_PX)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(&e))?;
        let (top, body) = root.split_vertically(TOP_PX);
        if let Some(t) = &opts.title {
            top.draw(&Text::new(
                t.clone(),
                (10, 10),
                ("sans-serif", 18).into_font(),
            ))
            .map_err(|e| err(&e))?;
        }
        let body = body.margin(0, 0, 0, 20);
        let panels = body.split_evenly((k, k));
        let mut series: Vec<(&[Vec<f64>], RGBColor, bool)> = vec![(&prim, PRIMARY, true)];
        if let Some(o) = &over {
            series.push((o, OVERLAY, false));
        }
        for i in 0..k {
            for j in 0..=i {
                let area = &panels[i * k + j];
                let ctx = PanelCtx {
                    names,
                    log: &log,
                    ranges: &ranges,
                    truths: &truths,
                    opts,
                    bottom: i + 1 == k,
                    left: j == 0,
                };
                if i == j {
                    draw_marginal(area, &ctx, j, &series).map_err(|e| err(&e))?;
                } else {
                    draw_joint(area, &ctx, j, i, &series).map_err(|e| err(&e))?;
                }
            }
        }
        // Legend and level note in the empty upper-right triangle (or the top strip for k = 1).
        let (lx, ly) = if k >= 2 {
            (
                20 + opts.panel_px as i32 * (k as i32 / 2) + 10,
                TOP_PX as i32 + 20,
            )
        } else {
            (opts.panel_px as i32 / 2, 10)
        };
        let font = ("sans-serif", if opts.panel_px < 240 { 12 } else { 15 }).into_font();
        let mut y = ly;
        let mut entries: Vec<(String, RGBColor)> = vec![(primary.label.to_string(), PRIMARY)];
        if let Some(o) = overlay {
            entries.push((o.label.to_string(), OVERLAY));
        }
        if truths.iter().any(Option::is_some) {
            entries.push(("reference value".into(), TRUTH));
        }
        for (label, color) in entries {
            root.draw(&Rectangle::new(
                [(lx, y + 3), (lx + 22, y + 13)],
                color.filled(),
            ))
            .map_err(|e| err(&e))?;
            root.draw(&Text::new(label, (lx + 30, y), font.clone()))
                .map_err(|e| err(&e))?;
            y += 22;
        }
        if k >= 2 {
            let note = if prim[0].len() < opts.scatter_below {
                format!("points: samples (n < {})", opts.scatter_below)
            } else {
                "contours: 68 %, 95 % HPD (2-D)".to_string()
            };
            root.draw(&Text::new(note, (lx, y + 6), font.clone()))
                .map_err(|e| err(&e))?;
            root.draw(&Text::new(
                "diagonal: median, 16 %, 84 %",
                (lx, y + 28),
                font,
            ))
            .map_err(|e| err(&e))?;
        }
        root.present().map_err(|e| err(&e))?;
    }
    finish(&tmp, path)
}

struct PanelCtx<'a> {
    names: &'a [String],
    log: &'a [bool],
    ranges: &'a [(f64, f64)],
    truths: &'a [Option<f64>],
    opts: &'a CornerOptions,
    bottom: bool,
    left: bool,
}

type Area<'b> = DrawingArea<BitMapBackend<'b>, Shift>;
type DrawResult<'b> =
    Result<(), DrawingAreaErrorKind<<BitMapBackend<'b> as DrawingBackend>::ErrorType>>;

fn axis_name(ctx: &PanelCtx<'_>, j: usize) -> String {
    if ctx.log[j] {
        format!("{} (log)", ctx.names[j])
    } else {
        ctx.names[j].clone()
    }
}

fn draw_marginal<'b>(
    area: &Area<'b>,
    ctx: &PanelCtx<'_>,
    j: usize,
    series: &[(&[Vec<f64>], RGBColor, bool)],
) -> DrawResult<'b> {
    let (lo, hi) = ctx.ranges[j];
    // Fewer bins for few samples (≈ √n), so sparse marginals are not all noise.
    let n_min = series.iter().map(|s| s.0[j].len()).min().unwrap_or(0);
    let nb = ctx
        .opts
        .bins_1d
        .min(((n_min as f64).sqrt() as usize).max(8));
    let width = (hi - lo) / nb as f64;
    let hists: Vec<Vec<f64>> = series
        .iter()
        .map(|(cols, _, _)| {
            let col = &cols[j];
            let mut h = vec![0.0; nb];
            for &v in col {
                let b = ((v - lo) / width).floor();
                if b >= 0.0 && (b as usize) < nb {
                    h[b as usize] += 1.0;
                }
            }
            // Normalise to a density so overlays of different sizes compare.
            let n = col.len().max(1) as f64;
            h.iter_mut().for_each(|c| *c /= n * width);
            h
        })
        .collect();
    let ymax = hists
        .iter()
        .flatten()
        .copied()
        .fold(0.0, f64::max)
        .max(1e-300)
        * 1.1;
    let (m, q16, q84) = quantiles(&series[0].0[j]);
    let to_orig = |v: f64| if ctx.log[j] { 10f64.powf(v) } else { v };
    let caption = format!(
        "{} = {}",
        ctx.names[j],
        title_value(to_orig(m), to_orig(q16), to_orig(q84))
    );
    // Shrink long titles so they fit the panel (DejaVu Sans averages ≈ 0.6 em per character).
    let width_px = area.dim_in_pixel().0 as f64;
    let size = (width_px / (0.6 * caption.chars().count() as f64)).clamp(8.0, 13.0);
    let mut chart = ChartBuilder::on(area)
        .margin(6)
        .caption(caption, ("sans-serif", size))
        .x_label_area_size(if ctx.bottom { 42 } else { 8 })
        .y_label_area_size(if ctx.left { 48 } else { 8 })
        .build_cartesian_2d(lo..hi, 0.0..ymax)?;
    let log = ctx.log[j];
    let fmt_x = |v: &f64| tick(*v, log);
    let mut mesh = chart.configure_mesh();
    mesh.disable_mesh()
        .x_labels(if ctx.bottom { 4 } else { 0 })
        .y_labels(0)
        .x_label_formatter(&fmt_x)
        .label_style(("sans-serif", 11));
    if ctx.bottom {
        mesh.x_desc(axis_name(ctx, j));
    }
    mesh.draw()?;
    for ((cols, color, _), h) in series.iter().zip(&hists) {
        let mut pts = vec![(lo, 0.0)];
        for (b, &c) in h.iter().enumerate() {
            let x0 = lo + b as f64 * width;
            pts.push((x0, c));
            pts.push((x0 + width, c));
        }
        pts.push((hi, 0.0));
        chart.draw_series(std::iter::once(PathElement::new(
            pts,
            color.stroke_width(2),
        )))?;
        let (m, q16, q84) = quantiles(&cols[j]);
        chart.draw_series(std::iter::once(PathElement::new(
            vec![(m, 0.0), (m, ymax)],
            color.stroke_width(1),
        )))?;
        for q in [q16, q84] {
            chart.draw_series(std::iter::once(DashedPathElement::new(
                vec![(q, 0.0), (q, ymax)],
                5,
                4,
                color.stroke_width(1),
            )))?;
        }
    }
    if let Some(t) = ctx.truths[j] {
        chart.draw_series(std::iter::once(PathElement::new(
            vec![(t, 0.0), (t, ymax)],
            TRUTH.stroke_width(2),
        )))?;
    }
    Ok(())
}

fn draw_joint<'b>(
    area: &Area<'b>,
    ctx: &PanelCtx<'_>,
    jx: usize,
    iy: usize,
    series: &[(&[Vec<f64>], RGBColor, bool)],
) -> DrawResult<'b> {
    let (rx, ry) = (ctx.ranges[jx], ctx.ranges[iy]);
    let mut chart = ChartBuilder::on(area)
        .margin(6)
        .x_label_area_size(if ctx.bottom { 42 } else { 8 })
        .y_label_area_size(if ctx.left { 48 } else { 8 })
        .build_cartesian_2d(rx.0..rx.1, ry.0..ry.1)?;
    let (logx, logy) = (ctx.log[jx], ctx.log[iy]);
    let fmt_x = |v: &f64| tick(*v, logx);
    let fmt_y = |v: &f64| tick(*v, logy);
    let mut mesh = chart.configure_mesh();
    mesh.disable_mesh()
        .x_labels(if ctx.bottom { 4 } else { 0 })
        .y_labels(if ctx.left { 4 } else { 0 })
        .x_label_formatter(&fmt_x)
        .y_label_formatter(&fmt_y)
        .label_style(("sans-serif", 11));
    if ctx.bottom {
        mesh.x_desc(axis_name(ctx, jx));
    }
    if ctx.left {
        mesh.y_desc(axis_name(ctx, iy));
    }
    mesh.draw()?;
    let n = ctx.opts.bins_2d;
    for (cols, color, filled) in series {
        let (x, y) = (&cols[jx], &cols[iy]);
        if x.len() < ctx.opts.scatter_below || x.len() != y.len() {
            chart.draw_series(
                x.iter()
                    .zip(y.iter())
                    .map(|(&a, &b)| Circle::new((a, b), 2, color.mix(0.6).filled())),
            )?;
            continue;
        }
        let grid = histogram_2d(x, y, rx, ry, n, ctx.opts.smooth_bins);
        if grid.iter().flatten().sum::<f64>() <= 0.0 {
            // Every sample lies outside the axis ranges: nothing to contour.
            continue;
        }
        let th = hpd_thresholds(&grid, &HPD_LEVELS);
        let (dx, dy) = ((rx.1 - rx.0) / n as f64, (ry.1 - ry.0) / n as f64);
        if *filled {
            // Shade the 95 % region lightly and the 68 % region darker.
            for (gi, col) in grid.iter().enumerate() {
                for (gj, &v) in col.iter().enumerate() {
                    let shade = if v >= th[0] {
                        color.mix(0.45)
                    } else if v >= th[1] {
                        color.mix(0.18)
                    } else {
                        continue;
                    };
                    let x0 = rx.0 + gi as f64 * dx;
                    let y0 = ry.0 + gj as f64 * dy;
                    chart.draw_series(std::iter::once(Rectangle::new(
                        [(x0, y0), (x0 + dx, y0 + dy)],
                        shade.filled(),
                    )))?;
                }
            }
        }
        for &t in &th {
            let segs = contour_segments(&grid, t, rx, ry);
            chart.draw_series(
                segs.into_iter()
                    .map(|s| PathElement::new(vec![s[0], s[1]], color.stroke_width(2))),
            )?;
        }
    }
    if let (Some(tx), Some(ty)) = (ctx.truths[jx], ctx.truths[iy]) {
        chart.draw_series(std::iter::once(PathElement::new(
            vec![(tx, ry.0), (tx, ry.1)],
            TRUTH.stroke_width(1),
        )))?;
        chart.draw_series(std::iter::once(PathElement::new(
            vec![(rx.0, ty), (rx.1, ty)],
            TRUTH.stroke_width(1),
        )))?;
        chart.draw_series(std::iter::once(Circle::new((tx, ty), 4, TRUTH.filled())))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hpd_thresholds_enclose_the_requested_mass() {
        // Isotropic Gaussian on a fine grid: the 68 % 2-D HPD region has radius √(−2 ln 0.32) σ.
        let n = 200;
        let grid: Vec<Vec<f64>> = (0..n)
            .map(|i| {
                (0..n)
                    .map(|j| {
                        let x = -5.0 + (i as f64 + 0.5) * 0.05;
                        let y = -5.0 + (j as f64 + 0.5) * 0.05;
                        (-0.5 * (x * x + y * y)).exp()
                    })
                    .collect()
            })
            .collect();
        let th = hpd_thresholds(&grid, &[0.68, 0.95]);
        let r68 = (-2.0 * 0.32f64.ln()).sqrt();
        let r95 = (-2.0 * 0.05f64.ln()).sqrt();
        assert!((th[0] - (-0.5 * r68 * r68).exp()).abs() < 0.01);
        assert!((th[1] - (-0.5 * r95 * r95).exp()).abs() < 0.005);
        // The contour at th[0] lies on that circle.
        let segs = contour_segments(&grid, th[0], (-5.0, 5.0), (-5.0, 5.0));
        assert!(!segs.is_empty());
        for s in &segs {
            for p in s {
                let r = (p.0 * p.0 + p.1 * p.1).sqrt();
                assert!((r - r68).abs() < 0.05, "r = {r}");
            }
        }
    }

    #[test]
    fn title_values_use_two_significant_digits() {
        assert_eq!(title_value(2213.4, 2122.0, 2331.0), "2213 +118 \u{2212}91");
        assert_eq!(title_value(0.5123, 0.4, 0.55), "0.512 +0.038 \u{2212}0.112");
    }
}
