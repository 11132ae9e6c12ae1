//! The impact experiment on top of the SPH solver: the projectile, removal of escaping ejecta,
//! and the impact diagnostics recorded during a run (`diagnostics.csv`, the `[impact]` table of
//! `summary.toml`). The generic solver pieces it relies on (gravity, relaxation, late stage)
//! live in `crate::sph`; DART's numbers live in `data/` and the scenario files.

pub mod driver;
pub mod projectile;
pub mod record;
pub mod removal;
pub mod resolution;

pub use driver::{ImpactReport, ImpactSetup, PhaseError, RunPhases};
pub use projectile::{Deposition, ProjectileSpec, Representation, deposit};
pub use record::{ImpactDiagnosticsSpec, ImpactRecorder, ImpactSummary};
pub use removal::{RemovalSpec, remove_escaping};
pub use resolution::Resolution;

/// Model-field names of the pre-impact position (m), kept per particle for the displaced mass
/// and for `ejecta analyze --initial` on any later snapshot.
pub const INITIAL_POSITION_FIELDS: [&str; 3] = ["initial_x", "initial_y", "initial_z"];

/// `[impact]` of a scenario.
#[derive(Clone, Debug, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct ImpactSpec {
    /// The projectile (`[impact.projectile]`).
    pub projectile: ProjectileSpec,
    /// Removal of escaping ejecta (`[impact.removal]`; defaults apply when absent).
    #[serde(default)]
    pub removal: RemovalSpec,
    /// Diagnostics settings (`[impact.diagnostics]`).
    #[serde(default)]
    pub diagnostics: ImpactDiagnosticsSpec,
}

/// Stores the current positions as the pre-impact positions ([`INITIAL_POSITION_FIELDS`]).
pub fn record_initial_positions(p: &mut crate::sph::particles::Particles) {
    let x = p.position_m.clone();
    p.set_vector_field(&INITIAL_POSITION_FIELDS, &x);
}

/// The pre-impact positions, if recorded.
pub fn initial_positions(p: &crate::sph::particles::Particles) -> Option<Vec<[f64; 3]>> {
    p.vector_field(&INITIAL_POSITION_FIELDS)
}
