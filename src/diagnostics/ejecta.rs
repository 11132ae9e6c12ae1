//! Which material escapes the target, and the mass budgets: ejected mass (faster than the local
//! escape speed) and displaced mass (bound material moved more than a threshold).
//!
//! A particle escapes when its specific orbital energy relative to the bound body is positive,
//! ½|v − v_cm|² + Φ(x) > 0, and it is not moving towards the body, (x − x_cm)·(v − v_cm) ≥ 0.
//! Here v_cm and x_cm are the centre-of-mass velocity and position of the bound mass and Φ the
//! gravitational potential of the bound mass at the particle (physics.md §10). The direction
//! condition keeps out material that is faster than escape but heading into the target, where
//! it will stop: in impact runs, surface particles pulled back at 0.1–0.2 m/s by the tension
//! limit in the late stage (docs/diagnostics.md §2). Because the bound set defines Φ, x_cm and
//! v_cm, the split is iterated from "everything bound" until it no longer changes. The local
//! escape speed is v_esc = √(−2Φ) and the asymptotic speed of an escaping particle
//! v_∞ = √(|v − v_cm|² − v_esc²).

use super::{DiagnosticsError, check_len, check_value, dot};
use crate::sph::gravity::{G_SI, GravitySettings, Octree};

/// How the potential of the bound mass is evaluated at each particle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PotentialModel {
    /// Φ = −G M_bound / |x − x_cm|: cheap; deeper than the true potential inside the body, so
    /// it errs towards "bound" for material still inside the target.
    PointMass,
    /// Φ summed over the bound particles with the Barnes–Hut octree of `crate::sph::gravity`
    /// (quadrupole, opening angle θ, uniform-sphere softening ε in m): the field of the real,
    /// possibly deformed body.
    Tree {
        /// Opening angle θ in (0, 1].
        opening_angle: f64,
        /// Softening length ε (m), ≥ 0.
        softening_m: f64,
    },
}

/// Settings of the bound/escaping split.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EscapeSettings {
    /// Potential of the bound mass.
    pub potential: PotentialModel,
    /// Gravitational constant (m³ kg⁻¹ s⁻²).
    pub g: f64,
    /// Largest number of re-classifications (the split usually settles in 2–4).
    pub max_iterations: usize,
}

impl Default for EscapeSettings {
    fn default() -> Self {
        EscapeSettings {
            potential: PotentialModel::Tree {
                opening_angle: 0.5,
                softening_m: 0.0,
            },
            g: G_SI,
            max_iterations: 50,
        }
    }
}

/// Plain per-particle arrays of one snapshot.
#[derive(Clone, Copy, Debug)]
pub struct ParticleView<'a> {
    /// Positions (m).
    pub position_m: &'a [[f64; 3]],
    /// Velocities (m/s), in the frame in which the target was initially at rest.
    pub velocity_ms: &'a [[f64; 3]],
    /// Masses (kg).
    pub mass_kg: &'a [f64],
}

impl ParticleView<'_> {
    /// Number of particles.
    pub fn len(&self) -> usize {
        self.mass_kg.len()
    }

    /// True when there are no particles.
    pub fn is_empty(&self) -> bool {
        self.mass_kg.is_empty()
    }

    /// Checks matching lengths, finite values and positive masses.
    pub fn validate(&self) -> Result<(), DiagnosticsError> {
        let n = self.len();
        check_len("position_m", n, self.position_m.len())?;
        check_len("velocity_ms", n, self.velocity_ms.len())?;
        if n == 0 {
            return Err(DiagnosticsError::Empty("the snapshot has no particles"));
        }
        for i in 0..n {
            check_value(
                "mass_kg",
                self.mass_kg[i],
                self.mass_kg[i] > 0.0,
                "must be > 0",
            )?;
            for k in 0..3 {
                check_value("position_m", self.position_m[i][k], true, "must be finite")?;
                check_value(
                    "velocity_ms",
                    self.velocity_ms[i][k],
                    true,
                    "must be finite",
                )?;
            }
        }
        Ok(())
    }
}

/// Result of the bound/escaping split.
#[derive(Clone, Debug, PartialEq)]
pub struct Classification {
    /// True for particles whose orbital energy relative to the bound body is positive.
    pub escaping: Vec<bool>,
    /// Local escape speed √(−2Φ) (m/s) at every particle (infinite at a point-mass centre).
    pub escape_speed_ms: Vec<f64>,
    /// Velocity relative to the bound centre of mass, v − v_cm (m/s).
    pub relative_velocity_ms: Vec<[f64; 3]>,
    /// Asymptotic speed v_∞ (m/s) of escaping particles, 0 for bound ones.
    pub asymptotic_speed_ms: Vec<f64>,
    /// Total bound mass (kg).
    pub bound_mass_kg: f64,
    /// Centre of mass of the bound material (m).
    pub bound_centre_m: [f64; 3],
    /// Centre-of-mass velocity of the bound material (m/s).
    pub bound_velocity_ms: [f64; 3],
    /// Number of classifications done.
    pub iterations: usize,
    /// Whether the split stopped changing within `max_iterations`.
    pub converged: bool,
}

/// Mass, centre of mass and centre-of-mass velocity of the selected particles (index order).
fn moments(p: &ParticleView, selected: &[bool]) -> (f64, [f64; 3], [f64; 3]) {
    let (mut m, mut mx, mut mv) = (0.0, [0.0; 3], [0.0; 3]);
    for i in (0..p.len()).filter(|&i| selected[i]) {
        let mi = p.mass_kg[i];
        m += mi;
        for k in 0..3 {
            mx[k] += mi * p.position_m[i][k];
            mv[k] += mi * p.velocity_ms[i][k];
        }
    }
    (m, mx.map(|c| c / m), mv.map(|c| c / m))
}

/// Splits the particles into bound and escaping material (see the module docs).
pub fn classify(p: &ParticleView, s: &EscapeSettings) -> Result<Classification, DiagnosticsError> {
    p.validate()?;
    check_value("g", s.g, s.g > 0.0, "must be > 0")?;
    if let PotentialModel::Tree {
        opening_angle,
        softening_m,
    } = s.potential
    {
        check_value(
            "opening_angle",
            opening_angle,
            opening_angle > 0.0 && opening_angle <= 1.0,
            "must be in (0, 1]",
        )?;
        check_value(
            "softening_m",
            softening_m,
            softening_m >= 0.0,
            "must be >= 0",
        )?;
    }
    let n = p.len();
    let mut bound = vec![true; n];
    let mut iterations = 0;
    let mut converged = false;
    let mut potential = vec![0.0; n];
    let (mut m_b, mut x_cm, mut v_cm) = moments(p, &bound);
    while iterations < s.max_iterations.max(1) {
        iterations += 1;
        potential = bound_potential(p, &bound, m_b, x_cm, s);
        let next: Vec<bool> = (0..n)
            .map(|i| {
                let v = [0, 1, 2].map(|k| p.velocity_ms[i][k] - v_cm[k]);
                let r = [0, 1, 2].map(|k| p.position_m[i][k] - x_cm[k]);
                0.5 * dot(v, v) + potential[i] <= 0.0 || dot(r, v) < 0.0
            })
            .collect();
        if !next.iter().any(|&b| b) {
            return Err(DiagnosticsError::Empty(
                "no particle is bound: every particle escapes the others",
            ));
        }
        let changed = next != bound;
        bound = next;
        (m_b, x_cm, v_cm) = moments(p, &bound);
        if !changed {
            converged = true;
            break;
        }
    }
    if !converged {
        // The last re-classification changed the set: refresh Φ so that the reported
        // escape speeds belong to the reported bound set.
        potential = bound_potential(p, &bound, m_b, x_cm, s);
    }
    let relative_velocity_ms: Vec<[f64; 3]> = p
        .velocity_ms
        .iter()
        .map(|v| [v[0] - v_cm[0], v[1] - v_cm[1], v[2] - v_cm[2]])
        .collect();
    let escape_speed_ms: Vec<f64> = potential.iter().map(|&phi| (-2.0 * phi).sqrt()).collect();
    let asymptotic_speed_ms = (0..n)
        .map(|i| {
            if bound[i] {
                0.0
            } else {
                let vr = relative_velocity_ms[i];
                (dot(vr, vr) + 2.0 * potential[i]).max(0.0).sqrt()
            }
        })
        .collect();
    Ok(Classification {
        escaping: bound.iter().map(|&b| !b).collect(),
        escape_speed_ms,
        relative_velocity_ms,
        asymptotic_speed_ms,
        bound_mass_kg: m_b,
        bound_centre_m: x_cm,
        bound_velocity_ms: v_cm,
        iterations,
        converged,
    })
}

/// Potential (J/kg) of the bound mass at every particle.
fn bound_potential(
    p: &ParticleView,
    bound: &[bool],
    m_b: f64,
    x_cm: [f64; 3],
    s: &EscapeSettings,
) -> Vec<f64> {
    match s.potential {
        PotentialModel::PointMass => p
            .position_m
            .iter()
            .map(|x| {
                let r = (0..3).map(|k| (x[k] - x_cm[k]).powi(2)).sum::<f64>().sqrt();
                // r = 0 gives −∞: a particle at the centre is bound, as it should be.
                -s.g * m_b / r
            })
            .collect(),
        PotentialModel::Tree {
            opening_angle,
            softening_m,
        } => {
            let (pos, mass): (Vec<[f64; 3]>, Vec<f64>) = (0..p.len())
                .filter(|&i| bound[i])
                .map(|i| (p.position_m[i], p.mass_kg[i]))
                .unzip();
            let tree = Octree::build(&pos, &mass);
            let settings = GravitySettings {
                opening_angle,
                softening_m,
                g: s.g,
                ..Default::default()
            };
            tree.accelerations(p.position_m, &settings).1
        }
    }
}

/// Mass (kg) of the escaping particles.
pub fn ejected_mass_kg(p: &ParticleView, c: &Classification) -> f64 {
    // fold from +0.0: an empty f64 `sum` is −0.0.
    (0..p.len())
        .filter(|&i| c.escaping[i])
        .fold(0.0, |acc, i| acc + p.mass_kg[i])
}

/// Mass (kg) of bound particles that moved more than `threshold_m` relative to the bound body
/// (`initial_position_m[i]` is particle i's position before the impact); escaping particles are
/// not counted (they are ejected mass).
///
/// The displacement is (x − x0) − (c − c0), with c the bound particles' centre of mass now and c0
/// the same particles' centre before the impact: the impact moves the whole body (≈ 3 mm/s × 1 h
/// ≈ 10 m for DART), which is not cratering, and taking c0 over all particles would instead shift
/// every bound particle by the change of centre caused by losing the ejecta from one side.
pub fn displaced_mass_kg(
    p: &ParticleView,
    c: &Classification,
    initial_position_m: &[[f64; 3]],
    threshold_m: f64,
) -> Result<f64, DiagnosticsError> {
    check_len("initial_position_m", p.len(), initial_position_m.len())?;
    check_value("threshold_m", threshold_m, threshold_m > 0.0, "must be > 0")?;
    for x0 in initial_position_m {
        for &c0 in x0 {
            check_value("initial_position_m", c0, true, "must be finite")?;
        }
    }
    let bound: Vec<usize> = (0..p.len()).filter(|&i| !c.escaping[i]).collect();
    let m_bound: f64 = bound.iter().map(|&i| p.mass_kg[i]).sum();
    if m_bound <= 0.0 {
        return Ok(0.0);
    }
    let mut shift = [0.0; 3];
    for &i in &bound {
        for (k, s) in shift.iter_mut().enumerate() {
            *s += p.mass_kg[i] * (p.position_m[i][k] - initial_position_m[i][k]) / m_bound;
        }
    }
    let mut m = 0.0;
    for &i in &bound {
        let (x, x0) = (p.position_m[i], initial_position_m[i]);
        let d = (0..3)
            .map(|k| (x[k] - x0[k] - shift[k]).powi(2))
            .sum::<f64>()
            .sqrt();
        if d > threshold_m {
            m += p.mass_kg[i];
        }
    }
    Ok(m)
}

/// Mean initial particle spacing (m): the mean of (m/ρ)^{1/3}, the edge of the cube each
/// particle stands for (exact for a cubic lattice). The default displacement threshold.
pub fn mean_spacing_m(mass_kg: &[f64], density_kgm3: &[f64]) -> Result<f64, DiagnosticsError> {
    check_len("density_kgm3", mass_kg.len(), density_kgm3.len())?;
    if mass_kg.is_empty() {
        return Err(DiagnosticsError::Empty(
            "no particles to measure the spacing of",
        ));
    }
    let mut sum = 0.0;
    for (&m, &rho) in mass_kg.iter().zip(density_kgm3) {
        check_value("density_kgm3", rho, rho > 0.0, "must be > 0")?;
        sum += (m / rho).cbrt();
    }
    Ok(sum / mass_kg.len() as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 9×9×9 lattice ball of 1 kg particles at rest plus test particles on the +x axis.
    fn ball_with(extra: &[([f64; 3], [f64; 3])]) -> (Vec<[f64; 3]>, Vec<[f64; 3]>, Vec<f64>) {
        let (mut x, mut v, mut m) = (Vec::new(), Vec::new(), Vec::new());
        for i in -4..=4 {
            for j in -4..=4 {
                for k in -4..=4 {
                    if i * i + j * j + k * k <= 16 {
                        x.push([f64::from(i), f64::from(j), f64::from(k)]);
                        v.push([0.0; 3]);
                        m.push(1.0);
                    }
                }
            }
        }
        for &(xe, ve) in extra {
            x.push(xe);
            v.push(ve);
            m.push(1e-6);
        }
        (x, v, m)
    }

    fn view<'a>(x: &'a [[f64; 3]], v: &'a [[f64; 3]], m: &'a [f64]) -> ParticleView<'a> {
        ParticleView {
            position_m: x,
            velocity_ms: v,
            mass_kg: m,
        }
    }

    /// The point-mass split with G = 1.
    fn point_mass_g1() -> EscapeSettings {
        EscapeSettings {
            potential: PotentialModel::PointMass,
            g: 1.0,
            max_iterations: 10,
        }
    }

    #[test]
    fn point_mass_split_matches_analytic_escape_speed() {
        // G = 1; M = number of ball particles; at r = 100 the escape speed is √(2M/100).
        let (x0, _, m0) = ball_with(&[]);
        let mass: f64 = m0.iter().sum();
        let v_esc = (2.0 * mass / 100.0).sqrt();
        let (x, v, m) = ball_with(&[
            ([100.0, 0.0, 0.0], [1.01 * v_esc, 0.0, 0.0]),
            ([100.0, 0.0, 0.0], [0.0, 0.99 * v_esc, 0.0]),
        ]);
        let p = view(&x, &v, &m);
        let s = point_mass_g1();
        let c = classify(&p, &s).unwrap();
        let n = x0.len();
        assert!(c.escaping[n] && !c.escaping[n + 1]);
        assert!(c.escaping[..n].iter().all(|&e| !e));
        assert!(c.converged);
        // The bound mass includes the slow test particle.
        assert!((c.bound_mass_kg - (mass + 1e-6)).abs() < 1e-9);
        let rel = (c.escape_speed_ms[n] - v_esc).abs() / v_esc;
        assert!(rel < 1e-6, "escape speed off by {rel}");
        let v_inf = (1.01f64 * 1.01 - 1.0).sqrt() * v_esc;
        assert!((c.asymptotic_speed_ms[n] - v_inf).abs() < 1e-6 * v_esc);
        assert!((ejected_mass_kg(&p, &c) - 1e-6).abs() < 1e-15);
    }

    #[test]
    fn material_heading_into_the_body_is_bound_however_fast() {
        // Just outside the ball (radius 4), three times the escape speed there: moving out it
        // escapes, moving in it will stop in the body.
        let (x0, _, m0) = ball_with(&[]);
        let v_esc = (2.0 * m0.iter().sum::<f64>() / 4.5).sqrt();
        let (x, v, m) = ball_with(&[
            ([4.5, 0.0, 0.0], [3.0 * v_esc, 0.0, 0.0]),
            ([0.0, 0.0, 4.5], [0.0, 0.0, -3.0 * v_esc]),
            ([0.0, 0.0, -4.5], [1.0 * v_esc, 0.0, -2.0 * v_esc]),
        ]);
        let p = view(&x, &v, &m);
        let s = point_mass_g1();
        let c = classify(&p, &s).unwrap();
        let n = x0.len();
        assert_eq!(&c.escaping[n..], &[true, false, true]);
        assert_eq!(c.asymptotic_speed_ms[n + 1], 0.0);
    }

    #[test]
    fn tree_potential_agrees_with_point_mass_far_away() {
        let (x0, _, m0) = ball_with(&[]);
        let mass: f64 = m0.iter().sum();
        let v_esc = (2.0 * mass / 100.0).sqrt();
        let (x, v, m) = ball_with(&[([0.0, 0.0, 100.0], [0.0, 0.0, 1.02 * v_esc])]);
        let p = view(&x, &v, &m);
        let s = EscapeSettings {
            g: 1.0,
            ..EscapeSettings::default()
        };
        let c = classify(&p, &s).unwrap();
        let n = x0.len();
        assert!(c.escaping[n]);
        // A lattice ball is not a point mass: the quadrupole vanishes by symmetry, so 1e-3.
        assert!((c.escape_speed_ms[n] - v_esc).abs() < 1e-3 * v_esc);
    }

    #[test]
    fn iteration_removes_fast_material_from_the_bound_set() {
        // A fast clump drags v_cm (to 1.2 m/s) while it is counted as bound; after the first
        // split it escapes and the ball's v_cm is exactly 0.
        let (x0, _, _) = ball_with(&[]);
        let (mut x, mut v, mut m) = ball_with(&[]);
        x.push([50.0, 0.0, 0.0]);
        v.push([300.0, 0.0, 0.0]);
        m.push(1.0);
        let p = view(&x, &v, &m);
        let s = point_mass_g1();
        let c = classify(&p, &s).unwrap();
        assert!(c.escaping[x0.len()]);
        assert!(c.iterations >= 2);
        assert!(c.bound_velocity_ms[0].abs() < 1e-12);
        assert_eq!(ejected_mass_kg(&p, &c), 1.0);
    }

    #[test]
    fn displaced_mass_counts_bound_particles_beyond_threshold() {
        let (x0, v, m) = ball_with(&[]);
        let mut x = x0.clone();
        x[0][0] += 1.5;
        x[1][1] += 0.5;
        let p = view(&x, &v, &m);
        let s = point_mass_g1();
        let c = classify(&p, &s).unwrap();
        assert_eq!(displaced_mass_kg(&p, &c, &x0, 1.0).unwrap(), 1.0);
        assert!(displaced_mass_kg(&p, &c, &x0[1..], 1.0).is_err());
        // Relative to the body: a rigid translation displaces nothing.
        let moved: Vec<[f64; 3]> = x.iter().map(|q| [q[0] + 5.0, q[1], q[2] - 3.0]).collect();
        let p = view(&moved, &v, &m);
        assert_eq!(displaced_mass_kg(&p, &c, &x0, 1.0).unwrap(), 1.0);
        let spacing = mean_spacing_m(&[8.0, 8.0], &[1.0, 1.0]).unwrap();
        assert!((spacing - 2.0).abs() < 1e-12);
    }

    #[test]
    fn bad_input_is_an_error_not_a_panic() {
        let x = vec![[0.0; 3]; 2];
        let v = vec![[0.0; 3]; 1];
        let m = vec![1.0; 2];
        let p = view(&x, &v, &m);
        assert!(matches!(
            classify(&p, &EscapeSettings::default()),
            Err(DiagnosticsError::LengthMismatch { .. })
        ));
        let v = vec![[0.0; 3]; 2];
        let m = vec![1.0, -1.0];
        let p = view(&x, &v, &m);
        assert!(classify(&p, &EscapeSettings::default()).is_err());
    }
}
