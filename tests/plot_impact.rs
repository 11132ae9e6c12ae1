//! `ejecta plot slice` and `ejecta plot cone` on a synthetic run folder written here (no solver run).

mod common;

use std::fmt::Write as _;
use std::fs;
use std::path::{Path, PathBuf};
use std::process::Output;

use common::{ejecta, fails, png_size};
use ejecta::plot::slice::{ImpactMarker, SliceInput, read_particles, slice_figure};

const SPACING_M: f64 = 4.0;
const RADIUS_M: f64 = 20.0;

/// Lattice points (spacing 4 m) of a ball of radius 20 m.
fn ball() -> Vec<[f64; 3]> {
    let mut v = Vec::new();
    for i in -5i32..=5 {
        for j in -5i32..=5 {
            for k in -5i32..=5 {
                let p = [i, j, k].map(|c| f64::from(c) * SPACING_M);
                if p.iter().map(|c| c * c).sum::<f64>() <= RADIUS_M * RADIUS_M {
                    v.push(p);
                }
            }
        }
    }
    v
}

/// Is `p` in the crater the synthetic impact dug (top cap of the ball)?
fn in_crater(p: &[f64; 3]) -> bool {
    p[2] >= 12.0 && p[0].abs() <= 4.0 && p[1].abs() <= 4.0
}

/// A csv snapshot of the ball; when `after` is set, crater particles are removed (and moved far
/// away, where a figure that drew them would have to show them) and the rest pushed down 1 m in
/// the crater's neighbourhood. `initial` adds the initial_x/y/z fields; `boulders` marks the
/// lower half as boulder material.
fn snapshot(after: bool, initial: bool) -> String {
    let mut s = String::from(
        "x,y,z,vx,vy,vz,mass,density,pressure,internal_energy,smoothing_length,material,removed",
    );
    if initial {
        s.push_str(",initial_x,initial_y,initial_z");
    }
    s.push('\n');
    let mass = 1760.0 * SPACING_M.powi(3);
    for p in ball() {
        let removed = after && in_crater(&p);
        let mut x = p;
        if removed {
            x = [p[0], p[1], 500.0];
        } else if after && p[2] >= 8.0 {
            x[2] -= 1.0;
        }
        let material = if p[2] < 0.0 { "boulder" } else { "matrix" };
        write!(
            s,
            "{},{},{},0,0,0,{mass},1760,0,0,5,{material},{}",
            x[0],
            x[1],
            x[2],
            u8::from(removed)
        )
        .unwrap();
        if initial {
            write!(s, ",{},{},{}", p[0], p[1], p[2]).unwrap();
        }
        s.push('\n');
    }
    s
}

const SUMMARY: &str = "\
[target]
spacing_m = 4.0
mass_kg = 5.0e8
volume_m3 = 33510.3

[impact.setup]
spacing_m = 4.0

[impact.setup.deposition]
impact_point_m = [0.0, 0.0, 20.0]
direction = [0.0, 0.0, -1.0]
";

/// Named bands, then the scenario's list (with a repeat and an empty band).
const DIAGNOSTICS: &str = "\
time_s,beta_a,cone_esc_1_deg,cone_0p1_1_deg,cone_1_10_deg,cone_esc_1_deg,cone_1_5_deg,cone_10_inf_deg
0,1,NaN,NaN,NaN,NaN,NaN,NaN
10,2.1,150,148,130,150,131,NaN
20,2.3,142,141,126,142,127,NaN
";

fn run_dir(initial: bool) -> (tempfile::TempDir, PathBuf) {
    let tmp = tempfile::tempdir().unwrap();
    let run = tmp.path().join("run");
    fs::create_dir_all(run.join("snapshots")).unwrap();
    fs::write(run.join("snapshots/00000.csv"), snapshot(false, initial)).unwrap();
    fs::write(run.join("snapshots/00001.csv"), snapshot(true, initial)).unwrap();
    fs::write(run.join("summary.toml"), SUMMARY).unwrap();
    fs::write(run.join("diagnostics.csv"), DIAGNOSTICS).unwrap();
    (tmp, run)
}

fn stderr_ok(out: &Output) -> String {
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(out.status.success(), "ejecta failed:\n{stderr}");
    stderr
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

#[test]
fn slice_counts_the_slab_and_hides_removed_particles() {
    let (_tmp, run) = run_dir(true);
    let p = read_particles(&run.join("snapshots/00001.csv")).unwrap();
    let removed = ball().iter().filter(|q| in_crater(q)).count();
    assert_eq!(p.removed.iter().filter(|r| **r).count(), removed);
    assert!((p.mean_spacing_m.unwrap() - SPACING_M).abs() < 1e-9);
    let out = run.join("lib.png");
    let stats = slice_figure(
        &out,
        &SliceInput {
            title: "test",
            particles: &p,
            outline_from_m: p.initial_m.as_deref(),
            impact: Some(ImpactMarker {
                point_m: [0.0, 0.0, 20.0],
                direction: [0.0, 0.0, -1.0],
            }),
            half_width_m: 5.0,
            zoom_m: None,
        },
    )
    .unwrap();
    // The slab |x| ≤ 5 m holds the lattice layers x = −4, 0, 4; |z| ≤ 5 m likewise (none of it
    // is in the crater).
    let count = |n: usize| {
        ball()
            .iter()
            .filter(|q| q[n].abs() <= 5.0 && !in_crater(q))
            .count()
    };
    assert_eq!(stats.drawn, [count(0), count(2)]);
    assert_eq!(stats.outside_view, [0, 0]);
    assert_eq!(stats.removed, removed);
    // The outline of the x = 0 slab: the hull of a lattice disc of radius 20 m projected from three
    // layers. Its extreme points are (±20, 0) and (0, ±20) and their lattice neighbours: at least 8.
    assert!(stats.outline_vertices.iter().all(|&v| v >= 8), "{stats:?}");
    assert_eq!(png_size(&out), ejecta::plot::slice::SLICE_FIGURE_SIZE);
    assert!(!run.join("lib.tmp.png").exists());
}

#[test]
fn a_close_up_shows_the_planes_along_the_impact_axis() {
    let (_tmp, run) = run_dir(true);
    let p = read_particles(&run.join("snapshots/00001.csv")).unwrap();
    let out = run.join("zoom.png");
    let zoom = |point_m: [f64; 3], direction: [f64; 3]| {
        let input = SliceInput {
            title: "test",
            particles: &p,
            outline_from_m: p.initial_m.as_deref(),
            impact: Some(ImpactMarker { point_m, direction }),
            half_width_m: 1.0,
            zoom_m: Some(8.0),
        };
        slice_figure(&out, &input).unwrap()
    };
    // The slab |x_normal − c_normal| ≤ 1 m, windowed to 8 m about the impact point along the
    // other axis and the upright one (the impact axis).
    let count = |c: [f64; 3], normal: usize, other: usize, up: usize| {
        (0..p.position_m.len())
            .filter(|&i| {
                let q = p.position_m[i];
                !p.removed[i]
                    && (q[normal] - c[normal]).abs() <= 1.0
                    && (q[other] - c[other]).abs() <= 8.0
                    && (q[up] - c[up]).abs() <= 8.0
            })
            .count()
    };
    // A vertical impact: x = x_i and y = y_i, z upright.
    for c in [[0.0, 0.0, 20.0], [4.0, 0.0, 16.0]] {
        let stats = zoom(c, [0.0, 0.0, -1.0]);
        assert_eq!(stats.drawn, [count(c, 0, 1, 2), count(c, 1, 0, 2)], "{c:?}");
        // The window leaves out the slab's lower part (so the counts can fail).
        assert!(stats.outside_view.iter().all(|&n| n > 0), "{stats:?}");
    }
    let stats = zoom([4.0, 0.0, 16.0], [0.0, 0.0, -1.0]);
    assert_eq!(stats.planes, ["x = 4".to_string(), "y = 0".to_string()]);
    assert_eq!(png_size(&out), ejecta::plot::slice::SLICE_FIGURE_SIZE);
    // An impact along −x at the body's +x side (an impact on the equator): y = y_i and z = z_i,
    // x upright.
    let c = [20.0, 0.0, 0.0];
    let stats = zoom(c, [-1.0, 0.0, 0.0]);
    assert_eq!(stats.planes, ["y = 0".to_string(), "z = 0".to_string()]);
    assert_eq!(stats.drawn, [count(c, 1, 2, 0), count(c, 2, 1, 0)]);
    assert!(stats.drawn.iter().all(|&n| n > 0), "{stats:?}");
    // Without an impact point there is nothing to zoom on.
    let input = SliceInput {
        title: "test",
        particles: &p,
        outline_from_m: None,
        impact: None,
        half_width_m: 1.0,
        zoom_m: Some(8.0),
    };
    let err = slice_figure(&out, &input).unwrap_err().to_string();
    assert!(err.contains("impact point"), "{err}");
    // The command: the same planes, the finest spacing absent here so the slab is the spacing.
    let err = stderr_ok(&ejecta(
        &run,
        &["plot", "slice", s(&run), "--zoom-m", "8", "--out", s(&out)],
    ));
    assert!(
        err.contains("x = 0:") && err.contains("y = 0:") && err.contains("slab ±4 m"),
        "{err}"
    );
    let err = fails(&ejecta(&run, &["plot", "slice", s(&run), "--zoom-m", "0"]));
    assert!(err.contains("--zoom-m 0"), "{err}");
    // A running impact has no summary yet: the impact point comes from impact_setup.json, the
    // slab from the snapshot's finest particle.
    fs::remove_file(run.join("summary.toml")).unwrap();
    fs::write(run.join("impact_setup.json"), IMPACT_SETUP).unwrap();
    let zoom = ["plot", "slice", s(&run), "--zoom-m", "8", "--out", s(&out)];
    let err = stderr_ok(&ejecta(&run, &zoom));
    assert!(
        !err.contains("no impact arrow") && err.contains("slab ±4 m"),
        "{err}"
    );
    fs::remove_file(run.join("impact_setup.json")).unwrap();
    let err = fails(&ejecta(&run, &zoom));
    assert!(err.contains("needs the impact point"), "{err}");
}

/// What `ejecta simulate` writes at t = 0 (`ImpactSetup`), for the synthetic run's impact.
const IMPACT_SETUP: &str = r#"{"deposition":{"particles":[0],"absorbing_mass_kg":600.0,
"impact_point_m":[0.0,0.0,20.0],"direction":[0.0,0.0,-1.0],"projectile_radius_m":0.37,
"equivalent_radius_m":0.5,"equivalent_density_kgm3":1760.0,"coupling_ratio":1.0,
"velocity_change_ms":3600.0,"injected_momentum_kgms":[0.0,0.0,-3.6e6],"specific_energy_jkg":0.0},
"relaxation":null,"reference":{"mass_kg":5.0e8,"momentum_kgms":[0.0,0.0,-3.6e6],
"angular_momentum_kgm2s":[0.0,0.0,0.0],"kinetic_energy_j":1.0e10,"internal_energy_j":0.0,
"gravitational_energy_j":-1.0e6,"total_energy_j":1.0e10,"momentum_scale_kgms":3.6e6},
"removal_radius_m":60.0,"spacing_m":4.0}"#;

#[test]
fn slice_command_writes_the_figure() {
    let (_tmp, run) = run_dir(true);
    let err = stderr_ok(&ejecta(&run, &["plot", "slice", s(&run)]));
    assert!(err.contains("wrote") && err.contains("slab ±4 m"), "{err}");
    assert!(
        err.contains("removed (escaped) particles not drawn"),
        "{err}"
    );
    assert_eq!(png_size(&run.join("slice.png")), (1400, 720));
    // An explicit snapshot and output, a chosen half-width.
    let out = run.join("first.png");
    let err = stderr_ok(&ejecta(
        &run,
        &[
            "plot",
            "slice",
            s(&run),
            "--snapshot",
            "0",
            "--out",
            s(&out),
            "--half-width-m",
            "2",
        ],
    ));
    assert!(err.contains("slab ±2 m"), "{err}");
    assert_eq!(png_size(&out), (1400, 720));
}

#[test]
fn slice_traces_the_outline_from_the_first_snapshot_without_initial_fields() {
    let (_tmp, run) = run_dir(false);
    let err = stderr_ok(&ejecta(&run, &["plot", "slice", s(&run)]));
    assert!(err.contains("outline is traced from"), "{err}");
    assert_eq!(png_size(&run.join("slice.png")), (1400, 720));
}

#[test]
fn cone_command_draws_bands_and_observations() {
    let (_tmp, run) = run_dir(true);
    let obs = Path::new(env!("CARGO_MANIFEST_DIR")).join("data/dart.toml");
    let err = stderr_ok(&ejecta(&run, &["plot", "cone", s(&run), "--obs", s(&obs)]));
    // The empty band is skipped with a note; the others are not.
    assert!(
        err.contains("cone_10_inf_deg") && err.contains("NaN"),
        "{err}"
    );
    assert!(!err.contains("cone_1_5_deg"), "{err}");
    assert!(!err.contains("observed ranges"), "{err}");
    assert_eq!(png_size(&run.join("cone.png")), (1400, 620));
    // Without the observation file: a note, and still a figure.
    let out = run.join("noobs.png");
    let err = stderr_ok(&ejecta(
        &run,
        &[
            "plot",
            "cone",
            s(&run),
            "--out",
            s(&out),
            "--obs",
            "absent.toml",
        ],
    ));
    assert!(err.contains("absent.toml not found"), "{err}");
    assert_eq!(png_size(&out), (1400, 620));
}

#[test]
fn errors_name_the_missing_path() {
    let (tmp, run) = run_dir(true);
    let missing = tmp.path().join("nope");
    for fig in ["slice", "cone"] {
        let err = fails(&ejecta(tmp.path(), &["plot", fig, s(&missing)]));
        assert!(
            err.contains("does not exist") && err.contains("nope"),
            "{err}"
        );
    }
    let bare = tmp.path().join("bare");
    fs::create_dir_all(bare.join("snapshots")).unwrap();
    let err = fails(&ejecta(tmp.path(), &["plot", "slice", s(&bare)]));
    assert!(
        err.contains("no snapshots") && err.contains("snapshots"),
        "{err}"
    );
    let err = fails(&ejecta(tmp.path(), &["plot", "cone", s(&bare)]));
    assert!(err.contains("diagnostics.csv not found"), "{err}");
    let err = fails(&ejecta(
        tmp.path(),
        &["plot", "slice", s(&run), "--snapshot", "7"],
    ));
    assert!(err.contains("00007.csv"), "{err}");
    // Never overwrite an input.
    let diag = run.join("diagnostics.csv");
    let err = fails(&ejecta(
        tmp.path(),
        &["plot", "cone", s(&run), "--out", s(&diag)],
    ));
    assert!(err.contains("also an input"), "{err}");
    let snap = run.join("snapshots/00001.csv");
    let err = fails(&ejecta(
        tmp.path(),
        &["plot", "slice", s(&run), "--out", s(&snap)],
    ));
    assert!(err.contains("also an input"), "{err}");
    assert!(fs::read_to_string(&diag).unwrap().starts_with("time_s"));
    // A broken snapshot names line and column.
    fs::write(&snap, "x,y,z\n1,2,3\n1,oops,3\n").unwrap();
    let err = fails(&ejecta(tmp.path(), &["plot", "slice", s(&run)]));
    assert!(err.contains("line 3") && err.contains("`y`"), "{err}");
}

/// A run folder whose `diagnostics.csv` holds β_A = b + 0.02, β_B = b − 0.02 and the ejected mass
/// m at t = 0, 20, 40, 60 s, with b = 2 + t / 100 · `beta_slope` and m = 1e6 t · `mass_factor`.
fn history_run(root: &Path, name: &str, beta_slope: f64, mass_factor: f64) -> PathBuf {
    let run = root.join(name);
    fs::create_dir_all(&run).unwrap();
    let mut csv = String::from("time_s,beta_a,beta_b,ejecta_mass_kg,cone_esc_1_deg\n");
    for t in [0.0, 20.0, 40.0, 60.0] {
        let b = 2.0 + t / 100.0 * beta_slope;
        let m = 1e6 * t * mass_factor;
        writeln!(csv, "{t},{},{},{m},140", b + 0.02, b - 0.02).unwrap();
    }
    fs::write(run.join("diagnostics.csv"), csv).unwrap();
    run
}

#[test]
fn history_command_tabulates_differences_and_draws_the_figure() {
    let tmp = tempfile::tempdir().unwrap();
    let a = history_run(tmp.path(), "ref", 1.0, 1.0);
    let b = history_run(tmp.path(), "twice", 1.0, 1.1);
    let out = common::ok(&ejecta(tmp.path(), &["plot", "history", s(&a), s(&b)]));
    let rows: Vec<Vec<&str>> = out.lines().map(|l| l.split('\t').collect()).collect();
    assert_eq!(rows.len(), 3, "{out}");
    assert_eq!(rows[0][0], "run");
    // Last output: t = 60 s, β_A = 2.62, β_B = 2.58, M = 6e7 kg; the second run has 10 % more
    // mass at every t > 0 and the same β.
    assert_eq!(&rows[1][..5], ["ref", "60", "2.6200", "2.5800", "6.0000e7"]);
    assert_eq!(rows[2][0], "twice");
    assert_eq!(rows[2][5], "0.00");
    assert_eq!(rows[2][7], "10.00");
    assert_eq!(rows[2][8], "10.00…10.00");
    assert_eq!(png_size(&a.join("history.png")), (1400, 1060));
    // One run: the top row only; --from-s drops the early outputs.
    let one = tmp.path().join("one.png");
    let out = common::ok(&ejecta(
        tmp.path(),
        &["plot", "history", s(&b), "--from-s", "30", "--out", s(&one)],
    ));
    assert!(
        out.lines().nth(1).unwrap().starts_with("twice\t60\t"),
        "{out}"
    );
    assert_eq!(png_size(&one), (1400, 560));
}

#[test]
fn history_command_rejects_bad_input() {
    let tmp = tempfile::tempdir().unwrap();
    let a = history_run(tmp.path(), "ref", 1.0, 1.0);
    let b = history_run(tmp.path(), "other", 2.0, 1.0);
    let err = fails(&ejecta(
        tmp.path(),
        &["plot", "history", s(&a), s(&b), "--label", "only-one"],
    ));
    assert!(err.contains("1 --label for 2 runs"), "{err}");
    let err = fails(&ejecta(
        tmp.path(),
        &["plot", "history", s(&a), "--tolerance-pct", "0"],
    ));
    assert!(err.contains("--tolerance-pct"), "{err}");
    let diag = a.join("diagnostics.csv");
    let err = fails(&ejecta(
        tmp.path(),
        &["plot", "history", s(&a), "--out", s(&diag)],
    ));
    assert!(err.contains("also an input"), "{err}");
    let err = fails(&ejecta(
        tmp.path(),
        &["plot", "history", s(&a), "--from-s", "100"],
    ));
    assert!(err.contains("no output after t = 100 s"), "{err}");
    // A diagnostics file without the ejected mass, and one with a bad cell.
    fs::write(&diag, "time_s,beta_a,beta_b\n10,2,2\n").unwrap();
    let err = fails(&ejecta(tmp.path(), &["plot", "history", s(&a)]));
    assert!(err.contains("no `ejecta_mass_kg` column"), "{err}");
    fs::write(
        &diag,
        "time_s,beta_a,beta_b,ejecta_mass_kg\n10,2,2,1\n20,x,2,1\n",
    )
    .unwrap();
    let err = fails(&ejecta(tmp.path(), &["plot", "history", s(&a)]));
    assert!(
        err.contains("data row 2") && err.contains("`beta_a`"),
        "{err}"
    );
    let bare = tmp.path().join("bare");
    fs::create_dir_all(&bare).unwrap();
    let err = fails(&ejecta(tmp.path(), &["plot", "history", s(&bare)]));
    assert!(err.contains("diagnostics.csv not found"), "{err}");
}

/// A run folder with only a `log.csv`: E0 = 100 J, KE falling and the viscous heating rising.
fn energy_run(root: &Path, name: &str, heating: bool) -> PathBuf {
    let dir = root.join(name);
    fs::create_dir_all(&dir).unwrap();
    let mut s = String::from(ejecta::sph::run::LOG_HEADER);
    s.push('\n');
    for (step, t, ke, u, q) in [
        (0, 0.0, 100.0, 0.0, 0.0),
        (10, 0.01, 40.0, 60.0, 55.0),
        (20, 1.0, 1.0, 99.0, 97.0),
    ] {
        let q = if heating {
            q.to_string()
        } else {
            String::new()
        };
        writeln!(
            s,
            "{step},{t},1e-3,{ke},{u},100,0,0,0,0,0,0,5,Courant,2,{q}"
        )
        .unwrap();
    }
    fs::write(dir.join("log.csv"), s).unwrap();
    dir
}

#[test]
fn energy_command_tabulates_the_budget_and_draws_the_figure() {
    let tmp = tempfile::tempdir().unwrap();
    let a = energy_run(tmp.path(), "budget", true);
    let out = common::ok(&ejecta(tmp.path(), &["plot", "energy", s(&a)]));
    let rows: Vec<Vec<&str>> = out.lines().map(|l| l.split('\t').collect()).collect();
    // At t = 1 s: KE 1 %, Q 97 %, and U − U0 − Q = 2 % of E0 = 100 J.
    assert_eq!(
        rows[1],
        [
            "budget",
            "1",
            "1.000000e2",
            "1.0000e-2",
            "9.7000e-1",
            "2.0000e-2"
        ],
        "{out}"
    );
    assert_eq!(png_size(&a.join("energy.png")), (1800, 560));
    // A run that kept no budget is told how to keep one; a missing log is named.
    let b = energy_run(tmp.path(), "plain", false);
    let err = fails(&ejecta(tmp.path(), &["plot", "energy", s(&a), s(&b)]));
    assert!(err.contains("viscous_heating = true"), "{err}");
    let empty = tmp.path().join("empty");
    fs::create_dir_all(&empty).unwrap();
    let err = fails(&ejecta(tmp.path(), &["plot", "energy", s(&empty)]));
    assert!(err.contains("log.csv not found"), "{err}");
    let err = fails(&ejecta(
        tmp.path(),
        &["plot", "energy", s(&a), "--label", "x", "--label", "y"],
    ));
    assert!(err.contains("2 --label for 1 runs"), "{err}");
}
