//! Per-output missing values: a NaN/empty output cell excludes that run from that output only;
//! each output's GP is fit on its own points; a run missing every output is a failed run.
mod common;
use common::*;
use std::path::PathBuf;
use surrogates::{Surrogate, SurrogateError, TableSpec, TrainOptions, TrainingTable};

const N: usize = 20;

/// Output A: sin(3 x1) + x2².
fn fa(x: &[f64]) -> f64 {
    (3.0 * x[0]).sin() + x[1] * x[1]
}
/// Output B: exp(x1) + x1 x2.
fn fb(x: &[f64]) -> f64 {
    x[0].exp() + x[0] * x[1]
}

fn tmp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("surrogates-missing-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

fn opts() -> TrainOptions {
    TrainOptions {
        seed: 7,
        n_starts: 10,
        ..Default::default()
    }
}

struct Case {
    x: Vec<Vec<f64>>,
    /// Rows (0-based) whose B is NaN.
    lack_b: Vec<usize>,
    /// Row (0-based) with both outputs NaN.
    failed: usize,
}

/// 20-point design; B is missing on three rows and one row has no outputs. The rows chosen hold
/// no extreme of any input, so the unit cube (set by all usable points) is the same whether or
/// not they are in the table.
fn case() -> Case {
    let x = design(N, 2, 5);
    let extreme = |i: usize| {
        (0..2).any(|j| {
            let col: Vec<f64> = x.iter().map(|r| r[j]).collect();
            let (lo, hi) = col
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
                    (a.min(v), b.max(v))
                });
            x[i][j] == lo || x[i][j] == hi
        })
    };
    let interior: Vec<usize> = (0..N).filter(|&i| !extreme(i)).collect();
    assert!(interior.len() >= 4);
    Case {
        lack_b: vec![interior[0], interior[2], interior[3]],
        failed: interior[1],
        x,
    }
}

fn spec2() -> TableSpec {
    spec(2, &["a", "b"])
}

/// The full table: A everywhere except the failed row, B also missing on `lack_b`.
fn full_table(c: &Case) -> TrainingTable {
    let y: Vec<Vec<f64>> = (0..N)
        .map(|i| {
            if i == c.failed {
                vec![f64::NAN, f64::NAN]
            } else if c.lack_b.contains(&i) {
                vec![fa(&c.x[i]), f64::NAN]
            } else {
                vec![fa(&c.x[i]), fb(&c.x[i])]
            }
        })
        .collect();
    TrainingTable::from_rows(&spec2(), None, c.x.clone(), y, None).unwrap()
}

/// The same runs (same ids) with the failed row and the rows lacking B removed.
fn reduced_table(c: &Case) -> TrainingTable {
    let keep: Vec<usize> = (0..N)
        .filter(|i| *i != c.failed && !c.lack_b.contains(i))
        .collect();
    let x: Vec<Vec<f64>> = keep.iter().map(|&i| c.x[i].clone()).collect();
    let y: Vec<Vec<f64>> = keep
        .iter()
        .map(|&i| vec![fa(&c.x[i]), fb(&c.x[i])])
        .collect();
    let ids: Vec<String> = keep.iter().map(|i| (i + 1).to_string()).collect();
    TrainingTable::from_rows(&spec2(), Some(ids), x, y, None).unwrap()
}

#[test]
fn missing_cells_exclude_a_run_from_that_output_only() {
    let c = case();
    let t = full_table(&c);
    assert_eq!(t.n_used(), N - 1);
    assert_eq!(t.output_points(0).len(), N - 1);
    assert_eq!(t.output_points(1).len(), N - 4);
    // Reports name the runs (ids are 1-based row numbers here).
    let f = t.failed_runs();
    assert_eq!(f.len(), 1);
    assert_eq!(f[0].row, c.failed + 1);
    assert!(f[0].reason.contains("all outputs"), "{}", f[0].reason);
    let m = t.missing_outputs();
    assert_eq!(m.len(), 2);
    assert_eq!(m[0].output, "a");
    assert!(m[0].ids.is_empty() && m[0].rows.is_empty());
    assert_eq!(m[1].output, "b");
    let want_rows: Vec<usize> = c.lack_b.iter().map(|i| i + 1).collect();
    assert_eq!(m[1].rows, want_rows);
    let want_ids: Vec<String> = want_rows.iter().map(|r| r.to_string()).collect();
    assert_eq!(m[1].ids, want_ids);
    // B's points are exactly the usable runs that have B, with their values.
    for (&p, &v) in t.output_points(1).iter().zip(t.y(1)) {
        assert!(!want_ids.contains(&t.ids()[p]));
        assert_eq!(v, fb(&t.x()[p]));
    }
}

#[test]
fn each_output_gp_is_fit_on_its_own_points() {
    let c = case();
    let (full, rep) = Surrogate::train(&full_table(&c), &opts()).unwrap();
    let (red, _) = Surrogate::train(&reduced_table(&c), &opts()).unwrap();
    assert_eq!(
        (rep.outputs[0].n_train, rep.outputs[1].n_train),
        (N - 1, N - 4)
    );
    assert_eq!(rep.n_train, N - 1);
    assert_eq!(rep.missing_outputs[1].rows.len(), 3);
    assert_eq!(full.input_bounds(), red.input_bounds());
    // B: same data in the same order, same unit cube and seed → the same GP, bit for bit.
    assert_eq!(full.hyperparameters(1), red.hyperparameters(1));
    assert_eq!(full.output_scalers()[1], red.output_scalers()[1]);
    let probes = design(25, 2, 11);
    let (mut differ_a, mut err_b) = (false, 0.0f64);
    for x in &probes {
        let a = full.predict(x).unwrap();
        let b = red.predict(x).unwrap();
        assert_eq!(a[1].mean.to_bits(), b[1].mean.to_bits());
        assert_eq!(a[1].variance.to_bits(), b[1].variance.to_bits());
        differ_a |= a[0].mean != b[0].mean;
        err_b = err_b.max((a[1].mean - fb(x)).abs());
    }
    // A used three more runs than in the reduced table, so its GP differs.
    assert!(differ_a);
    // B is still learned well from its 16 points.
    assert!(err_b < 0.02, "max |error| of B = {err_b}");
    // LOO runs over each output's own points.
    let (lf, lr) = (full.loo(), red.loo());
    assert_eq!(lf.outputs[0].ids.len(), N - 1);
    assert_eq!(lf.outputs[1].ids, lr.outputs[1].ids);
    assert_eq!(lf.outputs[1].mean, lr.outputs[1].mean);
    assert_eq!(lf.outputs[1].sd, lr.outputs[1].sd);
    assert_eq!(lf.outputs[1].ids, full.output_training_ids(1));
}

#[test]
fn model_file_round_trip_keeps_per_output_points() {
    let c = case();
    let (s, _) = Surrogate::train(&full_table(&c), &opts()).unwrap();
    let path = tmp("missing.json");
    s.save(&path).unwrap();
    let text = std::fs::read_to_string(&path).unwrap();
    assert!(text.contains("\"output_points\""));
    assert!(text.contains("\"missing_outputs\""));
    let l = Surrogate::load(&path).unwrap();
    assert_eq!(l.model_file(), s.model_file());
    assert_eq!(l.output_points(1), s.output_points(1));
    assert_eq!(l.output_points(1).len(), N - 4);
    for x in design(15, 2, 3) {
        let (a, b) = (s.predict(&x).unwrap(), l.predict(&x).unwrap());
        for o in 0..2 {
            assert_eq!(a[o].mean.to_bits(), b[o].mean.to_bits());
            assert_eq!(a[o].variance.to_bits(), b[o].variance.to_bits());
        }
    }
    // A corrupted point list (index past the end) is caught on load.
    let mut mf = s.model_file().clone();
    mf.training.output_points[1][0] = 10_000;
    let bad = tmp("missing-bad.json");
    mf.save(&bad).unwrap();
    assert!(matches!(
        Surrogate::load(&bad),
        Err(SurrogateError::ModelFile { .. })
    ));
}

#[test]
fn csv_missing_cells_merges_and_too_few_points() {
    let sp = TableSpec {
        inputs: vec!["p".into(), "q".into()],
        outputs: vec!["a".into(), "b".into()],
    };
    // r3 lacks b (its b_sd cell is empty and ignored); r4 duplicates r2's inputs and lacks b, so
    // the merged point's b is r2's alone while its a is the mean; r6 has nothing.
    let csv = "id,p,q,a,a_sd,b,b_sd,status\n\
               r1,0,0,1,0.1,10,1,ok\n\
               r2,1,0,2,0.1,20,1,ok\n\
               r3,0,1,3,0.1,,,ok\n\
               r4,1,0,4,0.1,NaN,,ok\n\
               r5,1,1,5,0.1,50,1,ok\n\
               r6,0.5,0.5,,,nan,,ok\n\
               r7,0.5,0.2,7,0.1,70,1,ok\n";
    let t = TrainingTable::from_csv_reader(csv.as_bytes(), &sp).unwrap();
    assert_eq!(t.ids(), ["r1", "r2+r4", "r3", "r5", "r7"]);
    assert_eq!(t.failed_runs().len(), 1);
    assert_eq!(t.failed_runs()[0].id, "r6");
    assert_eq!(t.missing_outputs()[1].ids, ["r3", "r4"]);
    assert_eq!(t.missing_outputs()[1].rows, [3, 4]);
    assert_eq!(t.output_points(0), [0, 1, 2, 3, 4]);
    assert_eq!(t.output_points(1), [0, 1, 3, 4]);
    // a at the merged point: mean of 2 and 4; sd² = (0.1² + 0.1²)/4 + s²/2 with s² = 2.
    assert_eq!(t.y(0)[1], 3.0);
    let sd_a = t.y_sd(0).unwrap()[1];
    assert!((sd_a - (0.02f64 / 4.0 + 1.0).sqrt()).abs() < 1e-15);
    // b at the merged point: r2's value and sd.
    assert_eq!(t.y(1), [10.0, 20.0, 50.0, 70.0]);
    assert_eq!(t.y_sd(1).unwrap()[1], 1.0);
    // An empty sd cell where the output is present is still an error.
    let bad = csv.replace("r7,0.5,0.2,7,0.1,70,1,ok", "r7,0.5,0.2,7,0.1,70,,ok");
    assert!(matches!(
        TrainingTable::from_csv_reader(bad.as_bytes(), &sp),
        Err(SurrogateError::InvalidSd { row: 7, .. })
    ));
    // b on only 3 points (< 2 inputs + 2) is an error naming the output.
    let few = csv.replace("r7,0.5,0.2,7,0.1,70,1,ok", "r7,0.5,0.2,7,0.1,,,ok");
    match TrainingTable::from_csv_reader(few.as_bytes(), &sp) {
        Err(SurrogateError::TooFewOutputRows {
            column,
            usable,
            required,
            missing,
            ..
        }) => assert_eq!((column.as_str(), usable, required, missing), ("b", 3, 4, 3)),
        other => panic!("expected TooFewOutputRows, got {other:?}"),
    }
}
