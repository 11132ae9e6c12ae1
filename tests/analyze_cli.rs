//! End-to-end tests of `ejecta analyze` on synthetic csv snapshots written here.

mod common;

use std::fmt::Write as _;
use std::fs;

use common::{Rng, ejecta, fails, ok};

const G: f64 = 6.674_30e-11;

/// A lattice ball (R = 50 m, spacing 5 m, ρ = 2000) plus 2000 ejecta of 10 kg each at 250 m,
/// moving outwards on cones about +z: half-angle 70° at 1–3 m/s and 55° at 3–10 m/s. The ball
/// moves so that the total momentum is that of a 10 kg impactor at 1 km/s along −z.
/// Returns the csv text and the analytic β_A (with v_∞ = √(v² − 2GM/r)).
fn snapshot() -> (String, f64) {
    let (mut rows, mut ball) = (Vec::new(), Vec::new());
    for i in -10i32..=10 {
        for j in -10i32..=10 {
            for k in -10i32..=10 {
                if i * i + j * j + k * k <= 100 {
                    ball.push([f64::from(i) * 5.0, f64::from(j) * 5.0, f64::from(k) * 5.0]);
                }
            }
        }
    }
    let m_p = 2000.0 * 125.0;
    let mass_ball = m_p * ball.len() as f64;
    let mut rng = Rng::new(11);
    let (mut p_now, mut p_inf) = ([0.0f64; 3], [0.0f64; 3]);
    for e in 0..2000 {
        let fast = e % 2 == 1;
        let speed = if fast {
            3.0 + 7.0 * rng.next()
        } else {
            1.0 + 2.0 * rng.next()
        };
        let theta = if fast { 55f64 } else { 70f64 }.to_radians();
        // Stratified azimuths: the transverse momentum nearly cancels.
        let phi = std::f64::consts::TAU * (f64::from(e / 2) + rng.next()) / 1000.0;
        let d = [
            theta.sin() * phi.cos(),
            theta.sin() * phi.sin(),
            theta.cos(),
        ];
        let v = d.map(|c| speed * c);
        rows.push((d.map(|c| 250.0 * c), v, 10.0));
        for k in 0..3 {
            p_now[k] += 10.0 * v[k];
        }
        let v_inf = (speed * speed - 2.0 * G * mass_ball / 250.0).sqrt();
        for k in 0..3 {
            p_inf[k] += 10.0 * v_inf * d[k];
        }
    }
    let u = [0.0, 0.0, -1000.0];
    let v_ball = [0, 1, 2].map(|k| (10.0 * u[k] - p_now[k]) / mass_ball);
    let mut s = String::from(
        "x,y,z,vx,vy,vz,mass,density,pressure,internal_energy,smoothing_length,material\n",
    );
    for x in &ball {
        let _ = writeln!(
            s,
            "{},{},{},{},{},{},{m_p},2000,0,0,7.5,matrix",
            x[0], x[1], x[2], v_ball[0], v_ball[1], v_ball[2]
        );
    }
    for (x, v, m) in rows {
        let _ = writeln!(
            s,
            "{},{},{},{},{},{},{m},2000,0,0,7.5,matrix",
            x[0], x[1], x[2], v[0], v[1], v[2]
        );
    }
    // β_A = 1 + |p_ej|/(m |U·Ê|) with Ê ∥ p_ej and U along −z.
    let p2 = p_inf.iter().map(|c| c * c).sum::<f64>();
    (s, 1.0 + p2 / (10.0 * 1000.0 * p_inf[2].abs()))
}

/// `ejecta analyze snap.csv` for the impact of `snapshot()`: 10 kg at 1 km/s.
const ANALYZE_SNAP: [&str; 6] = [
    "analyze",
    "snap.csv",
    "--impactor-mass-kg",
    "10",
    "--impact-speed-m-s",
    "1000",
];

fn field(t: &toml::Table, section: &str, key: &str) -> f64 {
    t[section][key].as_float().unwrap()
}

#[test]
fn analyze_prints_beta_cone_and_masses() {
    let dir = tempfile::tempdir().unwrap();
    let (text, beta) = snapshot();
    fs::write(dir.path().join("snap.csv"), text).unwrap();
    let args = [&ANALYZE_SNAP[..], &["--bands", "1:3,3:10"]].concat();
    let out = ok(&ejecta(dir.path(), &args));
    let t: toml::Table = toml::from_str(&out).unwrap();
    let (a, b) = (field(&t, "beta", "beta_a"), field(&t, "beta", "beta_b"));
    assert!(
        (a - beta).abs() < 2e-3 * beta,
        "beta_a {a} vs analytic {beta}"
    );
    // Same snapshot, conserved momentum: the methods differ only by v_∞ vs v.
    assert!((b - beta).abs() < 2e-2 * beta, "beta_b {b} vs {beta}");
    assert!((field(&t, "beta", "beta_sd") - (a - b).abs()).abs() < 1e-12);
    assert_eq!(field(&t, "mass", "ejected_mass_kg"), 20_000.0);
    let cones = t["cone"].as_array().unwrap();
    for (c, expect) in cones.iter().zip([140.0, 110.0]) {
        let w = c["omega_deg"].as_float().unwrap();
        assert!((w - expect).abs() < 2.0, "ω {w} vs {expect}");
        assert_eq!(c["particles"].as_integer().unwrap(), 1000);
    }
    // A ball: a/b = 1 to discretisation error.
    assert!((field(&t, "shape", "axis_ratio_ab") - 1.0).abs() < 1e-2);
    assert!(t["provenance"]["snapshot_sha256"].as_str().unwrap().len() == 64);

    // --out writes the same summary atomically; a point-mass potential gives the same split.
    let mut with_out = args.to_vec();
    with_out.extend(["--out", "summary.toml", "--potential", "point-mass"]);
    ok(&ejecta(dir.path(), &with_out));
    let t: toml::Table =
        toml::from_str(&fs::read_to_string(dir.path().join("summary.toml")).unwrap()).unwrap();
    assert_eq!(field(&t, "mass", "ejected_mass_kg"), 20_000.0);
    assert!((field(&t, "beta", "beta_a") - a).abs() < 1e-3);

    // A representation that injected 1.5 m U: β_B loses the excess 0.5 m U (it is along U),
    // β_A is unchanged, and the setting is recorded. A malformed vector is refused.
    let injected = [&args[..], &["--injected-momentum-kg-m-s", "0,0,-15000"]].concat();
    let t: toml::Table = toml::from_str(&ok(&ejecta(dir.path(), &injected))).unwrap();
    assert_eq!(field(&t, "beta", "beta_a"), a);
    assert!((field(&t, "beta", "beta_b") - (b - 0.5)).abs() < 1e-9);
    assert!(t["settings"].get("injected_momentum_kg_m_s").is_some());
    let bad = [&args[..], &["--injected-momentum-kg-m-s", "0,-15000"]].concat();
    let e = fails(&ejecta(dir.path(), &bad));
    assert!(e.contains("injected-momentum-kg-m-s"), "{e}");
}

#[test]
fn bad_snapshots_fail_cleanly() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let base = ["--impactor-mass-kg", "10", "--impact-speed-m-s", "1000"];
    let run = |file: &str| {
        let mut a = vec!["analyze", file];
        a.extend(base);
        ejecta(d, &a)
    };
    fs::write(
        d.join("bad.csv"),
        "x,y,z,vx,vy,vz,mass\n0,0,0,0,0,0,1\n0,0,0,0,oops,0,1\n",
    )
    .unwrap();
    let e = fails(&run("bad.csv"));
    assert!(e.contains("line 3") && e.contains("`vy`"), "{e}");
    fs::write(d.join("nomass.csv"), "x,y,z,vx,vy,vz\n0,0,0,0,0,0\n").unwrap();
    let e = fails(&run("nomass.csv"));
    assert!(e.contains("`mass`"), "{e}");
    let e = fails(&run("missing.csv"));
    assert!(e.contains("missing.csv"), "{e}");
    let mut a = vec!["analyze", "bad.csv", "--impact-direction", "0,0"];
    a.extend(base);
    let e = fails(&ejecta(d, &a));
    assert!(e.contains("impact-direction"), "{e}");
}

/// With `--initial`, the summary says where the ejecta were launched: the mass-weighted
/// quantiles of the pre-impact distance from the impact axis. Here half the ejecta start 10 m
/// and half 20 m from the axis through the top of the ball (0, 0, 50).
#[test]
fn launch_distances_from_the_initial_snapshot() {
    let dir = tempfile::tempdir().unwrap();
    let (text, _) = snapshot();
    fs::write(dir.path().join("snap.csv"), &text).unwrap();
    let mut initial = String::new();
    let mut ejecta_row = 0;
    for (k, line) in text.lines().enumerate() {
        let f: Vec<&str> = line.split(',').collect();
        if k == 0 {
            let _ = writeln!(initial, "{line}");
            continue;
        }
        let x: Vec<f64> = f[..3].iter().map(|c| c.parse().unwrap()).collect();
        let rest = f[6..].join(",");
        if x.iter().map(|c| c * c).sum::<f64>().sqrt() < 100.0 {
            // The ball stays where it is, except that its columns within 10 m of the z axis
            // started 2 m higher: a crater 2 m deep and 10 m in radius.
            let lift = if x[0].hypot(x[1]) < 10.0 { 2.0 } else { 0.0 };
            let _ = writeln!(initial, "{},{},{},0,0,0,{rest}", x[0], x[1], x[2] + lift);
        } else {
            // Ejecta (at 250 m now): alternately 10 and 20 m from the axis, 5 m below the top.
            let r = if ejecta_row % 2 == 0 { 10.0 } else { 20.0 };
            // On the four half-axes, so that the distances are exactly 10 and 20 m.
            let (x, y) = [(r, 0.0), (0.0, r), (-r, 0.0), (0.0, -r)][(ejecta_row / 2) % 4];
            ejecta_row += 1;
            let _ = writeln!(initial, "{x},{y},45,0,0,0,{rest}");
        }
    }
    assert_eq!(ejecta_row, 2000);
    fs::write(dir.path().join("initial.csv"), initial).unwrap();
    let args = [&ANALYZE_SNAP[..], &["--initial", "initial.csv"]].concat();
    let t: toml::Table = toml::from_str(&ok(&ejecta(dir.path(), &args))).unwrap();
    let o = &t["ejecta_origin"];
    let point: Vec<f64> = o["impact_point_m"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_float().unwrap())
        .collect();
    assert_eq!(point, [0.0, 0.0, 52.0]);
    assert_eq!(field(&t, "ejecta_origin", "escaping_mass_kg"), 20_000.0);
    for (key, expect) in [
        ("launch_distance_p10_m", 10.0),
        ("launch_distance_p50_m", 10.0),
        ("launch_distance_p90_m", 20.0),
    ] {
        let got = field(&t, "ejecta_origin", key);
        assert!((got - expect).abs() < 1e-9, "{key} = {got}");
    }
    // An impact point 10 m off the axis moves the quantiles; a malformed one is refused.
    let mut shifted = args.to_vec();
    shifted.extend(["--impact-point", "10,0,52"]);
    let t: toml::Table = toml::from_str(&ok(&ejecta(dir.path(), &shifted))).unwrap();
    assert!(field(&t, "ejecta_origin", "launch_distance_p10_m") < 10.0);
    let mut bad = args.to_vec();
    bad.extend(["--impact-point", "10,0"]);
    let e = fails(&ejecta(dir.path(), &bad));
    assert!(e.contains("impact-point"), "{e}");
    // Without --initial there is no origin table.
    let t: toml::Table = toml::from_str(&ok(&ejecta(dir.path(), &ANALYZE_SNAP))).unwrap();
    assert!(!t.contains_key("ejecta_origin"));
    assert!(!t.contains_key("ejecta_launch"));

    // Per launch ring: the slow ejecta (1–3 m/s, 70° from the axis) come from 10 m and the
    // fast ones (3–10 m/s, 55°) from 20 m. The default rings are the quintiles, here [0, 10]
    // and (10, 20]; given edges that split between the two give the same cells.
    let launch_bands = ["--launch-bands", "1:3,3:10"];
    for rings in [&[][..], &["--launch-rings-m", "0,15,30"][..]] {
        let a = [&args[..], &launch_bands, rings].concat();
        let t: toml::Table = toml::from_str(&ok(&ejecta(dir.path(), &a))).unwrap();
        let cells = t["ejecta_launch"].as_array().unwrap();
        assert_eq!(cells.len(), 4, "{rings:?}");
        let cell = |k: usize, key: &str| cells[k].get(key).and_then(toml::Value::as_float);
        // Band 1–3 m/s: the inner ring has them all at 70°, the outer none.
        assert_eq!(cells[0]["particles"].as_integer(), Some(1000));
        assert!((cell(0, "angle_from_axis_p50_deg").unwrap() - 70.0).abs() < 0.05);
        assert!((1.0..3.0).contains(&cell(0, "speed_p50_m_s").unwrap()));
        assert_eq!(cells[1]["particles"].as_integer(), Some(0));
        assert_eq!(cell(1, "angle_from_axis_p50_deg"), None);
        // Band 3–10 m/s: the outer ring at 55°.
        assert_eq!(cells[2]["particles"].as_integer(), Some(0));
        assert_eq!(cells[3]["particles"].as_integer(), Some(1000));
        assert!((cell(3, "angle_from_axis_p50_deg").unwrap() - 55.0).abs() < 0.05);
        assert_eq!(cell(3, "mass_kg"), Some(10_000.0));
        // The cells' parts of β_A − 1 add up to it, the faster and steeper outer ejecta
        // carrying the larger part.
        let shares: Vec<f64> = (0..4).map(|k| cell(k, "beta_a_share").unwrap()).collect();
        let beta_a = field(&t, "beta", "beta_a");
        assert!((shares.iter().sum::<f64>() - (beta_a - 1.0)).abs() < 1e-9 * beta_a);
        assert_eq!((shares[1], shares[2]), (0.0, 0.0));
        assert!(shares[3] > shares[0] && shares[0] > 0.0, "{shares:?}");
    }
    let a = [&args[..], &["--launch-rings-m", "10,5"]].concat();
    let e = fails(&ejecta(dir.path(), &a));
    assert!(e.contains("--launch-rings-m"), "{e}");
    // `ejecta plot launch` reads the written summary back: per ring (bands added up) the part
    // of β_A − 1 and the mass, and the figure beside the summary.
    let a = [&args[..], &launch_bands, &["--out", "launch.toml"]].concat();
    ok(&ejecta(dir.path(), &a));
    let summary: toml::Table =
        toml::from_str(&fs::read_to_string(dir.path().join("launch.toml")).unwrap()).unwrap();
    let plot = ["plot", "launch", "launch.toml", "--label", "synthetic"];
    let table = ok(&ejecta(dir.path(), &plot));
    let rows: Vec<Vec<&str>> = table
        .lines()
        .skip(1)
        .map(|l| l.split('\t').collect())
        .collect();
    assert_eq!(rows.len(), 2, "{table}");
    assert_eq!(
        (rows[0][0], rows[0][1], rows[0][2]),
        ("synthetic", "0", "10")
    );
    let share: f64 = rows.iter().map(|r| r[3].parse::<f64>().unwrap()).sum();
    let beta_a = field(&summary, "beta", "beta_a");
    assert!((share - (beta_a - 1.0)).abs() < 1e-3, "{table}");
    assert!(rows.iter().all(|r| r[4] == "1.0000e4"), "{table}");
    assert!(dir.path().join("launch.png").is_file());
    let e = fails(&ejecta(
        dir.path(),
        &[&plot[..], &["--label", "two"]].concat(),
    ));
    assert!(e.contains("--label"), "{e}");
    let e = fails(&ejecta(dir.path(), &["plot", "launch", "snap.csv"]));
    assert!(e.contains("snap.csv"), "{e}");
    // The crater profile in 5 m rings out to 20 m: 2 m deep, back at the surface from 10 m.
    let a = [
        &args[..],
        &["--crater-ring-m", "5", "--crater-radius-m", "20"],
    ]
    .concat();
    let t: toml::Table = toml::from_str(&ok(&ejecta(dir.path(), &a))).unwrap();
    assert!((field(&t, "crater", "depth_m") - 2.0).abs() < 1e-9);
    assert_eq!(field(&t, "crater", "rim_radius_m"), 10.0);
    let rings = t["crater_profile"].as_array().unwrap();
    let dh: Vec<f64> = rings
        .iter()
        .map(|r| r["height_change_m"].as_float().unwrap())
        .collect();
    assert_eq!(dh.len(), 4);
    assert!((dh[1] + 2.0).abs() < 1e-9 && dh[2].abs() < 1e-9, "{dh:?}");
    let t: toml::Table = toml::from_str(&ok(&ejecta(dir.path(), &args))).unwrap();
    assert!(!t.contains_key("crater"));
    let a = [&args[..], &["--crater-ring-m=-1"]].concat();
    let e = fails(&ejecta(dir.path(), &a));
    assert!(e.contains("ring_width_m"), "{e}");
    // (clap refuses it, with its own exit code.)
    let a = [&ANALYZE_SNAP[..], &["--launch-rings-m", "0,5"]].concat();
    let out = ejecta(dir.path(), &a);
    assert!(!out.status.success());
    let e = String::from_utf8_lossy(&out.stderr);
    assert!(e.contains("--initial"), "{e}");
}

/// `impact_setup.json` of a run of the `snapshot()` impact: 10 kg at 1 km/s along −z at the
/// ball's top, by a representation that injected 1.5 m U, in a target of spacing 5 m;
/// `recorded` adds the projectile's mass and speed and the escape split's tree settings
/// (softening 2 m, opening angle 0.4), which runs record since 2026-12-21.
fn impact_setup(recorded: bool) -> String {
    let (projectile, split) = if recorded {
        (
            r#""projectile_mass_kg":10.0,"projectile_speed_ms":1000.0,"#,
            r#","split_softening_m":2.0,"split_opening_angle":0.4"#,
        )
    } else {
        ("", "")
    };
    format!(
        r#"{{"deposition":{{{projectile}"particles":[0],"absorbing_mass_kg":250000.0,
"impact_point_m":[0.0,0.0,52.0],"direction":[0.0,0.0,-1.0],"projectile_radius_m":0.1,
"equivalent_radius_m":3.1,"equivalent_density_kgm3":2000.0,"coupling_ratio":1.0,
"velocity_change_ms":0.06,"injected_momentum_kgms":[0.0,0.0,-15000.0],"specific_energy_jkg":0.0}},
"relaxation":null,"reference":{{"mass_kg":1.0e9,"momentum_kgms":[0.0,0.0,-15000.0],
"angular_momentum_kgm2s":[0.0,0.0,0.0],"kinetic_energy_j":1.0,"internal_energy_j":0.0,
"gravitational_energy_j":-1.0,"total_energy_j":0.0,"momentum_scale_kgms":15000.0}},
"removal_radius_m":300.0,"spacing_m":5.0{split}}}"#
    )
}

#[test]
fn a_run_folder_supplies_the_impact_and_the_initial_snapshot() {
    let dir = tempfile::tempdir().unwrap();
    let (text, _) = snapshot();
    fs::write(dir.path().join("snap.csv"), &text).unwrap();
    let run = dir.path().join("run");
    fs::create_dir_all(run.join("snapshots")).unwrap();
    // The pre-impact snapshot: the same particles where they are now.
    fs::write(run.join("snapshots/00000.csv"), &text).unwrap();
    fs::write(run.join("impact_setup.json"), impact_setup(true)).unwrap();
    // By hand: the same impact, injected momentum, initial snapshot, tree and displacement
    // threshold, and an impact point 2 m below the top (so that it must come from the setup,
    // not the default).
    let split = [
        "--softening-m",
        "2",
        "--opening-angle",
        "0.4",
        "--displacement-threshold-m",
        "5",
    ];
    let by_hand = [
        &ANALYZE_SNAP[..],
        &[
            "--injected-momentum-kg-m-s",
            "0,0,-15000",
            "--initial",
            "run/snapshots/00000.csv",
            "--impact-point",
            "0,0,52",
            "--crater-ring-m",
            "5",
        ],
        &split,
    ]
    .concat();
    let from_run = [
        "analyze",
        "snap.csv",
        "--run",
        "run",
        "--crater-ring-m",
        "5",
    ];
    let a: toml::Table = toml::from_str(&ok(&ejecta(dir.path(), &by_hand))).unwrap();
    let b: toml::Table = toml::from_str(&ok(&ejecta(dir.path(), &from_run))).unwrap();
    for key in [
        "beta",
        "mass",
        "cone",
        "ejecta_origin",
        "ejecta_launch",
        "crater",
        "settings",
    ] {
        assert_eq!(a[key], b[key], "{key}");
    }
    // The injected momentum counts (β_B differs from the run's without it).
    let plain: toml::Table = toml::from_str(&ok(&ejecta(dir.path(), &ANALYZE_SNAP))).unwrap();
    assert!((field(&plain, "beta", "beta_b") - field(&b, "beta", "beta_b") - 0.5).abs() < 1e-9);
    assert_eq!(b["provenance"]["run"].as_str(), Some("run"));
    // A flag given as well wins over the run's value.
    let heavier = [&from_run[..], &["--impactor-mass-kg", "20"]].concat();
    let c: toml::Table = toml::from_str(&ok(&ejecta(dir.path(), &heavier))).unwrap();
    assert_eq!(field(&c, "settings", "impactor_mass_kg"), 20.0);

    // A setup from before 2026-12-21 lacks the projectile: the flags are asked for by name.
    fs::write(run.join("impact_setup.json"), impact_setup(false)).unwrap();
    let e = fails(&ejecta(dir.path(), &from_run));
    assert!(e.contains("--impactor-mass-kg") && e.contains("run"), "{e}");
    let with_flags = [&from_run[..], &ANALYZE_SNAP[2..], &split].concat();
    let d: toml::Table = toml::from_str(&ok(&ejecta(dir.path(), &with_flags))).unwrap();
    assert_eq!(a["beta"], d["beta"]);
    // Without a pre-impact csv snapshot, options that need one are refused, not ignored.
    fs::remove_file(run.join("snapshots/00000.csv")).unwrap();
    let e = fails(&ejecta(dir.path(), &with_flags));
    assert!(
        e.contains("needs the pre-impact snapshot") && e.contains("--initial"),
        "{e}"
    );
    // Without --run the impactor is asked for.
    let e = fails(&ejecta(dir.path(), &["analyze", "snap.csv"]));
    assert!(e.contains("--impactor-mass-kg is required"), "{e}");
    // A folder that is not a run is named.
    let e = fails(&ejecta(
        dir.path(),
        &["analyze", "snap.csv", "--run", "nowhere"],
    ));
    assert!(
        e.contains("nowhere") && e.contains("impact_setup.json"),
        "{e}"
    );
}
