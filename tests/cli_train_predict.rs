//! End-to-end tests of `ejecta train` and `ejecta predict` on a synthetic table made here.

mod common;

use std::fs;
use std::path::Path;

use common::{dart_like_table, ejecta, fails, ok};

fn train_in(dir: &Path, table: &str, extra: &[&str]) -> std::process::Output {
    fs::write(dir.join("runs.csv"), table).unwrap();
    let mut args = vec![
        "train",
        "--runs",
        "runs.csv",
        "--out",
        "model.json",
        "--starts",
        "10",
    ];
    args.extend_from_slice(extra);
    ejecta(dir, &args)
}

#[test]
fn train_writes_model_loo_table_and_figure_and_predict_matches_library() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let out = ok(&train_in(d, &dart_like_table(40, 7), &[]));
    for word in [
        "[beta]",
        "[cone_angle_deg]",
        "[ejecta_mass_kg]",
        "lengthscales",
        "Q²",
        "coverage",
    ] {
        assert!(out.contains(word), "report lacks {word}:\n{out}");
    }
    assert!(out.contains("40 used, 0 failed"), "{out}");
    let loo = fs::read_to_string(d.join("model.loo.csv")).unwrap();
    assert_eq!(loo.lines().filter(|l| l.starts_with("beta,")).count(), 40);
    let png = fs::read(d.join("model.loo.png")).unwrap();
    assert_eq!(&png[1..4], b"PNG");

    // predict --points: same numbers as the library on the saved model.
    fs::write(
        d.join("points.csv"),
        "friction,cohesion_pa,porosity,boulder_fraction,grain_density_kgm3\n0.5,10,0.4,0.1,3300\n0.6,200,0.5,0.3,3400\n",
    )
    .unwrap();
    ok(&ejecta(
        d,
        &[
            "predict",
            "--model",
            "model.json",
            "--points",
            "points.csv",
            "--out",
            "pred.csv",
        ],
    ));
    let pred = fs::read_to_string(d.join("pred.csv")).unwrap();
    let mut lines = pred.lines().filter(|l| !l.starts_with('#'));
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(header[0], "cohesion_pa");
    assert_eq!(&header[5..7], &["beta_mean", "beta_sd"]);
    let model = surrogates::Surrogate::load(&d.join("model.json")).unwrap();
    for (line, x) in lines.zip([
        [10.0, 0.5, 0.4, 0.1, 3300.0],
        [200.0, 0.6, 0.5, 0.3, 3400.0],
    ]) {
        let vals: Vec<f64> = line.split(',').map(|v| v.parse().unwrap()).collect();
        let lib = model.predict(&x).unwrap();
        for (k, p) in lib.iter().enumerate() {
            assert_eq!(vals[5 + 2 * k].to_bits(), p.mean.to_bits());
            assert_eq!(
                vals[6 + 2 * k].to_bits(),
                p.variance.max(0.0).sqrt().to_bits()
            );
        }
        // And the surrogate is accurate on this smooth function.
        let truth = common::outputs(&x);
        assert!(
            (lib[0].mean - truth[0]).abs() < 0.1 * truth[0],
            "beta {} vs {}",
            lib[0].mean,
            truth[0]
        );
    }

    // predict --at prints one row.
    let row = ok(&ejecta(
        d,
        &[
            "predict",
            "--model",
            "model.json",
            "--at",
            "cohesion_pa=10,friction=0.5,porosity=0.4,boulder_fraction=0.1,grain_density_kgm3=3300",
        ],
    ));
    let second: Vec<&str> = pred
        .lines()
        .filter(|l| !l.starts_with('#'))
        .nth(1)
        .unwrap()
        .split(',')
        .collect();
    let at: Vec<&str> = row.lines().nth(1).unwrap().split(',').collect();
    assert_eq!(&at[5..], &second[5..]);
    // Bad requests: each fails cleanly with a message saying why.
    let cases: [(&[&str], &str); 4] = [
        (
            &["predict", "--model", "model.json", "--at", "cohesion_pa=10"],
            "missing input",
        ),
        (
            &[
                "predict",
                "--model",
                "model.json",
                "--points",
                "points.csv",
                "--out",
                "points.csv",
            ],
            "is also an input",
        ),
        (
            &["train", "--runs", "runs.csv", "--out", "runs.csv"],
            "is also an input",
        ),
        (
            &[
                "train",
                "--runs",
                "runs.csv",
                "--out",
                "m2.json",
                "--transform",
                "beta=log",
                "--transform",
                "beta=identity",
            ],
            "given twice",
        ),
    ];
    for (args, want) in cases {
        let err = fails(&ejecta(d, args));
        assert!(err.contains(want), "{args:?}: want `{want}` in:\n{err}");
    }
    assert!(!d.join("m2.json").exists());
}

#[test]
fn a_zero_output_needs_the_shifted_log_and_trains_with_it() {
    // A coarse run that ejects no particle has M_ej = 0: outside ln y, inside ln(y + c).
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let table = dart_like_table(30, 5);
    let mut lines: Vec<String> = table.lines().map(String::from).collect();
    let mass = lines[0]
        .split(',')
        .position(|c| c == "ejecta_mass_kg")
        .unwrap();
    let mut cells: Vec<&str> = lines[1].split(',').collect();
    cells[mass] = "0";
    lines[1] = cells.join(",");
    let table = lines.join("\n") + "\n";
    let err = fails(&train_in(d, &table, &[]));
    assert!(
        err.contains("ejecta_mass_kg") && err.contains("y > 0"),
        "{err}"
    );
    ok(&train_in(
        d,
        &table,
        &["--transform", "ejecta_mass_kg=log:1e5"],
    ));
    let model = fs::read_to_string(d.join("model.json")).unwrap();
    assert!(model.contains("log_shift"), "transform not recorded");
    let out = ok(&ejecta(
        d,
        &[
            "predict",
            "--model",
            "model.json",
            "--at",
            "cohesion_pa=10,friction=0.55,porosity=0.45,boulder_fraction=0.2,grain_density_kgm3=3300",
        ],
    ));
    assert!(out.contains("ejecta_mass_kg"), "{out}");
    let err = fails(&train_in(
        d,
        &table,
        &["--transform", "ejecta_mass_kg=log:abc"],
    ));
    assert!(err.contains("finite number"), "{err}");
}

#[test]
fn failed_runs_are_reported_and_excluded() {
    let dir = tempfile::tempdir().unwrap();
    let mut table = dart_like_table(30, 3);
    table = table.replacen(",ok\n", ",failed\n", 1);
    let out = ok(&train_in(dir.path(), &table, &[]));
    assert!(out.contains("29 used, 1 failed"), "{out}");
    assert!(out.contains("run000"), "{out}");
}

#[test]
fn bad_tables_fail_cleanly_naming_row_and_column() {
    let good = dart_like_table(20, 5);
    let mut rows: Vec<String> = good.lines().map(String::from).collect();
    let cases: Vec<(String, Vec<&str>, &str)> = vec![
        // malformed: a ragged row
        (
            {
                let mut r = rows.clone();
                r[3] = "run002,1,2".into();
                r.join("\n")
            },
            vec![],
            "row",
        ),
        // unknown column
        (
            good.clone(),
            vec!["--inputs", "cohesion_pa,friction,nope"],
            "nope",
        ),
        // NaN input
        (
            {
                let mut r = rows.clone();
                let f: Vec<&str> = r[5].split(',').collect();
                r[5] = format!("{},NaN,{}", f[0], f[2..].join(","));
                r.join("\n")
            },
            vec![],
            "cohesion_pa",
        ),
        // negative value under the default log10(x + 1) transform of cohesion
        (
            {
                let mut r = rows.clone();
                let f: Vec<&str> = r[2].split(',').collect();
                r[2] = format!("{},-5,{}", f[0], f[2..].join(","));
                r.join("\n")
            },
            vec![],
            "cohesion_pa",
        ),
        // too few rows for 5 inputs
        (rows[..6].join("\n"), vec![], "at least 7"),
    ];
    // constant input column
    for r in rows.iter_mut().skip(1) {
        let mut f: Vec<String> = r.split(',').map(String::from).collect();
        f[2] = "0.55".into();
        *r = f.join(",");
    }
    let mut cases = cases;
    cases.push((rows.join("\n"), vec![], "friction"));
    for (i, (table, extra, word)) in cases.iter().enumerate() {
        let dir = tempfile::tempdir().unwrap();
        let err = fails(&train_in(dir.path(), table, extra));
        assert!(err.contains(word), "case {i}: error lacks `{word}`:\n{err}");
        assert!(
            !dir.path().join("model.json").exists(),
            "case {i}: wrote a model"
        );
    }
}
