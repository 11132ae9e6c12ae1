//! The phases of a run beyond plain time stepping, as the run driver (`crate::sph::run`) calls
//! them: gravity, the damped relaxation before t = 0, the projectile at t = 0, the late-stage
//! switch at t_s, removal of escaping ejecta after each step, and the impact diagnostics at each
//! output. A resumed run rebuilds the same phase state from the scenario, the checkpoint's time
//! and `impact_setup.json` (written once at t = 0), so it continues exactly.

use std::path::{Path, PathBuf};

use crate::sph::conservation::Conserved;
use crate::sph::gravity::{G_SI, GravityModel};
use crate::sph::integrator::{Simulation, SolverError};
use crate::sph::late_stage::LateStage;
use crate::sph::relaxation::{RelaxationReport, relax};
use crate::sph::scenario::{Scenario, TargetSummary};

use super::record::{ImpactRecorder, RecordError};
use super::{Deposition, ImpactSpec, ImpactSummary, deposit, record_initial_positions};

/// A phase could not be carried out.
#[derive(Debug, thiserror::Error)]
pub enum PhaseError {
    /// The solver failed during the relaxation or after a model switch.
    #[error("{phase}: {source}")]
    Solver {
        /// Which phase.
        phase: &'static str,
        /// Cause.
        #[source]
        source: SolverError,
    },
    /// The impact diagnostics failed.
    #[error(transparent)]
    Record(#[from] RecordError),
    /// `impact_setup.json` could not be written or read.
    #[error("{path}: {message}")]
    Setup {
        /// File.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
}

/// What happened at t = 0, kept in `DIR/impact_setup.json` for resumes and the summary.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ImpactSetup {
    /// The projectile merger.
    pub deposition: Deposition,
    /// The relaxation before the impact, if any.
    pub relaxation: Option<RelaxationReport>,
    /// Conserved quantities right after the deposition (drifts are measured against it).
    pub reference: Conserved,
    /// Removal radius (m) from the body's centre of mass.
    pub removal_radius_m: f64,
    /// Initial particle spacing (m): the displacement threshold.
    pub spacing_m: f64,
    /// Softening (m) of the tree potential in the run's escape split (the gravity's), so that
    /// `ejecta analyze --run` splits as the run does. `None` in setups written before
    /// 2026-12-21.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub split_softening_m: Option<f64>,
    /// Opening angle of that tree (`[impact.diagnostics] opening_angle`). `None` before
    /// 2026-12-21.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub split_opening_angle: Option<f64>,
}

/// The `[impact]` part of `summary.toml`.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct ImpactReport {
    /// Outputs (β, ejected mass, cone angles, …) at the last output time.
    #[serde(flatten)]
    pub outputs: ImpactSummary,
    /// Setup at t = 0.
    pub setup: ImpactSetup,
}

/// Phase state of one run.
#[derive(Debug)]
pub struct RunPhases {
    late_stage: Vec<LateStage>,
    /// Number of late-stage switches done.
    switched: usize,
    impact: Option<ImpactPhase>,
    relaxation: Option<RelaxationReport>,
}

#[derive(Debug)]
struct ImpactPhase {
    setup: ImpactSetup,
    recorder: ImpactRecorder,
    g: f64,
}

fn gravity_constants(g: &GravityModel) -> (f64, f64) {
    match g {
        GravityModel::SelfGravity(s) => (s.g, s.softening_m),
        _ => (G_SI, 0.0),
    }
}

/// The file of a run folder that keeps what happened at t = 0 ([`ImpactSetup`]).
pub const IMPACT_SETUP_FILE: &str = "impact_setup.json";

fn setup_path(dir: &Path) -> PathBuf {
    dir.join(IMPACT_SETUP_FILE)
}

/// Reads the [`ImpactSetup`] a run wrote into its folder `dir` at t = 0.
pub fn read_impact_setup(dir: &Path) -> Result<ImpactSetup, PhaseError> {
    let path = setup_path(dir);
    let err = |message: String| PhaseError::Setup {
        path: path.clone(),
        message,
    };
    let text = std::fs::read_to_string(&path).map_err(|e| err(e.to_string()))?;
    serde_json::from_str(&text).map_err(|e| err(e.to_string()))
}

/// Largest distance of a particle from the centre of mass (m).
fn body_radius_m(sim: &Simulation) -> f64 {
    let p = &sim.particles;
    let m: f64 = p.mass_kg.iter().sum();
    let mut c = [0.0; 3];
    for (x, mi) in p.position_m.iter().zip(&p.mass_kg) {
        for k in 0..3 {
            c[k] += mi * x[k] / m;
        }
    }
    p.position_m
        .iter()
        .map(|x| ((x[0] - c[0]).powi(2) + (x[1] - c[1]).powi(2) + (x[2] - c[2]).powi(2)).sqrt())
        .fold(0.0, f64::max)
}

/// Mean (m/ρ)^{1/3} of the particles (m).
fn mean_spacing_m(sim: &Simulation) -> f64 {
    let p = &sim.particles;
    let n = p.len().max(1) as f64;
    p.mass_kg
        .iter()
        .zip(&p.density_kgm3)
        .map(|(m, r)| (m / r).cbrt())
        .sum::<f64>()
        / n
}

impl RunPhases {
    /// Fresh start at the initial state of `sim` (time 0): gravity, late-stage switches at
    /// t_s = 0 (before the relaxation, so the target relaxes in the law it will run with), the
    /// relaxation, and the projectile. `progress` is told the relaxation time.
    pub fn start(
        sim: &mut Simulation,
        scenario: &Scenario,
        target: Option<&TargetSummary>,
        dir: &Path,
        progress: impl FnMut(f64),
    ) -> Result<RunPhases, PhaseError> {
        let solver = |phase| move |source| PhaseError::Solver { phase, source };
        sim.gravity = scenario.gravity;
        sim.refresh().map_err(solver("gravity"))?;
        let mut phases = RunPhases {
            late_stage: scenario.late_stage.clone(),
            switched: 0,
            impact: None,
            relaxation: None,
        };
        phases.switch_due(sim)?;
        let relaxation = match &scenario.relaxation {
            Some(r) => Some(relax(sim, r, progress).map_err(solver("relaxation"))?),
            None => None,
        };
        let impact = match &scenario.impact {
            Some(spec) => {
                let radius = target.map_or_else(|| body_radius_m(sim), |t| t.largest_semi_axis_m);
                let spacing = target.map_or_else(|| mean_spacing_m(sim), |t| t.spacing_m);
                record_initial_positions(&mut sim.particles);
                let deposition = deposit(&mut sim.particles, &spec.projectile);
                sim.update_eos();
                sim.refresh().map_err(solver("projectile deposition"))?;
                let setup = ImpactSetup {
                    deposition,
                    relaxation,
                    reference: sim.conserved(),
                    removal_radius_m: spec.removal.radius_factor * radius,
                    spacing_m: spacing,
                    split_softening_m: Some(gravity_constants(&scenario.gravity).1),
                    split_opening_angle: Some(spec.diagnostics.opening_angle),
                };
                let path = setup_path(dir);
                let text = serde_json::to_string_pretty(&setup).map_err(|e| PhaseError::Setup {
                    path: path.clone(),
                    message: e.to_string(),
                })?;
                crate::sph::io::write_atomic(&path, text.as_bytes()).map_err(|e| {
                    PhaseError::Setup {
                        path: path.clone(),
                        message: e.to_string(),
                    }
                })?;
                Some(ImpactPhase::new(spec, setup, scenario, dir))
            }
            None => None,
        };
        phases.impact = impact;
        phases.relaxation = relaxation;
        Ok(phases)
    }

    /// Continues a run restored from a checkpoint at `sim.time_s`: gravity and, past t_s, the
    /// late-stage tables (the checkpoint's stresses are already scaled); the impact setup and
    /// the diagnostics recorded up to now.
    pub fn resume(
        sim: &mut Simulation,
        scenario: &Scenario,
        dir: &Path,
    ) -> Result<RunPhases, PhaseError> {
        sim.gravity = scenario.gravity;
        let mut switched = 0;
        let t = sim.time_s;
        for l in scenario
            .late_stage
            .iter()
            .take_while(|l| t >= l.switch_time_s)
        {
            l.apply_tables(sim);
            switched += 1;
        }
        let impact = match &scenario.impact {
            Some(spec) => {
                let setup = read_impact_setup(dir)?;
                let mut phase = ImpactPhase::new(spec, setup, scenario, dir);
                phase.recorder.resume(sim.time_s)?;
                Some(phase)
            }
            None => None,
        };
        let relaxation = impact.as_ref().and_then(|i| i.setup.relaxation);
        Ok(RunPhases {
            late_stage: scenario.late_stage.clone(),
            switched,
            impact,
            relaxation,
        })
    }

    /// Largest step allowed from time `t_s` so the run lands on the late-stage switch.
    pub fn ceiling_s(&self, t_s: f64) -> f64 {
        match self.late_stage.get(self.switched) {
            Some(l) if l.switch_time_s > t_s => l.switch_time_s - t_s,
            _ => f64::INFINITY,
        }
    }

    /// After every step: the late-stage switches once t ≥ t_s, and removal of escaping ejecta.
    pub fn after_step(&mut self, sim: &mut Simulation) -> Result<(), PhaseError> {
        self.switch_due(sim)?;
        if let Some(i) = &self.impact {
            let n = super::remove_escaping(&mut sim.particles, i.setup.removal_radius_m, i.g);
            if n > 0 {
                sim.refresh().map_err(|source| PhaseError::Solver {
                    phase: "ejecta removal",
                    source,
                })?;
            }
        }
        Ok(())
    }

    /// The late-stage switches whose time has come, in order.
    fn switch_due(&mut self, sim: &mut Simulation) -> Result<(), PhaseError> {
        while let Some(l) = self.late_stage.get(self.switched)
            && sim.time_s >= l.switch_time_s
        {
            l.switch(sim).map_err(|source| PhaseError::Solver {
                phase: "late-stage switch",
                source,
            })?;
            self.switched += 1;
        }
        Ok(())
    }

    /// At every output time: records the impact diagnostics; true when the run may stop
    /// (plateau reached with `stop_on_plateau`).
    pub fn at_output(&mut self, sim: &Simulation) -> Result<bool, PhaseError> {
        match &mut self.impact {
            Some(i) => {
                i.recorder.record(sim)?;
                Ok(i.recorder.should_stop())
            }
            None => Ok(false),
        }
    }

    /// The relaxation report (fresh runs, or from `impact_setup.json` after a resume).
    pub fn relaxation(&self) -> Option<RelaxationReport> {
        self.relaxation
    }

    /// The `[impact]` table of the summary (`None` without an impact or before any output).
    pub fn impact_report(&self) -> Option<ImpactReport> {
        let i = self.impact.as_ref()?;
        Some(ImpactReport {
            outputs: i.recorder.summary()?,
            setup: i.setup.clone(),
        })
    }
}

impl ImpactPhase {
    fn new(spec: &ImpactSpec, setup: ImpactSetup, scenario: &Scenario, dir: &Path) -> Self {
        let (g, softening) = gravity_constants(&scenario.gravity);
        let recorder = ImpactRecorder::new(
            dir,
            &spec.projectile,
            setup.deposition.injected_momentum_kgms,
            setup.deposition.injected_kinetic_energy_j(),
            &spec.diagnostics,
            setup.reference,
            setup.spacing_m,
            softening,
            g,
        );
        ImpactPhase { setup, recorder, g }
    }
}
