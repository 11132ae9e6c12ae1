//! P-α porosity (Jutzi, Benz & Michel 2008, Icarus 198, 242; physics.md §4).
//!
//! The distention α = ρ_s/ρ ≥ 1 relates the bulk density ρ to the matrix (solid) density ρ_s.
//! The matrix EOS gives P_s(ρ_s, u) and the bulk pressure is P = P_s(αρ, u)/α. Compaction
//! follows a crush curve α_crush(P), constant (α0) below the elastic limit P_e and 1 above the
//! full-compaction pressure P_s; pores never reopen (α never increases).
//!
//! Two ways to advance α are offered:
//! - [`PAlpha::update`]: the algebraic projection α = min(α_old, α_crush(P_s(αρ, u)/α)),
//!   solved for α at the current (ρ, u). It puts a compacting state exactly on the crush curve
//!   and is what the quasi-static tests use.
//! - [`PAlpha::alpha_rate`]: the rate form dα/dt of physics.md §4 for a Runge–Kutta
//!   integrator that carries α as a state variable, with the factor f that couples the
//!   deviatoric stress rate ([`deviatoric_rate`]).

use crate::sph::eos::EquationOfState;
use crate::sph::strength::tensor::{self, Tensor3};
use crate::sph::strength::{ParameterError, check_param};

const MODEL: &str = "p-alpha";

/// The crush curve α(P) between the elastic limit P_e and full compaction P_s.
#[derive(Clone, Copy, Debug, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(tag = "type", rename_all = "kebab-case", deny_unknown_fields)]
pub enum CrushCurve {
    /// α = 1 + (α0 − 1)((P_s − P)/(P_s − P_e))² (Jutzi et al. 2008).
    Quadratic,
    /// The steep two-stage curve: α = 1 + [(α0 − 1)/(α_e − 1)]·[(α_e − α_t)((P_t − P)/(P_t − P_e))^{n1}
    /// + (α_t − 1)((P_s − P)/(P_s − P_e))^{n2}], the first term only while P < P_t.
    Steep {
        /// Distention α_e at the elastic limit.
        alpha_e: f64,
        /// Distention α_t at the transition pressure.
        alpha_t: f64,
        /// Transition pressure P_t (Pa), P_e < P_t ≤ P_s.
        transition_pa: f64,
        /// Exponent n1 of the first stage.
        n1: f64,
        /// Exponent n2 of the second stage.
        n2: f64,
    },
}

/// P-α parameters (physics.md §4 table: porous basalt α0 = 1.25, P_e = 200 MPa, P_s = 2 GPa,
/// c_e = 1500 m/s).
#[derive(Clone, Copy, Debug, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct PAlpha {
    /// Initial distention α0 = 1/(1 − φ0) ≥ 1.
    pub alpha0: f64,
    /// Elastic limit P_e (Pa): no compaction below it.
    pub elastic_limit_pa: f64,
    /// Full-compaction pressure P_s (Pa): α = 1 at and above it.
    pub full_compaction_pa: f64,
    /// Crush-curve shape (TOML table with a `type` key).
    pub crush_curve: CrushCurve,
    /// Sound speed c_e of the uncompacted porous material (m/s); physics.md's default is
    /// ½√(A/ρ0) of the matrix EOS.
    pub porous_sound_speed_ms: f64,
}

/// State after [`PAlpha::update`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PAlphaState {
    /// New distention α (≤ the old one).
    pub alpha: f64,
    /// Bulk pressure P = P_s(αρ, u)/α (Pa).
    pub pressure_pa: f64,
    /// Sound speed interpolated between the matrix and the porous value (m/s).
    pub sound_speed_ms: f64,
}

/// Result of [`PAlpha::alpha_rate`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AlphaRate {
    /// dα/dt (1/s), never positive.
    pub dalpha_dt: f64,
    /// The deviatoric coupling factor f = 1 + (dα/dρ)ρ/α (1 when not compacting).
    pub stress_factor: f64,
}

impl PAlpha {
    /// Checks every parameter, including the crush-curve ordering.
    pub fn validate(&self) -> Result<(), ParameterError> {
        check_param(MODEL, "alpha0", self.alpha0, "finite and >= 1", |v| {
            v >= 1.0
        })?;
        check_param(
            MODEL,
            "elastic_limit_pa",
            self.elastic_limit_pa,
            "finite and >= 0",
            |v| v >= 0.0,
        )?;
        check_param(
            MODEL,
            "full_compaction_pa",
            self.full_compaction_pa,
            "finite and > elastic_limit_pa",
            |v| v > self.elastic_limit_pa,
        )?;
        check_param(
            MODEL,
            "porous_sound_speed_ms",
            self.porous_sound_speed_ms,
            "finite and > 0",
            |v| v > 0.0,
        )?;
        if let CrushCurve::Steep {
            alpha_e,
            alpha_t,
            transition_pa,
            n1,
            n2,
        } = self.crush_curve
        {
            check_param(MODEL, "alpha_e", alpha_e, "finite and > alpha_t", |v| {
                v > alpha_t
            })?;
            check_param(MODEL, "alpha_t", alpha_t, "finite and >= 1", |v| v >= 1.0)?;
            check_param(
                MODEL,
                "transition_pa",
                transition_pa,
                "finite, > elastic_limit_pa and <= full_compaction_pa",
                |v| v > self.elastic_limit_pa && v <= self.full_compaction_pa,
            )?;
            check_param(MODEL, "n1", n1, "finite and >= 1", |v| v >= 1.0)?;
            check_param(MODEL, "n2", n2, "finite and >= 1", |v| v >= 1.0)?;
        }
        Ok(())
    }

    /// Crush-curve distention α_crush(P): α0 for P ≤ P_e, 1 for P ≥ P_s.
    pub fn crush_alpha(&self, pressure_pa: f64) -> f64 {
        let (pe, ps) = (self.elastic_limit_pa, self.full_compaction_pa);
        if pressure_pa <= pe {
            return self.alpha0;
        }
        if pressure_pa >= ps {
            return 1.0;
        }
        let a0m1 = self.alpha0 - 1.0;
        let alpha = match self.crush_curve {
            CrushCurve::Quadratic => 1.0 + a0m1 * ((ps - pressure_pa) / (ps - pe)).powi(2),
            CrushCurve::Steep {
                alpha_e,
                alpha_t,
                transition_pa: pt,
                n1,
                n2,
            } => {
                let first = if pressure_pa < pt {
                    (alpha_e - alpha_t) * ((pt - pressure_pa) / (pt - pe)).powf(n1)
                } else {
                    0.0
                };
                let second = (alpha_t - 1.0) * ((ps - pressure_pa) / (ps - pe)).powf(n2);
                1.0 + a0m1 / (alpha_e - 1.0) * (first + second)
            }
        };
        alpha.max(1.0)
    }

    /// Crush-curve slope dα/dP (1/Pa); 0 outside (P_e, P_s) (no elastic branch, physics.md §4
    /// "0 is common practice").
    pub fn crush_slope(&self, pressure_pa: f64) -> f64 {
        let (pe, ps) = (self.elastic_limit_pa, self.full_compaction_pa);
        if pressure_pa <= pe || pressure_pa >= ps {
            return 0.0;
        }
        let a0m1 = self.alpha0 - 1.0;
        match self.crush_curve {
            CrushCurve::Quadratic => -2.0 * a0m1 * (ps - pressure_pa) / (ps - pe).powi(2),
            CrushCurve::Steep {
                alpha_e,
                alpha_t,
                transition_pa: pt,
                n1,
                n2,
            } => {
                let first = if pressure_pa < pt {
                    -(alpha_e - alpha_t) * n1 * ((pt - pressure_pa) / (pt - pe)).powf(n1 - 1.0)
                        / (pt - pe)
                } else {
                    0.0
                };
                let second =
                    -(alpha_t - 1.0) * n2 * ((ps - pressure_pa) / (ps - pe)).powf(n2 - 1.0)
                        / (ps - pe);
                a0m1 / (alpha_e - 1.0) * (first + second)
            }
        }
    }

    /// Sound speed c = c_m + (c_e − c_m)(α − 1)/(α0 − 1) when the matrix value c_m exceeds
    /// c_e, else c_m (physics.md §4).
    pub fn sound_speed(&self, alpha: f64, matrix_sound_speed_ms: f64) -> f64 {
        let (cm, ce) = (matrix_sound_speed_ms, self.porous_sound_speed_ms);
        if cm <= ce || self.alpha0 <= 1.0 {
            return cm;
        }
        let x = ((alpha - 1.0) / (self.alpha0 - 1.0)).clamp(0.0, 1.0);
        cm + (ce - cm) * x
    }

    /// Advances the distention to the current bulk density `density_kgm3` and specific energy
    /// `energy_jkg`: α = min(α_old, α_crush(P_s(αρ, u)/α)), with `eos` the matrix EOS.
    ///
    /// If the old distention is on or below the crush curve at the current state, it is kept
    /// (elastic loading or unloading). Otherwise the state is compacting and the root of
    /// g(α) = α − α_crush(P_s(αρ, u)/α) on [1, α_old] is found by the Illinois method (a
    /// bracketed secant); g(1) ≤ 0 < g(α_old) guarantees the bracket. It is unique whenever
    /// the matrix is stiffer than its pressure (ρ_s ∂P_s/∂ρ_s > P_s), true for solids.
    pub fn update(
        &self,
        alpha_old: f64,
        density_kgm3: f64,
        energy_jkg: f64,
        eos: &impl EquationOfState,
    ) -> PAlphaState {
        let state = |alpha: f64| {
            let (ps, cs) = eos.pressure_sound_speed(alpha * density_kgm3, energy_jkg);
            (ps / alpha, cs)
        };
        let g = |alpha: f64| alpha - self.crush_alpha(state(alpha).0);
        let alpha_old = alpha_old.max(1.0);
        let at_old = state(alpha_old);
        let g_old = alpha_old - self.crush_alpha(at_old.0);
        if g_old <= 0.0 {
            // Not compacting: the state at the old α is the answer (one EOS call).
            return PAlphaState {
                alpha: alpha_old,
                pressure_pa: at_old.0,
                sound_speed_ms: self.sound_speed(alpha_old, at_old.1),
            };
        }
        let alpha = {
            let (mut lo, mut g_lo) = (1.0, g(1.0));
            let (mut hi, mut g_hi) = (alpha_old, g_old);
            if g_lo >= 0.0 {
                // α = 1 is itself on the curve (P ≥ P_s when fully compacted).
                hi = 1.0;
            }
            let mut side = 0i8;
            for _ in 0..200 {
                if hi - lo <= 4.0 * f64::EPSILON * hi {
                    break;
                }
                let mut mid = (lo * g_hi - hi * g_lo) / (g_hi - g_lo);
                if !(mid > lo && mid < hi) {
                    mid = 0.5 * (lo + hi);
                }
                let gm = g(mid);
                if gm > 0.0 {
                    hi = mid;
                    g_hi = gm;
                    if side == 1 {
                        g_lo *= 0.5;
                    }
                    side = 1;
                } else if gm < 0.0 {
                    lo = mid;
                    g_lo = gm;
                    if side == -1 {
                        g_hi *= 0.5;
                    }
                    side = -1;
                } else {
                    lo = mid;
                    hi = mid;
                }
            }
            hi
        };
        let (pressure_pa, cs) = state(alpha);
        PAlphaState {
            alpha,
            pressure_pa,
            sound_speed_ms: self.sound_speed(alpha, cs),
        }
    }

    /// The rate form of physics.md §4 for bulk density rate `drho_dt` and energy rate `de_dt`:
    ///
    /// dα/dt = [u̇ ∂P_s/∂u + αρ̇ ∂P_s/∂ρ_s]·(dα/dP)/[α + (dα/dP)(P − ρ∂P_s/∂ρ_s)], then
    /// min(dα/dt, 0); f = 1 + (dα/dρ)ρ/α with
    /// dα/dρ = [(P/ρ²)∂P_s/∂u + α∂P_s/∂ρ_s]·(dα/dP)/[same denominator].
    ///
    /// dα/dP is the crush-curve slope while the state sits on the curve
    /// (α ≥ α_crush(P) − 10⁻⁹) and 0 below it, so reloading after unloading stays elastic
    /// until the curve is reached again. The partial derivatives of the matrix EOS come from
    /// central differences (relative step 10⁻⁶; one-sided in u near u = 0, where EOSs clamp
    /// negative energies).
    pub fn alpha_rate(
        &self,
        alpha: f64,
        density_kgm3: f64,
        energy_jkg: f64,
        drho_dt: f64,
        de_dt: f64,
        eos: &impl EquationOfState,
    ) -> AlphaRate {
        let none = AlphaRate {
            dalpha_dt: 0.0,
            stress_factor: 1.0,
        };
        let rho = density_kgm3;
        let rho_s = alpha * rho;
        let ps = |r: f64, u: f64| eos.pressure_sound_speed(r, u).0;
        let p = ps(rho_s, energy_jkg) / alpha;
        let slope = if alpha >= self.crush_alpha(p) - 1e-9 {
            self.crush_slope(p)
        } else {
            0.0
        };
        if slope == 0.0 {
            return none;
        }
        let dr = 1e-6 * rho_s;
        let dps_drho = (ps(rho_s + dr, energy_jkg) - ps(rho_s - dr, energy_jkg)) / (2.0 * dr);
        let du = 1e-6 * energy_jkg.abs().max(1.0);
        let dps_du = if energy_jkg > du {
            (ps(rho_s, energy_jkg + du) - ps(rho_s, energy_jkg - du)) / (2.0 * du)
        } else {
            (ps(rho_s, energy_jkg + du) - ps(rho_s, energy_jkg)) / du
        };
        let denom = alpha + slope * (p - rho * dps_drho);
        if denom == 0.0 || !denom.is_finite() {
            return none;
        }
        let dalpha_dt = ((de_dt * dps_du + alpha * drho_dt * dps_drho) * slope / denom).min(0.0);
        let dalpha_drho = (p / (rho * rho) * dps_du + alpha * dps_drho) * slope / denom;
        AlphaRate {
            dalpha_dt,
            stress_factor: 1.0 + dalpha_drho * rho / alpha,
        }
    }
}

/// Largest time step the compaction allows (physics.md §2: |Δα| ≤ 0.01 per step);
/// unlimited (∞) when α does not change.
#[inline]
pub fn alpha_time_step_limit(dalpha_dt: f64) -> f64 {
    if dalpha_dt != 0.0 {
        0.01 / dalpha_dt.abs()
    } else {
        f64::INFINITY
    }
}

/// Optional compaction damage (physics.md §4): with x = 1 − (α − 1)/(α0 − 1) and δ = 0.01,
/// D_p^{1/3} = [(x + δ)^{1/3} − δ^{1/3}]/[(1 + δ)^{1/3} − δ^{1/3}], so D_p = 0 at α0 and 1 at
/// α = 1. Combine with the tensile damage as D = min(1, D_t + D_p). Returns D_p.
pub fn compaction_damage(alpha: f64, alpha0: f64) -> f64 {
    if alpha0 <= 1.0 {
        return 0.0;
    }
    const DELTA: f64 = 0.01;
    let x = (1.0 - (alpha - 1.0) / (alpha0 - 1.0)).clamp(0.0, 1.0);
    let d13 = ((x + DELTA).cbrt() - DELTA.cbrt()) / ((1.0 + DELTA).cbrt() - DELTA.cbrt());
    d13.powi(3)
}

/// Deviatoric stress rate of porous material (physics.md §4, as in miluphcuda):
/// dS/dt = (f/α)(dS/dt)_Hooke+rot − (S/α²)·dα/dt, with `hooke_rate` the solid rate of
/// [`crate::sph::strength::hooke::deviatoric_stress_rate`] and `rate` from
/// [`PAlpha::alpha_rate`].
pub fn deviatoric_rate(hooke_rate: &Tensor3, s: &Tensor3, alpha: f64, rate: &AlphaRate) -> Tensor3 {
    tensor::add(
        &tensor::scale(hooke_rate, rate.stress_factor / alpha),
        &tensor::scale(s, -rate.dalpha_dt / (alpha * alpha)),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sph::eos::Tillotson;

    fn porous_basalt() -> PAlpha {
        PAlpha {
            alpha0: 1.25,
            elastic_limit_pa: 200e6,
            full_compaction_pa: 2e9,
            crush_curve: CrushCurve::Quadratic,
            porous_sound_speed_ms: 1500.0,
        }
    }

    fn jsc1a() -> PAlpha {
        PAlpha {
            alpha0: 1.72,
            elastic_limit_pa: 100.0,
            full_compaction_pa: 1.5e9,
            crush_curve: CrushCurve::Steep {
                alpha_e: 1.72,
                alpha_t: 1.0,
                transition_pa: 1.3e9,
                n1: 2.0,
                n2: 2.0,
            },
            porous_sound_speed_ms: 950.0,
        }
    }

    fn highly_porous() -> PAlpha {
        PAlpha {
            alpha0: 3.0,
            elastic_limit_pa: 1e6,
            full_compaction_pa: 213e6,
            crush_curve: CrushCurve::Steep {
                alpha_e: 4.64,
                alpha_t: 1.90,
                transition_pa: 68e6,
                n1: 12.0,
                n2: 3.0,
            },
            porous_sound_speed_ms: 500.0,
        }
    }

    #[test]
    fn crush_curves_by_hand_and_slope_matches() {
        let q = porous_basalt();
        assert_eq!(q.crush_alpha(0.0), 1.25);
        assert_eq!(q.crush_alpha(200e6), 1.25);
        assert_eq!(q.crush_alpha(2e9), 1.0);
        // Half-way: 1 + 0.25·0.25.
        assert!((q.crush_alpha(1.1e9) - 1.0625).abs() < 1e-15);
        let s = highly_porous();
        // Continuous at P_e: α0 exactly (the α_e normalisation cancels).
        assert!((s.crush_alpha(1e6 * (1.0 + 1e-12)) - 3.0).abs() < 1e-9);
        // At P_t only the second stage: 1 + (2/3.64)(0.9)((213 − 68)/212)³.
        let by_hand = 1.0 + 2.0 / 3.64 * 0.9 * ((213.0 - 68.0) / 212.0f64).powi(3);
        assert!((s.crush_alpha(68e6) - by_hand).abs() < 1e-12);
        for m in [porous_basalt(), jsc1a(), highly_porous()] {
            m.validate().unwrap();
            let (pe, ps) = (m.elastic_limit_pa, m.full_compaction_pa);
            let mut prev = m.alpha0;
            for k in 1..200 {
                let p = pe + (ps - pe) * k as f64 / 200.0;
                let a = m.crush_alpha(p);
                assert!(a <= prev + 1e-15 && a >= 1.0, "monotone");
                prev = a;
                let dp = (ps - pe) * 1e-7;
                let fd = (m.crush_alpha(p + dp) - m.crush_alpha(p - dp)) / (2.0 * dp);
                let an = m.crush_slope(p);
                assert!(
                    (fd - an).abs() <= 1e-4 * an.abs() + 1e-7 * (m.alpha0 - 1.0) / (ps - pe),
                    "P={p}: {fd} vs {an}"
                );
            }
        }
    }

    #[test]
    fn sound_speed_interpolates() {
        let q = porous_basalt();
        assert_eq!(q.sound_speed(1.25, 3000.0), 1500.0);
        assert_eq!(q.sound_speed(1.0, 3000.0), 3000.0);
        assert!((q.sound_speed(1.125, 3000.0) - 2250.0).abs() < 1e-12);
        // A matrix slower than c_e keeps its own speed.
        assert_eq!(q.sound_speed(1.25, 1000.0), 1000.0);
    }

    /// Quasi-static 1D compaction by a slow density ramp, loading then unloading
    /// (validation.md §8.1): on the crush curve while compacting, α never increases,
    /// α = 1 once P ≥ P_s; the worst deviation from the curve is returned for the docs.
    fn ramp(model: &PAlpha, eos: &Counting, rho_max_factor: f64) -> f64 {
        let rho0 = eos.0.rho0_kgm3 / model.alpha0;
        let mut alpha = model.alpha0;
        let start = model.update(alpha, rho0, 0.0, eos);
        assert_eq!(start.alpha, model.alpha0);
        assert!(
            start.pressure_pa.abs() < 1e-6,
            "initial P = {}",
            start.pressure_pa
        );
        let n = 4000;
        let mut worst: f64 = 0.0;
        let mut compacted = false;
        for k in 0..=2 * n {
            let x = if k <= n { k } else { 2 * n - k } as f64 / n as f64;
            let rho = rho0 * (1.0 + (rho_max_factor * model.alpha0 - 1.0) * x);
            let st = model.update(alpha, rho, 0.0, eos);
            assert!(st.alpha <= alpha, "α rose from {alpha} to {}", st.alpha);
            let on_curve = model.crush_alpha(st.pressure_pa);
            // Never above the curve.
            assert!(st.alpha <= on_curve + 1e-9, "{} > {on_curve}", st.alpha);
            if st.alpha < alpha {
                worst = worst.max((st.alpha - on_curve).abs());
            }
            if st.pressure_pa >= model.full_compaction_pa {
                assert_eq!(st.alpha, 1.0);
                compacted = true;
            }
            if k > n {
                // Unloading: α frozen.
                assert_eq!(st.alpha, alpha);
            }
            alpha = st.alpha;
        }
        assert!(compacted, "ramp never reached P_s");
        worst
    }

    /// Counts EOS evaluations, to report the cost of [`PAlpha::update`].
    struct Counting<'a>(&'a Tillotson, std::cell::Cell<usize>);

    impl EquationOfState for Counting<'_> {
        fn pressure_sound_speed(&self, rho: f64, e: f64) -> (f64, f64) {
            self.1.set(self.1.get() + 1);
            self.0.pressure_sound_speed(rho, e)
        }
    }

    #[test]
    fn quasi_static_compaction_follows_the_curve() {
        let basalt = Tillotson::basalt();
        for model in [porous_basalt(), jsc1a(), highly_porous()] {
            let eos = Counting(&basalt, std::cell::Cell::new(0));
            let worst = ramp(&model, &eos, 1.2);
            let per_update = eos.1.get() as f64 / 8001.0;
            eprintln!("EOS calls per update: {per_update:.1}");
            assert!(per_update < 20.0, "{per_update}");
            eprintln!("ramp worst |α − α_crush| = {worst:e}");
            assert!(worst < 1e-10, "{worst}");
        }
    }

    #[test]
    fn rate_form_tracks_the_curve_within_two_percent() {
        // Integrate dα/dt along ρ(t) = ρ0(1 + t) with u̇ = 0 by midpoint steps and compare
        // with the crush curve at the resulting pressure.
        let eos = Tillotson::basalt();
        for model in [porous_basalt(), jsc1a()] {
            let rho0 = eos.rho0_kgm3 / model.alpha0;
            let t_end = model.alpha0 * 1.1 - 1.0;
            let n = 20_000;
            let dt = t_end / n as f64;
            let mut alpha = model.alpha0;
            let mut worst: f64 = 0.0;
            for k in 0..n {
                let t = k as f64 * dt;
                let rate = |a: f64, t: f64| {
                    model
                        .alpha_rate(a, rho0 * (1.0 + t), 0.0, rho0, 0.0, &eos)
                        .dalpha_dt
                };
                let half = alpha + 0.5 * dt * rate(alpha, t);
                alpha = (alpha + dt * rate(half, t + 0.5 * dt)).max(1.0);
                let rho = rho0 * (1.0 + t + dt);
                let p = eos.pressure_sound_speed(alpha * rho, 0.0).0 / alpha;
                worst = worst.max((alpha - model.crush_alpha(p)).abs() / alpha);
            }
            eprintln!("rate form: worst relative deviation {worst:e}, final α = {alpha}");
            assert!(worst < 0.02, "worst relative deviation {worst}");
            assert!(alpha < 1.0 + 1e-3, "not compacted: {alpha}");
        }
        // Unloading or tension never opens pores.
        let m = porous_basalt();
        let r = m.alpha_rate(1.1, 2400.0, 0.0, -1000.0, 0.0, &eos);
        assert_eq!(r.dalpha_dt, 0.0);
    }

    #[test]
    fn stress_coupling_factor_and_deviatoric_rate() {
        let eos = Tillotson::basalt();
        let m = porous_basalt();
        // A state on the curve: α = 1.1 at its crush pressure.
        let st = m.update(1.25, 2700.0 / 1.1 * 1.004, 0.0, &eos);
        assert!(st.alpha < 1.25);
        let r = m.alpha_rate(st.alpha, 2700.0 / 1.1 * 1.004, 0.0, 1.0, 0.0, &eos);
        assert!(r.dalpha_dt < 0.0 && r.stress_factor < 1.0, "{r:?}");
        // dS/dt = (f/α)H − (S/α²)dα/dt, checked on the xx component.
        let h = [[1.0, 0.0, 0.0], [0.0, -0.5, 0.0], [0.0, 0.0, -0.5]];
        let s = [[2.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]];
        let ds = deviatoric_rate(&h, &s, st.alpha, &r);
        let expect = r.stress_factor / st.alpha - 2.0 * r.dalpha_dt / st.alpha.powi(2);
        assert!((ds[0][0] - expect).abs() < 1e-12);
    }

    #[test]
    fn compaction_damage_and_time_step() {
        assert_eq!(compaction_damage(1.25, 1.25), 0.0);
        assert!((compaction_damage(1.0, 1.25) - 1.0).abs() < 1e-15);
        // Half-way by hand: x = ½.
        let d = 0.01f64.cbrt();
        let by_hand = ((0.51f64.cbrt() - d) / (1.01f64.cbrt() - d)).powi(3);
        assert!((compaction_damage(1.125, 1.25) - by_hand).abs() < 1e-15);
        assert_eq!(compaction_damage(1.0, 1.0), 0.0);
        assert!((alpha_time_step_limit(-2.0) - 0.005).abs() < 1e-18);
        assert_eq!(alpha_time_step_limit(0.0), f64::INFINITY);
    }

    /// The compaction-shock states of validation.md §8.2 (derived Rankine–Hugoniot numbers):
    /// α0 = 2, quadratic, P_e = 0, P_s = 50 MPa, Tillotson basalt; the final state (ρ1, u1)
    /// must give back α1 and P1.
    #[test]
    fn compaction_shock_end_states() {
        let eos = Tillotson::basalt();
        let m = PAlpha {
            alpha0: 2.0,
            elastic_limit_pa: 0.0,
            full_compaction_pa: 50e6,
            crush_curve: CrushCurve::Quadratic,
            porous_sound_speed_ms: 500.0,
        };
        for (up, p1_mpa, alpha1, rho1) in
            [(50.0, 14.00, 1.519, 1779.0), (100.0, 31.35, 1.139, 2371.0)]
        {
            let st = m.update(2.0, rho1, 0.5 * up * up, &eos);
            eprintln!(
                "u_p = {up}: α1 = {:.4}, P1 = {:.3} MPa",
                st.alpha,
                st.pressure_pa / 1e6
            );
            assert!(
                (st.alpha - alpha1).abs() < 1e-3,
                "u_p={up}: α = {}",
                st.alpha
            );
            assert!(
                (st.pressure_pa / 1e6 / p1_mpa - 1.0).abs() < 5e-3,
                "u_p={up}: P = {}",
                st.pressure_pa
            );
        }
        let st = m.update(2.0, 2700.0, 0.5 * 200.0 * 200.0, &eos);
        assert_eq!(st.alpha, 1.0);
        assert!(
            (st.pressure_pa / 108e6 - 1.0).abs() < 1e-3,
            "{}",
            st.pressure_pa
        );
    }

    #[test]
    fn validate_and_toml() {
        let text = "alpha0 = 1.72\nelastic_limit_pa = 100.0\nfull_compaction_pa = 1.5e9\n\
                    porous_sound_speed_ms = 950.0\n[crush_curve]\ntype = \"steep\"\nalpha_e = 1.72\n\
                    alpha_t = 1.0\ntransition_pa = 1.3e9\nn1 = 2.0\nn2 = 2.0\n";
        assert_eq!(toml::from_str::<PAlpha>(text).unwrap(), jsc1a());
        let back = toml::to_string(&porous_basalt()).unwrap();
        assert_eq!(toml::from_str::<PAlpha>(&back).unwrap(), porous_basalt());
        let bad = PAlpha {
            full_compaction_pa: 100e6,
            ..porous_basalt()
        };
        assert!(
            bad.validate()
                .unwrap_err()
                .to_string()
                .contains("full_compaction_pa")
        );
        let bad = PAlpha {
            alpha0: 0.9,
            ..porous_basalt()
        };
        assert!(bad.validate().unwrap_err().to_string().contains("alpha0"));
    }
}
