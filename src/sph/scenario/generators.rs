//! Built-in initial conditions: lattice in a box/sphere/ellipsoid/annulus, 1D shock tube, blast.

use serde::{Deserialize, Serialize};

use super::ScenarioError;
use crate::sph::kernel::{Kernel, KernelKind};
use crate::sph::particles::Particles;

/// Generator failure: an invalid key (relative to the block) or a particle-file error.
#[derive(Debug)]
pub(crate) enum GenError {
    /// (key, message).
    Invalid(String, String),
    /// Error reading a particle file.
    File(ScenarioError),
}

type Check = Result<(), (String, String)>;

fn positive(prefix: &str, key: &str, v: f64) -> Check {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err((
            format!("{prefix}.{key}"),
            format!("{v} must be finite and > 0"),
        ))
    }
}

fn non_negative(prefix: &str, key: &str, v: f64) -> Check {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err((
            format!("{prefix}.{key}"),
            format!("{v} must be finite and ≥ 0"),
        ))
    }
}

fn finite3(prefix: &str, key: &str, v: &[f64; 3]) -> Check {
    if v.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err((format!("{prefix}.{key}"), format!("{v:?} must be finite")))
    }
}

/// Lattice region (`region = { shape = "box", … }`); only the first `dimension` coordinates are
/// used.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "shape", rename_all = "kebab-case", deny_unknown_fields)]
pub enum Region {
    /// Axis-aligned box; lattice points at cell centres `min + (i + ½)Δ`.
    Box {
        /// Lower corner, m.
        min_m: [f64; 3],
        /// Upper corner, m.
        max_m: [f64; 3],
    },
    /// Sphere; lattice points `center + iΔ` inside it.
    Sphere {
        /// Centre, m.
        center_m: [f64; 3],
        /// Radius, m.
        radius_m: f64,
    },
    /// Axis-aligned ellipsoid; lattice points `center + iΔ` inside it.
    Ellipsoid {
        /// Centre, m.
        center_m: [f64; 3],
        /// Semi-axes along x, y, z, m.
        semi_axes_m: [f64; 3],
    },
    /// Annulus (2D; in 3D a spherical shell, in 1D two segments): lattice points
    /// `center + iΔ` with `inner_radius_m ≤ |x − center| < outer_radius_m`, a square lattice
    /// cut to the ring as in the colliding-rings test (Gray, Monaghan & Swift 2001). Points on
    /// the outer circle are left out (as in the PySPH rings example): each would stick out of
    /// the rim as a lone tip with three neighbours, and two rings colliding tip to tip pinch
    /// those two particles off.
    Annulus {
        /// Centre, m.
        center_m: [f64; 3],
        /// Inner radius (0 gives a full disc), m.
        inner_radius_m: f64,
        /// Outer radius, m.
        outer_radius_m: f64,
    },
}

impl Region {
    fn validate(&self, prefix: &str, dim: usize) -> Check {
        let p = format!("{prefix}.region");
        match self {
            Region::Box { min_m, max_m } => {
                finite3(&p, "min_m", min_m)?;
                finite3(&p, "max_m", max_m)?;
                for a in 0..dim {
                    if max_m[a] <= min_m[a] {
                        return Err((format!("{p}.max_m"), format!("max_m[{a}] ≤ min_m[{a}]")));
                    }
                }
                Ok(())
            }
            Region::Sphere { center_m, radius_m } => {
                finite3(&p, "center_m", center_m)?;
                positive(&p, "radius_m", *radius_m)
            }
            Region::Ellipsoid {
                center_m,
                semi_axes_m,
            } => {
                finite3(&p, "center_m", center_m)?;
                for (a, &s) in semi_axes_m.iter().enumerate().take(dim) {
                    positive(&p, &format!("semi_axes_m[{a}]"), s)?;
                }
                Ok(())
            }
            Region::Annulus {
                center_m,
                inner_radius_m,
                outer_radius_m,
            } => {
                finite3(&p, "center_m", center_m)?;
                non_negative(&p, "inner_radius_m", *inner_radius_m)?;
                positive(&p, "outer_radius_m", *outer_radius_m)?;
                if outer_radius_m <= inner_radius_m {
                    return Err((
                        format!("{p}.outer_radius_m"),
                        format!("{outer_radius_m} must exceed inner_radius_m = {inner_radius_m}"),
                    ));
                }
                Ok(())
            }
        }
    }

    /// Lattice points of spacing `dx` in the first `dim` coordinates (the others stay 0), in
    /// x-fastest order.
    fn points(&self, dim: usize, dx: f64) -> Vec<[f64; 3]> {
        let (lo, count, center_inside): LatticeFrame = match self {
            Region::Box { min_m, max_m } => {
                let mut lo = [0.0; 3];
                let mut n = [1i64; 3];
                for a in 0..dim {
                    lo[a] = min_m[a] + 0.5 * dx;
                    n[a] = ((max_m[a] - min_m[a]) / dx + 1e-9).floor() as i64;
                }
                (lo, n, None)
            }
            Region::Sphere { center_m, radius_m } => {
                let axes = [*radius_m; 3];
                Self::centred(dim, dx, center_m, &axes)
            }
            Region::Ellipsoid {
                center_m,
                semi_axes_m,
            } => Self::centred(dim, dx, center_m, semi_axes_m),
            // The disc of the outer radius; the hole is cut out below.
            Region::Annulus {
                center_m,
                outer_radius_m,
                ..
            } => Self::centred(dim, dx, center_m, &[*outer_radius_m; 3]),
        };
        let mut out = Vec::new();
        for k in 0..count[2] {
            for j in 0..count[1] {
                for i in 0..count[0] {
                    let idx = [i, j, k];
                    let mut x = [0.0; 3];
                    for a in 0..dim {
                        x[a] = lo[a] + idx[a] as f64 * dx;
                    }
                    if let Some((c, ax)) = &center_inside {
                        let s: f64 = (0..dim).map(|a| ((x[a] - c[a]) / ax[a]).powi(2)).sum();
                        if s > 1.0 + 1e-12 {
                            continue;
                        }
                    }
                    out.push(x);
                }
            }
        }
        if let Region::Annulus {
            center_m,
            inner_radius_m,
            outer_radius_m,
        } = self
        {
            // Relative slack so that points on a circle count as on it despite rounding.
            let inner2 = inner_radius_m * inner_radius_m * (1.0 - 1e-12);
            let outer2 = outer_radius_m * outer_radius_m * (1.0 - 1e-12);
            out.retain(|x| {
                let r2 = (0..dim).map(|a| (x[a] - center_m[a]).powi(2)).sum::<f64>();
                (inner2..outer2).contains(&r2)
            });
        }
        out
    }

    fn centred(dim: usize, dx: f64, c: &[f64; 3], axes: &[f64; 3]) -> LatticeFrame {
        let mut lo = [0.0; 3];
        let mut n = [1i64; 3];
        for a in 0..dim {
            let k = (axes[a] / dx).floor() as i64;
            lo[a] = c[a] - k as f64 * dx;
            n[a] = 2 * k + 1;
        }
        (lo, n, Some((*c, *axes)))
    }
}

/// First lattice point, points per axis, and (centre, semi-axes) of an ellipsoidal cut.
type LatticeFrame = ([f64; 3], [i64; 3], Option<([f64; 3], [f64; 3])>);

fn volume_element(dx: f64, dim: usize) -> f64 {
    dx.powi(dim as i32)
}

/// `type = "lattice"`: a cubic lattice of uniform state.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LatticeSpec {
    /// Material name.
    pub material: String,
    /// Region to fill.
    pub region: Region,
    /// Lattice spacing Δ, m.
    pub spacing_m: f64,
    /// Density, kg/m³ (particle mass ρΔ^d).
    pub density_kgm3: f64,
    /// Specific internal energy, J/kg.
    pub internal_energy_jkg: f64,
    /// Bulk velocity, m/s.
    #[serde(default)]
    pub velocity_ms: [f64; 3],
    /// Prescribed-velocity particles (`fixed = true`): they keep `velocity_ms` and take part
    /// in the SPH sums, so a block at rest is a wall or floor ([`super::Setup::fixed_velocity`]).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub fixed: bool,
}

impl LatticeSpec {
    pub(crate) fn validate(&self, prefix: &str, dim: usize) -> Check {
        self.region.validate(prefix, dim)?;
        positive(prefix, "spacing_m", self.spacing_m)?;
        positive(prefix, "density_kgm3", self.density_kgm3)?;
        non_negative(prefix, "internal_energy_jkg", self.internal_energy_jkg)?;
        finite3(prefix, "velocity_ms", &self.velocity_ms)
    }

    pub(crate) fn generate(
        &self,
        dim: usize,
        h_factor: f64,
        material: u16,
    ) -> Result<Particles, GenError> {
        let mut p = Particles::default();
        let m = self.density_kgm3 * volume_element(self.spacing_m, dim);
        let mut v = [0.0; 3];
        v[..dim].copy_from_slice(&self.velocity_ms[..dim]);
        for x in self.region.points(dim, self.spacing_m) {
            p.push(
                x,
                v,
                m,
                self.density_kgm3,
                self.internal_energy_jkg,
                h_factor * self.spacing_m,
                material,
            );
        }
        Ok(p)
    }
}

/// One side of a shock tube.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TubeState {
    /// Density, kg/m³.
    pub density_kgm3: f64,
    /// Specific internal energy, J/kg.
    pub internal_energy_jkg: f64,
    /// Velocity along x, m/s.
    #[serde(default)]
    pub velocity_ms: f64,
}

/// `type = "shock-tube"` (1D only): equal-mass particles, spacing ∝ 1/ρ on each side.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ShockTubeSpec {
    /// Material name.
    pub material: String,
    /// Left end, m (put it far enough out that the end's rarefaction stays clear of the test).
    pub x_min_m: f64,
    /// Initial discontinuity, m.
    pub x_interface_m: f64,
    /// Right end, m.
    pub x_max_m: f64,
    /// Number of particles left of the interface (sets the resolution).
    pub particles_left: usize,
    /// State for x < x_interface.
    pub left: TubeState,
    /// State for x > x_interface.
    pub right: TubeState,
}

impl ShockTubeSpec {
    pub(crate) fn validate(&self, prefix: &str, dim: usize) -> Check {
        if dim != 1 {
            return Err((
                prefix.to_string(),
                format!("a shock tube is 1D, but run.dimension = {dim}"),
            ));
        }
        if !(self.x_min_m < self.x_interface_m && self.x_interface_m < self.x_max_m) {
            return Err((
                format!("{prefix}.x_interface_m"),
                "need x_min_m < x_interface_m < x_max_m".into(),
            ));
        }
        if self.particles_left == 0 {
            return Err((format!("{prefix}.particles_left"), "must be ≥ 1".into()));
        }
        for (side, s) in [("left", &self.left), ("right", &self.right)] {
            let p = format!("{prefix}.{side}");
            positive(&p, "density_kgm3", s.density_kgm3)?;
            non_negative(&p, "internal_energy_jkg", s.internal_energy_jkg)?;
            if !s.velocity_ms.is_finite() {
                return Err((format!("{p}.velocity_ms"), "must be finite".into()));
            }
        }
        Ok(())
    }

    pub(crate) fn generate(&self, h_factor: f64, material: u16) -> Result<Particles, GenError> {
        let mut p = Particles::default();
        let dx_l = (self.x_interface_m - self.x_min_m) / self.particles_left as f64;
        let m = self.left.density_kgm3 * dx_l;
        for i in 0..self.particles_left {
            let x = self.x_min_m + (i as f64 + 0.5) * dx_l;
            let s = &self.left;
            p.push(
                [x, 0.0, 0.0],
                [s.velocity_ms, 0.0, 0.0],
                m,
                s.density_kgm3,
                s.internal_energy_jkg,
                h_factor * dx_l,
                material,
            );
        }
        let dx_r = m / self.right.density_kgm3;
        let n_right = ((self.x_max_m - self.x_interface_m) / dx_r + 1e-9).floor() as usize;
        for i in 0..n_right {
            let x = self.x_interface_m + (i as f64 + 0.5) * dx_r;
            let s = &self.right;
            p.push(
                [x, 0.0, 0.0],
                [s.velocity_ms, 0.0, 0.0],
                m,
                s.density_kgm3,
                s.internal_energy_jkg,
                h_factor * dx_r,
                material,
            );
        }
        Ok(p)
    }
}

/// `type = "blast"`: a uniform lattice plus `blast_energy_j` deposited around `center_m` with
/// kernel weights of support `deposit_radius_m` (Sedov–Taylor set-up).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BlastSpec {
    /// Material name.
    pub material: String,
    /// Region to fill.
    pub region: Region,
    /// Lattice spacing, m.
    pub spacing_m: f64,
    /// Ambient density, kg/m³.
    pub density_kgm3: f64,
    /// Ambient specific internal energy, J/kg.
    pub background_energy_jkg: f64,
    /// Total energy added, J.
    pub blast_energy_j: f64,
    /// Where the energy goes, m.
    #[serde(default)]
    pub center_m: [f64; 3],
    /// Radius over which the energy is spread (cubic-spline weights), m.
    pub deposit_radius_m: f64,
}

impl BlastSpec {
    pub(crate) fn validate(&self, prefix: &str, dim: usize) -> Check {
        self.region.validate(prefix, dim)?;
        positive(prefix, "spacing_m", self.spacing_m)?;
        positive(prefix, "density_kgm3", self.density_kgm3)?;
        non_negative(prefix, "background_energy_jkg", self.background_energy_jkg)?;
        positive(prefix, "blast_energy_j", self.blast_energy_j)?;
        positive(prefix, "deposit_radius_m", self.deposit_radius_m)?;
        finite3(prefix, "center_m", &self.center_m)
    }

    pub(crate) fn generate(
        &self,
        dim: usize,
        h_factor: f64,
        material: u16,
    ) -> Result<Particles, GenError> {
        let lattice = LatticeSpec {
            material: self.material.clone(),
            region: self.region.clone(),
            spacing_m: self.spacing_m,
            density_kgm3: self.density_kgm3,
            internal_energy_jkg: self.background_energy_jkg,
            velocity_ms: [0.0; 3],
            fixed: false,
        };
        let mut p = lattice.generate(dim, h_factor, material)?;
        let k = Kernel::new(KernelKind::CubicSpline, dim);
        let h = 0.5 * self.deposit_radius_m;
        let w: Vec<f64> = p
            .position_m
            .iter()
            .map(|x| {
                let r2: f64 = (0..dim).map(|a| (x[a] - self.center_m[a]).powi(2)).sum();
                k.w(r2.sqrt(), h)
            })
            .collect();
        let norm: f64 = w.iter().zip(&p.mass_kg).map(|(w, m)| w * m).sum();
        if norm <= 0.0 {
            return Err(GenError::Invalid(
                "deposit_radius_m".into(),
                format!(
                    "no particle lies within {} m of center_m; increase deposit_radius_m",
                    self.deposit_radius_m
                ),
            ));
        }
        for (u, w) in p.internal_energy_jkg.iter_mut().zip(&w) {
            *u += self.blast_energy_j * w / norm;
        }
        Ok(p)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn regions_fill_the_right_volume() {
        let dx = 0.05;
        let sphere = Region::Sphere {
            center_m: [0.0; 3],
            radius_m: 0.5,
        };
        let n = sphere.points(3, dx).len() as f64;
        let expect = 4.0 / 3.0 * std::f64::consts::PI * 0.125 / dx.powi(3);
        assert!((n / expect - 1.0).abs() < 0.02, "{n} vs {expect}");
        let ell = Region::Ellipsoid {
            center_m: [1.0, 0.0, 0.0],
            semi_axes_m: [0.5, 0.25, 0.2],
        };
        let n = ell.points(3, dx).len() as f64;
        let expect = 4.0 / 3.0 * std::f64::consts::PI * 0.5 * 0.25 * 0.2 / dx.powi(3);
        assert!((n / expect - 1.0).abs() < 0.05, "{n} vs {expect}");
        let b = Region::Box {
            min_m: [0.0, 0.0, -9.0],
            max_m: [1.0, 0.5, 9.0],
        };
        let pts = b.points(2, dx);
        assert_eq!(pts.len(), 20 * 10);
        assert!(pts.iter().all(|x| x[2] == 0.0));
        assert!((pts[0][0] - 0.025).abs() < 1e-15);
    }

    #[test]
    fn annulus_is_the_lattice_between_the_radii() {
        let dx = 0.1;
        let ring = Region::Annulus {
            center_m: [-4.2, 0.0, 0.0],
            inner_radius_m: 3.0,
            outer_radius_m: 4.0,
        };
        let pts = ring.points(2, dx);
        // Area π(4² − 3²) = 7π over Δ² = 0.01: 2199 cells.
        let expect = 7.0 * std::f64::consts::PI / (dx * dx);
        assert!(
            (pts.len() as f64 / expect - 1.0).abs() < 0.01,
            "{} vs {expect}",
            pts.len()
        );
        // Mirror symmetric about both axes through the centre, so the count is a multiple of 4
        // (no lattice point lies on the axes' crossing, which is in the hole).
        assert_eq!(pts.len() % 4, 0);
        for x in &pts {
            let r = ((x[0] + 4.2).powi(2) + x[1].powi(2)).sqrt();
            assert!((3.0 - 1e-9..=4.0 + 1e-9).contains(&r), "r = {r}");
            assert_eq!(x[2], 0.0);
        }
        // Lattice points on the inner circle are kept, those on the outer one left out.
        let on_axis = |xe: f64| {
            pts.iter()
                .any(|x| (x[0] - xe).abs() < 1e-9 && x[1].abs() < 1e-9)
        };
        assert!(on_axis(-7.2) && on_axis(-1.2));
        assert!(!on_axis(-8.2) && !on_axis(-0.2));
        assert!(on_axis(-8.1) && on_axis(-0.3));
        // A zero inner radius is the full disc less its rim points; the radii are checked.
        let disc = Region::Annulus {
            center_m: [0.0; 3],
            inner_radius_m: 0.0,
            outer_radius_m: 0.55,
        };
        let sphere = Region::Sphere {
            center_m: [0.0; 3],
            radius_m: 0.55,
        };
        assert_eq!(disc.points(2, dx), sphere.points(2, dx));
        let bad = Region::Annulus {
            center_m: [0.0; 3],
            inner_radius_m: 2.0,
            outer_radius_m: 1.0,
        };
        let (key, msg) = bad.validate("initial[0]", 2).unwrap_err();
        assert_eq!(key, "initial[0].region.outer_radius_m");
        assert!(msg.contains("inner_radius_m"), "{msg}");
        let neg = Region::Annulus {
            center_m: [0.0; 3],
            inner_radius_m: -1.0,
            outer_radius_m: 1.0,
        };
        assert_eq!(
            neg.validate("b", 2).unwrap_err().0,
            "b.region.inner_radius_m"
        );
    }

    #[test]
    fn blast_deposits_exactly_the_blast_energy() {
        let spec = BlastSpec {
            material: "gas".into(),
            region: Region::Box {
                min_m: [-0.5; 3],
                max_m: [0.5; 3],
            },
            spacing_m: 0.1,
            density_kgm3: 1.0,
            background_energy_jkg: 1e-5,
            blast_energy_j: 1.0,
            center_m: [0.0; 3],
            deposit_radius_m: 0.2,
        };
        let p = spec.generate(3, 1.2, 0).unwrap();
        let total: f64 = p
            .mass_kg
            .iter()
            .zip(&p.internal_energy_jkg)
            .map(|(m, u)| m * u)
            .sum();
        let background = 1e-5 * p.mass_kg.iter().sum::<f64>();
        assert!((total - background - 1.0).abs() < 1e-12, "{total}");
        let hot = p.internal_energy_jkg.iter().filter(|&&u| u > 1e-3).count();
        assert!((8..=64).contains(&hot), "{hot} hot particles");
    }
}
