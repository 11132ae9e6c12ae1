//! Persistence: bit-identical predictions after save/load, version checks, provenance, SHA-256;
//! batch prediction bitwise equal to single predictions.
mod common;
use common::*;
use std::path::PathBuf;
use surrogates::{
    InputTransform, KernelKind, MeanKind, OutputTransform, Provenance, Surrogate, SurrogateError,
    TrainOptions, TrainingTable, sha256_file,
};

fn tmp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("surrogates-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

fn trained(kernel: KernelKind, mean: MeanKind) -> Surrogate {
    let u = design(45, 3, 17);
    let x: Vec<Vec<f64>> = u
        .iter()
        .map(|r| vec![10f64.powf(3.0 * r[0]), r[1], 5.0 * r[2]])
        .collect();
    let z = normals(45, 1);
    let y: Vec<Vec<f64>> = u
        .iter()
        .zip(&z)
        .map(|(r, e)| {
            let a = (3.0 * r[0]).sin() + r[1] * r[2];
            vec![a + 0.01 * e, (0.4 * a).exp(), 1.0 + (a - 0.2 * r[1]).exp()]
        })
        .collect();
    let sd = vec![
        Some(vec![0.01; 45]),
        None,
        Some((0..45).map(|i| 0.001 * (1 + i % 4) as f64).collect()),
    ];
    let spec = surrogates::TableSpec {
        inputs: names("x", 3),
        outputs: vec!["a".into(), "b".into(), "beta".into()],
    };
    let t = TrainingTable::from_rows(&spec, None, x, y, Some(sd)).unwrap();
    let opts = TrainOptions {
        kernel,
        mean,
        seed: 42,
        n_starts: 10,
        input_transforms: vec![
            InputTransform::Log10 { offset: 0.0 },
            InputTransform::Linear,
            InputTransform::Linear,
        ],
        output_transforms: vec![
            OutputTransform::Identity,
            OutputTransform::Log,
            OutputTransform::LogMinusOne,
        ],
        input_units: vec!["m/s".into(), "".into(), "deg".into()],
        output_units: vec!["kg".into(), "".into(), "1".into()],
        provenance: Provenance {
            table_path: "runs.csv".into(),
            table_sha256: "00".repeat(32),
            tool_version: "0.1.0".into(),
            git_commit: Some("abc123".into()),
            created_utc: "2025-01-01T00:00:00Z".into(),
            seed: 0,
        },
        ..Default::default()
    };
    Surrogate::train(&t, &opts).unwrap().0
}

fn probe_points() -> Vec<Vec<f64>> {
    design(60, 3, 99)
        .iter()
        .map(|r| vec![10f64.powf(3.2 * r[0] - 0.1), 1.2 * r[1] - 0.1, 5.0 * r[2]])
        .collect()
}

fn bits(p: &surrogates::Prediction) -> [u64; 6] {
    [
        p.mean,
        p.variance,
        p.median,
        p.z_mean,
        p.z_variance,
        p.z_noise_variance,
    ]
    .map(f64::to_bits)
}

#[test]
fn save_load_round_trip_is_bit_identical() {
    for (kernel, mean) in [
        (KernelKind::Matern52, MeanKind::Constant),
        (KernelKind::SquaredExponential, MeanKind::Linear),
    ] {
        let s = trained(kernel, mean);
        let path = tmp(&format!("model-{kernel:?}-{mean:?}.json"));
        s.save(&path).unwrap();
        let l = Surrogate::load(&path).unwrap();
        assert_eq!(l.model_file(), s.model_file());
        assert_eq!(l.provenance().seed, 42);
        assert_eq!(l.provenance().git_commit.as_deref(), Some("abc123"));
        assert_eq!(l.input_units(), vec!["m/s", "", "deg"]);
        assert_eq!(l.input_names(), s.input_names());
        assert_eq!(l.input_bounds(), s.input_bounds());
        for x in probe_points() {
            let a = s.predict(&x).unwrap();
            let b = l.predict(&x).unwrap();
            for o in 0..3 {
                assert_eq!(
                    bits(&a[o]),
                    bits(&b[o]),
                    "{kernel:?} {mean:?} x={x:?} o={o}"
                );
            }
            let ga = s.predict_with_gradients(&x).unwrap();
            let gb = l.predict_with_gradients(&x).unwrap();
            for o in 0..3 {
                for j in 0..3 {
                    assert_eq!(ga[o].mean[j].to_bits(), gb[o].mean[j].to_bits());
                    assert_eq!(ga[o].variance[j].to_bits(), gb[o].variance[j].to_bits());
                }
            }
        }
        let la = s.loo();
        let lb = l.loo();
        assert_eq!(la, lb);
        // Saving the loaded model gives the same bytes.
        let path2 = tmp(&format!("model2-{kernel:?}-{mean:?}.json"));
        l.save(&path2).unwrap();
        assert_eq!(
            std::fs::read(&path).unwrap(),
            std::fs::read(&path2).unwrap()
        );
        // No temporary file left behind.
        let leftovers: Vec<_> = std::fs::read_dir(path.parent().unwrap())
            .unwrap()
            .filter_map(|e| e.ok())
            .filter(|e| e.file_name().to_string_lossy().ends_with(".tmp"))
            .collect();
        assert!(leftovers.is_empty());
    }
}

#[test]
fn batch_prediction_equals_single_predictions_bitwise() {
    let s = trained(KernelKind::Matern52, MeanKind::Linear);
    let pts = probe_points();
    let batch = s.predict_batch(&pts).unwrap();
    let mut scratch = s.scratch();
    let mut out = s.predict(&pts[0]).unwrap();
    for (x, b) in pts.iter().zip(&batch) {
        let single = s.predict(x).unwrap();
        s.predict_into(x, &mut scratch, &mut out).unwrap();
        for o in 0..3 {
            assert_eq!(bits(&single[o]), bits(&b[o]));
            assert_eq!(bits(&out[o]), bits(&b[o]));
        }
    }
    // Errors propagate from the batch.
    let mut bad = pts.clone();
    bad[7] = vec![-1.0, 0.5, 0.5];
    assert!(matches!(
        s.predict_batch(&bad),
        Err(SurrogateError::InvalidPredictionInput { .. })
    ));
    assert!(matches!(
        s.predict(&[1.0, 2.0]),
        Err(SurrogateError::DimensionMismatch {
            expected: 3,
            got: 2
        })
    ));
    assert!(matches!(
        s.predict(&[1.0, f64::NAN, 2.0]),
        Err(SurrogateError::InvalidPredictionInput { .. })
    ));
}

#[test]
fn unknown_version_and_foreign_files_are_rejected() {
    let s = trained(KernelKind::Matern52, MeanKind::Constant);
    let path = tmp("v.json");
    s.save(&path).unwrap();
    let text = std::fs::read_to_string(&path).unwrap();
    assert!(text.contains("\"format_version\": 2"));
    let v99 = tmp("v99.json");
    std::fs::write(
        &v99,
        text.replace("\"format_version\": 2", "\"format_version\": 99"),
    )
    .unwrap();
    match Surrogate::load(&v99) {
        Err(SurrogateError::UnsupportedVersion {
            found, supported, ..
        }) => {
            assert_eq!(found, "99");
            assert_eq!(supported, 2);
        }
        other => panic!("expected UnsupportedVersion, got {other:?}"),
    }
    let foreign = tmp("foreign.json");
    std::fs::write(&foreign, "{\"hello\": 1}").unwrap();
    assert!(matches!(
        Surrogate::load(&foreign),
        Err(SurrogateError::ModelFile { .. })
    ));
    let garbage = tmp("garbage.json");
    std::fs::write(&garbage, "not json").unwrap();
    assert!(matches!(
        Surrogate::load(&garbage),
        Err(SurrogateError::ModelFile { .. })
    ));
    assert!(matches!(
        Surrogate::load(&tmp("missing.json")),
        Err(SurrogateError::Io { .. })
    ));
    // A corrupted payload (negative lengthscale) is caught by validation.
    let bad = tmp("bad.json");
    let mut mf = s.model_file().clone();
    mf.outputs[0].hyperparameters.lengthscales[0] = -1.0;
    mf.save(&bad).unwrap();
    assert!(matches!(
        Surrogate::load(&bad),
        Err(SurrogateError::ModelFile { .. })
    ));
}

#[test]
fn sha256_of_known_content() {
    let p = tmp("abc.txt");
    std::fs::write(&p, b"abc").unwrap();
    assert_eq!(
        sha256_file(&p).unwrap(),
        "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
    );
    let e = tmp("empty.txt");
    std::fs::write(&e, b"").unwrap();
    assert_eq!(
        sha256_file(&e).unwrap(),
        "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855"
    );
}

#[test]
fn training_is_deterministic_for_a_seed() {
    let a = trained(KernelKind::Matern52, MeanKind::Constant);
    let b = trained(KernelKind::Matern52, MeanKind::Constant);
    assert_eq!(a.model_file(), b.model_file());
}

/// A version-1 file (every output on every point; no `output_points`, no `missing_outputs`)
/// still loads, predicts bit-identically and is upgraded to version 2.
#[test]
fn version_1_files_load_and_predict_identically() {
    let s = trained(KernelKind::Matern52, MeanKind::Constant);
    let mut v: serde_json::Value =
        serde_json::from_str(&s.model_file().to_json().unwrap()).unwrap();
    v["format_version"] = serde_json::json!(1);
    let t = v["training"].as_object_mut().unwrap();
    assert!(t.remove("output_points").is_some());
    assert!(t.remove("missing_outputs").is_some());
    let path = tmp("v1.json");
    std::fs::write(&path, serde_json::to_string(&v).unwrap()).unwrap();
    let l = Surrogate::load(&path).unwrap();
    assert_eq!(l.model_file().format_version, 2);
    for o in 0..3 {
        assert_eq!(l.output_points(o), (0..45).collect::<Vec<_>>().as_slice());
    }
    for x in probe_points() {
        let a = s.predict(&x).unwrap();
        let b = l.predict(&x).unwrap();
        for o in 0..3 {
            assert_eq!(bits(&a[o]), bits(&b[o]));
        }
    }
}
