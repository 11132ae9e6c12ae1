//! End-to-end behaviour of `ejecta simulate`: files written, bit-identical resume, thread-count
//! independence, clear failures.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use common::{in_pool, last_snapshot, opts};
use ejecta::sph::io::checkpoint;
use ejecta::sph::run::run;

/// A small 3D blast (1 000 particles, ~60 steps) exercising every part of the step.
const BLAST: &str = r#"
[run]
dimension = 3
end_time_s = 0.08

[sph]
target_neighbours = 50

[output]
format = "csv"
interval_s = 0.02
log_every_steps = 5
checkpoint_every_steps = 10
checkpoints_kept = 100
viscous_heating = true

[materials.gas]
library = "ideal-gas-monatomic"
viscosity = { alpha = 1.0, beta = 2.0, balsara = true }

[[initial]]
type = "blast"
material = "gas"
region = { shape = "box", min_m = [-0.5, -0.5, -0.5], max_m = [0.5, 0.5, 0.5] }
spacing_m = 0.1
density_kgm3 = 1.0
background_energy_jkg = 1e-3
blast_energy_j = 1.0
deposit_radius_m = 0.3
"#;

fn write_scenario(dir: &Path, text: &str) -> PathBuf {
    let p = dir.join("scenario.toml");
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn resumed_run_equals_uninterrupted_run_bit_for_bit() {
    let tmp = tempfile::tempdir().unwrap();
    let scenario = write_scenario(tmp.path(), BLAST);
    let full = tmp.path().join("full");
    let report = in_pool(2, || run(&scenario, &opts(&full, false))).unwrap();
    assert!(report.steps > 30, "{} steps", report.steps);
    let checkpoints = checkpoint::list(&full.join("checkpoints")).unwrap();
    assert!(checkpoints.len() >= 4);

    // "Interrupt" after step 20: only that checkpoint and the snapshots before it exist.
    let resumed = tmp.path().join("resumed");
    std::fs::create_dir_all(resumed.join("checkpoints")).unwrap();
    let ck20 = checkpoint::path_for(&full.join("checkpoints"), 20);
    std::fs::copy(
        &ck20,
        checkpoint::path_for(&resumed.join("checkpoints"), 20),
    )
    .unwrap();
    let r2 = in_pool(2, || run(&scenario, &opts(&resumed, true))).unwrap();
    assert_eq!(r2.resumed_from_step, Some(20));
    assert_eq!(r2.steps, report.steps);

    let (name_a, a) = last_snapshot(&full);
    let (name_b, b) = last_snapshot(&resumed);
    assert_eq!(name_a.file_name(), name_b.file_name());
    assert!(a == b, "final snapshots differ");
    // The log rows after step 20 are identical too.
    let log_a = std::fs::read_to_string(full.join("log.csv")).unwrap();
    let log_b = std::fs::read_to_string(resumed.join("log.csv")).unwrap();
    let after = |log: &str| -> Vec<String> {
        log.lines()
            .filter(|l| l.split(',').next().and_then(|s| s.parse::<u64>().ok()) > Some(20))
            .map(str::to_string)
            .collect()
    };
    assert!(!after(&log_a).is_empty());
    assert_eq!(after(&log_a), after(&log_b));
    // The energy budget (docs/sph.md): the viscous heating in the log's last column grows
    // from 0 and stays below the blast's 1 J, and each snapshot carries the per-particle field.
    let heat: Vec<f64> = log_a
        .lines()
        .skip(1)
        .map(|l| l.rsplit(',').next().unwrap().parse().unwrap())
        .collect();
    assert_eq!(heat[0], 0.0);
    assert!(heat.windows(2).all(|w| w[1] >= w[0]), "{heat:?}");
    let last = *heat.last().unwrap();
    assert!(last > 1e-3 && last < 1.0, "viscous heating {last} J");
    assert!(std::str::from_utf8(&a).unwrap().contains("viscous_heating"));
    // And the final checkpoints (the complete state) match byte for byte.
    let last_a = std::fs::read(&checkpoint::list(&full.join("checkpoints")).unwrap()[0]).unwrap();
    let last_b =
        std::fs::read(&checkpoint::list(&resumed.join("checkpoints")).unwrap()[0]).unwrap();
    assert!(last_a == last_b, "final checkpoints differ");

    // The resumed summary reports the run's true t = 0 state, not the step-20 checkpoint's
    // (the blast starts at rest: all energy internal, none kinetic).
    assert_eq!(r2.initial, report.initial);
    assert_eq!(report.initial.kinetic_energy_j, 0.0);
    let summary_a = summary(&full);
    let summary_b = summary(&resumed);
    assert_eq!(summary_a["run"]["initial"], summary_b["run"]["initial"]);
    assert_eq!(summary_a["run"]["last"], summary_b["run"]["last"]);

    // Resuming a finished run runs nothing and leaves its summary as it was.
    let before = std::fs::read(full.join("summary.toml")).unwrap();
    let again = run(&scenario, &opts(&full, true)).unwrap();
    assert!(again.already_finished);
    assert_eq!((again.steps, again.time_s), (report.steps, report.time_s));
    assert_eq!(again.initial, report.initial);
    assert_eq!(again.last, report.last);
    assert!(std::fs::read(full.join("summary.toml")).unwrap() == before);
    // With the summary lost after the final checkpoint, resuming writes it again, correctly.
    std::fs::remove_file(full.join("summary.toml")).unwrap();
    let rewritten = run(&scenario, &opts(&full, true)).unwrap();
    assert!(!rewritten.already_finished);
    let s = summary(&full);
    assert_eq!(s["run"]["initial"], summary_a["run"]["initial"]);
    assert_eq!(s["run"]["steps"], summary_a["run"]["steps"]);
}

fn summary(out: &Path) -> toml::Table {
    toml::from_str(&std::fs::read_to_string(out.join("summary.toml")).unwrap()).unwrap()
}

/// Runs the binary on `scenario` into `out` with `extra` flags; returns (success, stderr).
fn simulate(scenario: &Path, out: &Path, extra: &[&str]) -> (bool, String) {
    let output = Command::new(env!("CARGO_BIN_EXE_ejecta"))
        .args([
            "simulate",
            scenario.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--quiet",
        ])
        .args(extra)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr).into_owned();
    assert!(!stderr.contains("panicked"), "{stderr}");
    (output.status.success(), stderr)
}

#[test]
fn a_folder_with_a_previous_run_is_refused_unless_forced_or_resumed() {
    let tmp = tempfile::tempdir().unwrap();
    // Few, quick steps: 0.02 s of the blast, snapshots every 0.01 s (00000…00002).
    let short = BLAST
        .replace("end_time_s = 0.08", "end_time_s = 0.02")
        .replace("interval_s = 0.02", "interval_s = 0.01");
    let scenario = write_scenario(tmp.path(), &short);
    let out = tmp.path().join("out");
    let (ok, err) = simulate(&scenario, &out, &[]);
    assert!(ok, "{err}");
    // A previous, longer run left a later snapshot and checkpoint; the user left notes.
    std::fs::write(out.join("snapshots/00009.csv"), "stale").unwrap();
    std::fs::write(out.join("checkpoints/0000009999.ckpt"), "stale").unwrap();
    std::fs::write(out.join("notes.txt"), "mine").unwrap();
    std::fs::write(out.join("snapshots/plot.png"), "mine").unwrap();

    let (ok, err) = simulate(&scenario, &out, &[]);
    assert!(!ok);
    assert!(
        err.contains("previous run") && err.contains("--force") && err.contains("--resume"),
        "{err}"
    );
    assert!(out.join("snapshots/00009.csv").exists());

    // A scenario error is reported before anything is deleted.
    let bad = tmp.path().join("bad.toml");
    std::fs::write(&bad, short.replace("spacing_m", "spacing")).unwrap();
    let (ok, err) = simulate(&bad, &out, &["--force"]);
    assert!(!ok && err.contains("spacing"), "{err}");
    assert!(out.join("snapshots/00009.csv").exists());

    let (ok, err) = simulate(&scenario, &out, &["--force", "--resume"]);
    assert!(!ok && err.contains("--force"), "{err}");

    let (ok, err) = simulate(&scenario, &out, &["--force"]);
    assert!(ok, "{err}");
    assert!(!out.join("snapshots/00009.csv").exists());
    assert!(!out.join("checkpoints/0000009999.ckpt").exists());
    assert!(out.join("snapshots/00002.csv").exists());
    assert!(out.join("summary.toml").exists());
    assert_eq!(std::fs::read(out.join("notes.txt")).unwrap(), b"mine");
    assert_eq!(
        std::fs::read(out.join("snapshots/plot.png")).unwrap(),
        b"mine"
    );

    // --resume of the finished run says so and rewrites nothing.
    let before = std::fs::read(out.join("summary.toml")).unwrap();
    let output = Command::new(env!("CARGO_BIN_EXE_ejecta"))
        .args(["simulate", scenario.to_str().unwrap(), "--out"])
        .arg(&out)
        .arg("--resume")
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&output.stderr);
    assert!(
        output.status.success() && err.contains("already finished"),
        "{err}"
    );
    assert!(std::fs::read(out.join("summary.toml")).unwrap() == before);
}

#[test]
fn scenario_limits_name_their_keys() {
    use ejecta::sph::scenario::Scenario;
    let parse = |text: &str| Scenario::from_toml(text, Path::new("s.toml"));
    assert!(parse(BLAST).is_ok());
    // 0.08 s / 1e-7 s = 800 000 intervals, 800 001 snapshots.
    let e = parse(&BLAST.replace("interval_s = 0.02", "interval_s = 1e-7"))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("output.interval_s") && e.contains("800001") && e.contains("100000"),
        "{e}"
    );
    // 0.08 / 8e-7 = 100 000 intervals are 100 001 snapshots (t = 0 included): one too many.
    assert!(parse(&BLAST.replace("interval_s = 0.02", "interval_s = 8.0e-7")).is_err());
    assert!(parse(&BLAST.replace("interval_s = 0.02", "interval_s = 8.1e-7")).is_ok());
    let e = parse(&BLAST.replace(
        "[sph]",
        "[time_step]\ndt_min_s = 1e-3\ndt_max_s = 1e-4\n\n[sph]",
    ))
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("time_step.dt_min_s") && e.contains("time_step.dt_max_s"),
        "{e}"
    );
    assert!(
        parse(&BLAST.replace(
            "[sph]",
            "[time_step]\ndt_min_s = 1e-4\ndt_max_s = 1e-4\n\n[sph]"
        ))
        .is_ok()
    );
    // hdf5 snapshots: accepted with the feature, a clear error naming the key without it.
    let h5 = parse(&BLAST.replace("format = \"csv\"", "format = \"hdf5\""));
    if cfg!(feature = "hdf5") {
        assert!(h5.is_ok());
    } else {
        let e = h5.unwrap_err().to_string();
        assert!(
            e.contains("output.format") && e.contains("--features hdf5"),
            "{e}"
        );
        let e = "hdf5"
            .parse::<ejecta::sph::scenario::SnapshotFormat>()
            .unwrap_err();
        assert!(e.contains("--features hdf5"), "{e}");
    }
}

#[cfg(feature = "hdf5")]
#[test]
fn hdf5_snapshots_hold_the_same_state_as_csv() {
    use ejecta::sph::io::h5part;
    let tmp = tempfile::tempdir().unwrap();
    let short = BLAST.replace("end_time_s = 0.08", "end_time_s = 0.02");
    let scenario = write_scenario(tmp.path(), &short);
    let csv_out = tmp.path().join("csv");
    let h5_out = tmp.path().join("h5");
    run(&scenario, &opts(&csv_out, false)).unwrap();
    let mut o = opts(&h5_out, false);
    o.format = Some(ejecta::sph::scenario::SnapshotFormat::Hdf5);
    run(&scenario, &o).unwrap();
    let steps = h5part::read(&h5_out.join("snapshots/00001.h5part")).unwrap();
    assert_eq!(steps.len(), 1);
    let step = &steps[0];
    assert_eq!((step.index, step.time_s), (1, 0.02));
    assert_eq!(step.material_names, ["gas"]);
    let p = &step.particles;
    assert_eq!(p.len(), 1000);
    // The csv text of the read-back particles equals the csv snapshot byte for byte.
    let csv = std::fs::read_to_string(csv_out.join("snapshots/00001.csv")).unwrap();
    assert_eq!(ejecta::sph::io::csv::render(p, &["gas"]), csv);
}

#[test]
fn one_and_two_threads_give_identical_results() {
    let tmp = tempfile::tempdir().unwrap();
    let scenario = write_scenario(tmp.path(), BLAST);
    let one = tmp.path().join("one");
    let two = tmp.path().join("two");
    in_pool(1, || run(&scenario, &opts(&one, false))).unwrap();
    in_pool(2, || run(&scenario, &opts(&two, false))).unwrap();
    assert!(last_snapshot(&one).1 == last_snapshot(&two).1);
    assert_eq!(
        std::fs::read(one.join("log.csv")).unwrap(),
        std::fs::read(two.join("log.csv")).unwrap()
    );
}

#[test]
fn resume_refuses_a_different_scenario() {
    let tmp = tempfile::tempdir().unwrap();
    let scenario = write_scenario(tmp.path(), BLAST);
    let out = tmp.path().join("out");
    run(&scenario, &opts(&out, false)).unwrap();
    let other = write_scenario(
        tmp.path(),
        &BLAST.replace("blast_energy_j = 1.0", "blast_energy_j = 2.0"),
    );
    let e = run(&other, &opts(&out, true)).unwrap_err().to_string();
    assert!(e.contains("SHA-256") && e.contains("scenario.toml"), "{e}");
}

#[test]
fn collapsing_time_step_names_step_time_particle_and_writes_a_snapshot() {
    let tmp = tempfile::tempdir().unwrap();
    let text = BLAST.replace("[sph]", "[time_step]\ndt_min_s = 1.0\n\n[sph]");
    let scenario = write_scenario(tmp.path(), &text);
    let out = tmp.path().join("out");
    let e = run(&scenario, &opts(&out, false)).unwrap_err().to_string();
    assert!(
        e.contains("step 0") && e.contains("t = 0e0 s") && e.contains("particle"),
        "{e}"
    );
    assert!(e.contains("collapsed") && e.contains("00001.csv"), "{e}");
    assert!(out.join("snapshots/00001.csv").exists());
}

/// Two 1D gas slabs meeting at ±3 m/s (Mach ≈ 3.6): the shocked gas heats, and the Courant
/// step falls from 2.9e-4 s at the start to 1.9e-4 s (measured).
const COLLIDING_SLABS: &str = r#"
[run]
dimension = 1
end_time_s = 0.2

[sph]
density = "continuity"
target_neighbours = 8

[time_step]
dt_min_s = 2.5e-4

[output]
format = "csv"
interval_s = 0.1

[materials.gas]
eos = { type = "ideal-gas", gamma = 1.4 }

[[initial]]
type = "lattice"
material = "gas"
region = { shape = "box", min_m = [-1.0, 0.0, 0.0], max_m = [0.0, 0.0, 0.0] }
spacing_m = 0.01
density_kgm3 = 1.0
internal_energy_jkg = 1.0
velocity_ms = [3.0, 0.0, 0.0]

[[initial]]
type = "lattice"
material = "gas"
region = { shape = "box", min_m = [0.005, 0.0, 0.0], max_m = [1.0, 0.0, 0.0] }
spacing_m = 0.01
density_kgm3 = 1.0
internal_energy_jkg = 1.0
velocity_ms = [-3.0, 0.0, 0.0]
"#;

#[test]
fn time_step_collapsing_mid_run_names_that_step_and_writes_its_state() {
    // The 2.5e-4 s floor passes at the start and is crossed once the shock has formed.
    let tmp = tempfile::tempdir().unwrap();
    let scenario = write_scenario(tmp.path(), COLLIDING_SLABS);
    let out = tmp.path().join("out");
    let e = run(&scenario, &opts(&out, false)).unwrap_err().to_string();
    let step: u64 = e
        .split("step ")
        .nth(1)
        .and_then(|s| s.split(|c: char| !c.is_ascii_digit()).next())
        .and_then(|s| s.parse().ok())
        .unwrap_or_else(|| panic!("no step in: {e}"));
    assert!(step > 0, "{e}");
    assert!(e.contains("collapsed") && e.contains("particle"), "{e}");
    let (path, state) = last_snapshot(&out);
    assert!(
        e.contains(path.file_name().unwrap().to_str().unwrap()),
        "{e}"
    );
    // The snapshot holds the state at the failing step, not the initial one.
    assert_ne!(
        std::fs::read(out.join("snapshots/00000.csv")).unwrap(),
        state
    );
}

#[test]
fn cli_writes_documented_outputs() {
    let tmp = tempfile::tempdir().unwrap();
    let scenario = write_scenario(tmp.path(), BLAST);
    let out = tmp.path().join("cli");
    let status = Command::new(env!("CARGO_BIN_EXE_ejecta"))
        .args([
            "simulate",
            scenario.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
        .args(["--threads", "2", "--format", "vtu", "--quiet"])
        .status()
        .unwrap();
    assert!(status.success());
    for f in [
        "log.csv",
        "summary.toml",
        "snapshots/00000.vtu",
        "snapshots/00004.vtu",
    ] {
        assert!(out.join(f).exists(), "{f} missing");
    }
    let summary: toml::Value =
        toml::from_str(&std::fs::read_to_string(out.join("summary.toml")).unwrap()).unwrap();
    assert_eq!(summary["provenance"]["threads"].as_integer(), Some(2));
    assert_eq!(
        summary["provenance"]["scenario_sha256"]
            .as_str()
            .map(str::len),
        Some(64)
    );
    assert_eq!(summary["run"]["time_s"].as_float(), Some(0.08));

    let bad = write_scenario(tmp.path(), &BLAST.replace("spacing_m", "spacing"));
    let output = Command::new(env!("CARGO_BIN_EXE_ejecta"))
        .args([
            "simulate",
            bad.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--quiet",
        ])
        .output()
        .unwrap();
    assert!(!output.status.success());
    let err = String::from_utf8_lossy(&output.stderr);
    assert!(
        err.contains("scenario.toml") && err.contains("spacing"),
        "{err}"
    );
}

/// The shipped hydrodynamics examples: file stem, documented end time (s), particle count.
const HYDRO_EXAMPLES: [(&str, f64, usize); 2] = [("sod", 0.2, 900), ("sedov", 0.1, 16_135)];

#[test]
fn shipped_examples_parse_and_build() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    for (name, _, particles) in HYDRO_EXAMPLES {
        let path = root.join("examples").join(format!("{name}.toml"));
        let s = ejecta::sph::scenario::Scenario::load(&path).unwrap();
        let setup = s.build(&path, path.parent().unwrap()).unwrap();
        assert_eq!(setup.particles.len(), particles, "{name}");
        assert_eq!(
            s.output.format,
            ejecta::sph::scenario::SnapshotFormat::Csv,
            "{name}"
        );
    }
}

#[test]
fn shipped_sod_and_sedov_examples_run_to_their_end_time_and_write_csv() {
    // As documented: `ejecta simulate examples/sod.toml --out DIR --format csv` ends at t = 0.2
    // with a csv snapshot of every particle (sedov: t = 0.1).
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let tmp = tempfile::tempdir().unwrap();
    for (name, end, particles) in HYDRO_EXAMPLES {
        let out = tmp.path().join(name);
        let status = Command::new(env!("CARGO_BIN_EXE_ejecta"))
            .args(["simulate"])
            .arg(root.join("examples").join(format!("{name}.toml")))
            .arg("--out")
            .arg(&out)
            .args(["--format", "csv", "--quiet"])
            .status()
            .unwrap();
        assert!(status.success(), "{name}");
        let summary: toml::Value =
            toml::from_str(&std::fs::read_to_string(out.join("summary.toml")).unwrap()).unwrap();
        assert_eq!(summary["run"]["time_s"].as_float(), Some(end), "{name}");
        let last = String::from_utf8(last_snapshot(&out).1).unwrap();
        let mut lines = last.lines().filter(|l| !l.starts_with('#'));
        assert!(
            lines.next().unwrap().starts_with(
                "x,y,z,vx,vy,vz,mass,density,pressure,internal_energy,smoothing_length,material"
            ),
            "{name}"
        );
        assert_eq!(lines.count(), particles, "{name}");
    }
}

#[test]
fn neighbour_overflow_at_start_is_reported_after_writing_the_initial_state() {
    let tmp = tempfile::tempdir().unwrap();
    let text = BLAST.replace(
        "target_neighbours = 50",
        "target_neighbours = 50\nmax_neighbours = 10",
    );
    let scenario = write_scenario(tmp.path(), &text);
    let out = tmp.path().join("out");
    let e = run(&scenario, &opts(&out, false)).unwrap_err().to_string();
    assert!(
        e.contains("max_neighbours = 10") && e.contains("particle 0"),
        "{e}"
    );
    assert!(e.contains("00000.csv"), "{e}");
    assert!(out.join("snapshots/00000.csv").exists());
}

#[test]
fn snapshot_of_a_checkpoint_equals_the_run_s_own_snapshot() {
    let tmp = tempfile::tempdir().unwrap();
    let scenario = write_scenario(tmp.path(), BLAST);
    let out = tmp.path().join("run");
    let report = in_pool(1, || run(&scenario, &opts(&out, false))).unwrap();
    let newest = checkpoint::list(&out.join("checkpoints")).unwrap()[0].clone();
    assert_eq!(
        newest,
        checkpoint::path_for(&out.join("checkpoints"), report.steps)
    );
    let (_, last) = last_snapshot(&out);

    // From the run folder (its newest checkpoint, the final state) and from a file.
    let stderr = ok_stderr(&common::ejecta(
        tmp.path(),
        &[
            "snapshot",
            "scenario.toml",
            "--run",
            "run",
            "--to",
            "now.csv",
        ],
    ));
    assert!(
        stderr.contains(&format!("step {}", report.steps)),
        "{stderr}"
    );
    assert!(std::fs::read(tmp.path().join("now.csv")).unwrap() == last);
    let ck20 = checkpoint::path_for(Path::new("run/checkpoints"), 20);
    let ck20 = ck20.to_str().unwrap();
    common::ok(&common::ejecta(
        tmp.path(),
        &[
            "snapshot",
            "scenario.toml",
            "--run",
            ck20,
            "--to",
            "s20.vtu",
        ],
    ));
    assert!(
        std::fs::read_to_string(tmp.path().join("s20.vtu"))
            .unwrap()
            .contains("<VTKFile")
    );

    // Another scenario's checkpoint, a folder without checkpoints, an unknown extension.
    std::fs::write(tmp.path().join("other.toml"), BLAST.replace("0.08", "0.09")).unwrap();
    let e = common::fails(&common::ejecta(
        tmp.path(),
        &["snapshot", "other.toml", "--run", "run", "--to", "x.csv"],
    ));
    assert!(e.contains("SHA-256"), "{e}");
    std::fs::create_dir(tmp.path().join("empty")).unwrap();
    let e = common::fails(&common::ejecta(
        tmp.path(),
        &[
            "snapshot",
            "scenario.toml",
            "--run",
            "empty",
            "--to",
            "x.csv",
        ],
    ));
    assert!(e.contains("no valid checkpoint"), "{e}");
    let e = common::fails(&common::ejecta(
        tmp.path(),
        &["snapshot", "scenario.toml", "--run", "run", "--to", "x.txt"],
    ));
    assert!(e.contains("--format"), "{e}");
    assert!(!tmp.path().join("x.csv").exists());
}

/// Asserts success and returns stderr.
fn ok_stderr(out: &std::process::Output) -> String {
    common::ok(out);
    String::from_utf8_lossy(&out.stderr).into_owned()
}
