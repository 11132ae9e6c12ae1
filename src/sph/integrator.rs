//! Time integration: a second-order kick–drift–kick predictor–corrector with one right-hand-side
//! evaluation per step, and an adaptive global time step (`physics.md` §2).
//!
//! Step from t to t + Δt, with derivatives f_n = (a, ρ̇, u̇) known at t:
//! - predictor: x' = x + Δt v + ½Δt² a_n; v' = v + Δt a_n; ρ' = ρ + Δt ρ̇_n; u' = u + Δt u̇_n;
//! - evaluate f' at the predicted state;
//! - corrector (trapezoidal): v ← v + ½Δt(a_n + a'), ρ ← ρ + ½Δt(ρ̇_n + ρ̇'), u likewise;
//!   positions keep the predictor value (exact for the trapezoidal velocity).
//!
//! f' is reused as f_n of the next step, which is why checkpoints store the derivatives: a
//! resumed run then repeats the uninterrupted one bit for bit.

use rayon::prelude::*;

use super::artificial_stress::ArtificialStress;
use super::conservation::Conserved;
use super::derivatives::{
    ArtificialStressView, DensityMode, Derivatives, PorosityView, RhsConfig, StateView, StressView,
    evaluate_with_neighbours, limit_and_return,
};
use super::fracture::{DAMAGE_FIELD, FractureError, FractureState, Growth};
use super::gravity::{GRAVITY_FIELDS, GRAVITY_TIME_FIELD, GravityModel};
use super::material_table::{SolidMaterial, SphMaterial};
use super::neighbour_cache::SharedNeighbourCache;
use super::neighbours::NeighbourError;
use super::particles::{DISTENSION_FIELD, Particles, VISCOUS_HEATING_FIELD, field_in};
use super::porosity::PAlpha;
use super::strength::tensor::Tensor3;

/// Time-step control (`[time_step]` in a scenario).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TimeStepConfig {
    /// Courant number C in Δt ≤ C h/(c + 1.2(αc + β max|μ|)).
    pub cfl: f64,
    /// k in the acceleration criterion Δt ≤ k √(h/|a|).
    pub acceleration_factor: f64,
    /// Largest relative change of ρ per step, and of u per step where u decreases.
    pub max_relative_change: f64,
    /// A step below this aborts the run (collapsing time step), s.
    pub dt_min_s: f64,
    /// Optional ceiling on the step, s.
    pub dt_max_s: Option<f64>,
}

impl Default for TimeStepConfig {
    fn default() -> Self {
        Self {
            cfl: 0.3,
            acceleration_factor: 0.25,
            max_relative_change: 0.1,
            dt_min_s: 1e-16,
            dt_max_s: None,
        }
    }
}

/// Default skin of the reused neighbour lists. Skins of 0.08, 0.15 and 0.3 were within 5 % of
/// each other on the solid-step benchmark (docs/sph.md § Benchmark); 0.15 keeps searches rare
/// in slow flows while the filter reads few surplus candidates.
pub const DEFAULT_NEIGHBOUR_SKIN: f64 = 0.15;

/// Everything the solver needs besides particles and materials.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SolverConfig {
    /// Right-hand-side options (kernel, density mode, neighbour cap).
    pub rhs: RhsConfig,
    /// Time-step control.
    pub time_step: TimeStepConfig,
    /// Factor η in h = η (m/ρ)^{1/d}: sets the expected neighbour count.
    pub h_factor: f64,
    /// Lower bound on h, m.
    pub h_min_m: f64,
    /// Upper bound on h, m.
    pub h_max_m: f64,
    /// Skin s of the reused neighbour lists
    /// ([`NeighbourCache`](super::neighbour_cache::NeighbourCache)): candidates are searched
    /// with h × (1 + s) and filtered at every evaluation. It changes the cost, not the
    /// result; 0 searches afresh every time.
    pub neighbour_skin: f64,
}

/// η such that a sphere of radius 2h holds `neighbours` particles of volume m/ρ.
pub fn h_factor_for_neighbours(neighbours: f64, dimension: usize) -> f64 {
    let unit_volume = match dimension {
        1 => 2.0,
        2 => std::f64::consts::PI,
        _ => 4.0 / 3.0 * std::f64::consts::PI,
    };
    0.5 * (neighbours / unit_volume).powf(1.0 / dimension as f64)
}

/// Which criterion set the time step.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Limiter {
    /// Courant condition with the viscous signal speed.
    Courant,
    /// Acceleration criterion.
    Acceleration,
    /// Relative density change.
    Density,
    /// Relative (decreasing) internal-energy change.
    Energy,
    /// Growth of the tensile damage (physics.md §2).
    Damage,
    /// The configured `dt_max_s`.
    Ceiling,
    /// The caller's ceiling (the step lands on an output time).
    Output,
}

impl std::fmt::Display for Limiter {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let s = match self {
            Limiter::Courant => "Courant",
            Limiter::Acceleration => "acceleration",
            Limiter::Density => "density change",
            Limiter::Energy => "energy change",
            Limiter::Damage => "damage growth",
            Limiter::Ceiling => "dt_max",
            Limiter::Output => "output time",
        };
        f.write_str(s)
    }
}

/// The stable step and what limits it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TimeStepLimit {
    /// Largest stable step, s.
    pub dt_s: f64,
    /// Particle that sets it.
    pub particle: usize,
    /// Criterion that sets it.
    pub limiter: Limiter,
}

/// Why the solver stopped.
#[derive(Debug, thiserror::Error)]
pub enum SolverError {
    /// The flaws of a fracturing material could not be drawn.
    #[error(transparent)]
    Fracture(#[from] FractureError),
    /// The strength table does not have one entry per material.
    #[error("strength table has {solids} entries for {materials} materials")]
    SolidTable {
        /// Entries in the strength table.
        solids: usize,
        /// Materials in the run.
        materials: usize,
    },
    /// The porosity table does not have one entry per material.
    #[error("porosity table has {porosity} entries for {materials} materials")]
    PorosityTable {
        /// Entries in the porosity table.
        porosity: usize,
        /// Materials in the run.
        materials: usize,
    },
    /// Neighbour search failed.
    #[error("step {step}, t = {time_s:e} s: {source}")]
    Neighbours {
        /// Step number.
        step: u64,
        /// Simulated time, s.
        time_s: f64,
        /// Underlying error (names the particle).
        source: NeighbourError,
    },
    /// A field became NaN/infinite or density non-positive.
    #[error("step {step}, t = {time_s:e} s: particle {particle} has {quantity} = {value}")]
    NonFinite {
        /// Step number.
        step: u64,
        /// Simulated time, s.
        time_s: f64,
        /// Particle index.
        particle: usize,
        /// Which field.
        quantity: &'static str,
        /// Offending value.
        value: f64,
    },
    /// The stable step fell below `dt_min_s`.
    #[error(
        "step {step}, t = {time_s:e} s: time step collapsed to {dt_s:e} s (< dt_min_s = \
         {dt_min_s:e}), limited by the {limiter} criterion at particle {particle}"
    )]
    TimeStepCollapse {
        /// Step number.
        step: u64,
        /// Simulated time, s.
        time_s: f64,
        /// The step, s.
        dt_s: f64,
        /// The floor, s.
        dt_min_s: f64,
        /// Limiting particle.
        particle: usize,
        /// Limiting criterion.
        limiter: Limiter,
    },
}

/// A running simulation: state, materials, settings, and the derivatives at the current state.
#[derive(Clone, Debug)]
pub struct Simulation {
    /// Particle state.
    pub particles: Particles,
    /// Material table.
    pub materials: Vec<SphMaterial>,
    /// Solver settings.
    pub config: SolverConfig,
    /// Simulated time, s.
    pub time_s: f64,
    /// Completed steps.
    pub step: u64,
    /// Strength per material index (`None`: fluid). Empty, or all `None`, for hydrodynamics.
    pub solids: Vec<Option<SolidMaterial>>,
    /// P-α porosity per material index (`None`: dense). Empty, or all `None`, for dense runs.
    /// The distension α of each particle is the model field [`DISTENSION_FIELD`].
    pub porosity: Vec<Option<PAlpha>>,
    /// Artificial stress (Monaghan 2000) as a pair term in the momentum equation; disabled by
    /// default, and then the arithmetic is the one without it.
    pub artificial_stress: ArtificialStress,
    /// Prescribed-velocity particles (driven boundaries, element tests): where `true`, the
    /// particle keeps its velocity and moves ballistically; the forces on it are still
    /// evaluated (the reaction, in the derivatives). Empty (the default) means none. It is run
    /// configuration, not checkpointed state: set it again after a resume.
    pub fixed_velocity: Vec<bool>,
    /// Gravity added to the SPH accelerations (run configuration like `fixed_velocity`).
    pub gravity: GravityModel,
    /// Velocity damping time τ (s) of a relaxation: every SPH particle gets −v/τ added to its
    /// acceleration. `None` (the default) for physical runs.
    pub damping_time_s: Option<f64>,
    derivatives: Derivatives,
    /// Flaws of the fracturing materials (`None` without fracture); D is [`DAMAGE_FIELD`].
    fracture: Option<FractureState>,
    /// Neighbour lists reused between evaluations (not checkpointed: they only save work).
    neighbours: SharedNeighbourCache,
}

impl Simulation {
    /// Starts a hydrodynamic run: sets h from the density, evaluates the derivatives of the
    /// initial state.
    pub fn new(
        particles: Particles,
        materials: Vec<SphMaterial>,
        config: SolverConfig,
    ) -> Result<Self, SolverError> {
        Self::with_solids(particles, materials, Vec::new(), config)
    }

    /// Starts a run in which the materials with an entry in `solids` (one per material, or
    /// empty) carry deviatoric stress. The initial S is read from the particles' stress fields
    /// (zero when absent) and returned onto the yield surface.
    pub fn with_solids(
        particles: Particles,
        materials: Vec<SphMaterial>,
        solids: Vec<Option<SolidMaterial>>,
        config: SolverConfig,
    ) -> Result<Self, SolverError> {
        Self::with_models(
            particles,
            materials,
            solids,
            Vec::new(),
            ArtificialStress::default(),
            config,
        )
    }

    /// [`Simulation::with_solids`] with P-α porosity for the materials with an entry in
    /// `porosity` (one per material, or empty). Without a [`DISTENSION_FIELD`] in the
    /// particles, α starts at the model's α0 (1 for dense materials); a given field is kept
    /// (values below 1 are raised to 1). The initial α is then projected onto the crush curve.
    /// `artificial_stress` adds the Monaghan (2000) pair term when enabled.
    pub fn with_models(
        mut particles: Particles,
        materials: Vec<SphMaterial>,
        solids: Vec<Option<SolidMaterial>>,
        porosity: Vec<Option<PAlpha>>,
        artificial_stress: ArtificialStress,
        config: SolverConfig,
    ) -> Result<Self, SolverError> {
        if !solids.is_empty() && solids.len() != materials.len() {
            return Err(SolverError::SolidTable {
                solids: solids.len(),
                materials: materials.len(),
            });
        }
        if !porosity.is_empty() && porosity.len() != materials.len() {
            return Err(SolverError::PorosityTable {
                porosity: porosity.len(),
                materials: materials.len(),
            });
        }
        update_smoothing_lengths(&mut particles, &config);
        let mut sim = Simulation {
            particles,
            materials,
            config,
            time_s: 0.0,
            step: 0,
            solids,
            porosity,
            artificial_stress,
            fixed_velocity: Vec::new(),
            gravity: GravityModel::None,
            damping_time_s: None,
            derivatives: Derivatives::default(),
            fracture: None,
            neighbours: SharedNeighbourCache::default(),
        };
        if sim.has_strength() {
            let s = sim.particles.deviatoric_stress();
            sim.particles.set_deviatoric_stress(&s);
        }
        sim.init_distension();
        sim.init_fracture()?;
        let d = sim.evaluate_at_current()?;
        if config.rhs.density_mode == DensityMode::Summation {
            sim.particles.density_kgm3.clone_from(&d.density_kgm3);
        }
        sim.derivatives = d;
        sim.update_eos();
        sim.check_finite()?;
        Ok(sim)
    }

    /// Rebuilds a run from a checkpoint's content (the derivatives at the stored state). With
    /// fracture the flaws are drawn again from the seeds (the same ones as at the start) and
    /// the damage field comes from the checkpoint; fails when the flaws cannot be drawn.
    #[allow(clippy::too_many_arguments)]
    pub fn restore(
        particles: Particles,
        materials: Vec<SphMaterial>,
        solids: Vec<Option<SolidMaterial>>,
        config: SolverConfig,
        time_s: f64,
        step: u64,
        derivatives: Derivatives,
        porosity: Vec<Option<PAlpha>>,
        artificial_stress: ArtificialStress,
    ) -> Result<Self, SolverError> {
        let mut derivatives = derivatives;
        // A checkpoint without stress rates (written before a material had strength) resumes
        // with dS/dt = 0 rather than indexing past the end.
        if solids.iter().any(Option::is_some) && derivatives.stress_rate.len() != particles.len() {
            derivatives.stress_rate = vec![[[0.0; 3]; 3]; particles.len()];
        }
        let mut sim = Simulation {
            particles,
            materials,
            config,
            time_s,
            step,
            solids,
            porosity,
            artificial_stress,
            fixed_velocity: Vec::new(),
            gravity: GravityModel::None,
            damping_time_s: None,
            derivatives,
            fracture: None,
            neighbours: SharedNeighbourCache::default(),
        };
        // A checkpoint of the same run carries α; one without it starts from α0.
        sim.init_distension();
        sim.init_fracture()?;
        Ok(sim)
    }

    /// With fracture: draws the flaws from the materials' seeds and registers
    /// [`DAMAGE_FIELD`] at the initial damage (given values are kept, clamped into [0, 1]).
    fn init_fracture(&mut self) -> Result<(), SolverError> {
        self.fracture = FractureState::new(
            &self.particles,
            &self.materials,
            &self.solids,
            &self.porosity,
        )?;
        if self.fracture.is_some() {
            FractureState::init_damage(&mut self.particles, &self.solids);
        }
        Ok(())
    }

    /// The flaws of a run with fracture.
    pub fn fracture(&self) -> Option<&FractureState> {
        self.fracture.as_ref()
    }

    /// The stored damage (empty when the run has no fracture: D is then each material's
    /// constant).
    fn damage(&self) -> &[f64] {
        match self.fracture {
            Some(_) => self.particles.field(DAMAGE_FIELD).unwrap_or(&[]),
            None => &[],
        }
    }

    /// Damage growth at the current state (`None` without fracture), with the particles'
    /// deviatoric stresses `s` when already at hand.
    fn damage_growth(&self, s: Option<&[Tensor3]>) -> Option<Vec<Option<Growth>>> {
        let f = self.fracture.as_ref()?;
        let p = &self.particles;
        let removed = p.removed_mask();
        Some(match s {
            Some(s) => f.growth(p, s, &removed),
            None => f.growth(p, &p.deviatoric_stress(), &removed),
        })
    }

    /// Grows the damage over a step `dt` by `growth` (at the current state). Called before
    /// the predictor, so that P and S of the step are limited with the damage it ends with.
    fn update_damage(&mut self, growth: Option<&[Option<Growth>]>, dt: f64) {
        if let (Some(f), Some(g)) = (&self.fracture, growth) {
            f.advance(&mut self.particles, g, dt);
        }
    }

    /// With porosity: registers [`DISTENSION_FIELD`] at α0 (1 for dense materials) when the
    /// particles lack it, else raises given values below 1 to 1.
    fn init_distension(&mut self) {
        if !self.has_porosity() {
            return;
        }
        let given = self.particles.field(DISTENSION_FIELD).is_some();
        let models = &self.porosity;
        let p = &mut self.particles;
        let alpha0: Vec<f64> = p
            .material
            .iter()
            .map(|&m| {
                models
                    .get(m as usize)
                    .and_then(Option::as_ref)
                    .map_or(1.0, |pa| pa.alpha0)
            })
            .collect();
        let alpha = p.field_mut(DISTENSION_FIELD);
        for (a, a0) in alpha.iter_mut().zip(alpha0) {
            *a = if given { a.max(1.0) } else { a0 };
        }
    }

    /// True when some material has P-α porosity.
    pub fn has_porosity(&self) -> bool {
        self.porosity.iter().any(Option::is_some)
    }

    /// The porosity inputs of an evaluation with distension `alpha` (`None` for dense runs).
    fn porosity_view<'a>(&'a self, alpha: &'a [f64]) -> Option<PorosityView<'a>> {
        self.has_porosity().then_some(PorosityView {
            distension: alpha,
            models: &self.porosity,
        })
    }

    /// The artificial-stress inputs of an evaluation (`None` when disabled).
    fn artificial_view(&self) -> Option<ArtificialStressView> {
        self.artificial_stress
            .enabled
            .then_some(ArtificialStressView {
                settings: self.artificial_stress,
                h_factor: self.config.h_factor,
            })
    }

    /// The stored distension (empty when the run has no porosity).
    fn distension(&self) -> &[f64] {
        self.particles.field(DISTENSION_FIELD).unwrap_or(&[])
    }

    /// True when some material carries deviatoric stress.
    pub fn has_strength(&self) -> bool {
        self.solids.iter().any(Option::is_some)
    }

    /// The strength of material `material`, if it has one.
    fn solid_of(&self, material: u16) -> Option<&SolidMaterial> {
        self.solids.get(material as usize).and_then(Option::as_ref)
    }

    /// Neighbour searches so far (the other evaluations filtered the cached candidates).
    pub fn neighbour_searches(&self) -> u64 {
        self.neighbours.lock().searches()
    }

    /// Derivatives at the current state.
    pub fn derivatives(&self) -> &Derivatives {
        &self.derivatives
    }

    fn evaluate_at_current(&self) -> Result<Derivatives, SolverError> {
        let p = &self.particles;
        let view = StateView {
            position_m: &p.position_m,
            velocity_ms: &p.velocity_ms,
            mass_kg: &p.mass_kg,
            density_kgm3: &p.density_kgm3,
            internal_energy_jkg: &p.internal_energy_jkg,
            smoothing_length_m: &p.smoothing_length_m,
            material: &p.material,
        };
        let s = self.has_strength().then(|| p.deviatoric_stress());
        self.evaluate_state(&view, s.as_deref())
    }

    /// Re-evaluates the derivatives at the current state: call it after changing the run's
    /// configuration (gravity, damping, materials) or removing particles between steps. A
    /// cached gravity field is recomputed too.
    pub fn refresh(&mut self) -> Result<(), SolverError> {
        if self.gravity_cache_schedule().is_some() {
            self.update_gravity_cache();
        }
        self.derivatives = self.evaluate_at_current()?;
        Ok(())
    }

    /// Starts the energy budget's [`VISCOUS_HEATING_FIELD`] at zero (if not kept already) and
    /// re-evaluates the derivatives at the current state with the heating rate in them, so that
    /// the first step integrates it like u. Nothing else changes: the gravity field is not
    /// renewed, and the evaluation repeats the stored one.
    pub fn keep_viscous_heating(&mut self) -> Result<(), SolverError> {
        if self.particles.field(VISCOUS_HEATING_FIELD).is_none() {
            self.particles.field_mut(VISCOUS_HEATING_FIELD);
            self.derivatives = self.evaluate_at_current()?;
        }
        Ok(())
    }

    /// The renewal schedule of a cached self-gravity field, (steps, seconds) (`None`: evaluated
    /// every time).
    fn gravity_cache_schedule(&self) -> Option<(u64, f64)> {
        match &self.gravity {
            GravityModel::SelfGravity(s) if s.update_every_steps > 1 || s.update_every_s > 0.0 => {
                Some((s.update_every_steps.max(1), s.update_every_s))
            }
            _ => None,
        }
    }

    /// The cached gravity field ([`GRAVITY_FIELDS`]) when the run caches it.
    fn cached_gravity(&self) -> Option<Vec<[f64; 3]>> {
        self.gravity_cache_schedule()?;
        self.particles.vector_field(&GRAVITY_FIELDS)
    }

    /// Whether the cached gravity field is due for renewal at the start of this step: none yet,
    /// or `update_every_steps` divides the step and `update_every_s` has passed since it was
    /// computed. A fixed schedule of steps and the stored time ([`GRAVITY_TIME_FIELD`]), so a
    /// resumed run renews it at the same steps.
    fn gravity_cache_due(&self, steps: u64, seconds: f64) -> bool {
        if self.cached_gravity().is_none() {
            return true;
        }
        // A checkpoint written before the time was stored renews on the step schedule alone.
        let computed_at = self
            .particles
            .field(GRAVITY_TIME_FIELD)
            .and_then(|t| t.first().copied())
            .unwrap_or(f64::NEG_INFINITY);
        self.step.is_multiple_of(steps) && self.time_s - computed_at >= seconds
    }

    /// Recomputes the cached gravity field at the current positions.
    fn update_gravity_cache(&mut self) {
        let p = &self.particles;
        let removed = p.removed_mask();
        let g = self.gravity.field(&p.position_m, &p.mass_kg, &removed);
        self.particles
            .set_vector_field(&GRAVITY_FIELDS, &g.acceleration_ms2);
        let t = self.time_s;
        self.particles
            .field_mut(GRAVITY_TIME_FIELD)
            .iter_mut()
            .for_each(|x| *x = t);
    }

    /// The right-hand side at `view` with trial deviatoric stresses `stress` (when any material has
    /// strength), using the stored distension, this run's models and its error context; plus
    /// gravity and damping. Removed particles ([`super::particles::REMOVED_FIELD`]) are left out of the SPH sums
    /// (zero rates) and feel gravity only.
    fn evaluate_state(
        &self,
        view: &StateView<'_>,
        stress: Option<&[Tensor3]>,
    ) -> Result<Derivatives, SolverError> {
        let removed = self.particles.removed_mask();
        let mut d = if removed.iter().any(|&r| r) {
            self.evaluate_sph_subset(view, stress, &removed)?
        } else {
            self.evaluate_sph(view, stress, self.distension(), self.damage(), None)?
        };
        if !self.gravity.is_none() {
            let g = match self.cached_gravity() {
                Some(g) => g,
                None => {
                    self.gravity
                        .field(view.position_m, view.mass_kg, &removed)
                        .acceleration_ms2
                }
            };
            for (a, ga) in d.acceleration_ms2.iter_mut().zip(&g) {
                for k in 0..3 {
                    a[k] += ga[k];
                }
            }
        }
        if let Some(tau) = self.damping_time_s {
            for (i, (a, v)) in d
                .acceleration_ms2
                .iter_mut()
                .zip(view.velocity_ms)
                .enumerate()
            {
                if !removed.get(i).copied().unwrap_or(false) {
                    for k in 0..3 {
                        a[k] -= v[k] / tau;
                    }
                }
            }
        }
        Ok(d)
    }

    /// The SPH right-hand side over all particles of `view` (the particles `subset` of the
    /// run, or all of them).
    fn evaluate_sph(
        &self,
        view: &StateView<'_>,
        stress: Option<&[Tensor3]>,
        distension: &[f64],
        damage: &[f64],
        subset: Option<&[usize]>,
    ) -> Result<Derivatives, SolverError> {
        let stress = stress.map(|s| StressView {
            deviatoric_stress_pa: s,
            solids: &self.solids,
            damage,
        });
        let porosity = self.porosity_view(distension);
        let artificial = self.artificial_view();
        let rhs = &self.config.rhs;
        let mut cache = self.neighbours.lock();
        cache
            .update(
                self.config.neighbour_skin,
                view.position_m,
                view.smoothing_length_m,
                rhs.kernel.dimension(),
                rhs.max_neighbours,
                subset,
            )
            .map_err(|source| SolverError::Neighbours {
                step: self.step,
                time_s: self.time_s,
                source,
            })?;
        Ok(evaluate_with_neighbours(
            view,
            cache.list(),
            stress,
            porosity,
            artificial,
            &self.materials,
            rhs,
            self.particles.field(VISCOUS_HEATING_FIELD).is_some(),
        ))
    }

    /// The SPH right-hand side of the particles not `removed`, scattered back to full length
    /// (removed particles: zero rates, their density kept, no pressure or sound speed).
    fn evaluate_sph_subset(
        &self,
        view: &StateView<'_>,
        stress: Option<&[Tensor3]>,
        removed: &[bool],
    ) -> Result<Derivatives, SolverError> {
        let keep: Vec<usize> = (0..removed.len()).filter(|&i| !removed[i]).collect();
        let pick = |v: &[f64]| -> Vec<f64> { keep.iter().map(|&i| v[i]).collect() };
        let pick3 = |v: &[[f64; 3]]| -> Vec<[f64; 3]> { keep.iter().map(|&i| v[i]).collect() };
        let (x, vel) = (pick3(view.position_m), pick3(view.velocity_ms));
        let (m, rho) = (pick(view.mass_kg), pick(view.density_kgm3));
        let (u, h) = (
            pick(view.internal_energy_jkg),
            pick(view.smoothing_length_m),
        );
        let mat: Vec<u16> = keep.iter().map(|&i| view.material[i]).collect();
        let sub = StateView {
            position_m: &x,
            velocity_ms: &vel,
            mass_kg: &m,
            density_kgm3: &rho,
            internal_energy_jkg: &u,
            smoothing_length_m: &h,
            material: &mat,
        };
        let s_sub: Option<Vec<Tensor3>> = stress.map(|s| keep.iter().map(|&i| s[i]).collect());
        let alpha = self.distension();
        let a_sub = if alpha.is_empty() {
            Vec::new()
        } else {
            pick(alpha)
        };
        let dmg = self.damage();
        let d_sub = if dmg.is_empty() {
            Vec::new()
        } else {
            pick(dmg)
        };
        let d = self.evaluate_sph(&sub, s_sub.as_deref(), &a_sub, &d_sub, Some(&keep))?;
        let n = removed.len();
        let mut full = Derivatives {
            acceleration_ms2: vec![[0.0; 3]; n],
            density_rate: vec![0.0; n],
            energy_rate: vec![0.0; n],
            viscous_heating_rate: vec![0.0; n],
            max_mu_ms: vec![0.0; n],
            density_kgm3: view.density_kgm3.to_vec(),
            pressure_pa: vec![0.0; n],
            sound_speed_ms: vec![0.0; n],
            pair_count: d.pair_count,
            stress_rate: if d.stress_rate.is_empty() {
                Vec::new()
            } else {
                vec![[[0.0; 3]; 3]; n]
            },
        };
        for (k, &i) in keep.iter().enumerate() {
            full.acceleration_ms2[i] = d.acceleration_ms2[k];
            full.density_rate[i] = d.density_rate[k];
            full.energy_rate[i] = d.energy_rate[k];
            full.viscous_heating_rate[i] = d.viscous_heating_rate[k];
            full.max_mu_ms[i] = d.max_mu_ms[k];
            full.density_kgm3[i] = d.density_kgm3[k];
            full.pressure_pa[i] = d.pressure_pa[k];
            full.sound_speed_ms[i] = d.sound_speed_ms[k];
            if !d.stress_rate.is_empty() {
                full.stress_rate[i] = d.stress_rate[k];
            }
        }
        Ok(full)
    }

    /// Gravitational potential energy of the current state (J): ½Σmφ over the body for
    /// self-gravity (each pair once) plus Σmφ of the removed particles (their pair with the body),
    /// Σmφ for a uniform field, 0 without gravity.
    pub fn gravitational_energy_j(&self) -> f64 {
        let p = &self.particles;
        let removed = p.removed_mask();
        let f = self.gravity.field(&p.position_m, &p.mass_kg, &removed);
        let self_gravity = matches!(self.gravity, GravityModel::SelfGravity(_));
        (0..p.len())
            .map(|i| {
                let w = if self_gravity && !removed.get(i).copied().unwrap_or(false) {
                    0.5
                } else {
                    1.0
                };
                w * p.mass_kg[i] * f.potential_jkg[i]
            })
            .sum()
    }

    /// Conserved quantities of the current state, with the gravitational energy in the total.
    pub fn conserved(&self) -> Conserved {
        let mut c = Conserved::of(&self.particles);
        if !self.gravity.is_none() {
            c.gravitational_energy_j = self.gravitational_energy_j();
            c.total_energy_j += c.gravitational_energy_j;
        }
        c
    }

    /// Largest stable step at the current state (minimum over particles and criteria; ties go
    /// to the lowest particle index so the answer does not depend on the thread count).
    pub fn time_step(&self) -> TimeStepLimit {
        self.time_step_with(self.damage_growth(None).as_deref())
    }

    /// [`time_step`](Self::time_step) with the damage growth at the current state given.
    fn time_step_with(&self, growth: Option<&[Option<Growth>]>) -> TimeStepLimit {
        let p = &self.particles;
        let d = &self.derivatives;
        let ts = self.config.time_step;
        let continuity = self.config.rhs.density_mode == DensityMode::Continuity;
        let removed = p.removed_mask();
        let best = (0..p.len())
            .into_par_iter()
            .map(|i| {
                // Removed particles move ballistically in the body's field: no SPH constraint.
                if removed.get(i).copied().unwrap_or(false) {
                    return (f64::INFINITY, usize::MAX, Limiter::Ceiling);
                }
                let h = p.smoothing_length_m[i];
                let mut c = p.sound_speed_ms[i];
                // Solids: the longitudinal speed c_L = √((K + 4G/3)/ρ) = √(c² + 4G/(3ρ))
                // (physics.md §2).
                if let Some(solid) = self.solid_of(p.material[i])
                    && solid.shear_modulus_pa > 0.0
                {
                    c = (c * c + 4.0 * solid.shear_modulus_pa / (3.0 * p.density_kgm3[i])).sqrt();
                }
                let visc = &self.materials[p.material[i] as usize].viscosity;
                let signal = c + 1.2 * (visc.alpha * c + visc.beta * d.max_mu_ms[i]);
                let mut best = (f64::INFINITY, Limiter::Courant);
                let mut take = |dt: f64, lim: Limiter| {
                    if dt < best.0 {
                        best = (dt, lim);
                    }
                };
                if signal > 0.0 {
                    take(ts.cfl * h / signal, Limiter::Courant);
                }
                let a = d.acceleration_ms2[i];
                let amag = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
                if amag > 0.0 && !self.fixed_velocity.get(i).copied().unwrap_or(false) {
                    take(
                        ts.acceleration_factor * (h / amag).sqrt(),
                        Limiter::Acceleration,
                    );
                }
                let drho = d.density_rate[i].abs();
                if continuity && drho > 0.0 {
                    take(
                        ts.max_relative_change * p.density_kgm3[i] / drho,
                        Limiter::Density,
                    );
                }
                // Only a decreasing energy is limited: heating from a cold state at a shock is
                // physical and would otherwise stall the run. A solid starting cold (u ≈ 0) is
                // judged against u + c², the energy scale of its pressure (the thermal pressure
                // Γρu is small next to ρc² until u ~ c²), so tiny u does not stall the step; an
                // EOS in which u does not enter P is not limited at all.
                let du = d.energy_rate[i];
                let u = p.internal_energy_jkg[i];
                let mat = &self.materials[p.material[i] as usize];
                let scale = if self.solid_of(p.material[i]).is_some() {
                    u + p.sound_speed_ms[i] * p.sound_speed_ms[i]
                } else {
                    u
                };
                if du < 0.0 && u > 0.0 && mat.eos.depends_on_internal_energy() {
                    take(ts.max_relative_change * scale / -du, Limiter::Energy);
                }
                if let Some(g) = growth.and_then(|g| g.get(i)).and_then(Option::as_ref) {
                    take(g.time_step_limit(), Limiter::Damage);
                }
                (best.0, i, best.1)
            })
            .reduce(
                || (f64::INFINITY, usize::MAX, Limiter::Ceiling),
                |a, b| {
                    if b.0 < a.0 || (b.0 == a.0 && b.1 < a.1) {
                        b
                    } else {
                        a
                    }
                },
            );
        let mut limit = TimeStepLimit {
            dt_s: best.0,
            particle: if best.1 == usize::MAX { 0 } else { best.1 },
            limiter: best.2,
        };
        if let Some(max) = ts.dt_max_s
            && max < limit.dt_s
        {
            limit.dt_s = max;
            limit.limiter = Limiter::Ceiling;
        }
        limit
    }

    /// Advances by one step of at most `ceiling_s` (e.g. the time to the next output); returns
    /// the step taken. Fails on a collapsing step, a neighbour overflow or a non-finite state.
    pub fn advance(&mut self, ceiling_s: f64) -> Result<TimeStepLimit, SolverError> {
        // A cached gravity field is renewed on its schedule of steps and stored time (so a
        // resumed run, whose checkpoint carries both, renews it at the same steps); the
        // derivatives of the current state keep the field they were evaluated with.
        if let Some((steps, seconds)) = self.gravity_cache_schedule()
            && self.gravity_cache_due(steps, seconds)
        {
            self.update_gravity_cache();
        }
        // S at the start of the step, and one damage-growth evaluation for both the step limit
        // and the damage update (which leaves S alone).
        let s_old: Option<Vec<Tensor3>> = self
            .has_strength()
            .then(|| self.particles.deviatoric_stress());
        let growth = self.damage_growth(s_old.as_deref());
        let mut limit = self.time_step_with(growth.as_deref());
        if limit.dt_s < self.config.time_step.dt_min_s {
            return Err(SolverError::TimeStepCollapse {
                step: self.step,
                time_s: self.time_s,
                dt_s: limit.dt_s,
                dt_min_s: self.config.time_step.dt_min_s,
                particle: limit.particle,
                limiter: limit.limiter,
            });
        }
        if ceiling_s <= limit.dt_s {
            limit.dt_s = ceiling_s;
            limit.limiter = Limiter::Output;
        }
        let dt = limit.dt_s;
        self.update_damage(growth.as_deref(), dt);
        drop(growth);
        let continuity = self.config.rhs.density_mode == DensityMode::Continuity;
        let p = &self.particles;
        let f0 = &self.derivatives;
        let n = p.len();
        let half = 0.5 * dt;
        let fixed_velocity = &self.fixed_velocity;
        let fixed = |i: usize| fixed_velocity.get(i).copied().unwrap_or(false);
        let x_new: Vec<[f64; 3]> = (0..n)
            .into_par_iter()
            .map(|i| {
                let (x, v) = (p.position_m[i], p.velocity_ms[i]);
                let a = if fixed(i) {
                    [0.0; 3]
                } else {
                    f0.acceleration_ms2[i]
                };
                [
                    x[0] + dt * (v[0] + half * a[0]),
                    x[1] + dt * (v[1] + half * a[1]),
                    x[2] + dt * (v[2] + half * a[2]),
                ]
            })
            .collect();
        let v_pred: Vec<[f64; 3]> = (0..n)
            .into_par_iter()
            .map(|i| {
                let v = p.velocity_ms[i];
                let a = if fixed(i) {
                    [0.0; 3]
                } else {
                    f0.acceleration_ms2[i]
                };
                [v[0] + dt * a[0], v[1] + dt * a[1], v[2] + dt * a[2]]
            })
            .collect();
        let rho_pred: Vec<f64> = if continuity {
            (0..n)
                .into_par_iter()
                .map(|i| p.density_kgm3[i] + dt * f0.density_rate[i])
                .collect()
        } else {
            p.density_kgm3.clone()
        };
        let u_pred: Vec<f64> = (0..n)
            .into_par_iter()
            .map(|i| p.internal_energy_jkg[i] + dt * f0.energy_rate[i])
            .collect();
        let view = StateView {
            position_m: &x_new,
            velocity_ms: &v_pred,
            mass_kg: &p.mass_kg,
            density_kgm3: &rho_pred,
            internal_energy_jkg: &u_pred,
            smoothing_length_m: &p.smoothing_length_m,
            material: &p.material,
        };
        // Strength: S is predicted like ρ and u (the evaluation returns it onto the surface).
        let s_pred: Option<Vec<Tensor3>> = s_old.as_ref().map(|s0| {
            s0.par_iter()
                .zip(&f0.stress_rate)
                .map(|(s, r)| {
                    std::array::from_fn(|a| std::array::from_fn(|b| s[a][b] + dt * r[a][b]))
                })
                .collect()
        });
        // Porosity: the evaluation projects α (from the start of the step) onto the crush curve
        // at the predicted state; the stored α is advanced in `update_eos` after the corrector.
        let f1 = self.evaluate_state(&view, s_pred.as_deref())?;
        drop(v_pred);
        drop(u_pred);
        drop(rho_pred);
        drop(s_pred);
        let s_new: Option<Vec<Tensor3>> = s_old.map(|s0| {
            s0.par_iter()
                .zip(&self.derivatives.stress_rate)
                .zip(&f1.stress_rate)
                .map(|((s, r0), r1)| {
                    std::array::from_fn(|a| {
                        std::array::from_fn(|b| s[a][b] + half * (r0[a][b] + r1[a][b]))
                    })
                })
                .collect()
        });

        let p = &mut self.particles;
        let f0 = &self.derivatives;
        p.position_m = x_new;
        let fixed_velocity = &self.fixed_velocity;
        p.velocity_ms
            .par_iter_mut()
            .zip(&f0.acceleration_ms2)
            .zip(&f1.acceleration_ms2)
            .enumerate()
            .for_each(|(i, ((v, a0), a1))| {
                if fixed_velocity.get(i).copied().unwrap_or(false) {
                    return;
                }
                for k in 0..3 {
                    v[k] += half * (a0[k] + a1[k]);
                }
            });
        p.internal_energy_jkg
            .par_iter_mut()
            .zip(&f0.energy_rate)
            .zip(&f1.energy_rate)
            .for_each(|((u, d0), d1)| *u += half * (d0 + d1));
        // The energy budget, where the run keeps one: the viscous part of the same update.
        if p.field(VISCOUS_HEATING_FIELD).is_some() {
            p.field_mut(VISCOUS_HEATING_FIELD)
                .par_iter_mut()
                .zip(&f0.viscous_heating_rate)
                .zip(&f1.viscous_heating_rate)
                .for_each(|((q, d0), d1)| *q += half * (d0 + d1));
        }
        if continuity {
            p.density_kgm3
                .par_iter_mut()
                .zip(&f0.density_rate)
                .zip(&f1.density_rate)
                .for_each(|((r, d0), d1)| *r += half * (d0 + d1));
        } else {
            p.density_kgm3.clone_from(&f1.density_kgm3);
        }
        if let Some(s) = &s_new {
            p.set_deviatoric_stress(s);
        }
        self.derivatives = f1;
        self.time_s += dt;
        self.step += 1;
        update_smoothing_lengths(&mut self.particles, &self.config);
        self.update_eos();
        self.check_finite()?;
        Ok(limit)
    }

    /// Pressure and sound speed at the current (corrected) state; with strength, also the
    /// tension limit of P and the return of S onto the yield surface at that P (so after every
    /// step √J2 ≤ Y(P, D) holds for the stored S and P).
    pub fn update_eos(&mut self) {
        let strength = self.has_strength();
        let porous = self.has_porosity();
        let p = &mut self.particles;
        let mats = &self.materials;
        let mut alpha = if porous {
            p.field(DISTENSION_FIELD)
                .map(<[f64]>::to_vec)
                .unwrap_or_default()
        } else {
            Vec::new()
        };
        let (rho, u, mat) = (&p.density_kgm3, &p.internal_energy_jkg, &p.material);
        // Porous particles are left to P-α below, which evaluates the EOS itself.
        let models = &self.porosity;
        let by_p_alpha = |i: usize| {
            !alpha.is_empty() && models.get(mat[i] as usize).is_some_and(Option::is_some)
        };
        (&mut p.pressure_pa[..], &mut p.sound_speed_ms[..])
            .into_par_iter()
            .enumerate()
            .for_each(|(i, (pr, c))| {
                if by_p_alpha(i) {
                    return;
                }
                let (pp, cc) = mats[mat[i] as usize].pressure_sound_speed(rho[i], u[i]);
                *pr = pp;
                *c = cc;
            });
        if porous {
            // α ← min(α, α_crush(P_s(αρ, u)/α)) at the corrected state: compaction only.
            (
                &mut p.pressure_pa[..],
                &mut p.sound_speed_ms[..],
                &mut alpha[..],
            )
                .into_par_iter()
                .enumerate()
                .for_each(|(i, (pr, c, a))| {
                    if let Some(pa) = models.get(mat[i] as usize).and_then(Option::as_ref) {
                        let st = pa.update(*a, rho[i], u[i], &mats[mat[i] as usize].eos);
                        (*pr, *c, *a) = (st.pressure_pa, st.sound_speed_ms, st.alpha);
                    }
                });
            if let Some(f) = p
                .model_fields
                .iter_mut()
                .find(|f| f.name == DISTENSION_FIELD)
            {
                f.values = alpha;
            }
        }
        if !strength {
            return;
        }
        let mut s = p.deviatoric_stress();
        let solids = &self.solids;
        // Borrowed beside the pressure column written below, not copied. D is read only with
        // fracture, α only with low-density weakening; an empty column means the material's value.
        let column = |on: bool, name: &str| {
            on.then(|| field_in(&p.model_fields, name))
                .flatten()
                .unwrap_or(&[])
        };
        let damage = column(self.fracture.is_some(), DAMAGE_FIELD);
        let weakened = solids.iter().flatten().any(|s| s.weakening.is_some());
        let distension = column(weakened, DISTENSION_FIELD);
        (&mut p.pressure_pa[..], &mut s[..])
            .into_par_iter()
            .enumerate()
            .for_each(|(i, (pr, si))| {
                if let Some(solid) = &solids[mat[i] as usize] {
                    let d = damage.get(i).copied().unwrap_or(solid.damage);
                    let a = distension.get(i).copied().unwrap_or(1.0);
                    (*pr, *si) = limit_and_return(solid, d, *pr, si, rho[i], a);
                }
            });
        p.set_deviatoric_stress(&s);
    }

    /// First particle (by index) with a non-finite field or a non-positive density.
    fn check_finite(&self) -> Result<(), SolverError> {
        let p = &self.particles;
        let bad = (0..p.len()).into_par_iter().find_first(|&i| {
            !(p.position_m[i].iter().all(|v| v.is_finite())
                && p.velocity_ms[i].iter().all(|v| v.is_finite())
                && p.internal_energy_jkg[i].is_finite()
                && p.pressure_pa[i].is_finite()
                && p.density_kgm3[i].is_finite()
                && p.density_kgm3[i] > 0.0
                && p.model_fields.iter().all(|f| f.values[i].is_finite()))
        });
        let Some(i) = bad else { return Ok(()) };
        let (quantity, value) = if let Some(v) = p.position_m[i].iter().find(|v| !v.is_finite()) {
            ("position", *v)
        } else if let Some(v) = p.velocity_ms[i].iter().find(|v| !v.is_finite()) {
            ("velocity", *v)
        } else if !p.internal_energy_jkg[i].is_finite() {
            ("internal energy", p.internal_energy_jkg[i])
        } else if !p.pressure_pa[i].is_finite() {
            ("pressure", p.pressure_pa[i])
        } else if let Some(f) = p.model_fields.iter().find(|f| !f.values[i].is_finite()) {
            (model_field_label(&f.name), f.values[i])
        } else {
            ("density", p.density_kgm3[i])
        };
        Err(SolverError::NonFinite {
            step: self.step,
            time_s: self.time_s,
            particle: i,
            quantity,
            value,
        })
    }
}

/// A static label for a model field in [`SolverError::NonFinite`].
fn model_field_label(name: &str) -> &'static str {
    if super::particles::STRESS_FIELDS.contains(&name) {
        "deviatoric stress"
    } else {
        "model field"
    }
}

/// h_i = clamp(η (m_i/ρ_i)^{1/d}, h_min, h_max): keeps the expected neighbour count at the target.
pub fn update_smoothing_lengths(p: &mut Particles, cfg: &SolverConfig) {
    let d = cfg.rhs.kernel.dimension();
    let inv_d = 1.0 / d as f64;
    let (m, rho) = (&p.mass_kg, &p.density_kgm3);
    p.smoothing_length_m
        .par_iter_mut()
        .enumerate()
        .for_each(|(i, h)| {
            let vol = m[i] / rho[i];
            let raw = cfg.h_factor
                * match d {
                    1 => vol,
                    2 => vol.sqrt(),
                    3 => vol.cbrt(),
                    _ => vol.powf(inv_d),
                };
            // NaN (ρ ≤ 0 upstream) keeps the old h; check_finite reports the cause.
            if raw.is_finite() {
                *h = raw.clamp(cfg.h_min_m, cfg.h_max_m);
            }
        });
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sph::conservation::Conserved;
    use crate::sph::eos::{Eos, IdealGas};
    use crate::sph::interactions::ViscosityParams;
    use crate::sph::kernel::{Kernel, KernelKind};
    use rand::{RngExt, SeedableRng, rngs::StdRng};

    /// A jittered cubic lattice of unit size: `side`³ particles of density 1, velocity from
    /// `velocity(rng, x)` and u from `u(rng)`, alternating materials 0 and 1 along x.
    fn lattice(
        side: usize,
        seed: u64,
        mut velocity: impl FnMut(&mut StdRng, [f64; 3]) -> [f64; 3],
        mut u: impl FnMut(&mut StdRng) -> f64,
    ) -> Particles {
        let mut rng = StdRng::seed_from_u64(seed);
        let dx = 1.0 / side as f64;
        let eta = h_factor_for_neighbours(50.0, 3);
        let mut p = Particles::default();
        for k in 0..side {
            for j in 0..side {
                for i in 0..side {
                    let mut x = [i as f64 * dx, j as f64 * dx, k as f64 * dx];
                    for c in &mut x {
                        *c += 0.2 * dx * rng.random_range(-1.0..1.0);
                    }
                    let v = velocity(&mut rng, x);
                    let u = u(&mut rng);
                    p.push(x, v, dx.powi(3), 1.0, u, eta * dx, (i % 2) as u16);
                }
            }
        }
        p
    }

    fn cube_config(side: usize) -> SolverConfig {
        let dx = 1.0 / side as f64;
        let eta = h_factor_for_neighbours(50.0, 3);
        SolverConfig {
            rhs: RhsConfig {
                kernel: Kernel::new(KernelKind::WendlandC2, 3),
                density_mode: DensityMode::Continuity,
                max_neighbours: 512,
                interfaces: Default::default(),
            },
            time_step: TimeStepConfig::default(),
            h_factor: eta,
            h_min_m: 0.1 * eta * dx,
            h_max_m: 10.0 * eta * dx,
            neighbour_skin: DEFAULT_NEIGHBOUR_SKIN,
        }
    }

    /// A velocity with components uniform in [−1, 1) (the lattice position is not used).
    fn random_velocity(rng: &mut StdRng, _x: [f64; 3]) -> [f64; 3] {
        [
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        ]
    }

    fn gas_cube(side: usize, seed: u64, balsara: bool) -> Simulation {
        let p = lattice(side, seed, random_velocity, |rng| {
            rng.random_range(0.5..2.0)
        });
        let mats = (0..2)
            .map(|k| SphMaterial {
                name: format!("gas{k}"),
                eos: Eos::IdealGas(IdealGas {
                    gamma: if k == 0 { 1.4 } else { 5.0 / 3.0 },
                }),
                viscosity: ViscosityParams {
                    alpha: 1.0 + k as f64,
                    beta: 2.0,
                    balsara,
                },
            })
            .collect();
        Simulation::new(p, mats, cube_config(side)).unwrap()
    }

    /// A cold pressureless cube (P = K(ρ/ρ0 − 1) with K = 10⁻³⁰⁰ Pa) in which only the
    /// artificial viscosity does work, with the energy-budget field switched on.
    fn dust_cube(velocity: impl FnMut(&mut StdRng, [f64; 3]) -> [f64; 3]) -> Simulation {
        let p = lattice(8, 3, velocity, |_| 0.0);
        let mats = (0..2)
            .map(|k| SphMaterial {
                name: format!("dust{k}"),
                eos: Eos::Murnaghan(crate::sph::eos::Murnaghan {
                    rho0_kgm3: 1.0,
                    k0_pa: 1e-300,
                    n: 1.0,
                    rho_limit: 0.0,
                }),
                viscosity: ViscosityParams {
                    alpha: 1.0,
                    beta: 2.0 + k as f64,
                    balsara: false,
                },
            })
            .collect();
        let mut sim = Simulation::new(p, mats, cube_config(8)).unwrap();
        sim.keep_viscous_heating().unwrap();
        sim
    }

    /// Without pressure, u changes only by the viscous heating, so the budget field must carry
    /// all of it, and the kinetic energy lost is the heat to the integrator's accuracy.
    #[test]
    fn viscous_heating_is_the_whole_heating_of_a_pressureless_flow() {
        let mut sim = dust_cube(random_velocity);
        let c0 = Conserved::of(&sim.particles);
        for _ in 0..30 {
            sim.advance(f64::INFINITY).unwrap();
        }
        let c1 = Conserved::of(&sim.particles);
        let p = &sim.particles;
        let q = p.field(VISCOUS_HEATING_FIELD).unwrap();
        assert!(q.iter().all(|&q| q >= 0.0), "heating is never negative");
        let heat: f64 = q.iter().zip(&p.mass_kg).map(|(q, m)| q * m).sum();
        let du: f64 = p
            .internal_energy_jkg
            .iter()
            .zip(&p.mass_kg)
            .map(|(u, m)| u * m)
            .sum();
        assert!(heat > 0.01 * c0.kinetic_energy_j, "heat {heat:e}");
        assert!(
            (heat - du).abs() <= 1e-12 * du,
            "Σmq {heat:e} against Σm Δu {du:e}"
        );
        let lost = c0.kinetic_energy_j - c1.kinetic_energy_j;
        // The rest is the integrator's energy error on a random velocity field at CFL 0.3
        // (measured 2.0e-3 of the heat, which is 31 % of the initial kinetic energy).
        assert!(
            (lost - heat).abs() <= 5e-3 * heat,
            "ΔKE {lost:e} against heat {heat:e}"
        );
    }

    /// In a homologous expansion (v = x − x̄) no pair approaches, so nothing is heated.
    #[test]
    fn an_expanding_flow_is_not_heated() {
        let mut sim = dust_cube(|_, x| x.map(|c| c - 0.5));
        for _ in 0..10 {
            sim.advance(f64::INFINITY).unwrap();
        }
        let q = sim.particles.field(VISCOUS_HEATING_FIELD).unwrap();
        assert!(q.iter().all(|&q| q == 0.0));
        assert!(
            sim.particles
                .internal_energy_jkg
                .iter()
                .all(|&u| u.abs() < 1e-290)
        );
    }

    /// The skin of the reused neighbour lists changes how often they are searched, never the
    /// state: runs with s = 0 (a search at every step) and s = 0.3 agree bit for bit.
    #[test]
    fn neighbour_skin_changes_the_cost_not_the_result() {
        let run = |skin: f64| {
            let mut sim = gas_cube(8, 5, true);
            sim.config.neighbour_skin = skin;
            let before = sim.neighbour_searches();
            for _ in 0..40 {
                sim.advance(f64::INFINITY).unwrap();
            }
            let searches = sim.neighbour_searches() - before;
            (sim.particles, searches)
        };
        let ((fresh, every_step), (skinned, searches)) = (run(0.0), run(0.3));
        assert_eq!(fresh, skinned);
        assert_eq!(every_step, 40, "one search per step");
        assert!(
            (2..20).contains(&searches),
            "{searches} searches in 40 steps"
        );
    }

    #[test]
    fn momentum_and_angular_momentum_conserved_to_round_off_energy_drift_small() {
        for balsara in [false, true] {
            let mut sim = gas_cube(10, 11, balsara);
            let c0 = Conserved::of(&sim.particles);
            for _ in 0..30 {
                sim.advance(f64::INFINITY).unwrap();
            }
            let c1 = Conserved::of(&sim.particles);
            let scale = c0.momentum_scale_kgms;
            for a in 0..3 {
                let dp = (c1.momentum_kgms[a] - c0.momentum_kgms[a]).abs();
                assert!(dp < 1e-14 * scale, "ΔP[{a}] = {dp:e} (scale {scale:e})");
                // Pair forces are central, so angular momentum is conserved as well; the box
                // is of unit size, so Σ m|v| also sets the scale of L (measured ΔL ≈ 1e-16).
                let dl = (c1.angular_momentum_kgm2s[a] - c0.angular_momentum_kgm2s[a]).abs();
                assert!(dl < 1e-13 * scale, "ΔL[{a}] = {dl:e}");
            }
            let drift = (c1.total_energy_j - c0.total_energy_j) / c0.total_energy_j;
            // Second-order integrator at CFL 0.3 on a random velocity field: measured 3e-4 (3e-5
            // with the Balsara switch).
            assert!(drift.abs() < 2e-3, "energy drift {drift:e}");
            assert!(
                c1.kinetic_energy_j < c0.kinetic_energy_j,
                "viscosity must dissipate"
            );
        }
    }

    #[test]
    fn non_finite_state_is_reported_with_particle_and_field() {
        let sim = gas_cube(4, 1, false);
        let (mut p, mats, cfg) = (sim.particles.clone(), sim.materials.clone(), sim.config);
        p.internal_energy_jkg[5] = f64::NAN;
        let e = Simulation::new(p, mats, cfg).unwrap_err();
        assert!(
            matches!(
                e,
                SolverError::NonFinite {
                    step: 0,
                    particle: 5,
                    quantity: "internal energy",
                    ..
                }
            ),
            "{e}"
        );
        let msg = e.to_string();
        assert!(
            msg.contains("particle 5") && msg.contains("step 0"),
            "{msg}"
        );
    }

    #[test]
    fn time_step_obeys_each_criterion() {
        let sim = gas_cube(6, 2, false);
        let lim = sim.time_step();
        let p = &sim.particles;
        let d = sim.derivatives();
        for i in 0..p.len() {
            let vis = &sim.materials[p.material[i] as usize].viscosity;
            let c = p.sound_speed_ms[i];
            let h = p.smoothing_length_m[i];
            let cfl = 0.3 * h / (c + 1.2 * (vis.alpha * c + vis.beta * d.max_mu_ms[i]));
            assert!(lim.dt_s <= cfl * (1.0 + 1e-15));
            let a = d.acceleration_ms2[i];
            let amag = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
            assert!(lim.dt_s <= 0.25 * (h / amag).sqrt() * (1.0 + 1e-15));
        }
        assert!(lim.dt_s > 0.0 && lim.particle < p.len());
    }

    #[test]
    fn density_and_energy_limits_bind_when_the_allowed_change_is_small() {
        // Gas: the energy limit acts only where u falls; with a 1e-4 allowed relative change
        // both limits are far below the CFL and acceleration steps of this state.
        let mut sim = gas_cube(6, 2, false);
        sim.config.time_step.max_relative_change = 1e-4;
        let lim = sim.time_step();
        let (p, d) = (&sim.particles, sim.derivatives());
        let mut best = (f64::INFINITY, Limiter::Ceiling, usize::MAX);
        for i in 0..p.len() {
            let rho_dt = 1e-4 * p.density_kgm3[i] / d.density_rate[i].abs();
            assert!(lim.dt_s <= rho_dt * (1.0 + 1e-15), "particle {i}");
            if rho_dt < best.0 {
                best = (rho_dt, Limiter::Density, i);
            }
            let du = d.energy_rate[i];
            if du < 0.0 {
                let u_dt = 1e-4 * p.internal_energy_jkg[i] / -du;
                assert!(lim.dt_s <= u_dt * (1.0 + 1e-15), "particle {i}");
                if u_dt < best.0 {
                    best = (u_dt, Limiter::Energy, i);
                }
            }
        }
        assert!(
            d.energy_rate.iter().any(|&e| e < 0.0),
            "no cooling particle"
        );
        assert_eq!((lim.dt_s, lim.limiter, lim.particle), best);
    }

    #[test]
    fn smoothing_lengths_follow_the_density_within_their_bounds() {
        let sim = gas_cube(4, 3, false);
        let mut p = sim.particles.clone();
        let cfg = sim.config;
        let free = cfg.h_factor * (p.mass_kg[0] / p.density_kgm3[0]).cbrt();
        p.density_kgm3[1] = 1e-9; // rarefied: h would be ~1e3 times larger, capped at h_max
        p.density_kgm3[2] = 1e9; // compressed: h would be ~1e-3 times smaller, raised to h_min
        update_smoothing_lengths(&mut p, &cfg);
        assert!((p.smoothing_length_m[0] - free).abs() <= 1e-15 * free);
        assert_eq!(p.smoothing_length_m[1], cfg.h_max_m);
        assert_eq!(p.smoothing_length_m[2], cfg.h_min_m);
    }
}
