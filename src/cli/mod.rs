//! The command line: one module per subcommand; this file only parses and dispatches.

pub mod analyze;
pub mod campaign;
pub mod invert;
pub mod plot;
pub mod predict;
pub mod simulate;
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
    /// Draw figures from posterior samples.
    Plot(plot::PlotArgs),
    /// Impact diagnostics (β, ejected mass, cone angle, shape) of one particle snapshot.
    Analyze(analyze::AnalyzeArgs),
    /// Plan, run (locally or on SLURM, resumable) and collect campaigns of SPH runs.
    Campaign(campaign::CampaignArgs),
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
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
