//! Damped relaxation of a target before the impact (physics.md §7: relax to |v| < 10⁻⁴ m/s).
//!
//! The run is advanced with the velocity damping −v/τ for a set duration (gravity and all models
//! on), after which the velocities are zeroed, and the clock and the step counter are reset so
//! the impact happens at t = 0 from a target at rest in its self-consistent pressure state.

use super::integrator::{Simulation, SolverError};

/// `[relaxation]` of a scenario.
#[derive(Clone, Copy, Debug, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct Relaxation {
    /// Simulated duration of the relaxation (s).
    pub duration_s: f64,
    /// Damping time τ (s): accelerations get −v/τ.
    pub damping_time_s: f64,
}

/// Outcome of [`relax`].
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RelaxationReport {
    /// Steps taken.
    pub steps: u64,
    /// Largest particle speed at the end, before the velocities were zeroed (m/s).
    pub residual_speed_ms: f64,
}

/// Invalid relaxation settings.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("relaxation.{key} = {value} must be finite and > 0")]
pub struct RelaxationError {
    /// Key under `[relaxation]`.
    pub key: &'static str,
    /// Offending value.
    pub value: f64,
}

impl Relaxation {
    /// Checks both times are finite and > 0.
    pub fn validate(&self) -> Result<(), RelaxationError> {
        for (key, value) in [
            ("duration_s", self.duration_s),
            ("damping_time_s", self.damping_time_s),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err(RelaxationError { key, value });
            }
        }
        Ok(())
    }
}

/// Relaxes `sim` (see the module docs); `progress` is called after every step with the time.
pub fn relax(
    sim: &mut Simulation,
    r: &Relaxation,
    mut progress: impl FnMut(f64),
) -> Result<RelaxationReport, SolverError> {
    let saved = sim.damping_time_s;
    sim.damping_time_s = Some(r.damping_time_s);
    sim.refresh()?;
    let start = sim.step;
    while sim.time_s < r.duration_s {
        sim.advance(r.duration_s - sim.time_s)?;
        progress(sim.time_s);
    }
    let residual = sim
        .particles
        .velocity_ms
        .iter()
        .map(|v| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt())
        .fold(0.0, f64::max);
    let steps = sim.step - start;
    for v in &mut sim.particles.velocity_ms {
        *v = [0.0; 3];
    }
    sim.damping_time_s = saved;
    sim.time_s = 0.0;
    sim.step = 0;
    sim.refresh()?;
    Ok(RelaxationReport {
        steps,
        residual_speed_ms: residual,
    })
}
