//! Energy budget of one or more runs (`ejecta plot energy`): where the energy of the initial
//! state goes, from each run's `log.csv` (docs/sph.md, "Outputs"). Three panels against time
//! after t = 0, each as a fraction of the run's initial energy E0 = KE(0) + U(0):
//! - the kinetic energy KE;
//! - the artificial viscosity's heating Q (the `viscous_heating` column, written when the
//!   scenario sets `[output] viscous_heating = true`);
//! - the rest of the internal-energy change, U − U(0) − Q: the work of the pressure (compaction
//!   included) and of the deviatoric stress.
//!
//! Time is on a log axis, so the first milliseconds of an impact (where the viscosity does its
//! work) and the late crater flow show on one figure; so is the kinetic energy, which falls by
//! decades. The two heating panels are linear, from 0 (pressure work can change sign).

use std::path::Path;

use anyhow::{Result, anyhow, bail};
use plotters::prelude::*;

use super::history::colour;
use super::plot_err;

/// The columns read from `log.csv`.
const COLUMNS: [&str; 4] = [
    "time",
    "kinetic_energy",
    "internal_energy",
    "viscous_heating",
];

/// The energy budget of one run.
#[derive(Clone, Debug, PartialEq)]
pub struct Budget {
    /// Legend label.
    pub label: String,
    /// Initial energy KE(0) + U(0) (J), the unit of the fractions below.
    pub initial_energy_j: f64,
    /// Times of the rows after t = 0 (s), increasing.
    pub time_s: Vec<f64>,
    /// KE/E0 at each time.
    pub kinetic: Vec<f64>,
    /// Q/E0.
    pub viscous: Vec<f64>,
    /// (U − U(0) − Q)/E0.
    pub other: Vec<f64>,
}

impl Budget {
    /// Reads a run's `log.csv`; errors name the file, the data row and the column, and say how
    /// to get the viscous heating when the run did not keep it.
    pub fn read(path: &Path, label: &str) -> Result<Budget> {
        let (rdr, header) = super::open_csv(path)?;
        let cols = super::column_indices(path, &header, &COLUMNS)?;
        let rows = super::numeric_rows(path, rdr, &header, &cols).map_err(|e| {
            if e.to_string().contains("column `viscous_heating`: ``") {
                anyhow!(
                    "{e}: the run kept no energy budget; run it with `[output] viscous_heating = true`"
                )
            } else {
                e
            }
        })?;
        let Some(first) = rows.first() else {
            bail!("{}: no data rows", path.display());
        };
        let (u0, e0) = (first[2], first[1] + first[2]);
        if !(e0.is_finite() && e0 > 0.0) {
            bail!(
                "{}: data row 1: initial energy {e0} J is not positive",
                path.display()
            );
        }
        let mut b = Budget {
            label: label.to_string(),
            initial_energy_j: e0,
            time_s: Vec::new(),
            kinetic: Vec::new(),
            viscous: Vec::new(),
            other: Vec::new(),
        };
        let mut previous_s = f64::NEG_INFINITY;
        for (r, row) in rows.iter().enumerate() {
            let [t, ke, u, q] = [row[0], row[1], row[2], row[3]];
            super::check_time(path, r + 1, "time", t, previous_s)?;
            previous_s = t;
            if t > 0.0 {
                b.time_s.push(t);
                b.kinetic.push(ke / e0);
                b.viscous.push(q / e0);
                b.other.push((u - u0 - q) / e0);
            }
        }
        if b.time_s.is_empty() {
            bail!("{}: no row after t = 0", path.display());
        }
        Ok(b)
    }
}

/// Figure size (pixels).
pub const ENERGY_FIGURE_SIZE: (u32, u32) = (1800, 560);

/// Draws the budgets of `runs` into the PNG `path` (atomically).
pub fn energy_figure(path: &Path, title: &str, runs: &[Budget]) -> Result<()> {
    if runs.is_empty() {
        bail!("no runs to draw");
    }
    super::draw_png(path, |tmp| draw(tmp, title, runs))
}

/// Which fraction a panel draws.
type Pick = fn(&Budget) -> &[f64];

fn draw(path: &Path, title: &str, runs: &[Budget]) -> Result<()> {
    let root = BitMapBackend::new(path, ENERGY_FIGURE_SIZE).into_drawing_area();
    root.fill(&WHITE).map_err(plot_err)?;
    let root = root.titled(title, ("sans-serif", 20)).map_err(plot_err)?;
    let panels = root.split_evenly((1, 3));
    let (t0, t1) = super::finite_range(runs.iter().flat_map(|r| r.time_s.iter()));
    let (t0, t1) = (t0 / 1.5, t1 * 1.5);
    let positive = |pick: Pick| {
        let (lo, hi) = super::finite_range(
            runs.iter()
                .flat_map(|r| pick(r).iter())
                .filter(|&&v| v > 0.0),
        );
        if lo.is_finite() {
            (lo / 2.0, (hi * 2.0).max(lo))
        } else {
            (1e-6, 1.0)
        }
    };
    let (y0, y1) = positive(|b| &b.kinetic);
    let caption = "kinetic energy / E0";
    let mut chart = ChartBuilder::on(&panels[0])
        .caption(caption, ("sans-serif", 16))
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(80)
        .build_cartesian_2d((t0..t1).log_scale(), (y0..y1).log_scale())
        .map_err(plot_err)?;
    super::time_mesh(&mut chart, caption)?;
    for (k, r) in runs.iter().enumerate() {
        let points = r
            .time_s
            .iter()
            .zip(&r.kinetic)
            .map(|(&t, &v)| (t, v))
            .filter(|&(_, v)| v > 0.0);
        series(&mut chart, points, k, &r.label)?;
    }
    super::draw_legend(&mut chart, SeriesLabelPosition::LowerLeft)?;
    linear_panel(
        &panels[1],
        runs,
        |b| &b.viscous,
        "viscous heating: Q / E0",
        (t0, t1),
        SeriesLabelPosition::LowerRight,
    )?;
    linear_panel(
        &panels[2],
        runs,
        |b| &b.other,
        "pressure and stress work: (U − U0 − Q) / E0",
        (t0, t1),
        SeriesLabelPosition::UpperLeft,
    )?;
    root.present().map_err(plot_err)?;
    Ok(())
}

/// A panel of one fraction on a linear axis (it may change sign) against log time.
fn linear_panel(
    area: &DrawingArea<BitMapBackend<'_>, plotters::coord::Shift>,
    runs: &[Budget],
    pick: Pick,
    caption: &str,
    (t0, t1): (f64, f64),
    legend: SeriesLabelPosition,
) -> Result<()> {
    let (lo, hi) = super::finite_range(runs.iter().flat_map(|r| pick(r).iter()));
    let (lo, hi) = (lo.min(0.0), hi.max(0.0));
    let span = if hi > lo { hi - lo } else { 1e-6 };
    let mut chart = ChartBuilder::on(area)
        .caption(caption, ("sans-serif", 16))
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(80)
        .build_cartesian_2d((t0..t1).log_scale(), (lo - 0.05 * span)..(hi + 0.05 * span))
        .map_err(plot_err)?;
    super::time_mesh(&mut chart, caption)?;
    for (k, r) in runs.iter().enumerate() {
        let points = r.time_s.iter().zip(pick(r)).map(|(&t, &v)| (t, v));
        series(&mut chart, points, k, &r.label)?;
    }
    super::draw_legend(&mut chart, legend)
}

fn series<DB: DrawingBackend, X, Y>(
    chart: &mut ChartContext<'_, DB, Cartesian2d<X, Y>>,
    points: impl Iterator<Item = (f64, f64)>,
    k: usize,
    label: &str,
) -> Result<()>
where
    X: Ranged<ValueType = f64>,
    Y: Ranged<ValueType = f64>,
{
    let c = colour(k);
    chart
        .draw_series(LineSeries::new(points, c.stroke_width(2)))
        .map_err(plot_err)?
        .label(label.to_string())
        .legend(move |(x, y)| PathElement::new([(x, y), (x + 16, y)], c.stroke_width(2)));
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    const HEADER: &str = "step,time,dt,kinetic_energy,internal_energy,total_energy,momentum_x,\
momentum_y,momentum_z,angular_momentum_x,angular_momentum_y,angular_momentum_z,mass,dt_limiter,\
dt_particle,viscous_heating\n";

    fn row(step: u32, t: f64, ke: f64, u: f64, q: &str) -> String {
        format!(
            "{step},{t},0.1,{ke},{u},{},0,0,0,0,0,0,1,Courant,3,{q}\n",
            ke + u
        )
    }

    #[test]
    fn fractions_of_the_initial_energy() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("log.csv");
        let text = format!(
            "{HEADER}{}{}{}",
            row(0, 0.0, 90.0, 10.0, "0"),
            row(10, 0.5, 30.0, 70.0, "50"),
            row(20, 1.0, 5.0, 95.0, "80")
        );
        std::fs::write(&path, text).unwrap();
        let b = Budget::read(&path, "r").unwrap();
        assert_eq!(b.initial_energy_j, 100.0);
        assert_eq!(b.time_s, [0.5, 1.0]);
        assert_eq!(b.kinetic, [0.3, 0.05]);
        assert_eq!(b.viscous, [0.5, 0.8]);
        // U − U0 − Q: 70 − 10 − 50 and 95 − 10 − 80.
        assert_eq!(b.other, [0.1, 0.05]);
    }

    #[test]
    fn a_run_without_the_budget_is_told_how_to_get_one() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("log.csv");
        let text = format!(
            "{HEADER}{}{}",
            row(0, 0.0, 90.0, 10.0, ""),
            row(10, 0.5, 30.0, 70.0, "")
        );
        std::fs::write(&path, text).unwrap();
        let err = Budget::read(&path, "r").unwrap_err().to_string();
        assert!(
            err.contains("data row 1") && err.contains("viscous_heating = true"),
            "{err}"
        );
        // A log from before the column existed names the missing column.
        std::fs::write(&path, "step,time,kinetic_energy,internal_energy\n0,0,1,0\n").unwrap();
        let err = Budget::read(&path, "r").unwrap_err().to_string();
        assert!(err.contains("no `viscous_heating` column"), "{err}");
        // Times that go back are refused.
        let text = format!(
            "{HEADER}{}{}{}",
            row(0, 0.0, 90.0, 10.0, "0"),
            row(10, 0.5, 30.0, 70.0, "1"),
            row(20, 0.5, 30.0, 70.0, "1")
        );
        std::fs::write(&path, text).unwrap();
        let err = Budget::read(&path, "r").unwrap_err().to_string();
        assert!(
            err.contains("data row 3") && err.contains("does not increase"),
            "{err}"
        );
    }
}
