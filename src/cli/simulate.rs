//! `ejecta simulate`: run an SPH scenario.

use std::path::PathBuf;

use crate::impact::Resolution;
use crate::sph::io::out_dir::{self, Existing};
use crate::sph::run::{RunOptions, run as run_scenario};
use crate::sph::scenario::{Scenario, SnapshotFormat};

/// Run an SPH scenario file and write snapshots, `log.csv` and `summary.toml` into `--out`.
#[derive(Debug, clap::Args)]
pub struct SimulateArgs {
    /// Scenario TOML file (materials, initial conditions, end time, output cadence).
    pub scenario: PathBuf,
    /// Output folder; created if missing. Receives `snapshots/NNNNN.{vtu,csv,h5part}`,
    /// `log.csv`, `summary.toml` and, when the scenario asks for them, `checkpoints/`. A folder
    /// that holds a previous run is refused unless `--resume` or `--force` is given.
    #[arg(long)]
    pub out: PathBuf,
    /// Worker threads (default: all cores, or RAYON_NUM_THREADS). Results are bitwise
    /// identical for any thread count.
    #[arg(long)]
    pub threads: Option<usize>,
    /// Continue from the newest valid checkpoint in `OUT/checkpoints` (starts from t = 0 if
    /// there is none). The resumed run equals an uninterrupted one bit for bit.
    #[arg(long)]
    pub resume: bool,
    /// Delete the files of a previous run in `--out` (log.csv, summary.toml, numbered snapshots
    /// and checkpoints) before starting from t = 0; other files are left alone.
    #[arg(long, conflicts_with = "resume")]
    pub force: bool,
    /// Snapshot format, `vtu`, `csv` or (in builds with the `hdf5` feature) `hdf5` (default:
    /// the scenario's `[output] format`, else vtu).
    #[arg(long)]
    pub format: Option<SnapshotFormat>,
    /// Resolution preset for impact scenarios: `coarse` (8 000 target particles), `medium`
    /// (16 000) or `fine` (32 000); the gravity softening scales with the spacing. Default: the
    /// scenario's own particle count.
    #[arg(long)]
    pub resolution: Option<Resolution>,
    /// No progress report and no final report on stderr. Without it, progress is a bar on a
    /// terminal and one line a minute when stderr is a file (nohup, SLURM).
    #[arg(long)]
    pub quiet: bool,
}

/// Runs `ejecta simulate`.
pub fn run(args: &SimulateArgs) -> anyhow::Result<()> {
    // Scenario errors first: a typo must not cost a `--force`d folder its previous run.
    Scenario::load(&args.scenario)?;
    let existing = if args.resume {
        Existing::Keep
    } else if args.force {
        Existing::Replace
    } else {
        Existing::Refuse
    };
    let removed = out_dir::prepare(&args.out, existing)?;
    if !removed.is_empty() && !args.quiet {
        eprintln!(
            "--force: removed {} files of the previous run in {}",
            removed.len(),
            args.out.display()
        );
    }
    let pool = super::thread_pool(args.threads)?;
    let opts = RunOptions {
        out_dir: args.out.clone(),
        resume: args.resume,
        format: args.format,
        progress: !args.quiet,
        threads: pool.current_num_threads(),
        resolution: args.resolution,
    };
    let report = pool.install(|| run_scenario(&args.scenario, &opts))?;
    if report.already_finished {
        if !args.quiet {
            eprintln!(
                "already finished: the run in {} reached t = {} s at step {}; its outputs \
                 and summary.toml are left as they are",
                args.out.display(),
                report.time_s,
                report.steps
            );
        }
        return Ok(());
    }
    if !args.quiet {
        let drift = (report.last.total_energy_j - report.initial.total_energy_j)
            / report.initial.total_energy_j.abs().max(f64::MIN_POSITIVE);
        eprintln!(
            "done: {} particles, {} steps to t = {} s in {:.1} s ({:.3e} particle-steps/s); \
             relative energy change {drift:.2e}; output in {}",
            report.particles,
            report.steps,
            report.time_s,
            report.wall_time_s,
            report.particle_steps_per_s,
            args.out.display()
        );
    }
    Ok(())
}
