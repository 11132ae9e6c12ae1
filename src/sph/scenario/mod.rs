//! Scenario files: the TOML schema of `ejecta simulate`, its validation, and the construction of
//! the initial particle set, material table and solver settings.
//!
//! Every section rejects unknown keys; errors name the file and the key (and, where the TOML
//! parser knows it, the line).

mod generators;
mod particle_file;
mod target_ic;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

pub use generators::{BlastSpec, LatticeSpec, Region, ShockTubeSpec, TubeState};
pub use particle_file::{FileSpec, read_particle_file};

use super::artificial_stress::ArtificialStress;
use super::derivatives::{DensityMode, RhsConfig};
use super::eos::Eos;
use super::gravity::GravityModel;
use super::integrator::{
    DEFAULT_NEIGHBOUR_SKIN, Simulation, SolverConfig, SolverError, TimeStepConfig,
    h_factor_for_neighbours,
};
use super::interactions::{Interfaces, ViscosityParams};
use super::kernel::{Kernel, KernelKind};
use super::late_stage::LateStage;
use super::material::{Material, SolidParams};
use super::material_table::{SolidMaterial, SphMaterial};
use super::particles::Particles;
use super::porosity::PAlpha;
use super::relaxation::Relaxation;
pub use target_ic::TargetSummary;

/// Snapshot file format.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SnapshotFormat {
    /// VTK XML UnstructuredGrid (ParaView, pyvista, meshio).
    #[default]
    Vtu,
    /// One row per particle with a header line.
    Csv,
    /// HDF5 in the H5Part layout (`io::h5part`); only in builds with the `hdf5` feature. The
    /// variant always exists so that a scenario asking for it gets a clear error, not a
    /// parse failure.
    Hdf5,
}

/// Why `hdf5` snapshots are refused by a build without the `hdf5` feature.
pub const HDF5_UNAVAILABLE: &str = "`hdf5` snapshots need a build with the optional HDF5 \
     support: rebuild with `cargo build --release --features hdf5` (needs the system HDF5 \
     library, e.g. Debian's libhdf5-dev), or use `vtu` or `csv`";

impl std::str::FromStr for SnapshotFormat {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let format = match s {
            "vtu" => SnapshotFormat::Vtu,
            "csv" => SnapshotFormat::Csv,
            "hdf5" => SnapshotFormat::Hdf5,
            _ => {
                return Err(format!(
                    "unknown snapshot format `{s}` (expected `vtu`, `csv` or `hdf5`)"
                ));
            }
        };
        format.available().map(|()| format)
    }
}

impl SnapshotFormat {
    /// File extension without the dot.
    pub fn extension(self) -> &'static str {
        match self {
            SnapshotFormat::Vtu => "vtu",
            SnapshotFormat::Csv => "csv",
            SnapshotFormat::Hdf5 => "h5part",
        }
    }

    /// `Ok` when this build can write the format; otherwise why not.
    pub fn available(self) -> Result<(), String> {
        if self == SnapshotFormat::Hdf5 && !cfg!(feature = "hdf5") {
            Err(HDF5_UNAVAILABLE.to_string())
        } else {
            Ok(())
        }
    }
}

/// Most snapshots a run may write: a guard against an `interval_s` typo (ms for s) that
/// would fill the disk.
pub const MAX_SNAPSHOTS: u64 = 100_000;

/// A whole scenario file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Dimension and end time.
    pub run: RunSection,
    /// Discretisation options.
    #[serde(default)]
    pub sph: SphSection,
    /// Time-step control.
    #[serde(default)]
    pub time_step: TimeStepConfig,
    /// Snapshots, log and checkpoints.
    #[serde(default)]
    pub output: OutputSection,
    /// Materials by name (`[materials.<name>]`).
    pub materials: BTreeMap<String, MaterialSpec>,
    /// Initial conditions (`[[initial]]`), concatenated in file order.
    pub initial: Vec<InitialCondition>,
    /// Gravity (`[gravity]`, `type = "uniform" | "self"`; none by default).
    #[serde(default, skip_serializing_if = "GravityModel::is_none")]
    pub gravity: GravityModel,
    /// Damped relaxation before t = 0 (`[relaxation]`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub relaxation: Option<Relaxation>,
    /// Late-stage fast integration (`[[late_stage]]`, one block per switch, in increasing
    /// `switch_time_s`: each lowers the sound speed further).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub late_stage: Vec<LateStage>,
    /// An impact: projectile, ejecta removal, impact diagnostics (`[impact]`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub impact: Option<crate::impact::ImpactSpec>,
}

/// `[run]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunSection {
    /// Number of spatial dimensions (1, 2 or 3).
    pub dimension: usize,
    /// Simulated end time, s.
    pub end_time_s: f64,
}

/// `[sph]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SphSection {
    /// Kernel family.
    pub kernel: KernelKind,
    /// Continuity (default) or summation density.
    pub density: DensityMode,
    /// Expected neighbour count that sets h = η(m/ρ)^{1/d}; default 8 (1D), 20 (2D), 60 (3D).
    pub target_neighbours: Option<f64>,
    /// Neighbour-count cap; exceeding it stops the run naming the particle.
    pub max_neighbours: usize,
    /// h never falls below this multiple of the smallest initial h.
    pub h_min_factor: f64,
    /// h never exceeds this multiple of the largest initial h.
    pub h_max_factor: f64,
    /// Skin s of the reused neighbour lists (candidates searched with h × (1 + s)); changes
    /// the cost only, never the result. 0 searches afresh at every step.
    pub neighbour_skin: f64,
    /// Artificial stress against the tensile instability (`{ enabled = true, epsilon = 0.3,
    /// exponent = 4 }`; off by default).
    pub artificial_stress: ArtificialStress,
    /// Stress across material interfaces: `"bonded"` (default) or `"slip"` (between different
    /// materials impedance-weighted pressure only, no deviatoric stress; a test bound).
    pub interfaces: Interfaces,
}

impl Default for SphSection {
    fn default() -> Self {
        Self {
            kernel: KernelKind::CubicSpline,
            density: DensityMode::Continuity,
            target_neighbours: None,
            max_neighbours: 512,
            h_min_factor: 0.1,
            h_max_factor: 10.0,
            neighbour_skin: DEFAULT_NEIGHBOUR_SKIN,
            artificial_stress: ArtificialStress::default(),
            interfaces: Interfaces::Bonded,
        }
    }
}

/// `[output]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OutputSection {
    /// Snapshot format (`vtu`, `csv`, or `hdf5` in builds with the `hdf5` feature);
    /// `--format` overrides it.
    pub format: SnapshotFormat,
    /// Simulated time between snapshots, s; without it only the initial and final states.
    pub interval_s: Option<f64>,
    /// A `log.csv` row every this many steps (and at every snapshot).
    pub log_every_steps: u64,
    /// Checkpoint every this many steps.
    pub checkpoint_every_steps: Option<u64>,
    /// Checkpoint when this many wall-clock minutes have passed since the last one.
    pub checkpoint_every_minutes: Option<f64>,
    /// Number of most recent checkpoints kept on disk.
    pub checkpoints_kept: usize,
    /// Write a snapshot at every k-th output time only (the first and the last always); the
    /// impact diagnostics and the log still see every output time. Default 1.
    pub snapshot_every_outputs: u64,
    /// Keep the energy budget of the artificial viscosity: the per-particle field
    /// [`crate::sph::particles::VISCOUS_HEATING_FIELD`] from t = 0 and its mass-weighted sum
    /// in `log.csv`. Off by default.
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub viscous_heating: bool,
}

impl Default for OutputSection {
    fn default() -> Self {
        Self {
            format: SnapshotFormat::Vtu,
            interval_s: None,
            log_every_steps: 100,
            checkpoint_every_steps: None,
            checkpoint_every_minutes: None,
            checkpoints_kept: 2,
            snapshot_every_outputs: 1,
            viscous_heating: false,
        }
    }
}

/// `[materials.<name>]`: a library material, an inline EOS, or a library material whose EOS is
/// overridden; plus the artificial viscosity.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MaterialSpec {
    /// Built-in material name (`basalt`, `ideal-gas`, …).
    #[serde(default)]
    pub library: Option<String>,
    /// Equation of state written out in full (overrides the library's).
    #[serde(default)]
    pub eos: Option<Eos>,
    /// Monaghan viscosity α, β and the Balsara switch.
    #[serde(default)]
    pub viscosity: ViscosityParams,
    /// Solid parameters (shear modulus, strength, …; `material::SolidParams`). They override
    /// the library material's; without either the material is a fluid. Only `shear_modulus_pa`
    /// and `strength` (with `initial_damage`) act in the solver so far.
    #[serde(default)]
    pub solid: Option<SolidParams>,
}

impl MaterialSpec {
    /// The EOS the material runs with: its own table, else its library material's (`None`
    /// when neither resolves, an error reported elsewhere).
    fn resolved_eos(&self) -> Option<Eos> {
        self.eos
            .clone()
            .or_else(|| Some(Material::builtin(self.library.as_ref()?).ok()?.eos))
    }
}

/// One `[[initial]]` block.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "kebab-case")]
pub enum InitialCondition {
    /// Cubic lattice filling a region.
    Lattice(LatticeSpec),
    /// 1D two-state shock tube with equal-mass particles.
    ShockTube(ShockTubeSpec),
    /// Uniform lattice with an energy `blast_energy_j` deposited in the central particles.
    Blast(BlastSpec),
    /// Particles read from a csv file.
    File(FileSpec),
    /// A rubble-pile target ellipsoid of matrix and boulders (`crate::target`).
    Target(TargetInitial),
}

/// `[[initial]] type = "target"`: the target builder's spec plus the materials it fills.
/// The builder's grain density and porosities also set those materials' EOS reference density
/// (ρ0 = grain density) and P-α distension α0 = 1/(1 − φ), so the particle densities and the
/// material models agree.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TargetInitial {
    /// Material of the matrix particles.
    pub matrix_material: String,
    /// Material of the boulder particles.
    pub boulder_material: String,
    /// The target (`[initial.target]`, the schema of data/dimorphos.toml's `[target]`).
    pub target: crate::target::TargetSpec,
}

/// A scenario could not be read, parsed or built.
#[derive(Debug, thiserror::Error)]
pub enum ScenarioError {
    /// The file could not be read.
    #[error("{path}: {source}")]
    Io {
        /// File.
        path: PathBuf,
        /// OS error.
        source: std::io::Error,
    },
    /// TOML syntax or schema error (the message carries line, column and key).
    #[error("{path}: {message}")]
    Parse {
        /// File.
        path: PathBuf,
        /// Parser message.
        message: String,
    },
    /// A value is out of range or inconsistent.
    #[error("{path}: key `{key}`: {message}")]
    Invalid {
        /// File.
        path: PathBuf,
        /// Dotted key path, e.g. `initial[1].spacing_m`.
        key: String,
        /// What is wrong.
        message: String,
    },
    /// A particle file has a bad row or column.
    #[error("{path}: row {row}, column `{column}`: {message}")]
    ParticleFile {
        /// Particle file.
        path: PathBuf,
        /// 1-based data row (0 for the header).
        row: usize,
        /// Column name.
        column: String,
        /// What is wrong.
        message: String,
    },
}

/// Everything needed to start a run.
#[derive(Clone, Debug)]
pub struct Setup {
    /// Initial particles.
    pub particles: Particles,
    /// Material table (index = `Particles::material`), in name order.
    pub materials: Vec<SphMaterial>,
    /// Solver settings.
    pub solver: SolverConfig,
    /// Strength per material index (`None`: fluid); all `None` in a hydrodynamic run.
    pub solids: Vec<Option<SolidMaterial>>,
    /// P-α porosity per material index (`None`: dense matrix).
    pub porosity: Vec<Option<PAlpha>>,
    /// Artificial-stress settings of `[sph]` (disabled by default).
    pub artificial_stress: ArtificialStress,
    /// The built target, when an `[[initial]]` block is a `target`.
    pub target: Option<TargetSummary>,
    /// Prescribed-velocity mask for `Simulation::fixed_velocity`, one entry per particle
    /// (`fixed = true` lattice blocks); empty when no block is fixed.
    pub fixed_velocity: Vec<bool>,
}

impl Setup {
    /// The simulation of this set-up ([`Simulation::with_models`]); run configuration such as
    /// gravity and fixed particles is set by the caller.
    pub fn into_simulation(self) -> Result<Simulation, SolverError> {
        Simulation::with_models(
            self.particles,
            self.materials,
            self.solids,
            self.porosity,
            self.artificial_stress,
            self.solver,
        )
    }
}

impl Scenario {
    /// Parses scenario text; `path` is only used to name the file in errors.
    pub fn from_toml(text: &str, path: &Path) -> Result<Self, ScenarioError> {
        let s: Scenario = toml::from_str(text).map_err(|e| ScenarioError::Parse {
            path: path.to_path_buf(),
            message: e.to_string().trim_end().to_string(),
        })?;
        s.validate(path)?;
        Ok(s)
    }

    /// Reads and parses a scenario file.
    pub fn load(path: &Path) -> Result<Self, ScenarioError> {
        let text = std::fs::read_to_string(path).map_err(|source| ScenarioError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::from_toml(&text, path)
    }

    /// Target neighbour count (explicit or the per-dimension default).
    pub fn target_neighbours(&self) -> f64 {
        self.sph
            .target_neighbours
            .unwrap_or(match self.run.dimension {
                1 => 8.0,
                2 => 20.0,
                _ => 60.0,
            })
    }

    fn validate(&self, path: &Path) -> Result<(), ScenarioError> {
        let bad = |key: &str, message: String| ScenarioError::Invalid {
            path: path.to_path_buf(),
            key: key.to_string(),
            message,
        };
        let undefined = |material: &str| {
            format!(
                "`{material}` is not defined under [materials] (defined: {})",
                self.materials
                    .keys()
                    .cloned()
                    .collect::<Vec<_>>()
                    .join(", ")
            )
        };
        let positive = |key: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(bad(key, format!("{v} must be finite and > 0")))
            }
        };
        if !(1..=3).contains(&self.run.dimension) {
            return Err(bad(
                "run.dimension",
                format!("{} must be 1, 2 or 3", self.run.dimension),
            ));
        }
        positive("run.end_time_s", self.run.end_time_s)?;
        if let Some(t) = self.sph.target_neighbours {
            positive("sph.target_neighbours", t)?;
        }
        if !(0.0..=1.0).contains(&self.sph.neighbour_skin) {
            return Err(bad(
                "sph.neighbour_skin",
                format!("must be in [0, 1], got {}", self.sph.neighbour_skin),
            ));
        }
        if self.sph.max_neighbours == 0 {
            return Err(bad("sph.max_neighbours", "must be ≥ 1".into()));
        }
        positive("sph.h_min_factor", self.sph.h_min_factor)?;
        positive("sph.h_max_factor", self.sph.h_max_factor)?;
        self.sph
            .artificial_stress
            .validate()
            .map_err(|e| bad("sph.artificial_stress", e.to_string()))?;
        if self.sph.h_min_factor > 1.0 || self.sph.h_max_factor < 1.0 {
            return Err(bad(
                "sph.h_min_factor",
                "need h_min_factor ≤ 1 ≤ h_max_factor".into(),
            ));
        }
        let ts = &self.time_step;
        positive("time_step.cfl", ts.cfl)?;
        positive("time_step.acceleration_factor", ts.acceleration_factor)?;
        positive("time_step.max_relative_change", ts.max_relative_change)?;
        positive("time_step.dt_min_s", ts.dt_min_s)?;
        if let Some(v) = ts.dt_max_s {
            positive("time_step.dt_max_s", v)?;
        }
        if let Some(max) = ts.dt_max_s
            && ts.dt_min_s > max
        {
            return Err(bad(
                "time_step.dt_min_s",
                format!(
                    "{} exceeds time_step.dt_max_s = {max}: need dt_min_s ≤ dt_max_s",
                    ts.dt_min_s
                ),
            ));
        }
        self.output
            .format
            .available()
            .map_err(|e| bad("output.format", e))?;
        if let Some(v) = self.output.interval_s {
            positive("output.interval_s", v)?;
            // Counted as the run counts them (t_k = k·interval_s up to the end time).
            let snapshots = (self.run.end_time_s / v).ceil() + 1.0;
            if snapshots > MAX_SNAPSHOTS as f64 {
                return Err(bad(
                    "output.interval_s",
                    format!(
                        "{v} s gives {snapshots:.0} snapshots up to run.end_time_s = {} s, \
                         more than the limit of {MAX_SNAPSHOTS}; choose a larger interval",
                        self.run.end_time_s
                    ),
                ));
            }
        }
        if self.output.snapshot_every_outputs == 0 {
            return Err(bad("output.snapshot_every_outputs", "must be ≥ 1".into()));
        }
        if self.output.log_every_steps == 0 {
            return Err(bad("output.log_every_steps", "must be ≥ 1".into()));
        }
        if self.output.checkpoint_every_steps == Some(0) {
            return Err(bad("output.checkpoint_every_steps", "must be ≥ 1".into()));
        }
        if let Some(v) = self.output.checkpoint_every_minutes {
            positive("output.checkpoint_every_minutes", v)?;
        }
        if self.output.checkpoints_kept == 0 {
            return Err(bad("output.checkpoints_kept", "must be ≥ 1".into()));
        }
        if self.materials.len() > u16::MAX as usize {
            return Err(bad("materials", "too many materials".into()));
        }
        for (name, m) in &self.materials {
            let key = format!("materials.{name}");
            if m.library.is_none() && m.eos.is_none() {
                return Err(bad(
                    &key,
                    "needs `library = \"…\"` or an `eos` table".into(),
                ));
            }
            if let Some(lib) = &m.library {
                Material::builtin(lib)
                    .map_err(|e| bad(&format!("{key}.library"), e.to_string()))?;
            }
            let library_solid = m
                .library
                .as_ref()
                .and_then(|lib| Material::builtin(lib).ok())
                .and_then(|mat| mat.solid);
            if let Some(solid) = m.solid.as_ref().or(library_solid.as_ref()) {
                solid
                    .validate()
                    .map_err(|e| bad(&format!("{key}.solid"), e.to_string()))?;
                // Damage acts through the strength model and E_Y needs G: without them
                // fracture would be silently inert.
                if solid.fracture.is_some()
                    && (solid.strength.is_none() || solid.shear_modulus_pa <= 0.0)
                {
                    return Err(bad(
                        &format!("{key}.solid.fracture"),
                        "needs a `strength` model and shear_modulus_pa > 0".into(),
                    ));
                }
            }
            if let Some(eos) = &m.eos {
                eos.validate()
                    .map_err(|e| bad(&format!("{key}.eos"), e.to_string()))?;
            }
            let v = &m.viscosity;
            if !(v.alpha.is_finite() && v.alpha >= 0.0) {
                return Err(bad(&format!("{key}.viscosity.alpha"), "must be ≥ 0".into()));
            }
            if !(v.beta.is_finite() && v.beta >= 0.0) {
                return Err(bad(&format!("{key}.viscosity.beta"), "must be ≥ 0".into()));
            }
        }
        if self.initial.is_empty() {
            return Err(bad(
                "initial",
                "at least one [[initial]] block is needed".into(),
            ));
        }
        for (k, ic) in self.initial.iter().enumerate() {
            let prefix = format!("initial[{k}]");
            let names: Vec<(&str, &String)> = match ic {
                InitialCondition::Lattice(s) => vec![("material", &s.material)],
                InitialCondition::ShockTube(s) => vec![("material", &s.material)],
                InitialCondition::Blast(s) => vec![("material", &s.material)],
                InitialCondition::File(s) => vec![("material", &s.material)],
                InitialCondition::Target(s) => vec![
                    ("matrix_material", &s.matrix_material),
                    ("boulder_material", &s.boulder_material),
                ],
            };
            for (field, material) in names {
                if self.materials.contains_key(material) {
                    continue;
                }
                return Err(bad(&format!("{prefix}.{field}"), undefined(material)));
            }
            match ic {
                InitialCondition::Lattice(s) => s.validate(&prefix, self.run.dimension),
                InitialCondition::ShockTube(s) => s.validate(&prefix, self.run.dimension),
                InitialCondition::Blast(s) => s.validate(&prefix, self.run.dimension),
                InitialCondition::File(_) => Ok(()),
                InitialCondition::Target(s) => {
                    if self.run.dimension != 3 {
                        Err((
                            format!("{prefix}.type"),
                            "a target needs run.dimension = 3".to_string(),
                        ))
                    } else {
                        s.target
                            .validate()
                            .map_err(|e| (format!("{prefix}.target"), e.to_string()))
                    }
                }
            }
            .map_err(|(key, message)| bad(&key, message))?;
        }
        self.gravity
            .validate()
            .map_err(|e| bad("gravity", e.to_string()))?;
        if let Some(r) = &self.relaxation {
            r.validate().map_err(|e| bad("relaxation", e.to_string()))?;
        }
        for (k, l) in self.late_stage.iter().enumerate() {
            l.validate()
                .map_err(|e| bad(&format!("late_stage[{k}]"), e.to_string()))?;
            for name in l.viscosity_materials.iter().flatten() {
                let key = format!("late_stage[{k}].viscosity_materials");
                let Some(spec) = self.materials.get(name) else {
                    return Err(bad(&key, undefined(name)));
                };
                // A stage leaves an ideal gas as it is, its viscosity included.
                if spec
                    .resolved_eos()
                    .is_some_and(|eos| !LateStage::changes(&eos))
                {
                    return Err(bad(
                        &key,
                        format!("`{name}` has an EOS no late stage changes (an ideal gas)"),
                    ));
                }
            }
            if k > 0 && l.switch_time_s <= self.late_stage[k - 1].switch_time_s {
                return Err(bad(
                    &format!("late_stage[{k}].switch_time_s"),
                    format!(
                        "{} must exceed the previous switch time {}",
                        l.switch_time_s,
                        self.late_stage[k - 1].switch_time_s
                    ),
                ));
            }
        }
        if let Some(i) = &self.impact {
            i.projectile
                .validate()
                .map_err(|e| bad("impact.projectile", e.to_string()))?;
            let f = i.removal.radius_factor;
            if !(f.is_finite() && f > 1.0) {
                return Err(bad(
                    "impact.removal.radius_factor",
                    format!("{f} must be finite and > 1"),
                ));
            }
        }
        Ok(())
    }

    /// Builds particles, material table and solver settings. `base_dir` resolves relative
    /// particle-file paths (the scenario file's folder).
    pub fn build(&self, path: &Path, base_dir: &Path) -> Result<Setup, ScenarioError> {
        let dim = self.run.dimension;
        let h_factor = h_factor_for_neighbours(self.target_neighbours(), dim);
        let names: Vec<&String> = self.materials.keys().collect();
        let mut materials = Vec::with_capacity(names.len());
        let mut solid_params = Vec::with_capacity(names.len());
        let mut porosity = Vec::with_capacity(names.len());
        for (name, spec) in &self.materials {
            let library = spec
                .library
                .as_ref()
                .map(|lib| {
                    Material::builtin(lib).map_err(|e| ScenarioError::Invalid {
                        path: path.to_path_buf(),
                        key: format!("materials.{name}.library"),
                        message: e.to_string(),
                    })
                })
                .transpose()?;
            let solid = spec
                .solid
                .as_ref()
                .or_else(|| library.as_ref().and_then(|m| m.solid()));
            solid_params.push(solid.cloned());
            porosity.push(solid.and_then(|s| s.porosity));
            // The library resolved above, so `None` means neither an EOS nor a library.
            let eos = spec.resolved_eos().ok_or_else(|| ScenarioError::Invalid {
                path: path.to_path_buf(),
                key: format!("materials.{name}"),
                message: "needs `library = \"…\"` or an `eos` table".into(),
            })?;
            materials.push(SphMaterial {
                name: name.clone(),
                eos,
                viscosity: spec.viscosity,
            });
        }
        let index_of = |m: &str| names.iter().position(|n| n.as_str() == m).unwrap_or(0) as u16;
        let mut particles = Particles::default();
        let mut target = None;
        let mut fixed_velocity = Vec::new();
        for (k, ic) in self.initial.iter().enumerate() {
            let block = match ic {
                InitialCondition::Target(s) => target_ic::generate(
                    s,
                    h_factor,
                    index_of(&s.matrix_material),
                    index_of(&s.boulder_material),
                    &mut materials,
                    &mut porosity,
                )
                .map(|(p, summary)| {
                    target = Some(summary);
                    p
                }),
                InitialCondition::Lattice(s) => s.generate(dim, h_factor, index_of(&s.material)),
                InitialCondition::ShockTube(s) => s.generate(h_factor, index_of(&s.material)),
                InitialCondition::Blast(s) => s.generate(dim, h_factor, index_of(&s.material)),
                InitialCondition::File(s) => {
                    let p = if s.path.is_absolute() {
                        s.path.clone()
                    } else {
                        base_dir.join(&s.path)
                    };
                    read_particle_file(&p, dim, h_factor, index_of(&s.material))
                        .map_err(generators::GenError::File)
                }
            }
            .map_err(|e| match e {
                generators::GenError::Invalid(key, message) => ScenarioError::Invalid {
                    path: path.to_path_buf(),
                    key: format!("initial[{k}].{key}"),
                    message,
                },
                generators::GenError::File(err) => err,
            })?;
            if block.is_empty() {
                return Err(ScenarioError::Invalid {
                    path: path.to_path_buf(),
                    key: format!("initial[{k}]"),
                    message: "generates no particles (region smaller than the spacing?)".into(),
                });
            }
            let fixed = matches!(ic, InitialCondition::Lattice(s) if s.fixed);
            fixed_velocity.resize(particles.len() + block.len(), fixed);
            particles.extend(&block);
        }
        if !fixed_velocity.contains(&true) {
            fixed_velocity.clear();
        }
        // After the target block has set each EOS's ρ0 to the grain density: the weakening's
        // reference density is taken from the EOS as built.
        let solids = solid_params
            .iter()
            .zip(&materials)
            .zip(&names)
            .map(|((solid, mat), name)| match solid {
                Some(s) => {
                    SolidMaterial::from_params(s, &mat.eos).map_err(|e| ScenarioError::Invalid {
                        path: path.to_path_buf(),
                        key: format!("materials.{name}.solid.low_density_weakening"),
                        message: e.to_string(),
                    })
                }
                None => Ok(None),
            })
            .collect::<Result<Vec<_>, _>>()?;
        let h_lo = particles
            .smoothing_length_m
            .iter()
            .fold(f64::INFINITY, |a, &b| a.min(b));
        let h_hi = particles
            .smoothing_length_m
            .iter()
            .fold(0.0f64, |a, &b| a.max(b));
        let solver = SolverConfig {
            rhs: RhsConfig {
                kernel: Kernel::new(self.sph.kernel, dim),
                density_mode: self.sph.density,
                max_neighbours: self.sph.max_neighbours,
                interfaces: self.sph.interfaces,
            },
            time_step: self.time_step,
            h_factor,
            h_min_m: self.sph.h_min_factor * h_lo,
            h_max_m: self.sph.h_max_factor * h_hi,
            neighbour_skin: self.sph.neighbour_skin,
        };
        Ok(Setup {
            particles,
            materials,
            solver,
            solids,
            porosity,
            artificial_stress: self.sph.artificial_stress,
            target,
            fixed_velocity,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const SOD: &str = r#"
[run]
dimension = 1
end_time_s = 0.2

[materials.gas]
eos = { type = "ideal-gas", gamma = 1.4 }

[[initial]]
type = "shock-tube"
material = "gas"
x_min_m = -0.5
x_interface_m = 0.5
x_max_m = 1.5
particles_left = 100
left = { density_kgm3 = 1.0, internal_energy_jkg = 2.5 }
right = { density_kgm3 = 0.125, internal_energy_jkg = 2.0 }
"#;

    #[test]
    fn sod_builds_with_equal_masses() {
        let s = Scenario::from_toml(SOD, Path::new("sod.toml")).unwrap();
        let setup = s.build(Path::new("sod.toml"), Path::new(".")).unwrap();
        let p = &setup.particles;
        // 100 left particles, right spacing 8× → 1.0/0.08 = 12.5 → 12 full cells of spacing 0.08.
        assert_eq!(p.len(), 112);
        assert!(p.mass_kg.iter().all(|&m| (m - 0.01).abs() < 1e-15));
        assert_eq!(setup.materials[0].name, "gas");
    }

    #[test]
    fn errors_name_file_line_and_key() {
        let error_of = |text: &str| {
            Scenario::from_toml(text, Path::new("s.toml"))
                .unwrap_err()
                .to_string()
        };
        let text = SOD.replace("end_time_s = 0.2", "end_time_s = 0.2\nend_tme = 3");
        let e = Scenario::from_toml(&text, Path::new("x/sod.toml"))
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("x/sod.toml:"), "{e}");
        assert!(e.contains("end_tme") && e.contains("line 5"), "{e}");

        let text = SOD.replace("material = \"gas\"", "material = \"air\"");
        let e = error_of(&text);
        assert!(
            e.contains("initial[0].material") && e.contains("`air`"),
            "{e}"
        );

        let text = SOD.replace("dimension = 1", "dimension = 3");
        let e = error_of(&text);
        assert!(e.contains("initial[0]") && e.contains("1D"), "{e}");

        let text = SOD.replace(
            "[materials.gas]",
            "[sph]\nneighbour_skin = 1.5\n\n[materials.gas]",
        );
        let e = error_of(&text);
        assert!(e.contains("sph.neighbour_skin") && e.contains("1.5"), "{e}");

        let text = SOD.replace("gamma = 1.4", "gamma = 0.9");
        let e = error_of(&text);
        assert!(
            e.contains("materials.gas.eos") && e.contains("gamma"),
            "{e}"
        );

        let text = SOD.replace(
            "eos = { type = \"ideal-gas\", gamma = 1.4 }",
            "library = \"air\"",
        );
        let e = error_of(&text);
        assert!(
            e.contains("materials.gas.library") && e.contains("unknown material"),
            "{e}"
        );

        let stage = |viscosity: &str| {
            format!(
                "{SOD}\n[[late_stage]]\nswitch_time_s = 0.1\nsound_speed_ms = 5.0\nviscosity = {viscosity}\n"
            )
        };
        let s = Scenario::from_toml(&stage("{ alpha = 0.5, beta = 1.0 }"), Path::new("s.toml"))
            .unwrap();
        let v = s.late_stage[0].viscosity.unwrap();
        assert_eq!((v.alpha, v.beta, v.balsara), (0.5, 1.0, false));
        let e = error_of(&stage("{ alpha = -0.5 }"));
        assert!(
            e.contains("late_stage[0]") && e.contains("viscosity.alpha"),
            "{e}"
        );
        let e = error_of(&stage("{ alpha = 0.5, bta = 1.0 }"));
        assert!(e.contains("bta"), "{e}");
        let named = |names: &str| {
            format!(
                "{}viscosity_materials = {names}\n",
                stage("{ alpha = 0.01 }")
            )
        };
        let e = error_of(&named("[\"gas\"]"));
        assert!(
            e.contains("late_stage[0].viscosity_materials")
                && e.contains("`gas` has an EOS no late stage changes"),
            "{e}"
        );
        let with_rock = format!(
            "{}\n[materials.rock]\nlibrary = \"basalt\"\n",
            named("[\"rock\"]")
        );
        let s = Scenario::from_toml(&with_rock, Path::new("s.toml")).unwrap();
        assert_eq!(
            s.late_stage[0].viscosity_materials,
            Some(vec!["rock".to_string()])
        );
        let e = error_of(&named("[\"matrix\"]"));
        assert!(
            e.contains("late_stage[0].viscosity_materials")
                && e.contains("`matrix` is not defined"),
            "{e}"
        );
    }

    #[test]
    fn particle_file_paths_are_relative_to_the_scenario_and_blocks_concatenate() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(
            dir.path().join("p.csv"),
            "x,y,z,vx,vy,vz,mass,density,internal_energy\n5,0,0,0,0,0,0.001,1,1\n",
        )
        .unwrap();
        let text = r#"
[run]
dimension = 3
end_time_s = 1.0

[materials.a]
library = "ideal-gas"

[materials.b]
library = "basalt"

[[initial]]
type = "lattice"
material = "b"
region = { shape = "sphere", center_m = [0.0, 0.0, 0.0], radius_m = 0.1 }
spacing_m = 0.1
density_kgm3 = 2700.0
internal_energy_jkg = 0.0

[[initial]]
type = "file"
material = "a"
path = "p.csv"
"#;
        let path = dir.path().join("s.toml");
        std::fs::write(&path, text).unwrap();
        let s = Scenario::load(&path).unwrap();
        let setup = s.build(&path, dir.path()).unwrap();
        // 7 lattice points (centre and ±x, ±y, ±z) plus the file's particle.
        assert_eq!(setup.particles.len(), 8);
        assert_eq!(setup.particles.material, vec![1, 1, 1, 1, 1, 1, 1, 0]);
        assert_eq!(setup.particles.position_m[7], [5.0, 0.0, 0.0]);
        assert_eq!(setup.materials[1].name, "b");
        assert!((setup.particles.mass_kg[0] - 2.7).abs() < 1e-12);
    }

    #[test]
    fn solid_parameters_give_strength_and_inert_fracture_is_refused() {
        let text = r#"
[run]
dimension = 3
end_time_s = 1e-4

[materials.rock]
library = "basalt-murnaghan"
solid = { shear_modulus_pa = 22.7e9, strength = { type = "drucker-prager", cohesion_pa = 1e5, friction = 0.55, yield_limit_pa = 1e9 } }

[materials.al]
library = "aluminium-projectile"

[materials.gas]
library = "ideal-gas"

[[initial]]
type = "lattice"
material = "rock"
region = { shape = "box", min_m = [0, 0, 0], max_m = [0.3, 0.3, 0.3] }
spacing_m = 0.1
density_kgm3 = 2860.0
internal_energy_jkg = 0.0
"#;
        let path = Path::new("solid.toml");
        let build = |t: &str| {
            Scenario::from_toml(t, path)
                .unwrap()
                .build(path, Path::new("."))
        };
        let setup = build(text).unwrap();
        // Name order: al, gas, rock.
        let names: Vec<&str> = setup.materials.iter().map(|m| m.name.as_str()).collect();
        assert_eq!(names, ["al", "gas", "rock"]);
        let al = setup.solids[0].as_ref().expect("built-in strength");
        assert!(matches!(
            al.strength,
            crate::sph::strength::StrengthModel::VonMises(_)
        ));
        assert_eq!(al.shear_modulus_pa, 26.5e9);
        assert!(setup.solids[1].is_none());
        let rock = setup.solids[2].as_ref().expect("inline strength");
        assert_eq!(rock.shear_modulus_pa, 22.7e9);
        assert!(setup.porosity.iter().all(Option::is_none));
        assert!(!setup.artificial_stress.enabled);
        // `[sph] artificial_stress` switches the pair term on; a bad ε names the key.
        let art = text.replace(
            "[materials.rock]",
            "[sph]\nartificial_stress = { enabled = true, epsilon = 0.2 }\n\n[materials.rock]",
        );
        let a = build(&art).unwrap().artificial_stress;
        assert!(a.enabled && a.epsilon == 0.2 && a.exponent == 4.0, "{a:?}");
        let e = Scenario::from_toml(&art.replace("0.2", "-1.0"), path)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("sph.artificial_stress") && e.contains("epsilon"),
            "{e}"
        );
        // `[sph] interfaces` reaches the pair loop's settings; an unknown kind names the key.
        assert_eq!(
            build(text).unwrap().solver.rhs.interfaces,
            Interfaces::Bonded
        );
        let slip = text.replace(
            "[materials.rock]",
            "[sph]\ninterfaces = \"slip\"\n\n[materials.rock]",
        );
        assert_eq!(
            build(&slip).unwrap().solver.rhs.interfaces,
            Interfaces::Slip
        );
        let e = Scenario::from_toml(&slip.replace("\"slip\"", "\"glued\""), path)
            .unwrap_err()
            .to_string();
        assert!(e.contains("interfaces") && e.contains("glued"), "{e}");
        // A built-in with porosity is accepted and carries its P-α model.
        let porous = text.replace(
            "library = \"aluminium-projectile\"",
            "library = \"regolith-matrix\"",
        );
        let setup = build(&porous).unwrap();
        let pa = setup.porosity[0].expect("regolith porosity");
        assert!((pa.alpha0 - 1.0 / 0.6).abs() < 1e-12);
        // A built-in with fracture carries its Weibull flaws into the strength table.
        let brittle = text.replace(
            "library = \"aluminium-projectile\"",
            "library = \"boulder-rock\"",
        );
        let setup = build(&brittle).unwrap();
        let w = setup.solids[0].as_ref().unwrap().fracture.expect("flaws");
        assert_eq!((w.m, w.seed), (16.0, 0));
        // Fracture without a strength model would be inert: refused, naming the key.
        let inert = text.replace(
            "strength = { type = \"drucker-prager\", cohesion_pa = 1e5, friction = 0.55, \
             yield_limit_pa = 1e9 }",
            "fracture = { k_per_m3 = 1e30, m = 9.0, seed = 7 }",
        );
        assert!(inert.contains("seed = 7"), "{inert}");
        let e = Scenario::from_toml(&inert, path).unwrap_err().to_string();
        assert!(e.contains("materials.rock.solid.fracture"), "{e}");
        // Low-density weakening takes its reference density from the EOS (basalt-murnaghan's
        // ρ0); on a gas it is refused, and a bad curve parameter names its key.
        let weak = text.replace(
            "yield_limit_pa = 1e9 } }",
            "yield_limit_pa = 1e9 }, low_density_weakening = { factor_at_limit = 0.4 } }",
        );
        let setup = build(&weak).unwrap();
        let w = setup.solids[2]
            .as_ref()
            .unwrap()
            .weakening
            .expect("weakening");
        assert_eq!(w.curve.factor_at_limit, 0.4);
        assert_eq!(w.matrix_reference_density_kgm3, 2860.0);
        let gas = weak.replace(
            "library = \"ideal-gas\"",
            "library = \"ideal-gas\"\nsolid = { shear_modulus_pa = 0.0, strength = { type = \"von-mises\", \
             yield_strength_pa = 1.0 }, low_density_weakening = {} }",
        );
        let e = build(&gas).unwrap_err().to_string();
        assert!(
            e.contains("materials.gas.solid.low_density_weakening") && e.contains("ideal gas"),
            "{e}"
        );
        let e = Scenario::from_toml(&weak.replace("0.4 }", "2.0 }"), path)
            .unwrap_err()
            .to_string();
        assert!(e.contains("factor_at_limit"), "{e}");
        // A bad solid parameter names the key.
        let bad = text.replace("shear_modulus_pa = 22.7e9", "shear_modulus_pa = -1.0");
        let e = Scenario::from_toml(&bad, path).unwrap_err().to_string();
        assert!(
            e.contains("materials.rock.solid") && e.contains("shear_modulus_pa"),
            "{e}"
        );
    }
}
