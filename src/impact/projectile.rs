//! The DART-equivalent projectile and how it enters a coarse simulation
//! (`projectile-resolution.md`; docs/validation.md "Projectile representation").
//!
//! A 579.4 kg spacecraft is a 0.37 m aluminium sphere, far below the particle spacing of any
//! affordable whole-body resolution (2–7 m here). The projectile is therefore represented by
//! the `k` target particles nearest the impact point, which absorb it at t = 0 and become an
//! "inflated equivalent-mass projectile" (option 2 of the reference) of mass M′ = M_k + m, the
//! target's density ρ′ and radius a′. Two ways to set their velocity:
//!
//! - **`coupling`** (default): the point-source coupling parameter C = a U^μ δ^ν (Holsapple &
//!   Schmidt 1987; Housen & Holsapple 2011) of the equivalent impactor equals DART's:
//!   U′ = U[(m/M′)^{1/3}(δ/ρ′)^{ν−1/3}]^{1/μ}. Late-stage crater and ejecta outcomes depend on
//!   the impactor only through C, so this keeps them unbiased to the accuracy of point-source
//!   theory, but it injects a momentum M′U′ ≠ mU and less energy than ½mU². β by the ejecta
//!   method is unaffected (it counts ejecta only); the target method subtracts the excess
//!   momentum M′U′ − mU, which [`Deposition::injected_momentum_kgms`] records.
//! - **`merger`**: a perfectly inelastic merger: the particles' common velocity change carries mU
//!   exactly and the lost kinetic energy becomes their internal energy, so mass, momentum and
//!   energy are exactly DART's. At fixed momentum C falls by (a′/a)^{1−3μ}(δ/ρ′)^{μ−ν}, and in a
//!   porous target the heat, deposited without compression, does no work (P-α compacts the
//!   heated particles to an expanded, pressure-free solid), so this biases β and the ejected mass
//!   low; it is kept for comparison.
//!
//! On a target graded about the impact point (`target::graded`) the k particles are the small
//! ones of the refined core, so the equivalent impactor approaches DART itself (k = 4 particles
//! of 0.44 m at 1 760 kg/m³ weigh 579 kg). The resolution study in docs/validation.md (§7 for
//! uniform presets, §8 for graded targets) shows how the outcome depends on this.

use crate::sph::particles::Particles;

/// How the projectile enters the simulation (see the module docs).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Deserialize, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Representation {
    /// Equivalent impactor with DART's point-source coupling parameter.
    #[default]
    Coupling,
    /// Perfectly inelastic merger (exact mass, momentum and energy).
    Merger,
}

fn default_mu() -> f64 {
    0.41
}

fn default_nu() -> f64 {
    0.4
}

fn default_deposition_particles() -> usize {
    4
}

fn default_direction() -> [f64; 3] {
    [0.0, 0.0, -1.0]
}

/// `[impact]` of a scenario: the projectile.
#[derive(Clone, Debug, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct ProjectileSpec {
    /// Projectile mass m (kg).
    pub mass_kg: f64,
    /// Impact speed U (m/s) relative to the target at rest.
    pub speed_ms: f64,
    /// Direction of the projectile velocity (normalised here); default straight down, −z.
    #[serde(default = "default_direction")]
    pub direction: [f64; 3],
    /// Impact point (m). Default: the target particle farthest along −direction, i.e. the
    /// surface point a projectile aimed at the centre of the body first meets.
    #[serde(default)]
    pub impact_point_m: Option<[f64; 3]>,
    /// Representation: `coupling` (default) or `merger`.
    #[serde(default)]
    pub representation: Representation,
    /// Point-source velocity exponent μ of the coupling parameter (Housen & Holsapple 2011
    /// "sand": 0.41, physics.md §11, unverified).
    #[serde(default = "default_mu")]
    pub coupling_mu: f64,
    /// Point-source density exponent ν (Housen & Holsapple 2011 "sand": 0.4).
    #[serde(default = "default_nu")]
    pub coupling_nu: f64,
    /// Number k of target particles the projectile merges with (nearest to the impact point).
    #[serde(default = "default_deposition_particles")]
    pub deposition_particles: usize,
    /// Projectile material density δ (kg/m³), only for the equivalent radius in the summary
    /// (aluminium, 2700 by default).
    #[serde(default = "default_projectile_density")]
    pub density_kgm3: f64,
}

fn default_projectile_density() -> f64 {
    2700.0
}

/// What [`deposit`] did (written to `summary.toml`).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Deposition {
    /// Mass m of the real projectile (kg), which normalises β. `None` in setups written before
    /// 2026-12-21, which did not record it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub projectile_mass_kg: Option<f64>,
    /// Speed U of the real projectile (m/s), along `direction`. `None` before 2026-12-21.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub projectile_speed_ms: Option<f64>,
    /// Indices of the particles that absorbed the projectile.
    pub particles: Vec<usize>,
    /// Their mass before the merger (kg).
    pub absorbing_mass_kg: f64,
    /// Impact point used (m).
    pub impact_point_m: [f64; 3],
    /// Unit direction of U.
    pub direction: [f64; 3],
    /// Radius of the real projectile (m): (3m/(4πδ))^{1/3}.
    pub projectile_radius_m: f64,
    /// Radius a′ of a sphere of target material with the absorbing mass (m): the size of the
    /// equivalent inflated projectile.
    pub equivalent_radius_m: f64,
    /// Density of the equivalent projectile (kg/m³): absorbing mass / volume of radius a′.
    pub equivalent_density_kgm3: f64,
    /// Point-source estimate of the coupling-parameter ratio C′/C = (a′/a)^{1−3μ}(δ/ρ′)^{μ−ν}
    /// (μ = 0.41, ν = 0.4) at fixed momentum.
    pub coupling_ratio: f64,
    /// Velocity change of the absorbing particles (m/s).
    pub velocity_change_ms: f64,
    /// Momentum the representation put into the target (kg m/s): m U for `merger`, M′U′ for
    /// `coupling`; the target method of β subtracts the excess over m U.
    pub injected_momentum_kgms: [f64; 3],
    /// Specific internal energy added to them (J/kg).
    pub specific_energy_jkg: f64,
}

/// A projectile specification that cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ProjectileError {
    /// A value is out of range.
    #[error("impact.{key} = {value}: {requirement}")]
    Invalid {
        /// Key under `[impact]`.
        key: &'static str,
        /// Offending value, as written.
        value: String,
        /// What it must satisfy.
        requirement: &'static str,
    },
}

impl Deposition {
    /// Kinetic energy the representation put into the absorbing particles (J), ½M′Δv² for
    /// particles at rest.
    pub fn injected_kinetic_energy_j(&self) -> f64 {
        let m: f64 = self
            .injected_momentum_kgms
            .iter()
            .map(|p| p * p)
            .sum::<f64>()
            .sqrt();
        0.5 * m * self.velocity_change_ms
    }
}

impl ProjectileSpec {
    /// Checks m, U, δ > 0, a non-zero direction and 1 ≤ k.
    pub fn validate(&self) -> Result<(), ProjectileError> {
        let bad = |key, value: String, requirement| {
            Err(ProjectileError::Invalid {
                key,
                value,
                requirement,
            })
        };
        for (key, v) in [
            ("mass_kg", self.mass_kg),
            ("speed_ms", self.speed_ms),
            ("density_kgm3", self.density_kgm3),
            ("coupling_mu", self.coupling_mu),
            ("coupling_nu", self.coupling_nu),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return bad(key, v.to_string(), "must be finite and > 0");
            }
        }
        let d = self.direction;
        let n = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
        if !(n.is_finite() && n > 0.0) {
            return bad(
                "direction",
                format!("{d:?}"),
                "must be a finite non-zero vector",
            );
        }
        if let Some(p) = self.impact_point_m
            && p.iter().any(|v| !v.is_finite())
        {
            return bad("impact_point_m", format!("{p:?}"), "must be finite");
        }
        if self.deposition_particles == 0 {
            return bad("deposition_particles", "0".into(), "must be >= 1");
        }
        Ok(())
    }

    /// Unit direction of U.
    pub fn unit_direction(&self) -> [f64; 3] {
        let d = self.direction;
        let n = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
        d.map(|v| v / n)
    }

    /// Projectile velocity U (m/s, a vector).
    pub fn velocity_ms(&self) -> [f64; 3] {
        self.unit_direction().map(|v| v * self.speed_ms)
    }
}

/// Merges the projectile into the `k` target particles nearest the impact point (ties by
/// index): mass, momentum and total energy are conserved exactly. `p` must not be empty.
pub fn deposit(p: &mut Particles, spec: &ProjectileSpec) -> Deposition {
    let dir = spec.unit_direction();
    let n = p.len();
    let point = spec.impact_point_m.unwrap_or_else(|| {
        // The particle farthest along −U: first met by a projectile aimed at the centre.
        let far = (0..n)
            .max_by(|&a, &b| {
                let da = -dot(p.position_m[a], dir);
                let db = -dot(p.position_m[b], dir);
                da.total_cmp(&db).then(b.cmp(&a))
            })
            .unwrap_or(0);
        p.position_m[far]
    });
    let mut order: Vec<usize> = (0..n).collect();
    let d2 = |i: usize| {
        let x = p.position_m[i];
        (0..3).map(|k| (x[k] - point[k]).powi(2)).sum::<f64>()
    };
    order.sort_by(|&a, &b| d2(a).total_cmp(&d2(b)).then(a.cmp(&b)));
    let k = spec.deposition_particles.min(n);
    let chosen: Vec<usize> = order[..k].to_vec();

    let m = spec.mass_kg;
    let u = spec.velocity_ms();
    let m_abs: f64 = chosen.iter().map(|&i| p.mass_kg[i]).sum();
    let v_abs: f64 = chosen
        .iter()
        .map(|&i| p.mass_kg[i] / p.density_kgm3[i])
        .sum();
    let rho_abs = m_abs / v_abs;
    let dm = m / k as f64;
    let m_after = m_abs + m;
    let a = (3.0 * m / (4.0 * std::f64::consts::PI * spec.density_kgm3)).cbrt();
    let a_eq = (3.0 * m_after / (4.0 * std::f64::consts::PI * rho_abs)).cbrt();
    let (mu, nu) = (spec.coupling_mu, spec.coupling_nu);
    // Velocity change and heat per unit mass of the absorbing particles.
    let (dv, du, injected, coupling_ratio) = match spec.representation {
        Representation::Coupling => {
            // C′ = C: (M′/m)^{1/3}(ρ′/δ)^{ν−1/3}(U′/U)^μ = 1.
            let ratio = ((m / m_after).cbrt() * (spec.density_kgm3 / rho_abs).powf(nu - 1.0 / 3.0))
                .powf(1.0 / mu);
            let dv = u.map(|c| c * ratio);
            (dv, 0.0, dv.map(|c| c * m_after), 1.0)
        }
        Representation::Merger => {
            // Before: Σ m_j v_j + m U; after: every absorbing particle gets the same Δv and m/k
            // more mass: Σ (m_j + dm)(v_j + Δv) = P_before.
            let mut p_before = u.map(|c| m * c);
            let mut ke_before = 0.5 * m * dot(u, u);
            let mut carried = [0.0; 3];
            let mut ke_after = 0.0;
            for &i in &chosen {
                let v = p.velocity_ms[i];
                for (c, vc) in p_before.iter_mut().zip(v) {
                    *c += p.mass_kg[i] * vc;
                }
                ke_before += 0.5 * p.mass_kg[i] * dot(v, v);
                for (c, vc) in carried.iter_mut().zip(v) {
                    *c += (p.mass_kg[i] + dm) * vc;
                }
            }
            let dv = [0, 1, 2].map(|c| (p_before[c] - carried[c]) / m_after);
            for &i in &chosen {
                let v: [f64; 3] = std::array::from_fn(|c| p.velocity_ms[i][c] + dv[c]);
                ke_after += 0.5 * (p.mass_kg[i] + dm) * dot(v, v);
            }
            // The merger's kinetic-energy loss is heat, shared per unit mass.
            let du = (ke_before - ke_after).max(0.0) / m_after;
            let ratio =
                (a_eq / a).powf(1.0 - 3.0 * mu) * (spec.density_kgm3 / rho_abs).powf(mu - nu);
            (dv, du, u.map(|c| c * m), ratio)
        }
    };
    for &i in &chosen {
        // Density follows the added mass at fixed volume; the projectile's mass arrives cold,
        // so the particle's own internal energy is spread over its new mass.
        let grown = (p.mass_kg[i] + dm) / p.mass_kg[i];
        p.density_kgm3[i] *= grown;
        p.internal_energy_jkg[i] = p.internal_energy_jkg[i] / grown + du;
        p.mass_kg[i] += dm;
        for (v, d) in p.velocity_ms[i].iter_mut().zip(dv) {
            *v += d;
        }
    }
    Deposition {
        projectile_mass_kg: Some(m),
        projectile_speed_ms: Some(spec.speed_ms),
        particles: chosen,
        absorbing_mass_kg: m_abs,
        impact_point_m: point,
        direction: dir,
        projectile_radius_m: a,
        equivalent_radius_m: a_eq,
        equivalent_density_kgm3: rho_abs,
        coupling_ratio,
        velocity_change_ms: dot(dv, dv).sqrt(),
        injected_momentum_kgms: injected,
        specific_energy_jkg: du,
    }
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn block() -> Particles {
        let mut p = Particles::default();
        for i in 0..5 {
            for j in 0..5 {
                for k in 0..5 {
                    let x = [i as f64, j as f64, k as f64];
                    p.push(x, [0.01 * i as f64, 0.0, 0.0], 1000.0, 2000.0, 5.0, 1.3, 0);
                }
            }
        }
        p
    }

    /// A 10 kg projectile at 6 km/s along `direction`, merged into 4 particles.
    fn spec(direction: [f64; 3], representation: Representation) -> ProjectileSpec {
        ProjectileSpec {
            mass_kg: 10.0,
            speed_ms: 6000.0,
            direction,
            impact_point_m: None,
            representation,
            deposition_particles: 4,
            density_kgm3: 2700.0,
            coupling_mu: 0.41,
            coupling_nu: 0.4,
        }
    }

    fn totals(p: &Particles) -> ([f64; 3], f64, f64) {
        let mut mom = [0.0; 3];
        let (mut e, mut m) = (0.0, 0.0);
        for i in 0..p.len() {
            let v = p.velocity_ms[i];
            for c in 0..3 {
                mom[c] += p.mass_kg[i] * v[c];
            }
            e += p.mass_kg[i] * (0.5 * dot(v, v) + p.internal_energy_jkg[i]);
            m += p.mass_kg[i];
        }
        (mom, e, m)
    }

    #[test]
    fn merger_conserves_mass_momentum_and_energy() {
        let spec = spec([0.3, 0.0, -1.0], Representation::Merger);
        spec.validate().unwrap();
        let mut p = block();
        let (m0, e0, mass0) = totals(&p);
        let d = deposit(&mut p, &spec);
        let (m1, e1, mass1) = totals(&p);
        let u = spec.velocity_ms();
        for c in 0..3 {
            assert!((m1[c] - m0[c] - 10.0 * u[c]).abs() < 1e-9 * 6e4, "{m1:?}");
        }
        let e_proj = 0.5 * 10.0 * 6000.0f64.powi(2);
        assert!((e1 - e0 - e_proj).abs() < 1e-9 * e_proj, "{e1} {e0}");
        assert!((mass1 - mass0 - 10.0).abs() < 1e-9);
        assert_eq!(d.particles.len(), 4);
        // The default impact point is on the top face (z = 4), the face hit by a −z projectile.
        assert_eq!(d.impact_point_m[2], 4.0);
        // Nearly all of the energy is heat: Δv ≈ mU/M.
        assert!((d.velocity_change_ms - 10.0 * 6000.0 / 4010.0).abs() < 0.05);
        assert!(d.coupling_ratio < 1.0);
        assert_eq!(d.injected_momentum_kgms, u.map(|c| 10.0 * c));
    }

    #[test]
    fn coupling_representation_keeps_the_coupling_parameter() {
        let spec = spec([0.0, 0.0, -1.0], Representation::Coupling);
        let mut p = block();
        let (_, e0, _) = totals(&p);
        let d = deposit(&mut p, &spec);
        // C = a U^μ δ^ν with a = (3M/4πδ)^{1/3}: equal for DART and the equivalent impactor.
        let c = |mass: f64, speed: f64, density: f64| {
            (3.0 * mass / (4.0 * std::f64::consts::PI * density)).cbrt()
                * speed.powf(0.41)
                * density.powf(0.4)
        };
        let c_dart = c(10.0, 6000.0, 2700.0);
        let c_eq = c(4010.0, d.velocity_change_ms, d.equivalent_density_kgm3);
        assert!((c_eq / c_dart - 1.0).abs() < 1e-12, "{c_eq} vs {c_dart}");
        assert_eq!(d.specific_energy_jkg, 0.0);
        assert!((d.injected_momentum_kgms[2] + 4010.0 * d.velocity_change_ms).abs() < 1e-6);
        // The equivalent impactor carries less energy than the real one.
        let (_, e1, _) = totals(&p);
        assert!(e1 - e0 < 0.5 * 10.0 * 6000.0f64.powi(2));
    }

    #[test]
    fn bad_values_name_the_key() {
        let mut spec = spec([0.0; 3], Representation::Coupling);
        assert!(
            spec.validate()
                .unwrap_err()
                .to_string()
                .contains("impact.direction")
        );
        spec.direction = [0.0, 0.0, -1.0];
        spec.mass_kg = -1.0;
        assert!(
            spec.validate()
                .unwrap_err()
                .to_string()
                .contains("impact.mass_kg")
        );
    }
}
