//! `[[initial]] type = "target"`: particles of a rubble-pile target from the target builder,
//! with the matrix and boulder materials made consistent with the builder's densities.

use super::TargetInitial;
use super::generators::GenError;
use crate::sph::eos::Eos;
use crate::sph::material_table::SphMaterial;
use crate::sph::particles::Particles;
use crate::sph::porosity::PAlpha;
use crate::target::{BOULDER, NearBoulder, build};

/// What the built target is, for the run summary (the bulk density and mass enter the
/// likelihood of the inversion exactly as built).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct TargetSummary {
    /// Particles in the target.
    pub particle_count: usize,
    /// Lattice spacing (m); with a grading, the far-field spacing.
    pub spacing_m: f64,
    /// Smallest spacing (m): the lattice spacing, or the grading's at the impact point.
    pub finest_spacing_m: f64,
    /// Exact mass, Σ m (kg).
    pub mass_kg: f64,
    /// Exact bulk density, mass / discrete volume (kg/m³).
    pub bulk_density_kgm3: f64,
    /// Discrete volume, the sum of the particle cells (m³).
    pub volume_m3: f64,
    /// Achieved boulder volume fraction.
    pub boulder_volume_fraction: f64,
    /// With `fine_boulders`, the achieved fraction inside the zone.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fine_zone_boulder_fraction: Option<f64>,
    /// Boulders placed.
    pub boulders: usize,
    /// Boulders drawn but dropped for lack of room.
    pub dropped_boulders: usize,
    /// Largest semi-axis of the ellipsoid (m).
    pub largest_semi_axis_m: f64,
    /// The impact site as the target knows it: the centre of the boulder-free zone, else of
    /// the grading (m); absent if the target has neither.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub site_m: Option<[f64; 3]>,
    /// The boulders nearest to `site_m` (their surfaces within a third of the largest
    /// semi-axis), nearest first (at most [`NEAR_SITE_BOULDERS`]): what bounds the site.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub boulders_near_site: Vec<NearBoulder>,
    /// The largest boulders whose surfaces lie within a third of the largest semi-axis of
    /// `site_m`, largest first (at most [`NEAR_SITE_BOULDERS`]): what a crater may run into.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub largest_boulders_near_site: Vec<NearBoulder>,
    /// The boulder volume fraction within spheres about `site_m` of [`SITE_SPHERES`] times the
    /// largest semi-axis, for targets with boulders: how much rock the crater meets, which
    /// differs between realizations of one global fraction.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub boulder_fraction_near_site: Vec<SiteFraction>,
}

/// How many boulders each of the summary's lists about the impact site holds.
pub const NEAR_SITE_BOULDERS: usize = 5;

/// Radii of the spheres of [`TargetSummary::boulder_fraction_near_site`], in units of the
/// largest semi-axis: 11, 15, 22 and 30 m on Dimorphos, from the crater's radius in the
/// boulder runs of docs/validation.md §8 (5–12 m at s0 = 2 m) to the third of the semi-axis
/// that bounds the boulder lists.
pub const SITE_SPHERES: [f64; 4] = [1.0 / 8.0, 1.0 / 6.0, 1.0 / 4.0, 1.0 / 3.0];

/// The boulder volume fraction within a sphere about the impact site.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct SiteFraction {
    /// Sphere radius (m).
    pub radius_m: f64,
    /// Boulder volume over all particle volume within it.
    pub boulder_volume_fraction: f64,
}

/// Sets the EOS reference density of `mat` to the grain density and returns the factor by
/// which it changed (1 for a gas).
fn set_grain_density(mat: &mut SphMaterial, grain_density_kgm3: f64) -> f64 {
    let rho0 = match &mut mat.eos {
        Eos::Tillotson(t) => &mut t.rho0_kgm3,
        Eos::Murnaghan(m) => &mut m.rho0_kgm3,
        Eos::IdealGas(_) => return 1.0,
    };
    let ratio = grain_density_kgm3 / *rho0;
    *rho0 = grain_density_kgm3;
    ratio
}

/// Builds the target's particles (at rest, u = 0) and adjusts the two materials: EOS ρ0 =
/// grain density; P-α α0 = 1/(1 − φ) (and c_e rescaled as √(A/ρ0)), so that the particle
/// densities ρ_g(1 − φ) are the materials' zero-pressure states.
pub(crate) fn generate(
    ic: &TargetInitial,
    h_factor: f64,
    matrix: u16,
    boulder: u16,
    materials: &mut [SphMaterial],
    porosity: &mut [Option<PAlpha>],
) -> Result<(Particles, TargetSummary), GenError> {
    let t = build(&ic.target).map_err(|e| GenError::Invalid("target".into(), e.to_string()))?;
    let spec = &ic.target;
    for (index, phi) in [
        (matrix, spec.matrix_porosity),
        (boulder, spec.boulder_porosity),
    ] {
        let ratio = set_grain_density(&mut materials[index as usize], spec.grain_density_kgm3);
        match porosity[index as usize].as_mut() {
            Some(pa) => {
                pa.alpha0 = 1.0 / (1.0 - phi);
                pa.porous_sound_speed_ms /= ratio.sqrt();
            }
            None if phi > 0.0 => {
                return Err(GenError::Invalid(
                    "target".into(),
                    format!(
                        "porosity {phi} needs a material with P-α porosity (material `{}` has none)",
                        materials[index as usize].name
                    ),
                ));
            }
            None => {}
        }
    }
    let mut p = Particles::default();
    for i in 0..t.positions_m.len() {
        let m = t.masses_kg[i];
        let rho = t.material_density_kgm3[t.material[i] as usize];
        let mat = if t.material[i] == BOULDER {
            boulder
        } else {
            matrix
        };
        let h = h_factor * (m / rho).cbrt();
        p.push(t.positions_m[i], [0.0; 3], m, rho, 0.0, h, mat);
    }
    let site_m = spec
        .boulder_free_zone
        .as_ref()
        .map(|z| z.centre_m)
        .or(spec.grading.as_ref().map(|g| g.centre_m));
    let largest_semi_axis_m = spec.semi_axes_m.iter().copied().fold(0.0, f64::max);
    let near = site_m.map_or_else(Vec::new, |x| t.boulders_near(x, largest_semi_axis_m / 3.0));
    let near_fractions = match site_m {
        Some(x) if !t.boulders.is_empty() => SITE_SPHERES
            .iter()
            .filter_map(|k| {
                let radius_m = k * largest_semi_axis_m;
                t.boulder_fraction_within(x, radius_m)
                    .map(|f| SiteFraction {
                        radius_m,
                        boulder_volume_fraction: f,
                    })
            })
            .collect(),
        _ => Vec::new(),
    };
    let mut largest = near.clone();
    largest.sort_by(|a, b| b.diameter_m.total_cmp(&a.diameter_m));
    largest.truncate(NEAR_SITE_BOULDERS);
    let summary = TargetSummary {
        particle_count: p.len(),
        spacing_m: t.spacing_m,
        finest_spacing_m: t.finest_spacing_m,
        mass_kg: t.mass_kg,
        bulk_density_kgm3: t.bulk_density_kgm3,
        volume_m3: t.volume_m3,
        boulder_volume_fraction: t.boulder_volume_fraction,
        fine_zone_boulder_fraction: t.fine_zone_boulder_fraction,
        boulders: t.boulders.len(),
        dropped_boulders: t.dropped_boulders,
        largest_semi_axis_m,
        site_m,
        boulders_near_site: near.iter().take(NEAR_SITE_BOULDERS).copied().collect(),
        largest_boulders_near_site: largest,
        boulder_fraction_near_site: near_fractions,
    };
    Ok((p, summary))
}
