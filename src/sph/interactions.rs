//! Pair terms of the hydrodynamic equations as pure functions (`physics.md` §1).
//!
//! The loops in `derivatives.rs` call these; keeping the physics apart lets later models (stress,
//! artificial stress, porosity) add their own pair terms without touching the loops. Notation:
//! `x_ij = x_i − x_j`, `v_ij = v_i − v_j`, `∇_i W_ij` evaluated with `h̄ = (h_i + h_j)/2`.
//!
//! The pair terms are generic over [`Real`]: the pair loop calls them on four neighbours at once
//! (`lanes::F64x4`), other callers on `f64`. Conditions are selects, so the lanes agree bit for
//! bit with scalar calls.

use super::lanes::Real;

/// How stress acts between particles of different materials (`[sph] interfaces`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Deserialize, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Interfaces {
    /// Every pair feels both particles' full stress σ = −P·I + S: the materials are welded,
    /// so a strong material holds a weak neighbour in tension and shear within a kernel of
    /// their interface (the default, and the standard SPH form).
    #[default]
    Bonded,
    /// Between particles of different materials only pressure acts, each particle's weighted
    /// by its impedance share ([`interface_share`]), and no deviatoric stress: a frictionless
    /// contact in the spirit of FSISPH (Pearl et al. 2022), the weakest interface, meant as a
    /// bound on what a run owes to the bonding (docs/validation.md §8), not a contact model.
    Slip,
}

/// A particle's impedance share across a slip interface, 2 Z_other/(Z_self + Z_other) with
/// Z = ρc: 2(v_self − v*) = share · v_self,other for the acoustic contact velocity
/// v* = (Z_self v_self + Z_other v_other)/(Z_self + Z_other) (the interface velocity of Pearl
/// et al. 2022's FSISPH). Near 0 for a stiff particle against a soft one (it barely feels the
/// soft one's motion), near 2 for the soft one (it sees a wall); 1 for equal impedances.
#[inline]
pub fn interface_share<T: Real>(z_self: T, z_other: T) -> T {
    T::splat(2.0) * z_other / (z_self + z_other).max(T::splat(f64::MIN_POSITIVE))
}

/// A particle's pressure term s P/(ρ_self ρ_other) in a pair across a slip interface, in place
/// of P/ρ²: the weight ρ_self/ρ_other and the share s make its work in the energy equation
/// exactly (P/ρ²)·dρ of the continuity term (ρ_self m_other/ρ_other) s v·∇W, and the pair's
/// force, the sum of both particles' terms, does exactly the work the two energies receive.
#[inline]
pub fn interface_term<T: Real>(share: T, p_over_rho2: T, rho_self: T, rho_other: T) -> T {
    share * p_over_rho2 * rho_self / rho_other
}

/// Monaghan (1992) viscosity coefficients of one material.
#[derive(Clone, Copy, Debug, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct ViscosityParams {
    /// Linear (bulk) coefficient α.
    #[serde(default = "default_alpha")]
    pub alpha: f64,
    /// Quadratic (von Neumann–Richtmyer) coefficient β.
    #[serde(default = "default_beta")]
    pub beta: f64,
    /// Multiply Π_ij by the mean Balsara (1995) shear limiter of i and j.
    #[serde(default)]
    pub balsara: bool,
}

fn default_alpha() -> f64 {
    1.0
}
fn default_beta() -> f64 {
    2.0
}

impl Default for ViscosityParams {
    fn default() -> Self {
        Self {
            alpha: default_alpha(),
            beta: default_beta(),
            balsara: false,
        }
    }
}

/// Softening η² of μ_ij (physics.md §1.2), keeps μ finite for nearly coincident particles.
pub const ETA2: f64 = 0.01;

/// Dot product of two 3-vectors.
#[inline]
pub fn dot<T: Real>(a: [T; 3], b: [T; 3]) -> T {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// Kernel gradient ∇_i W_ij = (∂W/∂r) x_ij / r; zero for coincident particles.
#[inline]
pub fn kernel_gradient<T: Real>(dw_dr: T, x_ij: [T; 3], r: T) -> [T; 3] {
    let zero = T::splat(0.0);
    let s = zero.lt_select(r, dw_dr / r, zero);
    [s * x_ij[0], s * x_ij[1], s * x_ij[2]]
}

/// μ_ij = h̄ v_ij·x_ij/(r² + η²h̄²) for approaching pairs, 0 otherwise (≤ 0).
#[inline]
pub fn mu<T: Real>(h_bar: T, vx: T, r2: T) -> T {
    let zero = T::splat(0.0);
    vx.lt_select(
        zero,
        h_bar * vx / (r2 + T::splat(ETA2) * h_bar * h_bar),
        zero,
    )
}

/// Monaghan artificial viscosity Π_ij = (−α c̄ μ + β μ²)/ρ̄ (zero unless μ < 0).
#[inline]
pub fn viscosity_pi<T: Real>(alpha: T, beta: T, c_bar: T, rho_bar: T, mu_ij: T) -> T {
    let zero = T::splat(0.0);
    mu_ij.lt_select(
        zero,
        (-alpha * c_bar * mu_ij + beta * mu_ij * mu_ij) / rho_bar,
        zero,
    )
}

/// Continuity pair term (m_j/ρ_j) v_ij·∇_iW_ij; dρ_i/dt is ρ_i times the sum over j.
///
/// This is the ρ_i Σ (m_j/ρ_j) v_ij·∇W variant of physics.md §1: dρ_i/dt/ρ_i is an estimate of
/// −∇·v that does not depend on ρ_i, so ρ decays exponentially rather than linearly towards a
/// free surface and can never turn negative (the plain Σ m_j v_ij·∇W form drives the outermost
/// particles of an expanding gas to ρ ≤ 0 and collapses the time step).
#[inline]
pub fn continuity<T: Real>(m_over_rho_j: T, v_ij: [T; 3], grad_w: [T; 3]) -> T {
    m_over_rho_j * dot(v_ij, grad_w)
}

/// Momentum pair term: contribution −m_j (P_i/ρ_i² + P_j/ρ_j² + Π_ij) ∇_iW_ij to dv_i/dt.
///
/// `p_over_rho2_sum` is `P_i/ρ_i² + P_j/ρ_j²`, computed once per pair so that the term is
/// exactly antisymmetric under i ↔ j (IEEE addition is commutative).
#[inline]
pub fn momentum<T: Real>(m_j: T, p_over_rho2_sum: T, pi_ij: T, grad_w: [T; 3]) -> [T; 3] {
    let s = -m_j * (p_over_rho2_sum + pi_ij);
    [s * grad_w[0], s * grad_w[1], s * grad_w[2]]
}

/// Energy pair term (Benz–Asphaug form): m_j (P_i/ρ_i² + ½Π_ij) v_ij·∇_iW_ij.
///
/// With the momentum term above, the pair sum conserves total energy exactly in the
/// continuous-time limit, and for inviscid flow du_i = (P_i/ρ_i²) dρ_i as thermodynamics asks.
#[inline]
pub fn energy<T: Real>(m_j: T, p_i_over_rho2: T, pi_ij: T, v_ij: [T; 3], grad_w: [T; 3]) -> T {
    m_j * (p_i_over_rho2 + T::splat(0.5) * pi_ij) * dot(v_ij, grad_w)
}

/// The artificial viscosity's part of [`energy`], ½ m_j Π_ij v_ij·∇_iW_ij (W/kg, ≥ 0: Π_ij > 0
/// only for approaching pairs, where v_ij·∇_iW_ij > 0). Summed over i with weight m_i it is the
/// kinetic power the viscous force turns into heat.
#[inline]
pub fn viscous_heating<T: Real>(m_j: T, pi_ij: T, v_ij: [T; 3], grad_w: [T; 3]) -> T {
    T::splat(0.5) * m_j * pi_ij * dot(v_ij, grad_w)
}

/// Traction t = (S/ρ²)·∇_iW_ij of one particle's deviatoric stress over its density squared
/// (`s_over_rho2`, Pa·m⁶/kg², symmetric, as [xx, yy, zz, xy, xz, yz]) on the pair's kernel
/// gradient. It is odd in ∇W bit for bit (every product and sum changes sign exactly), which the
/// pair terms below rely on.
#[inline]
pub fn traction<T: Real>(s_over_rho2: &[T; 6], grad_w: [T; 3]) -> [T; 3] {
    let (s, g) = (s_over_rho2, grad_w);
    [
        s[0] * g[0] + s[3] * g[1] + s[4] * g[2],
        s[3] * g[0] + s[1] * g[1] + s[5] * g[2],
        s[4] * g[0] + s[5] * g[1] + s[2] * g[2],
    ]
}

/// Deviatoric-stress pair term of the momentum equation (physics.md §1, σ = −P·I + S): the
/// contribution m_j (S_i/ρ_i² + S_j/ρ_j²)·∇_iW_ij = m_j (t_i + t_j) to dv_i/dt, from the two
/// [`traction`]s. Together with [`momentum`] this is m_j (σ_i/ρ_i² + σ_j/ρ_j² − Π_ij I)·∇_iW_ij.
/// The tractions are odd in ∇W and their sum is formed in either order with the same result
/// (IEEE addition commutes), so the term is exactly antisymmetric under i ↔ j and momentum is
/// conserved.
#[inline]
pub fn stress_momentum<T: Real>(m_j: T, t_i: [T; 3], t_j: [T; 3]) -> [T; 3] {
    [
        m_j * (t_i[0] + t_j[0]),
        m_j * (t_i[1] + t_j[1]),
        m_j * (t_i[2] + t_j[2]),
    ]
}

/// Deviatoric-stress pair term of the energy equation: −m_j v_ij·(S_i/ρ_i²)·∇_iW_ij = −m_j v_ij·t_i
/// (W/kg), the partner of [`stress_momentum`]. Summed over i and j it is exactly minus the kinetic
/// power of the stress force, so the pair loop conserves total energy (as [`energy`] does for
/// pressure). The strain rate used for dS/dt is the corrected gradient; using it here too would
/// break that pairing and leak energy wherever the correction is large (free surfaces, boulder
/// edges).
#[inline]
pub fn stress_energy<T: Real>(m_j: T, t_i: [T; 3], v_ij: [T; 3]) -> T {
    -m_j * dot(v_ij, t_i)
}

/// Balsara (1995) limiter f = |∇·v|/(|∇·v| + |∇×v| + 10⁻⁴ c/h): ≈ 1 in shocks, ≈ 0 in shear.
#[inline]
pub fn balsara_factor(div_v: f64, curl_v_norm: f64, c: f64, h: f64) -> f64 {
    let d = div_v.abs();
    let denom = d + curl_v_norm + 1e-4 * c / h;
    if denom > 0.0 { d / denom } else { 1.0 }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slip_interface_shares_sum_to_two_and_favour_the_soft_side() {
        // Z = 1 against Z = 3: the stiff side gets 2·1/4, the soft one 2·3/4.
        assert_eq!(interface_share(3.0, 1.0), 0.5);
        assert_eq!(interface_share(1.0, 3.0), 1.5);
        assert_eq!(interface_share(2.0, 2.0), 1.0);
        assert_eq!(interface_share(0.0, 0.0), 0.0);
        // Equal densities and share 1: the bonded P/ρ².
        assert_eq!(interface_term(1.0, 4.0, 2.0, 2.0), 4.0);
        assert_eq!(interface_term(0.5, 4.0, 3.0, 1.5), 4.0);
    }

    #[test]
    fn viscosity_acts_only_on_approach_and_has_known_value() {
        // Approaching pair: v_ij·x_ij = −2, r² = 1, h̄ = 0.5 → μ = 0.5·(−2)/(1 + 0.0025) .
        let m = mu(0.5, -2.0, 1.0);
        assert!((m - (-1.0 / 1.0025)).abs() < 1e-15);
        let pi = viscosity_pi(1.0, 2.0, 3.0, 2.0, m);
        assert!((pi - (3.0 * (1.0 / 1.0025) + 2.0 / 1.0025f64.powi(2)) / 2.0).abs() < 1e-14);
        assert_eq!(mu(0.5, 2.0, 1.0), 0.0);
        assert_eq!(viscosity_pi(1.0, 2.0, 3.0, 2.0, 0.0), 0.0);
    }

    #[test]
    fn pair_momentum_is_exactly_antisymmetric() {
        // Per unit neighbour mass the pair force of j on i is exactly minus that of i on j.
        let (pi, pj) = (1.3 / 0.7f64.powi(2), 0.2 / 1.1f64.powi(2));
        let g = [0.3, -0.1, 0.25];
        let gneg = [-0.3, 0.1, -0.25];
        let fij = momentum(1.0, pi + pj, 0.4, g);
        let fji = momentum(1.0, pj + pi, 0.4, gneg);
        for a in 0..3 {
            assert_eq!(fij[a], -fji[a]);
        }
    }

    #[test]
    fn pair_energy_balances_pair_work() {
        // m_i du_i + m_j du_j + m_i v_i·dv_i + m_j v_j·dv_j = 0 for one isolated pair.
        let (mi, mj) = (0.9, 1.7);
        let (vi, vj) = ([0.3, 0.1, -0.2], [-0.5, 0.4, 0.1]);
        let (pri, prj) = (1.1, 0.3);
        let g = [0.2, -0.4, 0.7];
        let gneg = [-0.2, 0.4, -0.7];
        let vij = [vi[0] - vj[0], vi[1] - vj[1], vi[2] - vj[2]];
        let vji = [-vij[0], -vij[1], -vij[2]];
        let pi = 0.25;
        let ai = momentum(mj, pri + prj, pi, g);
        let aj = momentum(mi, prj + pri, pi, gneg);
        let ei = energy(mj, pri, pi, vij, g);
        let ej = energy(mi, prj, pi, vji, gneg);
        let total = mi * dot(vi, ai) + mj * dot(vj, aj) + mi * ei + mj * ej;
        assert!(total.abs() < 1e-15, "{total}");
    }

    #[test]
    fn viscous_heating_is_the_viscous_part_of_the_pair_energy() {
        // An approaching pair: the heating of both is the kinetic power the viscous force
        // removes, and it is the whole energy term when the pressures are zero.
        let (mi, mj) = (0.9, 1.7);
        let (vi, vj) = ([0.3, 0.1, -0.2], [-0.5, 0.4, 0.1]);
        let g = [0.2, -0.4, 0.7];
        let gneg = [-0.2, 0.4, -0.7];
        let vij = [vi[0] - vj[0], vi[1] - vj[1], vi[2] - vj[2]];
        let vji = [-vij[0], -vij[1], -vij[2]];
        let pi = 0.25;
        let hi = viscous_heating(mj, pi, vij, g);
        let hj = viscous_heating(mi, pi, vji, gneg);
        assert_eq!(hi, energy(mj, 0.0, pi, vij, g));
        let (ai, aj) = (momentum(mj, 0.0, pi, g), momentum(mi, 0.0, pi, gneg));
        let lost = -(mi * dot(vi, ai) + mj * dot(vj, aj));
        assert!(((mi * hi + mj * hj) - lost).abs() < 1e-15, "{lost}");
        // By hand: ½ m_j Π v_ij·∇W with v_ij·∇W = 0.16 + 0.12 − 0.21.
        assert!((hi - 0.5 * 1.7 * 0.25 * 0.07).abs() < 1e-15, "{hi}");
    }

    #[test]
    fn stress_pair_term_is_antisymmetric_and_has_known_value() {
        // Uniaxial deviator S_xx = 2, S_yy = S_zz = −1 on i, none on j, ∇W along x: the pull
        // is m_j S_xx ∂W/∂x along x only.
        let s = [2.0, -1.0, -1.0, 0.0, 0.0, 0.0];
        let g = [0.5, 0.0, 0.0];
        let f = stress_momentum(3.0, traction(&s, g), traction(&[0.0; 6], g));
        assert_eq!(f, [3.0, 0.0, 0.0]);
        // A full pair: the force of j on i is exactly minus that of i on j (per unit mass).
        let (si, sj) = (
            [2.0, -1.0, -1.0, 0.3, -0.1, 0.4],
            [-0.7, 0.2, 0.5, 0.11, 0.6, -0.25],
        );
        let (g, gneg) = ([0.2, -0.7, 0.3], [-0.2, 0.7, -0.3]);
        let a = stress_momentum(1.0, traction(&si, g), traction(&sj, g));
        let b = stress_momentum(1.0, traction(&sj, gneg), traction(&si, gneg));
        for k in 0..3 {
            assert_eq!(a[k], -b[k]);
        }
    }

    #[test]
    fn stress_pair_work_balances_stress_energy() {
        // m_i du_i + m_j du_j + m_i v_i·dv_i + m_j v_j·dv_j = 0 for the stress terms alone.
        let (mi, mj) = (0.9, 1.7);
        let (vi, vj) = ([0.3, 0.1, -0.2], [-0.5, 0.4, 0.1]);
        let si = [1.0, -0.4, -0.6, 0.2, -0.3, 0.5];
        let sj = [-0.2, 0.7, -0.5, 0.1, 0.4, -0.6];
        let (g, gneg) = ([0.2, -0.4, 0.7], [-0.2, 0.4, -0.7]);
        let vij = [vi[0] - vj[0], vi[1] - vj[1], vi[2] - vj[2]];
        let vji = [-vij[0], -vij[1], -vij[2]];
        let (ti, tj) = (traction(&si, g), traction(&sj, gneg));
        let ai = stress_momentum(mj, ti, traction(&sj, g));
        let aj = stress_momentum(mi, tj, traction(&si, gneg));
        let total = mi * dot(vi, ai)
            + mj * dot(vj, aj)
            + mi * stress_energy(mj, ti, vij)
            + mj * stress_energy(mi, tj, vji);
        assert!(total.abs() < 1e-15, "{total}");
    }

    #[test]
    fn balsara_limits() {
        assert!((balsara_factor(-5.0, 0.0, 1.0, 0.1) - 1.0).abs() < 1e-3);
        assert!(balsara_factor(0.0, 5.0, 1.0, 0.1) < 1e-12);
    }
}
