//! Bad input gives typed errors naming row and column; failed runs are reported and excluded;
//! duplicates are merged.
mod common;
use surrogates::{
    InputTransform, OutputTransform, Surrogate, SurrogateError, TableSpec, TrainOptions,
    TrainingTable,
};

fn spec(inputs: &[&str], outputs: &[&str]) -> TableSpec {
    TableSpec {
        inputs: inputs.iter().map(|s| s.to_string()).collect(),
        outputs: outputs.iter().map(|s| s.to_string()).collect(),
    }
}

fn read(csv: &str, sp: &TableSpec) -> Result<TrainingTable, SurrogateError> {
    TrainingTable::from_csv_reader(csv.as_bytes(), sp)
}

/// A valid table with `n` rows of inputs a, b and outputs y (> 1) and z.
fn good_csv(n: usize) -> String {
    let mut s = String::from("id,a,b,y,z,status\n");
    for i in 0..n {
        let a = i as f64 / n as f64;
        let b = ((i * 7) % n) as f64 / n as f64;
        s += &format!("run{i},{a},{b},{},{},ok\n", 1.5 + a + b * b, a - b);
    }
    s
}

#[test]
fn reads_a_good_table() {
    let t = read(&good_csv(10), &spec(&["a", "b"], &["y", "z"])).unwrap();
    assert_eq!(t.n_used(), 10);
    assert_eq!(t.ids()[3], "run3");
    assert!(t.failed_runs().is_empty());
    assert!(t.merged_duplicates().is_empty());
    assert!(t.y_sd(0).is_none());
}

#[test]
fn comment_lines_are_skipped() {
    let csv = format!(
        "# provenance: made by a test\n{}# a comment between rows\n",
        good_csv(10)
    );
    let t = read(&csv, &spec(&["a", "b"], &["y", "z"])).unwrap();
    assert_eq!(t.n_used(), 10);
    assert_eq!(t.ids()[0], "run0");
}

#[test]
fn ragged_row_names_the_row() {
    let mut csv = good_csv(6);
    csv += "run6,0.1,0.2,3.0\n";
    match read(&csv, &spec(&["a", "b"], &["y"])) {
        Err(SurrogateError::MalformedCsv { row, line, message }) => {
            assert_eq!(row, 7);
            assert_eq!(line, Some(8));
            assert!(
                message.contains("4 fields") && message.contains('6'),
                "{message}"
            );
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn non_numeric_value_names_row_and_column() {
    let csv = good_csv(6);
    let csv = csv.replace("run4,0.6666666666666666", "run4,zero point six");
    match read(&csv, &spec(&["a", "b"], &["y"])) {
        Err(e @ SurrogateError::NonNumeric { .. }) => {
            let SurrogateError::NonNumeric {
                row,
                ref column,
                ref value,
            } = e
            else {
                unreachable!()
            };
            assert_eq!(
                (row, column.as_str(), value.as_str()),
                (5, "a", "zero point six")
            );
            let msg = e.to_string();
            assert!(msg.contains("row 5") && msg.contains("'a'"), "{msg}");
        }
        other => panic!("{other:?}"),
    }
    // Non-numeric text in an output is an error too (not a silent failed run).
    let csv = good_csv(6).replacen(
        "run1,0.16666666666666666,0.16666666666666666,",
        "run1,0.16666666666666666,0.16666666666666666,abc",
        1,
    );
    assert!(matches!(
        read(&csv, &spec(&["a", "b"], &["y"])),
        Err(SurrogateError::NonNumeric { row: 2, .. })
    ));
}

#[test]
fn unknown_column_lists_available_columns() {
    match read(&good_csv(6), &spec(&["a", "c"], &["y"])) {
        Err(e @ SurrogateError::UnknownColumn { .. }) => {
            let msg = e.to_string();
            assert!(
                msg.contains("'c'") && msg.contains("id, a, b, y, z, status"),
                "{msg}"
            );
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn constant_input_column_is_rejected() {
    let mut csv = String::from("a,b,y\n");
    for i in 0..6 {
        csv += &format!("{},{},{}\n", i, 2.5, i * i);
    }
    match read(&csv, &spec(&["a", "b"], &["y"])) {
        Err(SurrogateError::ConstantInput {
            column,
            value,
            n_used,
        }) => {
            assert_eq!((column.as_str(), value, n_used), ("b", 2.5, 6));
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn too_few_rows() {
    match read(&good_csv(3), &spec(&["a", "b"], &["y"])) {
        Err(SurrogateError::TooFewRows {
            usable,
            required,
            n_inputs,
            ..
        }) => {
            assert_eq!((usable, required, n_inputs), (3, 4, 2));
        }
        other => panic!("{other:?}"),
    }
    // Failed runs do not count as usable.
    let csv = good_csv(5).replace("run0,0,0,1.5,0,ok", "run0,0,0,1.5,0,crashed");
    let csv = csv.replacen("run2,0.4,0.8,2.54,-0.4,ok", "run2,0.4,0.8,,-0.4,ok", 1);
    match read(&csv, &spec(&["a", "b"], &["y"])) {
        Err(SurrogateError::TooFewRows {
            usable: 3,
            failed: 2,
            ..
        }) => {}
        other => panic!("{other:?}"),
    }
}

#[test]
fn nan_and_empty_inputs_name_row_and_column() {
    for bad in ["NaN", "", "inf"] {
        let csv = good_csv(6).replacen("run3,0.5,", &format!("run3,{bad},"), 1);
        match read(&csv, &spec(&["a", "b"], &["y"])) {
            Err(SurrogateError::NonFiniteInput {
                row,
                id,
                column,
                value,
            }) => {
                assert_eq!(
                    (row, id.as_str(), column.as_str(), value.as_str()),
                    (4, "run3", "a", bad)
                );
            }
            other => panic!("{bad}: {other:?}"),
        }
    }
}

#[test]
fn failed_runs_are_reported_and_excluded() {
    let mut csv = good_csv(8);
    csv = csv.replace(
        "run2,0.25,0.75,2.3125,-0.5,ok",
        "run2,0.25,0.75,2.3125,-0.5,timeout",
    );
    csv = csv.replace(
        "run5,0.625,0.375,2.265625,0.25,ok",
        "run5,0.625,0.375,NaN,0.25,ok",
    );
    // All outputs missing: a failed run (its garbage input is never parsed).
    csv = csv.replace("run6,0.75,0.25,2.3125,0.5,ok", "run6,garbage,0.25,,nan,ok");
    csv = csv.replace(
        "run7,0.875,0.125,2.390625,0.75,ok",
        "run7,0.875,0.125,inf,0.75,ok",
    );
    let t = read(&csv, &spec(&["a", "b"], &["y", "z"])).unwrap();
    // run5 lacks only y: kept for z.
    assert_eq!(t.n_used(), 5);
    let failed: Vec<(&str, usize)> = t
        .failed_runs()
        .iter()
        .map(|f| (f.id.as_str(), f.row))
        .collect();
    assert_eq!(failed, vec![("run2", 3), ("run6", 7), ("run7", 8)]);
    assert!(t.failed_runs()[0].reason.contains("timeout"));
    assert!(t.failed_runs()[1].reason.contains("all outputs"));
    assert!(t.failed_runs()[2].reason.contains("'y' is not finite"));
    assert!(
        !t.ids()
            .iter()
            .any(|i| i == "run2" || i == "run6" || i == "run7")
    );
    let miss = t.missing_outputs();
    assert_eq!(miss.len(), 2);
    assert_eq!(
        (
            miss[0].output.as_str(),
            miss[0].ids.clone(),
            miss[0].rows.clone()
        ),
        ("y", vec!["run5".to_string()], vec![6])
    );
    assert!(miss[1].ids.is_empty());
    assert_eq!(t.output_points(0), &[0, 1, 2, 3]);
    assert_eq!(t.output_points(1), &[0, 1, 2, 3, 4]);
    assert_eq!(t.ids()[4], "run5");
    // The fit report and the model file carry them too.
    let (s, rep) = Surrogate::train(
        &t,
        &TrainOptions {
            n_starts: 10,
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(rep.failed_runs.len(), 3);
    assert_eq!(s.model_file().training.failed_runs.len(), 3);
    assert_eq!(s.n_train(), 5);
    assert_eq!((rep.outputs[0].n_train, rep.outputs[1].n_train), (4, 5));
    assert_eq!(rep.missing_outputs[0].rows, vec![6]);
    assert_eq!(s.model_file().training.missing_outputs, rep.missing_outputs);
}

#[test]
fn exact_duplicates_are_merged() {
    let mut csv = String::from("id,a,b,y,y_sd\n");
    let rows = [
        ("r1", 0.0, 0.0, 1.0, 0.1),
        ("r2", 1.0, 0.0, 2.0, 0.1),
        ("r3", 0.0, 1.0, 3.0, 0.1),
        ("r4", 1.0, 1.0, 4.0, 0.2),
        ("r5", 0.5, 0.5, 5.0, 0.3),
        ("r6", 1.0, 1.0, 6.0, 0.4),
        ("r7", 0.25, 0.75, 7.0, 0.1),
    ];
    for (id, a, b, y, sd) in rows {
        csv += &format!("{id},{a},{b},{y},{sd}\n");
    }
    let t = read(&csv, &spec(&["a", "b"], &["y"])).unwrap();
    assert_eq!(t.n_used(), 6);
    let m = t.merged_duplicates();
    assert_eq!(m.len(), 1);
    assert_eq!(m[0].ids, vec!["r4", "r6"]);
    assert_eq!(m[0].rows, vec![4, 6]);
    assert_eq!(m[0].merged_id, "r4+r6");
    let k = t.ids().iter().position(|i| i == "r4+r6").unwrap();
    assert_eq!(t.y(0)[k], 5.0);
    // sd² = (0.2² + 0.4²)/2² + s²/2 with s² = ((4−5)² + (6−5)²)/1 = 2.
    let want = ((0.04 + 0.16) / 4.0 + 2.0 / 2.0f64).sqrt();
    assert!((t.y_sd(0).unwrap()[k] - want).abs() < 1e-15);
    assert_eq!(t.source_rows()[k], vec![4, 6]);
    // Without an sd column the scatter alone is used, and non-merged points get sd 0.
    let csv2: String = csv
        .lines()
        .map(|l| l.rsplit_once(',').unwrap().0.to_string() + "\n")
        .collect();
    let t2 = read(&csv2, &spec(&["a", "b"], &["y"])).unwrap();
    let sd2 = t2.y_sd(0).unwrap();
    assert_eq!(sd2[0], 0.0);
    assert!((sd2[k] - 1.0).abs() < 1e-15);
}

#[test]
fn duplicate_ids_and_bad_sd_are_rejected() {
    let csv = good_csv(6).replace("run3,", "run1,");
    assert!(matches!(
        read(&csv, &spec(&["a", "b"], &["y"])),
        Err(SurrogateError::DuplicateId {
            first: 2,
            second: 4,
            ..
        })
    ));
    let mut csv = String::from("a,b,y,y_sd\n");
    for i in 0..6 {
        csv += &format!(
            "{},{},{},{}\n",
            i,
            (i * 5) % 6,
            i,
            if i == 2 { "-0.1" } else { "0.1" }
        );
    }
    match read(&csv, &spec(&["a", "b"], &["y"])) {
        Err(SurrogateError::InvalidSd { row, column, .. }) => {
            assert_eq!((row, column.as_str()), (3, "y_sd"))
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn transform_domain_errors_name_row_and_column() {
    let t = read(&good_csv(8), &spec(&["a", "b"], &["y", "z"])).unwrap();
    // a = 0 in run0: log10(a + 0) impossible.
    let opts = TrainOptions {
        input_transforms: vec![
            InputTransform::Log10 { offset: 0.0 },
            InputTransform::Linear,
        ],
        n_starts: 10,
        ..Default::default()
    };
    match Surrogate::train(&t, &opts) {
        Err(e @ SurrogateError::NonPositiveUnderLog { .. }) => {
            let SurrogateError::NonPositiveUnderLog {
                row,
                ref id,
                ref column,
                ..
            } = e
            else {
                unreachable!()
            };
            assert_eq!((row, id.as_str(), column.as_str()), (1, "run0", "a"));
            assert!(e.to_string().contains("log10"));
        }
        other => panic!("{other:?}"),
    }
    // With an offset it works.
    let opts = TrainOptions {
        input_transforms: vec![
            InputTransform::Log10 { offset: 0.1 },
            InputTransform::Linear,
        ],
        n_starts: 10,
        ..Default::default()
    };
    assert!(Surrogate::train(&t, &opts).is_ok());
    // z = a − b has values ≤ 0: log impossible (first such row is run0 with z = 0).
    let opts = TrainOptions {
        output_transforms: vec![OutputTransform::Identity, OutputTransform::Log],
        n_starts: 10,
        ..Default::default()
    };
    match Surrogate::train(&t, &opts) {
        Err(SurrogateError::OutputOutOfDomain {
            row,
            column,
            requirement,
            ..
        }) => {
            assert_eq!(
                (row, column.as_str(), requirement.as_str()),
                (1, "z", "y > 0")
            );
        }
        other => panic!("{other:?}"),
    }
    // y ≤ 1 under log(y − 1).
    let csv = good_csv(8).replace("run3,0.375,0.625,2.265625", "run3,0.375,0.625,0.9");
    let t = read(&csv, &spec(&["a", "b"], &["y"])).unwrap();
    let opts = TrainOptions {
        output_transforms: vec![OutputTransform::LogMinusOne],
        n_starts: 10,
        ..Default::default()
    };
    match Surrogate::train(&t, &opts) {
        Err(SurrogateError::OutputOutOfDomain {
            row,
            id,
            column,
            requirement,
            ..
        }) => {
            assert_eq!(
                (row, id.as_str(), column.as_str(), requirement.as_str()),
                (4, "run3", "y", "y > 1")
            );
        }
        other => panic!("{other:?}"),
    }
    // Wrong number of transforms.
    let opts = TrainOptions {
        output_transforms: vec![OutputTransform::Log, OutputTransform::Log],
        ..Default::default()
    };
    assert!(matches!(
        Surrogate::train(&t, &opts),
        Err(SurrogateError::InvalidOptions(_))
    ));
}

#[test]
fn spec_errors() {
    assert!(matches!(
        read(&good_csv(6), &spec(&[], &["y"])),
        Err(SurrogateError::InvalidSpec(_))
    ));
    assert!(matches!(
        read(&good_csv(6), &spec(&["a", "y"], &["y"])),
        Err(SurrogateError::DuplicateColumn { .. })
    ));
    assert!(matches!(
        read("a,a,y\n1,2,3\n", &spec(&["a"], &["y"])),
        Err(SurrogateError::DuplicateColumn { .. })
    ));
    let e = TrainingTable::from_csv_path("/nonexistent/runs.csv".as_ref(), &spec(&["a"], &["y"]))
        .unwrap_err();
    assert!(matches!(e, SurrogateError::Io { .. }));
    assert!(e.to_string().contains("/nonexistent/runs.csv"));
}
