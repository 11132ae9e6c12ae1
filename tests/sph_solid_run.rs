//! `ejecta simulate` with strength: two Drucker–Prager basalt blocks collide at 20 m/s. The
//! deviatoric stress is state (snapshot columns, checkpoints), a resumed run equals the
//! uninterrupted one bit for bit, and 1 and 2 threads agree exactly.

mod common;

use std::path::Path;

use common::{in_pool, last_snapshot, opts};
use ejecta::sph::io::checkpoint;
use ejecta::sph::run::run;

const BLOCKS: &str = r#"
[run]
dimension = 3
end_time_s = 1.6e-4

[output]
format = "csv"
interval_s = 8e-5
log_every_steps = 5
checkpoint_every_steps = 10
checkpoints_kept = 100

[materials.rock]
library = "basalt-murnaghan"
solid = { shear_modulus_pa = 22.7e9, strength = { type = "drucker-prager", cohesion_pa = 1e5, friction = 0.55, yield_limit_pa = 1e9 } }

[[initial]]
type = "lattice"
material = "rock"
region = { shape = "box", min_m = [0, 0, 0], max_m = [0.6, 0.5, 0.3] }
spacing_m = 0.1
density_kgm3 = 2860.0
internal_energy_jkg = 1e5
velocity_ms = [10, 0, 0]

[[initial]]
type = "lattice"
material = "rock"
region = { shape = "box", min_m = [0.65, 0, 0], max_m = [1.25, 0.5, 0.3] }
spacing_m = 0.1
density_kgm3 = 2860.0
internal_energy_jkg = 1e5
velocity_ms = [-10, 0, 0]
"#;

#[test]
fn stress_is_state_resume_is_bit_identical_and_threads_agree() {
    let tmp = tempfile::tempdir().unwrap();
    let scenario = tmp.path().join("blocks.toml");
    std::fs::write(&scenario, BLOCKS).unwrap();
    let full = tmp.path().join("full");
    let report = in_pool(2, || run(&scenario, &opts(&full, false))).unwrap();
    assert!(report.steps > 25, "{} steps", report.steps);

    // The snapshot carries S, and the collision has loaded it.
    let (_, snap) = last_snapshot(&full);
    let text = String::from_utf8(snap.clone()).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = header.iter().position(|h| *h == "stress_xx").unwrap();
    let max_sxx = lines
        .map(|l| l.split(',').nth(col).unwrap().parse::<f64>().unwrap().abs())
        .fold(0.0f64, f64::max);
    assert!(max_sxx > 1e4, "max |S_xx| = {max_sxx}");

    let resumed = tmp.path().join("resumed");
    std::fs::create_dir_all(resumed.join("checkpoints")).unwrap();
    std::fs::copy(
        checkpoint::path_for(&full.join("checkpoints"), 20),
        checkpoint::path_for(&resumed.join("checkpoints"), 20),
    )
    .unwrap();
    let r2 = in_pool(2, || run(&scenario, &opts(&resumed, true))).unwrap();
    assert_eq!(r2.resumed_from_step, Some(20));
    assert_eq!(r2.steps, report.steps);
    assert!(
        last_snapshot(&resumed).1 == snap,
        "resumed snapshot differs"
    );
    let last = |d: &Path| std::fs::read(&checkpoint::list(&d.join("checkpoints")).unwrap()[0]);
    assert!(last(&full).unwrap() == last(&resumed).unwrap());

    let one = tmp.path().join("one");
    in_pool(1, || run(&scenario, &opts(&one, false))).unwrap();
    assert!(last_snapshot(&one).1 == snap, "1 and 2 threads differ");
}
