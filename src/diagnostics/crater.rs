//! The crater's profile: in rings about the impact axis, the height of the surface after the
//! impact against the height of the initial surface. The initial surface is the highest
//! particle of the pre-impact snapshot in the ring. The surface now is the highest slow, bound
//! particle in the ring that is not detached: walking down from the highest, a particle whose
//! gap to the next one below is wider than twice the widest gap of the ring's initial column
//! within `max_radius_m` of its top is taken for an ejectum in flight and skipped. Fast ejecta
//! are left out by the speed limit; a slow clump (particles stacked closer than that) still
//! counts as the surface. The craters of weak targets here are not bounded bowls (validation.md
//! §8), so the profile, its depth at the axis and the radius where the height change turns
//! positive are reported rather than a fitted bowl.

use super::ejecta::Classification;
use super::{DiagnosticsError, axial, check_len, check_value, norm, unit};

/// Where and how to measure the profile.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CraterSettings {
    /// The impact point (m), on the initial surface.
    pub impact_point_m: [f64; 3],
    /// Outward direction of the impact axis (any length): heights are measured along it.
    pub axis: [f64; 3],
    /// Width of each ring (m).
    pub ring_width_m: f64,
    /// Outer radius of the outermost ring (m).
    pub max_radius_m: f64,
    /// Bound particles slower than this relative to the bound body (m/s) make the surface.
    pub slow_speed_ms: f64,
}

/// One ring of the profile.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CraterRing {
    /// Inner and outer distance from the axis (m): inner ≤ r < outer.
    pub ring_m: [f64; 2],
    /// Surface height now minus initial surface height (m), along the axis; `None` where the
    /// ring holds no slow bound particle now or no particle initially.
    pub height_change_m: Option<f64>,
}

/// The crater's profile and the two numbers read from it.
#[derive(Clone, Debug, PartialEq)]
pub struct CraterProfile {
    /// Rings from the axis outwards.
    pub rings: Vec<CraterRing>,
    /// Minus the height change of the innermost ring (m; positive for a crater).
    pub depth_m: Option<f64>,
    /// Inner edge of the first ring, from the axis outwards, whose height change is ≥ 0 (m):
    /// where the surface comes back to its initial height. `None` if none does within
    /// `max_radius_m`.
    pub rim_radius_m: Option<f64>,
}

/// The profile of the snapshot `position_m` (bound/escaping split and relative velocities in
/// `c`) against the pre-impact positions `initial_position_m` of the same particles.
pub fn crater_profile(
    position_m: &[[f64; 3]],
    initial_position_m: &[[f64; 3]],
    c: &Classification,
    s: &CraterSettings,
) -> Result<CraterProfile, DiagnosticsError> {
    let n = position_m.len();
    check_len("initial_position_m", n, initial_position_m.len())?;
    check_len("classification", n, c.escaping.len())?;
    for &p in &s.impact_point_m {
        check_value("impact_point_m", p, true, "must be finite")?;
    }
    let e = unit("axis", s.axis)?;
    check_value(
        "ring_width_m",
        s.ring_width_m,
        s.ring_width_m > 0.0,
        "must be > 0",
    )?;
    check_value(
        "max_radius_m",
        s.max_radius_m,
        s.max_radius_m >= s.ring_width_m,
        "must be at least one ring width",
    )?;
    check_value(
        "slow_speed_ms",
        s.slow_speed_ms,
        s.slow_speed_ms > 0.0,
        "must be > 0",
    )?;
    let rings = (s.max_radius_m / s.ring_width_m).ceil() as usize;
    let ring_of = |r: f64| {
        let k = (r / s.ring_width_m).floor();
        (k < rings as f64).then_some(k as usize)
    };
    // Heights along the axis per ring, before and now.
    let (mut now, mut before) = (vec![Vec::new(); rings], vec![Vec::new(); rings]);
    for i in 0..n {
        let (h0, r0) = axial(
            "initial_position_m",
            initial_position_m[i],
            s.impact_point_m,
            e,
        )?;
        if let Some(k) = ring_of(r0) {
            before[k].push(h0);
        }
        if c.escaping[i] || norm(c.relative_velocity_ms[i]) >= s.slow_speed_ms {
            continue;
        }
        let (h, r) = axial("position_m", position_m[i], s.impact_point_m, e)?;
        if let Some(k) = ring_of(r) {
            now[k].push(h);
        }
    }
    let rings: Vec<CraterRing> = (0..rings)
        .map(|k| {
            let (b, a) = (&mut before[k], &mut now[k]);
            b.sort_by(f64::total_cmp);
            a.sort_by(f64::total_cmp);
            let height_change_m = b.last().and_then(|&top0| {
                // The initial column's spacing near its top, where the crater lies.
                let upper = b.partition_point(|&h| h < top0 - s.max_radius_m);
                surface(a, 2.0 * widest_gap(&b[upper..])).map(|top| top - top0)
            });
            CraterRing {
                ring_m: [k as f64 * s.ring_width_m, (k + 1) as f64 * s.ring_width_m],
                height_change_m,
            }
        })
        .collect();
    let depth_m = rings[0].height_change_m.map(|dh| -dh);
    let rim_radius_m = rings
        .iter()
        .find(|r| r.height_change_m.is_some_and(|dh| dh >= 0.0))
        .map(|r| r.ring_m[0]);
    Ok(CraterProfile {
        rings,
        depth_m,
        rim_radius_m,
    })
}

/// The widest gap between consecutive heights of an ascending list (0 for fewer than two).
fn widest_gap(sorted: &[f64]) -> f64 {
    sorted.windows(2).map(|w| w[1] - w[0]).fold(0.0, f64::max)
}

/// The surface of an ascending list of heights: walking down from the highest, the first one
/// whose gap to the next below is at most `max_gap_m` (or the lowest). With `max_gap_m` = 0
/// (an initial column of one particle gives no scale) it is the highest.
fn surface(sorted: &[f64], max_gap_m: f64) -> Option<f64> {
    let lowest = *sorted.first()?;
    if max_gap_m <= 0.0 {
        return sorted.last().copied();
    }
    Some(
        sorted
            .windows(2)
            .rev()
            .find(|w| w[1] - w[0] <= max_gap_m)
            .map_or(lowest, |w| w[1]),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::diagnostics::ejecta::{EscapeSettings, ParticleView, classify};

    /// Initial positions, positions and velocities of every particle.
    type Slab = (Vec<[f64; 3]>, Vec<[f64; 3]>, Vec<[f64; 3]>);

    /// A flat 1 m lattice slab (top at z = 0, 41 × 41 × 6 particles) with a conical crater dug
    /// into it by lowering particles: depth 5 m at the axis, back to the surface at r = 10 m,
    /// and a 1 m raised rim for 10 ≤ r < 12 m. Plus one ejectum 20 m above r = 3 m that moves
    /// at 2 m/s (not slow), one at rest 30 m above r = 15 m (slow, detached from the slab) and a
    /// clump of two at rest 20 and 21 m above r = 16 m (slow, stacked: it masks that ring).
    fn slab() -> Slab {
        let (mut x0, mut x, mut v) = (Vec::new(), Vec::new(), Vec::new());
        for i in -20i32..=20 {
            for j in -20i32..=20 {
                for k in -5i32..=0 {
                    let p = [f64::from(i), f64::from(j), f64::from(k)];
                    let r = p[0].hypot(p[1]);
                    let dz = if r < 10.0 {
                        -5.0 * (1.0 - r / 10.0)
                    } else if r < 12.0 {
                        1.0
                    } else {
                        0.0
                    };
                    x0.push(p);
                    x.push([p[0], p[1], p[2] + dz]);
                    v.push([0.0; 3]);
                }
            }
        }
        for (at, speed) in [
            ([3.0, 0.0, 20.0], 2.0),
            ([0.0, 15.0, 30.0], 0.0),
            ([0.0, 16.2, 20.0], 0.0),
            ([0.0, 16.4, 21.0], 0.0),
        ] {
            x0.push([at[0], at[1], -5.0]);
            x.push(at);
            v.push([0.0, 0.0, speed]);
        }
        (x0, x, v)
    }

    #[test]
    fn conical_crater_by_hand() {
        let (x0, x, v) = slab();
        let m = vec![1.0; x.len()];
        let p = ParticleView {
            position_m: &x,
            velocity_ms: &v,
            mass_kg: &m,
        };
        // G = 1: everything is bound, and v_cm ≈ 2e-4 m/s.
        let c = classify(
            &p,
            &EscapeSettings {
                g: 1.0,
                ..EscapeSettings::default()
            },
        )
        .unwrap();
        assert!(c.escaping.iter().all(|&e| !e));
        let s = CraterSettings {
            impact_point_m: [0.0, 0.0, 0.0],
            axis: [0.0, 0.0, 3.0],
            ring_width_m: 1.0,
            max_radius_m: 17.0,
            slow_speed_ms: 1.0,
        };
        let prof = crater_profile(&x, &x0, &c, &s).unwrap();
        assert_eq!(prof.rings.len(), 17);
        assert_eq!(prof.rings[3].ring_m, [3.0, 4.0]);
        // Innermost ring [0, 1): only the axis column, lowered by 5 m.
        assert!((prof.depth_m.unwrap() - 5.0).abs() < 1e-9);
        let dh = |k: usize| prof.rings[k].height_change_m.unwrap();
        // [3, 4): the highest lowered particle is the outermost, at r = √13; the 2 m/s ejectum
        // 20 m up is not slow, so it is out.
        let expect = -5.0 * (1.0 - 13f64.sqrt() / 10.0);
        assert!((dh(3) - expect).abs() < 1e-9, "{}", dh(3));
        // The first ring with dh ≥ 0 is [10, 11), the raised rim.
        assert_eq!(prof.rim_radius_m, Some(10.0));
        assert!((dh(10) - 1.0).abs() < 1e-9);
        assert!(dh(9) < 0.0);
        // [15, 16) holds the slow particle 30 m up, above a 30 m gap where the slab's column has
        // 1 m gaps: it is skipped, and the surface is the slab's, unchanged.
        assert!(dh(15).abs() < 1e-9, "{}", dh(15));
        // [16, 17) holds the slow clump 20–21 m up: 1 m apart, it masks the ring (documented).
        assert!((dh(16) - 21.0).abs() < 1e-9, "{}", dh(16));
        assert_eq!(surface(&[-1.0, 0.0, 30.0], 0.0), Some(30.0));
        assert_eq!(surface(&[-1.0, 0.0, 30.0], 2.0), Some(0.0));
        assert_eq!(surface(&[-9.0, 0.0, 30.0], 2.0), Some(-9.0));
        assert_eq!(surface(&[], 2.0), None);
        assert_eq!(widest_gap(&[-1.0, 0.0, 3.0]), 3.0);
        assert!(prof.rings.iter().all(|r| r.height_change_m.is_some()));
        // Bad settings are named.
        for (bad, key) in [
            (
                CraterSettings {
                    ring_width_m: 0.0,
                    ..s
                },
                "ring_width_m",
            ),
            (
                CraterSettings {
                    max_radius_m: 0.5,
                    ..s
                },
                "max_radius_m",
            ),
            (
                CraterSettings {
                    slow_speed_ms: -1.0,
                    ..s
                },
                "slow_speed_ms",
            ),
            (
                CraterSettings {
                    axis: [0.0; 3],
                    ..s
                },
                "axis",
            ),
        ] {
            let e = crater_profile(&x, &x0, &c, &bad).unwrap_err();
            assert!(e.to_string().contains(key), "{e}");
        }
        let e = crater_profile(&x, &x0[1..], &c, &s).unwrap_err();
        assert!(e.to_string().contains("initial_position_m"), "{e}");
        // A ring beyond the slab has no particles: no height change there.
        let wide = CraterSettings {
            max_radius_m: 40.0,
            ..s
        };
        let prof = crater_profile(&x, &x0, &c, &wide).unwrap();
        assert_eq!(prof.rings[35].height_change_m, None);
    }
}
