//! Momentum-enhancement factor β by two methods (physics.md §10; Raducan et al. 2024):
//!
//! - **A (ejecta):** p_ej = Σ_esc m v_∞ v̂, the asymptotic momentum of the escaping material
//!   relative to the bound body; β_A = 1 + |p_ej| / (m |U·Ê|).
//! - **B (target; Bruck Syal et al. 2016):** β_B = (M_bound Δv_cm)·Ê / (m U·Ê), with Δv_cm the
//!   change of the bound centre-of-mass velocity since before the impact (projectile remnants
//!   that stay bound count in M_bound).
//!
//! Ê is the direction of the momentum the target gains from the ejecta, Ê = −p_ej/|p_ej|
//! (physics.md takes Ê ∥ p_ej; both formulas are invariant under Ê → −Ê). With no escaping
//! material Ê falls back to the impact direction Û and β_A = 1.
//! `beta_sd` = |β_A − β_B|, the error bar Raducan et al. 2024 quote.

use super::ejecta::{Classification, ParticleView};
use super::{DiagnosticsError, check_len, check_value, dot, norm, unit};

/// The impact that produced the snapshot.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Impact {
    /// Impactor mass m (kg).
    pub impactor_mass_kg: f64,
    /// Impactor velocity U relative to the target before the impact (m/s, a vector).
    pub impact_velocity_ms: [f64; 3],
    /// Centre-of-mass velocity of the target before the impact (m/s); zero for a target that
    /// was relaxed at rest in the simulation frame.
    pub initial_target_velocity_ms: [f64; 3],
    /// Momentum a projectile representation put into the target beyond m U (kg m/s): an
    /// equivalent impactor that keeps the coupling parameter carries more momentum than the
    /// spacecraft (projectile-resolution.md). β_B subtracts it, so that it counts only the
    /// target's gain from the ejecta. Zero for a resolved projectile.
    pub excess_momentum_kgms: [f64; 3],
}

impl Impact {
    /// Checks m > 0 and a non-zero, finite U.
    pub fn validate(&self) -> Result<(), DiagnosticsError> {
        check_value(
            "impactor_mass_kg",
            self.impactor_mass_kg,
            self.impactor_mass_kg > 0.0,
            "must be > 0",
        )?;
        unit("impact_velocity_ms", self.impact_velocity_ms)?;
        for c in self.initial_target_velocity_ms {
            check_value("initial_target_velocity_ms", c, true, "must be finite")?;
        }
        for c in self.excess_momentum_kgms {
            check_value("excess_momentum_kgms", c, true, "must be finite")?;
        }
        Ok(())
    }
}

/// β by the two methods and the quantities they come from.
#[derive(Clone, Debug, PartialEq)]
pub struct Beta {
    /// β by method A (ejecta momentum).
    pub beta_a: f64,
    /// β by method B (bound centre-of-mass momentum).
    pub beta_b: f64,
    /// |β_A − β_B|.
    pub beta_sd: f64,
    /// Asymptotic momentum of the escaping material p_ej (kg m/s).
    pub ejecta_momentum_kgms: [f64; 3],
    /// Momentum change of the bound material M_bound Δv_cm (kg m/s).
    pub bound_momentum_kgms: [f64; 3],
    /// Unit vector Ê used in both formulas.
    pub e_hat: [f64; 3],
}

/// The asymptotic momentum m v_∞ v̂ of one escaping particle of mass `mass_kg`, velocity
/// `relative_velocity_ms` relative to the bound body and asymptotic speed `asymptotic_speed_ms`
/// (zero when it is at rest relative to the body): its term of p_ej.
pub(crate) fn asymptotic_momentum(
    mass_kg: f64,
    relative_velocity_ms: [f64; 3],
    asymptotic_speed_ms: f64,
) -> [f64; 3] {
    let speed = norm(relative_velocity_ms);
    if speed > 0.0 {
        relative_velocity_ms.map(|v| mass_kg * asymptotic_speed_ms / speed * v)
    } else {
        [0.0; 3]
    }
}

/// β_A, β_B and `beta_sd` of one classified snapshot.
pub fn beta(
    p: &ParticleView,
    c: &Classification,
    impact: &Impact,
) -> Result<Beta, DiagnosticsError> {
    impact.validate()?;
    check_len("classification", p.len(), c.escaping.len())?;
    let mut p_ej = [0.0; 3];
    for i in (0..p.len()).filter(|&i| c.escaping[i]) {
        let pi = asymptotic_momentum(
            p.mass_kg[i],
            c.relative_velocity_ms[i],
            c.asymptotic_speed_ms[i],
        );
        for k in 0..3 {
            p_ej[k] += pi[k];
        }
    }
    let u = impact.impact_velocity_ms;
    let e_hat = if norm(p_ej) > 0.0 {
        let e = unit("ejecta_momentum", p_ej)?;
        [-e[0], -e[1], -e[2]]
    } else {
        unit("impact_velocity_ms", u)?
    };
    let m = impact.impactor_mass_kg;
    let u_e = dot(u, e_hat);
    check_value(
        "impact_velocity_ms·E",
        u_e,
        u_e.abs() > 1e-12 * norm(u),
        "the ejecta momentum must not be perpendicular to the impact velocity",
    )?;
    let beta_a = 1.0 + norm(p_ej) / (m * u_e.abs());
    let v0 = impact.initial_target_velocity_ms;
    let excess = impact.excess_momentum_kgms;
    let p_b = [0, 1, 2].map(|k| c.bound_mass_kg * (c.bound_velocity_ms[k] - v0[k]) - excess[k]);
    let beta_b = dot(p_b, e_hat) / (m * u_e);
    Ok(Beta {
        beta_a,
        beta_b,
        beta_sd: (beta_a - beta_b).abs(),
        ejecta_momentum_kgms: p_ej,
        bound_momentum_kgms: p_b,
        e_hat,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::diagnostics::ejecta::{EscapeSettings, PotentialModel, classify};

    /// A lattice ball of 1e6 kg particles moving so that ball + ejecta carry m·U, and 100
    /// ejecta of 0.01 kg each, 10 km away, leaving along `ejecta_dir` at 2 km/s with a small
    /// symmetric spread. Returns the views' arrays.
    fn impact_state(u: [f64; 3], ejecta_dir: [f64; 3]) -> (Vec<[f64; 3]>, Vec<[f64; 3]>, Vec<f64>) {
        let (mut x, mut v, mut m) = (Vec::new(), Vec::new(), Vec::new());
        for i in -4i32..=4 {
            for j in -4i32..=4 {
                for k in -4i32..=4 {
                    if i * i + j * j + k * k <= 16 {
                        x.push([f64::from(i), f64::from(j), f64::from(k)]);
                        m.push(1e6);
                    }
                }
            }
        }
        let n_ball = x.len();
        let mut p_ej = [0.0; 3];
        for e in 0..100 {
            let phase = f64::from(e) * std::f64::consts::TAU / 100.0;
            let tilt = [0.05 * phase.cos(), 0.05 * phase.sin(), 0.0];
            let d = [0, 1, 2].map(|k| ejecta_dir[k] + tilt[k]);
            x.push([1e4 * d[0], 1e4 * d[1], 1e4 * d[2]]);
            let ve = [0, 1, 2].map(|k| 2000.0 * d[k]);
            v.push(ve);
            m.push(0.01);
            for k in 0..3 {
                p_ej[k] += 0.01 * ve[k];
            }
        }
        let mass_ball = 1e6 * n_ball as f64;
        // Momentum conservation: the ball carries m U − p_ej (impactor mass 1 kg).
        let v_ball = [0, 1, 2].map(|k| (u[k] - p_ej[k]) / mass_ball);
        let mut vel = vec![v_ball; n_ball];
        vel.extend(v);
        (x, vel, m)
    }

    fn betas(u: [f64; 3], dir: [f64; 3]) -> Beta {
        let (x, v, m) = impact_state(u, dir);
        let p = ParticleView {
            position_m: &x,
            velocity_ms: &v,
            mass_kg: &m,
        };
        let c = classify(
            &p,
            &EscapeSettings {
                potential: PotentialModel::PointMass,
                ..EscapeSettings::default()
            },
        )
        .unwrap();
        assert_eq!(c.escaping.iter().filter(|&&e| e).count(), 100);
        let impact = Impact {
            impactor_mass_kg: 1.0,
            impact_velocity_ms: u,
            initial_target_velocity_ms: [0.0; 3],
            excess_momentum_kgms: [0.0; 3],
        };
        beta(&p, &c, &impact).unwrap()
    }

    #[test]
    fn head_on_impact_recovers_analytic_beta() {
        // |p_ej| = 1 kg × 2000 m/s × |(tilt-averaged) direction| = 2000 along +z; m U = 1000
        // along −z, so β = 1 + 2 = 3 by both methods.
        let b = betas([0.0, 0.0, -1000.0], [0.0, 0.0, 1.0]);
        assert!((b.beta_a - 3.0).abs() < 1e-3, "beta_a {}", b.beta_a);
        assert!((b.beta_b - 3.0).abs() < 1e-3, "beta_b {}", b.beta_b);
        assert!(b.beta_sd < 1e-3);
        assert!((b.e_hat[2] + 1.0).abs() < 1e-9);
    }

    #[test]
    fn oblique_impact_projects_on_e_hat() {
        // U 30° off the vertical, ejecta straight up: β = 1 + 2000/(1000 cos 30°).
        let a = 30f64.to_radians();
        let b = betas([1000.0 * a.sin(), 0.0, -1000.0 * a.cos()], [0.0, 0.0, 1.0]);
        let expect = 1.0 + 2.0 / a.cos();
        assert!((b.beta_a - expect).abs() < 1e-3, "{} vs {expect}", b.beta_a);
        assert!((b.beta_b - expect).abs() < 1e-3, "{} vs {expect}", b.beta_b);
    }

    #[test]
    fn method_b_sees_missing_momentum() {
        // Remove half the ball's momentum: β_B drops, β_A does not, beta_sd shows it.
        let u = [0.0, 0.0, -1000.0];
        let (x, mut v, m) = impact_state(u, [0.0, 0.0, 1.0]);
        for vi in v.iter_mut().filter(|vi| vi[2].abs() < 1.0) {
            vi[2] *= 0.5;
        }
        let p = ParticleView {
            position_m: &x,
            velocity_ms: &v,
            mass_kg: &m,
        };
        let c = classify(&p, &EscapeSettings::default()).unwrap();
        let impact = Impact {
            impactor_mass_kg: 1.0,
            impact_velocity_ms: u,
            initial_target_velocity_ms: [0.0; 3],
            excess_momentum_kgms: [0.0; 3],
        };
        let b = beta(&p, &c, &impact).unwrap();
        assert!((b.beta_a - 3.0).abs() < 1e-3);
        assert!((b.beta_b - 1.5).abs() < 1e-3);
        assert!((b.beta_sd - 1.5).abs() < 2e-3);
        let bad = Impact {
            impactor_mass_kg: 0.0,
            ..impact
        };
        assert!(beta(&p, &c, &bad).is_err());
        // A representation that injected 0.5 m U more: β_B loses exactly 0.5, β_A is unchanged.
        let over = Impact {
            excess_momentum_kgms: [0.0, 0.0, -500.0],
            ..impact
        };
        let o = beta(&p, &c, &over).unwrap();
        assert_eq!(o.beta_a, b.beta_a);
        assert!((o.beta_b - (b.beta_b - 0.5)).abs() < 1e-12);
        let bad = Impact {
            excess_momentum_kgms: [f64::NAN, 0.0, 0.0],
            ..impact
        };
        let e = beta(&p, &c, &bad).unwrap_err();
        assert!(e.to_string().contains("excess_momentum_kgms"), "{e}");
    }
}
