//! SLURM job arrays: one array task per pending run, each calling `ejecta campaign run-one`.
//!
//! Resubmitting is safe: the array lists only the runs that are neither finished nor failed
//! (failed and corrupt ones too with `retry_failed`), and `run-one` itself skips a finished run.

use std::path::{Path, PathBuf};
use std::process::Command;

use super::plan::CampaignDir;
use super::runner::{RunState, run_state};
use super::{CampaignError, run_dir, write_atomic};

/// The job file inside a campaign folder.
pub const SBATCH_FILE: &str = "submit.sbatch";

/// Options of the job array.
#[derive(Clone, Debug)]
pub struct SlurmOptions {
    /// `--partition`, if any.
    pub partition: Option<String>,
    /// `--time` (SLURM's formats, e.g. `2:00:00`), if any.
    pub time: Option<String>,
    /// `--cpus-per-task`: worker threads of each run.
    pub cpus_per_task: usize,
    /// Include failed runs and retry them.
    pub retry_failed: bool,
}

/// Compresses sorted indices into SLURM's array syntax: `[3, 5, 7, 8, 9]` → `3,5,7-9`.
pub fn array_spec(indices: &[usize]) -> String {
    let mut parts = Vec::new();
    let mut i = 0;
    while i < indices.len() {
        let mut j = i;
        while j + 1 < indices.len() && indices[j + 1] == indices[j] + 1 {
            j += 1;
        }
        parts.push(if j > i {
            format!("{}-{}", indices[i], indices[j])
        } else {
            indices[i].to_string()
        });
        i = j + 1;
    }
    parts.join(",")
}

/// Quotes `s` for a POSIX shell.
fn shell_quote(s: &str) -> String {
    format!("'{}'", s.replace('\'', r"'\''"))
}

/// The runs a job array must cover.
pub fn pending_runs(cd: &CampaignDir, retry_failed: bool) -> Vec<usize> {
    cd.runs
        .iter()
        .map(|r| r.index)
        .filter(|&i| match run_state(&run_dir(&cd.dir, i)) {
            RunState::Finished => false,
            RunState::Failed(_) | RunState::Corrupt(_) => retry_failed,
            RunState::Interrupted | RunState::Pending => true,
        })
        .collect()
}

/// The job-array script for `indices`, calling `exe` on the campaign folder `dir` (both
/// absolute, since SLURM starts the tasks elsewhere).
pub fn render_sbatch(dir: &Path, exe: &Path, indices: &[usize], opts: &SlurmOptions) -> String {
    let mut s = String::from("#!/bin/bash\n");
    s.push_str("# Written by `ejecta campaign slurm`: one array task per pending run.\n");
    s.push_str("#SBATCH --job-name=ejecta-campaign\n");
    s.push_str(&format!("#SBATCH --array={}\n", array_spec(indices)));
    s.push_str("#SBATCH --ntasks=1\n");
    s.push_str(&format!("#SBATCH --cpus-per-task={}\n", opts.cpus_per_task));
    if let Some(p) = &opts.partition {
        s.push_str(&format!("#SBATCH --partition={p}\n"));
    }
    if let Some(t) = &opts.time {
        s.push_str(&format!("#SBATCH --time={t}\n"));
    }
    s.push_str(&format!(
        "#SBATCH --output={}/slurm-%A_%a.out\n",
        dir.join("slurm").display()
    ));
    s.push_str("set -euo pipefail\n");
    let retry = if opts.retry_failed {
        " --retry-failed"
    } else {
        ""
    };
    s.push_str(&format!(
        "exec {} campaign run-one {} --index \"$SLURM_ARRAY_TASK_ID\" \
         --threads \"${{SLURM_CPUS_PER_TASK:-{}}}\"{retry}\n",
        shell_quote(&exe.display().to_string()),
        shell_quote(&dir.display().to_string()),
        opts.cpus_per_task
    ));
    s
}

/// A written job file.
#[derive(Clone, Debug)]
pub struct JobFile {
    /// `DIR/submit.sbatch`.
    pub path: PathBuf,
    /// The run indices it covers.
    pub indices: Vec<usize>,
}

/// Writes `DIR/submit.sbatch` for the pending runs; `None` when no run is pending.
pub fn write_job_file(
    cd: &CampaignDir,
    exe: &Path,
    opts: &SlurmOptions,
) -> Result<Option<JobFile>, CampaignError> {
    let indices = pending_runs(cd, opts.retry_failed);
    if indices.is_empty() {
        return Ok(None);
    }
    let dir = cd
        .dir
        .canonicalize()
        .map_err(|source| CampaignError::Read {
            path: cd.dir.clone(),
            source,
        })?;
    let logs = dir.join("slurm");
    std::fs::create_dir_all(&logs).map_err(|e| CampaignError::Write {
        path: logs.clone(),
        message: e.to_string(),
    })?;
    let path = dir.join(SBATCH_FILE);
    write_atomic(&path, render_sbatch(&dir, exe, &indices, opts).as_bytes())?;
    Ok(Some(JobFile { path, indices }))
}

/// Submits a job file with `sbatch --parsable` and returns the job id it prints. The
/// environment (e.g. `SLURM_CONF`) is passed through.
pub fn submit(job_file: &Path) -> Result<String, CampaignError> {
    let cmd = format!("sbatch --parsable {}", job_file.display());
    let out = Command::new("sbatch")
        .arg("--parsable")
        .arg(job_file)
        .output()
        .map_err(|e| CampaignError::Command {
            command: cmd.clone(),
            message: if e.kind() == std::io::ErrorKind::NotFound {
                format!(
                    "`sbatch` is not on PATH (is SLURM installed here?); the job file is \
                     written, submit it on a SLURM login node with `sbatch {}`",
                    job_file.display()
                )
            } else {
                e.to_string()
            },
        })?;
    let stdout = String::from_utf8_lossy(&out.stdout).trim().to_string();
    if !out.status.success() {
        return Err(CampaignError::Command {
            command: cmd,
            message: format!(
                "failed ({}): {}",
                out.status,
                String::from_utf8_lossy(&out.stderr).trim()
            ),
        });
    }
    // `--parsable` prints `jobid` or `jobid;cluster`.
    Ok(stdout.split(';').next().unwrap_or("").to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn array_specs_compress_ranges() {
        assert_eq!(array_spec(&[3, 5, 7, 8, 9]), "3,5,7-9");
        assert_eq!(array_spec(&[0, 1, 2, 3]), "0-3");
        assert_eq!(array_spec(&[4]), "4");
        assert_eq!(array_spec(&[1, 3, 4, 10]), "1,3-4,10");
    }

    #[test]
    fn script_calls_run_one_with_the_array_index() {
        let opts = SlurmOptions {
            partition: Some("debug".into()),
            time: Some("1:00:00".into()),
            cpus_per_task: 4,
            retry_failed: false,
        };
        let s = render_sbatch(
            Path::new("/c/it's"),
            Path::new("/bin/ejecta"),
            &[0, 2, 3],
            &opts,
        );
        assert!(s.contains("#SBATCH --array=0,2-3\n"), "{s}");
        assert!(s.contains("#SBATCH --cpus-per-task=4\n"));
        assert!(s.contains("#SBATCH --partition=debug\n"));
        assert!(s.contains("#SBATCH --time=1:00:00\n"));
        assert!(
            s.contains(
                "exec '/bin/ejecta' campaign run-one '/c/it'\\''s' --index \"$SLURM_ARRAY_TASK_ID\""
            ),
            "{s}"
        );
    }
}
