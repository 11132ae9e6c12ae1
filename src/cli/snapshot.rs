//! `ejecta snapshot`: the particle state of a run's checkpoint as a snapshot file.

use std::path::PathBuf;

use anyhow::Context as _;

use crate::impact::Resolution;
use crate::sph::run::export_checkpoint;
use crate::sph::scenario::SnapshotFormat;

/// Write a snapshot from a checkpoint: look at a long run while it is going, or at one that
/// stopped, without resuming it. The run and its folder are left untouched.
#[derive(Debug, clap::Args)]
pub struct SnapshotArgs {
    /// The scenario the run was started with (checked against the checkpoint's hash, as for
    /// `simulate --resume`; it names the materials).
    pub scenario: PathBuf,
    /// A run folder (its newest valid checkpoint is read) or one checkpoint file.
    #[arg(long)]
    pub run: PathBuf,
    /// Snapshot file to write (replaced atomically if it exists).
    #[arg(long)]
    pub to: PathBuf,
    /// Snapshot format, `vtu`, `csv` or (in builds with the `hdf5` feature) `hdf5` (default:
    /// from the extension of `--to`: .vtu, .csv or .h5part).
    #[arg(long)]
    pub format: Option<SnapshotFormat>,
    /// The `--resolution` preset the run was started with, if any.
    #[arg(long)]
    pub resolution: Option<Resolution>,
}

/// Runs `ejecta snapshot`.
pub fn run(args: &SnapshotArgs) -> anyhow::Result<()> {
    let format = match args.format {
        Some(f) => f,
        None => format_of(&args.to)?,
    };
    format.available().map_err(anyhow::Error::msg)?;
    let e = export_checkpoint(&args.scenario, args.resolution, &args.run, format, &args.to)
        .with_context(|| format!("cannot write a snapshot of {}", args.run.display()))?;
    for (p, why) in &e.skipped {
        eprintln!("warning: skipped checkpoint {}: {why}", p.display());
    }
    eprintln!(
        "{}: step {}, t = {} s, {} particles -> {}",
        e.checkpoint.display(),
        e.step,
        e.time_s,
        e.particles,
        args.to.display()
    );
    Ok(())
}

/// The format named by the extension of `to`.
fn format_of(to: &std::path::Path) -> anyhow::Result<SnapshotFormat> {
    let ext = to.extension().and_then(|e| e.to_str()).unwrap_or("");
    [
        SnapshotFormat::Csv,
        SnapshotFormat::Vtu,
        SnapshotFormat::Hdf5,
    ]
    .into_iter()
    .find(|f| f.extension() == ext)
    .with_context(|| {
        format!(
            "{}: give --format, or a file name ending in .csv, .vtu or .h5part",
            to.display()
        )
    })
}
