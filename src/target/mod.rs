//! Target builder: a rubble-pile ellipsoid of porous matrix with embedded boulders
//! (physics.md §9; Raducan et al. 2024). The output is plain arrays (positions, masses,
//! material index, boulder id) from which the SPH layer makes particles; the shape, the
//! porosities, the SFD and the fraction come from the caller (defaults for Dimorphos with
//! their sources: `data/dimorphos.toml`). Relaxation under self-gravity is not done here.
//!
//! Every particle stands for one lattice cell of volume s³ and has mass ρ s³ with its material's
//! density, ρ = ρ_g (1 − φ_m) for matrix and ρ_g (1 − φ_b) for boulders, so the built target's
//! mass and bulk density are exact sums over its particles. For comparison the analytic
//! ρ_B = ρ_g[(1 − φ_b) f_b + (1 − φ_m)(1 − f_b)] at the requested f_b and the analytic ellipsoid
//! volume are reported too. A graded target (`grading`, [`graded`]) replaces the lattice by
//! shells refined about the impact point; each particle then stands for its own cell volume, and
//! the sums stay exact. Boulders are packed into either fill the same way ([`boulders`]), their
//! fraction counted by volume.

pub mod boulders;
pub mod ellipsoid;
pub mod graded;

use std::path::Path;

use boulders::{Boulder, BoulderSfd, Packing, distance2_m2, pack};
use ellipsoid::{Ellipsoid, Lattice};
use graded::Grading;

/// Material index of matrix particles.
pub const MATRIX: u8 = 0;
/// Material index of boulder particles.
pub const BOULDER: u8 = 1;

/// Errors of the target builder; each names the offending key and value.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TargetError {
    /// A parameter is out of range or not finite.
    #[error("target parameter `{key}` = {value} is invalid: {requirement}")]
    Invalid {
        /// Key as written in the TOML.
        key: &'static str,
        /// Offending value.
        value: f64,
        /// What it must satisfy.
        requirement: &'static str,
    },
    /// The smallest boulder is not resolved by the lattice.
    #[error(
        "boulders of D_min = {d_min_m} m span only {spacings:.2} particle spacings \
         (s = {spacing_m:.3} m); at least {required} are required: raise particle_count or d_min_m"
    )]
    Unresolved {
        /// D_min (m).
        d_min_m: f64,
        /// Lattice spacing (m).
        spacing_m: f64,
        /// D_min / s.
        spacings: f64,
        /// Required minimum of D_min / s.
        required: f64,
    },
    /// Random sequential addition jammed before reaching the fraction.
    #[error(
        "boulder volume fraction {requested} cannot be reached: packing jammed at {achieved:.4} \
         ({attempts} attempts per boulder); random sequential addition jams near 0.38 for \
         narrow size distributions, so widen the SFD or lower the fraction"
    )]
    FractionUnreachable {
        /// Requested fraction.
        requested: f64,
        /// Fraction reached.
        achieved: f64,
        /// Attempts per boulder.
        attempts: usize,
    },
    /// A fine-boulder zone is invalid or not resolved.
    #[error("target `fine_boulders`: {0}")]
    FineBoulders(String),
    /// The spec file cannot be read or parsed.
    #[error("target spec {path}: {message}")]
    Spec {
        /// The file.
        path: String,
        /// What went wrong.
        message: String,
    },
}

/// Everything that defines a built target.
#[derive(Clone, Debug, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct TargetSpec {
    /// Semi-axes of the ellipsoid (m).
    pub semi_axes_m: [f64; 3],
    /// Requested number of particles (the lattice holds about this many).
    pub particle_count: usize,
    /// Grain density ρ_g (kg/m³).
    pub grain_density_kgm3: f64,
    /// Matrix porosity φ_m in [0, 1).
    pub matrix_porosity: f64,
    /// Boulder (micro)porosity φ_b in [0, 1).
    pub boulder_porosity: f64,
    /// Requested boulder volume fraction f_b in [0, 0.5].
    pub boulder_volume_fraction: f64,
    /// Boulder size-frequency distribution.
    pub sfd: BoulderSfd,
    /// Seed of every random choice of the builder.
    pub seed: u64,
    /// Random positions tried per boulder before it is dropped.
    pub max_attempts_per_boulder: usize,
    /// Least D_min / s (physics.md §9: ~3 spacings to resolve a boulder).
    pub min_boulder_spacings: f64,
    /// A sphere no boulder may intersect, e.g. about the impact point (none by default).
    #[serde(default)]
    pub boulder_free_zone: Option<BoulderFreeZone>,
    /// Graded resolution about the impact point (none by default: a uniform lattice).
    #[serde(default)]
    pub grading: Option<Grading>,
    /// A sphere of a graded target with boulders below the SFD's D_min (none by default).
    #[serde(default)]
    pub fine_boulders: Option<FineBoulders>,
}

/// A sphere kept free of boulders (`[initial.target.boulder_free_zone]`).
///
/// A sub-resolution projectile represented by its coupling into matrix material
/// (`impact::projectile`) cannot also model a hit on an explicit boulder, so an impact
/// scenario can keep the impact site in matrix, as DART's was (between boulders; Daly et al.
/// 2023).
#[derive(Clone, Copy, Debug, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct BoulderFreeZone {
    /// Centre of the sphere (m), in the target's frame.
    pub centre_m: [f64; 3],
    /// Radius (m).
    pub radius_m: f64,
}

/// `[initial.target.fine_boulders]`: a sphere, about the impact point of a graded target,
/// where the SFD reaches down to `d_min_m`, below the D_min that the far-field spacing resolves.
///
/// The local boulder population follows one SFD everywhere, truncated where the spacing can no
/// longer resolve it: inside the zone the boulders of D_min–D_max are thinned by the volume
/// share of d_min–D_min in the whole d_min–D_max law, and boulders of d_min–D_min, lying wholly
/// inside the zone, fill it to the requested fraction. The fraction is then the same inside the
/// zone and out, and near the impact the sizes reach down to the crater's scale, as in
/// Raducan et al. (2024), whose boulders start at 2.5 m. Needs `grading`, whose spacing at the
/// zone's edge must resolve d_min by `min_boulder_spacings`.
#[derive(Clone, Copy, Debug, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct FineBoulders {
    /// Centre of the sphere (m), in the target's frame.
    pub centre_m: [f64; 3],
    /// Radius (m), at least the SFD's D_min.
    pub radius_m: f64,
    /// Smallest boulder diameter inside the zone (m), below the SFD's D_min.
    pub d_min_m: f64,
}

/// File layout of `data/dimorphos.toml`: the spec under `[target]`.
#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct SpecFile {
    target: TargetSpec,
}

impl TargetSpec {
    /// Reads the `[target]` table of a TOML file such as `data/dimorphos.toml`.
    pub fn load(path: &Path) -> Result<TargetSpec, TargetError> {
        let err = |message: String| TargetError::Spec {
            path: path.display().to_string(),
            message,
        };
        let text = std::fs::read_to_string(path).map_err(|e| err(e.to_string()))?;
        let file: SpecFile = toml::from_str(&text).map_err(|e| err(e.to_string()))?;
        file.target.validate()?;
        Ok(file.target)
    }

    /// Checks every parameter (the SFD included).
    pub fn validate(&self) -> Result<(), TargetError> {
        Ellipsoid {
            semi_axes_m: self.semi_axes_m,
        }
        .validate()?;
        let checks = [
            (
                "grain_density_kgm3",
                self.grain_density_kgm3,
                self.grain_density_kgm3 > 0.0,
                "must be > 0",
            ),
            (
                "matrix_porosity",
                self.matrix_porosity,
                (0.0..1.0).contains(&self.matrix_porosity),
                "must be in [0, 1)",
            ),
            (
                "boulder_porosity",
                self.boulder_porosity,
                (0.0..1.0).contains(&self.boulder_porosity),
                "must be in [0, 1)",
            ),
            (
                "boulder_volume_fraction",
                self.boulder_volume_fraction,
                (0.0..=0.5).contains(&self.boulder_volume_fraction),
                "must be in [0, 0.5]",
            ),
            (
                "min_boulder_spacings",
                self.min_boulder_spacings,
                self.min_boulder_spacings > 0.0,
                "must be > 0",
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
        if let Some(z) = &self.boulder_free_zone {
            let bad = z
                .centre_m
                .iter()
                .chain([&z.radius_m])
                .find(|v| !v.is_finite())
                .or((z.radius_m < 0.0).then_some(&z.radius_m));
            if let Some(&value) = bad {
                return Err(TargetError::Invalid {
                    key: "boulder_free_zone",
                    value,
                    requirement: "centre_m and radius_m must be finite, radius_m >= 0",
                });
            }
        }
        self.sfd.validate()?;
        if let Some(z) = &self.fine_boulders {
            self.validate_fine_boulders(z)?;
        }
        Ok(())
    }

    /// Checks a fine-boulder zone against the SFD and the grading (which it needs).
    fn validate_fine_boulders(&self, z: &FineBoulders) -> Result<(), TargetError> {
        let fail = |message: String| Err(TargetError::FineBoulders(message));
        if z.centre_m.iter().any(|c| !c.is_finite()) {
            return fail(format!("centre_m = {:?} must be finite", z.centre_m));
        }
        if !(z.d_min_m.is_finite() && z.d_min_m > 0.0 && z.d_min_m < self.sfd.d_min_m) {
            return fail(format!(
                "d_min_m = {} must be > 0 and below sfd.d_min_m = {}",
                z.d_min_m, self.sfd.d_min_m
            ));
        }
        if !(z.radius_m.is_finite() && z.radius_m >= self.sfd.d_min_m) {
            return fail(format!(
                "radius_m = {} must be at least sfd.d_min_m = {} (the zone must hold its largest \
                 boulders)",
                z.radius_m, self.sfd.d_min_m
            ));
        }
        let Some(g) = &self.grading else {
            return fail(
                "needs [initial.target.grading]: on a uniform lattice the SFD's d_min_m is the \
                 resolved limit everywhere"
                    .into(),
            );
        };
        let far = Lattice::spacing_for(
            &Ellipsoid {
                semi_axes_m: self.semi_axes_m,
            },
            self.particle_count,
        )?;
        let r = distance2_m2(z.centre_m, g.centre_m).sqrt() + z.radius_m;
        let spacing = g.spacing_at(r, far);
        if z.d_min_m < self.min_boulder_spacings * spacing {
            return fail(format!(
                "boulders of d_min_m = {} m span only {:.2} spacings at the zone's edge (s = \
                 {spacing:.3} m, {r:.2} m from the grading centre); at least {} are required: \
                 shrink radius_m or raise d_min_m",
                z.d_min_m,
                z.d_min_m / spacing,
                self.min_boulder_spacings
            ));
        }
        Ok(())
    }

    /// Analytic bulk density ρ_B = ρ_g[(1 − φ_b) f + (1 − φ_m)(1 − f)] (kg/m³) at fraction f.
    pub fn analytic_bulk_density_kgm3(&self, f: f64) -> f64 {
        self.grain_density_kgm3
            * ((1.0 - self.boulder_porosity) * f + (1.0 - self.matrix_porosity) * (1.0 - f))
    }
}

/// A built target: per-particle arrays plus its exact budgets.
#[derive(Clone, Debug, PartialEq)]
pub struct Target {
    /// Particle positions (m), centred on the ellipsoid's centre.
    pub positions_m: Vec<[f64; 3]>,
    /// Particle masses (kg).
    pub masses_kg: Vec<f64>,
    /// Material index per particle: [`MATRIX`] or [`BOULDER`].
    pub material: Vec<u8>,
    /// Boulder id per particle (index into `boulders`), `None` for matrix.
    pub boulder_id: Vec<Option<u32>>,
    /// The placed boulders.
    pub boulders: Vec<Boulder>,
    /// Boulders drawn but dropped for lack of room.
    pub dropped_boulders: usize,
    /// Lattice spacing s (m); with a grading, the far-field spacing.
    pub spacing_m: f64,
    /// Smallest spacing (m): s, or the grading's s0 at the impact point.
    pub finest_spacing_m: f64,
    /// Density of each material (kg/m³), indexed by material index.
    pub material_density_kgm3: [f64; 2],
    /// Discrete volume: the sum of the particles' cell volumes (N s³ on the lattice) (m³).
    pub volume_m3: f64,
    /// Analytic ellipsoid volume 4πabc/3 (m³).
    pub analytic_volume_m3: f64,
    /// Achieved boulder volume fraction (volume of the boulder particles / all).
    pub boulder_volume_fraction: f64,
    /// With `fine_boulders`, the achieved fraction inside the zone.
    pub fine_zone_boulder_fraction: Option<f64>,
    /// Exact mass: the sum of the particle masses (kg).
    pub mass_kg: f64,
    /// Exact bulk density: mass / discrete volume (kg/m³).
    pub bulk_density_kgm3: f64,
    /// Analytic ρ_B at the requested fraction (kg/m³).
    pub analytic_bulk_density_kgm3: f64,
    /// Analytic mass ρ_B V at the requested fraction and the analytic volume (kg).
    pub analytic_mass_kg: f64,
}

/// A boulder near a point of interest, for the run summary.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct NearBoulder {
    /// Diameter (m).
    pub diameter_m: f64,
    /// Centre (m), in the target's frame.
    pub centre_m: [f64; 3],
    /// Distance from the point to the boulder's surface (m); negative if the point is inside.
    pub gap_m: f64,
}

impl Target {
    /// The boulders whose surfaces lie within `within_m` of `point_m`, nearest first (ties by
    /// placement order). What lies under an impact site differs between realizations (seeds)
    /// and decides much of the crater, so runs report it.
    pub fn boulders_near(&self, point_m: [f64; 3], within_m: f64) -> Vec<NearBoulder> {
        let mut near: Vec<NearBoulder> = self
            .boulders
            .iter()
            .map(|b| NearBoulder {
                diameter_m: b.diameter_m,
                centre_m: b.centre_m,
                gap_m: distance2_m2(b.centre_m, point_m).sqrt() - 0.5 * b.diameter_m,
            })
            .filter(|b| b.gap_m <= within_m)
            .collect();
        // A stable sort keeps the placement order among equal gaps.
        near.sort_by(|a, b| a.gap_m.total_cmp(&b.gap_m));
        near
    }

    /// The boulder volume fraction of the particles within `radius_m` of `point_m` (each
    /// particle's volume its mass over its material's density), or `None` if no particle lies
    /// there. Realizations at one global fraction differ in this near the impact site.
    pub fn boulder_fraction_within(&self, point_m: [f64; 3], radius_m: f64) -> Option<f64> {
        let (mut boulder, mut all) = (0.0, 0.0);
        for (i, x) in self.positions_m.iter().enumerate() {
            if distance2_m2(*x, point_m) < radius_m * radius_m {
                let v = self.masses_kg[i] / self.material_density_kgm3[self.material[i] as usize];
                all += v;
                if self.material[i] == BOULDER {
                    boulder += v;
                }
            }
        }
        (all > 0.0).then(|| boulder / all)
    }
}

/// The particles of a built target, before its budgets are summed.
struct Filled {
    positions_m: Vec<[f64; 3]>,
    /// Cell volume of each particle (m³).
    volumes_m3: Vec<f64>,
    /// Their sum (m³), N s³ on the lattice.
    volume_m3: f64,
    packing: Packing,
}

/// Builds the target described by `spec`.
pub fn build(spec: &TargetSpec) -> Result<Target, TargetError> {
    spec.validate()?;
    let e = Ellipsoid {
        semi_axes_m: spec.semi_axes_m,
    };
    let s = Lattice::spacing_for(&e, spec.particle_count)?;
    // The coarsest spacing, the lattice's (or the graded far field's), must resolve D_min.
    if spec.boulder_volume_fraction > 0.0 && spec.sfd.d_min_m < spec.min_boulder_spacings * s {
        return Err(TargetError::Unresolved {
            d_min_m: spec.sfd.d_min_m,
            spacing_m: s,
            spacings: spec.sfd.d_min_m / s,
            required: spec.min_boulder_spacings,
        });
    }
    let pack_into = |cells: &dyn boulders::Cells| pack(&e, cells, spec);
    let (filled, finest_spacing_m) = match &spec.grading {
        Some(g) => {
            // The packing draws from its own generator on the target's seed, as on the lattice.
            let points = graded::fill(&e, s, g, spec.seed)?;
            let packing = pack_into(&graded::GradedCells::new(&points, s))?;
            let filled = Filled {
                volume_m3: points.volumes_m3.iter().sum(),
                positions_m: points.positions_m,
                volumes_m3: points.volumes_m3,
                packing,
            };
            (filled, g.spacing_m)
        }
        None => {
            let lattice = Lattice::fill(&e, spec.particle_count)?;
            let packing = pack_into(&lattice)?;
            let cell = s.powi(3);
            let filled = Filled {
                volumes_m3: vec![cell; lattice.len()],
                volume_m3: lattice.len() as f64 * cell,
                positions_m: lattice.positions_m,
                packing,
            };
            (filled, s)
        }
    };
    let rho = [
        spec.grain_density_kgm3 * (1.0 - spec.matrix_porosity),
        spec.grain_density_kgm3 * (1.0 - spec.boulder_porosity),
    ];
    let material: Vec<u8> = filled
        .packing
        .owner
        .iter()
        .map(|o| if o.is_some() { BOULDER } else { MATRIX })
        .collect();
    let masses_kg: Vec<f64> = material
        .iter()
        .zip(&filled.volumes_m3)
        .map(|(&m, v)| rho[m as usize] * v)
        .collect();
    let mass_kg: f64 = masses_kg.iter().sum();
    let volume_m3 = filled.volume_m3;
    let analytic_rho = spec.analytic_bulk_density_kgm3(spec.boulder_volume_fraction);
    Ok(Target {
        material,
        masses_kg,
        boulder_id: filled.packing.owner,
        boulders: filled.packing.boulders,
        dropped_boulders: filled.packing.dropped,
        spacing_m: s,
        finest_spacing_m,
        material_density_kgm3: rho,
        volume_m3,
        analytic_volume_m3: e.volume_m3(),
        boulder_volume_fraction: filled.packing.volume_fraction,
        fine_zone_boulder_fraction: filled.packing.fine_zone_fraction,
        mass_kg,
        bulk_density_kgm3: mass_kg / volume_m3,
        analytic_bulk_density_kgm3: analytic_rho,
        analytic_mass_kg: analytic_rho * e.volume_m3(),
        positions_m: filled.positions_m,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::rngs::StdRng;
    use rand::{RngExt, SeedableRng};

    /// A 60 × 56 × 40 m ellipsoid at s ≈ 0.6 m with boulders of 2.5–8 m (q = 2.5).
    fn small(fraction: f64, seed: u64) -> TargetSpec {
        TargetSpec {
            semi_axes_m: [30.0, 28.0, 20.0],
            particle_count: 320_000,
            grain_density_kgm3: 3200.0,
            matrix_porosity: 0.45,
            boulder_porosity: 0.10,
            boulder_volume_fraction: fraction,
            sfd: BoulderSfd {
                cumulative_exponent: 2.5,
                d_min_m: 2.5,
                d_max_m: 8.0,
            },
            seed,
            max_attempts_per_boulder: 2000,
            min_boulder_spacings: 3.0,
            boulder_free_zone: None,
            grading: None,
            fine_boulders: None,
        }
    }

    #[test]
    fn the_boulder_free_zone_stays_matrix() {
        let mut spec = small(0.4, 3);
        let zone = BoulderFreeZone {
            centre_m: [0.0, 0.0, 20.0],
            radius_m: 6.0,
        };
        spec.boulder_free_zone = Some(zone);
        let t = build(&spec).unwrap();
        assert!((t.boulder_volume_fraction - 0.4).abs() < 1e-3);
        for b in &t.boulders {
            let r = (0..3)
                .map(|k| (b.centre_m[k] - zone.centre_m[k]).powi(2))
                .sum::<f64>()
                .sqrt();
            assert!(r >= zone.radius_m + 0.5 * b.diameter_m, "{b:?}");
        }
        let inside = |p: &[f64; 3]| {
            (0..3)
                .map(|k| (p[k] - zone.centre_m[k]).powi(2))
                .sum::<f64>()
                < 36.0
        };
        let n = t.positions_m.iter().filter(|p| inside(p)).count();
        assert!(n > 100, "{n} particles in the zone");
        assert!(
            t.positions_m
                .iter()
                .zip(&t.material)
                .all(|(p, &m)| !inside(p) || m == MATRIX)
        );
        // Without the zone the same seed puts boulders there (so the test can fail).
        spec.boulder_free_zone = None;
        let t = build(&spec).unwrap();
        assert!(
            t.positions_m
                .iter()
                .zip(&t.material)
                .any(|(p, &m)| inside(p) && m == BOULDER)
        );
        // A bad zone names the key.
        spec.boulder_free_zone = Some(BoulderFreeZone {
            centre_m: [0.0, 0.0, f64::NAN],
            radius_m: 1.0,
        });
        assert!(matches!(
            spec.validate(),
            Err(TargetError::Invalid {
                key: "boulder_free_zone",
                ..
            })
        ));
    }

    #[test]
    fn fractions_are_reached_without_overlap() {
        for f in [0.0, 0.2, 0.4] {
            let t = build(&small(f, 7)).unwrap();
            assert!(
                (t.boulder_volume_fraction - f).abs() < 1e-3,
                "requested {f}, achieved {}",
                t.boulder_volume_fraction
            );
            let b = &t.boulders;
            for i in 0..b.len() {
                for j in 0..i {
                    let d2 = (0..3)
                        .map(|k| (b[i].centre_m[k] - b[j].centre_m[k]).powi(2))
                        .sum::<f64>();
                    let min = 0.5 * (b[i].diameter_m + b[j].diameter_m);
                    assert!(d2 >= min * min, "boulders {i} and {j} overlap");
                }
                assert!((2.5..=8.0).contains(&b[i].diameter_m));
            }
            // Particles inside a boulder carry its id and the boulder material.
            for (p, id) in t.boulder_id.iter().enumerate() {
                assert_eq!(t.material[p] == BOULDER, id.is_some());
                if let Some(id) = id {
                    let bo = b[*id as usize];
                    let r2 = (0..3)
                        .map(|k| (t.positions_m[p][k] - bo.centre_m[k]).powi(2))
                        .sum::<f64>();
                    assert!(r2 <= 0.25 * bo.diameter_m.powi(2) + 1e-9);
                }
            }
            // Mass is the exact sum; ρ_B from the formula at the achieved fraction equals it.
            let spec = small(f, 7);
            let rho = spec.analytic_bulk_density_kgm3(t.boulder_volume_fraction);
            assert!((t.bulk_density_kgm3 - rho).abs() < 1e-9 * rho);
            assert!((t.mass_kg - t.masses_kg.iter().sum::<f64>()).abs() == 0.0);
            let rel_v = (t.volume_m3 - t.analytic_volume_m3).abs() / t.analytic_volume_m3;
            assert!(rel_v < 5e-3, "volume off by {rel_v}");
            let rel_m = (t.mass_kg - t.analytic_mass_kg).abs() / t.analytic_mass_kg;
            assert!(rel_m < 1e-2, "mass off by {rel_m}");
        }
    }

    #[test]
    fn same_seed_same_target_other_seed_other_target() {
        let a = build(&small(0.2, 1)).unwrap();
        let b = build(&small(0.2, 1)).unwrap();
        assert_eq!(a, b);
        let c = build(&small(0.2, 2)).unwrap();
        assert_ne!(a.boulders, c.boulders);
    }

    #[test]
    fn unresolved_boulders_and_bad_values_are_errors() {
        let mut s = small(0.2, 1);
        s.particle_count = 20_000;
        assert!(matches!(build(&s), Err(TargetError::Unresolved { .. })));
        // Boulder-free targets do not need resolved boulders.
        s.boulder_volume_fraction = 0.0;
        assert!(build(&s).is_ok());
        s.matrix_porosity = 1.0;
        assert!(matches!(
            build(&s),
            Err(TargetError::Invalid {
                key: "matrix_porosity",
                ..
            })
        ));
        // A monodisperse SFD of big boulders jams before 50 %.
        let mut s = small(0.5, 1);
        s.sfd.d_min_m = 7.9;
        s.max_attempts_per_boulder = 200;
        assert!(matches!(
            build(&s),
            Err(TargetError::FractionUnreachable { .. })
        ));
    }

    #[test]
    fn a_graded_target_refines_the_impact_site_and_keeps_exact_budgets() {
        let mut spec = small(0.0, 1);
        spec.particle_count = 20_000;
        let uniform = build(&spec).unwrap();
        spec.grading = Some(Grading {
            centre_m: [0.0, 0.0, 20.0],
            spacing_m: 0.3,
            core_radius_m: 1.5,
        });
        let t = build(&spec).unwrap();
        assert_eq!(t.spacing_m, uniform.spacing_m);
        assert_eq!(t.finest_spacing_m, 0.3);
        assert!(t.positions_m.len() > uniform.positions_m.len());
        // Mass is the exact sum, the bulk density the matrix's, the volume the ellipsoid's.
        assert_eq!(t.mass_kg, t.masses_kg.iter().sum::<f64>());
        assert!((t.bulk_density_kgm3 / t.material_density_kgm3[0] - 1.0).abs() < 1e-12);
        assert!((t.volume_m3 / t.analytic_volume_m3 - 1.0).abs() < 1e-2);
        // The lightest particles sit at the impact site, the heaviest far from it.
        let lightest = (0..t.masses_kg.len())
            .min_by(|&a, &b| t.masses_kg[a].total_cmp(&t.masses_kg[b]))
            .unwrap();
        let depth = 20.0 - t.positions_m[lightest][2];
        assert!(depth < 1.5, "lightest particle {depth} m below the top");
        let heaviest = t.masses_kg.iter().copied().fold(0.0, f64::max);
        assert!((heaviest / uniform.masses_kg[0] - 1.0).abs() < 0.35);
    }

    /// `small(0.3, seed)` at 20 000 particles (s ≈ 1.5 m) with an SFD of 5–8 m, graded about the
    /// centre (s0 = 0.5 m, r0 = 2.5 m), so that boulders cross the graded zone.
    fn graded_with_boulders(seed: u64) -> TargetSpec {
        let mut spec = small(0.3, seed);
        spec.particle_count = 20_000;
        spec.sfd.d_min_m = 5.0;
        spec.grading = Some(Grading {
            centre_m: [0.0; 3],
            spacing_m: 0.5,
            core_radius_m: 2.5,
        });
        spec
    }

    #[test]
    fn boulders_in_a_graded_target_are_counted_by_volume() {
        let mut spec = graded_with_boulders(4);
        let t = build(&spec).unwrap();
        let volume = |p: usize| t.masses_kg[p] / t.material_density_kgm3[t.material[p] as usize];
        let boulder_volume: f64 = (0..t.material.len())
            .filter(|&p| t.material[p] == BOULDER)
            .map(volume)
            .sum();
        assert!((t.boulder_volume_fraction - boulder_volume / t.volume_m3).abs() < 1e-12);
        // Within half a D_min boulder of the request (the packing's stopping rule).
        let half_min = 0.5 * std::f64::consts::PI / 6.0 * 125.0 / t.volume_m3;
        assert!((t.boulder_volume_fraction - 0.3).abs() < half_min.max(1e-3));
        // The bulk density is the formula's at the achieved (volume) fraction; a count of
        // particles would weigh the small graded cells like the large ones.
        let rho = spec.analytic_bulk_density_kgm3(t.boulder_volume_fraction);
        assert!((t.bulk_density_kgm3 / rho - 1.0).abs() < 1e-12);
        let count = t.material.iter().filter(|&&m| m == BOULDER).count() as f64;
        let count_fraction = count / t.material.len() as f64;
        assert!((count_fraction - t.boulder_volume_fraction).abs() > 1e-3);
        // Boulder particles lie in their boulder, and some are the graded zone's fine ones.
        for (p, id) in t.boulder_id.iter().enumerate() {
            assert_eq!(t.material[p] == BOULDER, id.is_some());
            if let Some(id) = id {
                let b = t.boulders[*id as usize];
                let r2: f64 = (0..3)
                    .map(|k| (t.positions_m[p][k] - b.centre_m[k]).powi(2))
                    .sum();
                assert!(r2 <= 0.25 * b.diameter_m.powi(2) + 1e-9);
            }
        }
        let cell = t.spacing_m.powi(3);
        assert!((0..t.material.len()).any(|p| t.material[p] == BOULDER && volume(p) < 0.1 * cell));
        assert_eq!(t, build(&spec).unwrap());
        // The coarsest spacing must resolve D_min, as on the lattice.
        spec.sfd.d_min_m = 2.5;
        assert!(matches!(build(&spec), Err(TargetError::Unresolved { .. })));
    }

    /// [`graded_with_boulders`] with a fine zone of 5 m radius about the centre, down to 3 m.
    fn with_fine_zone(seed: u64) -> TargetSpec {
        let mut spec = graded_with_boulders(seed);
        spec.fine_boulders = Some(FineBoulders {
            centre_m: [0.0; 3],
            radius_m: 5.0,
            d_min_m: 3.0,
        });
        spec
    }

    #[test]
    fn a_fine_zone_holds_the_small_boulders_at_the_requested_fraction() {
        let spec = with_fine_zone(2);
        let z = spec.fine_boulders.unwrap();
        let t = build(&spec).unwrap();
        let small: Vec<&Boulder> = t.boulders.iter().filter(|b| b.diameter_m < 5.0).collect();
        assert!(!small.is_empty(), "no boulder below D_min");
        for b in &small {
            assert!(b.diameter_m >= 3.0);
            let r = (0..3).map(|k| b.centre_m[k].powi(2)).sum::<f64>().sqrt();
            assert!(
                r + 0.5 * b.diameter_m <= z.radius_m,
                "{b:?} leaves the zone"
            );
        }
        // The zone is filled to within half a 3 m boulder of the fraction (unless the coarse
        // boulders inside already exceed it; 0.02 allows for the zone's discretised volume),
        // the whole target to within the zone's scatter.
        let zone_volume = std::f64::consts::PI * 4.0 / 3.0 * 125.0;
        let half_small = 0.5 * std::f64::consts::PI / 6.0 * 27.0 / zone_volume;
        let f_zone = t.fine_zone_boulder_fraction.unwrap();
        assert!(f_zone > 0.3 - half_small - 0.02, "zone fraction {f_zone}");
        assert!((t.boulder_volume_fraction - 0.3).abs() < 5e-3);
        assert_eq!(t, build(&spec).unwrap());
        // The fraction about a point, from the particles: the zone's over the zone, the
        // whole target's over a sphere holding it, nothing where no particle is.
        let about = |x: [f64; 3], r: f64| t.boulder_fraction_within(x, r);
        let f = about(z.centre_m, z.radius_m).unwrap();
        assert!((f - f_zone).abs() < 1e-9, "{f} against the zone's {f_zone}");
        let f = about([0.0; 3], 1e3).unwrap();
        assert!((f - t.boulder_volume_fraction).abs() < 1e-12, "{f}");
        assert_eq!(about([1e4, 0.0, 0.0], 1.0), None);
        // Without the zone nothing below D_min is placed (so the test can fail).
        let mut plain = spec.clone();
        plain.fine_boulders = None;
        let t = build(&plain).unwrap();
        assert!(t.boulders.iter().all(|b| b.diameter_m >= 5.0));
        assert_eq!(t.fine_zone_boulder_fraction, None);
    }

    #[test]
    fn the_fine_share_is_the_volume_share_of_the_power_law() {
        // Volume-weighted draws from the 3–8 m law below 5 m against the closed form.
        let sfd = BoulderSfd {
            cumulative_exponent: 2.5,
            d_min_m: 3.0,
            d_max_m: 8.0,
        };
        let mut rng = StdRng::seed_from_u64(5);
        let (mut below, mut all) = (0.0, 0.0);
        for _ in 0..200_000 {
            let d = sfd.diameter_m(rng.random::<f64>());
            all += d.powi(3);
            if d < 5.0 {
                below += d.powi(3);
            }
        }
        let share = boulders::volume_share_below(2.5, 3.0, 5.0, 8.0);
        assert!(
            (below / all - share).abs() < 5e-3,
            "{} vs {share}",
            below / all
        );
        // q = 3: the logarithmic form.
        let share3 = boulders::volume_share_below(3.0, 3.0, 5.0, 8.0);
        assert!((share3 - (5f64 / 3.0).ln() / (8f64 / 3.0).ln()).abs() < 1e-9);
    }

    #[test]
    fn a_bad_fine_zone_is_named() {
        let fine_error = |spec: &TargetSpec| match build(spec) {
            Err(TargetError::FineBoulders(m)) => m,
            other => panic!("{other:?}"),
        };
        let mut spec = with_fine_zone(2);
        spec.grading = None;
        assert!(fine_error(&spec).contains("grading"));
        let mut spec = with_fine_zone(2);
        spec.fine_boulders.as_mut().unwrap().d_min_m = 5.0;
        assert!(fine_error(&spec).contains("below sfd.d_min_m"));
        let mut spec = with_fine_zone(2);
        spec.fine_boulders.as_mut().unwrap().radius_m = 4.0;
        assert!(fine_error(&spec).contains("at least sfd.d_min_m"));
        // At 7.5 m the spacing is 1.5 m: a 3 m boulder spans 2 of the 3 spacings required.
        let mut spec = with_fine_zone(2);
        spec.fine_boulders.as_mut().unwrap().radius_m = 7.5;
        assert!(fine_error(&spec).contains("spacings at the zone's edge"));
    }

    #[test]
    fn dimorphos_defaults_load_and_build() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("data/dimorphos.toml");
        let mut spec = TargetSpec::load(&path).unwrap();
        spec.particle_count = 50_000;
        spec.boulder_volume_fraction = 0.0;
        let t = build(&spec).unwrap();
        assert!((t.analytic_volume_m3 - 1.8706e6).abs() < 1e2);
        assert!((t.volume_m3 / t.analytic_volume_m3 - 1.0).abs() < 5e-3);
    }
}
