//! The command line: one module per subcommand; this file only parses and dispatches.

pub mod analyze;
pub mod campaign;
pub mod invert;
pub mod plot;
pub mod predict;
pub mod simulate;
pub mod snapshot;
pub mod train;

use std::process::ExitCode;

use clap::{Parser, Subcommand};

/// Infer Dimorphos' material properties from the DART impact: SPH runs → GP surrogates → MCMC.
#[derive(Debug, Parser)]
#[command(name = "ejecta", version, about, long_about = None)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Run an SPH simulation from a scenario file.
    Simulate(simulate::SimulateArgs),
    /// Fit Gaussian-process surrogates to a training table of simulation runs.
    Train(train::TrainArgs),
    /// Evaluate a trained surrogate at new points.
    Predict(predict::PredictArgs),
    /// Sample the posterior of the target properties given observations and a surrogate.
    Invert(invert::InvertArgs),
    /// Draw figures: corner plots of posteriors, and slices and cone angles of impact runs.
    Plot(plot::PlotArgs),
    /// Impact diagnostics (β, ejected mass, cone angle, shape) of one particle snapshot.
    // Boxed: its options make it twice the size of the next variant.
    Analyze(Box<analyze::AnalyzeArgs>),
    /// Plan, run (locally or on SLURM, resumable) and collect campaigns of SPH runs.
    Campaign(campaign::CampaignArgs),
    /// Write a snapshot from a run's checkpoint (a look at a run in progress).
    Snapshot(snapshot::SnapshotArgs),
}

/// Runs the command line and maps errors to a message on stderr and exit status 1.
pub fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match &cli.command {
        Command::Simulate(a) => simulate::run(a),
        Command::Train(a) => train::run(a),
        Command::Predict(a) => predict::run(a),
        Command::Invert(a) => invert::run(a),
        Command::Plot(a) => plot::run(a),
        Command::Analyze(a) => analyze::run(a),
        Command::Campaign(a) => campaign::run(a),
        Command::Snapshot(a) => snapshot::run(a),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {}", error_chain(&e));
            ExitCode::FAILURE
        }
    }
}

/// The error and its causes joined by ": ", skipping a cause whose text the message already holds
/// (library errors often quote their source, which would otherwise be printed twice).
fn error_chain(e: &anyhow::Error) -> String {
    let mut out = String::new();
    for cause in e.chain() {
        let text = cause.to_string();
        if out.contains(&text) {
            continue;
        }
        if !out.is_empty() {
            out.push_str(": ");
        }
        out.push_str(&text);
    }
    out
}

/// Refuses a CSV header that names a column twice (which column would be meant is ambiguous).
pub fn check_unique_columns<'a>(
    path: &std::path::Path,
    header: impl IntoIterator<Item = &'a str>,
) -> anyhow::Result<()> {
    let mut seen = std::collections::BTreeSet::new();
    for h in header {
        anyhow::ensure!(
            seen.insert(h),
            "{}: column `{h}` appears twice in the header",
            path.display()
        );
    }
    Ok(())
}

/// A rayon pool of `threads` workers (default: all cores), refusing counts no machine can use.
pub fn thread_pool(threads: Option<usize>) -> anyhow::Result<rayon::ThreadPool> {
    let mut builder = rayon::ThreadPoolBuilder::new();
    if let Some(n) = threads {
        let cores = std::thread::available_parallelism().map_or(1, |c| c.get());
        let max = 16 * cores.max(16);
        anyhow::ensure!(
            (1..=max).contains(&n),
            "--threads must be between 1 and {max} (this machine has {cores} cores), got {n}"
        );
        builder = builder.num_threads(n);
    }
    builder
        .build()
        .map_err(|e| anyhow::anyhow!("cannot start the worker threads: {e}"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn repeated_causes_are_printed_once() {
        let io = std::io::Error::new(std::io::ErrorKind::NotFound, "no such file");
        let e = anyhow::Error::new(io).context("cannot read x.csv: no such file");
        assert_eq!(error_chain(&e), "cannot read x.csv: no such file");
        let e = anyhow::anyhow!("inner").context("outer");
        assert_eq!(error_chain(&e), "outer: inner");
    }

    #[test]
    fn thread_counts_are_bounded() {
        assert!(thread_pool(Some(0)).is_err());
        assert!(thread_pool(Some(1_000_000)).is_err());
        assert_eq!(thread_pool(Some(2)).unwrap().current_num_threads(), 2);
    }
}
