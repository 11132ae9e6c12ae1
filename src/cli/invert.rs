//! `ejecta invert`: sample the posterior of the target properties given a surrogate and observations.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use inference::diagnostics::{QuantityDiagnostics, WarningThresholds, fraction_outside, warnings};
use inference::plot::corner::{CornerOptions, Series, corner_plot};
use inference::plot::trace::{TraceOptions, trace_plot};
use inference::summary::{QuantitySummary, format_summary, summarise_chain};
use inference::{
    EnsembleSampler, Init, LogCoordinates, LogPosterior, Observation, Parameter, ParameterSpace,
    Prior, SamplerConfig,
};
use serde::Serialize;
use surrogates::Surrogate;

use crate::invert::forward::SurrogateForward;
use crate::invert::obsfile::ObsFile;
use crate::provenance;

/// Arguments of `ejecta invert`.
#[derive(Debug, Args)]
pub struct InvertArgs {
    /// Observation file (TOML): priors, nuisance parameters, observations, surrogate path.
    #[arg(long, value_name = "FILE")]
    pub obs: PathBuf,
    /// Output folder [default: `results/<obs file stem>`].
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Seed of all sampler randomness (same seed → identical posterior.csv on any thread count).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Number of ensemble walkers (even, at least twice the number of parameters).
    #[arg(long, default_value_t = 64)]
    pub walkers: usize,
    /// Maximum number of steps; the sampler stops earlier once the chain is longer than 50 τ.
    #[arg(long, default_value_t = 10_000)]
    pub steps: usize,
    /// Surrogate model to use instead of the one named in the observation file.
    #[arg(long, value_name = "MODEL.json")]
    pub surrogate: Option<PathBuf>,
    /// Leave the emulator (GP) variance out of the likelihood, for comparison.
    #[arg(long)]
    pub no_emulator_variance: bool,
    /// Leave these observations (by `name`, comma-separated or repeated) out of the likelihood,
    /// to see what each constraint does; the file is not changed.
    #[arg(long, value_name = "NAME", value_delimiter = ',')]
    pub skip_obs: Vec<String>,
    /// Worker threads [default: all cores]; results do not depend on it.
    #[arg(long)]
    pub threads: Option<usize>,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

/// Everything `summary.json` holds.
#[derive(Serialize)]
struct SummaryFile<'a> {
    format_version: u32,
    tool_version: String,
    git_commit: &'a str,
    created_utc: String,
    observation_file: String,
    observation_sha256: &'a str,
    surrogate_file: String,
    surrogate_sha256: String,
    seed: u64,
    settings: Settings,
    n_steps: usize,
    converged: bool,
    burn_in: usize,
    thin: usize,
    n_samples: usize,
    acceptance: f64,
    tau: Vec<(String, f64)>,
    warnings: Vec<String>,
    quantities: &'a [QuantitySummary],
}

#[derive(Serialize)]
struct Settings {
    walkers: usize,
    max_steps: usize,
    emulator_variance: bool,
    skipped_observations: Vec<String>,
    sampler: SamplerConfig,
}

/// Runs `ejecta invert`.
pub fn run(args: &InvertArgs) -> Result<()> {
    if args.steps < 2 {
        bail!("--steps must be at least 2, got {}", args.steps);
    }
    super::thread_pool(args.threads)?.install(|| invert(args))
}

fn invert(args: &InvertArgs) -> Result<()> {
    let mut obs = ObsFile::load(&args.obs)?;
    skip_observations(&mut obs, &args.skip_obs)?;
    let surrogate_path = args
        .surrogate
        .clone()
        .unwrap_or_else(|| obs.surrogate_path.clone());
    if !surrogate_path.exists() {
        bail!(
            "surrogate {} does not exist (named in {}). Train one with `ejecta train --runs TABLE.csv --out {}` \
             from SPH runs (see README, \"Campaigns\"), or pass --surrogate PATH",
            surrogate_path.display(),
            args.obs.display(),
            surrogate_path.display()
        );
    }
    let surrogate = Surrogate::load(&surrogate_path)
        .with_context(|| format!("cannot load surrogate {}", surrogate_path.display()))?;
    let surrogate_sha = provenance::sha256_file(&surrogate_path)?;
    let training_box = surrogate.input_bounds();

    let (space, names) = parameter_space(&obs, &surrogate)?;
    let forward = SurrogateForward::new(surrogate, &obs, &names)?;
    let observations = observations(&obs, &forward)?;
    let obs_names: Vec<String> = obs
        .observations
        .iter()
        .map(|(o, _)| o.name.clone())
        .collect();
    let quantity_names = inference::ForwardModel::quantity_names(&forward);
    let posterior = LogPosterior::new(space.clone(), observations, forward)
        .context("invalid posterior")?
        .with_emulator_variance(!args.no_emulator_variance);

    let config = SamplerConfig {
        n_walkers: args.walkers,
        max_steps: args.steps,
        seed: args.seed,
        ..SamplerConfig::default()
    };
    let sampler = EnsembleSampler::new(config.clone());
    let bar = progress_bar(args.quiet, args.steps);
    let mut on_step = |p: &inference::Progress| {
        if p.step.is_multiple_of(50) || p.step == p.max_steps {
            bar.set_position(p.step as u64);
            let tau = p.tau_max.map_or("–".to_string(), |t| format!("{t:.0}"));
            bar.set_message(format!("acceptance {:.2}, τmax {tau}", p.acceptance));
        }
    };
    // Log-uniform parameters are sampled in ln x, where their prior is flat (see inference::reparam).
    let target = LogCoordinates::new(&posterior, &space);
    let walkers = target
        .walkers_from_prior(&space, args.walkers, args.seed, config.max_init_tries)
        .context("cannot place the walkers")?;
    let mut chain = sampler
        .run(&target, &Init::Walkers(walkers), Some(&mut on_step))
        .context("sampling failed")?;
    target.into_physical(&mut chain);
    bar.finish_and_clear();

    let summaries = summarise_chain(&chain, &names);
    let flat = chain.flat();
    let mut warn: Vec<String> = {
        let diags: Vec<QuantityDiagnostics> = summaries
            .iter()
            .take(names.len())
            .zip(&chain.tau)
            .map(|(s, &tau)| QuantityDiagnostics {
                name: &s.name,
                r_hat: s.r_hat,
                ess_bulk: s.ess_bulk,
                ess_tail: s.ess_tail,
                tau,
            })
            .collect();
        warnings(
            &diags,
            chain.n_steps,
            chain.mean_acceptance(),
            &WarningThresholds::default(),
        )
        .iter()
        .map(ToString::to_string)
        .collect()
    };
    let outside = fraction_outside(&flat.params[..training_box.len()], &training_box);
    for (name, f) in names.iter().zip(&outside) {
        if *f > 0.01 {
            warn.push(format!(
                "{name}: {:.1} % of the posterior lies outside the surrogate's training range; it extrapolates there",
                100.0 * f
            ));
        }
    }

    let out = args.out.clone().unwrap_or_else(|| default_out(&args.obs));
    std::fs::create_dir_all(&out)
        .with_context(|| format!("cannot create the output folder {}", out.display()))?;
    let header = format!(
        "# ejecta {} (commit {}), {}; obs {} sha256 {}; surrogate {} sha256 {}; seed {}; emulator variance {}; skipped observations [{}]",
        provenance::VERSION,
        provenance::GIT_COMMIT,
        provenance::now_utc_rfc3339(),
        args.obs.display(),
        obs.sha256,
        surrogate_path.display(),
        surrogate_sha,
        args.seed,
        if args.no_emulator_variance {
            "off"
        } else {
            "on"
        },
        args.skip_obs.join(", ")
    );
    provenance::write_atomic(
        &out.join("posterior.csv"),
        posterior_csv(&header, &names, &quantity_names, &flat).as_bytes(),
    )?;
    let summary = SummaryFile {
        format_version: 1,
        tool_version: format!("ejecta {}", provenance::VERSION),
        git_commit: provenance::GIT_COMMIT,
        created_utc: provenance::now_utc_rfc3339(),
        observation_file: args.obs.display().to_string(),
        observation_sha256: &obs.sha256,
        surrogate_file: surrogate_path.display().to_string(),
        surrogate_sha256: surrogate_sha,
        seed: args.seed,
        settings: Settings {
            walkers: args.walkers,
            max_steps: args.steps,
            emulator_variance: !args.no_emulator_variance,
            skipped_observations: args.skip_obs.clone(),
            sampler: config,
        },
        n_steps: chain.n_steps,
        converged: chain.converged,
        burn_in: chain.burn_in,
        thin: chain.thin,
        n_samples: flat.len(),
        acceptance: chain.mean_acceptance(),
        tau: names
            .iter()
            .cloned()
            .zip(chain.tau.iter().copied())
            .collect(),
        warnings: warn.clone(),
        quantities: &summaries,
    };
    provenance::write_atomic(
        &out.join("summary.json"),
        serde_json::to_string_pretty(&summary)?.as_bytes(),
    )?;

    figures(&out, args, &space, &names, &quantity_names, &chain, &flat)?;

    println!(
        "{} samples ({} walkers × {} steps, burn-in {}, thin {}), acceptance {:.2}, {}",
        flat.len(),
        chain.n_walkers,
        chain.n_steps,
        chain.burn_in,
        chain.thin,
        chain.mean_acceptance(),
        if chain.converged {
            "converged (≥ 50 τ)"
        } else {
            "NOT converged: chain shorter than 50 τ"
        }
    );
    println!("observations: {}", obs_names.join(", "));
    if !args.skip_obs.is_empty() {
        println!("skipped (--skip-obs): {}", args.skip_obs.join(", "));
    }
    println!("\nposterior (median +84 % −16 %, or a one-sided 95 % limit at a prior bound):");
    for (i, s) in summaries.iter().enumerate() {
        let bounds = space.parameters().get(i).map(|p| p.prior.support());
        println!("  {}", format_summary(s, bounds));
    }
    for w in &warn {
        println!("warning: {w}");
    }
    println!(
        "\nwrote {}/{{posterior.csv, summary.json, corner.png, trace.png}}",
        out.display()
    );
    Ok(())
}

/// Drops the observations named in `skip` (`--skip-obs`); every name must be an enabled
/// observation of the file, and at least one observation must remain.
fn skip_observations(obs: &mut ObsFile, skip: &[String]) -> Result<()> {
    let known: Vec<&str> = obs
        .observations
        .iter()
        .map(|(o, _)| o.name.as_str())
        .collect();
    if let Some(bad) = skip.iter().find(|n| !known.contains(&n.as_str())) {
        bail!(
            "--skip-obs {bad}: {} has no enabled observation of that name (observations: {})",
            obs.path.display(),
            known.join(", ")
        );
    }
    obs.observations.retain(|(o, _)| !skip.contains(&o.name));
    if obs.observations.is_empty() {
        bail!(
            "--skip-obs leaves no observation of {} to fit",
            obs.path.display()
        );
    }
    Ok(())
}

/// Names a nuisance parameter may not take: derived quantities and the bookkeeping columns of
/// `posterior.csv`.
const RESERVED: [&str; 7] = [
    crate::invert::forward::BULK_DENSITY,
    crate::invert::forward::MASS,
    crate::invert::forward::DELTA_V,
    "step",
    "walker",
    "log_likelihood",
    "log_posterior",
];

/// Surrogate inputs (in the surrogate's order) then nuisance parameters; every input needs a prior and
/// every prior must belong to an input.
fn parameter_space(obs: &ObsFile, surrogate: &Surrogate) -> Result<(ParameterSpace, Vec<String>)> {
    let inputs = surrogate.input_names();
    for (name, _, line) in &obs.parameters {
        if !inputs.contains(name) {
            bail!(
                "{}:{line}: key `parameters.{name}`: not an input of the surrogate (inputs: {}); \
                 move it to [nuisance.{name}] or remove it",
                obs.path.display(),
                inputs.join(", ")
            );
        }
    }
    let mut params = Vec::new();
    for name in inputs {
        let Some((_, prior, _)) = obs.parameters.iter().find(|(n, _, _)| n == name) else {
            bail!(
                "{}: surrogate input `{name}` has no prior: add a [parameters.{name}] table",
                obs.path.display()
            );
        };
        let line = obs.parameter_line(name).unwrap_or(0);
        params.push(
            Parameter::new(name.clone(), prior.clone()).with_context(|| {
                format!("{}:{line}: key `parameters.{name}`", obs.path.display())
            })?,
        );
    }
    let taken: Vec<&str> = surrogate
        .output_names()
        .iter()
        .map(String::as_str)
        .chain(RESERVED)
        .collect();
    for (name, prior) in &obs.nuisance {
        if taken.contains(&name.as_str()) {
            bail!(
                "{}: key `nuisance.{name}`: the name is already a surrogate output, a derived quantity or a \
                 column of posterior.csv; rename the parameter",
                obs.path.display()
            );
        }
        params.push(
            Parameter::new(name.clone(), prior.clone())
                .with_context(|| format!("{}: key `nuisance.{name}`", obs.path.display()))?,
        );
    }
    let names = params.iter().map(|p| p.name.clone()).collect();
    Ok((ParameterSpace::new(params)?, names))
}

fn observations(obs: &ObsFile, forward: &SurrogateForward) -> Result<Vec<Observation>> {
    let names = inference::ForwardModel::quantity_names(forward);
    obs.observations
        .iter()
        .enumerate()
        .map(|(i, (o, line))| {
            let Some(quantity_index) = names.iter().position(|n| *n == o.quantity) else {
                let why = forward.explain_missing(&o.quantity).unwrap_or_default();
                bail!(
                    "{}:{line}: key `observations[{}].quantity`: {why}",
                    obs.path.display(),
                    i + 1
                );
            };
            Ok(Observation {
                name: o.name.clone(),
                quantity_index,
                likelihood: o.likelihood.clone(),
                model_sigma: o.model_sigma,
            })
        })
        .collect()
}

/// Corner plot of the parameters plus the derived bulk density, and trace plot of the parameters.
fn figures(
    out: &Path,
    args: &InvertArgs,
    space: &ParameterSpace,
    names: &[String],
    quantity_names: &[String],
    chain: &inference::Chain,
    flat: &inference::FlatSamples,
) -> Result<()> {
    let mut cols = names.to_vec();
    let mut columns = flat.params.clone();
    let mut ranges = space.plot_ranges();
    let mut log_scale: Vec<bool> = space
        .parameters()
        .iter()
        .map(|p| matches!(p.prior, Prior::LogUniform { .. }))
        .collect();
    if let Some(b) = quantity_names
        .iter()
        .position(|q| q == crate::invert::forward::BULK_DENSITY)
    {
        cols.push(quantity_names[b].clone());
        columns.push(flat.blobs[b].clone());
        ranges.push((f64::NAN, f64::NAN));
        log_scale.push(false);
    }
    let label = if args.no_emulator_variance {
        "without emulator variance"
    } else {
        "with emulator variance"
    };
    corner_plot(
        &out.join("corner.png"),
        &cols,
        &Series {
            label,
            columns: &columns,
        },
        None,
        &CornerOptions {
            ranges: Some(ranges),
            log_scale: log_scale.clone(),
            title: Some(if args.skip_obs.is_empty() {
                format!("posterior given {}", args.obs.display())
            } else {
                format!(
                    "posterior given {} without {}",
                    args.obs.display(),
                    args.skip_obs.join(", ")
                )
            }),
            ..CornerOptions::default()
        },
    )?;
    let traces: Vec<Vec<Vec<f64>>> = (0..names.len())
        .map(|k| chain.param_series_full(k))
        .collect();
    trace_plot(
        &out.join("trace.png"),
        names,
        &traces,
        &TraceOptions {
            burn_in: Some(chain.burn_in),
            log_scale: log_scale[..names.len()].to_vec(),
            ..TraceOptions::default()
        },
    )?;
    Ok(())
}

fn default_out(obs: &Path) -> PathBuf {
    let stem = obs
        .file_stem()
        .map_or_else(|| "invert".into(), |s| s.to_string_lossy().into_owned());
    PathBuf::from("results").join(stem)
}

fn progress_bar(quiet: bool, steps: usize) -> ProgressBar {
    if quiet {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::new(steps as u64);
    bar.set_style(
        ProgressStyle::with_template(
            "sampling [{elapsed_precise}] {bar:30} step {pos}/{len} (ETA {eta}) {msg}",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    bar
}

/// One row per retained sample: step, walker, parameters, predicted quantities, ln L, ln posterior.
fn posterior_csv(
    header: &str,
    names: &[String],
    quantities: &[String],
    flat: &inference::FlatSamples,
) -> String {
    let mut s = String::with_capacity(64 * flat.len() * (names.len() + quantities.len()));
    let _ = writeln!(s, "{header}");
    let mut cols = vec!["step".to_string(), "walker".to_string()];
    cols.extend(names.iter().cloned());
    cols.extend(quantities.iter().cloned());
    cols.push("log_likelihood".into());
    cols.push("log_posterior".into());
    let _ = writeln!(s, "{}", cols.join(","));
    for i in 0..flat.len() {
        let _ = write!(s, "{},{}", flat.step[i], flat.walker[i]);
        for c in flat.params.iter().chain(&flat.blobs) {
            let _ = write!(s, ",{}", c[i]);
        }
        let _ = writeln!(s, ",{},{}", flat.ln_likelihood[i], flat.ln_posterior[i]);
    }
    s
}
