//! The loops of the right-hand side: neighbours → (summation density) → EOS → (Balsara) →
//! pair sums of continuity, momentum and energy. The pair physics lives in `interactions.rs`.
//!
//! Every per-particle sum runs on one thread over its neighbour list in list order (four
//! neighbours at a time, one per vector lane, the lane sums added in a fixed order), so the
//! result is bitwise independent of the number of threads.

use rayon::prelude::*;

use super::artificial_stress::{self, ArtificialStress};
use super::interactions::{
    Interfaces, balsara_factor, continuity, dot, energy, interface_share, interface_term,
    kernel_gradient, momentum, mu, stress_energy, stress_momentum, traction, viscosity_pi,
    viscous_heating,
};
use super::kernel::Kernel;
use super::lanes::{F64x4, Real, lane_max_or_zero, lane_sum};
use super::material_table::{SolidMaterial, SphMaterial};
use super::neighbours::{NeighbourError, NeighbourList, find_neighbours};
use super::porosity::{PAlpha, deviatoric_rate};
use super::strength::hooke::{correction_term, deviatoric_stress_rate, velocity_gradient_term};
use super::strength::tensor::{self, IDENTITY, Sym3, Tensor3, ZERO};

/// How density is obtained.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum DensityMode {
    /// Integrate dρ_i/dt = ρ_i Σ_j (m_j/ρ_j) v_ij·∇W_ij (default; right for solids and free
    /// surfaces).
    #[default]
    Continuity,
    /// ρ_i = Σ_j m_j W_ij + m_i W(0, h_i), recomputed from positions at every evaluation.
    Summation,
}

/// Inputs of one right-hand-side evaluation (a possibly predicted state).
#[derive(Clone, Copy, Debug)]
pub struct StateView<'a> {
    /// Positions, m.
    pub position_m: &'a [[f64; 3]],
    /// Velocities, m/s.
    pub velocity_ms: &'a [[f64; 3]],
    /// Masses, kg.
    pub mass_kg: &'a [f64],
    /// Densities, kg/m³ (ignored in summation mode).
    pub density_kgm3: &'a [f64],
    /// Specific internal energies, J/kg.
    pub internal_energy_jkg: &'a [f64],
    /// Smoothing lengths, m.
    pub smoothing_length_m: &'a [f64],
    /// Material indices.
    pub material: &'a [u16],
}

/// Solver options that the right-hand side depends on.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RhsConfig {
    /// Smoothing kernel (with its dimension).
    pub kernel: Kernel,
    /// Density from continuity or summation.
    pub density_mode: DensityMode,
    /// Neighbour-count cap (overflow is an error).
    pub max_neighbours: usize,
    /// Stress across material interfaces (welded by default).
    pub interfaces: Interfaces,
}

/// Time derivatives and the per-particle quantities the time-step control needs.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Derivatives {
    /// dv/dt, m/s².
    pub acceleration_ms2: Vec<[f64; 3]>,
    /// dρ/dt, kg/m³/s (zero in summation mode).
    pub density_rate: Vec<f64>,
    /// du/dt, J/kg/s.
    pub energy_rate: Vec<f64>,
    /// The artificial viscosity's part of du/dt (J/kg/s, ≥ 0), already in `energy_rate`:
    /// what the energy-budget field [`crate::sph::particles::VISCOUS_HEATING_FIELD`] integrates.
    pub viscous_heating_rate: Vec<f64>,
    /// max_j |μ_ij| over the neighbours (signal-speed term of the CFL condition), m/s.
    pub max_mu_ms: Vec<f64>,
    /// Density used in the evaluation (the summation result in summation mode).
    pub density_kgm3: Vec<f64>,
    /// Pressure at the evaluated state, Pa.
    pub pressure_pa: Vec<f64>,
    /// Sound speed at the evaluated state, m/s.
    pub sound_speed_ms: Vec<f64>,
    /// Number of neighbour entries (ordered pair interactions) in this evaluation.
    pub pair_count: usize,
    /// dS/dt (Pa/s), Hooke + Jaumann from the corrected velocity gradient; empty in a run
    /// without strength, zero for fluid particles of a run with strength.
    pub stress_rate: Vec<Tensor3>,
}

/// The strength inputs of one evaluation.
#[derive(Clone, Copy, Debug)]
pub struct StressView<'a> {
    /// Trial deviatoric stress per particle (before the return), Pa.
    pub deviatoric_stress_pa: &'a [Tensor3],
    /// Strength per material index (`None`: fluid, S = 0).
    pub solids: &'a [Option<SolidMaterial>],
    /// Damage D per particle (the damage field of a run with fracture); empty: every
    /// particle has its material's constant [`SolidMaterial::damage`].
    pub damage: &'a [f64],
}

impl StressView<'_> {
    /// Damage of particle `i` of strength `solid`.
    #[inline]
    pub fn damage_of(&self, solid: &SolidMaterial, i: usize) -> f64 {
        self.damage.get(i).copied().unwrap_or(solid.damage)
    }
}

/// The porosity inputs of one evaluation.
#[derive(Clone, Copy, Debug)]
pub struct PorosityView<'a> {
    /// Distension α at the start of the step per particle (≥ 1; ignored for dense materials).
    pub distension: &'a [f64],
    /// P-α model per material index (`None`: dense matrix, α plays no role).
    pub models: &'a [Option<PAlpha>],
}

impl PorosityView<'_> {
    /// The P-α model of material `material`, if porous.
    #[inline]
    pub fn model(&self, material: u16) -> Option<&PAlpha> {
        self.models.get(material as usize).and_then(Option::as_ref)
    }
}

/// The artificial-stress inputs of one evaluation (Monaghan 2000; Gray et al. 2001).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ArtificialStressView {
    /// ε and n (only used when `enabled`).
    pub settings: ArtificialStress,
    /// η of h = η·Δp, so that the particle spacing Δp in f_ij = W(r)/W(Δp) is h̄/η.
    pub h_factor: f64,
}

/// Evaluates all time derivatives at `state` (hydrodynamics only: no material has strength).
pub fn evaluate(
    state: &StateView<'_>,
    materials: &[SphMaterial],
    cfg: &RhsConfig,
) -> Result<Derivatives, NeighbourError> {
    evaluate_with_stress(state, None, materials, cfg)
}

/// Evaluates all time derivatives at `state`, with deviatoric stress when `stress` is given.
///
/// Order (physics.md §2): neighbours → EOS → tension limit of the strength model → return of
/// the trial S onto the yield surface → pair loop with σ = −P·I + S, which also sums the
/// velocity gradient and the correction matrix M → per particle: L, ∇v, dS/dt (Hooke +
/// Jaumann). The stress work S:ε̇/ρ in du/dt is the pair form paired with the stress force
/// (`interactions::stress_energy`), so total energy is conserved to time-integration error.
/// With `stress = None` the arithmetic is exactly the hydrodynamic one.
pub fn evaluate_with_stress(
    state: &StateView<'_>,
    stress: Option<StressView<'_>>,
    materials: &[SphMaterial],
    cfg: &RhsConfig,
) -> Result<Derivatives, NeighbourError> {
    evaluate_with_models(state, stress, None, None, materials, cfg)
}

/// [`evaluate_with_stress`] with P-α porosity when `porosity` is given (physics.md §4).
///
/// For a porous particle the EOS step first projects α onto the crush curve at the evaluated
/// (ρ, u) ([`PAlpha::update`], which never increases α), then uses P = P_s(αρ, u)/α and the
/// interpolated sound speed; its dS/dt is the porous rate
/// [`deviatoric_rate`](crate::sph::porosity::deviatoric_rate) with the factor f and dα/dt of
/// [`PAlpha::alpha_rate`] at the evaluated rates. Dense particles, and every particle when
/// `porosity = None`, follow exactly the arithmetic of [`evaluate_with_stress`].
///
/// With an enabled `artificial`, dv_i/dt gains the pair term
/// m_j f_ijⁿ (R_i + R_j)·∇_iW_ij of [`artificial_stress`](crate::sph::artificial_stress), with
/// R from σ = −P·I + S (S the returned stress, zero for fluids and in runs without strength)
/// and f_ij = W(r_ij, h̄)/W(h̄/η, h̄). Disabled or `None`, the arithmetic is unchanged.
pub fn evaluate_with_models(
    state: &StateView<'_>,
    stress: Option<StressView<'_>>,
    porosity: Option<PorosityView<'_>>,
    artificial: Option<ArtificialStressView>,
    materials: &[SphMaterial],
    cfg: &RhsConfig,
) -> Result<Derivatives, NeighbourError> {
    let nl = find_neighbours(
        state.position_m,
        state.smoothing_length_m,
        cfg.kernel.dimension(),
        cfg.max_neighbours,
    )?;
    Ok(evaluate_with_neighbours(
        state, &nl, stress, porosity, artificial, materials, cfg, false,
    ))
}

/// [`evaluate_with_models`] with the neighbour list `nl` of `state` given (for instance from
/// a [`NeighbourCache`](crate::sph::neighbour_cache::NeighbourCache)); `cfg.max_neighbours`
/// is not checked again. `viscous_heating` asks for [`Derivatives::viscous_heating_rate`]
/// (zeros without it, so that a run without the energy budget keeps the pair loop it had).
#[allow(clippy::too_many_arguments)]
pub fn evaluate_with_neighbours(
    state: &StateView<'_>,
    nl: &NeighbourList,
    stress: Option<StressView<'_>>,
    porosity: Option<PorosityView<'_>>,
    artificial: Option<ArtificialStressView>,
    materials: &[SphMaterial],
    cfg: &RhsConfig,
    viscous_heating: bool,
) -> Derivatives {
    let n = state.mass_kg.len();
    let k = cfg.kernel;
    let h = state.smoothing_length_m;
    let x = state.position_m;
    let v = state.velocity_ms;
    let m = state.mass_kg;

    let density: Vec<f64> = match cfg.density_mode {
        DensityMode::Continuity => state.density_kgm3.to_vec(),
        DensityMode::Summation => (0..n)
            .into_par_iter()
            .map(|i| {
                let mut rho = m[i] * k.w(0.0, h[i]);
                for &j in nl.of(i) {
                    let j = j as usize;
                    let r = dist(x[i], x[j]);
                    rho += m[j] * k.w(r, 0.5 * (h[i] + h[j]));
                }
                rho
            })
            .collect(),
    };

    // EOS; for a porous particle, α projected onto the crush curve at this state and the porous
    // P and c instead (P-α evaluates the EOS itself, so the dense call would be wasted).
    // One pass straight into the three columns (a nested unzip).
    let (mut pressure, (sound, alpha)): (Vec<f64>, (Vec<f64>, Vec<f64>)) = (0..n)
        .into_par_iter()
        .map(|i| {
            let mat = &materials[state.material[i] as usize];
            let u = state.internal_energy_jkg[i];
            match porosity
                .as_ref()
                .and_then(|pv| Some((pv.distension[i], pv.model(state.material[i])?)))
            {
                Some((alpha, pa)) => {
                    let st = pa.update(alpha, density[i], u, &mat.eos);
                    (st.pressure_pa, (st.sound_speed_ms, st.alpha))
                }
                None => {
                    let (p, c) = mat.pressure_sound_speed(density[i], u);
                    (p, (c, 1.0))
                }
            }
        })
        .unzip();

    // Strength: P after the model's tension treatment, S returned onto the yield surface.
    let returned: Option<Vec<Tensor3>> = stress.map(|sv| {
        pressure
            .par_iter_mut()
            .enumerate()
            .map(|(i, p)| match &sv.solids[state.material[i] as usize] {
                Some(solid) => {
                    let (pr, s) = limit_and_return(
                        solid,
                        sv.damage_of(solid, i),
                        *p,
                        &sv.deviatoric_stress_pa[i],
                        density[i],
                        alpha[i],
                    );
                    *p = pr;
                    s
                }
                None => ZERO,
            })
            .collect()
    });
    let distension: Option<Vec<f64>> = porosity.map(|_| alpha);
    // S/ρ² per particle as six components: the pair loop reads each neighbour's.
    let s_over_rho2: Vec<Sym3> = returned.as_ref().map_or_else(Vec::new, |s| {
        s.par_iter()
            .zip(&density)
            .map(|(s, &rho)| {
                let w = 1.0 / (rho * rho);
                tensor::to_sym(s).map(|c| c * w)
            })
            .collect()
    });

    // Artificial stress: R_i from the total stress σ = −P·I + S (tension positive).
    let artificial = artificial.filter(|a| a.settings.enabled);
    let r_art: Option<Vec<Tensor3>> = artificial.map(|a| {
        (0..n)
            .into_par_iter()
            .map(|i| {
                let s = returned.as_ref().map_or(ZERO, |s| s[i]);
                let sigma: Tensor3 = std::array::from_fn(|r| {
                    std::array::from_fn(|c| s[r][c] - if r == c { pressure[i] } else { 0.0 })
                });
                a.settings.stress_tensor(&sigma, density[i])
            })
            .collect()
    });

    let balsara = if materials.iter().any(|mt| mt.viscosity.balsara) {
        Some(balsara_factors(state, &density, &sound, materials, nl, &k))
    } else {
        None
    };

    // Everything the pair loop reads about a neighbour, packed per particle: one or two cache
    // lines per neighbour instead of a miss in each of ten arrays.
    let packed: Vec<Packed> = (0..n)
        .into_par_iter()
        .map(|i| {
            let visc = &materials[state.material[i] as usize].viscosity;
            Packed {
                x: x[i],
                v: v[i],
                h: h[i],
                m: m[i],
                rho: density[i],
                c: sound[i],
                p_over_rho2: pressure[i] / (density[i] * density[i]),
                m_over_rho: m[i] / density[i],
                alpha: visc.alpha,
                beta: visc.beta,
                balsara: balsara.as_ref().map_or(1.0, |f| f[i]),
                material: state.material[i],
            }
        })
        .collect();
    drop(balsara);

    let mut acceleration = vec![[0.0; 3]; n];
    let mut density_rate = vec![0.0; n];
    let mut energy_rate = vec![0.0; n];
    let mut viscous_heating_rate = vec![0.0; n];
    let mut max_mu = vec![0.0; n];
    let dim = k.dimension();
    let pairs = PairLoop {
        packed: &packed,
        nl,
        kernel: k,
        continuity: cfg.density_mode == DensityMode::Continuity,
        r_art: r_art.as_deref(),
        artificial,
        s_over_rho2: &s_over_rho2,
        slip: cfg.interfaces == Interfaces::Slip,
    };

    let mut stress_rate = Vec::new();
    match (&stress, &returned) {
        (Some(sv), Some(s_ret)) => {
            stress_rate = vec![ZERO; n];
            (
                &mut acceleration[..],
                &mut density_rate[..],
                &mut energy_rate[..],
                &mut viscous_heating_rate[..],
                &mut max_mu[..],
                &mut stress_rate[..],
            )
                .into_par_iter()
                .enumerate()
                .for_each(|(i, (acc, drho, du, dq, mmax, sdot))| {
                    let r = if viscous_heating {
                        pairs.sums::<true, true>(i)
                    } else {
                        pairs.sums::<true, false>(i)
                    };
                    *acc = r.acceleration;
                    *drho = r.density_rate;
                    *mmax = r.max_mu;
                    *du = r.energy_rate;
                    *dq = r.viscous_heating_rate;
                    if let Some(solid) = &sv.solids[state.material[i] as usize] {
                        let grad_v = corrected_velocity_gradient(&r.grad_raw, &r.m_corr, dim);
                        *sdot = deviatoric_stress_rate(&s_ret[i], &grad_v, solid.shear_modulus_pa);
                        if let (Some(pv), Some(alpha)) = (&porosity, &distension)
                            && let Some(pa) = pv.model(state.material[i])
                        {
                            let eos = &materials[state.material[i] as usize].eos;
                            let rate = pa.alpha_rate(
                                alpha[i],
                                density[i],
                                state.internal_energy_jkg[i],
                                r.density_rate,
                                r.energy_rate,
                                eos,
                            );
                            *sdot = deviatoric_rate(sdot, &s_ret[i], alpha[i], &rate);
                        }
                    }
                });
        }
        _ => {
            (
                &mut acceleration[..],
                &mut density_rate[..],
                &mut energy_rate[..],
                &mut viscous_heating_rate[..],
                &mut max_mu[..],
            )
                .into_par_iter()
                .enumerate()
                .for_each(|(i, (acc, drho, du, dq, mmax))| {
                    let r = if viscous_heating {
                        pairs.sums::<false, true>(i)
                    } else {
                        pairs.sums::<false, false>(i)
                    };
                    *acc = r.acceleration;
                    *drho = r.density_rate;
                    *du = r.energy_rate;
                    *dq = r.viscous_heating_rate;
                    *mmax = r.max_mu;
                });
        }
    }

    Derivatives {
        acceleration_ms2: acceleration,
        density_rate,
        energy_rate,
        viscous_heating_rate,
        max_mu_ms: max_mu,
        density_kgm3: density,
        pressure_pa: pressure,
        sound_speed_ms: sound,
        pair_count: nl.total(),
        stress_rate,
    }
}

/// The neighbour sums of one particle.
struct PairSums {
    acceleration: [f64; 3],
    density_rate: f64,
    energy_rate: f64,
    viscous_heating_rate: f64,
    max_mu: f64,
    /// Σ_j (m_j/ρ_i)(v_j − v_i) ⊗ ∇_iW_ij (zero without strength).
    grad_raw: Tensor3,
    /// M = Σ_j (m_j/ρ_i)(x_j − x_i) ⊗ ∇_iW_ij (zero without strength).
    m_corr: Tensor3,
}

/// What the pair loop reads: the packed particles, their neighbour lists and the optional
/// per-particle tensors of artificial stress and deviatoric stress.
struct PairLoop<'a> {
    packed: &'a [Packed],
    nl: &'a NeighbourList,
    kernel: Kernel,
    continuity: bool,
    r_art: Option<&'a [Tensor3]>,
    artificial: Option<ArtificialStressView>,
    /// S/ρ² per particle (empty in a run without strength).
    s_over_rho2: &'a [Sym3],
    /// [`Interfaces::Slip`]: across materials impedance-weighted pressure, no deviatoric stress.
    slip: bool,
}

impl PairLoop<'_> {
    /// Sums over the neighbours of `i`. The list is taken four neighbours at a time, one per
    /// lane of an [`F64x4`], each lane with its own partial sums, which are added in a fixed
    /// order at the end ([`lane_sum`]); the result depends only on the list, not on the thread
    /// count or the instruction set. A short last group is padded with `i` itself, whose terms
    /// are exactly zero (x_ii = v_ii = 0, so ∇W = 0 and μ = 0). `STRESS` adds the
    /// deviatoric-stress terms and the velocity-gradient and correction sums; as a compile-time
    /// switch it keeps them out of the hydro loop. `HEAT` adds the viscous heating sum, in the
    /// same way kept out of runs without the energy budget.
    #[inline]
    fn sums<const STRESS: bool, const HEAT: bool>(&self, i: usize) -> PairSums {
        let k = self.kernel;
        let pi_ = &self.packed[i];
        let sp = F64x4::splat;
        let zero = sp(0.0);
        let half = sp(0.5);
        let (x_i, v_i) = (pi_.x.map(sp), pi_.v.map(sp));
        let (h_i, alpha_i, beta_i) = (sp(pi_.h), sp(pi_.alpha), sp(pi_.beta));
        let (c_i, rho_i, balsara_i) = (sp(pi_.c), sp(pi_.rho), sp(pi_.balsara));
        let p_i = sp(pi_.p_over_rho2);
        let s_i = if STRESS {
            self.s_over_rho2[i].map(sp)
        } else {
            [zero; 6]
        };
        let mut a = [zero; 3];
        let (mut d, mut e, mut q, mut worst) = (zero, zero, zero, zero);
        // Strength: Σ m_j (v_j − v_i) ⊗ ∇W and Σ m_j (x_j − x_i) ⊗ ∇W, divided by ρ_i below.
        let mut grad_raw = [[zero; 3]; 3];
        let mut m_corr = [zero; 6];
        for group in self.nl.of(i).chunks(4) {
            let mut js = [i as u32; 4];
            js[..group.len()].copy_from_slice(group);
            let p = js.map(|j| &self.packed[j as usize]);
            // One field of the four neighbours as a vector.
            macro_rules! lanes {
                ($($f:tt)+) => {
                    F64x4::new([p[0].$($f)+, p[1].$($f)+, p[2].$($f)+, p[3].$($f)+])
                };
            }
            let x_j = [lanes!(x[0]), lanes!(x[1]), lanes!(x[2])];
            let v_j = [lanes!(v[0]), lanes!(v[1]), lanes!(v[2])];
            let m_j = lanes!(m);
            let xij = sub(x_i, x_j);
            let vij = sub(v_i, v_j);
            let r2 = dot(xij, xij);
            let r = r2.sqrt();
            let h_bar = half * (h_i + lanes!(h));
            let gw = kernel_gradient(k.dw_dr(r, h_bar), xij, r);
            let mu_ij = mu(h_bar, dot(vij, xij), r2);
            // Slip interfaces: per lane 1 where j shares i's material and 0 across an interface,
            // its complement, and the two particles' impedance shares.
            let slip = self.slip.then(|| {
                let same = F64x4::new(p.map(|pj| {
                    if pj.material == pi_.material {
                        1.0
                    } else {
                        0.0
                    }
                }));
                let (z_i, z_j) = (rho_i * c_i, lanes!(rho) * lanes!(c));
                let shares = (interface_share(z_i, z_j), interface_share(z_j, z_i));
                (same, sp(1.0) - same, shares)
            });
            let (alpha_j, beta_j) = (lanes!(alpha), lanes!(beta));
            let (mut alpha_ij, mut beta_ij) =
                (half * (alpha_i + alpha_j), half * (beta_i + beta_j));
            if let Some((same, across, _)) = slip {
                // Across a slip interface the softer side's dissipation: a boulder's α = 1 would
                // otherwise drag the matrix sliding past it (FSISPH reduces its viscosity across
                // slide surfaces for the same reason).
                alpha_ij = same * alpha_ij + across * alpha_i.lt_select(alpha_j, alpha_i, alpha_j);
                beta_ij = same * beta_ij + across * beta_i.lt_select(beta_j, beta_i, beta_j);
            }
            let pi_ij = viscosity_pi(
                alpha_ij,
                beta_ij,
                half * (c_i + lanes!(c)),
                half * (rho_i + lanes!(rho)),
                mu_ij,
            ) * (half * (balsara_i + lanes!(balsara)));
            worst = worst.max(-mu_ij);
            let p_j = lanes!(p_over_rho2);
            // Across an interface each particle's pressure, work and density change follow the
            // contact velocity v* (see `interface_share`): a stiff boulder's density does not
            // follow the soft matrix sliding past it, and the matrix sees the boulder as a wall.
            let (p_i_pair, p_j_pair, v_cont) = match slip {
                Some((same, across, (share_i, share_j))) => {
                    let rho_j = lanes!(rho);
                    (
                        same * p_i + across * interface_term(share_i, p_i, rho_i, rho_j),
                        same * p_j + across * interface_term(share_j, p_j, rho_j, rho_i),
                        vij.map(|c| c * (same + across * share_i)),
                    )
                }
                None => (p_i, p_j, vij),
            };
            let f = momentum(m_j, p_i_pair + p_j_pair, pi_ij, gw);
            e += energy(m_j, p_i_pair, pi_ij, vij, gw);
            if HEAT {
                q += viscous_heating(m_j, pi_ij, vij, gw);
            }
            d += continuity(lanes!(m_over_rho), v_cont, gw);
            if STRESS {
                let s = js.map(|j| &self.s_over_rho2[j as usize]);
                let s_j: [F64x4; 6] =
                    std::array::from_fn(|c| F64x4::new([s[0][c], s[1][c], s[2][c], s[3][c]]));
                let (mut t_i, mut t_j) = (traction(&s_i, gw), traction(&s_j, gw));
                if let Some((same, ..)) = slip {
                    t_i = t_i.map(|c| c * same);
                    t_j = t_j.map(|c| c * same);
                }
                let fs = stress_momentum(m_j, t_i, t_j);
                for c in 0..3 {
                    a[c] += f[c] + fs[c];
                }
                e += stress_energy(m_j, t_i, vij);
                let mut g = velocity_gradient_term(m_j, v_i, v_j, gw);
                let mut m = correction_term(m_j, x_i, x_j, gw);
                if let Some((same, ..)) = slip {
                    // A slipping body's strain comes from its own particles, or the stress it
                    // builds from its neighbour's motion could not act back on that neighbour.
                    g = g.map(|row| row.map(|c| c * same));
                    m = m.map(|c| c * same);
                }
                for r in 0..3 {
                    for c in 0..3 {
                        grad_raw[r][c] += g[r][c];
                    }
                }
                for c in 0..6 {
                    m_corr[c] += m[c];
                }
            } else {
                for c in 0..3 {
                    a[c] += f[c];
                }
            }
        }
        let mut acceleration = a.map(lane_sum);
        let mut energy_rate = lane_sum(e);
        if let Some((fa, ea)) = self.artificial_sums(i) {
            for c in 0..3 {
                acceleration[c] += fa[c];
            }
            energy_rate += ea;
        }
        let inv_rho = 1.0 / pi_.rho;
        PairSums {
            acceleration,
            density_rate: if self.continuity {
                pi_.rho * lane_sum(d)
            } else {
                0.0
            },
            energy_rate,
            viscous_heating_rate: lane_sum(q),
            max_mu: lane_max_or_zero(worst),
            // The weight m_j/ρ_i of both sums.
            grad_raw: if STRESS {
                grad_raw.map(|row| row.map(|c| lane_sum(c) * inv_rho))
            } else {
                ZERO
            },
            m_corr: if STRESS {
                tensor::from_sym(&m_corr.map(|c| lane_sum(c) * inv_rho))
            } else {
                ZERO
            },
        }
    }

    /// The artificial-stress terms (dv_i/dt, du_i/dt) of particle `i`, summed in list order;
    /// `None` when the run has none.
    fn artificial_sums(&self, i: usize) -> Option<([f64; 3], f64)> {
        let (ra, av) = (self.r_art?, self.artificial?);
        let k = self.kernel;
        let pi_ = &self.packed[i];
        let ri = &ra[i];
        let mut a = [0.0f64; 3];
        let mut e = 0.0f64;
        for &j in self.nl.of(i) {
            let rj = &ra[j as usize];
            if *ri == ZERO && *rj == ZERO {
                continue;
            }
            let pj = &self.packed[j as usize];
            let xij = sub(pi_.x, pj.x);
            let r = dot(xij, xij).sqrt();
            let h_bar = 0.5 * (pi_.h + pj.h);
            let gw = kernel_gradient(k.dw_dr(r, h_bar), xij, r);
            let w_dp = k.w(h_bar / av.h_factor, h_bar);
            let factor = av.settings.pair_factor(k.w(r, h_bar), w_dp);
            let fa = artificial_stress::acceleration(pj.m, factor, ri, rj, gw);
            for c in 0..3 {
                a[c] += fa[c];
            }
            e += artificial_stress::power(sub(pi_.v, pj.v), fa);
        }
        Some((a, e))
    }
}

/// P after the strength model's treatment of tension, and the trial S returned onto the yield
/// surface at that P, both at the particle's damage `damage`, bulk density `density_kgm3` and
/// distension `distension` (1 if dense; these two enter only through the low-density
/// weakening; physics.md §5, §6). The plastic work is not added to u separately: the
/// energy equation's stress work with the returned S already contains it
/// (`strength::radial_return`).
#[inline]
pub fn limit_and_return(
    solid: &SolidMaterial,
    damage: f64,
    pressure_pa: f64,
    s_trial: &Tensor3,
    density_kgm3: f64,
    distension: f64,
) -> (f64, Tensor3) {
    let strength = solid.strength_at(density_kgm3, distension);
    let p = strength.limit_tension(pressure_pa, damage);
    let r = strength.return_to_yield(s_trial, p, damage, solid.shear_modulus_pa, density_kgm3);
    (p, r.stress)
}

/// ∇v = G_raw·M⁻¹ from G_raw = Σ_j (m_j/ρ_i)(v_j − v_i) ⊗ ∇W and M = Σ_j (m_j/ρ_i)(x_j − x_i) ⊗ ∇W.
///
/// This is physics.md's Σ_j (m_j/ρ_i)(v_j − v_i)^α (L_i∇W)^β with L_i = (M⁻¹)ᵀ (the weight is
/// explained at [`velocity_gradient_term`]), the index order
/// that recovers a linear velocity field exactly (`docs/physics.md` §1). Here ∇_iW_ij is radial,
/// so M is symmetric and L = M⁻¹ is the same matrix, also at free surfaces. Only the leading `dimension`×`dimension` block is inverted
/// (the other kernel-gradient components are zero). Following physics.md §1, L falls back to I
/// (the plain SPH gradient) when M is singular, |det L| ∉ [0.2, 5] or some |L_ab| > 5.
pub fn corrected_velocity_gradient(grad_raw: &Tensor3, m: &Tensor3, dimension: usize) -> Tensor3 {
    let minv = correction_inverse(m, dimension);
    std::array::from_fn(|a| {
        std::array::from_fn(|b| (0..3).map(|g| grad_raw[a][g] * minv[g][b]).sum())
    })
}

/// M⁻¹ on the `dimension` block (identity elsewhere), or I when the correction is rejected.
fn correction_inverse(m: &Tensor3, dimension: usize) -> Tensor3 {
    let mut inv = IDENTITY;
    let det = match dimension {
        1 => {
            inv[0][0] = 1.0 / m[0][0];
            m[0][0]
        }
        2 => {
            let det = m[0][0] * m[1][1] - m[0][1] * m[1][0];
            inv[0][0] = m[1][1] / det;
            inv[0][1] = -m[0][1] / det;
            inv[1][0] = -m[1][0] / det;
            inv[1][1] = m[0][0] / det;
            det
        }
        _ => {
            let c = |r: usize, s: usize| {
                let (r1, r2, s1, s2) = ((r + 1) % 3, (r + 2) % 3, (s + 1) % 3, (s + 2) % 3);
                m[r1][s1] * m[r2][s2] - m[r1][s2] * m[r2][s1]
            };
            let det = m[0][0] * c(0, 0) + m[0][1] * c(0, 1) + m[0][2] * c(0, 2);
            for (a, row) in inv.iter_mut().enumerate() {
                for (b, x) in row.iter_mut().enumerate() {
                    // (M⁻¹)_ab = cofactor_ba / det.
                    *x = c(b, a) / det;
                }
            }
            det
        }
    };
    let det_l = 1.0 / det;
    let ok = det.is_finite()
        && det != 0.0
        && (0.2..=5.0).contains(&det_l.abs())
        && inv
            .iter()
            .flatten()
            .all(|x| x.is_finite() && x.abs() <= 5.0);
    if ok { inv } else { IDENTITY }
}

/// Per-particle inputs of the pair loop, packed for locality.
struct Packed {
    x: [f64; 3],
    v: [f64; 3],
    h: f64,
    m: f64,
    rho: f64,
    c: f64,
    p_over_rho2: f64,
    m_over_rho: f64,
    alpha: f64,
    beta: f64,
    /// Balsara factor (1 when the switch is off).
    balsara: f64,
    /// Material index (read only with [`Interfaces::Slip`]).
    material: u16,
}

/// Balsara factor per particle from SPH estimates of ∇·v and ∇×v (1 for materials without
/// the switch, so the pair mean only softens pairs where both ends ask for it).
fn balsara_factors(
    state: &StateView<'_>,
    density: &[f64],
    sound: &[f64],
    materials: &[SphMaterial],
    nl: &NeighbourList,
    k: &Kernel,
) -> Vec<f64> {
    let (x, v, m, h) = (
        state.position_m,
        state.velocity_ms,
        state.mass_kg,
        state.smoothing_length_m,
    );
    (0..x.len())
        .into_par_iter()
        .map(|i| {
            if !materials[state.material[i] as usize].viscosity.balsara {
                return 1.0;
            }
            let mut div = 0.0;
            let mut curl = [0.0f64; 3];
            for &j in nl.of(i) {
                let j = j as usize;
                let xij = sub(x[i], x[j]);
                let r = dot(xij, xij).sqrt();
                let gw = kernel_gradient(k.dw_dr(r, 0.5 * (h[i] + h[j])), xij, r);
                // v_ji = v_j − v_i: ∇·v_i = Σ (m_j/ρ_i) v_ji·∇_iW, ∇×v_i = Σ (m_j/ρ_i) ∇_iW × v_ji.
                let vji = sub(v[j], v[i]);
                let w = m[j] / density[i];
                div += w * dot(vji, gw);
                curl[0] += w * (gw[1] * vji[2] - gw[2] * vji[1]);
                curl[1] += w * (gw[2] * vji[0] - gw[0] * vji[2]);
                curl[2] += w * (gw[0] * vji[1] - gw[1] * vji[0]);
            }
            balsara_factor(div, dot(curl, curl).sqrt(), sound[i], h[i])
        })
        .collect()
}

#[inline]
fn sub<T: Real>(a: [T; 3], b: [T; 3]) -> [T; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

#[inline]
fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    let d = sub(a, b);
    dot(d, d).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sph::kernel::KernelKind;

    /// Murnaghan basalt (K = 26.7 GPa, n = 5.5) as the single material of a test run.
    fn rock() -> (crate::sph::eos::Eos, [SphMaterial; 1]) {
        use crate::sph::eos::{Eos, Murnaghan};
        use crate::sph::interactions::ViscosityParams;
        let eos = Eos::Murnaghan(Murnaghan {
            rho0_kgm3: 2700.0,
            k0_pa: 26.7e9,
            n: 5.5,
            rho_limit: 0.0,
        });
        let materials = [SphMaterial {
            name: "rock".into(),
            eos: eos.clone(),
            viscosity: ViscosityParams::default(),
        }];
        (eos, materials)
    }

    /// Two particles of a stretched Murnaghan solid (P < 0), at rest: the artificial-stress
    /// pair term must be exactly m f_ijⁿ (R_i + R_j)·∇W with R_xx = −ε(−P)/ρ², antisymmetric,
    /// absent in compression, and a disabled setting must leave every bit unchanged.
    #[test]
    fn artificial_stress_pair_term_by_hand() {
        use crate::sph::eos::EquationOfState;
        let k = Kernel::new(KernelKind::CubicSpline, 1);
        let (eos, materials) = rock();
        let cfg = RhsConfig {
            kernel: k,
            density_mode: DensityMode::Continuity,
            max_neighbours: 8,
            interfaces: Default::default(),
        };
        let (h, r, m) = (0.8, 1.0, 2.0);
        let x = [[0.0; 3], [r, 0.0, 0.0]];
        let v = [[0.0; 3]; 2];
        let settings = ArtificialStress {
            enabled: true,
            epsilon: 0.3,
            exponent: 4.0,
        };
        let view = ArtificialStressView {
            settings,
            h_factor: 1.2,
        };
        for rho in [2600.0, 2800.0] {
            let state = StateView {
                position_m: &x,
                velocity_ms: &v,
                mass_kg: &[m, m],
                density_kgm3: &[rho, rho],
                internal_energy_jkg: &[1.0, 1.0],
                smoothing_length_m: &[h, h],
                material: &[0, 0],
            };
            let plain = evaluate(&state, &materials, &cfg).unwrap();
            let off = ArtificialStressView {
                settings: ArtificialStress {
                    enabled: false,
                    ..settings
                },
                ..view
            };
            let same = evaluate_with_models(&state, None, None, Some(off), &materials, &cfg);
            assert_eq!(same.unwrap(), plain);
            let on =
                evaluate_with_models(&state, None, None, Some(view), &materials, &cfg).unwrap();
            let p = eos.pressure_sound_speed(rho, 1.0).0;
            let r_xx = if p < 0.0 {
                -0.3 * -p / (rho * rho)
            } else {
                0.0
            };
            let f = (k.w(r, h) / k.w(h / 1.2, h)).powi(4);
            // ∇_0W_01 points along x_0 − x_1 = −x̂.
            let expect = -(m * f * 2.0 * r_xx * k.dw_dr(r, h));
            let d0 = on.acceleration_ms2[0][0] - plain.acceleration_ms2[0][0];
            let d1 = on.acceleration_ms2[1][0] - plain.acceleration_ms2[1][0];
            assert!(
                (d0 - expect).abs() <= 1e-12 * expect.abs().max(1e-300),
                "{d0} {expect}"
            );
            assert!((d0 + d1).abs() <= 1e-12 * d0.abs().max(1e-300));
            if p < 0.0 {
                // Tension: R < 0 and dW/dr < 0, so particle 0 (left) is pushed towards −x,
                // away from particle 1 (the repulsion that counters clumping).
                assert!(d0 < 0.0, "{d0}");
            } else {
                assert_eq!(d0, 0.0);
            }
        }
    }

    /// Basalt-stiff solid that does not yield at the test's stresses.
    fn elastic_rock() -> SolidMaterial {
        use crate::sph::strength::{StrengthModel, VonMises};
        SolidMaterial {
            shear_modulus_pa: 22.7e9,
            strength: StrengthModel::VonMises(VonMises {
                yield_strength_pa: 1e12,
            }),
            damage: 0.0,
            fracture: None,
            weakening: None,
        }
    }

    /// Settings of a 3D two-particle test with bonded and with slip interfaces.
    fn interface_configs() -> (RhsConfig, RhsConfig) {
        let bonded = RhsConfig {
            kernel: Kernel::new(KernelKind::CubicSpline, 3),
            density_mode: DensityMode::Continuity,
            max_neighbours: 8,
            interfaces: Interfaces::Bonded,
        };
        let slip = RhsConfig {
            interfaces: Interfaces::Slip,
            ..bonded
        };
        (bonded, slip)
    }

    /// Slip interfaces: across two materials of equal impedance a pair exerts its pressures
    /// alone (no deviatoric stress), in tension and in compression; within one material, and
    /// with bonded interfaces, the rates are those of the standard form, bit for bit.
    #[test]
    fn slip_interfaces_carry_only_pressure_across_materials() {
        let (_, [rock]) = rock();
        let other = SphMaterial {
            name: "other".into(),
            ..rock.clone()
        };
        let materials = [rock, other];
        let solid = elastic_rock();
        let solids = [Some(solid.clone()), Some(solid)];
        let s = [[[1e6, 2e5, 0.0], [2e5, -5e5, 0.0], [0.0, 0.0, -5e5]]; 2];
        let x = [[0.0; 3], [0.5, 0.2, 0.0]];
        let (bonded, slip) = interface_configs();
        // ρ0 = 2700: 2600 is in tension, 2800 in compression.
        for rho in [2600.0, 2800.0] {
            for material in [[0u16, 0], [0, 1]] {
                let state = StateView {
                    position_m: &x,
                    velocity_ms: &[[0.0; 3]; 2],
                    mass_kg: &[2.0, 2.0],
                    density_kgm3: &[rho, rho],
                    internal_energy_jkg: &[1.0, 1.0],
                    smoothing_length_m: &[0.8, 0.8],
                    material: &material,
                };
                let rates = |cfg: &RhsConfig| {
                    let view = StressView {
                        deviatoric_stress_pa: &s,
                        solids: &solids,
                        damage: &[],
                    };
                    evaluate_with_stress(&state, Some(view), &materials, cfg).unwrap()
                };
                let (b, sl) = (rates(&bonded), rates(&slip));
                if material[0] == material[1] {
                    assert_eq!(sl, b);
                    continue;
                }
                let hydro = evaluate(&state, &materials, &bonded).unwrap();
                assert_ne!(b.acceleration_ms2, hydro.acceleration_ms2);
                let a = sl.acceleration_ms2;
                assert_eq!([a[0][0] + a[1][0], a[0][1] + a[1][1]], [0.0, 0.0]);
                // Along the pair's axis: apart in compression, together in tension.
                assert_eq!(a[0][0] < 0.0, rho > 2700.0, "{:?}", a[0]);
                for (got, want) in a[0].iter().zip(hydro.acceleration_ms2[0]) {
                    assert!((got - want).abs() <= 1e-12 * want.abs(), "{:?}", a[0]);
                }
            }
        }
    }

    /// Slip interfaces: an approaching pair of two materials with different viscosity
    /// coefficients feels the smaller α and β (what bonded interfaces give when both materials
    /// have them), and with bonded interfaces the mean.
    #[test]
    fn slip_interfaces_take_the_smaller_viscosity() {
        use crate::sph::interactions::ViscosityParams;
        let (_, [rock]) = rock();
        let low = ViscosityParams {
            alpha: 0.01,
            beta: 0.02,
            balsara: false,
        };
        let other = SphMaterial {
            name: "other".into(),
            viscosity: low,
            ..rock.clone()
        };
        let both_low = [
            SphMaterial {
                viscosity: low,
                ..rock.clone()
            },
            other.clone(),
        ];
        let mixed = [rock, other];
        let (bonded, slip) = interface_configs();
        let state = StateView {
            position_m: &[[0.0; 3], [0.5, 0.2, 0.0]],
            velocity_ms: &[[40.0, 0.0, 0.0], [-40.0, 10.0, 0.0]],
            mass_kg: &[2.0, 2.0],
            density_kgm3: &[2700.0, 2700.0],
            internal_energy_jkg: &[1.0, 1.0],
            smoothing_length_m: &[0.8, 0.8],
            material: &[0, 1],
        };
        let got = evaluate(&state, &mixed, &slip).unwrap();
        let want = evaluate(&state, &both_low, &bonded).unwrap();
        let mean = evaluate(&state, &mixed, &bonded).unwrap();
        // The mean α ≈ 0.5 heats the pair far more than the smaller 0.01.
        assert!(mean.energy_rate[0] > 10.0 * got.energy_rate[0] && got.energy_rate[0] > 0.0);
        for i in 0..2 {
            let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * b.abs();
            assert!(close(got.energy_rate[i], want.energy_rate[i]), "{i}");
            for c in 0..3 {
                let (a, b) = (got.acceleration_ms2[i][c], want.acceleration_ms2[i][c]);
                assert!(
                    (a - b).abs() <= 1e-12 * want.acceleration_ms2[i][0].abs(),
                    "{i} {c}"
                );
            }
        }
    }

    /// Slip interfaces between a stiff and a soft material: each particle's dρ/dt is the bonded
    /// one times its impedance share 2 Z_j/(Z_i + Z_j) (Z = ρc); the pair conserves momentum
    /// and total energy, and each particle's compression work is (P/ρ²)·dρ/dt. Within one
    /// material the rates are the bonded ones, bit for bit.
    #[test]
    fn slip_interfaces_weight_pressure_work_and_density_by_impedance() {
        use crate::sph::eos::{Eos, EquationOfState, Murnaghan};
        let (_, [rock]) = rock();
        // A hundred times softer and lighter-packed: Z about ten times lower.
        let soft = SphMaterial {
            name: "soft".into(),
            eos: Eos::Murnaghan(Murnaghan {
                rho0_kgm3: 1600.0,
                k0_pa: 26.7e7,
                n: 5.5,
                rho_limit: 0.0,
            }),
            ..rock.clone()
        };
        let materials = [rock, soft];
        let (bonded, slip) = interface_configs();
        let x = [[0.0; 3], [0.5, 0.2, 0.0]];
        // Separating, so the artificial viscosity is off and only pressures act.
        let v = [[-0.3, 0.0, 0.1], [0.2, 0.1, 0.0]];
        let m = [2.0, 1.5];
        for (material, rho) in [([0u16, 0], [2750.0, 2750.0]), ([0, 1], [2750.0, 1650.0])] {
            let state = StateView {
                position_m: &x,
                velocity_ms: &v,
                mass_kg: &m,
                density_kgm3: &rho,
                internal_energy_jkg: &[1.0, 1.0],
                smoothing_length_m: &[0.8, 0.8],
                material: &material,
            };
            let b = evaluate(&state, &materials, &bonded).unwrap();
            let sl = evaluate(&state, &materials, &slip).unwrap();
            assert!(b.density_rate[0] < 0.0, "{:?}", b.density_rate);
            if material[0] == material[1] {
                assert_eq!(sl, b);
                continue;
            }
            let z: [f64; 2] = std::array::from_fn(|i| {
                let eos = &materials[material[i] as usize].eos;
                rho[i] * eos.pressure_sound_speed(rho[i], 1.0).1
            });
            assert!(z[0] / z[1] > 10.0, "{z:?}");
            let a = &sl.acceleration_ms2;
            let mut power = 0.0;
            for i in 0..2 {
                let share = 2.0 * z[1 - i] / (z[0] + z[1]);
                let want = b.density_rate[i] * share;
                assert!(
                    (sl.density_rate[i] - want).abs() <= 1e-12 * want.abs(),
                    "{i}"
                );
                let work = sl.pressure_pa[i] / (rho[i] * rho[i]) * sl.density_rate[i];
                assert!(
                    (sl.energy_rate[i] - work).abs() <= 1e-12 * work.abs(),
                    "{i}"
                );
                let net = m[0] * a[0][i] + m[1] * a[1][i];
                assert!(net.abs() <= 1e-12 * (m[0] * a[0][i]).abs(), "{i}: {net}");
                power += m[i] * (dot(v[i], a[i]) + sl.energy_rate[i]);
            }
            let scale = m[0] * sl.energy_rate[0].abs();
            assert!(power.abs() <= 1e-12 * scale, "{power} vs {scale}");
        }
    }

    /// The four-lane pair loop against a plain sequential sum of the scalar pair terms on a
    /// random cloud, whose neighbour counts are mostly not multiples of four (so the padded last
    /// group is exercised), with deviatoric stress: the lanes only reorder the sums, so every
    /// rate agrees to rounding, relative to the sum of the magnitudes of its terms.
    #[test]
    fn lane_loop_matches_sequential_scalar_sums() {
        use crate::sph::eos::EquationOfState;
        use rand::rngs::StdRng;
        use rand::{RngExt, SeedableRng};
        let mut rng = StdRng::seed_from_u64(11);
        let n = 400;
        let x: Vec<[f64; 3]> = (0..n)
            .map(|_| [(); 3].map(|_| rng.random::<f64>()))
            .collect();
        let v: Vec<[f64; 3]> = (0..n)
            .map(|_| [(); 3].map(|_| rng.random_range(-1.0..1.0)))
            .collect();
        let h: Vec<f64> = (0..n).map(|_| rng.random_range(0.06..0.12)).collect();
        let m: Vec<f64> = (0..n).map(|_| rng.random_range(0.5..1.5)).collect();
        let rho: Vec<f64> = (0..n).map(|_| rng.random_range(2600.0..2800.0)).collect();
        let u = vec![1e5; n];
        let s: Vec<Tensor3> = (0..n)
            .map(|_| {
                let c = [(); 6].map(|_| rng.random_range(-1e6..1e6));
                tensor::from_sym(&c)
            })
            .collect();
        let (eos, materials) = rock();
        let solid = elastic_rock();
        let solids = [Some(solid.clone())];
        let k = Kernel::new(KernelKind::CubicSpline, 3);
        let cfg = RhsConfig {
            kernel: k,
            density_mode: DensityMode::Continuity,
            max_neighbours: 400,
            interfaces: Default::default(),
        };
        let material = vec![0u16; n];
        let state = StateView {
            position_m: &x,
            velocity_ms: &v,
            mass_kg: &m,
            density_kgm3: &rho,
            internal_energy_jkg: &u,
            smoothing_length_m: &h,
            material: &material,
        };
        let view = StressView {
            deviatoric_stress_pa: &s,
            solids: &solids,
            damage: &[],
        };
        let got = evaluate_with_stress(&state, Some(view), &materials, &cfg).unwrap();

        let nl = find_neighbours(&x, &h, 3, 400).unwrap();
        let counts: Vec<usize> = (0..n).map(|i| nl.of(i).len()).collect();
        assert!(counts.iter().filter(|&&c| c % 4 != 0).count() > n / 2);
        assert!(counts.iter().all(|&c| c > 0), "{counts:?}");
        let ps: Vec<(f64, f64, Tensor3)> = (0..n)
            .map(|i| {
                let (p, c) = eos.pressure_sound_speed(rho[i], u[i]);
                let (p, s) = limit_and_return(&solid, 0.0, p, &s[i], rho[i], 1.0);
                (p, c, s)
            })
            .collect();
        let sr = |i: usize| tensor::to_sym(&ps[i].2).map(|c| c / (rho[i] * rho[i]));
        let close = |a: f64, b: f64, scale: f64| (a - b).abs() <= 1e-12 * scale;
        for i in 0..n {
            let (mut a, mut a_abs) = ([0.0; 3], [0.0; 3]);
            let (mut e, mut e_abs, mut d, mut d_abs, mut worst) = (0.0, 0.0, 0.0, 0.0, 0.0f64);
            let (mut g, mut mc) = (ZERO, [0.0; 6]);
            for &j in nl.of(i) {
                let j = j as usize;
                let xij = sub(x[i], x[j]);
                let vij = sub(v[i], v[j]);
                let r2 = dot(xij, xij);
                let r = r2.sqrt();
                let hb = 0.5 * (h[i] + h[j]);
                let gw = kernel_gradient(k.dw_dr(r, hb), xij, r);
                let mu_ij = mu(hb, dot(vij, xij), r2);
                let c_bar = 0.5 * (ps[i].1 + ps[j].1);
                let pi_ij = viscosity_pi(1.0, 2.0, c_bar, 0.5 * (rho[i] + rho[j]), mu_ij);
                worst = worst.max(-mu_ij);
                let (pi_r, pj_r) = (ps[i].0 / (rho[i] * rho[i]), ps[j].0 / (rho[j] * rho[j]));
                let f = momentum(m[j], pi_r + pj_r, pi_ij, gw);
                let t_i = traction(&sr(i), gw);
                let fs = stress_momentum(m[j], t_i, traction(&sr(j), gw));
                for c in 0..3 {
                    a[c] += f[c] + fs[c];
                    a_abs[c] += f[c].abs() + fs[c].abs();
                }
                let de = energy(m[j], pi_r, pi_ij, vij, gw) + stress_energy(m[j], t_i, vij);
                e += de;
                e_abs += de.abs();
                let dd = continuity(m[j] / rho[j], vij, gw);
                d += dd;
                d_abs += dd.abs();
                g = tensor::add(&g, &velocity_gradient_term(m[j], v[i], v[j], gw));
                for (sum, c) in mc.iter_mut().zip(correction_term(m[j], x[i], x[j], gw)) {
                    *sum += c;
                }
            }
            for c in 0..3 {
                assert!(
                    close(got.acceleration_ms2[i][c], a[c], a_abs[c]),
                    "a {i} {c}"
                );
            }
            assert!(close(got.energy_rate[i], e, e_abs), "du/dt {i}");
            assert!(
                close(got.density_rate[i], rho[i] * d, rho[i] * d_abs),
                "drho/dt {i}"
            );
            assert_eq!(got.max_mu_ms[i], worst, "max mu {i}");
            let grad = corrected_velocity_gradient(
                &tensor::scale(&g, 1.0 / rho[i]),
                &tensor::from_sym(&mc.map(|c| c / rho[i])),
                3,
            );
            let want = deviatoric_stress_rate(&ps[i].2, &grad, solid.shear_modulus_pa);
            let scale = want.iter().flatten().fold(0.0f64, |m, x| m.max(x.abs()));
            for (gotv, w) in got.stress_rate[i]
                .iter()
                .flatten()
                .zip(want.iter().flatten())
            {
                assert!((gotv - w).abs() <= 1e-9 * scale, "dS/dt {i}: {gotv} {w}");
            }
        }
    }

    /// G_raw and M of particle `i` of a cloud, as the pair loop sums them.
    fn sums(x: &[[f64; 3]], v: &[[f64; 3]], i: usize, h: f64, k: &Kernel) -> (Tensor3, Tensor3) {
        let (mut g, mut m) = (ZERO, ZERO);
        for j in 0..x.len() {
            let xij = sub(x[i], x[j]);
            let r = dot(xij, xij).sqrt();
            if j == i || r >= 2.0 * h {
                continue;
            }
            // Equal masses and densities: m_j/ρ_i = 1.
            let gw = kernel_gradient(k.dw_dr(r, h), xij, r);
            g = tensor::add(&g, &velocity_gradient_term(1.0, v[i], v[j], gw));
            m = tensor::add(&m, &velocity_gradient_term(1.0, x[i], x[j], gw));
        }
        (g, m)
    }

    #[test]
    fn corrected_gradient_is_exact_for_a_linear_field_at_a_free_surface() {
        // A half-space lattice (z ≥ 0) and a particle on its surface, where M is far from
        // a multiple of I (M_zz ≈ 0.49 against M_xx ≈ 0.78).
        let k = Kernel::new(KernelKind::CubicSpline, 3);
        let a: Tensor3 = [[0.3, -1.2, 0.5], [0.7, 0.1, -0.4], [-0.9, 0.6, 0.2]];
        let mut x = Vec::new();
        for i in -3i32..=3 {
            for j in -3i32..=3 {
                for l in 0..=3 {
                    // A slightly sheared lattice, so that M has off-diagonal terms.
                    x.push([i as f64 + 0.2 * l as f64, j as f64, l as f64]);
                }
            }
        }
        let v: Vec<[f64; 3]> = x
            .iter()
            .map(|p| std::array::from_fn(|r| (0..3).map(|c| a[r][c] * p[c]).sum()))
            .collect();
        let i = x.iter().position(|p| *p == [0.0, 0.0, 0.0]).unwrap();
        let (g, m) = sums(&x, &v, i, 1.2, &k);
        assert!(m[0][2].abs() > 1e-3 && m[2][2] < 0.7 * m[0][0], "{m:?}");
        // ∇_iW_ij is radial (∝ x_ij), so M = −Σ V (W'/r) x_ij ⊗ x_ij is symmetric: the two
        // index orders L = M⁻¹ and L = (M⁻¹)ᵀ coincide in this solver.
        let asym = (0..9)
            .map(|q| (m[q / 3][q % 3] - m[q % 3][q / 3]).abs())
            .fold(0.0f64, f64::max);
        assert!(asym < 1e-15, "{asym}");
        let grad = corrected_velocity_gradient(&g, &m, 3);
        for r in 0..3 {
            for c in 0..3 {
                assert!((grad[r][c] - a[r][c]).abs() < 1e-12, "{grad:?}");
            }
        }
        // Without the correction the surface gradient is badly off.
        let plain_err = (g[2][2] - a[2][2]).abs();
        assert!(plain_err > 0.05, "{plain_err}");
        // A singular M (no neighbours) falls back to the plain gradient.
        assert_eq!(correction_inverse(&ZERO, 3), IDENTITY);
    }
}
