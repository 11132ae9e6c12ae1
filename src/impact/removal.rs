//! Removal of escaping ejecta from the SPH (issue: "ejecta that escape beyond a few target radii
//! leave the SPH and are propagated in the target's field").
//!
//! A particle is removed once it is farther than `radius_m` from the body's centre of mass and
//! unbound from the body taken as a point mass (½|v − V|² − GM/r > 0). It keeps its mass and
//! momentum in the accounting: it stays in the particle arrays with the `removed` flag, no longer
//! takes part in the SPH sums or the time-step control, and moves in the point-mass field of the
//! body, which it pulls back equally ([`crate::sph::gravity::GravityModel`]). Removal is final.

use crate::sph::particles::{Particles, REMOVED_FIELD};

/// `[removal]` of a scenario.
#[derive(Clone, Copy, Debug, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct RemovalSpec {
    /// Distance from the body's centre of mass beyond which unbound particles leave the SPH, as
    /// a multiple of the largest semi-axis of the target (default 3).
    #[serde(default = "default_radius_factor")]
    pub radius_factor: f64,
}

fn default_radius_factor() -> f64 {
    3.0
}

impl Default for RemovalSpec {
    fn default() -> Self {
        RemovalSpec {
            radius_factor: default_radius_factor(),
        }
    }
}

/// Marks the particles that leave the SPH now; returns how many were marked.
pub fn remove_escaping(p: &mut Particles, radius_m: f64, g: f64) -> usize {
    let removed = p.removed_mask();
    let is_removed = |i: usize| removed.get(i).copied().unwrap_or(false);
    let (mut m_body, mut xm, mut vm) = (0.0, [0.0; 3], [0.0; 3]);
    for i in (0..p.len()).filter(|&i| !is_removed(i)) {
        let m = p.mass_kg[i];
        m_body += m;
        for k in 0..3 {
            xm[k] += m * p.position_m[i][k];
            vm[k] += m * p.velocity_ms[i][k];
        }
    }
    if m_body <= 0.0 {
        return 0;
    }
    let (x_cm, v_cm) = (xm.map(|v| v / m_body), vm.map(|v| v / m_body));
    let leaving: Vec<usize> = (0..p.len())
        .filter(|&i| !is_removed(i))
        .filter(|&i| {
            let d = [0, 1, 2].map(|k| p.position_m[i][k] - x_cm[k]);
            let r = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
            let w = [0, 1, 2].map(|k| p.velocity_ms[i][k] - v_cm[k]);
            let v2 = w[0] * w[0] + w[1] * w[1] + w[2] * w[2];
            r > radius_m && 0.5 * v2 > g * m_body / r
        })
        .collect();
    if leaving.is_empty() {
        return 0;
    }
    let flags = p.field_mut(REMOVED_FIELD);
    for &i in &leaving {
        flags[i] = 1.0;
    }
    leaving.len()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_far_unbound_particles_leave() {
        let mut p = Particles::default();
        p.push([0.0; 3], [0.0; 3], 1e12, 2000.0, 0.0, 1.0, 0);
        // Far and fast: leaves. Far and slow (bound): stays. Near and fast: stays.
        p.push(
            [500.0, 0.0, 0.0],
            [10.0, 0.0, 0.0],
            1.0,
            2000.0,
            0.0,
            1.0,
            0,
        );
        p.push(
            [500.0, 0.0, 0.0],
            [0.01, 0.0, 0.0],
            1.0,
            2000.0,
            0.0,
            1.0,
            0,
        );
        p.push([50.0, 0.0, 0.0], [10.0, 0.0, 0.0], 1.0, 2000.0, 0.0, 1.0, 0);
        let g = 6.674e-11;
        assert_eq!(remove_escaping(&mut p, 100.0, g), 1);
        assert_eq!(p.removed_mask(), vec![false, true, false, false]);
        // Final: a second call marks nothing new.
        assert_eq!(remove_escaping(&mut p, 100.0, g), 0);
    }
}
