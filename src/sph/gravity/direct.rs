//! Direct N² summation of softened self-gravity: the reference the tree is tested against.

use rayon::prelude::*;

use super::{GravitySettings, add_softened};

/// Accelerations (m/s²) and potentials (J/kg) of every particle due to all others, by direct
/// summation in index order (parallel over targets, so thread-count independent).
///
/// # Panics
/// If `pos` and `mass` differ in length (a caller bug, not user input).
pub fn accelerations_direct(
    pos: &[[f64; 3]],
    mass: &[f64],
    s: &GravitySettings,
) -> (Vec<[f64; 3]>, Vec<f64>) {
    assert_eq!(
        pos.len(),
        mass.len(),
        "positions and masses differ in length"
    );
    let eps = s.softening_m;
    let eps2 = eps * eps;
    pos.par_iter()
        .map(|xi| {
            let (mut acc, mut pot) = ([0.0; 3], 0.0);
            for (xj, &mj) in pos.iter().zip(mass) {
                let dx = [xi[0] - xj[0], xi[1] - xj[1], xi[2] - xj[2]];
                let r2 = dx[0] * dx[0] + dx[1] * dx[1] + dx[2] * dx[2];
                add_softened(&mut acc, &mut pot, mj, dx, r2, eps, eps2);
            }
            ([s.g * acc[0], s.g * acc[1], s.g * acc[2]], s.g * pot)
        })
        .unzip()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn two_bodies_newtonian_and_softened() {
        let pos = [[0.0, 0.0, 0.0], [3.0, 4.0, 0.0]];
        let mass = [2.0e10, 5.0e10];
        let s = GravitySettings {
            g: 6.674e-11,
            ..GravitySettings::default()
        };
        let (acc, pot) = accelerations_direct(&pos, &mass, &s);
        // |a_0| = G m_1 / r² toward body 1; r = 5.
        let a0 = 6.674e-11 * 5.0e10 / 25.0;
        assert!((acc[0][0] - a0 * 0.6).abs() < 1e-15 && (acc[0][1] - a0 * 0.8).abs() < 1e-15);
        assert!((pot[1] + 6.674e-11 * 2.0e10 / 5.0).abs() < 1e-15);
        // Momentum: m0 a0 + m1 a1 = 0.
        for (a0k, a1k) in acc[0].iter().zip(&acc[1]) {
            assert!((mass[0] * a0k + mass[1] * a1k).abs() < 1e-6);
        }
        // Softened with ε = 10 > r: a = G m r / ε³.
        let soft = GravitySettings {
            softening_m: 10.0,
            ..s
        };
        let (acc, pot) = accelerations_direct(&pos, &mass, &soft);
        assert!((acc[0][0] - 6.674e-11 * 5.0e10 * 3.0 / 1000.0).abs() < 1e-15);
        let phi = -6.674e-11 * 5.0e10 * (300.0 - 25.0) / 2000.0;
        assert!((pot[0] - phi).abs() < 1e-15);
    }
}
