//! The run driver behind `ejecta simulate`: output cadence, snapshots, `log.csv`, checkpoints,
//! resume, progress report and `summary.toml`.
//!
//! A run is a pure function of its scenario file: the state written at any step does not depend
//! on the thread count, on checkpoint cadence, or on whether the run was resumed.

use std::fmt::Write as _;
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use sha2::{Digest, Sha256};

use crate::provenance::hex;

use super::conservation::Conserved;
use super::integrator::{Limiter, Simulation, SolverError, TimeStepLimit};
use super::io::progress::Progress;
use super::io::{checkpoint, material_names, push_number, write_atomic, write_snapshot};
use super::material_table::SphMaterial;
use super::particles::{Particles, VISCOUS_HEATING_FIELD};
use super::relaxation::RelaxationReport;
use super::scenario::TargetSummary;
use super::scenario::{Scenario, ScenarioError, SnapshotFormat};
use crate::impact::{ImpactReport, PhaseError, Resolution, RunPhases};

/// Command-line level options of a run.
#[derive(Clone, Debug)]
pub struct RunOptions {
    /// Output folder.
    pub out_dir: PathBuf,
    /// Continue from the newest valid checkpoint in `out_dir/checkpoints`.
    pub resume: bool,
    /// Overrides the scenario's snapshot format.
    pub format: Option<SnapshotFormat>,
    /// Report progress on stderr: a bar on a terminal, a line a minute otherwise.
    pub progress: bool,
    /// Worker threads in use (recorded in the summary).
    pub threads: usize,
    /// Resolution preset applied to the scenario's target (`--resolution`); part of the
    /// run's identity for resumes.
    pub resolution: Option<Resolution>,
}

/// What a finished run reports.
#[derive(Clone, Debug, serde::Serialize)]
pub struct RunReport {
    /// Steps taken in total (including those before a resume).
    pub steps: u64,
    /// Final simulated time, s.
    pub time_s: f64,
    /// Number of particles.
    pub particles: usize,
    /// Snapshots written by this invocation.
    pub snapshots_written: usize,
    /// Step the run was resumed from, if any.
    pub resumed_from_step: Option<u64>,
    /// Wall-clock time of this invocation, s.
    pub wall_time_s: f64,
    /// Particle-steps per wall-clock second in this invocation.
    pub particle_steps_per_s: f64,
    /// Diagnostics of the run's state at t = 0 (also after a resume: checkpoints carry it).
    pub initial: Conserved,
    /// Diagnostics at the end.
    pub last: Conserved,
    /// The run stopped before its end time because β and the ejected mass were on a plateau
    /// (`impact.diagnostics.stop_on_plateau`).
    pub stopped_on_plateau: bool,
    /// The run had reached its end time and written its summary before this invocation
    /// (`--resume` of a finished run): nothing was run or rewritten.
    #[serde(skip)]
    pub already_finished: bool,
}

/// Why a run failed.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// Bad scenario.
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    /// The solver stopped; the last state was written to `snapshot`.
    #[error("{source}; last state written to {}", snapshot.display())]
    Solver {
        /// What went wrong (step, time, particle).
        source: SolverError,
        /// Snapshot of the state at the failure.
        snapshot: PathBuf,
    },
    /// A file could not be written or read.
    #[error("{}: {source}", path.display())]
    Io {
        /// File or folder.
        path: PathBuf,
        /// OS error.
        source: std::io::Error,
    },
    /// The checkpoint belongs to another scenario.
    #[error(
        "{}: written by a scenario with SHA-256 {found}, but {scenario} has SHA-256 {expected}; \
         resume with the original scenario or use a fresh --out folder",
        checkpoint.display()
    )]
    ScenarioMismatch {
        /// Checkpoint file.
        checkpoint: PathBuf,
        /// Scenario file.
        scenario: String,
        /// Hash in the checkpoint.
        found: String,
        /// Hash of the scenario given now.
        expected: String,
    },
    /// Relaxation, projectile, late-stage switch, ejecta removal or impact diagnostics failed.
    #[error(transparent)]
    Phase(#[from] PhaseError),
    /// A checkpoint file named explicitly could not be read.
    #[error("{}: {source}", path.display())]
    Checkpoint {
        /// Checkpoint file.
        path: PathBuf,
        /// Why it was rejected.
        source: checkpoint::CheckpointError,
    },
    /// A run folder holds no valid checkpoint.
    #[error("{}: no valid checkpoint{}", dir.display(), match newest {
        Some(why) => format!("; the newest was rejected: {why}"),
        None => " (a run writes them when its scenario sets `[output] \
                 checkpoint_every_steps` or `checkpoint_every_minutes`)".into(),
    })]
    NoCheckpoint {
        /// The folder searched.
        dir: PathBuf,
        /// The newest checkpoint file there and why it was rejected, if there was one.
        newest: Option<String>,
    },
}

fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> RunError + '_ {
    move |source| RunError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// Header of `log.csv`.
pub const LOG_HEADER: &str = "step,time,dt,kinetic_energy,internal_energy,total_energy,\
momentum_x,momentum_y,momentum_z,angular_momentum_x,angular_momentum_y,angular_momentum_z,\
mass,dt_limiter,dt_particle,viscous_heating";

fn log_row(sim: &Simulation, last: Option<&TimeStepLimit>) -> String {
    let c = sim.conserved();
    let (dt, lim, part) = match last {
        Some(l) => (l.dt_s, l.limiter.to_string(), l.particle.to_string()),
        None => (0.0, String::new(), String::new()),
    };
    let mut s = sim.step.to_string();
    for v in [
        sim.time_s,
        dt,
        c.kinetic_energy_j,
        c.internal_energy_j,
        c.total_energy_j,
        c.momentum_kgms[0],
        c.momentum_kgms[1],
        c.momentum_kgms[2],
        c.angular_momentum_kgm2s[0],
        c.angular_momentum_kgm2s[1],
        c.angular_momentum_kgm2s[2],
        c.mass_kg,
    ] {
        s.push(',');
        push_number(&mut s, v);
    }
    let _ = write!(s, ",{lim},{part},");
    if let Some(q) = sim.particles.field(VISCOUS_HEATING_FIELD) {
        let heat: f64 = q
            .iter()
            .zip(&sim.particles.mass_kg)
            .map(|(q, m)| q * m)
            .sum();
        push_number(&mut s, heat);
    }
    s.push('\n');
    s
}

struct Outputs {
    snapshots: PathBuf,
    checkpoints: PathBuf,
    log: PathBuf,
    format: SnapshotFormat,
}

impl Outputs {
    fn snapshot(&self, sim: &Simulation, index: u64) -> Result<PathBuf, RunError> {
        self.write_particles(&sim.particles, &sim.materials, sim.time_s, index)
    }

    fn write_particles(
        &self,
        particles: &Particles,
        materials: &[SphMaterial],
        time_s: f64,
        index: u64,
    ) -> Result<PathBuf, RunError> {
        let path = self
            .snapshots
            .join(format!("{index:05}.{}", self.format.extension()));
        let names = material_names(materials);
        write_snapshot(&path, self.format, particles, &names, index, time_s)
            .map_err(io_err(&path))?;
        Ok(path)
    }

    fn append_log(&self, row: &str) -> Result<(), RunError> {
        let mut f = std::fs::OpenOptions::new()
            .append(true)
            .create(true)
            .open(&self.log)
            .map_err(io_err(&self.log))?;
        f.write_all(row.as_bytes()).map_err(io_err(&self.log))
    }
}

/// Reads and parses the scenario at `path` with the `resolution` preset applied, and returns
/// it with the SHA-256 that identifies the run in its checkpoints (the file's bytes plus the
/// preset, which changes the run).
fn load_scenario(
    path: &Path,
    resolution: Option<Resolution>,
) -> Result<(Scenario, [u8; 32]), RunError> {
    let text = std::fs::read(path).map_err(|source| ScenarioError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let mut hasher = Sha256::new();
    hasher.update(&text);
    if let Some(r) = resolution {
        hasher.update(format!("\nresolution = {r}\n").as_bytes());
    }
    let sha: [u8; 32] = hasher.finalize().into();
    let text = String::from_utf8(text).map_err(|e| ScenarioError::Parse {
        path: path.to_path_buf(),
        message: format!("not UTF-8: {e}"),
    })?;
    let mut scenario = Scenario::from_toml(&text, path)?;
    if let Some(r) = resolution
        && !r.apply(&mut scenario)
    {
        return Err(ScenarioError::Invalid {
            path: path.to_path_buf(),
            key: "initial".into(),
            message: format!("--resolution {r} needs a `target` initial condition"),
        }
        .into());
    }
    Ok((scenario, sha))
}

/// Refuses a checkpoint written by another scenario (or resolution preset) than `sha`'s.
fn check_owner(
    path: &Path,
    ck: &checkpoint::Checkpoint,
    scenario_path: &Path,
    sha: &[u8; 32],
) -> Result<(), RunError> {
    if ck.scenario_sha256 == *sha {
        return Ok(());
    }
    Err(RunError::ScenarioMismatch {
        checkpoint: path.to_path_buf(),
        scenario: scenario_path.display().to_string(),
        found: hex(&ck.scenario_sha256),
        expected: hex(sha),
    })
}

/// Runs the scenario at `scenario_path` to its end time.
pub fn run(scenario_path: &Path, opts: &RunOptions) -> Result<RunReport, RunError> {
    let wall = Instant::now();
    let (scenario, sha) = load_scenario(scenario_path, opts.resolution)?;
    let base = scenario_path.parent().unwrap_or(Path::new("."));
    let setup = scenario.build(scenario_path, base)?;
    let target_summary = setup.target.clone();

    let out = Outputs {
        snapshots: opts.out_dir.join("snapshots"),
        checkpoints: opts.out_dir.join("checkpoints"),
        log: opts.out_dir.join("log.csv"),
        format: opts.format.unwrap_or(scenario.output.format),
    };
    std::fs::create_dir_all(&out.snapshots).map_err(io_err(&out.snapshots))?;

    let end = scenario.run.end_time_s;
    let interval = scenario.output.interval_s;
    let output_time = |k: u64| match interval {
        Some(dt) => (k as f64 * dt).min(end),
        None => {
            if k == 0 {
                0.0
            } else {
                end
            }
        }
    };

    let mut snapshots_written = 0usize;
    let mut resumed_from_step = None;
    let mut already_finished = false;
    let resumed = if opts.resume {
        let (found, rejected) =
            checkpoint::load_latest(&out.checkpoints).map_err(io_err(&out.checkpoints))?;
        for (p, e) in &rejected {
            eprintln!("warning: skipping checkpoint {}: {e}", p.display());
        }
        match found {
            Some((path, ck)) => {
                check_owner(&path, &ck, scenario_path, &sha)?;
                // A summary is only written when a run ends (at its end time or earlier, e.g.
                // on a plateau), so one that ends at this checkpoint's step marks it finished.
                already_finished =
                    summary_ends_at(&opts.out_dir.join("summary.toml"), &sha, ck.step);
                Some(ck)
            }
            None => {
                eprintln!(
                    "note: no valid checkpoint in {}; starting from t = 0",
                    out.checkpoints.display()
                );
                None
            }
        }
    } else {
        None
    };

    let mut initial_state = None;
    // One report for the relaxation and the run, so that its clock counts from the start.
    let mut progress = Progress::stderr(opts.progress);
    let (mut sim, mut next_output, mut phases) = match resumed {
        Some(ck) => {
            let mut config = setup.solver;
            config.h_min_m = ck.h_min_m;
            config.h_max_m = ck.h_max_m;
            resumed_from_step = Some(ck.step);
            initial_state = Some(ck.initial);
            // Drop log rows written after the checkpoint; they will be written again.
            let kept = std::fs::read_to_string(&out.log)
                .unwrap_or_default()
                .lines()
                .filter(|l| {
                    l.split(',')
                        .next()
                        .and_then(|s| s.parse::<u64>().ok())
                        .is_none_or(|s| s <= ck.step)
                })
                .fold(String::new(), |mut acc, l| {
                    acc.push_str(l);
                    acc.push('\n');
                    acc
                });
            let kept = if kept.is_empty() {
                format!("{LOG_HEADER}\n")
            } else {
                kept
            };
            write_atomic(&out.log, kept.as_bytes()).map_err(io_err(&out.log))?;
            let mut sim = Simulation::restore(
                ck.particles,
                setup.materials,
                setup.solids,
                config,
                ck.time_s,
                ck.step,
                ck.derivatives,
                setup.porosity,
                setup.artificial_stress,
            )
            .map_err(|source| RunError::Solver {
                source,
                snapshot: out.checkpoints.clone(),
            })?;
            sim.fixed_velocity = setup.fixed_velocity.clone();
            let phases = RunPhases::resume(&mut sim, &scenario, &opts.out_dir)?;
            (sim, ck.next_output, phases)
        }
        None => {
            let initial = setup.particles.clone();
            let materials = setup.materials.clone();
            let mut sim = match Simulation::with_models(
                setup.particles,
                setup.materials,
                setup.solids,
                setup.porosity,
                setup.artificial_stress,
                setup.solver,
            ) {
                Ok(sim) => sim,
                Err(source) => {
                    let snapshot = out.write_particles(&initial, &materials, 0.0, 0)?;
                    return Err(RunError::Solver { source, snapshot });
                }
            };
            sim.fixed_velocity = setup.fixed_velocity.clone();
            let phases = RunPhases::start(
                &mut sim,
                &scenario,
                target_summary.as_ref(),
                &opts.out_dir,
                |t| progress.update(None, || format!("relaxation: t = {t:.4e} s")),
            );
            let mut phases = match phases {
                Ok(p) => p,
                Err(e) => {
                    progress.abandon();
                    out.snapshot(&sim, 0)?;
                    return Err(e.into());
                }
            };
            // The budget starts at t = 0, after the relaxation.
            if scenario.output.viscous_heating
                && let Err(source) = sim.keep_viscous_heating()
            {
                let snapshot = out.snapshot(&sim, 0)?;
                return Err(RunError::Solver { source, snapshot });
            }
            progress = progress.next_phase();
            write_atomic(&out.log, format!("{LOG_HEADER}\n").as_bytes())
                .map_err(io_err(&out.log))?;
            out.append_log(&log_row(&sim, None))?;
            out.snapshot(&sim, 0)?;
            phases.at_output(&sim)?;
            snapshots_written += 1;
            (sim, 1, phases)
        }
    };
    let initial = initial_state.unwrap_or_else(|| sim.conserved());
    let start_step = sim.step;

    let ck_steps = scenario.output.checkpoint_every_steps;
    let ck_minutes = scenario.output.checkpoint_every_minutes;
    let checkpointing = ck_steps.is_some() || ck_minutes.is_some();
    let mut last_ck_wall = Instant::now();
    let save_checkpoint = |sim: &Simulation, next_output: u64| -> Result<(), RunError> {
        let ck = checkpoint::Checkpoint {
            scenario_sha256: sha,
            step: sim.step,
            time_s: sim.time_s,
            next_output,
            h_min_m: sim.config.h_min_m,
            h_max_m: sim.config.h_max_m,
            initial,
            particles: sim.particles.clone(),
            derivatives: sim.derivatives().clone(),
        };
        checkpoint::write(&out.checkpoints, &ck, scenario.output.checkpoints_kept)
            .map_err(io_err(&out.checkpoints))?;
        Ok(())
    };

    let mut stopped_on_plateau = false;
    while sim.time_s < end {
        let target = output_time(next_output);
        let ceiling = (target - sim.time_s).min(phases.ceiling_s(sim.time_s));
        let limit = match sim.advance(ceiling) {
            Ok(l) => l,
            Err(source) => {
                // A collapsing step leaves the state untouched; a non-finite state is written
                // as it is, so the offending particle can be inspected.
                let snapshot = out.snapshot(&sim, next_output)?;
                progress.abandon();
                return Err(RunError::Solver { source, snapshot });
            }
        };
        let at_output = sim.time_s >= target
            || (limit.limiter == Limiter::Output && target - sim.time_s <= 1e-12 * target.abs());
        if at_output {
            // Land exactly on the output time (no accumulated round-off in t).
            sim.time_s = target;
        }
        if let Err(e) = phases.after_step(&mut sim) {
            out.snapshot(&sim, next_output)?;
            progress.abandon();
            return Err(e.into());
        }
        if at_output {
            stopped_on_plateau = phases.at_output(&sim)?;
            let last = stopped_on_plateau || sim.time_s >= end;
            if next_output.is_multiple_of(scenario.output.snapshot_every_outputs) || last {
                out.snapshot(&sim, next_output)?;
                snapshots_written += 1;
            }
            next_output += 1;
            out.append_log(&log_row(&sim, Some(&limit)))?;
        } else if sim.step % scenario.output.log_every_steps == 0 {
            out.append_log(&log_row(&sim, Some(&limit)))?;
        }
        let due_steps = ck_steps.is_some_and(|n| sim.step % n == 0);
        let due_time = ck_minutes.is_some_and(|m| last_ck_wall.elapsed().as_secs_f64() >= 60.0 * m);
        if due_steps || due_time {
            save_checkpoint(&sim, next_output)?;
            last_ck_wall = Instant::now();
        }
        progress.update(Some(sim.time_s / end), || {
            format!(
                "t = {:.4e} s  step {}  dt = {:.3e} s ({})",
                sim.time_s, sim.step, limit.dt_s, limit.limiter
            )
        });
        if stopped_on_plateau {
            eprintln!(
                "note: beta and the ejected mass reached a plateau at t = {:.4e} s; stopping",
                sim.time_s
            );
            break;
        }
    }
    progress.finish();
    if checkpointing && !already_finished {
        save_checkpoint(&sim, next_output)?;
    }

    let wall_time_s = wall.elapsed().as_secs_f64();
    let steps_here = sim.step - start_step;
    let report = RunReport {
        steps: sim.step,
        time_s: sim.time_s,
        particles: sim.particles.len(),
        snapshots_written,
        resumed_from_step,
        wall_time_s,
        particle_steps_per_s: steps_here as f64 * sim.particles.len() as f64
            / wall_time_s.max(1e-9),
        initial,
        last: sim.conserved(),
        stopped_on_plateau,
        already_finished,
    };
    if !already_finished {
        let extras = SummaryExtras {
            target: target_summary.as_ref(),
            relaxation: phases.relaxation(),
            impact: phases.impact_report(),
        };
        write_summary(
            &opts.out_dir,
            scenario_path,
            &sha,
            &scenario,
            opts,
            &report,
            &extras,
        )?;
    }
    Ok(report)
}

/// Whether `path` is a readable summary of a run of the scenario with SHA-256 `sha` that
/// ended at `step`.
fn summary_ends_at(path: &Path, sha: &[u8; 32], step: u64) -> bool {
    let Some(t) = std::fs::read_to_string(path)
        .ok()
        .and_then(|t| t.parse::<toml::Table>().ok())
    else {
        return false;
    };
    let same_scenario = t
        .get("provenance")
        .and_then(|p| p.get("scenario_sha256"))
        .and_then(|s| s.as_str())
        .is_some_and(|s| s == hex(sha));
    let steps = t
        .get("run")
        .and_then(|r| r.get("steps"))
        .and_then(|s| s.as_integer());
    same_scenario && steps.and_then(|s| u64::try_from(s).ok()) == Some(step)
}

#[derive(serde::Serialize)]
struct Summary<'a> {
    provenance: Provenance,
    run: &'a RunReport,
    #[serde(skip_serializing_if = "Option::is_none")]
    target: Option<&'a TargetSummary>,
    #[serde(skip_serializing_if = "Option::is_none")]
    relaxation: Option<RelaxationReport>,
    #[serde(skip_serializing_if = "Option::is_none")]
    impact: Option<ImpactReport>,
    settings: &'a Scenario,
}

/// The parts of the summary beyond the run itself: the built target, the relaxation and the
/// impact outputs (absent for runs without them).
struct SummaryExtras<'a> {
    target: Option<&'a TargetSummary>,
    relaxation: Option<RelaxationReport>,
    impact: Option<ImpactReport>,
}

#[derive(serde::Serialize)]
struct Provenance {
    ejecta_version: &'static str,
    git_commit: &'static str,
    written_utc: String,
    scenario: String,
    scenario_sha256: String,
    threads: usize,
    snapshot_format: SnapshotFormat,
    #[serde(skip_serializing_if = "Option::is_none")]
    resolution: Option<Resolution>,
}

fn write_summary(
    out_dir: &Path,
    scenario_path: &Path,
    sha: &[u8; 32],
    scenario: &Scenario,
    opts: &RunOptions,
    report: &RunReport,
    extras: &SummaryExtras,
) -> Result<(), RunError> {
    let summary = Summary {
        provenance: Provenance {
            ejecta_version: crate::provenance::VERSION,
            git_commit: crate::provenance::GIT_COMMIT,
            written_utc: crate::provenance::now_utc_rfc3339(),
            scenario: scenario_path.display().to_string(),
            scenario_sha256: hex(sha),
            threads: opts.threads,
            snapshot_format: opts.format.unwrap_or(scenario.output.format),
            resolution: opts.resolution,
        },
        run: report,
        target: extras.target,
        relaxation: extras.relaxation,
        impact: extras.impact.clone(),
        settings: scenario,
    };
    let path = out_dir.join("summary.toml");
    let text = toml::to_string(&summary).map_err(|e| RunError::Io {
        path: path.clone(),
        source: std::io::Error::other(e.to_string()),
    })?;
    write_atomic(&path, text.as_bytes()).map_err(io_err(&path))
}

/// What [`export_checkpoint`] wrote.
#[derive(Debug)]
pub struct Exported {
    /// The checkpoint read.
    pub checkpoint: PathBuf,
    /// Newer checkpoints of the run folder that were skipped, and why.
    pub skipped: Vec<(PathBuf, checkpoint::CheckpointError)>,
    /// Step of the state.
    pub step: u64,
    /// Simulated time of the state (s).
    pub time_s: f64,
    /// Particles written.
    pub particles: usize,
}

/// Writes the particle state of a checkpoint as a snapshot at `to`, in `format`: a look at a
/// run in progress, or at one that stopped, without running it or touching its folder. `from`
/// is a checkpoint file or a run folder (its newest valid checkpoint). The checkpoint must
/// belong to `scenario_path` with `resolution` (as for a resume); the scenario's build names
/// the materials.
pub fn export_checkpoint(
    scenario_path: &Path,
    resolution: Option<Resolution>,
    from: &Path,
    format: SnapshotFormat,
    to: &Path,
) -> Result<Exported, RunError> {
    let (scenario, sha) = load_scenario(scenario_path, resolution)?;
    let (path, ck, skipped) = if from.is_dir() {
        let dir = from.join("checkpoints");
        let (found, skipped) = checkpoint::load_latest(&dir).map_err(io_err(&dir))?;
        let Some((path, ck)) = found else {
            let newest = skipped
                .first()
                .map(|(p, why)| format!("{}: {why}", p.display()));
            return Err(RunError::NoCheckpoint { dir, newest });
        };
        (path, ck, skipped)
    } else {
        let ck = std::fs::read(from)
            .map_err(checkpoint::CheckpointError::from)
            .and_then(|b| checkpoint::decode(&b))
            .map_err(|source| RunError::Checkpoint {
                path: from.to_path_buf(),
                source,
            })?;
        (from.to_path_buf(), ck, Vec::new())
    };
    check_owner(&path, &ck, scenario_path, &sha)?;
    let base = scenario_path.parent().unwrap_or(Path::new("."));
    let setup = scenario.build(scenario_path, base)?;
    let names = material_names(&setup.materials);
    write_snapshot(to, format, &ck.particles, &names, ck.step, ck.time_s).map_err(io_err(to))?;
    Ok(Exported {
        checkpoint: path,
        skipped,
        step: ck.step,
        time_s: ck.time_s,
        particles: ck.particles.len(),
    })
}
