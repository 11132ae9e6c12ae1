//! Campaigns: many SPH runs over a parameter box, planned from a design, run locally or on
//! SLURM (resumable at any moment), and collected into the training table `ejecta train` reads.
//!
//! A campaign folder holds `campaign.toml` (the campaign file, copied), `design.csv` (one row
//! per run: index, seed, parameter values) and `runs/NNNN/` (the run's `scenario.toml`, and
//! whatever the solver writes: `summary.toml` last, `checkpoints/`, snapshots, `log.csv`; a
//! `status.toml` when the run failed).

pub mod collect;
pub mod design;
pub mod keypath;
pub mod plan;
pub mod runner;
pub mod slurm;
pub mod spec;
pub mod tabulate;

use std::path::{Path, PathBuf};

/// The campaign file inside a campaign folder.
pub const CAMPAIGN_FILE: &str = "campaign.toml";
/// The design table inside a campaign folder.
pub const DESIGN_FILE: &str = "design.csv";
/// The folder of the runs inside a campaign folder.
pub const RUNS_DIR: &str = "runs";

/// The folder of run `index` (`runs/0007`).
pub fn run_dir(campaign_dir: &Path, index: usize) -> PathBuf {
    campaign_dir.join(RUNS_DIR).join(run_id(index))
}

/// The id of run `index`: four digits, zero-padded (`0007`), as in the folder name.
pub fn run_id(index: usize) -> String {
    format!("{index:04}")
}

/// Anything that can go wrong in planning, running, submitting or collecting a campaign.
#[derive(Debug, thiserror::Error)]
pub enum CampaignError {
    /// A file could not be read.
    #[error("cannot read {}: {source}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// A file or folder could not be written.
    #[error("cannot write {}: {message}", path.display())]
    Write {
        /// The file or folder.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
    /// TOML syntax or schema error (the parser's message carries line, column and key).
    #[error("{}: {message}", path.display())]
    Parse {
        /// The file.
        path: PathBuf,
        /// The parser's message.
        message: String,
    },
    /// A value in a campaign file is wrong.
    #[error("{}:{line}: key `{key}`: {message}", path.display())]
    Invalid {
        /// The campaign file.
        path: PathBuf,
        /// 1-based line of the value.
        line: usize,
        /// Dotted key, e.g. `parameters.cohesion_pa.min`.
        key: String,
        /// What is wrong.
        message: String,
    },
    /// A dotted key path does not lead to a usable value in a TOML file.
    #[error("{}: key path `{key}`: {message}", path.display())]
    KeyPath {
        /// The file searched (scenario or run summary).
        path: PathBuf,
        /// The dotted key path.
        key: String,
        /// What is wrong.
        message: String,
    },
    /// The output folder already holds a different plan.
    #[error(
        "{}: already exists with different contents (a plan with another design or base \
         scenario); plan into a fresh --out folder, or delete the old plan first",
        path.display()
    )]
    PlanMismatch {
        /// The file that differs.
        path: PathBuf,
    },
    /// A campaign folder's `design.csv` is malformed.
    #[error("{}: row {row}: {message}", path.display())]
    Design {
        /// The design file.
        path: PathBuf,
        /// 1-based data row (0 for the header).
        row: usize,
        /// What is wrong.
        message: String,
    },
    /// A run folder given to `tabulate` cannot be tabled.
    #[error("{}: {message}", path.display())]
    RunFolder {
        /// The run folder or its summary.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// A run index outside the design.
    #[error("run index {index} is not in the campaign (it has runs 0 to {})", runs.saturating_sub(1))]
    NoSuchRun {
        /// The index asked for.
        index: usize,
        /// Number of runs.
        runs: usize,
    },
    /// An external command (sbatch) could not be run or failed.
    #[error("{command}: {message}")]
    Command {
        /// The command.
        command: String,
        /// What went wrong.
        message: String,
    },
    /// The base scenario is invalid.
    #[error("base scenario: {0}")]
    Scenario(#[from] crate::sph::scenario::ScenarioError),
    /// Worker threads could not be started.
    #[error("cannot start worker threads: {0}")]
    Threads(String),
}

/// Maps an `anyhow` error of [`crate::provenance::write_atomic`] to [`CampaignError::Write`].
pub(crate) fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), CampaignError> {
    crate::provenance::write_atomic(path, bytes).map_err(|e| CampaignError::Write {
        path: path.to_path_buf(),
        message: format!("{e:#}"),
    })
}

/// Reads a UTF-8 text file.
pub(crate) fn read_text(path: &Path) -> Result<String, CampaignError> {
    std::fs::read_to_string(path).map_err(|source| CampaignError::Read {
        path: path.to_path_buf(),
        source,
    })
}

/// `s` on one line, runs of white space made one space: parser messages span several lines,
/// and a table cell or a one-line error should not.
pub(crate) fn one_line(s: &str) -> String {
    s.split_whitespace().collect::<Vec<_>>().join(" ")
}
