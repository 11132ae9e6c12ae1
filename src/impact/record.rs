//! Impact diagnostics during a run: one row of `diagnostics.csv` per output time (β by both
//! methods, ejected and displaced mass, shape, cone angles, conservation), plateau detection as
//! an optional stop criterion, and the `[impact]` table of `summary.toml` (docs/diagnostics.md).

use std::path::{Path, PathBuf};

use crate::diagnostics::DiagnosticsError;
use crate::diagnostics::beta::Impact;
use crate::diagnostics::cone::{ConeSettings, SpeedBand};
use crate::diagnostics::ejecta::displaced_mass_kg;
use crate::diagnostics::ejecta::{EscapeSettings, ParticleView, PotentialModel};
use crate::diagnostics::evaluate::{Settings, evaluate};
use crate::diagnostics::timeseries::{growth_stop_time_s, plateau};
use crate::sph::conservation::Conserved;
use crate::sph::integrator::Simulation;

use super::{ProjectileSpec, initial_positions};

fn default_bands() -> Vec<[f64; 2]> {
    vec![
        [0.0, 1.0],
        [0.1, 1.0],
        [1.0, 5.0],
        [1.0, 10.0],
        [5.0, 10.0],
        [10.0, f64::INFINITY],
    ]
}

/// `[impact.diagnostics]` of a scenario.
#[derive(Clone, Debug, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct ImpactDiagnosticsSpec {
    /// Ejecta speed bands (lo, hi] in m/s over |v − v_cm| of escaping material for the cone
    /// angle columns of `diagnostics.csv`; lo = 0 means "from the local escape speed".
    pub bands_ms: Vec<[f64; 2]>,
    /// Half-width of the slab around each cone measurement plane (degrees).
    pub plane_half_width_deg: f64,
    /// Barnes–Hut opening angle of the escape-speed potential.
    pub opening_angle: f64,
    /// Stop the run once β and the ejected mass are on a plateau.
    pub stop_on_plateau: bool,
    /// Plateau window as a fraction of the elapsed time (validation.md §12: 0.2).
    pub plateau_window_fraction: f64,
    /// Largest relative change inside the window (validation.md §12: 0.02).
    pub plateau_tolerance: f64,
    /// No plateau stop before this time (s).
    pub plateau_min_time_s: f64,
    /// Relative tolerance of the crater-growth stop time on the displaced mass.
    pub growth_tolerance: f64,
    /// Largest change of the total energy (kinetic + internal + gravitational) allowed, as a
    /// fraction of the kinetic energy the projectile representation put in; beyond it the run
    /// stops as numerically unstable (0 disables the check). Stable coarse DART runs stay
    /// below 0.03; unstable ones reach 1.
    pub max_energy_error: f64,
}

impl Default for ImpactDiagnosticsSpec {
    fn default() -> Self {
        ImpactDiagnosticsSpec {
            bands_ms: default_bands(),
            plane_half_width_deg: 15.0,
            opening_angle: 0.5,
            stop_on_plateau: false,
            plateau_window_fraction: 0.2,
            plateau_tolerance: 0.02,
            plateau_min_time_s: 0.0,
            growth_tolerance: 0.02,
            max_energy_error: 0.2,
        }
    }
}

/// The three bands behind the named summary outputs: `cone_angle_deg` (from the escape speed to
/// 1 m/s, the LICIACube band of data/dart.toml), `cone_angle_0p1_1mps_deg` and
/// `cone_angle_1_10mps_deg`.
const NAMED_BANDS: [[f64; 2]; 3] = [[0.0, 1.0], [0.1, 1.0], [1.0, 10.0]];

/// One output time.
#[derive(Clone, Debug, PartialEq)]
pub struct Row {
    /// Simulated time (s).
    pub time_s: f64,
    /// β by the ejecta method.
    pub beta_a: f64,
    /// β by the target method.
    pub beta_b: f64,
    /// Ejected mass (kg).
    pub ejecta_mass_kg: f64,
    /// Displaced bound mass (kg).
    pub displaced_mass_kg: f64,
    /// Bound mass (kg).
    pub bound_mass_kg: f64,
    /// a/b of the bound body.
    pub axis_ratio_ab: f64,
    /// Particles removed from the SPH so far.
    pub removed_particles: usize,
    /// |P(t) − P(0)| / (m U).
    pub momentum_drift_rel: f64,
    /// (E(t) − E(0)) / (½ m U²), E with gravity.
    pub energy_error_rel: f64,
    /// Cone angles of [`NAMED_BANDS`] then of the scenario's other bands (degrees; NaN where
    /// empty).
    pub cones_deg: Vec<f64>,
}

/// The columns of `diagnostics.csv` before the cone angles, in the order of
/// [`Row::scalars`]; `beta_sd` = |β_A − β_B| is derived, not stored.
const SCALAR_COLUMNS: [&str; 11] = [
    "time_s",
    "beta_a",
    "beta_b",
    "beta_sd",
    "ejecta_mass_kg",
    "displaced_mass_kg",
    "bound_mass_kg",
    "axis_ratio_ab",
    "removed_particles",
    "momentum_drift_rel",
    "energy_error_rel",
];

impl Row {
    /// The values of [`SCALAR_COLUMNS`].
    fn scalars(&self) -> [f64; 11] {
        [
            self.time_s,
            self.beta_a,
            self.beta_b,
            (self.beta_a - self.beta_b).abs(),
            self.ejecta_mass_kg,
            self.displaced_mass_kg,
            self.bound_mass_kg,
            self.axis_ratio_ab,
            self.removed_particles as f64,
            self.momentum_drift_rel,
            self.energy_error_rel,
        ]
    }

    /// The inverse of [`Row::scalars`] (`beta_sd` is ignored), with the cone angles.
    fn from_scalars(v: &[f64], cones_deg: Vec<f64>) -> Row {
        Row {
            time_s: v[0],
            beta_a: v[1],
            beta_b: v[2],
            ejecta_mass_kg: v[4],
            displaced_mass_kg: v[5],
            bound_mass_kg: v[6],
            axis_ratio_ab: v[7],
            removed_particles: v[8] as usize,
            momentum_drift_rel: v[9],
            energy_error_rel: v[10],
            cones_deg,
        }
    }
}

/// The `[impact]` table of `summary.toml`: the run's outputs for training tables.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct ImpactSummary {
    /// ½(β_A + β_B) at the last output.
    pub beta: f64,
    /// |β_A − β_B| (Raducan et al. 2024's error bar).
    pub beta_sd: f64,
    /// β by method A (ejecta momentum).
    pub beta_a: f64,
    /// β by method B (bound centre-of-mass momentum).
    pub beta_b: f64,
    /// Mass faster than the local escape speed (kg).
    pub ejecta_mass_kg: f64,
    /// Cone opening angle, escape speed to 1 m/s (degrees); NaN when the band holds no
    /// escaping material (training tables then treat the run as missing that output).
    pub cone_angle_deg: f64,
    /// Cone opening angle, 0.1–1 m/s (degrees); NaN when empty.
    pub cone_angle_0p1_1mps_deg: f64,
    /// Cone opening angle, 1–10 m/s (degrees); NaN when empty.
    pub cone_angle_1_10mps_deg: f64,
    /// Bound mass moved more than one initial spacing relative to the bound body's centre of
    /// mass (kg).
    pub displaced_mass_kg: f64,
    /// a/b of the bound body.
    pub axis_ratio_ab: f64,
    /// Time at which the displaced mass stopped growing (s), if seen.
    pub crater_growth_stop_s: Option<f64>,
    /// Whether β and the ejected mass were on a plateau at the end.
    pub plateau_reached: bool,
    /// Largest relative change of β_A over the plateau window.
    pub plateau_change_beta: f64,
    /// Largest relative change of the ejected mass over the plateau window.
    pub plateau_change_ejecta_mass: f64,
    /// Momentum drift |P(t) − P(0)| / (m U) at the end.
    pub momentum_drift_rel: f64,
    /// Total-energy change relative to the impact energy at the end.
    pub energy_error_rel: f64,
    /// Particles removed as escaping ejecta.
    pub removed_particles: usize,
    /// Number of output times recorded.
    pub outputs: usize,
}

/// Records the diagnostics of an impact run.
#[derive(Clone, Debug)]
pub struct ImpactRecorder {
    spec: super::ImpactDiagnosticsSpec,
    impact: Impact,
    escape: EscapeSettings,
    threshold_m: f64,
    injected_energy_j: f64,
    path: PathBuf,
    reference: Conserved,
    rows: Vec<Row>,
}

/// `diagnostics.csv` could not be written or read back.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    /// A diagnostic could not be computed.
    #[error("impact diagnostics at t = {time_s} s: {source}")]
    Diagnostics {
        /// Simulated time.
        time_s: f64,
        /// Cause.
        #[source]
        source: DiagnosticsError,
    },
    /// The total energy drifted beyond `max_energy_error` of the injected kinetic energy.
    #[error(
        "numerically unstable at t = {time_s} s: the total energy changed by {change_j:.3e} J, \
         {fraction:.2} of the {injected_j:.3e} J the projectile put in (limit \
         impact.diagnostics.max_energy_error = {limit})"
    )]
    Unstable {
        /// Simulated time.
        time_s: f64,
        /// Energy change since t = 0 (J).
        change_j: f64,
        /// Kinetic energy injected by the projectile representation (J).
        injected_j: f64,
        /// |change| / injected.
        fraction: f64,
        /// The limit.
        limit: f64,
    },
    /// File input/output failed.
    #[error("{path}: {source}")]
    Io {
        /// File.
        path: PathBuf,
        /// Cause.
        #[source]
        source: std::io::Error,
    },
}

impl ImpactRecorder {
    /// A recorder writing `dir/diagnostics.csv`. `reference` is the conserved state right after
    /// the deposition (t = 0); `injected_momentum_kgms` the momentum the projectile
    /// representation put in (β_B subtracts its excess over m U); `spacing_m` the initial
    /// particle spacing (displacement threshold); `softening_m` and `g` those of the gravity.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        dir: &Path,
        projectile: &ProjectileSpec,
        injected_momentum_kgms: [f64; 3],
        injected_energy_j: f64,
        spec: &super::ImpactDiagnosticsSpec,
        reference: Conserved,
        spacing_m: f64,
        softening_m: f64,
        g: f64,
    ) -> ImpactRecorder {
        ImpactRecorder {
            spec: spec.clone(),
            impact: Impact {
                impactor_mass_kg: projectile.mass_kg,
                impact_velocity_ms: projectile.velocity_ms(),
                initial_target_velocity_ms: [0.0; 3],
                excess_momentum_kgms: {
                    let u = projectile.velocity_ms();
                    [0, 1, 2].map(|k| injected_momentum_kgms[k] - projectile.mass_kg * u[k])
                },
            },
            escape: EscapeSettings {
                potential: PotentialModel::Tree {
                    opening_angle: spec.opening_angle,
                    softening_m,
                },
                g,
                max_iterations: 50,
            },
            threshold_m: spacing_m,
            injected_energy_j,
            path: dir.join("diagnostics.csv"),
            reference,
            rows: Vec::new(),
        }
    }

    /// Conserved state at t = 0 this recorder measures drifts against.
    pub fn reference(&self) -> &Conserved {
        &self.reference
    }

    /// The speed bands of the cone columns: [`NAMED_BANDS`], then the scenario's bands that are
    /// not among them (so no column appears twice).
    fn band_list(&self) -> Vec<[f64; 2]> {
        let mut list = NAMED_BANDS.to_vec();
        for b in &self.spec.bands_ms {
            if !list.contains(b) {
                list.push(*b);
            }
        }
        list
    }

    fn header(&self) -> String {
        let mut h = SCALAR_COLUMNS.join(",");
        for b in self.band_list() {
            h.push_str(&format!(
                ",cone_{}_{}_deg",
                band_label(b[0]),
                band_label(b[1])
            ));
        }
        h
    }

    fn bands(&self) -> Vec<SpeedBand> {
        self.band_list()
            .into_iter()
            .map(|b| SpeedBand {
                lo_ms: b[0],
                hi_ms: b[1],
            })
            .collect()
    }

    /// Evaluates the current state of `sim`, appends the row (rewriting the file atomically).
    pub fn record(&mut self, sim: &Simulation) -> Result<&Row, RecordError> {
        let p = &sim.particles;
        let t = sim.time_s;
        let err = |source| RecordError::Diagnostics { time_s: t, source };
        let view = ParticleView {
            position_m: &p.position_m,
            velocity_ms: &p.velocity_ms,
            mass_kg: &p.mass_kg,
        };
        let dir = self.impact.impact_velocity_ms;
        let settings = Settings {
            escape: self.escape,
            impact: self.impact,
            cone: ConeSettings {
                plane_half_width_deg: self.spec.plane_half_width_deg,
                ..ConeSettings::around(dir.map(|c| -c))
            },
            bands: self.bands(),
        };
        let d = evaluate(&view, &settings, None).map_err(err)?;
        // Relative to the bound body (see `displaced_mass_kg`).
        let displaced = match initial_positions(p) {
            Some(x0) => {
                displaced_mass_kg(&view, &d.classification, &x0, self.threshold_m).map_err(err)?
            }
            None => 0.0,
        };
        let c = sim.conserved();
        let r = &self.reference;
        let mu = self.impact.impactor_mass_kg * dir.iter().map(|v| v * v).sum::<f64>().sqrt();
        let dp = [0, 1, 2].map(|k| c.momentum_kgms[k] - r.momentum_kgms[k]);
        let e_imp = 0.5 * mu * mu / self.impact.impactor_mass_kg;
        let row = Row {
            time_s: t,
            beta_a: d.beta.beta_a,
            // Net of the representation's excess momentum (`Impact::excess_momentum_kgms`).
            beta_b: d.beta.beta_b,
            ejecta_mass_kg: d.ejected_mass_kg,
            displaced_mass_kg: displaced,
            bound_mass_kg: d.classification.bound_mass_kg,
            axis_ratio_ab: d.shape.axis_ratio_ab,
            removed_particles: p.removed_mask().iter().filter(|&&r| r).count(),
            momentum_drift_rel: dp.iter().map(|v| v * v).sum::<f64>().sqrt() / mu,
            energy_error_rel: (c.total_energy_j - r.total_energy_j) / e_imp,
            cones_deg: d
                .cones
                .iter()
                .map(|b| b.omega_deg.unwrap_or(f64::NAN))
                .collect(),
        };
        let change_j = c.total_energy_j - r.total_energy_j;
        // A resumed run repeats output times after its checkpoint: keep one row per time.
        self.rows.retain(|old| old.time_s < t);
        self.rows.push(row);
        self.write()?;
        let limit = self.spec.max_energy_error;
        if limit > 0.0 && change_j.abs() > limit * self.injected_energy_j {
            return Err(RecordError::Unstable {
                time_s: t,
                change_j,
                injected_j: self.injected_energy_j,
                fraction: change_j.abs() / self.injected_energy_j,
                limit,
            });
        }
        Ok(self.rows.last().expect("a row was just pushed"))
    }

    fn write(&self) -> Result<(), RecordError> {
        let mut text = self.header();
        text.push('\n');
        for r in &self.rows {
            let scalars = r.scalars().map(|v| v.to_string());
            text.push_str(&scalars.join(","));
            for c in &r.cones_deg {
                text.push_str(&format!(",{c}"));
            }
            text.push('\n');
        }
        crate::sph::io::write_atomic(&self.path, text.as_bytes()).map_err(|source| {
            RecordError::Io {
                path: self.path.clone(),
                source,
            }
        })
    }

    /// Reloads the rows of an earlier (interrupted) part of the run with times ≤ `up_to_s`.
    pub fn resume(&mut self, up_to_s: f64) -> Result<(), RecordError> {
        let io = |source| RecordError::Io {
            path: self.path.clone(),
            source,
        };
        let text = match std::fs::read_to_string(&self.path) {
            Ok(t) => t,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(()),
            Err(e) => return Err(io(e)),
        };
        let n_scalars = SCALAR_COLUMNS.len();
        let n_columns = n_scalars + self.band_list().len();
        let mut rows = Vec::new();
        for (k, line) in text.lines().enumerate().skip(1) {
            let v: Vec<f64> = line
                .split(',')
                .map(|s| s.trim().parse::<f64>().unwrap_or(f64::NAN))
                .collect();
            if v.len() != n_columns {
                return Err(io(std::io::Error::other(format!(
                    "line {}: {} columns, expected {n_columns}",
                    k + 1,
                    v.len(),
                ))));
            }
            let row = Row::from_scalars(&v[..n_scalars], v[n_scalars..].to_vec());
            if row.time_s > up_to_s {
                break;
            }
            rows.push(row);
        }
        self.rows = rows;
        Ok(())
    }

    /// Plateau test on β_A and the ejected mass over the configured window: (reached, change
    /// of β, change of the ejected mass).
    fn plateau(&self) -> (bool, f64, f64) {
        let n = self.rows.len();
        if n < 3 {
            return (false, f64::INFINITY, f64::INFINITY);
        }
        let t: Vec<f64> = self.rows.iter().map(|r| r.time_s).collect();
        let window = self.spec.plateau_window_fraction * t[n - 1];
        let test = |v: Vec<f64>| {
            if window > 0.0 {
                plateau(&t, &v, window, self.spec.plateau_tolerance).ok()
            } else {
                None
            }
        };
        let b = test(self.rows.iter().map(|r| r.beta_a).collect());
        let m = test(self.rows.iter().map(|r| r.ejecta_mass_kg).collect());
        match (b, m) {
            (Some(b), Some(m)) => (
                b.reached && m.reached,
                b.max_relative_change,
                m.max_relative_change,
            ),
            _ => (false, f64::INFINITY, f64::INFINITY),
        }
    }

    /// True when the run may stop: plateau stop enabled, past the minimum time, and on a plateau.
    pub fn should_stop(&self) -> bool {
        self.spec.stop_on_plateau
            && self
                .rows
                .last()
                .is_some_and(|r| r.time_s >= self.spec.plateau_min_time_s)
            && self.plateau().0
    }

    /// The summary of the recorded run (`None` before the first row).
    pub fn summary(&self) -> Option<ImpactSummary> {
        let last = self.rows.last()?;
        let t: Vec<f64> = self.rows.iter().map(|r| r.time_s).collect();
        let displaced: Vec<f64> = self.rows.iter().map(|r| r.displaced_mass_kg).collect();
        let growth = if self.rows.len() >= 2 {
            growth_stop_time_s(&t, &displaced, self.spec.growth_tolerance)
                .ok()
                .flatten()
        } else {
            None
        };
        let (reached, db, dm) = self.plateau();
        let cone = |k: usize| last.cones_deg.get(k).copied().unwrap_or(f64::NAN);
        Some(ImpactSummary {
            beta: 0.5 * (last.beta_a + last.beta_b),
            beta_sd: (last.beta_a - last.beta_b).abs(),
            beta_a: last.beta_a,
            beta_b: last.beta_b,
            ejecta_mass_kg: last.ejecta_mass_kg,
            cone_angle_deg: cone(0),
            cone_angle_0p1_1mps_deg: cone(1),
            cone_angle_1_10mps_deg: cone(2),
            displaced_mass_kg: last.displaced_mass_kg,
            axis_ratio_ab: last.axis_ratio_ab,
            crater_growth_stop_s: growth,
            plateau_reached: reached,
            plateau_change_beta: db,
            plateau_change_ejecta_mass: dm,
            momentum_drift_rel: last.momentum_drift_rel,
            energy_error_rel: last.energy_error_rel,
            removed_particles: last.removed_particles,
            outputs: self.rows.len(),
        })
    }

    /// Recorded rows.
    pub fn rows(&self) -> &[Row] {
        &self.rows
    }
}

/// Column label of a band edge: `esc` for 0, `inf` for ∞, `0p1` for 0.1.
fn band_label(v: f64) -> String {
    if v == 0.0 {
        "esc".into()
    } else if v.is_infinite() {
        "inf".into()
    } else {
        format!("{v}").replace('.', "p")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn band_labels() {
        assert_eq!(band_label(0.0), "esc");
        assert_eq!(band_label(0.1), "0p1");
        assert_eq!(band_label(10.0), "10");
        assert_eq!(band_label(f64::INFINITY), "inf");
    }
}
