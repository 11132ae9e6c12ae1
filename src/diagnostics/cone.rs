//! Ejecta-cone opening angle per ejecta-speed band (physics.md §10, after Raducan et al. 2024;
//! definition in `docs/diagnostics.md`).
//!
//! The cone axis is a unit vector (by default the anti-impact direction, which for a head-on
//! impact is the outward surface normal at the impact point). Two orthogonal planes contain the
//! axis: plane 1 is spanned by the axis and `e1`, the reference vector made orthogonal to the
//! axis; plane 2 by the axis and e2 = axis × e1. For one plane and one speed band, the escaping
//! particles whose relative velocity lies within `plane_half_width_deg` of the plane are kept;
//! each has a signed in-plane angle ψ = atan2(v·e, v·axis) from the axis. The curtain edge on
//! each side is the mass-weighted median of |ψ| over that side, and the opening angle ω is the
//! sum of the two edges (the angle between them). The band's ω is the mean over the planes that
//! have material on both sides.
//!
//! As a second, plane-free measure the axisymmetric angle 2θ₅₀ is reported, with θ₅₀ the
//! mass-weighted median angle between the velocity and the axis over the whole band.

use super::{DiagnosticsError, check_len, check_value, cross, dot, norm, unit};

/// A speed band (lo, hi] in m/s, applied to |v − v_cm| of escaping particles.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct SpeedBand {
    /// Lower edge (m/s, exclusive), ≥ 0.
    pub lo_ms: f64,
    /// Upper edge (m/s, inclusive), > lo; may be infinite.
    pub hi_ms: f64,
}

impl SpeedBand {
    /// Checks 0 ≤ lo < hi (hi may be infinite).
    pub(super) fn check(&self) -> Result<(), DiagnosticsError> {
        check_value(
            "band lower edge (m/s)",
            self.lo_ms,
            self.lo_ms >= 0.0,
            "must be >= 0",
        )?;
        if self.hi_ms.is_nan() || self.hi_ms <= self.lo_ms {
            return Err(DiagnosticsError::Invalid {
                key: "band upper edge (m/s)",
                value: self.hi_ms,
                requirement: "must exceed the lower edge",
            });
        }
        Ok(())
    }

    /// Whether a speed lies in (lo, hi].
    pub(super) fn contains(&self, speed_ms: f64) -> bool {
        speed_ms > self.lo_ms && speed_ms <= self.hi_ms
    }
}

/// Geometry of the cone measurement.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ConeSettings {
    /// Cone axis (any length; normalised).
    pub axis: [f64; 3],
    /// Vector that fixes plane 1 (its component orthogonal to the axis); must not be parallel
    /// to the axis.
    pub reference: [f64; 3],
    /// Largest angle (degrees) between a velocity and a plane for the particle to count in it.
    pub plane_half_width_deg: f64,
}

impl ConeSettings {
    /// Settings with `axis`, plane 1 through +z (or +x when the axis is within 25° of z), and
    /// a 15° slab (Raducan et al. 2024 measure in two perpendicular planes).
    pub fn around(axis: [f64; 3]) -> ConeSettings {
        let n = norm(axis);
        let reference = if n > 0.0 && (axis[2] / n).abs() > 0.9 {
            [1.0, 0.0, 0.0]
        } else {
            [0.0, 0.0, 1.0]
        };
        ConeSettings {
            axis,
            reference,
            plane_half_width_deg: 15.0,
        }
    }
}

/// The cone of one speed band.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct ConeBand {
    /// The band.
    pub band: SpeedBand,
    /// Number of escaping particles in the band.
    pub particles: usize,
    /// Their mass (kg).
    pub mass_kg: f64,
    /// ω in plane 1 and plane 2 (degrees); `None` where a side of the plane is empty.
    pub omega_plane_deg: [Option<f64>; 2],
    /// Mean of the available plane values (degrees).
    pub omega_deg: Option<f64>,
    /// 2θ₅₀ (degrees).
    pub omega_axisymmetric_deg: Option<f64>,
}

/// Mass-weighted median: the smallest value at which the cumulative weight reaches half the
/// total (values sorted ascending; ties keep input order). `None` for no values.
pub(super) fn weighted_median(mut vw: Vec<(f64, f64)>) -> Option<f64> {
    if vw.is_empty() {
        return None;
    }
    vw.sort_by(|a, b| a.0.total_cmp(&b.0));
    let total: f64 = vw.iter().map(|p| p.1).sum();
    let mut acc = 0.0;
    for &(v, w) in &vw {
        acc += w;
        if acc >= 0.5 * total {
            return Some(v);
        }
    }
    vw.last().map(|p| p.0)
}

/// Angle (rad) between a non-zero vector `v` and the unit vector `axis`.
pub(super) fn angle_from_axis(v: [f64; 3], axis: [f64; 3]) -> f64 {
    (dot(v, axis) / norm(v)).clamp(-1.0, 1.0).acos()
}

/// Opening angles for every band. `relative_velocity_ms` are velocities relative to the bound
/// body and `selected` marks the particles that count (the escaping ones).
pub fn cone_angles(
    relative_velocity_ms: &[[f64; 3]],
    mass_kg: &[f64],
    selected: &[bool],
    bands: &[SpeedBand],
    s: &ConeSettings,
) -> Result<Vec<ConeBand>, DiagnosticsError> {
    let n = mass_kg.len();
    check_len("relative_velocity_ms", n, relative_velocity_ms.len())?;
    check_len("selected", n, selected.len())?;
    let axis = unit("cone axis", s.axis)?;
    let r = s.reference;
    let ra = dot(r, axis);
    let e1 = unit(
        "cone reference (component orthogonal to the axis)",
        [
            r[0] - ra * axis[0],
            r[1] - ra * axis[1],
            r[2] - ra * axis[2],
        ],
    )?;
    let e2 = cross(axis, e1);
    check_value(
        "plane_half_width_deg",
        s.plane_half_width_deg,
        s.plane_half_width_deg > 0.0 && s.plane_half_width_deg <= 90.0,
        "must be in (0, 90]",
    )?;
    let sin_slab = s.plane_half_width_deg.to_radians().sin();
    let mut out = Vec::with_capacity(bands.len());
    for &band in bands {
        band.check()?;
        let members: Vec<usize> = (0..n)
            .filter(|&i| selected[i] && band.contains(norm(relative_velocity_ms[i])))
            .collect();
        // fold from +0.0: an empty f64 `sum` is −0.0.
        let mass = members.iter().fold(0.0, |acc, &i| acc + mass_kg[i]);
        let mut omega_plane = [None, None];
        for (slot, (e_in, e_normal)) in [(e1, e2), (e2, e1)].into_iter().enumerate() {
            let (mut plus, mut minus) = (Vec::new(), Vec::new());
            for &i in &members {
                let v = relative_velocity_ms[i];
                let sp = norm(v);
                if dot(v, e_normal).abs() > sin_slab * sp {
                    continue;
                }
                let psi = dot(v, e_in).atan2(dot(v, axis));
                if psi >= 0.0 {
                    plus.push((psi, mass_kg[i]));
                } else {
                    minus.push((-psi, mass_kg[i]));
                }
            }
            if let (Some(a), Some(b)) = (weighted_median(plus), weighted_median(minus)) {
                omega_plane[slot] = Some((a + b).to_degrees());
            }
        }
        let available: Vec<f64> = omega_plane.iter().flatten().copied().collect();
        let omega =
            (!available.is_empty()).then(|| available.iter().sum::<f64>() / available.len() as f64);
        let theta: Vec<(f64, f64)> = members
            .iter()
            .map(|&i| (angle_from_axis(relative_velocity_ms[i], axis), mass_kg[i]))
            .collect();
        out.push(ConeBand {
            band,
            particles: members.len(),
            mass_kg: mass,
            omega_plane_deg: omega_plane,
            omega_deg: omega,
            omega_axisymmetric_deg: weighted_median(theta).map(|t| 2.0 * t.to_degrees()),
        });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::rngs::StdRng;
    use rand::{RngExt, SeedableRng};
    use rand_distr::{Distribution, Normal};

    /// Velocities on cones about `axis`: half-angle 70° below 1 m/s and 60° above, each with
    /// 2° Gaussian scatter, uniform azimuth, speeds log-uniform in 0.1–10 m/s.
    fn synthetic(axis: [f64; 3], seed: u64) -> (Vec<[f64; 3]>, Vec<f64>) {
        let a = unit("axis", axis).unwrap();
        let helper = if a[2].abs() > 0.9 {
            [1.0, 0.0, 0.0]
        } else {
            [0.0, 0.0, 1.0]
        };
        let e1 = unit("e1", cross(a, helper)).unwrap();
        let e2 = cross(a, e1);
        let mut rng = StdRng::seed_from_u64(seed);
        let scatter = Normal::new(0.0, 2f64.to_radians()).unwrap();
        let (mut v, mut m) = (Vec::new(), Vec::new());
        for _ in 0..20_000 {
            let speed = 10f64.powf(rng.random_range(-1.0..1.0));
            let half = if speed <= 1.0 { 70f64 } else { 60f64 };
            let theta = half.to_radians() + scatter.sample(&mut rng);
            let phi = rng.random_range(0.0..std::f64::consts::TAU);
            let (st, ct) = theta.sin_cos();
            let d = [0, 1, 2].map(|k| ct * a[k] + st * (phi.cos() * e1[k] + phi.sin() * e2[k]));
            v.push(d.map(|c| speed * c));
            m.push(rng.random_range(0.5..1.5));
        }
        (v, m)
    }

    #[test]
    fn synthetic_cone_angles_are_recovered() {
        let bands = [
            SpeedBand {
                lo_ms: 0.1,
                hi_ms: 1.0,
            },
            SpeedBand {
                lo_ms: 1.0,
                hi_ms: 10.0,
            },
        ];
        for (axis, seed) in [([0.0, 0.0, 1.0], 1), ([0.3, -0.5, 0.8], 2)] {
            let (v, m) = synthetic(axis, seed);
            let sel = vec![true; m.len()];
            let out = cone_angles(&v, &m, &sel, &bands, &ConeSettings::around(axis)).unwrap();
            for (b, expect) in out.iter().zip([140.0, 120.0]) {
                let omega = b.omega_deg.unwrap();
                // The 15° slab takes velocities slightly out of the plane, whose in-plane
                // projection is a little closer to the axis: a bias of < 1° at these angles.
                assert!(
                    (omega - expect).abs() < 1.5,
                    "ω = {omega}, expected {expect}"
                );
                for w in b.omega_plane_deg {
                    assert!((w.unwrap() - expect).abs() < 2.0);
                }
                let axi = b.omega_axisymmetric_deg.unwrap();
                assert!(
                    (axi - expect).abs() < 0.5,
                    "2θ50 = {axi}, expected {expect}"
                );
            }
        }
    }

    #[test]
    fn unselected_and_out_of_band_material_is_ignored() {
        let v = vec![
            [1.0, 0.0, 1.0],
            [-1.0, 0.0, 1.0],
            [0.0, 0.0, 5.0],
            [0.0, 3.0, 0.1],
        ];
        let m = vec![1.0; 4];
        let sel = vec![true, true, true, false];
        let bands = [SpeedBand {
            lo_ms: 1.0,
            hi_ms: 2.0,
        }];
        let s = ConeSettings {
            axis: [0.0, 0.0, 1.0],
            reference: [1.0, 0.0, 0.0],
            plane_half_width_deg: 15.0,
        };
        let out = cone_angles(&v, &m, &sel, &bands, &s).unwrap();
        assert_eq!(out[0].particles, 2);
        assert!((out[0].omega_plane_deg[0].unwrap() - 90.0).abs() < 1e-9);
        assert_eq!(out[0].omega_plane_deg[1], None);
        assert!((out[0].omega_deg.unwrap() - 90.0).abs() < 1e-9);
        let bad = [SpeedBand {
            lo_ms: 2.0,
            hi_ms: 1.0,
        }];
        assert!(cone_angles(&v, &m, &sel, &bad, &s).is_err());
        let parallel = ConeSettings {
            reference: [0.0, 0.0, 2.0],
            ..s
        };
        assert!(cone_angles(&v, &m, &sel, &bands, &parallel).is_err());
    }
}
