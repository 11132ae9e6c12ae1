//! Trace plot: every walker's chain against step, one panel per quantity, burn-in marked.

use std::path::Path;

use plotters::prelude::*;

use crate::plot::{PlotError, drawing_error, ensure_fonts, finish, temp_path, tick};

/// Trace plot settings.
#[derive(Debug, Clone, PartialEq)]
pub struct TraceOptions {
    /// Burn-in (steps) to mark with a vertical line and shading.
    pub burn_in: Option<usize>,
    /// At most this many walkers are drawn (evenly chosen), to keep the figure readable.
    pub max_walkers: usize,
    /// Points per walker line at most (longer chains are strided).
    pub max_points: usize,
    /// Figure width in pixels.
    pub width: u32,
    /// Height of one panel in pixels.
    pub panel_height: u32,
    /// Log₁₀ y axis per quantity (missing entries = linear).
    pub log_scale: Vec<bool>,
}

impl Default for TraceOptions {
    fn default() -> Self {
        TraceOptions {
            burn_in: None,
            max_walkers: 32,
            max_points: 1500,
            width: 1000,
            panel_height: 160,
            log_scale: Vec::new(),
        }
    }
}

/// Draws `chains[q][walker][step]` for every quantity `q` (named `names[q]`) to `path` (PNG).
pub fn trace_plot(
    path: &Path,
    names: &[String],
    chains: &[Vec<Vec<f64>>],
    opts: &TraceOptions,
) -> Result<(), PlotError> {
    let k = names.len();
    if k == 0 || chains.len() != k {
        return Err(PlotError::Input(format!(
            "{} names but {} chain sets",
            k,
            chains.len()
        )));
    }
    let n_steps = chains[0].first().map_or(0, Vec::len);
    if n_steps < 2 {
        return Err(PlotError::Input("trace plot needs at least 2 steps".into()));
    }
    if opts.max_walkers == 0 || opts.max_points < 2 || opts.width < 200 || opts.panel_height < 60 {
        return Err(PlotError::Input(
            "max_walkers > 0, max_points >= 2, width >= 200 and panel_height >= 60 required".into(),
        ));
    }
    ensure_fonts()?;
    let tmp = temp_path(path);
    let err = drawing_error(path);
    {
        let root = BitMapBackend::new(&tmp, (opts.width, opts.panel_height * k as u32))
            .into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(&e))?;
        let panels = root.split_evenly((k, 1));
        let stride = n_steps.div_ceil(opts.max_points).max(1);
        for (q, area) in panels.iter().enumerate() {
            let log = opts.log_scale.get(q).copied().unwrap_or(false);
            let tr = |v: f64| if log { v.log10() } else { v };
            let walkers = &chains[q];
            let w_stride = walkers.len().div_ceil(opts.max_walkers).max(1);
            let (lo, hi) = walkers
                .iter()
                .flatten()
                .map(|&v| tr(v))
                .filter(|v| v.is_finite())
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| {
                    (l.min(v), h.max(v))
                });
            let (lo, hi) = if lo.is_finite() && hi > lo {
                let pad = 0.05 * (hi - lo);
                (lo - pad, hi + pad)
            } else if lo.is_finite() {
                (lo - 0.5, lo + 0.5)
            } else {
                (0.0, 1.0)
            };
            let bottom = q + 1 == k;
            let mut chart = ChartBuilder::on(area)
                .margin(6)
                .x_label_area_size(if bottom { 36 } else { 14 })
                .y_label_area_size(80)
                .build_cartesian_2d(0.0..(n_steps - 1) as f64, lo..hi)
                .map_err(|e| err(&e))?;
            let fmt_y = |v: &f64| tick(*v, log);
            let fmt_x = |v: &f64| format!("{v:.0}");
            let name = if log {
                format!("{} (log)", names[q])
            } else {
                names[q].clone()
            };
            let mut mesh = chart.configure_mesh();
            mesh.disable_mesh()
                .y_labels(4)
                .x_labels(if bottom { 8 } else { 0 })
                .y_label_formatter(&fmt_y)
                .x_label_formatter(&fmt_x)
                .y_desc(name)
                .label_style(("sans-serif", 12));
            if bottom {
                mesh.x_desc("step");
            }
            mesh.draw().map_err(|e| err(&e))?;
            if let Some(b) = opts.burn_in.filter(|&b| b > 0 && b < n_steps) {
                chart
                    .draw_series(std::iter::once(Rectangle::new(
                        [(0.0, lo), (b as f64, hi)],
                        RGBColor(200, 200, 200).mix(0.35).filled(),
                    )))
                    .map_err(|e| err(&e))?;
                chart
                    .draw_series(std::iter::once(PathElement::new(
                        vec![(b as f64, lo), (b as f64, hi)],
                        RED.stroke_width(2),
                    )))
                    .map_err(|e| err(&e))?;
            }
            for (wi, w) in walkers.iter().enumerate().step_by(w_stride) {
                let color = Palette99::pick(wi).mix(0.5);
                let pts: Vec<(f64, f64)> = w
                    .iter()
                    .enumerate()
                    .step_by(stride)
                    .map(|(s, &v)| (s as f64, tr(v)))
                    .filter(|p| p.1.is_finite())
                    .collect();
                chart
                    .draw_series(std::iter::once(PathElement::new(
                        pts,
                        color.stroke_width(1),
                    )))
                    .map_err(|e| err(&e))?;
            }
        }
        if let Some(b) = opts.burn_in.filter(|&b| b > 0 && b < n_steps) {
            root.draw(&Text::new(
                format!("burn-in: {b} steps (shaded)"),
                (opts.width as i32 - 260, 6),
                ("sans-serif", 14).into_font().color(&RED),
            ))
            .map_err(|e| err(&e))?;
        }
        root.present().map_err(|e| err(&e))?;
    }
    finish(&tmp, path)
}
