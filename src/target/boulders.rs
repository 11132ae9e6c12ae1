//! Boulders: spheres drawn from a truncated power-law size-frequency distribution and packed
//! into the target by seeded random sequential addition, largest first (physics.md §9).
//!
//! Cumulative SFD N(>D) ∝ D^{−q} on [D_min, D_max] (Pajola et al. 2023/2024; q and the range
//! come from the caller), sampled by inversion: D = D_min [1 − u (1 − (D_min/D_max)^q)]^{−1/q}.
//!
//! The volume fraction is counted on the particles ([`Cells`]): a boulder owns the particles
//! inside its sphere, and the achieved fraction is (volume of owned particles)/(volume of all),
//! the exact fraction of the discretised target. On the uniform lattice every particle stands
//! for the same volume, so that is the fraction of particles; on a graded target
//! (`super::graded`) the particles' volumes differ and are summed. Boulder centres are uniform
//! inside the ellipsoid, so a boulder near the surface is truncated by it (as on the real,
//! topography-trimmed body).
//!
//! Placement: diameters are drawn until their nominal volume reaches the requested fraction of
//! the target volume, sorted largest first and placed one by one at random non-overlapping
//! positions (`max_attempts` tries each; a boulder that finds no room is dropped and counted).
//! Truncation at the surface leaves the fraction short, so further boulders are then drawn and
//! placed in draw order until the fraction is reached. A boulder that would overshoot the
//! target by more than the shortfall it fills is skipped, and placement stops once the
//! shortfall is under half a D_min boulder, so the achieved fraction is within that of the
//! request. If 100 boulders in a row find no room, the fraction cannot be reached: an error.

use std::collections::HashMap;

use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};

use super::ellipsoid::{Ellipsoid, Lattice};
use super::{BoulderFreeZone, TargetError};

/// The particles boulders are packed into: each stands for a volume, counted in units of the
/// cube of a unit spacing s (the coarsest spacing of the target).
pub trait Cells {
    /// Number of particles.
    fn particle_count(&self) -> usize;
    /// The unit spacing s (m).
    fn unit_spacing_m(&self) -> f64;
    /// Volume of particle `i` in units of s³ (1 on a uniform lattice of spacing s).
    fn weight(&self, i: usize) -> f64;
    /// Indices of the particles within `radius_m` of `centre_m`.
    fn points_in_sphere(&self, centre_m: [f64; 3], radius_m: f64) -> Vec<usize>;
}

impl Cells for Lattice {
    fn particle_count(&self) -> usize {
        Lattice::len(self)
    }
    fn unit_spacing_m(&self) -> f64 {
        self.spacing_m
    }
    fn weight(&self, _: usize) -> f64 {
        1.0
    }
    fn points_in_sphere(&self, centre_m: [f64; 3], radius_m: f64) -> Vec<usize> {
        Lattice::points_in_sphere(self, centre_m, radius_m)
    }
}

/// Consecutive placement failures after which the requested fraction is deemed unreachable.
const MAX_CONSECUTIVE_FAILURES: usize = 100;

/// Upper bound on the boulders drawn after the sorted first list (a guard, far above need).
const MAX_TOP_UP_DRAWS: usize = 1_000_000;

/// What became of one boulder.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Outcome {
    /// Placed.
    Placed,
    /// No free position found in `max_attempts` tries: dropped.
    NoRoom,
    /// It would overshoot the fraction by more than it fills: skipped.
    TooBig,
}

/// Truncated power-law size-frequency distribution of boulder diameters.
#[derive(Clone, Copy, Debug, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct BoulderSfd {
    /// Exponent q of the cumulative distribution N(>D) ∝ D^{−q}, > 0.
    pub cumulative_exponent: f64,
    /// Smallest explicit diameter D_min (m).
    pub d_min_m: f64,
    /// Largest diameter D_max (m), ≥ D_min.
    pub d_max_m: f64,
}

impl BoulderSfd {
    /// Checks q > 0 and 0 < D_min ≤ D_max.
    pub fn validate(&self) -> Result<(), TargetError> {
        let checks = [
            (
                "sfd.cumulative_exponent",
                self.cumulative_exponent,
                self.cumulative_exponent > 0.0,
                "must be > 0",
            ),
            (
                "sfd.d_min_m",
                self.d_min_m,
                self.d_min_m > 0.0,
                "must be > 0",
            ),
            (
                "sfd.d_max_m",
                self.d_max_m,
                self.d_max_m >= self.d_min_m,
                "must be >= sfd.d_min_m",
            ),
        ];
        for (key, value, ok, requirement) in checks {
            if !(value.is_finite() && ok) {
                return Err(TargetError::Invalid {
                    key,
                    value,
                    requirement,
                });
            }
        }
        Ok(())
    }

    /// Diameter (m) at cumulative probability `u` ∈ [0, 1) (u = 0 gives D_min).
    pub fn diameter_m(&self, u: f64) -> f64 {
        let q = self.cumulative_exponent;
        let tail = (self.d_min_m / self.d_max_m).powf(q);
        self.d_min_m * (1.0 - u * (1.0 - tail)).powf(-1.0 / q)
    }
}

/// One placed boulder.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Boulder {
    /// Centre (m).
    pub centre_m: [f64; 3],
    /// Diameter (m).
    pub diameter_m: f64,
}

/// Result of the packing.
#[derive(Clone, Debug, PartialEq)]
pub struct Packing {
    /// The placed boulders, in placement order (their index is the boulder id).
    pub boulders: Vec<Boulder>,
    /// For every particle, the id of the boulder that owns it.
    pub owner: Vec<Option<u32>>,
    /// Achieved volume fraction: volume of the owned particles / volume of all.
    pub volume_fraction: f64,
    /// Boulders drawn but dropped because no room was found.
    pub dropped: usize,
}

/// Uniform grid of boulder centres for overlap queries; the cell is D_max, so overlapping
/// pairs are always in neighbouring cells.
struct CentreGrid {
    cell_m: f64,
    cells: HashMap<[i64; 3], Vec<usize>>,
}

impl CentreGrid {
    fn key(&self, x: [f64; 3]) -> [i64; 3] {
        x.map(|c| (c / self.cell_m).floor() as i64)
    }

    fn overlaps(&self, boulders: &[Boulder], c: [f64; 3], d: f64) -> bool {
        let k = self.key(c);
        for dz in -1..=1 {
            for dy in -1..=1 {
                for dx in -1..=1 {
                    let Some(list) = self.cells.get(&[k[0] + dx, k[1] + dy, k[2] + dz]) else {
                        continue;
                    };
                    for &b in list {
                        let o = boulders[b];
                        let min = 0.5 * (o.diameter_m + d);
                        let r2 = (0..3).map(|i| (o.centre_m[i] - c[i]).powi(2)).sum::<f64>();
                        if r2 < min * min {
                            return true;
                        }
                    }
                }
            }
        }
        false
    }
}

/// Packs boulders into the ellipsoid filled with `cells` until `fraction` (0–0.5) of its volume
/// belongs to boulders (see the module docs), none intersecting `free_zone`. Deterministic for
/// a given `seed`.
pub fn pack(
    e: &Ellipsoid,
    cells: &dyn Cells,
    sfd: &BoulderSfd,
    fraction: f64,
    seed: u64,
    max_attempts: usize,
    free_zone: Option<&BoulderFreeZone>,
) -> Result<Packing, TargetError> {
    sfd.validate()?;
    if !(fraction.is_finite() && (0.0..=0.5).contains(&fraction)) {
        return Err(TargetError::Invalid {
            key: "boulder_volume_fraction",
            value: fraction,
            requirement: "must be in [0, 0.5]",
        });
    }
    if max_attempts == 0 {
        return Err(TargetError::Invalid {
            key: "max_attempts_per_boulder",
            value: 0.0,
            requirement: "must be >= 1",
        });
    }
    let n = cells.particle_count();
    let mut owner: Vec<Option<u32>> = vec![None; n];
    let mut boulders: Vec<Boulder> = Vec::new();
    let mut grid = CentreGrid {
        cell_m: sfd.d_max_m,
        cells: HashMap::new(),
    };
    // Volumes in units of s³; on a lattice these are whole numbers, summed exactly.
    let total: f64 = (0..n).map(|i| cells.weight(i)).sum();
    let target = (fraction * total).round();
    let mut owned = 0.0;
    let mut dropped = 0usize;
    let mut rng = StdRng::seed_from_u64(seed);
    let [a, b, c] = e.semi_axes_m;

    // A boulder may not overshoot the target by more than the shortfall it fills, and
    // placement is done once the shortfall is below half a D_min boulder: the achieved
    // fraction then lies within half a smallest boulder of the request.
    let half_min =
        (0.5 * std::f64::consts::PI / 6.0 * (sfd.d_min_m / cells.unit_spacing_m()).powi(3)).floor();
    let done = |owned: f64| owned + half_min >= target;

    // Tries to place one boulder of diameter d.
    let mut place = |d: f64, rng: &mut StdRng, owned: &mut f64| -> Outcome {
        for _ in 0..max_attempts {
            let x = [
                rng.random_range(-a..=a),
                rng.random_range(-b..=b),
                rng.random_range(-c..=c),
            ];
            if !e.contains(x) || grid.overlaps(&boulders, x, d) {
                continue;
            }
            if let Some(z) = free_zone {
                let r2: f64 = (0..3).map(|k| (x[k] - z.centre_m[k]).powi(2)).sum();
                if r2 < (z.radius_m + 0.5 * d).powi(2) {
                    continue;
                }
            }
            let members = cells.points_in_sphere(x, 0.5 * d);
            if members.is_empty() {
                continue;
            }
            let volume: f64 = members.iter().map(|&p| cells.weight(p)).sum();
            if volume > 2.0 * (target - *owned).max(0.0) {
                return Outcome::TooBig;
            }
            let id = boulders.len() as u32;
            for p in members {
                owner[p] = Some(id);
            }
            *owned += volume;
            let key = grid.key(x);
            grid.cells.entry(key).or_default().push(boulders.len());
            boulders.push(Boulder {
                centre_m: x,
                diameter_m: d,
            });
            return Outcome::Placed;
        }
        Outcome::NoRoom
    };

    if target > 0.0 {
        let nominal_target = fraction * total * cells.unit_spacing_m().powi(3);
        let mut first: Vec<f64> = Vec::new();
        let mut vol = 0.0;
        while vol < nominal_target {
            let d = sfd.diameter_m(rng.random::<f64>());
            vol += std::f64::consts::PI / 6.0 * d.powi(3);
            first.push(d);
        }
        first.sort_by(|x, y| y.total_cmp(x));
        for d in first {
            if done(owned) {
                break;
            }
            if place(d, &mut rng, &mut owned) == Outcome::NoRoom {
                dropped += 1;
            }
        }
        let (mut consecutive, mut draws) = (0, 0usize);
        while !done(owned) {
            draws += 1;
            let outcome = place(sfd.diameter_m(rng.random::<f64>()), &mut rng, &mut owned);
            if outcome == Outcome::NoRoom {
                dropped += 1;
                consecutive += 1;
            } else if outcome == Outcome::Placed {
                consecutive = 0;
            }
            if consecutive >= MAX_CONSECUTIVE_FAILURES || draws > MAX_TOP_UP_DRAWS {
                return Err(TargetError::FractionUnreachable {
                    requested: fraction,
                    achieved: owned / total,
                    attempts: max_attempts,
                });
            }
        }
    }
    Ok(Packing {
        boulders,
        owner,
        volume_fraction: if total > 0.0 { owned / total } else { 0.0 },
        dropped,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sfd_inversion_follows_the_power_law() {
        let sfd = BoulderSfd {
            cumulative_exponent: 2.5,
            d_min_m: 2.5,
            d_max_m: 20.0,
        };
        assert_eq!(sfd.diameter_m(0.0), 2.5);
        assert!((sfd.diameter_m(1.0) - 20.0).abs() < 1e-9);
        // P(D > 5) = (5^-q - 20^-q) / (2.5^-q - 20^-q).
        let mut rng = StdRng::seed_from_u64(3);
        let n = 100_000;
        let above = (0..n)
            .filter(|_| sfd.diameter_m(rng.random::<f64>()) > 5.0)
            .count() as f64
            / n as f64;
        let q = 2.5f64;
        let expect = (5f64.powf(-q) - 20f64.powf(-q)) / (2.5f64.powf(-q) - 20f64.powf(-q));
        assert!((above - expect).abs() < 4e-3, "{above} vs {expect}");
        let bad = BoulderSfd {
            d_max_m: 1.0,
            ..sfd
        };
        assert!(bad.validate().is_err());
    }
}
