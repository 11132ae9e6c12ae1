//! Where the ejecta came from: the distance of each escaping particle's pre-impact position from
//! the impact axis (the line through the impact point along the cone axis), the mass-weighted
//! quantiles of that launch distance, and per ring of launch distance the direction and speed
//! the ejecta leave with. Ejecta scaling laws are written in the launch position x over the
//! crater radius (Housen & Holsapple 2011, physics.md §11), and a source region cut short (by
//! boulders, say) shows here first. The angle per ring separates a narrow cone that comes from
//! steep launch everywhere from one that comes from where the ejecta were launched. The
//! asymptotic momentum per ring says where β − 1 comes from, and so which part of the source a
//! change of the target (boulders near the site, say) took away.

use super::beta::asymptotic_momentum;
use super::cone::{SpeedBand, angle_from_axis, weighted_median};
use super::{DiagnosticsError, axial, check_len, check_value, norm, unit};

/// Mass-weighted quantiles of the launch distance of the escaping material.
#[derive(Clone, Debug, PartialEq)]
pub struct LaunchSites {
    /// The quantiles asked for, each in (0, 1].
    pub quantiles: Vec<f64>,
    /// For each quantile q, the smallest distance r (m) such that the escaping mass launched
    /// within r of the impact axis is at least q of the total.
    pub distance_m: Vec<f64>,
    /// The escaping mass these refer to (kg).
    pub mass_kg: f64,
}

/// The launch-distance quantiles of the particles flagged `escaping`, from their pre-impact
/// positions `initial_position_m`. `axis` need not be normalised. `None` when nothing escapes.
pub fn launch_sites(
    initial_position_m: &[[f64; 3]],
    mass_kg: &[f64],
    escaping: &[bool],
    impact_point_m: [f64; 3],
    axis: [f64; 3],
    quantiles: &[f64],
) -> Result<Option<LaunchSites>, DiagnosticsError> {
    check_len(
        "initial_position_m",
        mass_kg.len(),
        initial_position_m.len(),
    )?;
    check_len("escaping", mass_kg.len(), escaping.len())?;
    for &c in impact_point_m.iter() {
        check_value("impact_point_m", c, true, "must be finite")?;
    }
    let e = unit("axis", axis)?;
    for &q in quantiles {
        check_value("quantile", q, q > 0.0 && q <= 1.0, "must be in (0, 1]")?;
    }
    let mut sites: Vec<(f64, f64)> = Vec::new();
    for i in (0..mass_kg.len()).filter(|&i| escaping[i]) {
        let (_, r) = axial(
            "initial_position_m",
            initial_position_m[i],
            impact_point_m,
            e,
        )?;
        sites.push((r, mass_kg[i]));
    }
    if sites.is_empty() {
        return Ok(None);
    }
    // Sorted by distance, ties by mass, so the result does not depend on the particle order.
    sites.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
    let total: f64 = sites.iter().map(|s| s.1).sum();
    let distance_m = quantiles
        .iter()
        .map(|&q| {
            let mut acc = 0.0;
            for &(r, m) in &sites {
                acc += m;
                if acc >= q * total * (1.0 - 1e-12) {
                    return r;
                }
            }
            sites[sites.len() - 1].0
        })
        .collect();
    Ok(Some(LaunchSites {
        quantiles: quantiles.to_vec(),
        distance_m,
        mass_kg: total,
    }))
}

/// The escaping material of one speed band launched from one ring of launch distance.
#[derive(Clone, Debug, PartialEq)]
pub struct LaunchRing {
    /// The speed band, on |v − v_cm|.
    pub band: SpeedBand,
    /// Inner and outer launch distance of the ring (m): inner < r ≤ outer, the innermost ring
    /// closed at its inner edge too (so that quantiles of [`launch_sites`] make rings of the
    /// mass between them).
    pub ring_m: [f64; 2],
    /// Number of escaping particles in the band launched from the ring.
    pub particles: usize,
    /// Their mass (kg).
    pub mass_kg: f64,
    /// Mass-weighted median angle (degrees) of v − v_cm from the cone axis: the ejection angle
    /// from the vertical of a head-on impact, about half the cone's opening angle. `None` for
    /// an empty cell.
    pub angle_from_axis_p50_deg: Option<f64>,
    /// Mass-weighted median of |v − v_cm| (m/s); `None` for an empty cell.
    pub speed_p50_ms: Option<f64>,
    /// Their asymptotic momentum Σ m v_∞ v̂ (kg m/s), the cell's part of the ejecta momentum
    /// p_ej of β method A (`beta.rs`).
    pub momentum_kgms: [f64; 3],
}

/// Direction, speed and asymptotic momentum of the escaping material per speed band and per
/// ring of launch distance (from the pre-impact positions `initial_position_m`, as in
/// [`launch_sites`]). `ring_edges_m` are increasing distances ≥ 0, at least two; material
/// launched outside them is left out. Cells are listed band by band, rings inwards out.
#[allow(clippy::too_many_arguments)]
pub fn launch_rings(
    initial_position_m: &[[f64; 3]],
    relative_velocity_ms: &[[f64; 3]],
    asymptotic_speed_ms: &[f64],
    mass_kg: &[f64],
    escaping: &[bool],
    impact_point_m: [f64; 3],
    axis: [f64; 3],
    ring_edges_m: &[f64],
    bands: &[SpeedBand],
) -> Result<Vec<LaunchRing>, DiagnosticsError> {
    let n = mass_kg.len();
    check_len("initial_position_m", n, initial_position_m.len())?;
    check_len("relative_velocity_ms", n, relative_velocity_ms.len())?;
    check_len("asymptotic_speed_ms", n, asymptotic_speed_ms.len())?;
    check_len("escaping", n, escaping.len())?;
    for &c in impact_point_m.iter() {
        check_value("impact_point_m", c, true, "must be finite")?;
    }
    let e = unit("axis", axis)?;
    if ring_edges_m.len() < 2 {
        return Err(DiagnosticsError::Empty(
            "launch rings need at least two edges",
        ));
    }
    check_value(
        "ring edge (m)",
        ring_edges_m[0],
        ring_edges_m[0] >= 0.0,
        "must be >= 0",
    )?;
    for w in ring_edges_m.windows(2) {
        check_value(
            "ring edge (m)",
            w[1],
            w[1] > w[0],
            "must exceed the edge before it",
        )?;
    }
    for band in bands {
        band.check()?;
    }
    // The escaping particles launched from each ring, found once for all bands.
    let mut members = vec![Vec::new(); ring_edges_m.len() - 1];
    for i in (0..n).filter(|&i| escaping[i]) {
        let (_, r) = axial(
            "initial_position_m",
            initial_position_m[i],
            impact_point_m,
            e,
        )?;
        let ring = ring_edges_m
            .windows(2)
            .enumerate()
            .find_map(|(k, w)| ((r > w[0] || (k == 0 && r == w[0])) && r <= w[1]).then_some(k));
        if let Some(k) = ring {
            members[k].push(i);
        }
    }
    let mut out = Vec::with_capacity(bands.len() * members.len());
    for &band in bands {
        for (w, ring) in ring_edges_m.windows(2).zip(&members) {
            let (mut angle, mut speed, mut momentum_kgms) = (Vec::new(), Vec::new(), [0.0; 3]);
            for &i in ring {
                let v = relative_velocity_ms[i];
                let sp = norm(v);
                if band.contains(sp) {
                    angle.push((angle_from_axis(v, e).to_degrees(), mass_kg[i]));
                    speed.push((sp, mass_kg[i]));
                    let p = asymptotic_momentum(mass_kg[i], v, asymptotic_speed_ms[i]);
                    for k in 0..3 {
                        momentum_kgms[k] += p[k];
                    }
                }
            }
            out.push(LaunchRing {
                band,
                ring_m: [w[0], w[1]],
                particles: angle.len(),
                // fold from +0.0: an empty f64 `sum` is −0.0.
                mass_kg: speed.iter().fold(0.0, |acc, s| acc + s.1),
                angle_from_axis_p50_deg: weighted_median(angle),
                speed_p50_ms: weighted_median(speed),
                momentum_kgms,
            });
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_by_hand() {
        // Axis +z through (0, 0, 10): distances 1, 2, 3, 4 m (one below the point, which only
        // the across-axis part counts), masses 1, 1, 2, 4 kg; one bound particle at 0 m.
        let x0 = [
            [1.0, 0.0, 10.0],
            [0.0, -2.0, 7.0],
            [3.0, 0.0, 10.0],
            [0.0, 4.0, 10.0],
            [0.0, 0.0, 10.0],
        ];
        let m = [1.0, 1.0, 2.0, 4.0, 100.0];
        let esc = [true, true, true, true, false];
        let s = launch_sites(
            &x0,
            &m,
            &esc,
            [0.0, 0.0, 10.0],
            [0.0, 0.0, 2.0],
            &[0.1, 0.25, 0.5, 0.9, 1.0],
        )
        .unwrap()
        .unwrap();
        assert_eq!(s.mass_kg, 8.0);
        // Cumulative mass 1, 2, 4, 8 of 8: 0.125, 0.25, 0.5, 1.
        assert_eq!(s.distance_m, [1.0, 2.0, 3.0, 4.0, 4.0]);
        // Nothing escapes: no answer; bad input is named.
        assert_eq!(
            launch_sites(&x0, &m, &[false; 5], [0.0; 3], [0.0, 0.0, 1.0], &[0.5]),
            Ok(None)
        );
        let e = launch_sites(&x0, &m, &esc, [0.0; 3], [0.0; 3], &[0.5]).unwrap_err();
        assert!(e.to_string().contains("axis"), "{e}");
        let e = launch_sites(&x0, &m, &esc, [0.0; 3], [0.0, 0.0, 1.0], &[1.5]).unwrap_err();
        assert!(e.to_string().contains("quantile"), "{e}");
        let e = launch_sites(&x0[..4], &m, &esc, [0.0; 3], [0.0, 0.0, 1.0], &[0.5]).unwrap_err();
        assert!(e.to_string().contains("initial_position_m"), "{e}");
    }

    #[test]
    fn ring_angles_and_speeds_by_hand() {
        // Axis −x (a head-on impact along +x) through (5, 0, 0). Inner ring (r ≤ 2 m): 30° from
        // the axis at 0.5 m/s (masses 1 and 3 at azimuths 0° and 90°) and 60° at 2 m/s (mass 1);
        // outer ring (2–6 m): 45° at 0.5 m/s (mass 2). One more ejectum at 8 m (outside the
        // rings) and a bound particle in the inner ring, both left out.
        let at = |t_deg: f64, phi_deg: f64, speed: f64| {
            let (t, f) = (t_deg.to_radians(), phi_deg.to_radians());
            [
                -t.cos() * speed,
                t.sin() * f.cos() * speed,
                t.sin() * f.sin() * speed,
            ]
        };
        let x0 = [
            [5.0, 1.0, 0.0],
            [5.0, 0.0, -1.5],
            [4.0, 0.5, 0.5],
            [5.0, 0.0, 4.0],
            [5.0, 8.0, 0.0],
            [5.0, 0.0, 0.0],
        ];
        let v = [
            at(30.0, 0.0, 0.5),
            at(30.0, 90.0, 0.5),
            at(60.0, 200.0, 2.0),
            at(45.0, 10.0, 0.5),
            at(10.0, 0.0, 0.5),
            at(30.0, 0.0, 0.5),
        ];
        let m = [1.0, 3.0, 1.0, 2.0, 5.0, 100.0];
        let esc = [true, true, true, true, true, false];
        let vinf = [0.3, 0.4, 1.5, 0.2, 0.1, 0.0];
        let bands = [
            SpeedBand {
                lo_ms: 0.0,
                hi_ms: 1.0,
            },
            SpeedBand {
                lo_ms: 1.0,
                hi_ms: f64::INFINITY,
            },
        ];
        let point = [5.0, 0.0, 0.0];
        let axis = [-2.0, 0.0, 0.0];
        // The call with the positions, masses, flags and impact point above.
        let rings = |v: &[[f64; 3]], vinf: &[f64], axis, edges: &[f64], bands: &[SpeedBand]| {
            launch_rings(&x0, v, vinf, &m, &esc, point, axis, edges, bands)
        };
        let cells = rings(&v, &vinf, axis, &[0.0, 2.0, 6.0], &bands).unwrap();
        assert_eq!(cells.len(), 4);
        let close = |a: Option<f64>, b: f64| (a.unwrap() - b).abs() < 1e-9;
        // Band 0–1 m/s: inner ring 4 kg at 30°, outer ring 2 kg at 45°.
        assert_eq!((cells[0].particles, cells[0].mass_kg), (2, 4.0));
        assert!(close(cells[0].angle_from_axis_p50_deg, 30.0));
        assert!(close(cells[0].speed_p50_ms, 0.5));
        assert_eq!(cells[0].ring_m, [0.0, 2.0]);
        // Its asymptotic momentum, m v_∞ along each direction: 1 × 0.3 kg m/s at azimuth 0°
        // and 3 × 0.4 at 90°, both 30° from −x.
        let (c30, s30) = (30f64.to_radians().cos(), 0.5);
        let want = [-1.5 * c30, 0.3 * s30, 1.2 * s30];
        for (got, want) in cells[0].momentum_kgms.iter().zip(want) {
            assert!((got - want).abs() < 1e-12, "{got} against {want}");
        }
        assert_eq!(cells[3].momentum_kgms, [0.0; 3]);
        assert_eq!((cells[1].particles, cells[1].mass_kg), (1, 2.0));
        assert!(close(cells[1].angle_from_axis_p50_deg, 45.0));
        // Band > 1 m/s: the 60° ejectum inside, nothing outside.
        assert!(close(cells[2].angle_from_axis_p50_deg, 60.0));
        assert!(close(cells[2].speed_p50_ms, 2.0));
        assert_eq!((cells[3].particles, cells[3].mass_kg), (0, 0.0));
        assert_eq!(cells[3].angle_from_axis_p50_deg, None);
        // Outer edges are closed, and so is the innermost inner one: the 4 m ejectum is in
        // (2, 4] and in [4, 5], not in (4, 5].
        let ring = |edges: &[f64]| {
            let cells = rings(&v, &vinf, axis, edges, &bands[..1]);
            cells.unwrap().iter().map(|c| c.mass_kg).collect::<Vec<_>>()
        };
        assert_eq!(ring(&[2.0, 4.0]), [2.0]);
        assert_eq!(ring(&[4.0, 5.0]), [2.0]);
        assert_eq!(ring(&[3.0, 4.0, 5.0]), [2.0, 0.0]);
        // Bad input is named.
        for (edges, key) in [
            (&[1.0][..], "two edges"),
            (&[-1.0, 2.0][..], "ring edge"),
            (&[0.0, 2.0, 2.0][..], "ring edge"),
        ] {
            let e = rings(&v, &vinf, axis, edges, &bands).unwrap_err();
            assert!(e.to_string().contains(key), "{e}");
        }
        let e = rings(&v[..5], &vinf, axis, &[0.0, 2.0], &bands).unwrap_err();
        assert!(e.to_string().contains("relative_velocity_ms"), "{e}");
        let e = rings(&v, &vinf[..5], axis, &[0.0, 2.0], &bands);
        assert!(e.unwrap_err().to_string().contains("asymptotic_speed_ms"));
        let e = rings(&v, &vinf, [0.0; 3], &[0.0, 2.0], &bands).unwrap_err();
        assert!(e.to_string().contains("axis"), "{e}");
    }
}
