//! Elastic deviatoric stress rate: Hooke's law with the Jaumann rotation terms
//! (Libersky & Petschek 1991; Benz & Asphaug 1994; physics.md §1).
//!
//! With the velocity gradient `(∇v)^{αβ} = ∂v^α/∂x^β`, the strain rate ε̇ = ½(∇v + ∇vᵀ) and the
//! rotation rate R = ½(∇v − ∇vᵀ):
//!
//! `dS^{αβ}/dt = 2G(ε̇^{αβ} − ⅓δ^{αβ}ε̇^{γγ}) + S^{αγ}R^{βγ} + S^{βγ}R^{αγ}`,
//!
//! i.e. `2G·dev(ε̇) + R·S − S·R`, which keeps S co-rotating with a rigidly spinning body.

use super::tensor::{self, Tensor3};
use crate::sph::lanes::Real;

/// Strain rate ε̇ = ½(∇v + ∇vᵀ) (1/s).
#[inline]
pub fn strain_rate(grad_v: &Tensor3) -> Tensor3 {
    std::array::from_fn(|a| std::array::from_fn(|b| 0.5 * (grad_v[a][b] + grad_v[b][a])))
}

/// Rotation rate R = ½(∇v − ∇vᵀ) (1/s).
#[inline]
pub fn rotation_rate(grad_v: &Tensor3) -> Tensor3 {
    std::array::from_fn(|a| std::array::from_fn(|b| 0.5 * (grad_v[a][b] - grad_v[b][a])))
}

/// dS/dt (Pa/s) for deviatoric stress `s` (Pa), velocity gradient `grad_v` (1/s) and shear
/// modulus `shear_modulus_pa`. The result is symmetric and traceless when `s` is.
#[inline]
pub fn deviatoric_stress_rate(s: &Tensor3, grad_v: &Tensor3, shear_modulus_pa: f64) -> Tensor3 {
    let eps = strain_rate(grad_v);
    let rot = rotation_rate(grad_v);
    let third_tr = tensor::trace(&eps) / 3.0;
    std::array::from_fn(|a| {
        std::array::from_fn(|b| {
            let hooke = 2.0 * shear_modulus_pa * (eps[a][b] - if a == b { third_tr } else { 0.0 });
            let jaumann: f64 = (0..3)
                .map(|g| s[a][g] * rot[b][g] + s[b][g] * rot[a][g])
                .sum();
            hooke + jaumann
        })
    })
}

/// One neighbour's contribution to the SPH velocity gradient of particle i (physics.md §1):
/// `w (v_j − v_i)^α (L_i∇_iW_ij)^β` with the weight `w` = m_j/ρ_i (the pair loop passes m_j and
/// divides the sum, like that of [`correction_term`], by ρ_i once per particle), where
/// `corrected_grad_w` is L_i∇_iW_ij (or the plain kernel gradient without the correction
/// tensor). Summed over neighbours it is `(∇v)^{αβ} = ∂v^α/∂x^β`, exact for a linear field when
/// L_i∇W satisfies
/// `Σ_j (m_j/ρ_i)(x_j − x_i) ⊗ L_i∇_iW_ij = I`.
///
/// The weight is m_j/ρ_i (Benz & Asphaug 1994), not the volume m_j/ρ_j: the stress work that
/// the momentum term m_j(S_i/ρ_i² + S_j/ρ_j²)·∇W books, −(S_i/ρ_i²):Σ_j m_j v_ij ⊗ ∇W, is then
/// S_i:∇v_i/ρ_i of this very gradient, so the elastic energy that dS/dt stores is the work u
/// receives. With m_j/ρ_j the two differ where neighbours differ in density (a boulder in a
/// porous matrix, ρ ratio ≈ 2.5), and intact boulders gained kinetic energy from nothing while
/// their u went negative (docs/validation.md §6, the runaway of session 3).
#[inline]
pub fn velocity_gradient_term<T: Real>(
    w: T,
    v_i: [T; 3],
    v_j: [T; 3],
    corrected_grad_w: [T; 3],
) -> [[T; 3]; 3] {
    std::array::from_fn(|a| std::array::from_fn(|b| w * (v_j[a] - v_i[a]) * corrected_grad_w[b]))
}

/// One neighbour's contribution `w (x_j − x_i) ⊗ ∇_iW_ij` to the correction matrix M of
/// particle i (physics.md §1), as its upper triangle [xx, yy, zz, xy, xz, yz]: ∇_iW_ij is radial
/// (∝ x_i − x_j), so each term, and M, is symmetric. The weight is that of
/// [`velocity_gradient_term`].
#[inline]
pub fn correction_term<T: Real>(w: T, x_i: [T; 3], x_j: [T; 3], grad_w: [T; 3]) -> [T; 6] {
    let d = [
        w * (x_j[0] - x_i[0]),
        w * (x_j[1] - x_i[1]),
        w * (x_j[2] - x_i[2]),
    ];
    [
        d[0] * grad_w[0],
        d[1] * grad_w[1],
        d[2] * grad_w[2],
        d[0] * grad_w[1],
        d[0] * grad_w[2],
        d[1] * grad_w[2],
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rk4(s0: Tensor3, grad_v: &Tensor3, g: f64, dt: f64, steps: usize) -> Tensor3 {
        let f = |s: &Tensor3| deviatoric_stress_rate(s, grad_v, g);
        let mut s = s0;
        for _ in 0..steps {
            let k1 = f(&s);
            let k2 = f(&tensor::add(&s, &tensor::scale(&k1, 0.5 * dt)));
            let k3 = f(&tensor::add(&s, &tensor::scale(&k2, 0.5 * dt)));
            let k4 = f(&tensor::add(&s, &tensor::scale(&k3, dt)));
            let incr = tensor::add(
                &tensor::add(&k1, &tensor::scale(&k2, 2.0)),
                &tensor::add(&tensor::scale(&k3, 2.0), &k4),
            );
            s = tensor::add(&s, &tensor::scale(&incr, dt / 6.0));
        }
        s
    }

    #[test]
    fn rigid_rotation_rotates_the_stress() {
        // v = ω e_z × x: ∂v_x/∂y = −ω, ∂v_y/∂x = ω. No strain, so S(t) = Q S0 Qᵀ.
        let omega = 2.0;
        let grad_v = [[0.0, -omega, 0.0], [omega, 0.0, 0.0], [0.0, 0.0, 0.0]];
        let s0 = [[3.0, 1.0, 0.5], [1.0, -1.0, 0.2], [0.5, 0.2, -2.0]];
        let theta: f64 = 0.7;
        let s = rk4(s0, &grad_v, 5.0, theta / omega / 2000.0, 2000);
        let (sn, cs) = theta.sin_cos();
        let q = [[cs, -sn, 0.0], [sn, cs, 0.0], [0.0, 0.0, 1.0]];
        let expect = tensor::matmul(&tensor::matmul(&q, &s0), &tensor::transpose(&q));
        for a in 0..3 {
            for b in 0..3 {
                assert!(
                    (s[a][b] - expect[a][b]).abs() < 1e-10,
                    "{s:?} vs {expect:?}"
                );
            }
        }
    }

    #[test]
    fn hooke_uniaxial_strain_and_simple_shear() {
        let g = 22.7e9;
        let rate = 1e-3;
        // Uniaxial strain rate along x: dS_xx = (4/3)Gε̇, dS_yy = dS_zz = −(2/3)Gε̇.
        let grad_v = [[rate, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]];
        let ds = deviatoric_stress_rate(&tensor::ZERO, &grad_v, g);
        assert!((ds[0][0] - 4.0 / 3.0 * g * rate).abs() < 1e-3);
        assert!((ds[1][1] + 2.0 / 3.0 * g * rate).abs() < 1e-3);
        assert!((ds[2][2] + 2.0 / 3.0 * g * rate).abs() < 1e-3);
        // Simple shear ∂v_x/∂y = γ̇ from rest: dS_xy = Gγ̇, no normal components.
        let grad_v = [[0.0, rate, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]];
        let ds = deviatoric_stress_rate(&tensor::ZERO, &grad_v, g);
        assert!((ds[0][1] - g * rate).abs() < 1e-3 && (ds[1][0] - g * rate).abs() < 1e-3);
        assert_eq!(ds[0][0], 0.0);
        // A pure dilatation produces no deviatoric stress.
        let grad_v = [[rate, 0.0, 0.0], [0.0, rate, 0.0], [0.0, 0.0, rate]];
        let ds = deviatoric_stress_rate(&tensor::ZERO, &grad_v, g);
        assert!(ds.iter().flatten().all(|v| v.abs() < 1e-3));
    }

    #[test]
    fn rate_stays_symmetric_and_traceless() {
        let grad_v = [[0.3, -1.2, 0.7], [0.4, -0.1, 2.0], [-0.9, 0.5, 0.8]];
        let s = tensor::deviator(&[[1.0, 0.3, -0.2], [0.3, 2.0, 0.1], [-0.2, 0.1, -0.5]]);
        let ds = deviatoric_stress_rate(&s, &grad_v, 1.7);
        assert!(tensor::trace(&ds).abs() < 1e-13);
        let dst = tensor::transpose(&ds);
        let pairs = ds.iter().flatten().zip(dst.iter().flatten());
        assert!(pairs.into_iter().all(|(x, y)| (x - y).abs() < 1e-13));
    }

    #[test]
    fn velocity_gradient_exact_for_linear_field_with_correction() {
        // Arbitrary neighbour offsets and gradient vectors: with L chosen so that
        // Σ V_j d_j ⊗ (L g_j) = I, the sum recovers the linear field's gradient exactly.
        let a = [[0.5, -1.0, 2.0], [0.25, 3.0, -0.5], [1.5, 0.0, -2.0]];
        let offsets: Vec<[f64; 3]> = (0..12)
            .map(|k| {
                let t = k as f64;
                [
                    (0.9 * t).sin(),
                    (1.7 * t + 0.3).cos(),
                    (0.4 * t - 1.0).sin(),
                ]
            })
            .collect();
        let grads: Vec<[f64; 3]> = offsets
            .iter()
            .enumerate()
            .map(|(k, d)| {
                let w = -(1.0 + 0.1 * k as f64);
                [w * d[0] + 0.05, w * d[1], w * d[2] - 0.02 * k as f64]
            })
            .collect();
        let (m_j, rho_i) = (2.0, 4.0);
        let mut m = tensor::ZERO;
        for (d, g) in offsets.iter().zip(&grads) {
            for i in 0..3 {
                for j in 0..3 {
                    m[i][j] += m_j / rho_i * d[i] * g[j];
                }
            }
        }
        // Σ V d ⊗ (L g) = M Lᵀ = I  ⇒  L = (M⁻¹)ᵀ.
        let minv = nalgebra::Matrix3::from_fn(|i, j| m[i][j])
            .try_inverse()
            .unwrap();
        let l: Tensor3 = std::array::from_fn(|i| std::array::from_fn(|j| minv[(j, i)]));
        let v_i = [0.1, 0.2, 0.3];
        let mut grad_v = tensor::ZERO;
        for (d, g) in offsets.iter().zip(&grads) {
            let v_j = std::array::from_fn(|k| v_i[k] + tensor::mul_vec(&a, *d)[k]);
            grad_v = tensor::add(
                &grad_v,
                &velocity_gradient_term(m_j / rho_i, v_i, v_j, tensor::mul_vec(&l, *g)),
            );
        }
        for i in 0..3 {
            for j in 0..3 {
                assert!((grad_v[i][j] - a[i][j]).abs() < 1e-12, "{grad_v:?}");
            }
        }
    }
}
