//! `ejecta campaign`: plan → run → collect on tiny shock-tube campaigns, resume after
//! `kill -9`, failed runs, SLURM job files and malformed campaign files.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use common::{ejecta, fails, ok, shock_tube_scenario};

fn campaign(runs: usize, seed: u64, design: &str) -> String {
    format!(
        r#"
base_scenario = "tube.toml"
seed = {seed}
design = "{design}"
runs = {runs}

[parameters.rho_left]
key = "initial[0].left.density_kgm3"
min = 0.5
max = 2.0

[parameters.u_left]
key = "initial[0].left.internal_energy_jkg"
min = 1.0
max = 4.0
scale = "log10-offset"
offset = 1.0

[outputs]
kinetic_energy_j = "run.last.kinetic_energy_j"
steps = "run.steps"

[run]
threads_per_run = 1
"#
    )
}

/// A temp folder with `tube.toml` and `campaign.toml`.
fn setup(particles_left: usize, runs: usize) -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("tube.toml"),
        shock_tube_scenario(particles_left),
    )
    .unwrap();
    std::fs::write(
        dir.path().join("campaign.toml"),
        campaign(runs, 11, "maximin-lhs"),
    )
    .unwrap();
    dir
}

type Rows = Vec<Vec<String>>;

/// Reads a table: header and rows.
fn read_table(path: &Path) -> (Vec<String>, Rows) {
    let mut r = csv::Reader::from_path(path).unwrap();
    let header = r.headers().unwrap().iter().map(String::from).collect();
    let rows = r
        .records()
        .map(|rec| rec.unwrap().iter().map(String::from).collect())
        .collect();
    (header, rows)
}

fn col(header: &[String], name: &str) -> usize {
    header.iter().position(|h| h == name).unwrap()
}

/// The table without the columns that legitimately differ between invocations.
fn comparable(path: &Path) -> Rows {
    let (header, rows) = read_table(path);
    let drop = col(&header, "wall_time_s");
    rows.into_iter()
        .map(|r| {
            r.into_iter()
                .enumerate()
                .filter(|(i, _)| *i != drop)
                .map(|(_, c)| c)
                .collect()
        })
        .collect()
}

fn plan_run_collect(dir: &Path, out: &str) -> PathBuf {
    ok(&ejecta(
        dir,
        &["campaign", "plan", "campaign.toml", "--out", out],
    ));
    ok(&ejecta(
        dir,
        &["campaign", "run", out, "--jobs", "2", "--quiet"],
    ));
    let table = format!("{out}/table.csv");
    ok(&ejecta(dir, &["campaign", "collect", out, "--out", &table]));
    dir.join(table)
}

#[test]
fn plan_run_collect_gives_one_ok_row_per_run() {
    let dir = setup(60, 4);
    let table = plan_run_collect(dir.path(), "c");
    let (header, rows) = read_table(&table);
    assert_eq!(
        header,
        [
            "id",
            "rho_left",
            "u_left",
            "kinetic_energy_j",
            "steps",
            "status",
            "error",
            "ejecta_version",
            "git_commit",
            "particles",
            "spacing_m",
            "seed",
            "wall_time_s"
        ]
    );
    assert_eq!(rows.len(), 4);
    let mut strata = [[false; 4]; 2];
    for (i, r) in rows.iter().enumerate() {
        assert_eq!(r[0], format!("{i:04}"));
        assert_eq!(r[5], "ok");
        assert_eq!(r[6], "");
        let rho: f64 = r[1].parse().unwrap();
        let u: f64 = r[2].parse().unwrap();
        assert!((0.5..=2.0).contains(&rho) && (1.0..=4.0).contains(&u));
        // Latin hypercube: one run per quarter of each (design-scale) range.
        strata[0][((rho - 0.5) / 1.5 * 4.0) as usize] = true;
        let t = ((u + 1.0).log10() - 2f64.log10()) / (5f64.log10() - 2f64.log10());
        strata[1][(t * 4.0) as usize] = true;
        // Outputs equal the run's own summary.
        let summary: toml::Table = toml::from_str(
            &std::fs::read_to_string(dir.path().join(format!("c/runs/{i:04}/summary.toml")))
                .unwrap(),
        )
        .unwrap();
        let ke = summary["run"]["last"]["kinetic_energy_j"]
            .as_float()
            .unwrap();
        assert_eq!(r[3].parse::<f64>().unwrap(), ke);
        assert!(ke > 0.0);
        assert_eq!(
            r[4],
            summary["run"]["steps"].as_integer().unwrap().to_string()
        );
        // The run's scenario received the parameter values.
        let sc: toml::Table = toml::from_str(
            &std::fs::read_to_string(dir.path().join(format!("c/runs/{i:04}/scenario.toml")))
                .unwrap(),
        )
        .unwrap();
        assert_eq!(
            sc["initial"][0]["left"]["density_kgm3"].as_float(),
            Some(rho)
        );
        assert_eq!(r[7], env!("CARGO_PKG_VERSION"));
        assert!(r[9].parse::<usize>().unwrap() > 60);
        // A shock tube has no target, so no spacing.
        assert_eq!(r[10], "");
        assert!(r[12].parse::<f64>().unwrap() > 0.0);
    }
    assert_eq!(strata, [[true; 4]; 2]);
    // Seeds are distinct per run.
    let seeds: std::collections::BTreeSet<_> = rows.iter().map(|r| r[11].clone()).collect();
    assert_eq!(seeds.len(), 4);
}

#[test]
fn tabulate_tables_run_folders_as_collect_does_and_names_what_is_missing() {
    let dir = setup(60, 3);
    let d = dir.path();
    let collected = plan_run_collect(d, "c");
    let (ch, crows) = read_table(&collected);
    let runs = ["c/runs/0002", "c/runs/0000", "c/runs/0001"];
    let mut args = vec!["campaign", "tabulate"];
    args.extend(runs);
    args.extend([
        "--no-impact-columns",
        "--column",
        "rho_left=settings.initial[0].left.density_kgm3",
        "--column",
        "kinetic_energy_j=run.last.kinetic_energy_j",
        "--out",
        "tab.csv",
    ]);
    ok(&ejecta(d, &args));
    let (th, trows) = read_table(&d.join("tab.csv"));
    assert_eq!(
        th[..4],
        ["id", "rho_left", "kinetic_energy_j", "status"].map(String::from)
    );
    assert_eq!(trows.len(), 3);
    // Rows in the order given, each equal to collect's row of that run (the parameter read
    // back from the run's own settings).
    for (row, run) in trows.iter().zip(runs) {
        let id = &run[run.len() - 4..];
        let c = crows.iter().find(|r| r[0] == id).unwrap();
        assert_eq!(row[0], id);
        for name in ["rho_left", "kinetic_energy_j", "git_commit", "wall_time_s"] {
            assert_eq!(row[col(&th, name)], c[col(&ch, name)], "{name} of {id}");
        }
        assert_eq!(row[col(&th, "status")], "ok");
        assert!(row[col(&th, "scenario")].ends_with("scenario.toml"));
        assert_eq!(row[col(&th, "scenario_sha256")].len(), 64);
    }
    // The table plots.
    ok(&ejecta(
        d,
        &[
            "plot",
            "runs",
            "tab.csv",
            "--x",
            "rho_left",
            "--y",
            "kinetic_energy_j",
        ],
    ));
    assert!(d.join("runs_kinetic_energy_j_vs_rho_left.png").is_file());

    // A shock tube has no impact columns; an unfinished folder has no report; the table is
    // not written in either case.
    let e = fails(&ejecta(
        d,
        &["campaign", "tabulate", "c/runs/0000", "--out", "impact.csv"],
    ));
    assert!(
        e.contains("c/runs/0000/summary.toml")
            && e.contains("target.boulder_volume_fraction")
            && e.contains("--no-impact-columns"),
        "{e}"
    );
    std::fs::create_dir_all(d.join("c/runs/unfinished")).unwrap();
    let e = fails(&ejecta(
        d,
        &[
            "campaign",
            "tabulate",
            "c/runs/0000",
            "c/runs/unfinished",
            "--no-impact-columns",
            "--column",
            "steps=run.steps",
            "--out",
            "impact.csv",
        ],
    ));
    assert!(
        e.contains("unfinished") && e.contains("has not finished"),
        "{e}"
    );
    assert!(!d.join("impact.csv").exists());
    let e = fails(&ejecta(
        d,
        &[
            "campaign",
            "tabulate",
            "c/runs/0000",
            "--column",
            "steps",
            "--out",
            "x.csv",
        ],
    ));
    assert!(e.contains("--column") && e.contains("NAME=KEY"), "{e}");
}

#[test]
fn a_campaign_killed_mid_run_resumes_to_the_uninterrupted_result() {
    let dir = setup(1000, 3);
    let reference = plan_run_collect(dir.path(), "reference");

    ok(&ejecta(
        dir.path(),
        &["campaign", "plan", "campaign.toml", "--out", "killed"],
    ));
    let mut child = Command::new(env!("CARGO_BIN_EXE_ejecta"))
        .args(["campaign", "run", "killed", "--jobs", "1", "--quiet"])
        .current_dir(dir.path())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    // Kill once run 0 has finished and run 1 has written a checkpoint but not its summary.
    let run1 = dir.path().join("killed/runs/0001");
    let start = Instant::now();
    let in_progress = loop {
        let done0 = dir.path().join("killed/runs/0000/summary.toml").exists();
        let ckpt = std::fs::read_dir(run1.join("checkpoints")).is_ok_and(|d| {
            d.flatten()
                .any(|e| e.path().extension().is_some_and(|x| x == "ckpt"))
        });
        let done1 = run1.join("summary.toml").exists();
        if done1 || start.elapsed() > Duration::from_secs(60) {
            break false;
        }
        if done0 && ckpt {
            break true;
        }
        std::thread::sleep(Duration::from_millis(1));
    };
    child.kill().unwrap();
    child.wait().unwrap();
    assert!(in_progress, "run 1 finished before it could be killed");
    assert!(!run1.join("summary.toml").exists());

    let out = ejecta(dir.path(), &["campaign", "run", "killed", "--jobs", "1"]);
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    ok(&out);
    assert!(
        stderr.contains("1 finished before, 2 finished now (1 resumed)"),
        "{stderr}"
    );
    ok(&ejecta(
        dir.path(),
        &["campaign", "collect", "killed", "--out", "killed.csv"],
    ));
    ok(&ejecta(
        dir.path(),
        &[
            "campaign",
            "collect",
            "killed",
            "--out",
            "prefixed.csv",
            "--id-prefix",
            "k-",
        ],
    ));
    let (_, prefixed) = read_table(&dir.path().join("prefixed.csv"));
    assert_eq!(prefixed[2][0], "k-0002");
    let resumed = comparable(&dir.path().join("killed.csv"));
    assert_eq!(resumed.len(), 3);
    assert_eq!(resumed, comparable(&reference));
}

#[test]
fn a_failed_run_is_recorded_not_retried_and_excluded_from_training() {
    let dir = setup(60, 5);
    let d = dir.path();
    ok(&ejecta(
        d,
        &["campaign", "plan", "campaign.toml", "--out", "c"],
    ));
    let bad = d.join("c/runs/0002/scenario.toml");
    let good = std::fs::read_to_string(&bad).unwrap();
    std::fs::write(&bad, good.replace("[run]", "[run]\nbogus_key = 1")).unwrap();
    let out = ejecta(d, &["campaign", "run", "c"]);
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    ok(&out);
    assert!(stderr.contains("run 0002 failed"), "{stderr}");
    let status = std::fs::read_to_string(d.join("c/runs/0002/status.toml")).unwrap();
    assert!(
        status.contains("status = \"failed\"") && status.contains("bogus_key"),
        "{status}"
    );

    // Not retried: the second invocation leaves it alone.
    let out = ejecta(d, &["campaign", "run", "c"]);
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(
        stderr.contains(
            "4 finished before, 0 finished now (0 resumed), 0 failed now, 1 failed before"
        ),
        "{stderr}"
    );
    ok(&ejecta(d, &["campaign", "collect", "c", "--out", "t.csv"]));
    let (header, rows) = read_table(&d.join("t.csv"));
    let (st, err, ke) = (
        col(&header, "status"),
        col(&header, "error"),
        col(&header, "kinetic_energy_j"),
    );
    assert_eq!(rows[2][st], "failed");
    assert!(rows[2][err].contains("bogus_key"), "{}", rows[2][err]);
    assert_eq!(rows[2][ke], "");
    assert_eq!(rows.iter().filter(|r| r[st] == "ok").count(), 4);

    // `ejecta train` reads the table and excludes the failed run.
    let out = ejecta(
        d,
        &[
            "train",
            "--runs",
            "t.csv",
            "--out",
            "m.json",
            "--inputs",
            "rho_left,u_left",
            "--outputs",
            "kinetic_energy_j",
            "--starts",
            "10",
        ],
    );
    let stdout = ok(&out);
    let all = format!("{stdout}{}", String::from_utf8_lossy(&out.stderr));
    assert!(
        all.contains("0002"),
        "train output does not name the failed run:\n{all}"
    );

    // --retry-failed runs it again once the scenario is fixed, from t = 0: a checkpoint the
    // failed attempt left is removed, not resumed.
    std::fs::write(&bad, good).unwrap();
    let stale = d.join("c/runs/0002/checkpoints/stale.ckpt");
    std::fs::create_dir_all(stale.parent().unwrap()).unwrap();
    std::fs::write(&stale, "left by the failed attempt").unwrap();
    ok(&ejecta(
        d,
        &["campaign", "run", "c", "--retry-failed", "--quiet"],
    ));
    assert!(!d.join("c/runs/0002/status.toml").exists());
    assert!(d.join("c/runs/0002/summary.toml").exists());
    assert!(!stale.exists());
}

#[test]
fn slurm_job_array_lists_only_pending_runs() {
    let dir = setup(60, 5);
    let d = dir.path();
    ok(&ejecta(
        d,
        &["campaign", "plan", "campaign.toml", "--out", "c"],
    ));
    for i in ["1", "2"] {
        ok(&ejecta(d, &["campaign", "run-one", "c", "--index", i]));
    }
    ok(&ejecta(
        d,
        &[
            "campaign",
            "slurm",
            "c",
            "--partition",
            "debug",
            "--time",
            "0:10:00",
        ],
    ));
    let job = std::fs::read_to_string(d.join("c/submit.sbatch")).unwrap();
    assert!(job.contains("#SBATCH --array=0,3-4\n"), "{job}");
    assert!(job.contains("#SBATCH --cpus-per-task=1\n"), "{job}");
    assert!(job.contains("#SBATCH --partition=debug\n"), "{job}");
    let exe = Path::new(env!("CARGO_BIN_EXE_ejecta"))
        .canonicalize()
        .unwrap();
    assert!(
        job.contains(&format!(
            "'{}' campaign run-one '{}' --index \"$SLURM_ARRAY_TASK_ID\"",
            exe.display(),
            d.join("c").canonicalize().unwrap().display()
        )),
        "{job}"
    );
    // Without sbatch on PATH, --submit fails clearly.
    let out = Command::new(env!("CARGO_BIN_EXE_ejecta"))
        .args(["campaign", "slurm", "c", "--submit"])
        .current_dir(d)
        .env("PATH", "")
        .output()
        .unwrap();
    let stderr = fails(&out);
    assert!(stderr.contains("`sbatch` is not on PATH"), "{stderr}");
    fails(&ejecta(d, &["campaign", "run-one", "c", "--index", "5"]));
}

#[test]
fn malformed_campaign_files_give_clear_errors() {
    let dir = setup(60, 4);
    let d = dir.path();
    let good = campaign(4, 11, "maximin-lhs");
    let cases: [(String, &[&str]); 10] = [
        (
            good.replace("seed = 11", "seed = 11\nrunz = 3"),
            &["bad.toml", "line 4", "runz"],
        ),
        (
            campaign(4, 11, "grid"),
            &["bad.toml:4: key `design`", "unknown design `grid`"],
        ),
        (
            good.replace("max = 2.0", "max = 0.5"),
            &[
                "bad.toml:10: key `parameters.rho_left.max`",
                "greater than min",
            ],
        ),
        (
            good.replace("left.density_kgm3", "left.densty_kgm3"),
            &[
                "bad.toml:8: key `parameters.rho_left.key`",
                "`initial[0].left` has no key `densty_kgm3`",
            ],
        ),
        (
            good.replace("[outputs]", "[outputz]"),
            &["bad.toml", "outputz"],
        ),
        (good.replace("tube.toml", "missing.toml"), &["missing.toml"]),
        // An integer key of the scenario cannot take the design's real values.
        (
            good.replace(
                "initial[0].left.internal_energy_jkg",
                "initial[0].particles_left",
            ),
            &[
                "bad.toml:13: key `parameters.u_left.key`",
                "`initial[0].particles_left`",
                "reads it as an integer",
            ],
        ),
        // Output key paths into the conservation diagnostics and the settings are known before
        // any run.
        (
            good.replace(
                "\"run.last.kinetic_energy_j\"",
                "\"run.last.kinetic_energy\"",
            ),
            &[
                "bad.toml:20: key `outputs.kinetic_energy_j`",
                "`run.last` has no key `kinetic_energy`",
            ],
        ),
        (
            good.replace("\"run.last.kinetic_energy_j\"", "\"run.last\""),
            &["bad.toml:20: key `outputs.kinetic_energy_j`", "a table"],
        ),
        (
            good.replace("\"run.steps\"", "\"settings.run.end_tim_s\""),
            &["bad.toml:21: key `outputs.steps`", "no key `end_tim_s`"],
        ),
    ];
    for (text, wants) in cases {
        std::fs::write(d.join("bad.toml"), &text).unwrap();
        let stderr = fails(&ejecta(d, &["campaign", "plan", "bad.toml", "--out", "x"]));
        for w in wants {
            assert!(stderr.contains(w), "want `{w}` in:\n{stderr}");
        }
    }
    assert!(!d.join("x/design.csv").exists());

    // A different design into an existing plan is refused.
    ok(&ejecta(
        d,
        &["campaign", "plan", "campaign.toml", "--out", "p"],
    ));
    std::fs::write(d.join("other.toml"), campaign(4, 12, "sobol")).unwrap();
    let stderr = fails(&ejecta(
        d,
        &["campaign", "plan", "other.toml", "--out", "p"],
    ));
    assert!(
        stderr.contains("already exists with different contents"),
        "{stderr}"
    );
    ok(&ejecta(
        d,
        &["campaign", "plan", "campaign.toml", "--out", "p"],
    ));
}

#[test]
fn a_corrupt_summary_is_a_failed_run_naming_the_file() {
    let dir = setup(60, 3);
    let d = dir.path();
    let reference = plan_run_collect(d, "c");
    std::fs::write(d.join("c/runs/0001/summary.toml"), "[run\nsteps = ").unwrap();
    std::fs::write(d.join("c/runs/0002/summary.toml"), "x = 1\n").unwrap();
    let out = ejecta(d, &["campaign", "collect", "c", "--out", "t.csv"]);
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    ok(&out);
    assert!(stderr.contains("(1 ok, 2 failed, 0 pending)"), "{stderr}");
    let (header, rows) = read_table(&d.join("t.csv"));
    let (st, err) = (col(&header, "status"), col(&header, "error"));
    assert_eq!(rows[0][st], "ok");
    for (i, why) in [(1, "TOML parse error"), (2, "not a run report")] {
        assert_eq!(rows[i][st], "failed");
        let e = &rows[i][err];
        assert!(
            e.contains(&format!("corrupt c/runs/000{i}/summary.toml: ")) && e.contains(why),
            "{e}"
        );
        assert!(!e.contains('\n'), "{e}");
    }

    // Not rerun unless asked; a rerun keeps the bad file aside and gives the original results.
    let out = ejecta(d, &["campaign", "run", "c"]);
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(
        stderr.contains(
            "1 finished before, 0 finished now (0 resumed), 0 failed now, 2 failed before"
        ),
        "{stderr}"
    );
    ok(&ejecta(
        d,
        &["campaign", "run", "c", "--retry-failed", "--quiet"],
    ));
    assert_eq!(
        std::fs::read_to_string(d.join("c/runs/0002/summary.toml.corrupt")).unwrap(),
        "x = 1\n"
    );
    ok(&ejecta(d, &["campaign", "collect", "c", "--out", "t.csv"]));
    assert_eq!(comparable(&d.join("t.csv")), comparable(&reference));
}

#[test]
fn an_output_key_missing_from_the_summary_stops_the_campaign_at_its_first_run() {
    let dir = setup(60, 4);
    let d = dir.path();
    let text = campaign(4, 11, "maximin-lhs").replace("\"run.steps\"", "\"run.stepz\"");
    std::fs::write(d.join("typo.toml"), text).unwrap();
    // `run.steps` is not known before a run has finished, so the plan accepts it. The error
    // names the campaign folder's copy (one comment line longer), the one the runs read.
    ok(&ejecta(d, &["campaign", "plan", "typo.toml", "--out", "c"]));
    let stderr = fails(&ejecta(
        d,
        &["campaign", "run", "c", "--jobs", "1", "--quiet"],
    ));
    assert!(
        stderr.contains("key path `run.stepz`")
            && stderr.contains("output `steps`")
            && stderr.contains("c/campaign.toml:22")
            && stderr.contains("`run` has no key `stepz`")
            && stderr.contains("the run finished and is kept"),
        "{stderr}"
    );
    let finished = (0..4)
        .filter(|i| d.join(format!("c/runs/000{i}/summary.toml")).exists())
        .count();
    assert_eq!(finished, 1, "the campaign went on after the first run");

    // Fixed in the campaign folder's copy, the campaign carries on and collects.
    let copy = d.join("c/campaign.toml");
    let fixed = std::fs::read_to_string(&copy)
        .unwrap()
        .replace("run.stepz", "run.steps");
    std::fs::write(&copy, fixed).unwrap();
    ok(&ejecta(d, &["campaign", "run", "c", "--quiet"]));
    ok(&ejecta(d, &["campaign", "collect", "c", "--out", "t.csv"]));
    let (header, rows) = read_table(&d.join("t.csv"));
    assert!(rows.iter().all(|r| r[col(&header, "status")] == "ok"));
}

#[test]
fn real_keys_written_as_integers_are_parameters_and_settings_are_outputs() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // `density_kgm3 = 1` is an integer literal for a real quantity: a valid parameter key.
    let tube = shock_tube_scenario(60).replace("density_kgm3 = 1.0", "density_kgm3 = 1");
    assert!(tube.contains("density_kgm3 = 1,"));
    std::fs::write(d.join("tube.toml"), tube).unwrap();
    let text = campaign(2, 3, "sobol").replace(
        "steps = \"run.steps\"",
        "steps = \"run.steps\"\nend_time_s = \"settings.run.end_time_s\"",
    );
    std::fs::write(d.join("campaign.toml"), text).unwrap();
    let table = plan_run_collect(d, "c");
    let (header, rows) = read_table(&table);
    let rho = col(&header, "rho_left");
    for r in &rows {
        assert_eq!(r[col(&header, "status")], "ok");
        assert_eq!(r[col(&header, "end_time_s")], "0.1");
        assert!((0.5..=2.0).contains(&r[rho].parse::<f64>().unwrap()));
    }
}
