//! Graded resolution: particles on spherical shells about a refinement centre (the impact
//! point), with a spacing that grows with distance (projectile-resolution.md, option 1):
//!
//! s(r) = min(s_far, s0 · max(1, r / r0)).
//!
//! A uniform lattice cannot resolve a DART-sized projectile anywhere (a coarse Dimorphos
//! particle is ≈ 700 times its mass and 17 times its radius); grading puts s0 at the impact
//! point and reaches the uniform far-field spacing s_far at r = r0 s_far / s0, at a cost of
//! ≈ 2π (r0/s0)³ ln(s_far/s0) extra particles in a half-space.
//!
//! Shell k covers the radii [b_k, b_{k+1}] with b_{k+1} = b_k + s(b_k + s(b_k)/2) and holds
//! N_k = round(V_k / s_k³) points (V_k the shell's volume, s_k its thickness) on a Fibonacci
//! spiral at the mid radius, each standing for V_k / N_k: the cells partition space exactly, so
//! the volumes of the points kept inside the ellipsoid sum to its volume up to the surface
//! discretisation. Each shell's spiral is given its own uniformly random orientation (from the
//! target's seed). Without it the points line up in radial columns: where s ∝ r every shell holds
//! the same N_k, so its spiral repeats the previous one (an azimuthal turn by the spiral's own
//! golden angle only shifts the index by one). The arrangement is irregular at the particle
//! scale, like a glass, and the scenario's relaxation smooths it.
//!
//! Neighbouring shells differ in thickness by a factor 1 + s0/r0 at most, so r0 ≥ 5 s0 (the
//! validated minimum) keeps the mass ratio of neighbouring particles below (6/5)³ ≈ 1.7: SPH
//! needs smooth mass ratios (≲ 2) between neighbours.

use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};

use super::TargetError;
use super::boulders::Cells;
use super::ellipsoid::Ellipsoid;

/// Least r0 / s0: neighbouring shells then differ in thickness by ≤ 20 %, in mass by ≤ 1.73.
pub const MIN_CORE_SPACINGS: f64 = 5.0;

/// `[initial.target.grading]`: where and how finely a target is refined.
#[derive(Clone, Copy, Debug, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct Grading {
    /// Refinement centre (m), in the target's frame: the impact point.
    pub centre_m: [f64; 3],
    /// Spacing s0 at the centre (m), below the far-field spacing.
    pub spacing_m: f64,
    /// Radius r0 of the core of uniform spacing s0 (m), ≥ 5 s0.
    pub core_radius_m: f64,
}

impl Grading {
    /// Checks the values against the far-field spacing `far_spacing_m`.
    pub fn validate(&self, far_spacing_m: f64) -> Result<(), TargetError> {
        let invalid = |value, requirement| {
            Err(TargetError::Invalid {
                key: "grading",
                value,
                requirement,
            })
        };
        if let Some(&c) = self.centre_m.iter().find(|c| !c.is_finite()) {
            return invalid(c, "centre_m must be finite");
        }
        let s0 = self.spacing_m;
        if !(s0.is_finite() && s0 > 0.0 && s0 < far_spacing_m) {
            return invalid(
                s0,
                "spacing_m must be > 0 and below the far-field spacing (V/particle_count)^(1/3)",
            );
        }
        let r0 = self.core_radius_m;
        if !(r0.is_finite() && r0 >= MIN_CORE_SPACINGS * s0) {
            return invalid(
                r0,
                "core_radius_m must be >= 5 spacing_m (smooth mass ratios between neighbours)",
            );
        }
        Ok(())
    }

    /// Spacing s(r) at distance `r_m` from the centre, capped at `far_spacing_m`.
    pub fn spacing_at(&self, r_m: f64, far_spacing_m: f64) -> f64 {
        (self.spacing_m * (r_m / self.core_radius_m).max(1.0)).min(far_spacing_m)
    }
}

/// Points of a graded target: positions and the volume each stands for.
#[derive(Clone, Debug, PartialEq)]
pub struct GradedPoints {
    /// Positions inside the ellipsoid (m).
    pub positions_m: Vec<[f64; 3]>,
    /// Volume of each point's cell (m³).
    pub volumes_m3: Vec<f64>,
}

/// A uniformly distributed rotation matrix from three uniform numbers (the unit quaternion of
/// Shoemake, "Uniform random rotations", Graphics Gems III, 1992).
fn random_rotation(rng: &mut StdRng) -> [[f64; 3]; 3] {
    let tau = 2.0 * std::f64::consts::PI;
    let (u1, u2, u3): (f64, f64, f64) = (rng.random(), rng.random(), rng.random());
    let (a, b) = ((1.0 - u1).sqrt(), u1.sqrt());
    let (w, x, y, z) = (
        a * (tau * u2).sin(),
        a * (tau * u2).cos(),
        b * (tau * u3).sin(),
        b * (tau * u3).cos(),
    );
    [
        [
            1.0 - 2.0 * (y * y + z * z),
            2.0 * (x * y - w * z),
            2.0 * (x * z + w * y),
        ],
        [
            2.0 * (x * y + w * z),
            1.0 - 2.0 * (x * x + z * z),
            2.0 * (y * z - w * x),
        ],
        [
            2.0 * (x * z - w * y),
            2.0 * (y * z + w * x),
            1.0 - 2.0 * (x * x + y * y),
        ],
    ]
}

/// One shell of the fill: radii [inner, outer] (m), its volume (m³) and its point count.
#[derive(Clone, Copy)]
struct Shell {
    inner: f64,
    outer: f64,
    volume: f64,
    n: usize,
}

/// The shells out to `reach` (m).
fn shells(g: &Grading, far_spacing_m: f64, reach: f64) -> impl Iterator<Item = Shell> {
    let next = move |inner: f64| {
        let first = g.spacing_at(inner, far_spacing_m);
        let thickness = g.spacing_at(inner + 0.5 * first, far_spacing_m);
        let outer = inner + thickness;
        let volume = 4.0 / 3.0 * std::f64::consts::PI * (outer.powi(3) - inner.powi(3));
        let n = ((volume / thickness.powi(3)).round() as usize).max(1);
        Shell {
            inner,
            outer,
            volume,
            n,
        }
    };
    std::iter::successors(Some(next(0.0)), move |sh| Some(next(sh.outer)))
        .take_while(move |sh| sh.inner < reach)
}

/// Fills `e` with shells about `g.centre_m`; beyond the grading the spacing is `far_spacing_m`.
/// The shells' orientations come from `seed`.
pub fn fill(
    e: &Ellipsoid,
    far_spacing_m: f64,
    g: &Grading,
    seed: u64,
) -> Result<GradedPoints, TargetError> {
    e.validate()?;
    g.validate(far_spacing_m)?;
    // Every point of the ellipsoid lies within this distance of the centre.
    let reach = e.semi_axes_m.iter().copied().fold(0.0, f64::max)
        + g.centre_m.iter().map(|c| c * c).sum::<f64>().sqrt();
    // Count before placing, so that a spacing far too small for the body is refused before it
    // is allocated (the count includes the points outside the ellipsoid).
    let total: usize = shells(g, far_spacing_m, reach).map(|sh| sh.n).sum();
    if total > u32::MAX as usize / 2 {
        return Err(TargetError::Invalid {
            key: "grading",
            value: g.spacing_m,
            requirement: "too many particles for 32-bit particle indices",
        });
    }
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    let mut out = GradedPoints {
        positions_m: Vec::new(),
        volumes_m3: Vec::new(),
    };
    let mut rng = StdRng::seed_from_u64(seed);
    for Shell {
        inner,
        outer,
        volume,
        n,
    } in shells(g, far_spacing_m, reach)
    {
        let cell = volume / n as f64;
        let r = 0.5 * (inner + outer);
        let rot = random_rotation(&mut rng);
        for j in 0..n {
            let z = 1.0 - (2 * j + 1) as f64 / n as f64;
            let ring = (1.0 - z * z).max(0.0).sqrt();
            let phi = j as f64 * golden;
            let u = [ring * phi.cos(), ring * phi.sin(), z];
            let x: [f64; 3] = std::array::from_fn(|a| {
                g.centre_m[a] + r * (rot[a][0] * u[0] + rot[a][1] * u[1] + rot[a][2] * u[2])
            });
            if e.contains(x) {
                out.positions_m.push(x);
                out.volumes_m3.push(cell);
            }
        }
    }
    Ok(out)
}

/// The points of a graded fill as [`Cells`] for boulder packing: volumes in units of
/// s_far³, and a bucket grid of side s_far for the sphere queries.
pub struct GradedCells<'a> {
    points: &'a GradedPoints,
    unit_spacing_m: f64,
    /// Lower corner of the grid (m).
    lo: [f64; 3],
    dims: [usize; 3],
    /// Points of bucket b: `index[start[b]..start[b + 1]]`, in increasing point order.
    start: Vec<usize>,
    index: Vec<u32>,
}

impl<'a> GradedCells<'a> {
    /// Buckets `points` (filled with the far-field spacing `far_spacing_m`).
    pub fn new(points: &'a GradedPoints, far_spacing_m: f64) -> GradedCells<'a> {
        let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
        for x in &points.positions_m {
            for k in 0..3 {
                lo[k] = lo[k].min(x[k]);
                hi[k] = hi[k].max(x[k]);
            }
        }
        if points.positions_m.is_empty() {
            (lo, hi) = ([0.0; 3], [0.0; 3]);
        }
        let dims = [0, 1, 2].map(|k| ((hi[k] - lo[k]) / far_spacing_m).floor() as usize + 1);
        let mut cells = GradedCells {
            points,
            unit_spacing_m: far_spacing_m,
            lo,
            dims,
            start: Vec::new(),
            index: Vec::new(),
        };
        // Counting sort of the points by bucket (stable: increasing index in each bucket).
        let bucket: Vec<usize> = points
            .positions_m
            .iter()
            .map(|&x| cells.bucket_of(cells.cell_of(x)))
            .collect();
        let mut start = vec![0usize; dims[0] * dims[1] * dims[2] + 1];
        for &b in &bucket {
            start[b + 1] += 1;
        }
        for b in 1..start.len() {
            start[b] += start[b - 1];
        }
        let mut fill = start.clone();
        let mut index = vec![0u32; bucket.len()];
        for (i, &b) in bucket.iter().enumerate() {
            index[fill[b]] = i as u32;
            fill[b] += 1;
        }
        cells.start = start;
        cells.index = index;
        cells
    }

    /// Grid cell of `x`, clamped to the grid.
    fn cell_of(&self, x: [f64; 3]) -> [usize; 3] {
        // `as` saturates negative values (and NaN) to 0.
        [0, 1, 2].map(|k| {
            (((x[k] - self.lo[k]) / self.unit_spacing_m).floor() as usize).min(self.dims[k] - 1)
        })
    }

    fn bucket_of(&self, c: [usize; 3]) -> usize {
        (c[2] * self.dims[1] + c[1]) * self.dims[0] + c[0]
    }
}

impl Cells for GradedCells<'_> {
    fn particle_count(&self) -> usize {
        self.points.positions_m.len()
    }
    fn unit_spacing_m(&self) -> f64 {
        self.unit_spacing_m
    }
    fn weight(&self, i: usize) -> f64 {
        self.points.volumes_m3[i] / self.unit_spacing_m.powi(3)
    }
    fn points_in_sphere(&self, centre_m: [f64; 3], radius_m: f64) -> Vec<usize> {
        let lo = self.cell_of(centre_m.map(|c| c - radius_m));
        let hi = self.cell_of(centre_m.map(|c| c + radius_m));
        let r2 = radius_m * radius_m;
        let mut out = Vec::new();
        for k in lo[2]..=hi[2] {
            for j in lo[1]..=hi[1] {
                for i in lo[0]..=hi[0] {
                    let b = self.bucket_of([i, j, k]);
                    for &p in &self.index[self.start[b]..self.start[b + 1]] {
                        let x = self.points.positions_m[p as usize];
                        let d2: f64 = (0..3).map(|a| (x[a] - centre_m[a]).powi(2)).sum();
                        if d2 <= r2 {
                            out.push(p as usize);
                        }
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

    fn setup() -> (Ellipsoid, f64, Grading) {
        let e = Ellipsoid {
            semi_axes_m: [20.0, 18.0, 12.0],
        };
        let g = Grading {
            centre_m: [0.0, 0.0, 12.0],
            spacing_m: 0.5,
            core_radius_m: 3.0,
        };
        (e, 2.0, g)
    }

    fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
        (0..3).map(|k| (a[k] - b[k]).powi(2)).sum::<f64>().sqrt()
    }

    #[test]
    fn sphere_queries_match_brute_force_and_weights_are_volumes() {
        let (e, far, g) = setup();
        let p = fill(&e, far, &g, 2).unwrap();
        let cells = GradedCells::new(&p, far);
        assert_eq!(cells.particle_count(), p.positions_m.len());
        let total: f64 = (0..cells.particle_count()).map(|i| cells.weight(i)).sum();
        let v: f64 = p.volumes_m3.iter().sum();
        assert!((total * far.powi(3) / v - 1.0).abs() < 1e-12);
        // In the fine zone, across it, far from it, and reaching outside the body.
        for (c, r) in [
            ([0.0, 0.0, 11.0], 1.3),
            ([1.0, -2.0, 8.0], 4.5),
            ([-12.0, 5.0, -3.0], 3.0),
            ([19.0, 0.0, 0.0], 5.0),
        ] {
            let mut got = cells.points_in_sphere(c, r);
            got.sort_unstable();
            let want: Vec<usize> = (0..p.positions_m.len())
                .filter(|&i| dist(p.positions_m[i], c) <= r)
                .collect();
            assert!(!want.is_empty());
            assert_eq!(got, want, "sphere at {c:?}, r = {r}");
        }
    }

    #[test]
    fn volumes_sum_to_the_ellipsoid_and_the_spacing_follows_the_grading() {
        let (e, far, g) = setup();
        let p = fill(&e, far, &g, 1).unwrap();
        let v: f64 = p.volumes_m3.iter().sum();
        let rel = (v / e.volume_m3() - 1.0).abs();
        assert!(rel < 1e-2, "volume off by {rel}");
        assert!(p.positions_m.iter().all(|&x| e.contains(x)));
        // Nearest-neighbour distance against s(r), median per radial band (brute force).
        let n = p.positions_m.len();
        let mut bands: Vec<Vec<f64>> = vec![Vec::new(); 4];
        for i in 0..n {
            let r = dist(p.positions_m[i], g.centre_m);
            let band = match r {
                r if r < 3.0 => 0,
                r if (4.5..6.0).contains(&r) => 1,
                r if (7.0..9.0).contains(&r) => 2,
                r if r > 14.0 => 3,
                _ => continue,
            };
            let nearest = (0..n)
                .filter(|&j| j != i)
                .map(|j| dist(p.positions_m[i], p.positions_m[j]))
                .fold(f64::INFINITY, f64::min);
            bands[band].push(nearest / g.spacing_at(r, far));
        }
        for (b, mut ratios) in bands.into_iter().enumerate() {
            assert!(ratios.len() > 20, "band {b}: {} points", ratios.len());
            ratios.sort_by(f64::total_cmp);
            let median = ratios[ratios.len() / 2];
            // Quasi-uniform points on a sphere sit ≈ 0.8–1 spacings from their nearest one.
            assert!((0.6..1.1).contains(&median), "band {b}: median {median}");
        }
        // The cell volume follows s³, and adjacent particles (within 1.5 s) differ in mass by < 2.
        for i in (0..n).step_by(7) {
            let r = dist(p.positions_m[i], g.centre_m);
            let s = g.spacing_at(r, far);
            assert!((p.volumes_m3[i] / s.powi(3) - 1.0).abs() < 0.35, "{r}");
            for j in 0..n {
                if dist(p.positions_m[i], p.positions_m[j]) < 1.5 * s {
                    let q = p.volumes_m3[i] / p.volumes_m3[j];
                    assert!((0.5..2.0).contains(&q), "mass ratio {q} at r = {r}");
                }
            }
        }
        // Deterministic for a seed; another seed turns the shells.
        assert_eq!(fill(&e, far, &g, 1).unwrap(), p);
        assert_ne!(fill(&e, far, &g, 2).unwrap().positions_m, p.positions_m);
    }

    #[test]
    fn shells_do_not_line_up_in_radial_columns() {
        // In the graded zone every shell holds the same number of points; if their spirals were
        // aligned, each point would have one on the next shell almost straight behind it.
        let (e, far, g) = setup();
        let p = fill(&e, far, &g, 1).unwrap();
        let polar = |x: [f64; 3]| {
            let r = dist(x, g.centre_m);
            let u: [f64; 3] = std::array::from_fn(|k| (x[k] - g.centre_m[k]) / r);
            (r, u)
        };
        let pts: Vec<(f64, [f64; 3])> = p.positions_m.iter().map(|&x| polar(x)).collect();
        let mut offsets = Vec::new();
        for &(r, u) in pts.iter().filter(|(r, _)| (4.0..8.0).contains(r)) {
            let s = g.spacing_at(r, far);
            // Tangential offset (in spacings) to the nearest point on the next shell outwards.
            let offset = pts
                .iter()
                .filter(|(q, _)| (r + 0.5 * s..r + 1.5 * s).contains(q))
                .map(|(_, v)| {
                    let c = (u[0] * v[0] + u[1] * v[1] + u[2] * v[2]).clamp(-1.0, 1.0);
                    r * c.acos() / s
                })
                .fold(f64::INFINITY, f64::min);
            offsets.push(offset);
        }
        assert!(offsets.len() > 100, "{} points", offsets.len());
        offsets.sort_by(f64::total_cmp);
        let median = offsets[offsets.len() / 2];
        eprintln!("median tangential offset {median:.3} spacings");
        // Random relative orientations give ≈ 0.3–0.4 spacings; aligned spirals ≈ 0.05.
        assert!(median > 0.2, "median tangential offset {median} spacings");
    }

    #[test]
    fn bad_gradings_name_the_key() {
        let (e, far, g) = setup();
        for bad in [
            Grading {
                spacing_m: far,
                ..g
            },
            Grading {
                spacing_m: -1.0,
                ..g
            },
            Grading {
                core_radius_m: 2.0,
                ..g
            },
            Grading {
                centre_m: [0.0, f64::NAN, 0.0],
                ..g
            },
            // ≈ 2 · 10¹² points in the core: refused by the count, before any is placed.
            Grading {
                spacing_m: 1e-3,
                core_radius_m: 10.0,
                ..g
            },
        ] {
            assert!(matches!(
                fill(&e, far, &bad, 1),
                Err(TargetError::Invalid { key: "grading", .. })
            ));
        }
    }
}
