//! `ejecta campaign`: plan a design of SPH runs, run it locally or as a SLURM job array
//! (resumable), and collect the training table for `ejecta train`.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};

use crate::campaign::plan::{CampaignDir, plan};
use crate::campaign::runner::{LocalOptions, Outcome, SUMMARY_FILE, run_local, run_one};
use crate::campaign::slurm::{SlurmOptions, submit, write_job_file};
use crate::campaign::{collect, run_dir, run_id, tabulate};

/// Plan, run and collect campaigns of SPH runs (see docs/campaigns.md).
#[derive(Debug, clap::Args)]
pub struct CampaignArgs {
    /// What to do.
    #[command(subcommand)]
    pub cmd: CampaignCommand,
}

/// The campaign subcommands.
#[derive(Debug, clap::Subcommand)]
pub enum CampaignCommand {
    /// Write the design (`DIR/design.csv`) and one scenario per run (`DIR/runs/NNNN/scenario.toml`).
    Plan {
        /// Campaign file (TOML): base scenario, seed, design, runs, parameters, outputs.
        campaign: PathBuf,
        /// Campaign folder to create. Planning the same campaign again is harmless; a
        /// different design is refused.
        #[arg(long, value_name = "DIR")]
        out: PathBuf,
    },
    /// Run every unfinished run locally; safe to stop at any moment and run again.
    Run {
        /// Planned campaign folder.
        dir: PathBuf,
        /// Runs at the same time (default: cores / `[run] threads_per_run`, which defaults
        /// to 1). Each run gets `[run] threads_per_run` threads, else cores / jobs.
        #[arg(long)]
        jobs: Option<usize>,
        /// Run failed runs again (default: they are skipped).
        #[arg(long)]
        retry_failed: bool,
        /// No progress bar and no final report on stderr.
        #[arg(long)]
        quiet: bool,
    },
    /// Run (or resume) one run: what each SLURM array task calls.
    RunOne {
        /// Planned campaign folder.
        dir: PathBuf,
        /// Run index (the NNNN of `runs/NNNN`).
        #[arg(long)]
        index: usize,
        /// Worker threads (default: `[run] threads_per_run`, else all cores).
        #[arg(long)]
        threads: Option<usize>,
        /// Run it again if it failed before (default: a failed run is left as it is).
        #[arg(long)]
        retry_failed: bool,
    },
    /// Write a table of finished runs made outside a campaign (any `ejecta simulate` output
    /// folders): one row per folder with the β, ejected-mass, cone and target columns of its
    /// `summary.toml`, any `--column`, and provenance; for `ejecta plot runs` and `ejecta train`.
    Tabulate {
        /// Run folders, each with the `summary.toml` of a finished run; rows follow this order
        /// and each row's id is the folder's name (which must be unique).
        #[arg(required = true, value_name = "RUN_DIR")]
        runs: Vec<PathBuf>,
        /// Another column, repeatable: `NAME=KEY`, KEY a dotted key path into `summary.toml`,
        /// e.g. `cohesion_pa=settings.materials.matrix.solid.strength.cohesion_pa` or
        /// `target_seed=settings.initial[0].target.seed`.
        #[arg(long = "column", value_name = "NAME=KEY")]
        columns: Vec<String>,
        /// Only the `--column`s, without the impact columns (for runs that are not impacts).
        #[arg(long)]
        no_impact_columns: bool,
        /// Table to write (CSV).
        #[arg(long, value_name = "TABLE.csv")]
        out: PathBuf,
    },
    /// Write `DIR/submit.sbatch`, a SLURM job array over the pending runs.
    Slurm {
        /// Planned campaign folder.
        dir: PathBuf,
        /// SLURM partition (default: the cluster's default partition).
        #[arg(long)]
        partition: Option<String>,
        /// Time limit per run, in SLURM's formats such as `2:00:00` (default: the partition's).
        #[arg(long)]
        time: Option<String>,
        /// Cores per run (default: `[run] threads_per_run`, else 1).
        #[arg(long)]
        cpus_per_task: Option<usize>,
        /// Include failed runs, and retry them.
        #[arg(long)]
        retry_failed: bool,
        /// Submit the job file with `sbatch` and print the job id.
        #[arg(long)]
        submit: bool,
    },
    /// Write the training table: one row per run with parameters, outputs, status, provenance.
    Collect {
        /// Planned campaign folder.
        dir: PathBuf,
        /// Table to write (CSV), e.g. the `--runs` of `ejecta train`.
        #[arg(long, value_name = "TABLE.csv")]
        out: PathBuf,
        /// Prefix of every run id (default: none, ids are the run folder names `0000`, …):
        /// keeps ids unique when tables of several campaigns are concatenated.
        #[arg(long, default_value = "")]
        id_prefix: String,
    },
}

fn cores() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

/// Runs `ejecta campaign`.
pub fn run(args: &CampaignArgs) -> Result<()> {
    match &args.cmd {
        CampaignCommand::Plan { campaign, out } => {
            let report = plan(campaign, out)?;
            for (i, e) in &report.invalid_runs {
                eprintln!(
                    "warning: run {} has an invalid scenario and will fail: {e}",
                    run_id(*i)
                );
            }
            let p = &report.planned;
            eprintln!(
                "{} {} runs ({} design, {} parameters) in {}",
                if report.already_planned {
                    "already planned:"
                } else {
                    "planned"
                },
                p.runs.len(),
                p.campaign.design,
                p.campaign.parameters.len(),
                out.display()
            );
        }
        CampaignCommand::Run {
            dir,
            jobs,
            retry_failed,
            quiet,
        } => {
            let cd = CampaignDir::open(dir)?;
            let per_run = cd.campaign.threads_per_run;
            let jobs = match jobs {
                Some(0) => bail!("--jobs must be ≥ 1"),
                Some(n) => *n,
                None => (cores() / per_run.unwrap_or(1)).max(1),
            };
            let opts = LocalOptions {
                jobs,
                threads_per_run: per_run.unwrap_or((cores() / jobs).max(1)),
                retry_failed: *retry_failed,
                progress: !quiet,
            };
            let r = run_local(&cd, &opts)?;
            if !quiet {
                eprintln!(
                    "{} runs: {} finished before, {} finished now ({} resumed), {} failed now, \
                     {} failed before (not retried){}",
                    r.total,
                    r.finished_before,
                    r.finished_now,
                    r.resumed,
                    r.failed_now.len(),
                    r.failed_before,
                    if r.failed_before > 0 && !retry_failed {
                        "; use --retry-failed to run them again"
                    } else {
                        ""
                    }
                );
            }
        }
        CampaignCommand::RunOne {
            dir,
            index,
            threads,
            retry_failed,
        } => {
            let cd = CampaignDir::open(dir)?;
            let threads = match threads {
                Some(0) => bail!("--threads must be ≥ 1"),
                Some(n) => *n,
                None => cd.campaign.threads_per_run.unwrap_or_else(cores),
            };
            let id = run_id(*index);
            match run_one(&cd, *index, threads, *retry_failed)? {
                Outcome::AlreadyFinished => eprintln!("run {id} had finished; nothing to do"),
                Outcome::AlreadyFailed(e) => {
                    eprintln!("run {id} had failed ({e}); not retried (use --retry-failed)")
                }
                Outcome::Finished {
                    wall_time_s,
                    resumed,
                } => eprintln!(
                    "run {id} finished in {wall_time_s:.1} s{}",
                    if resumed { " (resumed)" } else { "" }
                ),
                Outcome::Failed(e) => bail!(
                    "run {id} failed: {e} (recorded in {})",
                    run_dir(dir, *index).join("status.toml").display()
                ),
            }
        }
        CampaignCommand::Slurm {
            dir,
            partition,
            time,
            cpus_per_task,
            retry_failed,
            submit: do_submit,
        } => {
            let cd = CampaignDir::open(dir)?;
            let cpus = match cpus_per_task {
                Some(0) => bail!("--cpus-per-task must be ≥ 1"),
                Some(n) => *n,
                None => cd.campaign.threads_per_run.unwrap_or(1),
            };
            let opts = SlurmOptions {
                partition: partition.clone(),
                time: time.clone(),
                cpus_per_task: cpus,
                retry_failed: *retry_failed,
            };
            let exe = std::env::current_exe().context("cannot find the ejecta executable")?;
            let Some(job) = write_job_file(&cd, &exe, &opts)? else {
                eprintln!("no pending runs in {}; nothing to submit", dir.display());
                return Ok(());
            };
            eprintln!(
                "wrote {} ({} array tasks)",
                job.path.display(),
                job.indices.len()
            );
            if *do_submit {
                let id = submit(&job.path)?;
                println!("{id}");
                eprintln!("submitted job {id}");
            }
        }
        CampaignCommand::Tabulate {
            runs,
            columns,
            no_impact_columns,
            out,
        } => {
            let extra = columns
                .iter()
                .map(|c| tabulate::Column::parse(c))
                .collect::<Result<Vec<_>, _>>()
                .map_err(|e| anyhow::anyhow!("--column {e}"))?;
            let columns =
                tabulate::columns(!no_impact_columns, &extra).map_err(anyhow::Error::msg)?;
            let summaries: Vec<PathBuf> = runs.iter().map(|r| r.join(SUMMARY_FILE)).collect();
            let inputs: Vec<&Path> = summaries.iter().map(PathBuf::as_path).collect();
            crate::provenance::ensure_distinct(out, &inputs)?;
            let table = tabulate::tabulate(runs, &columns)?;
            crate::provenance::write_atomic(out, &collect::render(&table)?)?;
            eprintln!(
                "wrote {}: {} runs, {} columns",
                out.display(),
                table.rows.len(),
                columns.len()
            );
        }
        CampaignCommand::Collect {
            dir,
            out,
            id_prefix,
        } => {
            let cd = CampaignDir::open(dir)?;
            // The campaign's own files (design, campaign copy, runs) must never be overwritten.
            if let (Ok(o), Ok(d)) = (
                std::fs::canonicalize(
                    out.parent()
                        .filter(|p| !p.as_os_str().is_empty())
                        .unwrap_or(Path::new(".")),
                ),
                std::fs::canonicalize(dir),
            ) {
                let name = out.file_name().and_then(|n| n.to_str()).unwrap_or("");
                if (o == d && ["design.csv", "campaign.toml", "runs"].contains(&name))
                    || o.starts_with(d.join("runs"))
                {
                    bail!(
                        "--out {} would overwrite the campaign's own files; write the table elsewhere",
                        out.display()
                    );
                }
            }
            crate::provenance::ensure_distinct(out, &[])?;
            let t = collect::write_table(&cd, id_prefix, out)?;
            eprintln!(
                "wrote {}: {} rows ({} ok, {} failed, {} pending)",
                out.display(),
                t.rows.len(),
                t.ok,
                t.failed,
                t.pending
            );
        }
    }
    Ok(())
}
