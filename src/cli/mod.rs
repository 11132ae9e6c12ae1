//! The command line: one module per subcommand; this file only parses and dispatches.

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
pub enum Command {}

/// Runs the command line and maps errors to a message on stderr and a non-zero exit status.
pub fn main() -> ExitCode {
    let cli = Cli::parse();
    let result: anyhow::Result<()> = match cli.command {};
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
