//! Cross-sections of an impact run (the analogue of Fig. 4b of Raducan et al. 2024, Nat. Astron.
//! 8, 445): the particles within a slab about the x = 0 and the z = 0 plane, coloured by material,
//! with the outline of the pre-impact body in red and the impact direction at the impact point.
//! A close-up ([`SliceInput::zoom_m`]) shows instead the two planes through the impact point that
//! contain the impact axis (x = x_i and y = y_i for a vertical impact), in a window about it: the
//! crater's cross-sections.
//!
//! Particles come from a csv snapshot (`docs/diagnostics.md` §1) with the model fields
//! `initial_x, initial_y, initial_z` (pre-impact positions, `crate::impact::INITIAL_POSITION_FIELDS`)
//! and `removed` (1 for escaped ejecta taken out of the SPH, `crate::sph::particles::REMOVED_FIELD`)
//! when the run wrote them. Removed particles are not drawn: their stored positions are where they
//! left the simulation, not where they are.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, anyhow, bail};
use plotters::coord::Shift;
use plotters::prelude::*;

use super::plot_err;

use crate::impact::INITIAL_POSITION_FIELDS;
use crate::sph::particles::REMOVED_FIELD;

/// The per-particle fields the slice figure uses.
#[derive(Clone, Debug, PartialEq)]
pub struct SliceParticles {
    /// Positions (m).
    pub position_m: Vec<[f64; 3]>,
    /// Material names ("?" when the file has no `material` column).
    pub material: Vec<String>,
    /// Pre-impact positions (m), when the file has the `initial_x/y/z` fields.
    pub initial_m: Option<Vec<[f64; 3]>>,
    /// Whether each particle was removed from the SPH as escaped ejecta.
    pub removed: Vec<bool>,
    /// Mean particle spacing, the mean of (m/ρ)^{1/3} (m), when the file has `mass` and `density`.
    pub mean_spacing_m: Option<f64>,
    /// Each particle's size (m/ρ)^{1/3} (m), with `mass` and `density` (0 where either is not
    /// positive).
    pub size_m: Option<Vec<f64>>,
}

/// Reads the fields of [`SliceParticles`] from a csv snapshot; errors name the file, the line and
/// the column.
pub fn read_particles(path: &Path) -> Result<SliceParticles> {
    let mut rdr = csv::ReaderBuilder::new()
        .comment(Some(b'#'))
        .trim(csv::Trim::All)
        .from_path(path)
        .with_context(|| format!("cannot read snapshot {}", path.display()))?;
    let header = rdr
        .headers()
        .with_context(|| format!("snapshot {}: cannot read the header", path.display()))?
        .clone();
    let find = |name: &str| header.iter().position(|h| h == name);
    let need = |name: &str| {
        find(name).with_context(|| {
            format!(
                "snapshot {}: required column `{name}` is missing from the header",
                path.display()
            )
        })
    };
    let pos = [need("x")?, need("y")?, need("z")?];
    let initial: Vec<Option<usize>> = INITIAL_POSITION_FIELDS.iter().map(|f| find(f)).collect();
    let initial = match initial.iter().filter(|c| c.is_some()).count() {
        0 => None,
        3 => Some([0, 1, 2].map(|k| initial[k].unwrap_or_default())),
        _ => bail!(
            "snapshot {}: has only some of the columns {}",
            path.display(),
            INITIAL_POSITION_FIELDS.join(", ")
        ),
    };
    let (material_col, removed_col) = (find("material"), find(REMOVED_FIELD));
    let spacing_cols = find("mass").zip(find("density"));
    let mut p = SliceParticles {
        position_m: Vec::new(),
        material: Vec::new(),
        initial_m: initial.map(|_| Vec::new()),
        removed: Vec::new(),
        mean_spacing_m: None,
        size_m: spacing_cols.map(|_| Vec::new()),
    };
    let mut spacing_sum = 0.0;
    for rec in rdr.records() {
        let rec = rec.map_err(|e| {
            let line = e.position().map_or(0, csv::Position::line);
            anyhow!("snapshot {}, line {line}: {e}", path.display())
        })?;
        let line = rec.position().map_or(0, csv::Position::line);
        let num = |j: usize| -> Result<f64> {
            let text = rec.get(j).unwrap_or("");
            text.parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .with_context(|| {
                    format!(
                        "snapshot {}, line {line}, column `{}`: {text:?} is not a finite number",
                        path.display(),
                        &header[j]
                    )
                })
        };
        p.position_m
            .push([num(pos[0])?, num(pos[1])?, num(pos[2])?]);
        if let (Some(cols), Some(v)) = (initial, p.initial_m.as_mut()) {
            v.push([num(cols[0])?, num(cols[1])?, num(cols[2])?]);
        }
        p.material.push(
            material_col
                .and_then(|j| rec.get(j))
                .unwrap_or("?")
                .to_string(),
        );
        p.removed
            .push(removed_col.map(&num).transpose()?.is_some_and(|r| r != 0.0));
        if let (Some((m, rho)), Some(sizes)) = (spacing_cols, p.size_m.as_mut()) {
            let (m, rho) = (num(m)?, num(rho)?);
            let size = if m > 0.0 && rho > 0.0 {
                (m / rho).cbrt()
            } else {
                0.0
            };
            spacing_sum += size;
            sizes.push(size);
        }
    }
    if p.position_m.is_empty() {
        bail!("snapshot {} has no particle rows", path.display());
    }
    if spacing_cols.is_some() && spacing_sum > 0.0 {
        p.mean_spacing_m = Some(spacing_sum / p.position_m.len() as f64);
    }
    Ok(p)
}

/// Which snapshot of a run to draw.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SnapshotChoice {
    /// The one with the highest index.
    Last,
    /// `snapshots/NNNNN.csv` with this index.
    Index(u64),
}

impl std::str::FromStr for SnapshotChoice {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        if s == "last" {
            return Ok(SnapshotChoice::Last);
        }
        s.parse::<u64>()
            .map(SnapshotChoice::Index)
            .map_err(|_| format!("`{s}`: expected a snapshot index or `last`"))
    }
}

/// The csv snapshots `RUN_DIR/snapshots/NNNNN.csv` of a run, sorted by index.
pub fn list_snapshots(run_dir: &Path) -> Result<Vec<(u64, PathBuf)>> {
    let dir = run_dir.join(crate::sph::io::out_dir::SNAPSHOT_DIR);
    let entries = std::fs::read_dir(&dir)
        .with_context(|| format!("{}: cannot read the snapshot folder", dir.display()))?;
    let (mut csv, mut other) = (Vec::new(), 0usize);
    for e in entries {
        let path = e
            .with_context(|| format!("{}: cannot list the snapshot folder", dir.display()))?
            .path();
        let index = path
            .file_stem()
            .and_then(|s| s.to_str())
            .and_then(|s| s.parse::<u64>().ok());
        match (index, path.extension().and_then(|e| e.to_str())) {
            (Some(i), Some("csv")) => csv.push((i, path)),
            (Some(_), Some("vtu" | "h5part")) => other += 1,
            _ => {}
        }
    }
    if csv.is_empty() {
        if other > 0 {
            bail!(
                "{}: only vtu/h5part snapshots; the slice figure reads csv snapshots \
                 (run with `output.format = \"csv\"`)",
                dir.display()
            );
        }
        bail!("{}: no snapshots (NNNNN.csv)", dir.display());
    }
    csv.sort();
    Ok(csv)
}

/// Picks a snapshot from [`list_snapshots`].
pub fn choose_snapshot(run_dir: &Path, choice: SnapshotChoice) -> Result<(u64, PathBuf)> {
    let all = list_snapshots(run_dir)?;
    match choice {
        SnapshotChoice::Last => Ok(all[all.len() - 1].clone()),
        SnapshotChoice::Index(i) => all.into_iter().find(|(k, _)| *k == i).with_context(|| {
            format!(
                "{}: no snapshot {i:05}.csv",
                run_dir
                    .join(crate::sph::io::out_dir::SNAPSHOT_DIR)
                    .display()
            )
        }),
    }
}

/// Impact point and direction, drawn as an arrow.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImpactMarker {
    /// Impact point (m).
    pub point_m: [f64; 3],
    /// Unit direction of the projectile's velocity.
    pub direction: [f64; 3],
}

/// Everything a slice figure shows.
pub struct SliceInput<'a> {
    /// Figure title.
    pub title: &'a str,
    /// The particles.
    pub particles: &'a SliceParticles,
    /// Pre-impact positions the red outline is traced from (the `initial_*` fields, or the first
    /// snapshot).
    pub outline_from_m: Option<&'a [[f64; 3]]>,
    /// The impact, if known.
    pub impact: Option<ImpactMarker>,
    /// Half-width of the slab about each plane (m).
    pub half_width_m: f64,
    /// Half-size of a close-up window about the impact point (m): the panels then show the
    /// two planes through it that contain the impact axis (x = x_i and y = y_i for a vertical
    /// impact). Needs `impact`.
    pub zoom_m: Option<f64>,
}

/// What a slice figure drew, per panel (x = 0 plane, z = 0 plane; with a zoom, the planes
/// through the impact point along its axis).
#[derive(Clone, Debug, PartialEq)]
pub struct SliceStats {
    /// The panels' planes, e.g. "x = 0".
    pub planes: [String; 2],
    /// Particles drawn (in the slab, not removed).
    pub drawn: [usize; 2],
    /// Vertices of the outline polygon (0 when there is none).
    pub outline_vertices: [usize; 2],
    /// Particles in the slab outside the drawn window (see [`slice_figure`]).
    pub outside_view: [usize; 2],
    /// Removed particles (not drawn).
    pub removed: usize,
}

/// Figure size (pixels).
pub const SLICE_FIGURE_SIZE: (u32, u32) = (1400, 720);

/// Largest particle disc (pixels): a close-up shows coarse particles as large discs.
const MAX_MARKER_PX: i32 = 24;

/// A plane: which coordinate is held near `at`, and the in-plane axes.
struct Plane {
    normal: usize,
    axes: [usize; 2],
    at: f64,
}

impl Plane {
    fn name(&self) -> String {
        format!(
            "{} = {}",
            AXIS_NAMES[self.normal],
            super::tick_label(self.at, 3, 1e-2, 1e5)
        )
    }
}

/// The panels' planes: x = 0 and z = 0, or with a zoom the two planes through the impact point
/// that contain the coordinate axis nearest the impact direction (x = x_i and y = y_i for a
/// vertical impact, y = y_i and z = z_i for one along x). That axis is drawn upright, as z is
/// for a vertical impact.
fn planes(input: &SliceInput) -> [Plane; 2] {
    match (input.zoom_m, input.impact) {
        (Some(_), Some(m)) => {
            let d = m.direction.map(f64::abs);
            // Ties go to the later axis, so a direction at 45° in x and z counts as vertical.
            let up = (0..3).fold(0, |k, j| if d[j] >= d[k] { j } else { k });
            let [a, b] = match up {
                0 => [1, 2],
                1 => [0, 2],
                _ => [0, 1],
            };
            [(a, b), (b, a)].map(|(normal, other)| Plane {
                normal,
                axes: [other, up],
                at: m.point_m[normal],
            })
        }
        _ => [
            Plane {
                normal: 0,
                axes: [1, 2],
                at: 0.0,
            },
            Plane {
                normal: 2,
                axes: [0, 1],
                at: 0.0,
            },
        ],
    }
}

const AXIS_NAMES: [&str; 3] = ["x", "y", "z"];

/// Draws the two cross-sections into the PNG `path` (atomically). The window of each panel is the
/// outline's bounding box grown to the slab's particles, but at most twice the outline's size
/// about its centre, so that far ejecta do not shrink the body to a dot; with a zoom it is the
/// square of half-size `zoom_m` about the impact point. Particles beyond are counted in
/// [`SliceStats::outside_view`]. Axes have equal scales; a particle's disc has its size
/// (m/ρ)^{1/3} where the snapshot gives it.
pub fn slice_figure(path: &Path, input: &SliceInput) -> Result<SliceStats> {
    if !(input.half_width_m.is_finite() && input.half_width_m > 0.0) {
        bail!(
            "slab half-width {} m must be a positive number",
            input.half_width_m
        );
    }
    if let Some(r) = input.zoom_m {
        if !(r.is_finite() && r > 0.0) {
            bail!("zoom half-size {r} m must be a positive number");
        }
        if input.impact.is_none() {
            bail!("a close-up needs the impact point, and this run has none");
        }
    }
    let mut stats = SliceStats {
        planes: planes(input).map(|p| p.name()),
        drawn: [0; 2],
        outline_vertices: [0; 2],
        outside_view: [0; 2],
        removed: input.particles.removed.iter().filter(|r| **r).count(),
    };
    super::draw_png(path, |tmp| draw(tmp, input, &mut stats))?;
    Ok(stats)
}

fn draw(path: &Path, input: &SliceInput, stats: &mut SliceStats) -> Result<()> {
    let root = BitMapBackend::new(path, SLICE_FIGURE_SIZE).into_drawing_area();
    root.fill(&WHITE).map_err(plot_err)?;
    let root = root
        .titled(input.title, ("sans-serif", 20))
        .map_err(plot_err)?;
    let materials = material_colours(&input.particles.material);
    for (k, (area, plane)) in root
        .split_evenly((1, 2))
        .iter()
        .zip(&planes(input))
        .enumerate()
    {
        draw_panel(area, plane, input, &materials, stats, k)?;
    }
    root.present().map_err(plot_err)?;
    Ok(())
}

/// Colours per material name, in sorted-name order; the usual names get fixed colours so figures
/// of different runs match.
fn material_colours(names: &[String]) -> Vec<(String, RGBColor)> {
    const OTHERS: [RGBColor; 6] = [
        RGBColor(31, 119, 180),
        RGBColor(44, 160, 44),
        RGBColor(148, 103, 189),
        RGBColor(255, 127, 14),
        RGBColor(23, 190, 207),
        RGBColor(227, 119, 194),
    ];
    let mut unique: Vec<String> = names.to_vec();
    unique.sort();
    unique.dedup();
    let mut next = 0;
    unique
        .into_iter()
        .map(|n| {
            let c = match n.as_str() {
                "matrix" => RGBColor(196, 164, 112),
                "boulder" | "boulders" => RGBColor(95, 95, 105),
                _ => {
                    next += 1;
                    OTHERS[(next - 1) % OTHERS.len()]
                }
            };
            (n, c)
        })
        .collect()
}

fn draw_panel(
    area: &DrawingArea<BitMapBackend, Shift>,
    plane: &Plane,
    input: &SliceInput,
    materials: &[(String, RGBColor)],
    stats: &mut SliceStats,
    k: usize,
) -> Result<()> {
    let w = input.half_width_m;
    let p = input.particles;
    let project = |x: &[f64; 3]| (x[plane.axes[0]], x[plane.axes[1]]);
    let in_slab = |x: &[f64; 3]| (x[plane.normal] - plane.at).abs() <= w;
    let outline_pts: Vec<(f64, f64)> = input
        .outline_from_m
        .map(|o| o.iter().filter(|x| in_slab(x)).map(project).collect())
        .unwrap_or_default();
    let outline = convex_hull(&outline_pts);
    stats.outline_vertices[k] = outline.len();
    let shown: Vec<usize> = (0..p.position_m.len())
        .filter(|&i| !p.removed[i] && in_slab(&p.position_m[i]))
        .collect();
    let win = match (input.zoom_m, input.impact) {
        (Some(r), Some(m)) => {
            let (u, v) = project(&m.point_m);
            [u - r, u + r, v - r, v + r]
        }
        _ => {
            let shown_pts = shown.iter().map(|&i| project(&p.position_m[i]));
            body_window(
                &outline,
                shown_pts,
                input.impact.map(|m| project(&m.point_m)),
                w,
            )
        }
    };
    // Only what lies in the window is drawn (plotters would pin the rest to its edges).
    let (shown, outside): (Vec<usize>, Vec<usize>) = shown.into_iter().partition(|&i| {
        let (u, v) = project(&p.position_m[i]);
        u >= win[0] && u <= win[1] && v >= win[2] && v <= win[3]
    });
    stats.outside_view[k] = outside.len();
    stats.drawn[k] = shown.len();

    let offset = if plane.at == 0.0 {
        AXIS_NAMES[plane.normal].to_string()
    } else {
        format!(
            "{} {} {}",
            AXIS_NAMES[plane.normal],
            if plane.at > 0.0 { '−' } else { '+' },
            super::tick_label(plane.at.abs(), 3, 1e-2, 1e5)
        )
    };
    let caption = format!(
        "{} plane: |{offset}| ≤ {} m, {} particles",
        plane.name(),
        super::tick_label(w, 2, 1e-2, 1e5),
        stats.drawn[k]
    );
    let area = area
        .titled(&caption, ("sans-serif", 16))
        .map_err(plot_err)?;
    let (margin, xlab, ylab) = (15u32, 45u32, 65u32);
    let (aw, ah) = area.dim_in_pixel();
    let (pw, ph) = (
        f64::from(aw.saturating_sub(2 * margin + ylab).max(1)),
        f64::from(ah.saturating_sub(2 * margin + xlab).max(1)),
    );
    // Equal scales: widen the narrower side of the window to the plotting area's aspect.
    let (du, dv) = (win[1] - win[0], win[3] - win[2]);
    let m_per_px = (du / pw).max(dv / ph);
    let (cu, cv) = (0.5 * (win[0] + win[1]), 0.5 * (win[2] + win[3]));
    let (hu, hv) = (0.5 * m_per_px * pw, 0.5 * m_per_px * ph);
    let mut chart = ChartBuilder::on(&area)
        .margin(margin)
        .x_label_area_size(xlab)
        .y_label_area_size(ylab)
        .build_cartesian_2d((cu - hu)..(cu + hu), (cv - hv)..(cv + hv))
        .map_err(plot_err)?;
    chart
        .configure_mesh()
        .max_light_lines(0)
        .x_desc(format!("{} (m)", AXIS_NAMES[plane.axes[0]]))
        .y_desc(format!("{} (m)", AXIS_NAMES[plane.axes[1]]))
        .x_label_formatter(&|v| super::tick_label(*v, 2, 1e-2, 1e5))
        .y_label_formatter(&|v| super::tick_label(*v, 2, 1e-2, 1e5))
        .draw()
        .map_err(plot_err)?;
    let spacing_m = p.mean_spacing_m.unwrap_or(w);
    let radius = |i: usize| {
        let size = p.size_m.as_ref().map_or(spacing_m, |s| s[i]);
        ((0.5 * size / m_per_px).round() as i32).clamp(1, MAX_MARKER_PX)
    };
    for (name, colour) in materials {
        let pts: Vec<((f64, f64), i32)> = shown
            .iter()
            .filter(|&&i| p.material[i] == *name)
            .map(|&i| (project(&p.position_m[i]), radius(i)))
            .collect();
        if pts.is_empty() {
            continue;
        }
        let c = *colour;
        chart
            .draw_series(pts.iter().map(|&(q, r)| Circle::new(q, r, c.filled())))
            .map_err(plot_err)?
            .label(format!("{name} ({})", pts.len()))
            .legend(move |(x, y)| Circle::new((x + 6, y), 5, c.filled()));
    }
    if !outline.is_empty() {
        // Edges clipped to the chart: a close-up shows only part of the outline.
        let view = [cu - hu, cu + hu, cv - hv, cv + hv];
        let edges: Vec<[(f64, f64); 2]> = (0..outline.len())
            .filter_map(|e| clip_segment(outline[e], outline[(e + 1) % outline.len()], view))
            .collect();
        if !edges.is_empty() {
            chart
                .draw_series(
                    edges
                        .into_iter()
                        .map(|e| PathElement::new(e, RED.stroke_width(2))),
                )
                .map_err(plot_err)?
                .label("initial outline")
                .legend(|(x, y)| PathElement::new([(x, y), (x + 14, y)], RED.stroke_width(2)));
        }
    }
    if let Some(m) = input.impact {
        draw_impact(&mut chart, plane, &m, hu.min(hv))?;
    }
    super::draw_legend(&mut chart, SeriesLabelPosition::UpperRight)?;
    Ok(())
}

/// The window of a whole-body panel: the outline's box grown to the shown particles (and the
/// impact point), capped at twice the outline's size, padded by 8 %; ±`w` if nothing is there.
fn body_window(
    outline: &[(f64, f64)],
    mut shown: impl Iterator<Item = (f64, f64)>,
    impact: Option<(f64, f64)>,
    w: f64,
) -> [f64; 4] {
    let bbox = |pts: &mut dyn Iterator<Item = (f64, f64)>| {
        pts.fold(
            [
                f64::INFINITY,
                f64::NEG_INFINITY,
                f64::INFINITY,
                f64::NEG_INFINITY,
            ],
            |b, (u, v)| [b[0].min(u), b[1].max(u), b[2].min(v), b[3].max(v)],
        )
    };
    let ob = bbox(&mut outline.iter().copied());
    let sb = bbox(&mut shown);
    let mut win = [
        ob[0].min(sb[0]),
        ob[1].max(sb[1]),
        ob[2].min(sb[2]),
        ob[3].max(sb[3]),
    ];
    if ob[0].is_finite() {
        let (cu, cv) = (0.5 * (ob[0] + ob[1]), 0.5 * (ob[2] + ob[3]));
        let (hu, hv) = (ob[1] - ob[0], ob[3] - ob[2]);
        win = [
            win[0].max(cu - hu),
            win[1].min(cu + hu),
            win[2].max(cv - hv),
            win[3].min(cv + hv),
        ];
    }
    if let Some((u, v)) = impact {
        win = [win[0].min(u), win[1].max(u), win[2].min(v), win[3].max(v)];
    }
    if !win.iter().all(|v| v.is_finite()) {
        win = [-w, w, -w, w];
    }
    let pad = 0.08 * (win[1] - win[0]).max(win[3] - win[2]).max(w);
    [win[0] - pad, win[1] + pad, win[2] - pad, win[3] + pad]
}

type Chart<'a, 'b> = ChartContext<
    'a,
    BitMapBackend<'b>,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;

/// An arrow ending at the impact point along the projected direction; when the direction is
/// nearly normal to the plane, the "into/out of the page" symbol (⊗/⊙) at the projected point.
fn draw_impact(chart: &mut Chart, plane: &Plane, m: &ImpactMarker, half_view_m: f64) -> Result<()> {
    let (a, b) = (plane.axes[0], plane.axes[1]);
    let tip = (m.point_m[a], m.point_m[b]);
    let d = (m.direction[a], m.direction[b]);
    let len = (d.0 * d.0 + d.1 * d.1).sqrt();
    let style = BLACK.stroke_width(3);
    let shaft = 0.35 * half_view_m;
    if len > 0.2 {
        let (ux, uy) = (d.0 / len, d.1 / len);
        let tail = (tip.0 - shaft * len * ux, tip.1 - shaft * len * uy);
        // Barbs at ±25° from the shaft, pointing back from the tip.
        let barb = 0.3 * shaft * len;
        let (c, s) = (25f64.to_radians().cos(), 25f64.to_radians().sin());
        let b1 = (
            tip.0 - barb * (c * ux - s * uy),
            tip.1 - barb * (s * ux + c * uy),
        );
        let b2 = (
            tip.0 - barb * (c * ux + s * uy),
            tip.1 - barb * (-s * ux + c * uy),
        );
        chart
            .draw_series(std::iter::once(PathElement::new([tail, tip], style)))
            .map_err(plot_err)?
            .label("impact direction")
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 14, y)], style));
        chart
            .draw_series(std::iter::once(PathElement::new([b1, tip, b2], style)))
            .map_err(plot_err)?;
    } else {
        let into = m.direction[plane.normal] < 0.0;
        let s = chart
            .draw_series(std::iter::once(Circle::new(tip, 9, style)))
            .map_err(plot_err)?;
        s.label(if into {
            "impact direction (into the page)"
        } else {
            "impact direction (out of the page)"
        })
        .legend(move |(x, y)| Circle::new((x + 6, y), 5, style));
        if into {
            chart
                .draw_series(std::iter::once(Cross::new(tip, 6, style)))
                .map_err(plot_err)?;
        } else {
            chart
                .draw_series(std::iter::once(Circle::new(tip, 2, BLACK.filled())))
                .map_err(plot_err)?;
        }
    }
    Ok(())
}

/// The part of the segment a–b inside the box [u0, u1] × [v0, v1] (Liang–Barsky), if any.
fn clip_segment(a: (f64, f64), b: (f64, f64), view: [f64; 4]) -> Option<[(f64, f64); 2]> {
    let (du, dv) = (b.0 - a.0, b.1 - a.1);
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for (p, q) in [
        (-du, a.0 - view[0]),
        (du, view[1] - a.0),
        (-dv, a.1 - view[2]),
        (dv, view[3] - a.1),
    ] {
        if p == 0.0 {
            if q < 0.0 {
                return None;
            }
        } else if p < 0.0 {
            t0 = t0.max(q / p);
        } else {
            t1 = t1.min(q / p);
        }
    }
    (t0 <= t1).then_some({
        [
            (a.0 + t0 * du, a.1 + t0 * dv),
            (a.0 + t1 * du, a.1 + t1 * dv),
        ]
    })
}

/// Convex hull of 2-D points (Andrew's monotone chain), counter-clockwise, without repeating the
/// first vertex; collinear points on an edge are dropped. Fewer than three distinct points give
/// those points.
pub fn convex_hull(points: &[(f64, f64)]) -> Vec<(f64, f64)> {
    let mut pts: Vec<(f64, f64)> = points.to_vec();
    pts.sort_by(|p, q| p.0.total_cmp(&q.0).then(p.1.total_cmp(&q.1)));
    pts.dedup();
    if pts.len() < 3 {
        return pts;
    }
    let cross = |o: (f64, f64), a: (f64, f64), b: (f64, f64)| {
        (a.0 - o.0) * (b.1 - o.1) - (a.1 - o.1) * (b.0 - o.0)
    };
    let mut hull: Vec<(f64, f64)> = Vec::with_capacity(2 * pts.len());
    for pass in 0..2 {
        let start = hull.len();
        let iter: Box<dyn Iterator<Item = &(f64, f64)>> = if pass == 0 {
            Box::new(pts.iter())
        } else {
            Box::new(pts.iter().rev())
        };
        for &p in iter {
            while hull.len() >= start + 2
                && cross(hull[hull.len() - 2], hull[hull.len() - 1], p) <= 0.0
            {
                hull.pop();
            }
            hull.push(p);
        }
        // The last point of each chain is the first of the other.
        hull.pop();
    }
    hull
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hull_of_a_square_with_inner_and_edge_points() {
        let mut pts = vec![(0.0, 0.0), (2.0, 0.0), (2.0, 2.0), (0.0, 2.0)];
        pts.extend([(1.0, 1.0), (1.0, 0.0), (0.5, 1.5), (2.0, 1.0), (0.0, 0.0)]);
        let h = convex_hull(&pts);
        assert_eq!(h, vec![(0.0, 0.0), (2.0, 0.0), (2.0, 2.0), (0.0, 2.0)]);
        assert_eq!(convex_hull(&[(1.0, 1.0), (1.0, 1.0)]), vec![(1.0, 1.0)]);
    }

    #[test]
    fn hull_of_a_disc_has_its_area() {
        // 2000 points on a circle of radius 3 plus the centre: area → π r².
        let mut pts: Vec<(f64, f64)> = (0..2000)
            .map(|i| {
                let a = std::f64::consts::TAU * f64::from(i) / 2000.0;
                (3.0 * a.cos(), 3.0 * a.sin())
            })
            .collect();
        pts.push((0.0, 0.0));
        let h = convex_hull(&pts);
        assert_eq!(h.len(), 2000);
        let area: f64 = (0..h.len())
            .map(|i| {
                let (p, q) = (h[i], h[(i + 1) % h.len()]);
                0.5 * (p.0 * q.1 - q.0 * p.1)
            })
            .sum();
        assert!(
            (area - std::f64::consts::PI * 9.0).abs() < 1e-4 * area,
            "{area}"
        );
    }

    #[test]
    fn segments_are_clipped_to_the_box() {
        let view = [0.0, 2.0, 0.0, 1.0];
        // Crossing the whole box, partly inside, wholly outside, and on an edge line.
        assert_eq!(
            clip_segment((-1.0, 0.5), (3.0, 0.5), view),
            Some([(0.0, 0.5), (2.0, 0.5)])
        );
        assert_eq!(
            clip_segment((1.0, 0.5), (1.0, 3.0), view),
            Some([(1.0, 0.5), (1.0, 1.0)])
        );
        assert_eq!(clip_segment((3.0, 0.0), (4.0, 1.0), view), None);
        assert_eq!(clip_segment((-1.0, 2.0), (3.0, 2.0), view), None);
        let inside = clip_segment((0.5, 0.25), (1.5, 0.75), view);
        assert_eq!(inside, Some([(0.5, 0.25), (1.5, 0.75)]));
    }

    #[test]
    fn snapshot_choice_parses() {
        assert_eq!("last".parse::<SnapshotChoice>(), Ok(SnapshotChoice::Last));
        assert_eq!(
            "12".parse::<SnapshotChoice>(),
            Ok(SnapshotChoice::Index(12))
        );
        assert!("-1".parse::<SnapshotChoice>().is_err());
    }
}
