//! Where the ejecta came from (`ejecta plot launch`): from the `[[ejecta_launch]]` cells of one
//! or more `ejecta analyze` summaries (docs/diagnostics.md §5a), the part of β_A − 1 and the
//! escaping mass launched within a distance r of the impact axis, summed over the speed bands,
//! against r. Two runs that differ in one respect (boulders near the site, say) show in which
//! rings the difference in β arises; cumulative curves read the same whatever the rings.

use std::path::Path;

use anyhow::{Context, Result, bail};
use plotters::prelude::*;

use super::history::colour;
use super::plot_err;

/// The launch rings of one analysed snapshot.
#[derive(Clone, Debug, PartialEq)]
pub struct Launch {
    /// Legend label.
    pub label: String,
    /// Ring edges (m), increasing: ring k spans `edges_m[k]..edges_m[k + 1]`.
    pub edges_m: Vec<f64>,
    /// Part of β_A − 1 launched from each ring, all speed bands together.
    pub beta_share: Vec<f64>,
    /// Escaping mass launched from each ring (kg), all speed bands together.
    pub mass_kg: Vec<f64>,
    /// β_A of the whole snapshot (`[beta]`), whose excess the shares add up to when the rings
    /// hold all the ejecta.
    pub beta_a: f64,
    /// Ejected mass of the whole snapshot (`[mass]`, kg).
    pub ejected_mass_kg: f64,
}

/// A number at `key` of the table `t`; errors name the file, the table and the key.
fn number(path: &Path, t: &toml::Table, section: &str, key: &str) -> Result<f64> {
    crate::campaign::keypath::get_number(t, key)
        .map_err(|e| anyhow::anyhow!("{}: {section}: {e}", path.display()))
}

impl Launch {
    /// Reads the summary `ejecta analyze` wrote (`--out`) of a snapshot analysed with its
    /// initial state; errors name the file and what is missing, and say how to get it.
    pub fn read(path: &Path, label: &str) -> Result<Launch> {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("cannot read {}", path.display()))?;
        let t: toml::Table = toml::from_str(&text)
            .with_context(|| format!("{}: not a TOML file", path.display()))?;
        let section = |name: &str| {
            t.get(name).and_then(toml::Value::as_table).ok_or_else(|| {
                anyhow::anyhow!(
                    "{}: no [{name}] table (is it a summary of `ejecta analyze`?)",
                    path.display()
                )
            })
        };
        let beta_a = number(path, section("beta")?, "[beta]", "beta_a")?;
        let ejected_mass_kg = number(path, section("mass")?, "[mass]", "ejected_mass_kg")?;
        let Some(cells) = t.get("ejecta_launch").and_then(toml::Value::as_array) else {
            bail!(
                "{}: no [[ejecta_launch]] cells; run `ejecta analyze` with --initial (or --run) on a snapshot with escaping material",
                path.display()
            );
        };
        let mut l = Launch {
            label: label.to_string(),
            edges_m: Vec::new(),
            beta_share: Vec::new(),
            mass_kg: Vec::new(),
            beta_a,
            ejected_mass_kg,
        };
        for (k, cell) in cells.iter().enumerate() {
            let at = format!("[[ejecta_launch]] {}", k + 1);
            let Some(cell) = cell.as_table() else {
                bail!("{}: {at} is not a table", path.display());
            };
            if !cell.contains_key("beta_a_share") {
                bail!(
                    "{}: {at} has no `beta_a_share` (summaries written before it was added lack it); analyse the snapshot again",
                    path.display()
                );
            }
            let ring = [
                number(path, cell, &at, "ring_inner_m")?,
                number(path, cell, &at, "ring_outer_m")?,
            ];
            let share = number(path, cell, &at, "beta_a_share")?;
            let mass = number(path, cell, &at, "mass_kg")?;
            // The rings repeat once per speed band, each band listing them inwards out; a ring
            // not seen yet must continue the ones before it.
            let r = match l.edges_m.windows(2).position(|w| w == ring) {
                Some(r) => r,
                None => {
                    if l.edges_m.is_empty() {
                        l.edges_m.push(ring[0]);
                    } else if l.edges_m.last() != Some(&ring[0]) {
                        bail!(
                            "{}: {at}: ring {}–{} m does not follow the rings before it",
                            path.display(),
                            ring[0],
                            ring[1]
                        );
                    }
                    l.edges_m.push(ring[1]);
                    l.beta_share.push(0.0);
                    l.mass_kg.push(0.0);
                    l.mass_kg.len() - 1
                }
            };
            l.beta_share[r] += share;
            l.mass_kg[r] += mass;
        }
        if l.edges_m.is_empty() {
            bail!("{}: [[ejecta_launch]] is empty", path.display());
        }
        Ok(l)
    }

    /// The cumulative curve of `per_ring` against the outer edges: (r, amount launched within r),
    /// starting at the innermost edge with 0.
    fn cumulative(&self, per_ring: &[f64]) -> Vec<(f64, f64)> {
        let mut acc = 0.0;
        let mut out = vec![(self.edges_m[0], 0.0)];
        for (r, v) in self.edges_m[1..].iter().zip(per_ring) {
            acc += v;
            out.push((*r, acc));
        }
        out
    }

    /// The outer edge of the outermost ring that launched any mass (the last edge when none did).
    pub fn outermost_edge_m(&self) -> f64 {
        self.mass_kg
            .iter()
            .rposition(|&m| m > 0.0)
            .map_or(self.edges_m[self.edges_m.len() - 1], |k| {
                self.edges_m[k + 1]
            })
    }

    /// (r, part of β_A − 1 launched within r) at the ring edges.
    pub fn cumulative_beta(&self) -> Vec<(f64, f64)> {
        self.cumulative(&self.beta_share)
    }

    /// (r, escaping mass launched within r, kg) at the ring edges.
    pub fn cumulative_mass_kg(&self) -> Vec<(f64, f64)> {
        self.cumulative(&self.mass_kg)
    }
}

/// Figure size (pixels).
pub const LAUNCH_FIGURE_SIZE: (u32, u32) = (1400, 560);

/// Draws the runs' cumulative β_A − 1 and escaping mass against launch distance into the PNG
/// `path` (atomically).
pub fn launch_figure(path: &Path, title: &str, runs: &[Launch]) -> Result<()> {
    if runs.is_empty() {
        bail!("no runs to draw");
    }
    super::draw_png(path, |tmp| draw(tmp, title, runs))
}

/// What a panel draws of a run: its cumulative curve and its whole-snapshot total.
type Pick = fn(&Launch) -> (Vec<(f64, f64)>, f64);

fn draw(path: &Path, title: &str, runs: &[Launch]) -> Result<()> {
    let root = BitMapBackend::new(path, LAUNCH_FIGURE_SIZE).into_drawing_area();
    root.fill(&WHITE).map_err(plot_err)?;
    let root = root.titled(title, ("sans-serif", 20)).map_err(plot_err)?;
    let panels = root.split_evenly((1, 2));
    // The axis ends at the outermost ring that launched anything: outer rings left empty by
    // generous edges would only squeeze the curves.
    let (r0, _) = super::finite_range(runs.iter().flat_map(|r| r.edges_m.iter()));
    let r1 = runs
        .iter()
        .map(Launch::outermost_edge_m)
        .fold(f64::NEG_INFINITY, f64::max);
    let r1 = if r1 > r0 { r1 } else { r0 + 1.0 };
    let panel = |area: &DrawingArea<BitMapBackend<'_>, plotters::coord::Shift>,
                 pick: Pick,
                 caption: &str,
                 y_desc: &str|
     -> Result<()> {
        let curves: Vec<(Vec<(f64, f64)>, f64)> = runs
            .iter()
            .map(|r| {
                let (mut curve, total) = pick(r);
                curve.retain(|p| p.0 <= r1);
                (curve, total)
            })
            .collect();
        let (lo, hi) = super::finite_range(
            curves
                .iter()
                .flat_map(|(c, total)| c.iter().map(|p| &p.1).chain(std::iter::once(total))),
        );
        let (lo, hi) = (lo.min(0.0), hi.max(0.0));
        let span = if hi > lo { hi - lo } else { 1.0 };
        let mut chart = ChartBuilder::on(area)
            .caption(caption, ("sans-serif", 16))
            .margin(15)
            .x_label_area_size(45)
            .y_label_area_size(80)
            .build_cartesian_2d(r0..r1, (lo - 0.03 * span)..(hi + 0.08 * span))
            .map_err(plot_err)?;
        chart
            .configure_mesh()
            .max_light_lines(0)
            .x_desc("launch distance from the impact axis r (m)")
            .y_desc(y_desc)
            .y_label_formatter(&|v| super::tick_label(*v, 3, 1e-2, 1e4))
            .draw()
            .map_err(plot_err)?;
        for (k, (r, (curve, total))) in runs.iter().zip(curves).enumerate() {
            let c = colour(k);
            chart
                .draw_series(LineSeries::new(curve.iter().copied(), c.stroke_width(2)))
                .map_err(plot_err)?
                .label(r.label.clone())
                .legend(move |(x, y)| PathElement::new([(x, y), (x + 16, y)], c.stroke_width(2)));
            chart
                .draw_series(curve.iter().map(|&p| Circle::new(p, 3, c.filled())))
                .map_err(plot_err)?;
            // The snapshot's total, which the curve reaches when the rings hold all ejecta.
            chart
                .draw_series(DashedLineSeries::new(
                    [(r0, total), (r1, total)],
                    6,
                    4,
                    c.mix(0.6).stroke_width(1),
                ))
                .map_err(plot_err)?;
        }
        super::draw_legend(&mut chart, SeriesLabelPosition::UpperLeft)
    };
    panel(
        &panels[0],
        |l| (l.cumulative_beta(), l.beta_a - 1.0),
        "β_A − 1 launched within r (dashed: all ejecta)",
        "β_A − 1",
    )?;
    panel(
        &panels[1],
        |l| (l.cumulative_mass_kg(), l.ejected_mass_kg),
        "escaping mass launched within r (dashed: all ejecta)",
        "mass (kg)",
    )?;
    root.present().map_err(plot_err)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A summary with two bands over the rings 0–5–10 m.
    const SUMMARY: &str = r#"
[beta]
beta_a = 1.5
[mass]
ejected_mass_kg = 40.0
[[ejecta_launch]]
ring_inner_m = 0.0
ring_outer_m = 5.0
mass_kg = 10.0
beta_a_share = 0.1
[[ejecta_launch]]
ring_inner_m = 5.0
ring_outer_m = 10.0
mass_kg = 20.0
beta_a_share = 0.25
[[ejecta_launch]]
ring_inner_m = 0.0
ring_outer_m = 5.0
mass_kg = 4.0
beta_a_share = 0.1
[[ejecta_launch]]
ring_inner_m = 5.0
ring_outer_m = 10.0
mass_kg = 6.0
beta_a_share = 0.05
"#;

    #[test]
    fn bands_add_up_per_ring_and_the_curves_accumulate() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("launch.toml");
        std::fs::write(&path, SUMMARY).unwrap();
        let l = Launch::read(&path, "run").unwrap();
        assert_eq!(l.edges_m, [0.0, 5.0, 10.0]);
        assert_eq!(l.mass_kg, [14.0, 26.0]);
        assert!((l.beta_share[0] - 0.2).abs() < 1e-12 && (l.beta_share[1] - 0.3).abs() < 1e-12);
        let beta = l.cumulative_beta();
        assert_eq!(beta[0], (0.0, 0.0));
        assert!((beta[2].1 - (l.beta_a - 1.0)).abs() < 1e-12);
        assert_eq!(
            l.cumulative_mass_kg(),
            [(0.0, 0.0), (5.0, 14.0), (10.0, 40.0)]
        );
        assert_eq!(l.outermost_edge_m(), 10.0);
        let mut inner = l.clone();
        inner.mass_kg[1] = 0.0;
        assert_eq!(inner.outermost_edge_m(), 5.0);
        let png = dir.path().join("launch.png");
        launch_figure(&png, "test", &[l.clone(), l]).unwrap();
        assert!(std::fs::metadata(&png).unwrap().len() > 1000);
        assert!(!dir.path().join("launch.tmp.png").exists());
    }

    #[test]
    fn summaries_without_the_cells_are_refused_with_the_reason() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("launch.toml");
        let cases = [
            ("[mass]\nejected_mass_kg = 1.0\n", "no [beta]"),
            (
                "[beta]\nbeta_a = 1.2\n[mass]\nejected_mass_kg = 1.0\n",
                "--initial",
            ),
            (
                &SUMMARY.replace("beta_a_share = 0.25\n", "")[..],
                "[[ejecta_launch]] 2 has no `beta_a_share`",
            ),
            (
                &SUMMARY.replace(
                    "ring_inner_m = 5.0\nring_outer_m = 10.0\nmass_kg = 20.0",
                    "ring_inner_m = 6.0\nring_outer_m = 10.0\nmass_kg = 20.0",
                )[..],
                "does not follow",
            ),
            ("not toml [", "not a TOML file"),
        ];
        for (text, want) in cases {
            std::fs::write(&path, text).unwrap();
            let e = format!("{:#}", Launch::read(&path, "r").unwrap_err());
            assert!(e.contains(want), "{want}: {e}");
        }
    }
}
