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
    // And the final checkpoints (the complete state) match byte for byte.
    let last_a = std::fs::read(&checkpoint::list(&full.join("checkpoints")).unwrap()[0]).unwrap();
    let last_b =
        std::fs::read(&checkpoint::list(&resumed.join("checkpoints")).unwrap()[0]).unwrap();
    assert!(last_a == last_b, "final checkpoints differ");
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

#[test]
fn shipped_examples_parse_and_build() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    for (name, particles) in [("sod.toml", 900), ("sedov.toml", 16_135)] {
        let path = root.join("examples").join(name);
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
