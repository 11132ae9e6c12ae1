//! A tiny version of the DART run (issue #5 §7), every phase on: self-gravity, relaxation in the
//! late-stage law, the equivalent projectile, two late-stage switches, ejecta removal, impact
//! diagnostics. Checks: linear momentum conserved, β ≥ 1, β_A and β_B agree, the diagnostics
//! time series is complete, and a run resumed on one thread after the last switch repeats the
//! two-thread run bit for bit (snapshots, diagnostics.csv, summary outputs). The full-size numbers are in
//! docs/validation.md.

mod common;

use std::path::{Path, PathBuf};

use common::{ejecta, in_pool, last_snapshot, ok, opts};
use ejecta::sph::io::checkpoint;
use ejecta::sph::run::run;

/// examples/dart-coarse.toml at 1 500 particles, 60 s, with the second switch at 20 s.
fn tiny_scenario(dir: &Path) -> PathBuf {
    let t = edited_example(
        "dart-coarse.toml",
        &[
            ("end_time_s = 3600.0", "end_time_s = 60.0"),
            ("interval_s = 20.0 ", "interval_s = 10.0 "),
            (
                "snapshot_every_outputs = 15 ",
                "snapshot_every_outputs = 2 ",
            ),
            (
                "checkpoint_every_minutes = 1.0",
                "checkpoint_every_steps = 100",
            ),
            ("checkpoints_kept = 2", "checkpoints_kept = 100"),
            ("switch_time_s = 30.0", "switch_time_s = 20.0"),
            ("duration_s = 10.0", "duration_s = 5.0"),
            ("particle_count = 8000", "particle_count = 1500"),
            ("softening_m = 6.0", "softening_m = 10.0"),
            ("stop_on_plateau = true", "stop_on_plateau = false"),
        ],
    );
    let p = dir.join("dart-tiny.toml");
    std::fs::write(&p, t).unwrap();
    p
}

/// Replaces each `(from, to)` in the example `name`, asserting that `from` is there.
fn edited_example(name: &str, edits: &[(&str, &str)]) -> String {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut t = std::fs::read_to_string(root.join("examples").join(name)).unwrap();
    for (from, to) in edits {
        assert!(t.contains(from), "examples/{name} lacks `{from}`");
        t = t.replace(from, to);
    }
    t
}

fn impact_table(out: &Path) -> toml::Table {
    let s: toml::Table = std::fs::read_to_string(out.join("summary.toml"))
        .unwrap()
        .parse()
        .unwrap();
    s["impact"].as_table().unwrap().clone()
}

/// The checks every impact run must pass: momentum and energy kept, β ≥ 1 by both methods, and
/// the methods within their stated tolerance.
fn check_conservation(label: &str, imp: &toml::Table, steps: u64) {
    let f = |k: &str| imp[k].as_float().unwrap_or_else(|| panic!("impact.{k}"));
    let (beta_a, beta_b) = (f("beta_a"), f("beta_b"));
    eprintln!(
        "{label}: beta_a {beta_a:.4} beta_b {beta_b:.4}, ejecta {:.3e} kg, drift {:.2e}, \
         energy {:.2e}, {steps} steps",
        f("ejecta_mass_kg"),
        f("momentum_drift_rel"),
        f("energy_error_rel"),
    );
    // Momentum: SPH pair forces are antisymmetric; the tree and the removal's point-mass pull
    // are not exactly, so the drift is small but not round-off (validation.md §12: < 1e-3 mU).
    assert!(f("momentum_drift_rel") < 1e-3);
    // Total energy (kinetic + internal + gravitational) within 5 % of the impact energy.
    assert!(f("energy_error_rel").abs() < 0.05);
    assert!(beta_a >= 1.0 && beta_b >= 1.0, "{beta_a} {beta_b}");
    // On the same snapshot the methods differ by the momentum the escaping material will still
    // lose climbing out of the potential (A uses v_inf, B the current velocities) plus drift.
    assert!(
        (beta_a - beta_b).abs() <= 0.25 * (beta_a.max(beta_b) - 1.0) + 0.05,
        "{beta_a} vs {beta_b}"
    );
}

#[test]
fn tiny_dart_run_conserves_momentum_and_resumes_bit_for_bit() {
    let tmp = tempfile::tempdir().unwrap();
    let scenario = tiny_scenario(tmp.path());
    let full = tmp.path().join("full");
    let report = in_pool(2, || run(&scenario, &opts(&full, false))).unwrap();
    let imp = impact_table(&full);
    check_conservation("tiny DART", &imp, report.steps);
    assert!(imp["ejecta_mass_kg"].as_float().unwrap() > 0.0);
    assert_eq!(imp["outputs"].as_integer(), Some(7));
    // The projectile as built: 4 particles, the equivalent impactor's coupling parameter.
    let dep = imp["setup"]["deposition"].as_table().unwrap();
    assert_eq!(dep["particles"].as_array().unwrap().len(), 4);
    assert_eq!(dep["coupling_ratio"].as_float(), Some(1.0));
    let diag = std::fs::read_to_string(full.join("diagnostics.csv")).unwrap();
    assert_eq!(diag.lines().count(), 8, "{diag}");

    // Interrupt at the last checkpoint before the end (past the second switch at 20 s: each
    // stage's step is ~0.06 s and ~0.4 s), resume on one thread.
    let step = (report.steps / 100 - 1) * 100;
    assert!(step >= 400, "{} steps", report.steps);
    let resumed = tmp.path().join("resumed");
    std::fs::create_dir_all(resumed.join("checkpoints")).unwrap();
    std::fs::copy(
        checkpoint::path_for(&full.join("checkpoints"), step),
        checkpoint::path_for(&resumed.join("checkpoints"), step),
    )
    .unwrap();
    for f in ["impact_setup.json", "diagnostics.csv"] {
        std::fs::copy(full.join(f), resumed.join(f)).unwrap();
    }
    let r2 = in_pool(1, || run(&scenario, &opts(&resumed, true))).unwrap();
    assert_eq!(r2.resumed_from_step, Some(step));
    assert_eq!(r2.steps, report.steps);
    let (a, b) = (last_snapshot(&full), last_snapshot(&resumed));
    assert_eq!(a.0.file_name(), b.0.file_name());
    assert!(a.1 == b.1, "final snapshots differ");
    assert_eq!(
        std::fs::read_to_string(resumed.join("diagnostics.csv")).unwrap(),
        diag
    );
    let imp2 = impact_table(&resumed);
    for k in ["beta_a", "beta_b", "ejecta_mass_kg", "cone_angle_deg"] {
        assert_eq!(
            format!("{:?}", imp.get(k)),
            format!("{:?}", imp2.get(k)),
            "{k}"
        );
    }
}

/// The graded example builds a target refined about the impact point (docs/validation.md §8),
/// and a misspelt key in its grading table is an error that names the key.
#[test]
fn graded_example_refines_the_impact_site() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let path = root.join("examples/dart-graded.toml");
    let s = ejecta::sph::scenario::Scenario::load(&path).unwrap();
    let setup = s.build(&path, root).unwrap();
    let t = setup.target.as_ref().unwrap();
    assert_eq!(t.finest_spacing_m, 1.0);
    assert!((6.0..6.3).contains(&t.spacing_m), "{}", t.spacing_m);
    // ≈ 2.3× the coarse preset's 8 031 particles (2π (r0/s0)³ ln(s_far/s0) more in the half-space).
    assert!(
        (15_000..22_000).contains(&t.particle_count),
        "{}",
        t.particle_count
    );
    let p = &setup.particles;
    let total: f64 = p.mass_kg.iter().sum();
    assert!((total / t.mass_kg - 1.0).abs() < 1e-12);
    // Particles within 2 m of the impact point are 1 m particles (1 760 kg), 6 000× lighter than
    // a coarse one.
    let near: Vec<f64> = (0..p.len())
        .filter(|&i| {
            let x = p.position_m[i];
            (x[0] - 88.5).hypot(x[1]).hypot(x[2]) < 2.0
        })
        .map(|i| p.mass_kg[i])
        .collect();
    assert!(
        near.len() >= 8,
        "{} particles near the impact point",
        near.len()
    );
    assert!(
        near.iter().all(|&m| (m / 1760.0 - 1.0).abs() < 0.3),
        "{near:?}"
    );

    // With low-density weakening on the matrix, η is taken against the grain density the
    // target block sets (2 800 here, not the example's EOS ρ0 of 3 200).
    let weak = edited_example(
        "dart-graded.toml",
        &[
            (
                "[materials.matrix.solid.porosity]",
                "[materials.matrix.solid.low_density_weakening]\n\n[materials.matrix.solid.porosity]",
            ),
            ("grain_density_kgm3 = 3200.0", "grain_density_kgm3 = 2800.0"),
        ],
    );
    let tmp = tempfile::tempdir().unwrap();
    let weak_path = tmp.path().join("weak.toml");
    std::fs::write(&weak_path, weak).unwrap();
    let setup = ejecta::sph::scenario::Scenario::load(&weak_path)
        .unwrap()
        .build(&weak_path, root)
        .unwrap();
    let matrix = setup
        .materials
        .iter()
        .position(|m| m.name == "matrix")
        .unwrap();
    let w = setup.solids[matrix].as_ref().unwrap().weakening.unwrap();
    assert_eq!(w.matrix_reference_density_kgm3, 2800.0);

    let bad = edited_example(
        "dart-graded.toml",
        &[(
            "core_radius_m = 10.0",
            "core_radius_m = 10.0\ncore_raduis_m = 9.0",
        )],
    );
    let bad_path = tmp.path().join("graded.toml");
    std::fs::write(&bad_path, bad).unwrap();
    let err = ejecta::sph::scenario::Scenario::load(&bad_path)
        .expect_err("an unknown key is rejected")
        .to_string();
    assert!(
        err.contains("core_raduis_m") && err.contains("graded.toml"),
        "{err}"
    );
}

/// The graded example with 30 % boulders and a fine zone: boulders down to 2.5 m near the impact
/// point (docs/diagnostics.md §8), and a misspelt key in the zone's table is named.
#[test]
fn graded_example_takes_fine_boulders_near_the_impact_point() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let zone = "[initial.target.fine_boulders]\ncentre_m = [88.5, 0.0, 0.0]\nradius_m = 12.5\n";
    let edited = |d_min_key: &str| {
        edited_example(
            "dart-graded.toml",
            &[
                (
                    "boulder_volume_fraction = 0.0",
                    "boulder_volume_fraction = 0.3",
                ),
                (
                    "radius_m = 12.0\n",
                    &format!("radius_m = 2.5\n\n{zone}{d_min_key} = 2.5\n"),
                ),
            ],
        )
    };
    let tmp = tempfile::tempdir().unwrap();
    let path = tmp.path().join("fine.toml");
    std::fs::write(&path, edited("d_min_m")).unwrap();
    let setup = ejecta::sph::scenario::Scenario::load(&path)
        .unwrap()
        .build(&path, root)
        .unwrap();
    let t = setup.target.as_ref().unwrap();
    let f_zone = t.fine_zone_boulder_fraction.unwrap();
    // The zone is filled at least to the fraction (the second pass stops within half a 2.5 m
    // boulder, 0.1 % of the zone here). It can hold more where a far-field boulder (of the SFD's
    // 12.5-30 m, thinned only when centred inside the zone) reaches into it, which the second
    // pass cannot take back: with this seed a 27.5 m boulder centred 16.8 m from the impact
    // point fills 0.41 of the zone (traced in session 19; 0.30 at the pole). The unit tests of
    // `crate::target` pin the filling down.
    assert!(f_zone >= 0.3 - 0.005, "{f_zone}");
    assert!((t.boulder_volume_fraction - 0.3).abs() < 0.01);
    // Boulder particles within 8 m of the impact point, where the plain example has none.
    let boulder = setup
        .materials
        .iter()
        .position(|m| m.name == "boulder")
        .unwrap();
    let p = &setup.particles;
    let near = (0..p.len())
        .filter(|&i| {
            let x = p.position_m[i];
            usize::from(p.material[i]) == boulder && (x[0] - 88.5).hypot(x[1]).hypot(x[2]) < 8.0
        })
        .count();
    assert!(near > 0, "no boulder particle near the impact point");
    // The summary names the boulders nearest the site (the boulder-free zone's centre): none
    // reaches into the 2.5 m zone, and the boulder particle within 8 m puts one within 8 m.
    assert_eq!(t.site_m, Some([88.5, 0.0, 0.0]));
    let gaps: Vec<f64> = t.boulders_near_site.iter().map(|b| b.gap_m).collect();
    assert_eq!(gaps.len(), 5);
    assert!(gaps.windows(2).all(|w| w[0] <= w[1]), "{gaps:?}");
    assert!(gaps[0] >= 2.5 && gaps[0] < 8.0, "{gaps:?}");
    // ... and the largest within a third of the 88.5 m semi-axis, largest first.
    let largest: Vec<f64> = t
        .largest_boulders_near_site
        .iter()
        .map(|b| b.diameter_m)
        .collect();
    assert_eq!(largest.len(), 5);
    assert!(largest.windows(2).all(|w| w[0] >= w[1]), "{largest:?}");
    assert!(t.largest_boulders_near_site.iter().all(|b| b.gap_m <= 29.5));
    let nearest_max = t
        .boulders_near_site
        .iter()
        .map(|b| b.diameter_m)
        .fold(0.0, f64::max);
    assert!(largest[0] >= nearest_max);
    // The boulder fraction in spheres of 1/8 … 1/3 of the semi-axis about the site, against
    // the particles' own volumes (mass / density at build).
    let radii: Vec<f64> = t
        .boulder_fraction_near_site
        .iter()
        .map(|s| s.radius_m)
        .collect();
    assert_eq!(radii, [88.5 / 8.0, 88.5 / 6.0, 88.5 / 4.0, 88.5 / 3.0]);
    for s in &t.boulder_fraction_near_site {
        let (mut b, mut all) = (0.0, 0.0);
        for i in 0..p.len() {
            let x = p.position_m[i];
            if (x[0] - 88.5).hypot(x[1]).hypot(x[2]) < s.radius_m {
                let v = p.mass_kg[i] / p.density_kgm3[i];
                all += v;
                if usize::from(p.material[i]) == boulder {
                    b += v;
                }
            }
        }
        let f = s.boulder_volume_fraction;
        assert!(
            (f - b / all).abs() < 1e-9,
            "{f} against {} at {} m",
            b / all,
            s.radius_m
        );
        assert!(f > 0.0 && f < 1.0);
    }
    let text = toml::to_string(t).unwrap();
    assert_eq!(
        text.matches("[[boulder_fraction_near_site]]").count(),
        4,
        "{text}"
    );
    assert_eq!(text.matches("[[boulders_near_site]]").count(), 5, "{text}");
    assert_eq!(text.matches("[[largest_boulders_near_site]]").count(), 5);

    std::fs::write(&path, edited("d_mn_m")).unwrap();
    let err = ejecta::sph::scenario::Scenario::load(&path)
        .expect_err("an unknown key is rejected")
        .to_string();
    assert!(err.contains("d_mn_m") && err.contains("fine.toml"), "{err}");
}

/// A tiny graded DART run (s0 = 4 m about the impact point, 1 500 far-field particles): the
/// shock phase in the full EOS to 0.5 s, then the first late-stage law to 2 s. Variable particle
/// masses, the full EOS and the switch keep momentum and energy, and the methods agree.
#[test]
fn tiny_graded_run_conserves_momentum_and_energy() {
    let t = edited_example(
        "dart-graded.toml",
        &[
            ("end_time_s = 3600.0", "end_time_s = 2.0"),
            ("interval_s = 20.0 ", "interval_s = 0.5 "),
            ("switch_time_s = 1.0", "switch_time_s = 0.5"),
            ("duration_s = 0.3", "duration_s = 0.1"),
            ("damping_time_s = 0.06", "damping_time_s = 0.02"),
            ("particle_count = 8000", "particle_count = 1500"),
            ("softening_m = 6.0", "softening_m = 10.0"),
            ("spacing_m = 1.0", "spacing_m = 4.0"),
            ("core_radius_m = 10.0", "core_radius_m = 20.0"),
            ("stop_on_plateau = true", "stop_on_plateau = false"),
        ],
    );
    let tmp = tempfile::tempdir().unwrap();
    let scenario = tmp.path().join("graded-tiny.toml");
    std::fs::write(&scenario, t).unwrap();
    let out = tmp.path().join("out");
    let report = in_pool(2, || run(&scenario, &opts(&out, false))).unwrap();
    let imp = impact_table(&out);
    check_conservation("tiny graded DART", &imp, report.steps);
    let summary: toml::Table = std::fs::read_to_string(out.join("summary.toml"))
        .unwrap()
        .parse()
        .unwrap();
    assert_eq!(summary["target"]["finest_spacing_m"].as_float(), Some(4.0));
    // The equivalent impactor is 4 particles of the 4 m core, not of the 10 m far field.
    let dep = imp["setup"]["deposition"].as_table().unwrap();
    let m = dep["absorbing_mass_kg"].as_float().unwrap();
    assert!((m / (4.0 * 1760.0 * 64.0) - 1.0).abs() < 0.3, "{m}");
    // The run records the real projectile and its escape split's settings, so `ejecta analyze
    // --run` needs no flags and gives the run's own β (β_B net of the representation's excess
    // momentum), ejected and displaced mass from its last snapshot.
    assert_eq!(dep["projectile_mass_kg"].as_float(), Some(579.4));
    assert_eq!(dep["projectile_speed_ms"].as_float(), Some(6144.9));
    let (last, _) = last_snapshot(&out);
    let analyze = [
        "analyze",
        last.to_str().unwrap(),
        "--run",
        out.to_str().unwrap(),
    ];
    let a: toml::Table = toml::from_str(&ok(&ejecta(tmp.path(), &analyze))).unwrap();
    for (section, key, run_key) in [
        ("beta", "beta_a", "beta_a"),
        ("beta", "beta_b", "beta_b"),
        ("mass", "ejected_mass_kg", "ejecta_mass_kg"),
        ("mass", "displaced_mass_kg", "displaced_mass_kg"),
    ] {
        let (got, own) = (
            a[section][key].as_float().unwrap(),
            imp[run_key].as_float().unwrap(),
        );
        assert!(
            (got - own).abs() <= 1e-9 * own.abs(),
            "{key}: {got} against the run's {own}"
        );
    }
    assert!(imp["beta_b"].as_float().unwrap() > 1.0);
}
