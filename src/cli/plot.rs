//! `ejecta plot`: figures from files other commands wrote.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use clap::{Args, Subcommand};
use inference::plot::corner::{CornerOptions, Series, corner_plot};

use crate::invert::obsfile::ObsFile;
use crate::plot::cone::{ConeSeries, NAMED_QUANTITIES, cone_figure, observed_cones};
use crate::plot::energy::{Budget, energy_figure};
use crate::plot::history::{Difference, History, differences, history_figure};
use crate::plot::launch::{Launch, launch_figure};
use crate::plot::runs::{
    ChengBand, LogAxes, RunTable, RunsColumns, RunsFigure, describe_skipped, runs_figure,
    select_points,
};
use crate::plot::slice::{
    ImpactMarker, SliceInput, SnapshotChoice, choose_snapshot, read_particles, slice_figure,
};

/// Arguments of `ejecta plot`.
#[derive(Debug, Args)]
pub struct PlotArgs {
    /// Which figure.
    #[command(subcommand)]
    pub figure: Figure,
}

/// The figures.
#[derive(Debug, Subcommand)]
pub enum Figure {
    /// Corner plot of posterior samples (68 % and 95 % HPD contours, median and 16/84 % lines).
    Corner(CornerArgs),
    /// Cross-sections of an impact run: the x = 0 and z = 0 planes coloured by material, the
    /// pre-impact outline in red and the impact direction (cf. Raducan et al. 2024, Fig. 4b).
    Slice(SliceArgs),
    /// Ejecta-cone opening angle per speed band at the last output, with the observed ranges, and
    /// the named bands against time (cf. Raducan et al. 2024, Fig. 3).
    Cone(ConeArgs),
    /// β (both methods) and the ejected mass against time for one or more impact runs, and each
    /// run's differences from the first at common output times against a tolerance band (for
    /// resolution studies and gates such as doubling the reduced sound speed).
    History(HistoryArgs),
    /// Where the energy goes, from each run's log.csv: kinetic energy, the artificial
    /// viscosity's heating, and the pressure and stress work, as fractions of the initial energy
    /// against time (runs with `[output] viscous_heating = true`).
    Energy(EnergyArgs),
    /// Where the ejecta came from: the part of β_A − 1 and the escaping mass launched within a
    /// distance r of the impact axis, against r, from the `[[ejecta_launch]]` cells of `ejecta
    /// analyze` summaries (one or more runs, e.g. with and without boulders near the site).
    Launch(LaunchArgs),
    /// Scatter of two columns of a campaign's training table (rows with status ok), with optional
    /// error bars, colour by a third column and the β(ρB) band implied by the observed Δv_T
    /// (cf. Raducan et al. 2024, Fig. 1).
    Runs(RunsArgs),
}

/// Arguments of `ejecta plot runs`.
#[derive(Debug, Args)]
pub struct RunsArgs {
    /// Training table (CSV with a header; `#` lines are comments), e.g. from `ejecta campaign collect`.
    pub table: PathBuf,
    /// Column on the horizontal axis.
    #[arg(long)]
    pub x: String,
    /// Column on the vertical axis.
    #[arg(long)]
    pub y: String,
    /// Column of vertical error-bar half-lengths (e.g. `beta_sd`).
    #[arg(long, value_name = "COL")]
    pub yerr: Option<String>,
    /// Column that colours the points (with a colour bar).
    #[arg(long, value_name = "COL")]
    pub color: Option<String>,
    /// Log-scaled horizontal axis (rows with x ≤ 0 are skipped).
    #[arg(long)]
    pub log_x: bool,
    /// Log-scaled vertical axis (rows with y ≤ 0 are skipped; error bars reaching below the axis
    /// are cut there), for outputs spanning decades such as β or the ejected mass.
    #[arg(long)]
    pub log_y: bool,
    /// Draw β(ρB) implied by the observed Δv_T ± 1σ and ± 2σ through the momentum balance of
    /// Cheng et al. 2023 (needs `--x bulk_density_kgm3 --y beta`).
    #[arg(long)]
    pub cheng_band: bool,
    /// Observation file with the `[impact]` constants, the Δv_T observation and the volume prior.
    #[arg(long, value_name = "OBS.toml", default_value = "data/dart.toml")]
    pub obs: PathBuf,
    /// Output PNG [default: TABLE's folder, `runs_<Y>_vs_<X>.png`].
    #[arg(long, value_name = "F.png")]
    pub out: Option<PathBuf>,
}

/// Arguments of `ejecta plot slice`.
#[derive(Debug, Args)]
pub struct SliceArgs {
    /// Output folder of `ejecta simulate` (with `snapshots/NNNNN.csv`).
    pub run_dir: PathBuf,
    /// Snapshot index, or `last`.
    #[arg(long, default_value = "last", value_name = "N|last")]
    pub snapshot: SnapshotChoice,
    /// Output PNG [default: RUN_DIR/slice.png].
    #[arg(long, value_name = "F.png")]
    pub out: Option<PathBuf>,
    /// Half-width of the slab about each plane (m) [default: one mean particle spacing, from
    /// summary.toml or the snapshot; with --zoom-m, the finest spacing of a graded target].
    #[arg(long, value_name = "W")]
    pub half_width_m: Option<f64>,
    /// Close-up: the two planes through the impact point that contain the impact axis (x = x_i
    /// and y = y_i for a vertical impact, y = y_i and z = z_i for one along x), in a window of
    /// this half-size (m) about it (the crater's cross-sections).
    #[arg(long, value_name = "R")]
    pub zoom_m: Option<f64>,
}

/// Arguments of `ejecta plot cone`.
#[derive(Debug, Args)]
pub struct ConeArgs {
    /// Output folder of `ejecta simulate` (with `diagnostics.csv`).
    pub run_dir: PathBuf,
    /// Output PNG [default: RUN_DIR/cone.png].
    #[arg(long, value_name = "F.png")]
    pub out: Option<PathBuf>,
    /// Observation file whose cone-angle entries (`cone_angle_deg`, `cone_angle_1_10mps_deg`) are
    /// drawn as shaded boxes; skipped with a note when absent.
    #[arg(long, value_name = "OBS.toml", default_value = "data/dart.toml")]
    pub obs: PathBuf,
}

/// Arguments of `ejecta plot history`.
#[derive(Debug, Args)]
pub struct HistoryArgs {
    /// Output folders of `ejecta simulate` (with `diagnostics.csv`); the first is the reference
    /// the others are compared with.
    #[arg(required = true, num_args = 1..)]
    pub run_dirs: Vec<PathBuf>,
    /// Legend labels, one per run, in order [default: each folder's name].
    #[arg(long = "label", value_name = "LABEL")]
    pub labels: Vec<String>,
    /// Width of the tolerance band drawn about zero in the difference panels (per cent).
    #[arg(long, default_value_t = 5.0, value_name = "PCT")]
    pub tolerance_pct: f64,
    /// Leave out the outputs before this time (s), e.g. to look at the plateau only.
    #[arg(long, default_value_t = 0.0, value_name = "T")]
    pub from_s: f64,
    /// Output PNG [default: the first RUN_DIR/history.png].
    #[arg(long, value_name = "F.png")]
    pub out: Option<PathBuf>,
}

/// Arguments of `ejecta plot launch`.
#[derive(Debug, Args)]
pub struct LaunchArgs {
    /// Summaries written by `ejecta analyze --out` of snapshots analysed with their initial state
    /// (`--initial` or `--run`), so that they hold `[[ejecta_launch]]`.
    #[arg(required = true, num_args = 1..)]
    pub summaries: Vec<PathBuf>,
    /// Legend labels, one per summary, in order [default: the name of each summary's folder].
    #[arg(long = "label", value_name = "LABEL")]
    pub labels: Vec<String>,
    /// Output PNG [default: launch.png beside the first summary].
    #[arg(long, value_name = "F.png")]
    pub out: Option<PathBuf>,
}

/// Arguments of `ejecta plot energy`.
#[derive(Debug, Args)]
pub struct EnergyArgs {
    /// Output folders of `ejecta simulate` (with `log.csv`).
    #[arg(required = true, num_args = 1..)]
    pub run_dirs: Vec<PathBuf>,
    /// Legend labels, one per run, in order [default: each folder's name].
    #[arg(long = "label", value_name = "LABEL")]
    pub labels: Vec<String>,
    /// Output PNG [default: the first RUN_DIR/energy.png].
    #[arg(long, value_name = "F.png")]
    pub out: Option<PathBuf>,
}

/// Arguments of `ejecta plot corner`.
#[derive(Debug, Args)]
pub struct CornerArgs {
    /// Posterior samples (CSV with a header; `#` lines are comments), e.g. `results/dart/posterior.csv`.
    pub posterior: PathBuf,
    /// Columns to plot, comma-separated [default: every column except step, walker, log_likelihood,
    /// log_posterior].
    #[arg(long, value_delimiter = ',')]
    pub columns: Vec<String>,
    /// Reference values drawn as lines, `name=value,…`.
    #[arg(long, value_name = "NAME=VALUE,...")]
    pub truth: Option<String>,
    /// A second posterior over the same columns, drawn as outlines with a legend.
    #[arg(long, value_name = "OTHER.csv")]
    pub overlay: Option<PathBuf>,
    /// Legend label of the first posterior.
    #[arg(long, default_value = "posterior")]
    pub label: String,
    /// Legend label of the overlay.
    #[arg(long, default_value = "overlay")]
    pub overlay_label: String,
    /// Axis range of a column, `name=lo:hi`, repeatable [default: the samples' range].
    #[arg(long = "range", value_name = "NAME=LO:HI")]
    pub ranges: Vec<String>,
    /// Columns drawn on a log axis, comma-separated [default: positive columns spanning more than two
    /// decades].
    #[arg(long, value_delimiter = ',')]
    pub log: Option<Vec<String>>,
    /// Output PNG.
    #[arg(long, value_name = "F.png")]
    pub out: PathBuf,
}

/// Runs `ejecta plot`.
pub fn run(args: &PlotArgs) -> Result<()> {
    match &args.figure {
        Figure::Corner(c) => corner(c),
        Figure::Slice(a) => slice(a),
        Figure::Cone(a) => cone(a),
        Figure::History(a) => history(a),
        Figure::Energy(a) => energy(a),
        Figure::Launch(a) => launch(a),
        Figure::Runs(a) => runs(a),
    }
}

/// Newtonian constant of gravitation (CODATA 2018), when the run's summary does not record one.
const G_SI: f64 = 6.674_30e-11;

fn check_run_dir(dir: &Path) -> Result<()> {
    if !dir.is_dir() {
        bail!("run directory {} does not exist", dir.display());
    }
    Ok(())
}

/// The run's `diagnostics.csv`, with an error naming the path when the run or the file is missing.
fn diagnostics_of(run_dir: &Path) -> Result<PathBuf> {
    run_file(run_dir, "diagnostics.csv", "impact runs")
}

/// The file `name` of a run folder, with an error naming the path (and what writes the file)
/// when the run or the file is missing.
fn run_file(run_dir: &Path, name: &str, written_by: &str) -> Result<PathBuf> {
    check_run_dir(run_dir)?;
    let path = run_dir.join(name);
    if !path.is_file() {
        bail!("{} not found (written by {written_by})", path.display());
    }
    Ok(path)
}

/// The output of a figure drawn from several runs' files `inputs`: `out`, or `default_name` in
/// the first run folder; refused when it is one of the inputs.
fn figure_out(
    out: &Option<PathBuf>,
    run_dirs: &[PathBuf],
    default_name: &str,
    inputs: &[PathBuf],
) -> Result<PathBuf> {
    let out = out
        .clone()
        .unwrap_or_else(|| run_dirs[0].join(default_name));
    let refs: Vec<&Path> = inputs.iter().map(PathBuf::as_path).collect();
    crate::provenance::ensure_distinct(&out, &refs)?;
    Ok(out)
}

/// The last component of `path` (the whole path when it has none), for titles and legends.
fn file_label(path: &Path) -> String {
    path.file_name().map_or_else(
        || path.display().to_string(),
        |n| n.to_string_lossy().into_owned(),
    )
}

/// The run's summary.toml, or `None` (with a note) when it is absent.
fn read_summary(dir: &Path) -> Result<Option<toml::Table>> {
    let path = dir.join("summary.toml");
    if !path.is_file() {
        eprintln!("note: {} not found", path.display());
        return Ok(None);
    }
    let text = std::fs::read_to_string(&path)
        .with_context(|| format!("cannot read {}", path.display()))?;
    let table: toml::Table =
        toml::from_str(&text).with_context(|| format!("{}: not valid TOML", path.display()))?;
    Ok(Some(table))
}

/// The value at a dotted `key` of a TOML table.
fn lookup<'a>(table: &'a toml::Table, key: &str) -> Option<&'a toml::Value> {
    let mut parts = key.split('.');
    let mut v = table.get(parts.next()?)?;
    for p in parts {
        v = v.as_table()?.get(p)?;
    }
    Some(v)
}

fn lookup_f64(table: &toml::Table, key: &str) -> Option<f64> {
    let v = lookup(table, key)?;
    v.as_float()
        .or_else(|| v.as_integer().map(|i| i as f64))
        .filter(|x| x.is_finite())
}

fn lookup_vec3(table: &toml::Table, key: &str) -> Option<[f64; 3]> {
    let a = lookup(table, key)?.as_array()?;
    let x: Vec<f64> = a
        .iter()
        .filter_map(|v| v.as_float().or_else(|| v.as_integer().map(|i| i as f64)))
        .filter(|x| x.is_finite())
        .collect();
    <[f64; 3]>::try_from(x).ok()
}

/// `time_s` of data row `index` of the run's diagnostics.csv, if it has one: the file has a row
/// per output time from t = 0, and snapshot `NNNNN` is output `NNNNN` (also when
/// `output.snapshot_every_outputs` skips some).
fn output_time(dir: &Path, index: u64) -> Option<f64> {
    let mut rdr = csv::ReaderBuilder::new()
        .comment(Some(b'#'))
        .trim(csv::Trim::All)
        .from_path(dir.join("diagnostics.csv"))
        .ok()?;
    let col = rdr.headers().ok()?.iter().position(|h| h == "time_s")?;
    let rec = rdr.records().nth(usize::try_from(index).ok()?)?.ok()?;
    rec.get(col)?.parse().ok()
}

fn slice(args: &SliceArgs) -> Result<()> {
    check_run_dir(&args.run_dir)?;
    let (index, snap_path) = choose_snapshot(&args.run_dir, args.snapshot)?;
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| args.run_dir.join("slice.png"));
    let first = args.run_dir.join("snapshots").join("00000.csv");
    let summary_path = args.run_dir.join("summary.toml");
    let diag = args.run_dir.join("diagnostics.csv");
    crate::provenance::ensure_distinct(&out, &[&snap_path, &first, &summary_path, &diag])?;
    let particles = read_particles(&snap_path)?;
    let first_snapshot;
    let outline_from_m = match &particles.initial_m {
        Some(v) => Some(v.as_slice()),
        None if first.is_file() => {
            eprintln!(
                "note: {} has no initial_x/y/z; the outline is traced from {}",
                snap_path.display(),
                first.display()
            );
            first_snapshot = read_particles(&first)?;
            Some(first_snapshot.position_m.as_slice())
        }
        None => {
            eprintln!(
                "note: no initial_x/y/z and no {}: drawing without the initial outline",
                first.display()
            );
            None
        }
    };
    let summary = read_summary(&args.run_dir)?;
    let marker = |point_m: [f64; 3], d: [f64; 3]| {
        let n = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
        (n > 0.0).then(|| ImpactMarker {
            point_m,
            direction: d.map(|c| c / n),
        })
    };
    let setup_path = args.run_dir.join(crate::impact::driver::IMPACT_SETUP_FILE);
    // A running impact has no summary yet, but its impact_setup.json (written at t = 0).
    let impact = summary
        .as_ref()
        .and_then(|s| {
            marker(
                lookup_vec3(s, "impact.setup.deposition.impact_point_m")?,
                lookup_vec3(s, "impact.setup.deposition.direction")?,
            )
        })
        .or_else(|| {
            let setup = crate::impact::driver::read_impact_setup(&args.run_dir).ok()?;
            marker(setup.deposition.impact_point_m, setup.deposition.direction)
        });
    if impact.is_none() {
        eprintln!(
            "note: neither {} nor {} gives impact.setup.deposition.impact_point_m/direction: no \
             impact arrow",
            summary_path.display(),
            setup_path.display()
        );
    }
    match args.zoom_m {
        Some(r) if !(r.is_finite() && r > 0.0) => {
            bail!("--zoom-m {r}: must be a positive number of metres")
        }
        Some(_) if impact.is_none() => bail!(
            "--zoom-m needs the impact point, from {} or {}",
            summary_path.display(),
            setup_path.display()
        ),
        _ => {}
    }
    let half_width_m = match args.half_width_m {
        Some(w) if w.is_finite() && w > 0.0 => w,
        Some(w) => bail!("--half-width-m {w}: must be a positive number of metres"),
        None => summary
            .as_ref()
            .and_then(|s| {
                let finest = args
                    .zoom_m
                    .and_then(|_| lookup_f64(s, "target.finest_spacing_m"));
                finest
                    .or_else(|| lookup_f64(s, "impact.setup.spacing_m"))
                    .or_else(|| lookup_f64(s, "target.spacing_m"))
            })
            .filter(|w| *w > 0.0)
            .or_else(|| {
                // A close-up without the summary's finest spacing: the snapshot's finest.
                let finest = particles.size_m.as_ref().and_then(|s| {
                    s.iter()
                        .copied()
                        .filter(|x| *x > 0.0)
                        .min_by(f64::total_cmp)
                });
                args.zoom_m.and(finest)
            })
            .or(particles.mean_spacing_m)
            .with_context(|| {
                format!(
                    "no particle spacing in {} nor mass/density in {}: give --half-width-m",
                    summary_path.display(),
                    snap_path.display()
                )
            })?,
    };
    let time = output_time(&args.run_dir, index)
        .map_or_else(|| "time unknown".to_string(), |t| format!("t = {t} s"));
    let title = format!("{}: snapshot {index:05}, {time}", args.run_dir.display());
    let stats = slice_figure(
        &out,
        &SliceInput {
            title: &title,
            particles: &particles,
            outline_from_m,
            impact,
            half_width_m,
            zoom_m: args.zoom_m,
        },
    )?;
    let [first_plane, second_plane] = &stats.planes;
    for (k, name) in stats.planes.iter().enumerate() {
        if stats.outside_view[k] > 0 && args.zoom_m.is_none() {
            eprintln!(
                "note: {name} plane: {} particles of the slab lie outside the window (far ejecta)",
                stats.outside_view[k]
            );
        }
    }
    if stats.removed > 0 {
        eprintln!(
            "note: {} removed (escaped) particles not drawn",
            stats.removed
        );
    }
    eprintln!(
        "wrote {} ({first_plane}: {} particles, {second_plane}: {} particles, slab ±{half_width_m} m)",
        out.display(),
        stats.drawn[0],
        stats.drawn[1]
    );
    Ok(())
}

fn cone(args: &ConeArgs) -> Result<()> {
    let diag = diagnostics_of(&args.run_dir)?;
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| args.run_dir.join("cone.png"));
    let summary_path = args.run_dir.join("summary.toml");
    crate::provenance::ensure_distinct(&out, &[&diag, &args.obs, &summary_path])?;
    let series = ConeSeries::read(&diag)?;
    let observed = if args.obs.is_file() {
        let obs = ObsFile::load(&args.obs)?;
        let o = observed_cones(&obs, &series);
        if o.is_empty() {
            eprintln!(
                "note: {} has no cone-angle observations ({}): plotting without observed ranges",
                args.obs.display(),
                NAMED_QUANTITIES.join(", ")
            );
        }
        o
    } else {
        eprintln!(
            "note: observation file {} not found: plotting without observed ranges",
            args.obs.display()
        );
        Vec::new()
    };
    // Lower end of the `esc` bands: the escape speed from the surface of the volume-equivalent
    // sphere, √(2GM/R); the diagnostics use the local escape speed, so this only places the bar.
    let escape_speed_ms = read_summary(&args.run_dir)?.and_then(|s| {
        let m = lookup_f64(&s, "target.mass_kg")?;
        let v = lookup_f64(&s, "target.volume_m3")?;
        let g = lookup_f64(&s, "settings.gravity.g").unwrap_or(G_SI);
        let r = (3.0 * v / (4.0 * std::f64::consts::PI)).cbrt();
        let v_esc = (2.0 * g * m / r).sqrt();
        (v_esc.is_finite() && v_esc > 0.0).then_some(v_esc)
    });
    if escape_speed_ms.is_none() {
        eprintln!(
            "note: no target.mass_kg/volume_m3 in {}: `esc` bands drawn open to the left",
            args.run_dir.join("summary.toml").display()
        );
    }
    let title = format!("{}: ejecta cone", args.run_dir.display());
    cone_figure(&out, &title, &series, &observed, escape_speed_ms)?;
    eprintln!("wrote {}", out.display());
    Ok(())
}

/// `--label`s must be one per run or none.
fn check_labels(labels: &[String], run_dirs: &[PathBuf]) -> Result<()> {
    if !labels.is_empty() && labels.len() != run_dirs.len() {
        bail!(
            "{} --label for {} runs: give one per run or none",
            labels.len(),
            run_dirs.len()
        );
    }
    Ok(())
}

/// The legend label of run `k`: its `--label`, or its folder's name.
fn run_label(labels: &[String], run_dirs: &[PathBuf], k: usize) -> String {
    labels
        .get(k)
        .cloned()
        .unwrap_or_else(|| file_label(&run_dirs[k]))
}

fn energy(args: &EnergyArgs) -> Result<()> {
    check_labels(&args.labels, &args.run_dirs)?;
    let logs = args
        .run_dirs
        .iter()
        .map(|dir| run_file(dir, "log.csv", "`ejecta simulate`"))
        .collect::<Result<Vec<PathBuf>>>()?;
    let out = figure_out(&args.out, &args.run_dirs, "energy.png", &logs)?;
    let runs = logs
        .iter()
        .enumerate()
        .map(|(k, log)| Budget::read(log, &run_label(&args.labels, &args.run_dirs, k)))
        .collect::<Result<Vec<Budget>>>()?;
    // The numbers behind the figure, at each run's last row.
    println!("run	t_last_s	initial_energy_j	kinetic	viscous_heating	pressure_stress_work");
    for r in &runs {
        let i = r.time_s.len() - 1;
        println!(
            "{}	{}	{:.6e}	{:.4e}	{:.4e}	{:.4e}",
            r.label, r.time_s[i], r.initial_energy_j, r.kinetic[i], r.viscous[i], r.other[i]
        );
    }
    let title = if runs.len() == 1 {
        format!("{}: energy budget", runs[0].label)
    } else {
        format!("energy budget of {} runs", runs.len())
    };
    energy_figure(&out, &title, &runs)?;
    eprintln!("wrote {}", out.display());
    Ok(())
}

fn launch(args: &LaunchArgs) -> Result<()> {
    check_labels(&args.labels, &args.summaries)?;
    for path in &args.summaries {
        if !path.is_file() {
            bail!(
                "summary {} not found (written by `ejecta analyze --out`)",
                path.display()
            );
        }
    }
    // Each summary's folder names it and holds the default figure.
    let folders: Vec<PathBuf> = args
        .summaries
        .iter()
        .map(|p| match p.parent() {
            Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
            _ => PathBuf::from("."),
        })
        .collect();
    let out = figure_out(&args.out, &folders, "launch.png", &args.summaries)?;
    let runs = args
        .summaries
        .iter()
        .enumerate()
        .map(|(k, path)| {
            let label = match args.labels.get(k) {
                Some(l) => l.clone(),
                None => file_label(&folders[k].canonicalize().unwrap_or(folders[k].clone())),
            };
            Launch::read(path, &label)
        })
        .collect::<Result<Vec<Launch>>>()?;
    // The numbers behind the figure: per ring, all bands together.
    println!("run\tring_inner_m\tring_outer_m\tbeta_a_share\tmass_kg");
    for r in &runs {
        for (k, w) in r.edges_m.windows(2).enumerate() {
            println!(
                "{}\t{}\t{}\t{:.4}\t{:.4e}",
                r.label, w[0], w[1], r.beta_share[k], r.mass_kg[k]
            );
        }
    }
    let title = if runs.len() == 1 {
        format!("{}: where β − 1 and the ejecta come from", runs[0].label)
    } else {
        format!("where β − 1 and the ejecta come from: {} runs", runs.len())
    };
    launch_figure(&out, &title, &runs)?;
    eprintln!("wrote {}", out.display());
    Ok(())
}

fn history(args: &HistoryArgs) -> Result<()> {
    check_labels(&args.labels, &args.run_dirs)?;
    if !(args.tolerance_pct.is_finite() && args.tolerance_pct > 0.0) {
        bail!(
            "--tolerance-pct {}: must be a positive number",
            args.tolerance_pct
        );
    }
    if !args.from_s.is_finite() {
        bail!("--from-s {}: must be a finite time", args.from_s);
    }
    let inputs = args
        .run_dirs
        .iter()
        .map(|dir| diagnostics_of(dir))
        .collect::<Result<Vec<PathBuf>>>()?;
    let out = figure_out(&args.out, &args.run_dirs, "history.png", &inputs)?;
    let runs = inputs
        .iter()
        .enumerate()
        .map(|(k, diag)| {
            History::read(
                diag,
                &run_label(&args.labels, &args.run_dirs, k),
                args.from_s,
            )
        })
        .collect::<Result<Vec<History>>>()?;
    // The numbers behind the figure: each run at its last output, and its differences from the
    // reference over their common outputs.
    println!(
        "run\tt_last_s\tbeta_a\tbeta_b\tejecta_mass_kg\tdbeta_pct_last\tdbeta_pct_range\tdmass_pct_last\tdmass_pct_range"
    );
    for (k, r) in runs.iter().enumerate() {
        let i = r.time_s.len() - 1;
        let mut line = format!(
            "{}\t{}\t{:.4}\t{:.4}\t{:.4e}",
            r.label, r.time_s[i], r.beta_a[i], r.beta_b[i], r.ejecta_mass_kg[i]
        );
        if k > 0 {
            let d = differences(&runs[0], r);
            if d.is_empty() {
                eprintln!(
                    "note: {} shares no output time with {}: no differences",
                    r.label, runs[0].label
                );
            }
            let span = |pick: fn(&Difference) -> f64| {
                let v: Vec<f64> = d.iter().map(pick).filter(|v| v.is_finite()).collect();
                let last = d.last().map_or(f64::NAN, pick);
                let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
                let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
                if v.is_empty() {
                    format!("{last:.2}\t–")
                } else {
                    format!("{last:.2}\t{lo:.2}…{hi:.2}")
                }
            };
            line.push_str(&format!(
                "\t{}\t{}",
                span(|d| d.beta_pct),
                span(|d| d.ejecta_mass_pct)
            ));
        }
        println!("{line}");
    }
    let title = if runs.len() == 1 {
        format!("{}: β and ejected mass", runs[0].label)
    } else {
        format!(
            "β and ejected mass: {} runs against {}",
            runs.len(),
            runs[0].label
        )
    };
    history_figure(&out, &title, &runs, args.tolerance_pct)?;
    eprintln!("wrote {}", out.display());
    Ok(())
}

fn runs(args: &RunsArgs) -> Result<()> {
    if !args.table.is_file() {
        bail!("training table {} not found", args.table.display());
    }
    let out = args.out.clone().unwrap_or_else(|| {
        args.table
            .with_file_name(format!("runs_{}_vs_{}.png", args.y, args.x))
    });
    let mut inputs: Vec<&Path> = vec![&args.table];
    if args.cheng_band {
        inputs.push(&args.obs);
    }
    crate::provenance::ensure_distinct(&out, &inputs)?;
    let band = if args.cheng_band {
        if args.x != "bulk_density_kgm3" || args.y != "beta" {
            bail!(
                "--cheng-band draws β against bulk density: it needs --x bulk_density_kgm3 --y beta \
                 (got --x {} --y {})",
                args.x,
                args.y
            );
        }
        Some(ChengBand::from_obs(&ObsFile::load(&args.obs)?)?)
    } else {
        None
    };
    let table = RunTable::read(&args.table)?;
    let columns = RunsColumns {
        x: &args.x,
        y: &args.y,
        yerr: args.yerr.as_deref(),
        color: args.color.as_deref(),
    };
    let log = LogAxes {
        x: args.log_x,
        y: args.log_y,
    };
    let points = select_points(&table, &columns, log)?;
    if !points.skipped.is_empty() {
        eprintln!(
            "note: {}: skipped {}",
            args.table.display(),
            describe_skipped(&points.skipped)
        );
    }
    let name = file_label(&args.table);
    let title = format!(
        "{name}: {} vs {} ({} of {} runs)",
        args.y,
        args.x,
        points.x.len(),
        table.rows.len()
    );
    runs_figure(
        &out,
        &RunsFigure {
            title: &title,
            columns,
            points: &points,
            log,
            band: band.as_ref(),
        },
    )?;
    eprintln!("wrote {} ({} points)", out.display(), points.x.len());
    Ok(())
}

const BOOKKEEPING: [&str; 4] = ["step", "walker", "log_likelihood", "log_posterior"];

fn corner(args: &CornerArgs) -> Result<()> {
    let mut inputs: Vec<&Path> = vec![&args.posterior];
    if let Some(o) = &args.overlay {
        inputs.push(o);
    }
    crate::provenance::ensure_distinct(&args.out, &inputs)?;
    let (header, data) = read_samples(&args.posterior)?;
    let names: Vec<String> = if args.columns.is_empty() {
        header
            .iter()
            .filter(|h| !BOOKKEEPING.contains(&h.as_str()))
            .cloned()
            .collect()
    } else {
        args.columns.clone()
    };
    super::check_unique_columns(Path::new("--columns"), names.iter().map(String::as_str))?;
    let pick = |header: &[String], data: &[Vec<f64>], file: &Path| -> Result<Vec<Vec<f64>>> {
        names
            .iter()
            .map(|n| {
                header
                    .iter()
                    .position(|h| h == n)
                    .map(|j| data[j].clone())
                    .with_context(|| {
                        format!(
                            "{}: no column `{n}` (columns: {})",
                            file.display(),
                            header.join(", ")
                        )
                    })
            })
            .collect()
    };
    let columns = pick(&header, &data, &args.posterior)?;
    let overlay = match &args.overlay {
        Some(p) => {
            let (h, d) = read_samples(p)?;
            Some(pick(&h, &d, p)?)
        }
        None => None,
    };
    let truths = match &args.truth {
        Some(t) => {
            let mut v = vec![None; names.len()];
            for (k, x) in parse_pairs(t, "--truth")? {
                let j = names
                    .iter()
                    .position(|n| *n == k)
                    .with_context(|| format!("--truth: `{k}` is not a plotted column"))?;
                if !x.is_finite() {
                    bail!("--truth: `{k}` = {x} is not a finite number");
                }
                let (lo, hi) = range_of(&columns[j]);
                if x < lo || x > hi {
                    eprintln!(
                        "warning: --truth {k} = {x} lies outside the samples' range [{lo}, {hi}]; \
                         widen it with --range to see the marker"
                    );
                }
                v[j] = Some(x);
            }
            Some(v)
        }
        None => None,
    };
    let mut ranges = vec![(f64::NAN, f64::NAN); names.len()];
    for r in &args.ranges {
        let (k, span) = r
            .split_once('=')
            .with_context(|| format!("--range `{r}`: expected NAME=LO:HI"))?;
        let (lo, hi) = span
            .split_once(':')
            .and_then(|(a, b)| Some((a.trim().parse::<f64>().ok()?, b.trim().parse::<f64>().ok()?)))
            .filter(|(a, b)| a < b)
            .with_context(|| format!("--range `{r}`: expected NAME=LO:HI with LO < HI"))?;
        let j = names
            .iter()
            .position(|n| n == k.trim())
            .with_context(|| format!("--range: `{k}` is not a plotted column"))?;
        ranges[j] = (lo, hi);
    }
    let log_scale: Vec<bool> = match &args.log {
        Some(list) => {
            for l in list {
                let Some(j) = names.iter().position(|n| n == l) else {
                    bail!("--log: `{l}` is not a plotted column");
                };
                if range_of(&columns[j]).0 <= 0.0 {
                    bail!("--log: column `{l}` has values ≤ 0, which a log axis cannot show");
                }
            }
            names.iter().map(|n| list.contains(n)).collect()
        }
        None => columns.iter().map(|c| spans_decades(c)).collect(),
    };
    for ((name, &(lo, _)), &log) in names.iter().zip(&ranges).zip(&log_scale) {
        if log && lo <= 0.0 {
            bail!(
                "--range {name}: the lower end must be > 0 on a log axis (use --log to choose the axes)"
            );
        }
    }
    corner_plot(
        &args.out,
        &names,
        &Series {
            label: &args.label,
            columns: &columns,
        },
        overlay
            .as_ref()
            .map(|c| Series {
                label: &args.overlay_label,
                columns: c,
            })
            .as_ref(),
        &CornerOptions {
            ranges: Some(ranges),
            log_scale,
            truths,
            title: Some(args.posterior.display().to_string()),
            ..CornerOptions::default()
        },
    )?;
    eprintln!("wrote {}", args.out.display());
    Ok(())
}

/// Positive samples whose range spans more than two decades read better on a log axis.
fn spans_decades(c: &[f64]) -> bool {
    let (lo, hi) = range_of(c);
    lo > 0.0 && hi / lo > 100.0
}

fn range_of(c: &[f64]) -> (f64, f64) {
    c.iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
            (a.min(v), b.max(v))
        })
}

/// `a=1,b=2` pairs.
fn parse_pairs(s: &str, flag: &str) -> Result<Vec<(String, f64)>> {
    s.split(',')
        .map(str::trim)
        .filter(|p| !p.is_empty())
        .map(|p| {
            let (k, v) = p
                .split_once('=')
                .with_context(|| format!("{flag}: `{p}` is not NAME=VALUE"))?;
            let v: f64 = v
                .trim()
                .parse()
                .with_context(|| format!("{flag}: `{p}`: not a number"))?;
            Ok((k.trim().to_string(), v))
        })
        .collect()
}

/// Header and columns of a samples CSV, naming the row and column of a bad value.
fn read_samples(path: &Path) -> Result<(Vec<String>, Vec<Vec<f64>>)> {
    let (mut rdr, header) = crate::plot::open_csv(path)?;
    super::check_unique_columns(path, header.iter().map(String::as_str))?;
    let mut cols = vec![Vec::new(); header.len()];
    for (r, rec) in rdr.records().enumerate() {
        let rec =
            rec.with_context(|| format!("{}: data row {}: malformed CSV", path.display(), r + 1))?;
        for (j, v) in rec.iter().enumerate() {
            let x: f64 = v.parse().with_context(|| {
                format!(
                    "{}: data row {}, column `{}`: `{v}` is not a number",
                    path.display(),
                    r + 1,
                    header[j]
                )
            })?;
            cols[j].push(x);
        }
    }
    if cols.first().is_none_or(Vec::is_empty) {
        bail!("{}: no samples", path.display());
    }
    Ok((header, cols))
}
