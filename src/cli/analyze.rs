//! `ejecta analyze`: impact diagnostics (β by two methods, ejected and displaced mass, cone
//! opening angle per speed band, shape; with the pre-impact snapshot also where and how the
//! ejecta were launched, and the crater's profile) of one particle snapshot in the csv schema of
//! `docs/diagnostics.md`, ours or another SPH code's.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use clap::{ArgGroup, Args};
use serde::Serialize;

use crate::diagnostics::beta::Impact;
use crate::diagnostics::cone::{ConeSettings, SpeedBand};
use crate::diagnostics::crater::{CraterSettings, crater_profile};
use crate::diagnostics::dot;
use crate::diagnostics::ejecta::{EscapeSettings, ParticleView, PotentialModel, mean_spacing_m};
use crate::diagnostics::evaluate::{Displacement, Settings as EvalSettings, evaluate};
use crate::diagnostics::launch::{launch_rings, launch_sites};
use crate::diagnostics::snapshot;
use crate::impact::ImpactSetup;
use crate::impact::driver::{IMPACT_SETUP_FILE, read_impact_setup};
use crate::provenance;
use crate::sph::gravity::G_SI;

/// How the potential of the bound mass is computed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum PotentialArg {
    /// Barnes–Hut octree over the bound particles (the field of the deformed body).
    Tree,
    /// A point mass at the bound centre of mass (cheap; errs towards "bound" inside the body).
    PointMass,
}

/// Arguments of `ejecta analyze`.
#[derive(Debug, Args)]
#[command(group(ArgGroup::new("pre_impact").args(["initial", "run"]).multiple(true)))]
pub struct AnalyzeArgs {
    /// Particle snapshot (csv with at least x,y,z,vx,vy,vz,mass; see docs/diagnostics.md).
    /// Velocities must be in the frame where the target was at rest before the impact.
    pub snapshot: PathBuf,
    /// Output folder of the `ejecta simulate` run the snapshot comes from: its impact_setup.json
    /// gives the impactor's mass, speed and direction, the impact point, the injected momentum,
    /// the escape split's tree settings and the displacement threshold, and its
    /// snapshots/00000.csv the pre-impact snapshot (--initial), so that the summary repeats the
    /// run's own diagnostics. Flags given as well take precedence.
    #[arg(long, value_name = "RUN_DIR")]
    pub run: Option<PathBuf>,
    /// Impactor mass m (kg); it normalises β. Required unless --run gives it.
    #[arg(long)]
    pub impactor_mass_kg: Option<f64>,
    /// Impact speed U relative to the target (m/s). Required unless --run gives it.
    #[arg(long)]
    pub impact_speed_m_s: Option<f64>,
    /// Direction of the impactor's velocity, "x,y,z" (any length). Default: the run's (--run),
    /// else straight down, "0,0,-1".
    #[arg(long, value_name = "X,Y,Z")]
    pub impact_direction: Option<String>,
    /// Momentum the projectile representation put into the target, "x,y,z" (kg m/s), when it
    /// differs from m U: β_B then counts only the target's gain from the ejecta, as a run's own
    /// summary does. For an `ejecta simulate` run it is `deposition.injected_momentum_kgms` in
    /// the run's impact_setup.json, which --run reads. Default: m U (a resolved projectile).
    #[arg(long, value_name = "X,Y,Z")]
    pub injected_momentum_kg_m_s: Option<String>,
    /// Target mass (kg) used for the mass fractions. Default: the total mass in the snapshot.
    #[arg(long)]
    pub target_mass_kg: Option<f64>,
    /// Ejecta speed bands for the cone angle, "lo:hi,…" in m/s over |v − v_cm| of escaping
    /// material; "esc" as lower edge means "from the local escape speed" (every escaping
    /// particle), "inf" as upper edge means no upper limit.
    #[arg(
        long,
        value_name = "LO:HI,...",
        default_value = "esc:1,0.1:1,1:5,1:10,5:10,10:inf"
    )]
    pub bands: String,
    /// Cone axis "x,y,z". Default: minus the impact direction (the outward surface normal at
    /// the impact point for a head-on impact).
    #[arg(long, value_name = "X,Y,Z")]
    pub cone_axis: Option<String>,
    /// Half-width (degrees) of the slab around each measurement plane: particles whose
    /// velocity is further out of the plane are not used for that plane. Default 15.
    #[arg(long, default_value_t = 15.0)]
    pub plane_half_width_deg: f64,
    /// Potential of the bound mass used for the escape speed. Default: tree.
    #[arg(long, value_enum, default_value_t = PotentialArg::Tree)]
    pub potential: PotentialArg,
    /// Barnes–Hut opening angle for --potential tree. Default: the run's (--run), else 0.5.
    #[arg(long)]
    pub opening_angle: Option<f64>,
    /// Gravitational softening length (m) for --potential tree. Default: the run's (--run, its
    /// gravity's softening), else 0 (Newtonian).
    #[arg(long)]
    pub softening_m: Option<f64>,
    /// Pre-impact snapshot with the same particles in the same order: enables the displaced
    /// mass (bound mass moved more than --displacement-threshold-m from its initial position).
    #[arg(long, value_name = "INITIAL.csv")]
    pub initial: Option<PathBuf>,
    /// Displacement threshold (m). Default: the run's (--run, the target's spacing), else the
    /// mean initial particle spacing, mean of (m/ρ)^(1/3) over the initial snapshot (needs its
    /// density column).
    #[arg(long, requires = "pre_impact")]
    pub displacement_threshold_m: Option<f64>,
    /// Impact point "x,y,z" (m) for the launch distances of the ejecta (needs --initial).
    /// Default: the run's (--run), else the initial particle farthest along the cone axis (the
    /// top of the target for a head-on impact from above).
    #[arg(long, value_name = "X,Y,Z", requires = "pre_impact")]
    pub impact_point: Option<String>,
    /// Edges (m) of the rings of launch distance for the ejection angle and speed per ring
    /// (`[[ejecta_launch]]`, needs --initial), "r0,r1,…" increasing. Default: the escaping
    /// mass's launch-distance quintiles, from 0 (five rings of equal mass).
    #[arg(long, value_name = "R0,R1,...", requires = "pre_impact")]
    pub launch_rings_m: Option<String>,
    /// Speed bands of `[[ejecta_launch]]`, in the form of --bands [default: esc:1,1:10,10:inf].
    #[arg(long, value_name = "LO:HI,...", requires = "pre_impact")]
    pub launch_bands: Option<String>,
    /// Ring width (m) of the crater profile (`[crater]` and `[[crater_profile]]`, needs
    /// --initial): per ring about the impact axis, the height of the highest slow bound
    /// particle against the initial surface. Off unless given.
    #[arg(long, requires = "pre_impact")]
    pub crater_ring_m: Option<f64>,
    /// Outer radius (m) of the crater profile. Default: 20 ring widths.
    #[arg(long, requires = "crater_ring_m")]
    pub crater_radius_m: Option<f64>,
    /// Speed (m/s, relative to the bound body) below which a bound particle counts as part of
    /// the surface for the crater profile. Default 1.
    #[arg(long, default_value_t = 1.0, requires = "crater_ring_m")]
    pub crater_slow_m_s: f64,
    /// Simulation time of the snapshot (s), copied into the summary.
    #[arg(long)]
    pub time_s: Option<f64>,
    /// Write the summary TOML here (atomically) instead of printing it to stdout.
    #[arg(long, value_name = "SUMMARY.toml")]
    pub out: Option<PathBuf>,
}

/// Parses "x,y,z".
fn parse_vec3(flag: &str, text: &str) -> Result<[f64; 3]> {
    let parts: Vec<&str> = text.split(',').map(str::trim).collect();
    if parts.len() != 3 {
        bail!("--{flag} {text:?}: expected three comma-separated numbers \"x,y,z\"");
    }
    let mut v = [0.0; 3];
    for (slot, p) in v.iter_mut().zip(&parts) {
        *slot = p
            .parse::<f64>()
            .ok()
            .filter(|x| x.is_finite())
            .with_context(|| format!("--{flag} {text:?}: {p:?} is not a finite number"))?;
    }
    if v.iter().all(|&c| c == 0.0) {
        bail!("--{flag} {text:?}: the vector must not be zero");
    }
    Ok(v)
}

/// Parses "r0,r1,…" (m), increasing and ≥ 0, at least two.
fn parse_ring_edges(text: &str) -> Result<Vec<f64>> {
    let mut edges = Vec::new();
    for item in text.split(',').map(str::trim) {
        let r = item
            .parse::<f64>()
            .ok()
            .filter(|r| r.is_finite() && *r >= 0.0)
            .with_context(|| {
                format!("--launch-rings-m {text:?}: {item:?} is not a distance >= 0")
            })?;
        if edges.last().is_some_and(|&last| r <= last) {
            bail!("--launch-rings-m {text:?}: the edges must increase");
        }
        edges.push(r);
    }
    if edges.len() < 2 {
        bail!("--launch-rings-m {text:?}: give at least two edges (one ring)");
    }
    Ok(edges)
}

/// Parses "lo:hi,…" ("esc" lower edge = 0 over escaping material, "inf" upper edge) given
/// to the option `flag`.
fn parse_bands(flag: &str, text: &str) -> Result<Vec<SpeedBand>> {
    let mut out = Vec::new();
    for item in text.split(',').map(str::trim) {
        let Some((lo, hi)) = item.split_once(':') else {
            bail!("--{flag}: {item:?} is not of the form LO:HI");
        };
        let lo_ms = match lo.trim() {
            "esc" => 0.0,
            s => s
                .parse::<f64>()
                .with_context(|| format!("--{flag}: lower edge {s:?} of {item:?}"))?,
        };
        let hi_ms = match hi.trim() {
            "inf" => f64::INFINITY,
            s => s
                .parse::<f64>()
                .with_context(|| format!("--{flag}: upper edge {s:?} of {item:?}"))?,
        };
        if !(lo_ms.is_finite() && lo_ms >= 0.0 && hi_ms > lo_ms) {
            bail!("--{flag}: {item:?} needs 0 <= LO < HI");
        }
        out.push(SpeedBand { lo_ms, hi_ms });
    }
    Ok(out)
}

/// The summary written by `ejecta analyze`.
#[derive(Debug, Serialize)]
struct Summary {
    provenance: Provenance,
    settings: Settings,
    beta: BetaOut,
    mass: MassOut,
    shape: ShapeOut,
    classification: ClassOut,
    cone: Vec<ConeOut>,
    #[serde(skip_serializing_if = "Option::is_none")]
    ejecta_origin: Option<OriginOut>,
    #[serde(skip_serializing_if = "Vec::is_empty")]
    ejecta_launch: Vec<LaunchOut>,
    #[serde(skip_serializing_if = "Option::is_none")]
    crater: Option<CraterOut>,
    #[serde(skip_serializing_if = "Vec::is_empty")]
    crater_profile: Vec<CraterRingOut>,
}

/// Depth and rim of the crater profile (with --crater-ring-m).
#[derive(Debug, Serialize)]
struct CraterOut {
    ring_width_m: f64,
    max_radius_m: f64,
    slow_speed_m_s: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    depth_m: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    rim_radius_m: Option<f64>,
}

/// One ring of the crater profile.
#[derive(Debug, Serialize)]
struct CraterRingOut {
    ring_inner_m: f64,
    ring_outer_m: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    height_change_m: Option<f64>,
}

/// Ejection angle and speed per speed band and ring of launch distance (with --initial).
#[derive(Debug, Serialize)]
struct LaunchOut {
    lo_m_s: f64,
    hi_m_s: f64,
    ring_inner_m: f64,
    ring_outer_m: f64,
    particles: usize,
    mass_kg: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    angle_from_axis_p50_deg: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    speed_p50_m_s: Option<f64>,
    /// The cell's part of β_A − 1: its asymptotic momentum along p_ej over m |U·Ê|.
    beta_a_share: f64,
}

/// Launch distances of the ejecta from the impact axis (with --initial).
#[derive(Debug, Serialize)]
struct OriginOut {
    impact_point_m: [f64; 3],
    escaping_mass_kg: f64,
    launch_distance_p10_m: f64,
    launch_distance_p50_m: f64,
    launch_distance_p90_m: f64,
}

#[derive(Debug, Serialize)]
struct Provenance {
    ejecta_version: &'static str,
    git_commit: &'static str,
    created_utc: String,
    snapshot: String,
    snapshot_sha256: String,
    #[serde(skip_serializing_if = "Option::is_none")]
    run: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    initial_snapshot: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    time_s: Option<f64>,
}

#[derive(Debug, Serialize)]
struct Settings {
    impactor_mass_kg: f64,
    impact_velocity_m_s: [f64; 3],
    cone_axis: [f64; 3],
    plane_half_width_deg: f64,
    potential: PotentialArg,
    opening_angle: f64,
    softening_m: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    displacement_threshold_m: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    injected_momentum_kg_m_s: Option<[f64; 3]>,
}

#[derive(Debug, Serialize)]
struct BetaOut {
    beta_a: f64,
    beta_b: f64,
    beta_sd: f64,
    e_hat: [f64; 3],
    ejecta_momentum_kg_m_s: [f64; 3],
    bound_momentum_kg_m_s: [f64; 3],
}

#[derive(Debug, Serialize)]
struct MassOut {
    target_mass_kg: f64,
    bound_mass_kg: f64,
    ejected_mass_kg: f64,
    ejected_mass_fraction: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    displaced_mass_kg: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    displaced_mass_fraction: Option<f64>,
}

#[derive(Debug, Serialize)]
struct ShapeOut {
    axis_ratio_ab: f64,
    axis_ratio_bc: f64,
    semi_axes_m: [f64; 3],
}

#[derive(Debug, Serialize)]
struct ClassOut {
    particles: usize,
    escaping_particles: usize,
    iterations: usize,
    converged: bool,
}

#[derive(Debug, Serialize)]
struct ConeOut {
    lo_m_s: f64,
    hi_m_s: f64,
    particles: usize,
    mass_kg: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    omega_deg: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    omega_plane1_deg: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    omega_plane2_deg: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    omega_axisymmetric_deg: Option<f64>,
}

/// `[ejecta_origin]` and `[[ejecta_launch]]`: where the escaping material was launched from
/// (pre-impact positions `x0`), and its direction and speed per ring of launch distance. The
/// rings default to the launch-distance quintiles (duplicates dropped).
fn launch_summary(
    x0: &[[f64; 3]],
    mass_kg: &[f64],
    d: &crate::diagnostics::evaluate::Diagnostics,
    point: [f64; 3],
    axis: [f64; 3],
    ring_edges: Option<Vec<f64>>,
    bands: &[SpeedBand],
) -> Result<(Option<OriginOut>, Vec<LaunchOut>)> {
    let c = &d.classification;
    // p10, p50, p90 for [ejecta_origin], then the quintiles for the default rings.
    let quantiles = [0.1, 0.5, 0.9, 0.2, 0.4, 0.6, 0.8, 1.0];
    let Some(sites) = launch_sites(x0, mass_kg, &c.escaping, point, axis, &quantiles)
        .context("launch distances of the ejecta")?
    else {
        return Ok((None, Vec::new()));
    };
    let origin = OriginOut {
        impact_point_m: point,
        escaping_mass_kg: sites.mass_kg,
        launch_distance_p10_m: sites.distance_m[0],
        launch_distance_p50_m: sites.distance_m[1],
        launch_distance_p90_m: sites.distance_m[2],
    };
    let edges = ring_edges.unwrap_or_else(|| {
        let mut e = vec![0.0];
        for &r in &sites.distance_m[3..] {
            if r > e[e.len() - 1] {
                e.push(r);
            }
        }
        e
    });
    // Every ejectum launched on the axis itself leaves no ring to report.
    if edges.len() < 2 {
        return Ok((Some(origin), Vec::new()));
    }
    let rings = launch_rings(
        x0,
        &c.relative_velocity_ms,
        &c.asymptotic_speed_ms,
        mass_kg,
        &c.escaping,
        point,
        axis,
        &edges,
        bands,
    )
    .context("ejection angles per launch ring")?;
    // β_A − 1 = |p_ej| / (m |U·Ê|), so a cell's part is (β_A − 1) p_cell·p_ej / |p_ej|².
    let p_ej = d.beta.ejecta_momentum_kgms;
    let p_ej2 = dot(p_ej, p_ej);
    let share = |p: [f64; 3]| {
        if p_ej2 > 0.0 {
            (d.beta.beta_a - 1.0) * dot(p, p_ej) / p_ej2
        } else {
            0.0
        }
    };
    let launch = rings
        .into_iter()
        .map(|r| LaunchOut {
            beta_a_share: share(r.momentum_kgms),
            lo_m_s: r.band.lo_ms,
            hi_m_s: r.band.hi_ms,
            ring_inner_m: r.ring_m[0],
            ring_outer_m: r.ring_m[1],
            particles: r.particles,
            mass_kg: r.mass_kg,
            angle_from_axis_p50_deg: r.angle_from_axis_p50_deg,
            speed_p50_m_s: r.speed_p50_ms,
        })
        .collect();
    Ok((Some(origin), launch))
}

/// What `--run RUN_DIR` reads: the run's impact setup and, when it wrote csv snapshots, its
/// pre-impact snapshot.
struct RunImpact {
    dir: PathBuf,
    setup: ImpactSetup,
    initial: Option<PathBuf>,
}

impl RunImpact {
    fn read(dir: &Path) -> Result<RunImpact> {
        let setup = read_impact_setup(dir).with_context(|| {
            format!(
                "--run {}: not an `ejecta simulate` impact run",
                dir.display()
            )
        })?;
        let initial = dir.join("snapshots").join("00000.csv");
        Ok(RunImpact {
            dir: dir.to_path_buf(),
            setup,
            initial: initial.is_file().then_some(initial),
        })
    }
}

/// Runs `ejecta analyze`.
pub fn run(args: &AnalyzeArgs) -> Result<()> {
    let run = args.run.as_deref().map(RunImpact::read).transpose()?;
    let initial_path = args
        .initial
        .clone()
        .or_else(|| run.as_ref().and_then(|r| r.initial.clone()));
    if initial_path.is_none()
        && let Some(r) = &run
    {
        for (given, flag) in [
            (
                args.displacement_threshold_m.is_some(),
                "--displacement-threshold-m",
            ),
            (args.impact_point.is_some(), "--impact-point"),
            (args.launch_rings_m.is_some(), "--launch-rings-m"),
            (args.launch_bands.is_some(), "--launch-bands"),
            (args.crater_ring_m.is_some(), "--crater-ring-m"),
        ] {
            if given {
                bail!(
                    "{flag} needs the pre-impact snapshot: {} has no snapshots/00000.csv, give \
                     --initial",
                    r.dir.display()
                );
            }
        }
    }
    if let Some(out) = &args.out {
        let mut inputs: Vec<&Path> = vec![&args.snapshot];
        if let Some(i) = &initial_path {
            inputs.push(i);
        }
        crate::provenance::ensure_distinct(out, &inputs)?;
    }
    let setup = run.as_ref().map(|r| &r.setup);
    let dep = setup.map(|s| &s.deposition);
    let needs_run = |flag: &str| match &run {
        Some(r) => format!(
            "give {flag}: {} of {} does not record it (runs before 2026-12-21)",
            IMPACT_SETUP_FILE,
            r.dir.display()
        ),
        None => format!("{flag} is required (or --run RUN_DIR of an `ejecta simulate` run)"),
    };
    let impactor_mass_kg = args
        .impactor_mass_kg
        .or(dep.and_then(|d| d.projectile_mass_kg))
        .with_context(|| needs_run("--impactor-mass-kg"))?;
    let impact_speed_m_s = args
        .impact_speed_m_s
        .or(dep.and_then(|d| d.projectile_speed_ms))
        .with_context(|| needs_run("--impact-speed-m-s"))?;
    let dir = match (&args.impact_direction, dep) {
        (Some(t), _) => parse_vec3("impact-direction", t)?,
        (None, Some(d)) => d.direction,
        (None, None) => [0.0, 0.0, -1.0],
    };
    let n_dir = dir.iter().map(|c| c * c).sum::<f64>().sqrt();
    if !(impact_speed_m_s.is_finite() && impact_speed_m_s > 0.0) {
        bail!("--impact-speed-m-s {impact_speed_m_s} must be > 0");
    }
    let u = dir.map(|c| impact_speed_m_s * c / n_dir);
    let axis = match &args.cone_axis {
        Some(t) => parse_vec3("cone-axis", t)?,
        None => dir.map(|c| 0.0 - c),
    };
    let bands = parse_bands("bands", &args.bands)?;
    let launch_bands = parse_bands(
        "launch-bands",
        args.launch_bands.as_deref().unwrap_or("esc:1,1:10,10:inf"),
    )?;
    let ring_edges = args
        .launch_rings_m
        .as_deref()
        .map(parse_ring_edges)
        .transpose()?;
    let snap = snapshot::read(&args.snapshot)?;
    let view = ParticleView {
        position_m: &snap.position_m,
        velocity_ms: &snap.velocity_ms,
        mass_kg: &snap.mass_kg,
    };
    let opening_angle = args
        .opening_angle
        .or(setup.and_then(|s| s.split_opening_angle))
        .unwrap_or(0.5);
    let softening_m = args
        .softening_m
        .or(setup.and_then(|s| s.split_softening_m))
        .unwrap_or(0.0);
    let potential = match args.potential {
        PotentialArg::Tree => PotentialModel::Tree {
            opening_angle,
            softening_m,
        },
        PotentialArg::PointMass => PotentialModel::PointMass,
    };
    let escape = EscapeSettings {
        potential,
        g: G_SI,
        max_iterations: 50,
    };
    let injected = match (&args.injected_momentum_kg_m_s, dep) {
        (Some(t), _) => Some(parse_vec3("injected-momentum-kg-m-s", t)?),
        (None, Some(d)) => Some(d.injected_momentum_kgms),
        (None, None) => None,
    };
    let impact = Impact {
        impactor_mass_kg,
        impact_velocity_ms: u,
        initial_target_velocity_ms: [0.0; 3],
        excess_momentum_kgms: match injected {
            Some(p) => [0, 1, 2].map(|k| p[k] - impactor_mass_kg * u[k]),
            None => [0.0; 3],
        },
    };
    let total_mass: f64 = snap.mass_kg.iter().sum();
    let target_mass = args.target_mass_kg.unwrap_or(total_mass);
    if !(target_mass.is_finite() && target_mass > 0.0) {
        bail!("--target-mass-kg {target_mass} must be > 0");
    }
    let initial = match &initial_path {
        Some(path) => {
            let init = snapshot::read(path)?;
            let given = args.displacement_threshold_m.or(setup.map(|s| s.spacing_m));
            let threshold = match (given, &init.density_kgm3) {
                (Some(t), _) => t,
                (None, Some(rho)) => mean_spacing_m(&init.mass_kg, rho)
                    .with_context(|| format!("particle spacing of {}", path.display()))?,
                (None, None) => bail!(
                    "{} has no density column: give --displacement-threshold-m",
                    path.display()
                ),
            };
            Some((init.position_m, threshold))
        }
        None => None,
    };
    let threshold = initial.as_ref().map(|i| i.1);
    let impact_point = match (&args.impact_point, &initial, dep) {
        (Some(t), _, _) => Some(parse_vec3("impact-point", t)?),
        (None, Some(_), Some(d)) => Some(d.impact_point_m),
        (None, Some((x0, _)), None) => x0
            .iter()
            .copied()
            .max_by(|a, b| dot(*a, axis).total_cmp(&dot(*b, axis))),
        (None, None, _) => None,
    };
    let settings = EvalSettings {
        escape,
        impact,
        cone: ConeSettings {
            plane_half_width_deg: args.plane_half_width_deg,
            ..ConeSettings::around(axis)
        },
        bands,
    };
    let d = evaluate(
        &view,
        &settings,
        initial.as_ref().map(|(x0, t)| Displacement {
            initial_position_m: x0,
            threshold_m: *t,
        }),
    )
    .with_context(|| format!("diagnostics of {}", args.snapshot.display()))?;
    let (origin, launch) = match (&initial, impact_point) {
        (Some((x0, _)), Some(point)) => launch_summary(
            x0,
            &snap.mass_kg,
            &d,
            point,
            axis,
            ring_edges,
            &launch_bands,
        )?,
        _ => (None, Vec::new()),
    };
    let (crater, crater_profile) = match (&initial, impact_point, args.crater_ring_m) {
        (Some((x0, _)), Some(point), Some(width)) => {
            let settings = CraterSettings {
                impact_point_m: point,
                axis,
                ring_width_m: width,
                max_radius_m: args.crater_radius_m.unwrap_or(20.0 * width),
                slow_speed_ms: args.crater_slow_m_s,
            };
            let prof = crater_profile(&snap.position_m, x0, &d.classification, &settings)
                .context("crater profile")?;
            let rings = prof
                .rings
                .iter()
                .map(|r| CraterRingOut {
                    ring_inner_m: r.ring_m[0],
                    ring_outer_m: r.ring_m[1],
                    height_change_m: r.height_change_m,
                })
                .collect();
            let out = CraterOut {
                ring_width_m: width,
                max_radius_m: settings.max_radius_m,
                slow_speed_m_s: settings.slow_speed_ms,
                depth_m: prof.depth_m,
                rim_radius_m: prof.rim_radius_m,
            };
            (Some(out), rings)
        }
        _ => (None, Vec::new()),
    };
    let (c, b, sh, m_ej, displaced) = (
        &d.classification,
        &d.beta,
        &d.shape,
        d.ejected_mass_kg,
        d.displaced_mass_kg,
    );

    let summary = Summary {
        provenance: Provenance {
            ejecta_version: provenance::VERSION,
            git_commit: provenance::GIT_COMMIT,
            created_utc: provenance::now_utc_rfc3339(),
            snapshot: args.snapshot.display().to_string(),
            snapshot_sha256: provenance::sha256_file(&args.snapshot)?,
            run: args.run.as_ref().map(|p| p.display().to_string()),
            initial_snapshot: initial_path.as_ref().map(|p| p.display().to_string()),
            time_s: args.time_s,
        },
        settings: Settings {
            impactor_mass_kg,
            impact_velocity_m_s: u,
            cone_axis: axis,
            plane_half_width_deg: args.plane_half_width_deg,
            potential: args.potential,
            opening_angle,
            softening_m,
            displacement_threshold_m: threshold,
            injected_momentum_kg_m_s: injected,
        },
        beta: BetaOut {
            beta_a: b.beta_a,
            beta_b: b.beta_b,
            beta_sd: b.beta_sd,
            e_hat: b.e_hat,
            ejecta_momentum_kg_m_s: b.ejecta_momentum_kgms,
            bound_momentum_kg_m_s: b.bound_momentum_kgms,
        },
        mass: MassOut {
            target_mass_kg: target_mass,
            bound_mass_kg: c.bound_mass_kg,
            ejected_mass_kg: m_ej,
            ejected_mass_fraction: m_ej / target_mass,
            displaced_mass_kg: displaced,
            displaced_mass_fraction: displaced.map(|d| d / target_mass),
        },
        shape: ShapeOut {
            axis_ratio_ab: sh.axis_ratio_ab,
            axis_ratio_bc: sh.axis_ratio_bc,
            semi_axes_m: sh.semi_axes_m,
        },
        classification: ClassOut {
            particles: snap.mass_kg.len(),
            escaping_particles: c.escaping.iter().filter(|&&e| e).count(),
            iterations: c.iterations,
            converged: c.converged,
        },
        cone: d
            .cones
            .iter()
            .map(|k| ConeOut {
                lo_m_s: k.band.lo_ms,
                hi_m_s: k.band.hi_ms,
                particles: k.particles,
                mass_kg: k.mass_kg,
                omega_deg: k.omega_deg,
                omega_plane1_deg: k.omega_plane_deg[0],
                omega_plane2_deg: k.omega_plane_deg[1],
                omega_axisymmetric_deg: k.omega_axisymmetric_deg,
            })
            .collect(),
        ejecta_origin: origin,
        ejecta_launch: launch,
        crater,
        crater_profile,
    };
    let text = toml::to_string(&summary).context("cannot render the summary as TOML")?;
    match &args.out {
        Some(path) => {
            provenance::write_atomic(path, text.as_bytes())?;
            eprintln!(
                "beta_a = {:.4}, beta_b = {:.4}; ejected {:.4e} kg; summary in {}",
                b.beta_a,
                b.beta_b,
                m_ej,
                path.display()
            );
        }
        None => print!("{text}"),
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_vectors_and_bands() {
        assert_eq!(parse_vec3("v", "1, 0,-2").unwrap(), [1.0, 0.0, -2.0]);
        assert!(parse_vec3("v", "1,0").is_err());
        assert!(parse_vec3("v", "0,0,0").is_err());
        assert!(parse_vec3("v", "1,x,0").is_err());
        let b = parse_bands("bands", "esc:1,1:10,10:inf").unwrap();
        assert_eq!(
            b[0],
            SpeedBand {
                lo_ms: 0.0,
                hi_ms: 1.0
            }
        );
        assert_eq!(b[2].hi_ms, f64::INFINITY);
        assert!(parse_bands("bands", "1:0.5").is_err());
        let e = parse_bands("launch-bands", "1-2").unwrap_err().to_string();
        assert!(e.contains("--launch-bands"), "{e}");
        assert_eq!(parse_ring_edges("0, 3,6.5").unwrap(), [0.0, 3.0, 6.5]);
        for bad in ["3", "0,3,3", "0,x", "-1,2", "0,inf"] {
            let e = parse_ring_edges(bad).unwrap_err().to_string();
            assert!(e.contains("--launch-rings-m"), "{bad}: {e}");
        }
    }
}
