//! Renders example corner and trace plots to the temp dir and checks they are decodable PNGs of the
//! expected size.

use std::path::{Path, PathBuf};

use inference::plot::corner::{CornerOptions, Series, corner_plot};
use inference::plot::trace::{TraceOptions, trace_plot};
use rand::SeedableRng;
use rand::rngs::StdRng;
use rand_distr::{Distribution, StandardNormal};

fn out_dir() -> PathBuf {
    let d = std::env::temp_dir().join("inference-plot-tests");
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn png_size(path: &Path) -> (u32, u32) {
    let file = std::fs::File::open(path).unwrap();
    let mut reader = png::Decoder::new(std::io::BufReader::new(file))
        .read_info()
        .unwrap();
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).unwrap();
    // A blank image would be a failed drawing: require some non-white pixels.
    assert!(buf[..info.buffer_size()].iter().any(|&b| b < 128));
    (info.width, info.height)
}

/// Samples of (density, porosity, cohesion [log-normal], derived = density·(1 − porosity)).
fn samples(n: usize, seed: u64, shift: f64) -> Vec<Vec<f64>> {
    let mut rng = StdRng::seed_from_u64(seed);
    let mut cols: Vec<Vec<f64>> = (0..4).map(|_| Vec::with_capacity(n)).collect();
    for _ in 0..n {
        let z: [f64; 3] = [
            StandardNormal.sample(&mut rng),
            StandardNormal.sample(&mut rng),
            StandardNormal.sample(&mut rng),
        ];
        let rho = 3000.0 + 150.0 * z[0] + shift;
        let phi = (0.4 + 0.05 * (0.7 * z[0] + 0.714 * z[1])).clamp(0.0, 0.99);
        let c = 10f64.powf(1.0 + 0.5 * z[2]);
        cols[0].push(rho);
        cols[1].push(phi);
        cols[2].push(c);
        cols[3].push(rho * (1.0 - phi));
    }
    cols
}

fn names() -> Vec<String> {
    [
        "grain_density_kgm3",
        "porosity",
        "cohesion_pa",
        "bulk_density_kgm3",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect()
}

#[test]
fn corner_plot_with_overlay_log_axis_and_truths() {
    let a = samples(4000, 1, 0.0);
    let b = samples(4000, 2, 150.0);
    let opts = CornerOptions {
        ranges: Some(vec![
            (2400.0, 3600.0),
            (0.2, 0.6),
            (0.1, 1000.0),
            (f64::NAN, f64::NAN),
        ]),
        log_scale: vec![false, false, true, false],
        truths: Some(vec![Some(3000.0), Some(0.4), None, Some(1800.0)]),
        title: Some("example posterior".into()),
        ..CornerOptions::default()
    };
    let path = out_dir().join("corner.png");
    corner_plot(
        &path,
        &names(),
        &Series {
            label: "with emulator variance",
            columns: &a,
        },
        Some(&Series {
            label: "without emulator variance",
            columns: &b,
        }),
        &opts,
    )
    .unwrap();
    assert_eq!(png_size(&path), (4 * 240 + 20, 4 * 240 + 40));
    assert!(!out_dir().join("corner.tmp.png").exists());
}

#[test]
fn corner_plot_falls_back_to_points_for_few_samples() {
    let a = samples(120, 3, 0.0);
    let path = out_dir().join("corner_few.png");
    let opts = CornerOptions {
        panel_px: 200,
        ..CornerOptions::default()
    };
    corner_plot(
        &path,
        &names()[..2],
        &Series {
            label: "posterior",
            columns: &a[..2],
        },
        None,
        &opts,
    )
    .unwrap();
    assert_eq!(png_size(&path), (2 * 200 + 20, 2 * 200 + 40));
    let bad = corner_plot(
        &path,
        &names(),
        &Series {
            label: "posterior",
            columns: &a[..2],
        },
        None,
        &opts,
    );
    assert!(bad.is_err());
    // One column, log axis whose prior range starts at 0 (falls back to the data range).
    let single = out_dir().join("corner_single.png");
    let opts = CornerOptions {
        ranges: Some(vec![(0.0, 1000.0)]),
        log_scale: vec![true],
        ..CornerOptions::default()
    };
    corner_plot(
        &single,
        &names()[2..3],
        &Series {
            label: "posterior",
            columns: &a[2..3],
        },
        None,
        &opts,
    )
    .unwrap();
    assert_eq!(png_size(&single), (240 + 20, 240 + 40));
}

#[test]
fn trace_plot_marks_burn_in() {
    let mut rng = StdRng::seed_from_u64(4);
    // Walkers relaxing from a spread start towards 0 (AR(1)).
    let chains: Vec<Vec<Vec<f64>>> = (0..2)
        .map(|q| {
            (0..16)
                .map(|w| {
                    let mut x = 5.0 * (w as f64 - 8.0) + q as f64;
                    (0..3000)
                        .map(|_| {
                            let e: f64 = StandardNormal.sample(&mut rng);
                            x = 0.98 * x + 0.2 * e;
                            if q == 1 { 10f64.powf(x / 10.0) } else { x }
                        })
                        .collect()
                })
                .collect()
        })
        .collect();
    let path = out_dir().join("trace.png");
    let opts = TraceOptions {
        burn_in: Some(400),
        log_scale: vec![false, true],
        ..TraceOptions::default()
    };
    trace_plot(&path, &names()[..2], &chains, &opts).unwrap();
    assert_eq!(png_size(&path), (1000, 2 * 160));
}
