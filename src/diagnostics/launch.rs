//! Where the ejecta came from: the distance of each escaping particle's pre-impact position from
//! the impact axis (the line through the impact point along the cone axis), and the
//! mass-weighted quantiles of that launch distance. Ejecta scaling laws are written in the
//! launch position x over the crater radius (Housen & Holsapple 2011, physics.md §11), and a
//! source region cut short (by boulders, say) shows here first.

use super::{DiagnosticsError, check_len, check_value, dot, norm};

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
    let norm = norm(axis);
    check_value("axis", norm, norm > 0.0, "must be a non-zero vector")?;
    for &q in quantiles {
        check_value("quantile", q, q > 0.0 && q <= 1.0, "must be in (0, 1]")?;
    }
    let e = axis.map(|c| c / norm);
    let mut sites: Vec<(f64, f64)> = Vec::new();
    for i in (0..mass_kg.len()).filter(|&i| escaping[i]) {
        let d = [0, 1, 2].map(|k| initial_position_m[i][k] - impact_point_m[k]);
        for &c in &d {
            check_value("initial_position_m", c, true, "must be finite")?;
        }
        let along = dot(d, e);
        let across2 = (dot(d, d) - along * along).max(0.0);
        sites.push((across2.sqrt(), mass_kg[i]));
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
}
