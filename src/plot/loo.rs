//! Leave-one-out figure of a surrogate: predicted vs actual per output, with error bars and the 1:1 line.

use std::path::Path;

use anyhow::{Context, Result, anyhow};
use plotters::coord::Shift;
use plotters::prelude::*;

use super::plot_err;

/// One output's leave-one-out results, in the output's original units.
pub struct LooPanel<'a> {
    /// Output name (axis title).
    pub name: &'a str,
    /// Training values.
    pub actual: &'a [f64],
    /// LOO predictive means.
    pub mean: &'a [f64],
    /// LOO predictive standard deviations.
    pub sd: &'a [f64],
    /// Root-mean-square LOO error.
    pub rmse: f64,
    /// Q² = 1 − Σ(y − μ)² / Σ(y − ȳ)².
    pub q2: f64,
    /// Fraction of runs inside their 95 % interval.
    pub coverage95: f64,
}

/// Draws one panel per output side by side into a PNG at `path`, atomically (a temporary
/// file renamed onto `path`).
pub fn loo_figure(path: &Path, panels: &[LooPanel]) -> Result<()> {
    if panels.is_empty() {
        return Err(anyhow!("no outputs to plot"));
    }
    super::draw_png(path, |tmp| draw(tmp, panels))
}

fn draw(path: &Path, panels: &[LooPanel]) -> Result<()> {
    let width = 480 * panels.len() as u32;
    let root = BitMapBackend::new(path, (width, 500)).into_drawing_area();
    root.fill(&WHITE).map_err(plot_err)?;
    let root = root
        .titled(
            "Leave-one-out: predicted vs actual (error bars: 95 % predictive interval)",
            ("sans-serif", 20),
        )
        .map_err(plot_err)?;
    for (area, panel) in root.split_evenly((1, panels.len())).iter().zip(panels) {
        draw_panel(area, panel)?;
    }
    root.present()
        .with_context(|| format!("cannot write {}", path.display()))?;
    Ok(())
}

fn draw_panel(area: &DrawingArea<BitMapBackend, Shift>, p: &LooPanel) -> Result<()> {
    let n = p.actual.len();
    let lower: Vec<f64> = (0..n).map(|i| p.mean[i] - 2.0 * p.sd[i]).collect();
    let upper: Vec<f64> = (0..n).map(|i| p.mean[i] + 2.0 * p.sd[i]).collect();
    // Positive outputs spanning decades (e.g. ejected mass) are drawn on log axes.
    let all_pos = p.actual.iter().chain(p.mean).all(|v| *v > 0.0);
    let (amin, amax) = super::finite_range(p.actual.iter().chain(p.mean));
    let log = all_pos && amax / amin > 100.0;
    let floor = amin / 10.0;
    let t = |v: f64| if log { v.max(floor).log10() } else { v };
    let (lo, hi) = super::finite_range(
        p.actual
            .iter()
            .chain(p.mean)
            .chain(&lower)
            .chain(&upper)
            .map(|v| t(*v))
            .collect::<Vec<_>>()
            .iter(),
    );
    let (mut lo, mut hi) = (lo, hi);
    if !(lo.is_finite() && hi.is_finite()) {
        return Err(anyhow!("output {} has no finite values to plot", p.name));
    }
    if hi - lo <= 0.0 {
        hi += 0.5 * hi.abs().max(1.0);
        lo -= 0.5 * lo.abs().max(1.0);
    }
    let pad = 0.05 * (hi - lo);
    let (lo, hi) = (lo - pad, hi + pad);
    let caption = format!(
        "{}   RMSE {}, Q² {:.3}, 95 % cov. {:.2}",
        p.name,
        super::tick_label(p.rmse, 3, 1e-2, 1e4),
        p.q2,
        p.coverage95
    );
    let label = |v: &f64| {
        if log {
            super::tick_label(10f64.powf(*v), 3, 1e-2, 1e4)
        } else {
            super::tick_label(*v, 3, 1e-2, 1e4)
        }
    };
    let scale = if log { " [log axis]" } else { "" };
    let mut chart = ChartBuilder::on(area)
        .caption(caption, ("sans-serif", 15))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(lo..hi, lo..hi)
        .map_err(plot_err)?;
    chart
        .configure_mesh()
        .max_light_lines(0)
        .x_desc(format!("{} (SPH run){scale}", p.name))
        .y_desc(format!("{} (LOO prediction){scale}", p.name))
        .x_label_formatter(&label)
        .y_label_formatter(&label)
        .draw()
        .map_err(plot_err)?;
    chart
        .draw_series(LineSeries::new([(lo, lo), (hi, hi)], BLACK.mix(0.6)))
        .map_err(plot_err)?;
    let blue = RGBColor(31, 119, 180);
    chart
        .draw_series((0..n).map(|i| {
            let x = t(p.actual[i]);
            PathElement::new([(x, t(lower[i])), (x, t(upper[i]))], blue.mix(0.5))
        }))
        .map_err(plot_err)?;
    chart
        .draw_series((0..n).map(|i| Circle::new((t(p.actual[i]), t(p.mean[i])), 3, blue.filled())))
        .map_err(plot_err)?;
    Ok(())
}
