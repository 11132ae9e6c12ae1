//! Running a campaign's runs locally, resumable after a `kill -9` at any moment.
//!
//! The state of a run is read from its folder, never from a central file:
//! * **finished**: `summary.toml` holds a run report. The solver writes it atomically and last,
//!   so its presence means the run completed; a finished run is never rerun.
//! * **corrupt**: `summary.toml` is there but is not a run report (damaged in a copy, edited by
//!   hand, another program's file). Treated like a failed run: reported with the path and the
//!   reason, and rerun only when asked (the bad file is kept as `summary.toml.corrupt`).
//! * **failed**: `status.toml` says `status = "failed"` with the error; not retried unless asked,
//!   and then rerun from t = 0 (its checkpoints are removed).
//! * **interrupted**: `checkpoints/` holds files; the run resumes from the newest valid one
//!   (the solver repeats the uninterrupted run bit for bit).
//! * **pending**: anything else; the run starts from t = 0 (overwriting partial outputs).

use std::path::Path;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::mpsc;
use std::time::Duration;

use serde::{Deserialize, Serialize};

use super::collect::output_values;
use super::plan::CampaignDir;
use super::{CampaignError, keypath, run_dir, run_id, write_atomic};
use crate::sph::io::out_dir::CHECKPOINT_DIR;
use crate::sph::io::progress::Progress;
use crate::sph::run::{RunOptions, run};

/// The run summary the solver writes last.
pub const SUMMARY_FILE: &str = "summary.toml";
/// The status file of a failed run.
pub const STATUS_FILE: &str = "status.toml";

/// Where a run stands.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum RunState {
    /// `summary.toml` is present and holds a run report.
    Finished,
    /// `summary.toml` is present but is not a run report: the path and what is wrong.
    Corrupt(String),
    /// The run failed with this error.
    Failed(String),
    /// The run was stopped after writing checkpoints.
    Interrupted,
    /// Not started, or stopped before its first checkpoint.
    Pending,
}

impl RunState {
    /// `ok`, `failed` or `pending` (interrupted runs are pending; corrupt ones failed), as in the
    /// training table.
    pub fn status(&self) -> &'static str {
        match self {
            RunState::Finished => "ok",
            RunState::Failed(_) | RunState::Corrupt(_) => "failed",
            RunState::Interrupted | RunState::Pending => "pending",
        }
    }
}

/// `status.toml`.
#[derive(Serialize, Deserialize)]
struct StatusFile {
    status: String,
    error: String,
    written_utc: String,
}

/// Where a run's summary file stands.
#[derive(Clone, Debug, PartialEq)]
pub enum SummaryFile {
    /// No `summary.toml`: the run has not finished.
    Missing,
    /// A run report.
    Report(toml::Table),
    /// A `summary.toml` that is not a run report: the path and what is wrong.
    Corrupt(String),
}

/// Reads a run's summary as a TOML table. The solver writes it atomically, so a file that
/// cannot be read, is not TOML, or lacks `run.steps` is damaged, not half written: that is
/// [`SummaryFile::Corrupt`], never a run still to do.
pub fn read_summary(dir: &Path) -> SummaryFile {
    let path = dir.join(SUMMARY_FILE);
    let corrupt = |why: String| SummaryFile::Corrupt(format!("corrupt {}: {why}", path.display()));
    let text = match std::fs::read_to_string(&path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return SummaryFile::Missing,
        Err(e) => {
            return SummaryFile::Corrupt(format!("unreadable {}: {e}", path.display()));
        }
    };
    let table: toml::Table = match toml::from_str(&text) {
        Ok(t) => t,
        Err(e) => return corrupt(super::one_line(&e.to_string())),
    };
    match keypath::get(&table, "run.steps") {
        Ok(_) => SummaryFile::Report(table),
        Err(e) => corrupt(format!("not a run report ({e})")),
    }
}

/// The state of the run in folder `dir`.
pub fn run_state(dir: &Path) -> RunState {
    match read_summary(dir) {
        SummaryFile::Report(_) => return RunState::Finished,
        SummaryFile::Corrupt(e) => return RunState::Corrupt(e),
        SummaryFile::Missing => {}
    }
    let failed = std::fs::read_to_string(dir.join(STATUS_FILE))
        .ok()
        .and_then(|t| toml::from_str::<StatusFile>(&t).ok())
        .filter(|s| s.status == "failed");
    if let Some(s) = failed {
        return RunState::Failed(s.error);
    }
    let has_checkpoints = std::fs::read_dir(dir.join(CHECKPOINT_DIR))
        .map(|mut d| d.next().is_some())
        .unwrap_or(false);
    if has_checkpoints {
        RunState::Interrupted
    } else {
        RunState::Pending
    }
}

/// What [`run_one`] did.
#[derive(Clone, Debug, PartialEq)]
pub enum Outcome {
    /// The run had finished before; nothing was done.
    AlreadyFinished,
    /// The run had failed before and retrying was not asked for; nothing was done.
    AlreadyFailed(String),
    /// The run ran (or resumed) to its end.
    Finished {
        /// Wall-clock time of this invocation, s.
        wall_time_s: f64,
        /// Whether it resumed from a checkpoint.
        resumed: bool,
    },
    /// The run failed now; the error is recorded in its `status.toml`.
    Failed(String),
}

fn panic_message(p: &(dyn std::any::Any + Send)) -> String {
    p.downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| p.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "unknown panic".into())
}

/// Removes `path` with `remove` (a file or a folder); a path that is not there is fine.
fn remove_if_present(
    path: &Path,
    remove: fn(&Path) -> std::io::Result<()>,
) -> Result<(), CampaignError> {
    match remove(path) {
        Err(e) if e.kind() != std::io::ErrorKind::NotFound => Err(CampaignError::Write {
            path: path.to_path_buf(),
            message: e.to_string(),
        }),
        _ => Ok(()),
    }
}

/// Runs (or resumes) run `index` of a planned campaign with `threads` worker threads, unless
/// it has finished, or has failed and `retry_failed` is false. A failure of the run itself is
/// recorded in `status.toml` and returned as [`Outcome::Failed`]; an `Err` means the campaign
/// folder itself is unusable, or the campaign's `[outputs]` key paths are not in the summary of
/// the run that just finished (the run itself is kept).
pub fn run_one(
    cd: &CampaignDir,
    index: usize,
    threads: usize,
    retry_failed: bool,
) -> Result<Outcome, CampaignError> {
    cd.run(index)?;
    let dir = run_dir(&cd.dir, index);
    let state = run_state(&dir);
    match &state {
        RunState::Finished => return Ok(Outcome::AlreadyFinished),
        RunState::Failed(e) | RunState::Corrupt(e) if !retry_failed => {
            return Ok(Outcome::AlreadyFailed(e.clone()));
        }
        RunState::Failed(_) => {
            let status = dir.join(STATUS_FILE);
            std::fs::remove_file(&status).map_err(|e| CampaignError::Write {
                path: status.clone(),
                message: e.to_string(),
            })?;
            // A retry starts from t = 0: resuming from the checkpoint just before the failure
            // would repeat it bit for bit, and a retry is asked for after a change of code or
            // settings, which must then apply to the whole run.
            remove_if_present(&dir.join(CHECKPOINT_DIR), |p| std::fs::remove_dir_all(p))?;
        }
        RunState::Corrupt(_) => {
            // Kept for inspection; the rerun writes a fresh summary.
            let from = dir.join(SUMMARY_FILE);
            let to = dir.join(format!("{SUMMARY_FILE}.corrupt"));
            std::fs::rename(&from, &to).map_err(|e| CampaignError::Write {
                path: to.clone(),
                message: format!("cannot move the corrupt {} aside: {e}", from.display()),
            })?;
        }
        RunState::Interrupted | RunState::Pending => {}
    }
    let resume = run_state(&dir) == RunState::Interrupted;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads.max(1))
        .build()
        .map_err(|e| CampaignError::Threads(e.to_string()))?;
    let opts = RunOptions {
        out_dir: dir.clone(),
        resume,
        format: None,
        progress: false,
        threads: pool.current_num_threads(),
        resolution: None,
    };
    let scenario = dir.join("scenario.toml");
    // A panic in the solver is a failed run, not a failed campaign.
    let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        pool.install(|| run(&scenario, &opts))
    }));
    let error = match result {
        Ok(Ok(report)) => {
            remove_if_present(&dir.join(STATUS_FILE), |p| std::fs::remove_file(p))?;
            // A wrong output key path would otherwise surface only at `collect`, after the whole
            // campaign: check it against the first summary there is.
            if let SummaryFile::Report(s) = read_summary(&dir) {
                output_values(&cd.campaign, &s, &dir.join(SUMMARY_FILE), index).map_err(
                    |e| match e {
                        CampaignError::KeyPath { path, key, message } => CampaignError::KeyPath {
                            path,
                            key,
                            message: format!(
                                "{message}; the run finished and is kept: fix `[outputs]` in \
                                 {} and carry on (finished runs are not rerun)",
                                cd.campaign.path.display()
                            ),
                        },
                        e => e,
                    },
                )?;
            }
            return Ok(Outcome::Finished {
                wall_time_s: report.wall_time_s,
                resumed: report.resumed_from_step.is_some(),
            });
        }
        Ok(Err(e)) => e.to_string(),
        Err(p) => format!("the solver panicked: {}", panic_message(p.as_ref())),
    };
    let status = StatusFile {
        status: "failed".into(),
        error: error.clone(),
        written_utc: crate::provenance::now_utc_rfc3339(),
    };
    let path = dir.join(STATUS_FILE);
    let text = toml::to_string(&status).map_err(|e| CampaignError::Write {
        path: path.clone(),
        message: e.to_string(),
    })?;
    write_atomic(&path, text.as_bytes())?;
    Ok(Outcome::Failed(error))
}

/// How to run a campaign locally.
#[derive(Clone, Debug)]
pub struct LocalOptions {
    /// Runs at the same time.
    pub jobs: usize,
    /// Worker threads of each run.
    pub threads_per_run: usize,
    /// Run failed runs again.
    pub retry_failed: bool,
    /// Report progress and each failure on stderr: a bar on a terminal, otherwise a line per
    /// finished run.
    pub progress: bool,
}

/// What a local campaign run did.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LocalReport {
    /// Runs in the campaign.
    pub total: usize,
    /// Runs that had finished before this invocation.
    pub finished_before: usize,
    /// Runs that had failed before and were not retried.
    pub failed_before: usize,
    /// Runs finished by this invocation (`resumed` of them from a checkpoint).
    pub finished_now: usize,
    /// Of `finished_now`, those resumed from a checkpoint.
    pub resumed: usize,
    /// Runs that failed in this invocation: (index, error).
    pub failed_now: Vec<(usize, String)>,
}

enum Event {
    Started,
    Done(usize, Result<Outcome, CampaignError>),
}

/// Runs every unfinished run of a planned campaign, `jobs` at a time.
pub fn run_local(cd: &CampaignDir, opts: &LocalOptions) -> Result<LocalReport, CampaignError> {
    let mut report = LocalReport {
        total: cd.runs.len(),
        ..LocalReport::default()
    };
    let mut queue = Vec::new();
    for r in &cd.runs {
        match run_state(&run_dir(&cd.dir, r.index)) {
            RunState::Finished => report.finished_before += 1,
            RunState::Failed(_) | RunState::Corrupt(_) if !opts.retry_failed => {
                report.failed_before += 1
            }
            _ => queue.push(r.index),
        }
    }
    if queue.is_empty() {
        return Ok(report);
    }

    // A line per finished run when stderr is a file: runs take minutes.
    let mut progress = Progress::stderr_every(opts.progress, Duration::ZERO);
    let mut done_now = 0usize;

    let next = AtomicUsize::new(0);
    let stop = AtomicBool::new(false);
    let (tx, rx) = mpsc::channel::<Event>();
    let mut first_error = None;
    std::thread::scope(|s| {
        for _ in 0..opts.jobs.clamp(1, queue.len()) {
            let tx = tx.clone();
            let (queue, next, stop) = (&queue, &next, &stop);
            s.spawn(move || {
                while !stop.load(Ordering::SeqCst) {
                    let k = next.fetch_add(1, Ordering::SeqCst);
                    let Some(&index) = queue.get(k) else { break };
                    let _ = tx.send(Event::Started);
                    let r = run_one(cd, index, opts.threads_per_run, opts.retry_failed);
                    if r.is_err() {
                        // Before the next run is taken, by this worker or another.
                        stop.store(true, Ordering::SeqCst);
                    }
                    let _ = tx.send(Event::Done(index, r));
                }
            });
        }
        drop(tx);
        let mut running = 0usize;
        for ev in rx {
            match ev {
                Event::Started => running += 1,
                Event::Done(index, r) => {
                    running -= 1;
                    done_now += 1;
                    match r {
                        Ok(Outcome::Finished { resumed, .. }) => {
                            report.finished_now += 1;
                            report.resumed += usize::from(resumed);
                        }
                        Ok(Outcome::Failed(e)) => {
                            progress.note(&format!("run {} failed: {e}", run_id(index)));
                            report.failed_now.push((index, e));
                        }
                        // Another process finished or failed it meanwhile.
                        Ok(Outcome::AlreadyFinished) => report.finished_before += 1,
                        Ok(Outcome::AlreadyFailed(_)) => report.failed_before += 1,
                        Err(e) => {
                            first_error.get_or_insert(e);
                        }
                    }
                    // Only on a finished run: in line mode every update is a line.
                    progress.update(Some(done_now as f64 / queue.len() as f64), || {
                        format!(
                            "{done_now}/{} runs this session; {} of {} done, {running} running, \
                             {} failed",
                            queue.len(),
                            report.finished_before + report.finished_now,
                            report.total,
                            report.failed_before + report.failed_now.len()
                        )
                    });
                }
            }
        }
    });
    progress.finish();
    report.failed_now.sort_by_key(|(i, _)| *i);
    match first_error {
        Some(e) => Err(e),
        None => Ok(report),
    }
}
