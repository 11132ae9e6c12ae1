//! The loops of the right-hand side: neighbours → (summation density) → EOS → (Balsara) →
//! pair sums of continuity, momentum and energy. The pair physics lives in `interactions.rs`.
//!
//! Every per-particle sum runs on one thread over its neighbour list in list order, so the
//! result is bitwise independent of the number of threads.

use rayon::prelude::*;

use super::interactions::{
    balsara_factor, continuity, dot, energy, kernel_gradient, momentum, mu, viscosity_pi,
};
use super::kernel::Kernel;
use super::material_table::SphMaterial;
use super::neighbours::{NeighbourError, NeighbourList, find_neighbours};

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
}

/// Evaluates all time derivatives at `state`.
pub fn evaluate(
    state: &StateView<'_>,
    materials: &[SphMaterial],
    cfg: &RhsConfig,
) -> Result<Derivatives, NeighbourError> {
    let n = state.mass_kg.len();
    let k = cfg.kernel;
    let h = state.smoothing_length_m;
    let x = state.position_m;
    let v = state.velocity_ms;
    let m = state.mass_kg;
    let nl = find_neighbours(x, h, k.dimension(), cfg.max_neighbours)?;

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

    let (pressure, sound): (Vec<f64>, Vec<f64>) = (0..n)
        .into_par_iter()
        .map(|i| {
            materials[state.material[i] as usize]
                .pressure_sound_speed(density[i], state.internal_energy_jkg[i])
        })
        .unzip();

    let balsara = if materials.iter().any(|mt| mt.viscosity.balsara) {
        Some(balsara_factors(state, &density, &sound, materials, &nl, &k))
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
            }
        })
        .collect();
    drop(balsara);

    let mut acceleration = vec![[0.0; 3]; n];
    let mut density_rate = vec![0.0; n];
    let mut energy_rate = vec![0.0; n];
    let mut max_mu = vec![0.0; n];
    let continuity_on = cfg.density_mode == DensityMode::Continuity;
    (
        &mut acceleration[..],
        &mut density_rate[..],
        &mut energy_rate[..],
        &mut max_mu[..],
    )
        .into_par_iter()
        .enumerate()
        .for_each(|(i, (acc, drho, du, mmax))| {
            let pi_ = &packed[i];
            let mut a = [0.0f64; 3];
            let mut d = 0.0f64;
            let mut e = 0.0f64;
            let mut worst = 0.0f64;
            for &j in nl.of(i) {
                let pj = &packed[j as usize];
                let xij = sub(pi_.x, pj.x);
                let vij = sub(pi_.v, pj.v);
                let r2 = dot(xij, xij);
                let r = r2.sqrt();
                let h_bar = 0.5 * (pi_.h + pj.h);
                let gw = kernel_gradient(k.dw_dr(r, h_bar), xij, r);
                let vx = dot(vij, xij);
                let mu_ij = mu(h_bar, vx, r2);
                let pi_ij = if mu_ij < 0.0 {
                    let alpha = 0.5 * (pi_.alpha + pj.alpha);
                    let beta = 0.5 * (pi_.beta + pj.beta);
                    let c_bar = 0.5 * (pi_.c + pj.c);
                    let rho_bar = 0.5 * (pi_.rho + pj.rho);
                    viscosity_pi(alpha, beta, c_bar, rho_bar, mu_ij)
                        * (0.5 * (pi_.balsara + pj.balsara))
                } else {
                    0.0
                };
                worst = worst.max(-mu_ij);
                let f = momentum(pj.m, pi_.p_over_rho2 + pj.p_over_rho2, pi_ij, gw);
                a[0] += f[0];
                a[1] += f[1];
                a[2] += f[2];
                e += energy(pj.m, pi_.p_over_rho2, pi_ij, vij, gw);
                if continuity_on {
                    d += continuity(pj.m_over_rho, vij, gw);
                }
            }
            *acc = a;
            *drho = pi_.rho * d;
            *du = e;
            *mmax = worst;
        });

    Ok(Derivatives {
        acceleration_ms2: acceleration,
        density_rate,
        energy_rate,
        max_mu_ms: max_mu,
        density_kgm3: density,
        pressure_pa: pressure,
        sound_speed_ms: sound,
        pair_count: nl.total(),
    })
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
fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

#[inline]
fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    let d = sub(a, b);
    dot(d, d).sqrt()
}
