//! `ejecta train`: fit Gaussian-process surrogates to a training table and report leave-one-out checks.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use clap::Args;
use surrogates::{
    InputTransform, KernelKind, MeanKind, OutputTransform, Provenance, Surrogate, TableSpec,
    TrainOptions, TrainingTable,
};

use crate::plot::loo::{LooPanel, loo_figure};
use crate::provenance;

/// Default inputs: the five target properties varied by Raducan et al. 2024 (Table 1).
pub const DEFAULT_INPUTS: &str =
    "cohesion_pa,friction,porosity,boulder_fraction,grain_density_kgm3";
/// Default outputs: momentum enhancement, ejecta-cone opening angle, ejected mass.
pub const DEFAULT_OUTPUTS: &str = "beta,cone_angle_deg,ejecta_mass_kg";

/// Transforms used when `--transform` does not name a column: cohesion spans 0–500 Pa, so it is
/// modelled in log10(Y0 + 1 Pa); β ≥ 1 in ln(β − 1); ejected mass, positive over decades, in ln.
const DEFAULT_TRANSFORMS: &[(&str, &str)] = &[
    ("cohesion_pa", "log10:1"),
    ("beta", "log_minus_one"),
    ("ejecta_mass_kg", "log"),
];

/// Arguments of `ejecta train`.
#[derive(Debug, Args)]
pub struct TrainArgs {
    /// Training table (CSV, header row, one row per SPH run; optional `id`, `status` and `<output>_sd` columns).
    #[arg(long, value_name = "TABLE.csv")]
    pub runs: PathBuf,
    /// Where to write the model (JSON); `MODEL.loo.csv` and `MODEL.loo.png` are written beside it.
    #[arg(long, value_name = "MODEL.json")]
    pub out: PathBuf,
    /// Input columns, comma-separated.
    #[arg(long, value_delimiter = ',', default_value = DEFAULT_INPUTS)]
    pub inputs: Vec<String>,
    /// Output columns, comma-separated; one GP is fitted per output.
    #[arg(long, value_delimiter = ',', default_value = DEFAULT_OUTPUTS)]
    pub outputs: Vec<String>,
    /// Covariance kernel: `matern52` (ARD Matérn 5/2) or `se` (ARD squared exponential; also
    /// `squared_exponential`).
    #[arg(long, default_value = "matern52")]
    pub kernel: String,
    /// GP mean function: `constant` or `linear` (in the unit-cube inputs).
    #[arg(long, default_value = "constant")]
    pub mean: String,
    /// Seed of the optimiser's multi-start design (recorded in the model).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Number of optimiser starts per output (at least 10).
    #[arg(long, default_value_t = 16)]
    pub starts: usize,
    /// Per-column transform, repeatable: `COLUMN=SPEC`. Inputs: `linear`, `log10`, `log10:OFFSET`
    /// (log10(x + OFFSET)); outputs: `identity`, `log`, `log_minus_one`, `log:OFFSET` (ln(y + OFFSET)). Defaults: cohesion_pa=log10:1,
    /// beta=log_minus_one, ejecta_mass_kg=log, everything else linear/identity.
    #[arg(long = "transform", value_name = "COLUMN=SPEC")]
    pub transforms: Vec<String>,
}

/// Runs `ejecta train`.
pub fn run(args: &TrainArgs) -> Result<()> {
    if args.starts < 10 {
        bail!("--starts must be at least 10, got {}", args.starts);
    }
    let kernel: KernelKind = args.kernel.parse().map_err(anyhow::Error::msg)?;
    let mean: MeanKind = args.mean.parse().map_err(anyhow::Error::msg)?;
    let overrides = parse_transforms(&args.transforms, &args.inputs, &args.outputs)?;
    let loo_csv = sibling(&args.out, "loo.csv");
    let loo_png = sibling(&args.out, "loo.png");
    for out in [&args.out, &loo_csv, &loo_png] {
        provenance::ensure_distinct(out, &[&args.runs])?;
    }
    let pick = |col: &str| -> Option<String> {
        overrides
            .iter()
            .find(|(c, _)| c == col)
            .map(|(_, s)| s.clone())
            .or_else(|| {
                DEFAULT_TRANSFORMS
                    .iter()
                    .find(|(c, _)| *c == col)
                    .map(|(_, s)| s.to_string())
            })
    };
    let input_transforms = args
        .inputs
        .iter()
        .map(|c| match pick(c) {
            Some(s) => s
                .parse::<InputTransform>()
                .map_err(|e| anyhow::anyhow!("--transform {c}: {e}")),
            None => Ok(InputTransform::Linear),
        })
        .collect::<Result<Vec<_>>>()?;
    let output_transforms = args
        .outputs
        .iter()
        .map(|c| match pick(c) {
            Some(s) => s
                .parse::<OutputTransform>()
                .map_err(|e| anyhow::anyhow!("--transform {c}: {e}")),
            None => Ok(OutputTransform::Identity),
        })
        .collect::<Result<Vec<_>>>()?;

    let spec = TableSpec {
        inputs: args.inputs.clone(),
        outputs: args.outputs.clone(),
    };
    let table = TrainingTable::from_csv_path(&args.runs, &spec)
        .with_context(|| format!("cannot use training table {}", args.runs.display()))?;
    report_table(&table);

    let opts = TrainOptions {
        kernel,
        mean,
        seed: args.seed,
        n_starts: args.starts,
        input_transforms,
        output_transforms,
        input_units: args.inputs.iter().map(|c| unit_of(c).to_string()).collect(),
        output_units: args
            .outputs
            .iter()
            .map(|c| unit_of(c).to_string())
            .collect(),
        provenance: Provenance {
            table_path: args.runs.display().to_string(),
            table_sha256: provenance::sha256_file(&args.runs)?,
            tool_version: format!("ejecta {}", provenance::VERSION),
            git_commit: Some(provenance::GIT_COMMIT.to_string()),
            created_utc: provenance::now_utc_rfc3339(),
            seed: args.seed,
        },
        ..TrainOptions::default()
    };
    let started = std::time::Instant::now();
    let (model, report) =
        Surrogate::train(&table, &opts).context("fitting the surrogate failed")?;
    let fit_s = started.elapsed().as_secs_f64();
    // The figure and the LOO table first, the model last: a failure leaves no model behind.
    let loo = model.loo();
    let panels: Vec<LooPanel> = loo
        .outputs
        .iter()
        .map(|o| LooPanel {
            name: &o.name,
            actual: &o.actual,
            mean: &o.mean,
            sd: &o.sd,
            rmse: o.rmse,
            q2: o.q2,
            coverage95: o.coverage95,
        })
        .collect();
    loo_figure(&loo_png, &panels)?;
    provenance::write_atomic(&loo_csv, loo_table(&model, &loo).as_bytes())?;
    model
        .save(&args.out)
        .with_context(|| format!("cannot write model {}", args.out.display()))?;

    println!(
        "fitted {} output(s) on {} runs × {} inputs in {:.2} s (kernel {}, mean {}, seed {})",
        args.outputs.len(),
        model.n_train(),
        args.inputs.len(),
        fit_s,
        args.kernel,
        args.mean,
        args.seed
    );
    for (fit, l) in report.outputs.iter().zip(&loo.outputs) {
        println!(
            "\n[{}] {} of {} training points",
            fit.name,
            fit.n_train,
            model.n_train()
        );
        let ls: Vec<String> = args
            .inputs
            .iter()
            .zip(&fit.lengthscales)
            .map(|(n, v)| format!("{n}={v:.3}"))
            .collect();
        println!("  lengthscales (unit cube): {}", ls.join(", "));
        println!(
            "  signal sd {:.3e}, noise sd {:.3e} (standardised units), jitter {:.1e}, log marginal likelihood {:.2}",
            fit.signal_variance.sqrt(),
            fit.noise_variance.sqrt(),
            fit.jitter,
            fit.log_marginal_likelihood
        );
        println!(
            "  LOO: RMSE {:.4e}, Q² {:.3}, coverage 68 % {:.2}, 95 % {:.2}",
            l.rmse, l.q2, l.coverage68, l.coverage95
        );
        for w in &fit.warnings {
            println!("  warning: {w}");
        }
    }
    println!(
        "\nwrote {}, {}, {}",
        args.out.display(),
        loo_csv.display(),
        loo_png.display()
    );
    Ok(())
}

/// Prints failed runs, missing outputs and merged runs, so nothing leaves the fit silently.
fn report_table(table: &TrainingTable) {
    let failed = table.failed_runs();
    println!(
        "training table: {} rows read, {} used, {} failed",
        table.n_rows_read(),
        table.n_used(),
        failed.len()
    );
    for f in failed {
        println!("  excluded run {} (row {}): {}", f.id, f.row, f.reason);
    }
    for miss in table.missing_outputs() {
        if miss.ids.is_empty() {
            continue;
        }
        let runs: Vec<String> = miss
            .ids
            .iter()
            .zip(&miss.rows)
            .map(|(id, row)| format!("{id} (row {row})"))
            .collect();
        println!(
            "  output {} missing (empty/NaN) in {} run(s), excluded from its fit only: {}",
            miss.output,
            miss.ids.len(),
            runs.join(", ")
        );
    }
    for m in table.merged_duplicates() {
        println!(
            "  merged duplicate inputs: runs {} → {}",
            m.ids.join(", "),
            m.merged_id
        );
    }
}

/// `COLUMN=SPEC` pairs; the column must be one of the chosen inputs or outputs.
fn parse_transforms(
    raw: &[String],
    inputs: &[String],
    outputs: &[String],
) -> Result<Vec<(String, String)>> {
    let pairs: Vec<(String, String)> = raw
        .iter()
        .map(|s| {
            let (c, spec) = s
                .split_once('=')
                .with_context(|| format!("--transform `{s}`: expected COLUMN=SPEC"))?;
            let c = c.trim();
            if !inputs.iter().chain(outputs).any(|x| x == c) {
                bail!("--transform `{s}`: `{c}` is not among --inputs or --outputs");
            }
            Ok((c.to_string(), spec.trim().to_string()))
        })
        .collect::<Result<_>>()?;
    for (i, (c, _)) in pairs.iter().enumerate() {
        if pairs[..i].iter().any(|(d, _)| d == c) {
            bail!("--transform given twice for `{c}`");
        }
    }
    Ok(pairs)
}

/// Unit of a column from its name's suffix (the project's naming convention), `1` when dimensionless.
pub fn unit_of(column: &str) -> &'static str {
    const SUFFIXES: &[(&str, &str)] = &[
        ("_pa", "Pa"),
        ("_kgm3", "kg/m^3"),
        ("_kg", "kg"),
        ("_deg", "deg"),
        ("_mps", "m/s"),
        ("_m_s", "m/s"),
        ("_m3", "m^3"),
        ("_m", "m"),
        ("_s", "s"),
    ];
    SUFFIXES
        .iter()
        .find(|(s, _)| column.ends_with(s))
        .map_or("1", |(_, u)| u)
}

/// `dir/model.json` → `dir/model.<ext>`.
pub fn sibling(model: &Path, ext: &str) -> PathBuf {
    model.with_extension(ext)
}

fn loo_table(model: &Surrogate, loo: &surrogates::LooReport) -> String {
    let p = model.provenance();
    let mut s = String::new();
    let _ = writeln!(
        s,
        "# leave-one-out predictions; {} (commit {}), table {} sha256 {}, seed {}, {}",
        p.tool_version,
        p.git_commit.as_deref().unwrap_or("unknown"),
        p.table_path,
        p.table_sha256,
        p.seed,
        p.created_utc
    );
    s.push_str("output,id,actual,loo_mean,loo_sd,standardised_residual\n");
    for o in &loo.outputs {
        for i in 0..o.actual.len() {
            let _ = writeln!(
                s,
                "{},{},{},{},{},{}",
                o.name, o.ids[i], o.actual[i], o.mean[i], o.sd[i], o.standardised[i]
            );
        }
    }
    s
}
