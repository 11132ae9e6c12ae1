//! `ejecta plot runs` on a synthetic training table written here, and the β(ρB) band of the DART
//! observation file against Cheng et al. 2023's numbers.

mod common;

use std::fmt::Write as _;
use std::fs;
use std::path::{Path, PathBuf};

use common::{ejecta, fails, png_size};
use ejecta::invert::obsfile::ObsFile;
use ejecta::plot::runs::{ChengBand, FIGURE_SIZE, LogAxes, RunTable, RunsColumns, select_points};

/// Bulk densities of the ok rows: 1500 + 100 k kg/m³, k = 0..19.
fn rho(k: usize) -> f64 {
    1500.0 + 100.0 * k as f64
}

/// The synthetic β(ρB): β = 1 + ρB / 1000, with β_sd = 0.05 and cohesion_pa = 2^k.
fn beta(rho: f64) -> f64 {
    1.0 + rho / 1000.0
}

/// 20 ok rows on `beta`, then 3 pending rows (empty outputs), 1 failed row and 1 ok row whose β is
/// NaN; a comment line on top.
fn table() -> String {
    let mut s = String::from(
        "# synthetic training table\nid,status,cohesion_pa,bulk_density_kgm3,beta,beta_sd,error\n",
    );
    for k in 0..20 {
        let r = rho(k);
        writeln!(s, "{k:04},ok,{},{r},{},0.05,", 2f64.powi(k as i32), beta(r)).unwrap();
    }
    for k in 20..23 {
        writeln!(s, "{k:04},pending,1,,,,").unwrap();
    }
    writeln!(s, "0023,failed,1,2000,,,solver diverged").unwrap();
    writeln!(s, "0024,ok,1,2000,NaN,0.05,").unwrap();
    s
}

fn setup() -> (tempfile::TempDir, PathBuf) {
    let tmp = tempfile::tempdir().unwrap();
    let path = tmp.path().join("table.csv");
    fs::write(&path, table()).unwrap();
    (tmp, path)
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn dart_toml() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("data/dart.toml")
}

#[test]
fn selection_keeps_finite_ok_rows_and_counts_the_rest() {
    let (_tmp, path) = setup();
    let t = RunTable::read(&path).unwrap();
    assert_eq!(t.rows.len(), 25);
    let cols = RunsColumns {
        x: "bulk_density_kgm3",
        y: "beta",
        yerr: Some("beta_sd"),
        color: Some("cohesion_pa"),
    };
    let p = select_points(&t, &cols, LogAxes::default()).unwrap();
    assert_eq!(p.x.len(), 20);
    for (k, (&x, &y)) in p.x.iter().zip(&p.y).enumerate() {
        assert_eq!(x, rho(k));
        assert_eq!(y, beta(rho(k)));
    }
    assert_eq!(p.yerr.as_deref(), Some(&[0.05; 20][..]));
    assert_eq!(p.color.as_ref().unwrap()[19], 2f64.powi(19));
    assert_eq!(
        p.skipped,
        vec![
            ("status `pending`".to_string(), 3),
            ("status `failed`".to_string(), 1),
            ("`beta` not finite".to_string(), 1),
        ]
    );
}

#[test]
fn log_axes_skip_rows_that_cannot_be_placed() {
    // The synthetic table, plus an ok row with β = 0 and one with a negative density.
    let tmp = tempfile::tempdir().unwrap();
    let path = tmp.path().join("table.csv");
    let extra = "0025,ok,1,2000,0,0.05,\n0026,ok,1,-5,2.0,0.05,\n";
    fs::write(&path, table() + extra).unwrap();
    let t = RunTable::read(&path).unwrap();
    let cols = RunsColumns {
        x: "bulk_density_kgm3",
        y: "beta",
        yerr: None,
        color: None,
    };
    let both = select_points(&t, &cols, LogAxes { x: true, y: true }).unwrap();
    assert_eq!(both.x.len(), 20);
    assert!(
        both.skipped
            .contains(&("`beta` ≤ 0 on a log axis".to_string(), 1))
    );
    assert!(
        both.skipped
            .contains(&("`bulk_density_kgm3` ≤ 0 on a log axis".to_string(), 1))
    );
    // On linear axes both rows are plotted.
    assert_eq!(
        select_points(&t, &cols, LogAxes::default())
            .unwrap()
            .x
            .len(),
        22
    );
    // And the CLI draws the log-y figure with error bars reaching below zero.
    let big_err = tmp.path().join("err.csv");
    fs::write(&big_err, table().replace(",0.05,\n", ",5.0,\n")).unwrap();
    let png = tmp.path().join("log.png");
    let out = ejecta(
        tmp.path(),
        &[
            "plot",
            "runs",
            s(&big_err),
            "--x",
            "bulk_density_kgm3",
            "--y",
            "beta",
            "--yerr",
            "beta_sd",
            "--log-y",
            "--out",
            s(&png),
        ],
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(png_size(&png), FIGURE_SIZE);
}

#[test]
fn cheng_band_reproduces_cheng_numbers() {
    let obs = ObsFile::load(&dart_toml()).unwrap();
    let band = ChengBand::from_obs(&obs).unwrap();
    // Cheng et al. 2023 (quoted in data/dart.toml): β ≈ 2.2, 3.61, 4.9 at 1500, 2400, 3300 kg/m³.
    for (r, b) in [(1500.0, 2.2), (2400.0, 3.61), (3300.0, 4.9)] {
        let got = band.beta(r, 0.0);
        assert!((got - b).abs() < 0.02 * b, "ρB {r}: β {got}, Cheng {b}");
    }
    // Δv_T is linear in β: ±1σ in Δv_T shifts β by σ ρB V / (m |K|), with σ = 0.1 mm/s,
    // V = 1.81e6 m³, m = 579.4 kg, K = −5623 m/s from the file.
    let half = 1.0e-4 * 2400.0 * 1.81e6 / (579.4 * 5623.0);
    let (lo, hi) = band.interval(2400.0, 1.0);
    assert!(
        ((hi - lo) - 2.0 * half).abs() < 1e-9,
        "{lo}..{hi}, half {half}"
    );
    let (lo2, hi2) = band.interval(2400.0, 2.0);
    assert!(((hi2 - lo2) - 4.0 * half).abs() < 1e-9);
    assert!(lo2 < lo && hi < hi2);
}

#[test]
fn cli_draws_beta_vs_density_with_band_and_colour() {
    let (tmp, path) = setup();
    let before = fs::read(&path).unwrap();
    let out_png = tmp.path().join("beta.png");
    let obs = dart_toml();
    let out = ejecta(
        tmp.path(),
        &[
            "plot",
            "runs",
            s(&path),
            "--x",
            "bulk_density_kgm3",
            "--y",
            "beta",
            "--yerr",
            "beta_sd",
            "--color",
            "cohesion_pa",
            "--cheng-band",
            "--obs",
            s(&obs),
            "--out",
            s(&out_png),
        ],
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(
        stderr.contains(
            "skipped 3 rows: status `pending`; 1 row: status `failed`; 1 row: `beta` not finite"
        ),
        "{stderr}"
    );
    assert_eq!(png_size(&out_png), FIGURE_SIZE);
    assert!(!tmp.path().join("beta.tmp.png").exists());
    assert_eq!(fs::read(&path).unwrap(), before, "the table was modified");
}

#[test]
fn cli_log_axis_skips_nonpositive_and_default_output() {
    let tmp = tempfile::tempdir().unwrap();
    let path = tmp.path().join("t.csv");
    // No status column: every finite row counts; y = x² with x = −1, 0, 1..5.
    let mut text = String::from("x,y\n");
    for x in -1..=5 {
        writeln!(text, "{x},{}", x * x).unwrap();
    }
    fs::write(&path, text).unwrap();
    let out = ejecta(
        tmp.path(),
        &["plot", "runs", s(&path), "--x", "x", "--y", "y", "--log-x"],
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(stderr.contains("2 rows: `x` ≤ 0 on a log axis"), "{stderr}");
    assert!(stderr.contains("(5 points)"), "{stderr}");
    assert_eq!(png_size(&tmp.path().join("runs_y_vs_x.png")), FIGURE_SIZE);
}

#[test]
fn cli_errors_name_the_file_and_column() {
    let (tmp, path) = setup();
    let dir = tmp.path();
    let run = |extra: &[&str]| {
        let mut args = vec!["plot", "runs"];
        args.extend_from_slice(extra);
        fails(&ejecta(dir, &args))
    };
    let e = run(&["missing.csv", "--x", "a", "--y", "b"]);
    assert!(e.contains("missing.csv") && e.contains("not found"), "{e}");
    let e = run(&[s(&path), "--x", "bulk_density_kgm3", "--y", "gamma"]);
    assert!(
        e.contains("table.csv") && e.contains("no column `gamma`"),
        "{e}"
    );
    let e = run(&[s(&path), "--x", "bulk_density_kgm3", "--y", "status"]);
    assert!(
        e.contains("data row 1, column `status`: `ok` is not a number"),
        "{e}"
    );
    let e = run(&[
        s(&path),
        "--x",
        "cohesion_pa",
        "--y",
        "beta",
        "--cheng-band",
    ]);
    assert!(e.contains("--x bulk_density_kgm3 --y beta"), "{e}");
    let e = run(&[
        s(&path),
        "--x",
        "bulk_density_kgm3",
        "--y",
        "beta",
        "--out",
        s(&path),
    ]);
    assert!(e.contains("is also an input"), "{e}");
    assert_eq!(fs::read_to_string(&path).unwrap(), table());
    // Only pending rows: nothing to plot.
    let pending = dir.join("pending.csv");
    fs::write(
        &pending,
        "id,status,beta,bulk_density_kgm3\n0,pending,,\n1,pending,,\n",
    )
    .unwrap();
    let e = run(&[s(&pending), "--x", "bulk_density_kgm3", "--y", "beta"]);
    assert!(
        e.contains("pending.csv: nothing to plot (2 rows: status `pending`)"),
        "{e}"
    );
    assert!(!dir.join("runs_beta_vs_bulk_density_kgm3.png").exists());
}
