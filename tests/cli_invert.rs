//! End-to-end tests of `ejecta invert` and `ejecta plot corner` with a surrogate trained here on a
//! stated function (tests/common), and of the observation-file errors.

mod common;

use std::fs;
use std::path::Path;

use common::{dart_like_table, ejecta, fails, ok};

/// A toy observation file in the DART schema, pointing at `model.json` beside it.
const OBS: &str = r#"
[surrogate]
path = "model.json"

[parameters.cohesion_pa]
prior = "log-uniform"
min = 0.1
max = 500.0

[parameters.friction]
prior = "uniform"
min = 0.4
max = 0.7

[parameters.porosity]
prior = "uniform"
min = 0.35
max = 0.65

[parameters.boulder_fraction]
prior = "uniform"
min = 0.0
max = 0.5

[parameters.grain_density_kgm3]
prior = "uniform"
min = 3200.0
max = 3500.0

[nuisance.volume_m3]
prior = "normal"
mean = 1.81e6
sd = 0.18e6

[bulk_density]
boulder_porosity = 0.1

[impact]
spacecraft_mass_kg = 579.4
u_along_track_m_s = -5792.0
ejecta_geometry_k_m_s = -5623.0

[[observations]]
name = "dv"
quantity = "delta_v_along_track_mps"
likelihood = "gaussian"
value = -2.70e-3
sigma = 1.0e-4

[[observations]]
name = "cone"
quantity = "cone_angle_deg"
likelihood = "gaussian"
value = 140.0
sigma = 4.0

[[observations]]
name = "mass"
quantity = "ejecta_mass_kg"
likelihood = "lower-bound"
value = 1.3e7
sigma = 0.3e7
"#;

fn setup(dir: &Path) {
    fs::write(dir.join("runs.csv"), dart_like_table(50, 11)).unwrap();
    ok(&ejecta(
        dir,
        &[
            "train",
            "--runs",
            "runs.csv",
            "--out",
            "model.json",
            "--starts",
            "10",
        ],
    ));
    fs::write(dir.join("obs.toml"), OBS).unwrap();
}

fn without_comments(s: &str) -> String {
    s.lines()
        .filter(|l| !l.starts_with('#'))
        .collect::<Vec<_>>()
        .join("\n")
}

#[test]
fn invert_writes_outputs_identically_on_one_and_two_threads() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    setup(d);
    let run = |threads: &str, out: &str| {
        ok(&ejecta(
            d,
            &[
                "invert",
                "--obs",
                "obs.toml",
                "--out",
                out,
                "--walkers",
                "16",
                "--steps",
                "600",
                "--seed",
                "5",
                "--threads",
                threads,
                "--quiet",
            ],
        ))
    };
    let stdout = run("1", "r1");
    run("2", "r2");
    let p1 = fs::read_to_string(d.join("r1/posterior.csv")).unwrap();
    let p2 = fs::read_to_string(d.join("r2/posterior.csv")).unwrap();
    assert_eq!(
        without_comments(&p1),
        without_comments(&p2),
        "posterior differs between 1 and 2 threads"
    );
    let header = p1.lines().find(|l| !l.starts_with('#')).unwrap();
    for col in [
        "cohesion_pa",
        "volume_m3",
        "beta",
        "bulk_density_kgm3",
        "mass_kg",
        "delta_v_along_track_mps",
        "log_likelihood",
        "log_posterior",
    ] {
        assert!(
            header.split(',').any(|c| c == col),
            "posterior.csv lacks {col}: {header}"
        );
    }
    assert!(p1.starts_with("# ejecta"), "no provenance line");
    let summary: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(d.join("r1/summary.json")).unwrap()).unwrap();
    assert_eq!(summary["seed"], 5);
    assert_eq!(summary["observation_sha256"].as_str().unwrap().len(), 64);
    let q = summary["quantities"].as_array().unwrap();
    let bulk = q.iter().find(|x| x["name"] == "bulk_density_kgm3").unwrap();
    for key in [
        "mean", "sd", "median", "q2_5", "q16", "q84", "q97_5", "hpd68", "hpd95", "r_hat",
        "ess_bulk", "ess_tail",
    ] {
        assert!(!bulk[key].is_null(), "summary lacks {key}");
    }
    // The bulk density of every sample follows the stated formula from its parameters.
    let cols: Vec<&str> = header.split(',').collect();
    let at = |n: &str| cols.iter().position(|c| *c == n).unwrap();
    for line in p1.lines().filter(|l| !l.starts_with('#')).skip(1).take(50) {
        let v: Vec<f64> = line.split(',').map(|x| x.parse().unwrap()).collect();
        let (g, phi, b) = (
            v[at("grain_density_kgm3")],
            v[at("porosity")],
            v[at("boulder_fraction")],
        );
        let rho = g * (0.9 * b + (1.0 - phi) * (1.0 - b));
        assert!((v[at("bulk_density_kgm3")] - rho).abs() < 1e-9 * rho);
    }
    for f in ["corner.png", "trace.png"] {
        assert_eq!(
            &fs::read(d.join("r1").join(f)).unwrap()[1..4],
            b"PNG",
            "{f}"
        );
    }
    assert!(stdout.contains("bulk_density_kgm3"), "{stdout}");

    // plot corner on the written posterior, with an overlay and a truth marker.
    ok(&ejecta(
        d,
        &[
            "plot",
            "corner",
            "r1/posterior.csv",
            "--columns",
            "cohesion_pa,friction,bulk_density_kgm3",
            "--truth",
            "friction=0.55",
            "--overlay",
            "r2/posterior.csv",
            "--out",
            "c.png",
        ],
    ));
    assert_eq!(&fs::read(d.join("c.png")).unwrap()[1..4], b"PNG");
    let err = fails(&ejecta(
        d,
        &[
            "plot",
            "corner",
            "r1/posterior.csv",
            "--columns",
            "nope",
            "--out",
            "c.png",
        ],
    ));
    assert!(err.contains("no column `nope`"), "{err}");
    for (args, want) in [
        (
            vec![
                "--columns",
                "delta_v_along_track_mps",
                "--log",
                "delta_v_along_track_mps",
            ],
            "values ≤ 0",
        ),
        (
            vec!["--columns", "friction", "--truth", "friction=nan"],
            "not a finite number",
        ),
        (vec!["--columns", "friction,friction"], "appears twice"),
    ] {
        let mut a = vec!["plot", "corner", "r1/posterior.csv", "--out", "c.png"];
        a.extend(args);
        let err = fails(&ejecta(d, &a));
        assert!(err.contains(want), "{want}: {err}");
    }
    let err = fails(&ejecta(
        d,
        &[
            "plot",
            "corner",
            "r1/posterior.csv",
            "--out",
            "r1/posterior.csv",
        ],
    ));
    assert!(err.contains("is also an input"), "{err}");
    for bad in [["--threads", "0"], ["--steps", "1"]] {
        let mut a = vec!["invert", "--obs", "obs.toml", "--quiet", "--out", "r3"];
        a.extend(bad);
        fails(&ejecta(d, &a));
    }
    assert!(
        !d.join("r3").exists(),
        "a rejected invert created its output folder"
    );
}

#[test]
fn skip_obs_leaves_named_observations_out_and_rejects_bad_names() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    setup(d);
    let base = ["invert", "--obs", "obs.toml", "--quiet", "--walkers", "16"];
    fn with<'a>(base: &[&'a str], extra: &[&'a str]) -> Vec<&'a str> {
        base.iter().chain(extra).copied().collect()
    }
    let stdout = ok(&ejecta(
        d,
        &with(
            &base,
            &["--steps", "200", "--out", "skip", "--skip-obs", "cone"],
        ),
    ));
    assert!(stdout.contains("observations: dv, mass\n"), "{stdout}");
    assert!(stdout.contains("skipped (--skip-obs): cone"), "{stdout}");
    let summary: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(d.join("skip/summary.json")).unwrap()).unwrap();
    assert_eq!(
        summary["settings"]["skipped_observations"],
        serde_json::json!(["cone"])
    );
    let csv = fs::read_to_string(d.join("skip/posterior.csv")).unwrap();
    assert!(
        csv.lines()
            .next()
            .unwrap()
            .contains("skipped observations [cone]")
    );
    // The same seed without skipping gives a different likelihood, so the cone was really out.
    ok(&ejecta(
        d,
        &with(&base, &["--steps", "200", "--out", "all"]),
    ));
    let all = fs::read_to_string(d.join("all/posterior.csv")).unwrap();
    assert_ne!(without_comments(&all), without_comments(&csv));

    let err = fails(&ejecta(
        d,
        &with(&base, &["--steps", "10", "--skip-obs", "cnoe"]),
    ));
    assert!(err.contains("--skip-obs cnoe"), "{err}");
    assert!(err.contains("observations: dv, cone, mass"), "{err}");
    let err = fails(&ejecta(
        d,
        &with(
            &base,
            &[
                "--steps",
                "10",
                "--skip-obs",
                "dv,cone",
                "--skip-obs",
                "mass",
            ],
        ),
    ));
    assert!(err.contains("leaves no observation"), "{err}");
}

#[test]
fn bad_observation_files_name_file_line_and_key() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    setup(d);
    // 1-based line of the first occurrence of `needle` in OBS.
    let line = |needle: &str| OBS[..OBS.find(needle).unwrap()].matches('\n').count() + 1;
    let cases: Vec<(String, String)> = vec![
        (
            OBS.replace("sigma = 4.0", "sigma = -4.0"),
            format!(
                "obs.toml:{}: key `observations[2].sigma`",
                line("sigma = 4.0")
            ),
        ),
        (
            OBS.replace("max = 0.7", "max = 0.4"),
            format!(
                "obs.toml:{}: key `parameters.friction.max`",
                line("max = 0.7")
            ),
        ),
        (
            OBS.replace(
                "quantity = \"cone_angle_deg\"",
                "quantity = \"cone_angle_hst\"",
            ),
            format!(
                "obs.toml:{}: key `observations[2].quantity`: unknown quantity `cone_angle_hst`",
                line("quantity = \"cone_angle_deg\"")
            ),
        ),
        (
            OBS.replace(
                "[parameters.friction]\nprior = \"uniform\"\nmin = 0.4\nmax = 0.7\n",
                "",
            ),
            "surrogate input `friction` has no prior".into(),
        ),
        (
            OBS.replace("sd = 0.18e6", "sd = 0.18e6\nsdd = 1.0"),
            format!("line {}", line("sd = 0.18e6") + 1),
        ),
        (
            OBS.replace("value = 140.0", "value = \"high\""),
            format!("line {}", line("value = 140.0")),
        ),
        (
            OBS.replace("sd = 0.18e6\n", ""),
            "key `nuisance.volume_m3.sd`: missing".into(),
        ),
        (
            OBS.replace("path = \"model.json\"", "path = \"missing.json\""),
            "does not exist".into(),
        ),
        (
            OBS.replace("path = \"model.json\"", "path = \"runs.csv\""),
            "cannot load surrogate".into(),
        ),
        (OBS.replace("[nuisance.volume_m3]", "[nuisance.beta]\nprior = \"uniform\"\nmin = 1.0\nmax = 3.0\n\n[nuisance.volume_m3]"), "key `nuisance.beta`: the name is already".into()),
        (OBS.replace("name = \"cone\"", "name = \"\""), "key `observations[2].name`: must not be empty".into()),
        (OBS.replace("[bulk_density]\nboulder_porosity = 0.1\n", ""), "missing: the target mass".into()),
    ];
    for (i, (text, want)) in cases.iter().enumerate() {
        fs::write(d.join("obs.toml"), text).unwrap();
        let err = fails(&ejecta(
            d,
            &["invert", "--obs", "obs.toml", "--quiet", "--steps", "10"],
        ));
        assert!(
            err.contains(want.as_str()),
            "case {i}: want `{want}` in:\n{err}"
        );
    }
}

#[test]
fn shipped_dart_file_parses_and_names_the_missing_surrogate() {
    let dir = tempfile::tempdir().unwrap();
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("data/dart.toml");
    fs::copy(&src, dir.path().join("dart.toml")).unwrap();
    let err = fails(&ejecta(
        dir.path(),
        &["invert", "--obs", "dart.toml", "--quiet"],
    ));
    assert!(err.contains("surrogates/dart.json does not exist"), "{err}");
    assert!(err.contains("ejecta train"), "{err}");
}

#[test]
fn shipped_dart_inversion_runs_end_to_end() {
    // `ejecta invert --obs data/dart.toml` with the shipped surrogate (data/surrogates/dart.json,
    // trained on the coarse DART campaign), shortened: it must run and give a posterior over every
    // prior parameter, with β ≥ 1.
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("dart");
    let out_s = out.to_str().unwrap();
    ok(&ejecta(
        root,
        &[
            "invert",
            "--obs",
            "data/dart.toml",
            "--out",
            out_s,
            "--steps",
            "400",
            "--quiet",
        ],
    ));
    let summary: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let quantities = summary["quantities"].as_array().unwrap();
    let median = |name: &str| {
        quantities
            .iter()
            .find(|q| q["name"] == name)
            .and_then(|q| q["median"].as_f64())
            .unwrap_or_else(|| panic!("no median of {name}"))
    };
    for p in [
        "cohesion_pa",
        "friction",
        "porosity",
        "boulder_fraction",
        "grain_density_kgm3",
    ] {
        assert!(median(p).is_finite(), "{p}");
    }
    assert!(median("beta") >= 1.0);
    assert!(out.join("corner.png").exists());
}
