//! The gravity model of a run (`[gravity]` in a scenario) and the accelerations it adds to the
//! SPH right-hand side.
//!
//! - `uniform`: a constant field g⃗ (column collapse, lithostatic columns).
//! - `self`: Newtonian self-gravity of the SPH particles by the Barnes–Hut tree
//!   ([`super::Octree`], quadrupoles), with a uniform softening length.
//!
//! Particles removed from the SPH (escaped ejecta, see [`crate::sph::integrator`]) move in the
//! field of the remaining body taken as a point mass at its centre of mass, and pull that body
//! back with the equal and opposite force, spread uniformly over its particles: linear momentum
//! is exchanged exactly, without walking the tree for far-away points.

use super::{GravityError, GravitySettings, Octree};

/// The gravity acting in a run.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(tag = "type", rename_all = "kebab-case", deny_unknown_fields)]
pub enum GravityModel {
    /// No gravity (the default).
    #[default]
    None,
    /// A constant acceleration (m/s²), e.g. `[0.0, -9.81, 0.0]`.
    Uniform {
        /// The field g⃗ (m/s²).
        acceleration_ms2: [f64; 3],
    },
    /// Self-gravity of the particles (Barnes–Hut).
    #[serde(rename = "self")]
    SelfGravity(GravitySettings),
}

/// Accelerations and potentials of one evaluation.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct GravityField {
    /// Acceleration of every particle (m/s²).
    pub acceleration_ms2: Vec<[f64; 3]>,
    /// Potential of every particle (J/kg); for a uniform field −g⃗·x⃗.
    pub potential_jkg: Vec<f64>,
}

impl GravityModel {
    /// True for [`GravityModel::None`].
    pub fn is_none(&self) -> bool {
        matches!(self, GravityModel::None)
    }

    /// Checks the settings (finite field; tree settings as [`GravitySettings::validate`]).
    pub fn validate(&self) -> Result<(), GravityError> {
        match self {
            GravityModel::None => Ok(()),
            GravityModel::Uniform { acceleration_ms2 } => {
                match acceleration_ms2.iter().find(|v| !v.is_finite()) {
                    Some(&value) => Err(GravityError::InvalidSetting {
                        key: "acceleration_ms2",
                        value,
                        requirement: "must be finite",
                    }),
                    None => Ok(()),
                }
            }
            GravityModel::SelfGravity(s) => s.validate(),
        }
    }

    /// The field at every particle. `removed[i]` (when not empty) marks particles outside the
    /// SPH: they neither source the tree nor feel it; they feel the point-mass field of the rest
    /// and pull it back uniformly. A uniform field acts on all particles alike.
    pub fn field(
        &self,
        position_m: &[[f64; 3]],
        mass_kg: &[f64],
        removed: &[bool],
    ) -> GravityField {
        let n = position_m.len();
        match self {
            GravityModel::None => GravityField {
                acceleration_ms2: vec![[0.0; 3]; n],
                potential_jkg: vec![0.0; n],
            },
            GravityModel::Uniform {
                acceleration_ms2: g,
            } => GravityField {
                acceleration_ms2: vec![*g; n],
                potential_jkg: position_m
                    .iter()
                    .map(|x| -(g[0] * x[0] + g[1] * x[1] + g[2] * x[2]))
                    .collect(),
            },
            GravityModel::SelfGravity(s) => self_gravity(s, position_m, mass_kg, removed),
        }
    }
}

fn self_gravity(
    s: &GravitySettings,
    position_m: &[[f64; 3]],
    mass_kg: &[f64],
    removed: &[bool],
) -> GravityField {
    let n = position_m.len();
    let is_removed = |i: usize| removed.get(i).copied().unwrap_or(false);
    let body: Vec<usize> = (0..n).filter(|&i| !is_removed(i)).collect();
    let mut acc = vec![[0.0; 3]; n];
    let mut pot = vec![0.0; n];
    if body.is_empty() {
        return GravityField {
            acceleration_ms2: acc,
            potential_jkg: pot,
        };
    }
    let bx: Vec<[f64; 3]> = body.iter().map(|&i| position_m[i]).collect();
    let bm: Vec<f64> = body.iter().map(|&i| mass_kg[i]).collect();
    let tree = Octree::build(&bx, &bm);
    let (a, p) = tree.accelerations(&bx, s);
    for (k, &i) in body.iter().enumerate() {
        acc[i] = a[k];
        pot[i] = p[k];
    }
    if body.len() == n {
        return GravityField {
            acceleration_ms2: acc,
            potential_jkg: pot,
        };
    }
    // Removed particles: the body as a point mass M at its centre of mass X (index-order sums).
    let m_body: f64 = bm.iter().sum();
    let mut x_cm = [0.0; 3];
    for (x, m) in bx.iter().zip(&bm) {
        for k in 0..3 {
            x_cm[k] += m * x[k];
        }
    }
    let x_cm = x_cm.map(|v| v / m_body);
    let mut back = [0.0; 3];
    for i in (0..n).filter(|&i| is_removed(i)) {
        let d = [0, 1, 2].map(|k| position_m[i][k] - x_cm[k]);
        let r = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2])
            .sqrt()
            .max(s.softening_m);
        if r == 0.0 {
            continue;
        }
        let f = s.g / (r * r * r);
        for k in 0..3 {
            acc[i][k] = -f * m_body * d[k];
            // Equal and opposite: M·a_back = G M m_e r̂/r².
            back[k] += f * mass_kg[i] * d[k];
        }
        pot[i] = -s.g * m_body / r;
    }
    for &i in &body {
        for k in 0..3 {
            acc[i][k] += back[k];
        }
    }
    GravityField {
        acceleration_ms2: acc,
        potential_jkg: pot,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sph::gravity::accelerations_direct;

    #[test]
    fn uniform_field_and_potential() {
        let g = GravityModel::Uniform {
            acceleration_ms2: [0.0, -9.81, 0.0],
        };
        let f = g.field(&[[0.0, 2.0, 0.0], [1.0, 0.0, 0.0]], &[1.0, 1.0], &[]);
        assert_eq!(f.acceleration_ms2, vec![[0.0, -9.81, 0.0]; 2]);
        assert!((f.potential_jkg[0] - 19.62).abs() < 1e-12);
        assert_eq!(f.potential_jkg[1], 0.0);
        assert!(
            GravityModel::Uniform {
                acceleration_ms2: [f64::NAN, 0.0, 0.0]
            }
            .validate()
            .is_err()
        );
    }

    #[test]
    fn removed_particles_exchange_momentum_with_the_body() {
        // A small cluster plus one far particle marked removed: the total force vanishes, the
        // far particle feels G M / r² towards the cluster, and the cluster matches the tree.
        let mut x = Vec::new();
        let mut m = Vec::new();
        for i in 0..3 {
            for j in 0..3 {
                for k in 0..3 {
                    x.push([i as f64, j as f64, k as f64]);
                    m.push(1.0e6);
                }
            }
        }
        x.push([1000.0, 1.0, 1.0]);
        m.push(10.0);
        let mut removed = vec![false; x.len()];
        removed[27] = true;
        let s = GravitySettings {
            opening_angle: 0.3,
            softening_m: 0.0,
            g: 1.0,
            ..Default::default()
        };
        let f = GravityModel::SelfGravity(s).field(&x, &m, &removed);
        let mut total = [0.0; 3];
        let mut scale = 0.0;
        for (a, mi) in f.acceleration_ms2.iter().zip(&m) {
            for (t, ak) in total.iter_mut().zip(a) {
                *t += mi * ak;
            }
            scale += mi * (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
        }
        let far = f.acceleration_ms2[27][0];
        let expected = -27.0e6 / (999.0f64 * 999.0);
        assert!(
            (far - expected).abs() < 1e-12 * expected.abs(),
            "{far} vs {expected}"
        );
        // The far pair cancels exactly; the cluster's own forces to round-off.
        assert!(
            total.iter().all(|t| t.abs() < 1e-12 * scale),
            "{total:?} vs {scale}"
        );
        // Without the far particle, the cluster's field is the tree's (checked vs direct sum).
        let (direct, _) = accelerations_direct(&x[..27], &m[..27], &s);
        let back = 10.0 / (999.0f64 * 999.0);
        for (i, (a, d)) in f.acceleration_ms2.iter().zip(&direct).enumerate() {
            let err =
                ((a[0] - back - d[0]).powi(2) + (a[1] - d[1]).powi(2) + (a[2] - d[2]).powi(2))
                    .sqrt();
            let scale = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt().max(1e4);
            assert!(err < 1e-3 * scale, "particle {i}: {a:?} vs {d:?}");
        }
    }
}
