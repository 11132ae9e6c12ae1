//! The output folder of a run: recognising the files a previous run left there, and clearing
//! exactly those (never a file the run did not write).
//!
//! A fresh run into a folder that still holds an older run would leave the older run's later
//! snapshots and checkpoints next to the new ones, and a reader could not tell them apart. So
//! `ejecta simulate` refuses such a folder unless told to continue it (`--resume`) or to
//! replace it (`--force`).

use std::path::{Path, PathBuf};

/// Files a run writes directly into its output folder.
pub const RUN_FILES: [&str; 4] = [
    "log.csv",
    "summary.toml",
    "diagnostics.csv",
    "impact_setup.json",
];
/// Sub-folder of the snapshots.
pub const SNAPSHOT_DIR: &str = "snapshots";
/// Sub-folder of the checkpoints.
pub const CHECKPOINT_DIR: &str = "checkpoints";

/// Snapshot file extensions the run writes (every format, compiled in or not, so that a folder
/// written by another build is recognised too).
const SNAPSHOT_EXTENSIONS: [&str; 3] = ["vtu", "csv", "h5part"];

/// What to do with an output folder that already holds a run.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Existing {
    /// Fail with [`OutDirError::PreviousRun`].
    Refuse,
    /// Delete the previous run's own files first (unknown files stay).
    Replace,
    /// Keep everything: the run continues from a checkpoint.
    Keep,
}

/// The output folder cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum OutDirError {
    /// The folder holds a previous run and neither resuming nor replacing it was asked for.
    #[error(
        "{} already holds a previous run ({} and {} more of its files); pass --resume to \
         continue it, --force to delete its files and start again, or choose another --out",
        dir.display(), found.display(), more
    )]
    PreviousRun {
        /// Output folder.
        dir: PathBuf,
        /// The first run file found.
        found: PathBuf,
        /// How many more were found.
        more: usize,
    },
    /// A file could not be listed or removed.
    #[error("{}: {source}", path.display())]
    Io {
        /// File or folder.
        path: PathBuf,
        /// OS error.
        source: std::io::Error,
    },
}

/// Whether `name` (a file name inside `snapshots/` or `checkpoints/`) is one the run writes:
/// digits, a known extension, optionally the `.tmp` of an interrupted atomic write.
fn is_run_entry(name: &str, extensions: &[&str]) -> bool {
    let name = name.strip_suffix(".tmp").unwrap_or(name);
    let Some((stem, ext)) = name.split_once('.') else {
        return false;
    };
    !stem.is_empty() && stem.bytes().all(|b| b.is_ascii_digit()) && extensions.contains(&ext)
}

fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> OutDirError + '_ {
    move |source| OutDirError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// Run files in `sub` (digits and one of `extensions`); an absent folder holds none.
fn entries(sub: &Path, extensions: &[&str]) -> Result<Vec<PathBuf>, OutDirError> {
    let mut found = Vec::new();
    let read = match std::fs::read_dir(sub) {
        Ok(r) => r,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(found),
        Err(e) => return Err(io_err(sub)(e)),
    };
    for e in read {
        let e = e.map_err(io_err(sub))?;
        let is_file = e.file_type().map_err(io_err(sub))?.is_file();
        if is_file
            && e.file_name()
                .to_str()
                .is_some_and(|n| is_run_entry(n, extensions))
        {
            found.push(e.path());
        }
    }
    found.sort();
    Ok(found)
}

/// The files of a previous run in `dir` (log, summary, snapshots, checkpoints, and the `.tmp`
/// files of interrupted writes), sorted; empty when there is none or `dir` does not exist.
pub fn run_files(dir: &Path) -> Result<Vec<PathBuf>, OutDirError> {
    let mut found = Vec::new();
    for name in RUN_FILES {
        for candidate in [name.to_string(), format!("{name}.tmp")] {
            let path = dir.join(candidate);
            if path.is_file() {
                found.push(path);
            }
        }
    }
    found.extend(entries(&dir.join(SNAPSHOT_DIR), &SNAPSHOT_EXTENSIONS)?);
    found.extend(entries(&dir.join(CHECKPOINT_DIR), &["ckpt"])?);
    Ok(found)
}

/// Makes `dir` ready for a run according to `existing` and returns the files it removed.
/// With [`Existing::Replace`], the sub-folders are removed too when nothing else is left in
/// them.
pub fn prepare(dir: &Path, existing: Existing) -> Result<Vec<PathBuf>, OutDirError> {
    if existing == Existing::Keep {
        return Ok(Vec::new());
    }
    let found = run_files(dir)?;
    if found.is_empty() {
        return Ok(found);
    }
    if existing == Existing::Refuse {
        return Err(OutDirError::PreviousRun {
            dir: dir.to_path_buf(),
            found: found[0].clone(),
            more: found.len() - 1,
        });
    }
    for f in &found {
        std::fs::remove_file(f).map_err(io_err(f))?;
    }
    for sub in [SNAPSHOT_DIR, CHECKPOINT_DIR] {
        // Fails, as intended, while user files remain in it.
        let _ = std::fs::remove_dir(dir.join(sub));
    }
    Ok(found)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_the_runs_own_files_count_and_are_removed() {
        let tmp = tempfile::tempdir().unwrap();
        let d = tmp.path();
        assert!(run_files(&d.join("missing")).unwrap().is_empty());
        std::fs::create_dir_all(d.join("snapshots")).unwrap();
        std::fs::create_dir_all(d.join("checkpoints")).unwrap();
        // Unknown files alone are not a run.
        for f in [
            "notes.txt",
            "snapshots/mine.csv",
            "snapshots/00001.png",
            "checkpoints/a.ckpt",
        ] {
            std::fs::write(d.join(f), "x").unwrap();
        }
        assert!(run_files(d).unwrap().is_empty());
        assert!(prepare(d, Existing::Refuse).unwrap().is_empty());
        for f in [
            "log.csv",
            "summary.toml.tmp",
            "snapshots/00000.csv",
            "snapshots/00012.vtu.tmp",
            "snapshots/00003.h5part",
            "checkpoints/0000000010.ckpt",
        ] {
            std::fs::write(d.join(f), "x").unwrap();
        }
        assert_eq!(run_files(d).unwrap().len(), 6);
        let e = prepare(d, Existing::Refuse).unwrap_err().to_string();
        assert!(
            e.contains("log.csv") && e.contains("5 more") && e.contains("--force"),
            "{e}"
        );
        assert!(prepare(d, Existing::Keep).unwrap().is_empty());
        assert_eq!(prepare(d, Existing::Replace).unwrap().len(), 6);
        assert!(run_files(d).unwrap().is_empty());
        for f in [
            "notes.txt",
            "snapshots/mine.csv",
            "snapshots/00001.png",
            "checkpoints/a.ckpt",
        ] {
            assert!(d.join(f).exists(), "{f} was removed");
        }
        // A sub-folder left empty goes too.
        std::fs::remove_file(d.join("checkpoints/a.ckpt")).unwrap();
        std::fs::write(d.join("checkpoints/0000000020.ckpt"), "x").unwrap();
        prepare(d, Existing::Replace).unwrap();
        assert!(!d.join("checkpoints").exists());
        assert!(d.join("snapshots").exists());
    }
}
