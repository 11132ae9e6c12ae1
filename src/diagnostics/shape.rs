//! Shape of the bound body from its mass distribution (physics.md §10): the principal values of
//! the mass-weighted second-moment tensor S = Σ m (x − x_cm)(x − x_cm)ᵀ / M. For a homogeneous
//! ellipsoid of semi-axes a ≥ b ≥ c they are a²/5, b²/5, c²/5, so the equivalent semi-axes are
//! √(5λ) and the axis ratios a/b = √(λ₁/λ₂), b/c = √(λ₂/λ₃). (The inertia tensor has the same
//! eigenvectors; its principal moments are sums of pairs of these λ.)

use nalgebra::{Matrix3, SymmetricEigen};

use super::{DiagnosticsError, check_len};

/// Equivalent ellipsoid of a set of particles.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Shape {
    /// Semi-axes of the homogeneous ellipsoid with the same second moments, a ≥ b ≥ c (m).
    pub semi_axes_m: [f64; 3],
    /// a/b.
    pub axis_ratio_ab: f64,
    /// b/c.
    pub axis_ratio_bc: f64,
}

/// Shape of the `selected` particles (usually the bound ones).
pub fn shape(
    position_m: &[[f64; 3]],
    mass_kg: &[f64],
    selected: &[bool],
) -> Result<Shape, DiagnosticsError> {
    check_len("position_m", mass_kg.len(), position_m.len())?;
    check_len("selected", mass_kg.len(), selected.len())?;
    let idx: Vec<usize> = (0..mass_kg.len()).filter(|&i| selected[i]).collect();
    let m: f64 = idx.iter().map(|&i| mass_kg[i]).sum();
    if idx.len() < 4 || m <= 0.0 {
        return Err(DiagnosticsError::Empty(
            "the shape needs at least 4 selected particles with positive mass",
        ));
    }
    let mut c = [0.0; 3];
    for &i in &idx {
        for k in 0..3 {
            c[k] += mass_kg[i] * position_m[i][k] / m;
        }
    }
    let mut s = Matrix3::<f64>::zeros();
    for &i in &idx {
        let d = [0, 1, 2].map(|k| position_m[i][k] - c[k]);
        for a in 0..3 {
            for b in 0..3 {
                s[(a, b)] += mass_kg[i] * d[a] * d[b] / m;
            }
        }
    }
    let mut lambda: Vec<f64> = SymmetricEigen::new(s).eigenvalues.iter().copied().collect();
    lambda.sort_by(|a, b| b.total_cmp(a));
    if lambda[2] <= 0.0 {
        return Err(DiagnosticsError::Empty(
            "the selected particles are coplanar: no axis ratio b/c",
        ));
    }
    let semi = [0, 1, 2].map(|k| (5.0 * lambda[k]).sqrt());
    Ok(Shape {
        semi_axes_m: semi,
        axis_ratio_ab: semi[0] / semi[1],
        axis_ratio_bc: semi[1] / semi[2],
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A rotated lattice ellipsoid of semi-axes 88.5, 87, 58 m (Dimorphos' extents halved).
    #[test]
    fn lattice_ellipsoid_gives_its_axes() {
        let (a, b, c) = (88.5, 87.0, 58.0);
        let h = 2.0;
        let (ca, sa) = (0.4f64.cos(), 0.4f64.sin());
        let mut x = Vec::new();
        let n = (a / h) as i32 + 1;
        for i in -n..=n {
            for j in -n..=n {
                for k in -n..=n {
                    let p = [f64::from(i) * h, f64::from(j) * h, f64::from(k) * h];
                    if (p[0] / a).powi(2) + (p[1] / b).powi(2) + (p[2] / c).powi(2) <= 1.0 {
                        // Rotate about z so the axes are not the coordinate axes.
                        x.push([ca * p[0] - sa * p[1], sa * p[0] + ca * p[1], p[2] + 10.0]);
                    }
                }
            }
        }
        let m = vec![2.0; x.len()];
        let sel = vec![true; x.len()];
        let s = shape(&x, &m, &sel).unwrap();
        for (got, want) in s.semi_axes_m.iter().zip([a, b, c]) {
            assert!((got - want).abs() / want < 5e-3, "{got} vs {want}");
        }
        assert!(
            (s.axis_ratio_ab - a / b).abs() < 2e-3,
            "{}",
            s.axis_ratio_ab
        );
        assert!((s.axis_ratio_bc - b / c).abs() < 5e-3);
        assert!(shape(&x[..3], &m[..3], &sel[..3]).is_err());
    }
}
