//! A triaxial ellipsoid filled with particles on a cubic lattice.
//!
//! The lattice spacing follows from the requested particle count, s = (V/N)^{1/3}, so that the
//! lattice points inside the ellipsoid number ≈ N; every particle stands for a cube of volume
//! s³, which makes the discrete volume N_in s³ equal the analytic volume up to the surface
//! discretisation error. Points sit at integer multiples of s (the centre is a lattice point), so
//! the particle set is symmetric under reflections through the principal planes.

use super::TargetError;

/// An ellipsoid centred on the origin with its semi-axes along x, y, z.
#[derive(Clone, Copy, Debug, PartialEq, serde::Deserialize, serde::Serialize)]
pub struct Ellipsoid {
    /// Semi-axes (m).
    pub semi_axes_m: [f64; 3],
}

impl Ellipsoid {
    /// Checks that the semi-axes are positive and finite.
    pub fn validate(&self) -> Result<(), TargetError> {
        for a in self.semi_axes_m {
            if !(a.is_finite() && a > 0.0) {
                return Err(TargetError::Invalid {
                    key: "semi_axes_m",
                    value: a,
                    requirement: "every semi-axis must be > 0",
                });
            }
        }
        Ok(())
    }

    /// Analytic volume 4π abc/3 (m³).
    pub fn volume_m3(&self) -> f64 {
        let [a, b, c] = self.semi_axes_m;
        4.0 / 3.0 * std::f64::consts::PI * a * b * c
    }

    /// Whether `x` lies inside or on the surface.
    pub fn contains(&self, x: [f64; 3]) -> bool {
        let [a, b, c] = self.semi_axes_m;
        (x[0] / a).powi(2) + (x[1] / b).powi(2) + (x[2] / c).powi(2) <= 1.0
    }
}

/// Lattice points of an ellipsoid, with a dense index grid for lookups by lattice cell.
#[derive(Clone, Debug, PartialEq)]
pub struct Lattice {
    /// Lattice spacing s (m).
    pub spacing_m: f64,
    /// Positions of the points inside the ellipsoid (m), in x-fastest-last order (k, j, i loops).
    pub positions_m: Vec<[f64; 3]>,
    /// Half-extent of the index grid: indices run over −n..=n per axis.
    half_extent: [i64; 3],
    /// Particle index of every grid cell, `u32::MAX` outside the ellipsoid.
    grid: Vec<u32>,
}

impl Lattice {
    /// Spacing s = (V/N)^{1/3} of the lattice that fills `e` with about `particle_count` points.
    pub fn spacing_for(e: &Ellipsoid, particle_count: usize) -> Result<f64, TargetError> {
        e.validate()?;
        if particle_count < 8 {
            return Err(TargetError::Invalid {
                key: "particle_count",
                value: particle_count as f64,
                requirement: "must be >= 8",
            });
        }
        Ok((e.volume_m3() / particle_count as f64).cbrt())
    }

    /// Fills `e` with about `particle_count` lattice points.
    pub fn fill(e: &Ellipsoid, particle_count: usize) -> Result<Lattice, TargetError> {
        let s = Self::spacing_for(e, particle_count)?;
        let half_extent = e.semi_axes_m.map(|a| (a / s).floor() as i64);
        let dims = half_extent.map(|n| (2 * n + 1) as usize);
        let cells = dims[0] * dims[1] * dims[2];
        if cells > u32::MAX as usize / 2 {
            return Err(TargetError::Invalid {
                key: "particle_count",
                value: particle_count as f64,
                requirement: "too many lattice cells for 32-bit particle indices",
            });
        }
        let mut grid = vec![u32::MAX; cells];
        let mut positions_m = Vec::with_capacity(particle_count + particle_count / 8);
        let [nx, ny, nz] = half_extent;
        for k in -nz..=nz {
            for j in -ny..=ny {
                for i in -nx..=nx {
                    let x = [i as f64 * s, j as f64 * s, k as f64 * s];
                    if e.contains(x) {
                        let cell = ((k + nz) as usize * dims[1] + (j + ny) as usize) * dims[0]
                            + (i + nx) as usize;
                        grid[cell] = positions_m.len() as u32;
                        positions_m.push(x);
                    }
                }
            }
        }
        Ok(Lattice {
            spacing_m: s,
            positions_m,
            half_extent,
            grid,
        })
    }

    /// Number of lattice points.
    pub fn len(&self) -> usize {
        self.positions_m.len()
    }

    /// True when the lattice has no points.
    pub fn is_empty(&self) -> bool {
        self.positions_m.is_empty()
    }

    /// Indices of the lattice points inside the sphere of `centre_m` and `radius_m`.
    pub fn points_in_sphere(&self, centre_m: [f64; 3], radius_m: f64) -> Vec<usize> {
        let s = self.spacing_m;
        let n = self.half_extent;
        let dims = n.map(|h| 2 * h + 1);
        let lo = [0, 1, 2].map(|k| (((centre_m[k] - radius_m) / s).ceil() as i64).max(-n[k]));
        let hi = [0, 1, 2].map(|k| (((centre_m[k] + radius_m) / s).floor() as i64).min(n[k]));
        let r2 = radius_m * radius_m;
        let mut out = Vec::new();
        for k in lo[2]..=hi[2] {
            for j in lo[1]..=hi[1] {
                for i in lo[0]..=hi[0] {
                    let d = [
                        i as f64 * s - centre_m[0],
                        j as f64 * s - centre_m[1],
                        k as f64 * s - centre_m[2],
                    ];
                    if d[0] * d[0] + d[1] * d[1] + d[2] * d[2] > r2 {
                        continue;
                    }
                    let cell = ((k + n[2]) * dims[1] + (j + n[1])) * dims[0] + (i + n[0]);
                    let p = self.grid[cell as usize];
                    if p != u32::MAX {
                        out.push(p as usize);
                    }
                }
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lattice_volume_matches_the_analytic_ellipsoid() {
        // Dimorphos' extents 177 × 174 × 116 m (Daly et al. 2023) as semi-axes.
        let e = Ellipsoid {
            semi_axes_m: [88.5, 87.0, 58.0],
        };
        assert!((e.volume_m3() - 1.8706e6).abs() < 1e2);
        for n in [20_000, 200_000] {
            let l = Lattice::fill(&e, n).unwrap();
            let v = l.len() as f64 * l.spacing_m.powi(3);
            let rel = (v - e.volume_m3()).abs() / e.volume_m3();
            // Surface error ~ (surface × s/2 random) / V: well under 1 % at these counts.
            assert!(rel < 5e-3, "N = {n}: volume off by {rel}");
            assert!((l.len() as f64 / n as f64 - 1.0).abs() < 5e-3);
            assert!(l.positions_m.iter().all(|&x| e.contains(x)));
        }
        assert!(Lattice::fill(&e, 3).is_err());
        assert!(
            Lattice::fill(
                &Ellipsoid {
                    semi_axes_m: [1.0, -1.0, 1.0]
                },
                100
            )
            .is_err()
        );
    }

    #[test]
    fn sphere_lookup_finds_exactly_the_points_inside() {
        let e = Ellipsoid {
            semi_axes_m: [10.0, 8.0, 6.0],
        };
        let l = Lattice::fill(&e, 5000).unwrap();
        let (c, r) = ([7.3, -1.1, 2.0], 3.1);
        let mut got = l.points_in_sphere(c, r);
        got.sort_unstable();
        let want: Vec<usize> = (0..l.len())
            .filter(|&i| {
                let x = l.positions_m[i];
                (0..3).map(|k| (x[k] - c[k]).powi(2)).sum::<f64>() <= r * r
            })
            .collect();
        assert!(!want.is_empty());
        assert_eq!(got, want);
    }
}
