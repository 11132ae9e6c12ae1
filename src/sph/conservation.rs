//! Conservation diagnostics: mass, linear and angular momentum, kinetic/internal/total energy.

use super::particles::Particles;

/// Global conserved quantities of a particle set (sums in index order: deterministic).
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Conserved {
    /// Σ m, kg.
    pub mass_kg: f64,
    /// Σ m v, kg m/s.
    pub momentum_kgms: [f64; 3],
    /// Σ m x × v, kg m²/s.
    pub angular_momentum_kgm2s: [f64; 3],
    /// Σ ½ m v², J.
    pub kinetic_energy_j: f64,
    /// Σ m u, J.
    pub internal_energy_j: f64,
    /// Gravitational potential energy, J (0 without gravity; see
    /// `Simulation::conserved`).
    pub gravitational_energy_j: f64,
    /// Kinetic + internal (+ gravitational, when the run has gravity), J.
    pub total_energy_j: f64,
    /// Σ m |v|, kg m/s: the scale against which momentum round-off is judged.
    pub momentum_scale_kgms: f64,
}

impl Conserved {
    /// Computes the diagnostics of `p`.
    pub fn of(p: &Particles) -> Self {
        let mut c = Conserved::default();
        for i in 0..p.len() {
            let m = p.mass_kg[i];
            let v = p.velocity_ms[i];
            let x = p.position_m[i];
            c.mass_kg += m;
            for (pa, va) in c.momentum_kgms.iter_mut().zip(v) {
                *pa += m * va;
            }
            c.angular_momentum_kgm2s[0] += m * (x[1] * v[2] - x[2] * v[1]);
            c.angular_momentum_kgm2s[1] += m * (x[2] * v[0] - x[0] * v[2]);
            c.angular_momentum_kgm2s[2] += m * (x[0] * v[1] - x[1] * v[0]);
            let v2 = v[0] * v[0] + v[1] * v[1] + v[2] * v[2];
            c.kinetic_energy_j += 0.5 * m * v2;
            c.internal_energy_j += m * p.internal_energy_jkg[i];
            c.momentum_scale_kgms += m * v2.sqrt();
        }
        c.total_energy_j = c.kinetic_energy_j + c.internal_energy_j;
        c
    }
}
