//! Grady–Kipp tensile fracture with explicit Weibull flaws (Benz & Asphaug 1994, 1995;
//! physics.md §6).
//!
//! - Flaws: N_f = ⌈N ln N⌉ flaws for N particles of total volume V; flaw i = 1, 2, … has the
//!   activation strain ε_i = (i/(kV))^{1/m} and goes to a particle drawn with probability
//!   proportional to its volume (redrawn if that particle already holds the maximum); every
//!   particle still without a flaw then takes the next thresholds in index order.
//! - Local strain ε = σ1/((1 − D)E_Y), σ1 the largest principal stress (tension positive),
//!   E_Y = 9KG/(3K + G); ε = 0 once D = 1, and compression (σ1 ≤ 0) gives ε ≤ 0: no damage.
//! - Growth: d(D^{1/3})/dt = n_act c_g/R_s with c_g = 0.4√((K + 4G(1 − D)/3)/ρ), R_s = h, and
//!   D^{1/3} ≤ (n_act/n_flaws)^{1/3}; damage never heals.
//! - Effect: P < 0 → (1 − D)P; without Collins strength the yield strength is (1 − D)Y (the
//!   von Mises model), so a fully damaged particle carries neither tension nor shear.
//!
//! The coupling to the solver (damage field, per-step growth, time-step limit) is in
//! [`super::damage`].

use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};

use crate::sph::strength::tensor::{self, Tensor3};
use crate::sph::strength::{ParameterError, check_param};

const MODEL: &str = "weibull";

fn default_max_flaws() -> u32 {
    32
}

fn default_crack_speed_fraction() -> f64 {
    0.4
}

/// Weibull flaw distribution n(ε) = k·V·ε^m and crack-growth settings.
#[derive(Clone, Copy, Debug, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct Weibull {
    /// Weibull coefficient k (flaws per m³).
    pub k_per_m3: f64,
    /// Weibull exponent m (dimensionless).
    pub m: f64,
    /// Cap on the flaws one particle may hold from the random draw (default 32; physics.md
    /// §6 quotes 28–32).
    #[serde(default = "default_max_flaws")]
    pub max_flaws_per_particle: u32,
    /// Crack speed as a fraction of the longitudinal sound speed (default 0.4).
    #[serde(default = "default_crack_speed_fraction")]
    pub crack_speed_fraction: f64,
    /// Seed of the flaw draw (default 0): a run's flaws follow from it, so a resumed run
    /// regenerates the same flaws. Material index k of a run draws from
    /// `seed + k·0x9E37_79B9_7F4A_7C15` (wrapping), so two materials sharing a seed still get
    /// independent flaws.
    #[serde(default)]
    pub seed: u64,
}

/// Flaws could not be distributed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FlawError {
    /// No particles were given.
    #[error("cannot distribute flaws over zero particles")]
    NoParticles,
    /// A particle volume is not finite and positive.
    #[error("particle {index}: volume {value} m³ must be finite and > 0")]
    InvalidVolume {
        /// Particle index.
        index: usize,
        /// Offending volume.
        value: f64,
    },
    /// A Weibull parameter is invalid.
    #[error(transparent)]
    Parameter(#[from] ParameterError),
}

/// Activation thresholds per particle, each particle's list sorted ascending (compressed
/// row storage: `thresholds[offsets[i]..offsets[i + 1]]` belong to particle i).
#[derive(Clone, Debug, PartialEq)]
pub struct Flaws {
    offsets: Vec<usize>,
    thresholds: Vec<f64>,
}

impl Flaws {
    /// Number of particles.
    pub fn len(&self) -> usize {
        self.offsets.len() - 1
    }

    /// Whether there are no particles.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Total number of flaws.
    pub fn total(&self) -> usize {
        self.thresholds.len()
    }

    /// Activation strains of particle `i`, ascending.
    pub fn thresholds(&self, i: usize) -> &[f64] {
        &self.thresholds[self.offsets[i]..self.offsets[i + 1]]
    }

    /// Number of flaws of particle `i`.
    pub fn count(&self, i: usize) -> usize {
        self.offsets[i + 1] - self.offsets[i]
    }

    /// Number of flaws of particle `i` activated at local strain `strain` (ε_j < ε).
    pub fn active(&self, i: usize, strain: f64) -> usize {
        self.thresholds(i).partition_point(|&e| e < strain)
    }
}

impl Weibull {
    /// Weibull parameters with exponent `m` whose static strength at volume `volume_m3` is
    /// `tensile_strength_pa` (physics.md §6: σ_t ≈ E_Y(kV)^{−1/m}, so k = (σ_t/E_Y)^{−m}/V).
    pub fn calibrated(
        tensile_strength_pa: f64,
        young_modulus_pa: f64,
        volume_m3: f64,
        m: f64,
    ) -> Self {
        Weibull {
            k_per_m3: (tensile_strength_pa / young_modulus_pa).powf(-m) / volume_m3,
            m,
            max_flaws_per_particle: default_max_flaws(),
            crack_speed_fraction: default_crack_speed_fraction(),
            seed: 0,
        }
    }

    /// Checks every parameter.
    pub fn validate(&self) -> Result<(), ParameterError> {
        check_param(MODEL, "k_per_m3", self.k_per_m3, "finite and > 0", |v| {
            v > 0.0
        })?;
        check_param(MODEL, "m", self.m, "finite and > 0", |v| v > 0.0)?;
        check_param(
            MODEL,
            "max_flaws_per_particle",
            f64::from(self.max_flaws_per_particle),
            ">= 1",
            |v| v >= 1.0,
        )?;
        check_param(
            MODEL,
            "crack_speed_fraction",
            self.crack_speed_fraction,
            "finite, > 0 and <= 1",
            |v| v > 0.0 && v <= 1.0,
        )
    }

    /// Activation strain of flaw number `index` (1-based) in total volume `volume_m3`:
    /// ε = (index/(kV))^{1/m}.
    pub fn threshold(&self, index: usize, volume_m3: f64) -> f64 {
        (index as f64 / (self.k_per_m3 * volume_m3)).powf(1.0 / self.m)
    }

    /// Static tensile strength σ_t ≈ E_Y(kV)^{−1/m} of volume `volume_m3` (Pa).
    pub fn static_strength_pa(&self, young_modulus_pa: f64, volume_m3: f64) -> f64 {
        young_modulus_pa * self.threshold(1, volume_m3)
    }

    /// Distributes flaws over particles of volumes `volumes_m3` (m/ρ) from `seed`.
    /// Deterministic for a seed; independent of thread count (sequential).
    pub fn distribute_flaws(&self, volumes_m3: &[f64], seed: u64) -> Result<Flaws, FlawError> {
        self.validate()?;
        let n = volumes_m3.len();
        if n == 0 {
            return Err(FlawError::NoParticles);
        }
        let mut cumulative = Vec::with_capacity(n);
        let mut total = 0.0;
        for (index, &v) in volumes_m3.iter().enumerate() {
            if !(v.is_finite() && v > 0.0) {
                return Err(FlawError::InvalidVolume { index, value: v });
            }
            total += v;
            cumulative.push(total);
        }
        let cap = self.max_flaws_per_particle as usize;
        // N ln N flaws, but never more than the particles can hold.
        let n_random = (((n as f64) * (n as f64).ln()).ceil() as usize).min(n * cap);
        let mut owner: Vec<u32> = Vec::with_capacity(n_random + n);
        let mut count = vec![0u32; n];
        let mut rng = StdRng::seed_from_u64(seed);
        for _ in 0..n_random {
            let i = loop {
                let x = rng.random::<f64>() * total;
                let i = cumulative.partition_point(|&c| c <= x).min(n - 1);
                if (count[i] as usize) < cap {
                    break i;
                }
            };
            count[i] += 1;
            owner.push(i as u32);
        }
        for (i, c) in count.iter_mut().enumerate() {
            if *c == 0 {
                *c = 1;
                owner.push(i as u32);
            }
        }
        // Flaw number k + 1 goes to owner[k]; thresholds rise with k, so filling each
        // particle's slice in k order leaves it sorted.
        let mut offsets = Vec::with_capacity(n + 1);
        offsets.push(0);
        for c in &count {
            offsets.push(offsets.last().copied().unwrap_or(0) + *c as usize);
        }
        let mut fill = offsets[..n].to_vec();
        let mut thresholds = vec![0.0; owner.len()];
        for (k, &i) in owner.iter().enumerate() {
            let slot = &mut fill[i as usize];
            thresholds[*slot] = self.threshold(k + 1, total);
            *slot += 1;
        }
        Ok(Flaws {
            offsets,
            thresholds,
        })
    }
}

/// Young's modulus E_Y = 9KG/(3K + G) (Pa).
#[inline]
pub fn young_modulus_pa(bulk_modulus_pa: f64, shear_modulus_pa: f64) -> f64 {
    9.0 * bulk_modulus_pa * shear_modulus_pa / (3.0 * bulk_modulus_pa + shear_modulus_pa)
}

/// Largest principal value of a stress tensor (tension positive).
#[inline]
pub fn max_principal_stress_pa(sigma: &Tensor3) -> f64 {
    tensor::principal_values(sigma)[0]
}

/// Local tensile strain ε = σ1/((1 − D)E_Y); 0 once D = 1.
#[inline]
pub fn local_strain(max_principal_stress_pa: f64, damage: f64, young_modulus_pa: f64) -> f64 {
    if damage >= 1.0 {
        0.0
    } else {
        max_principal_stress_pa / ((1.0 - damage) * young_modulus_pa)
    }
}

/// Crack speed c_g = fraction·√((K + 4G(1 − D)/3)/ρ) (m/s).
#[inline]
pub fn crack_speed_ms(
    fraction: f64,
    bulk_modulus_pa: f64,
    shear_modulus_pa: f64,
    damage: f64,
    density_kgm3: f64,
) -> f64 {
    let d = damage.clamp(0.0, 1.0);
    fraction * ((bulk_modulus_pa + 4.0 / 3.0 * shear_modulus_pa * (1.0 - d)) / density_kgm3).sqrt()
}

/// Damage growth rate d(D^{1/3})/dt = n_act·c_g/R_s (1/s).
#[inline]
pub fn damage_rate(n_active: usize, crack_speed_ms: f64, crack_radius_m: f64) -> f64 {
    n_active as f64 * crack_speed_ms / crack_radius_m
}

/// Upper limit (n_act/n_flaws)^{1/3} on D^{1/3}: full damage needs every flaw active.
#[inline]
pub fn max_damage_cuberoot(n_active: usize, n_flaws: usize) -> f64 {
    if n_flaws == 0 {
        0.0
    } else {
        (n_active as f64 / n_flaws as f64).cbrt()
    }
}

/// One explicit step of the damage variable d = D^{1/3}: `d + rate·dt`, limited to
/// (n_act/n_flaws)^{1/3} and never below the old value (damage does not heal).
#[inline]
pub fn advance_damage_cuberoot(
    d_cuberoot: f64,
    n_active: usize,
    n_flaws: usize,
    crack_speed_ms: f64,
    crack_radius_m: f64,
    dt: f64,
) -> f64 {
    let grown = d_cuberoot + damage_rate(n_active, crack_speed_ms, crack_radius_m) * dt;
    grown
        .min(max_damage_cuberoot(n_active, n_flaws))
        .max(d_cuberoot)
        .min(1.0)
}

/// Largest time step the damage growth allows (physics.md §2):
/// Δt ≤ min(0.7(d + 0.15)/ḋ, 0.15/ḋ) with d = D^{1/3} and ḋ = d(D^{1/3})/dt;
/// unlimited (∞) when the damage does not grow.
#[inline]
pub fn damage_time_step_limit(d_cuberoot: f64, d_cuberoot_rate: f64) -> f64 {
    if d_cuberoot_rate > 0.0 {
        (0.7 * (d_cuberoot + 0.15) / d_cuberoot_rate).min(0.15 / d_cuberoot_rate)
    } else {
        f64::INFINITY
    }
}

/// Damaged pressure: tension is reduced to (1 − D)P; compression is unaffected.
#[inline]
pub fn damaged_pressure_pa(pressure_pa: f64, damage: f64) -> f64 {
    if pressure_pa < 0.0 {
        (1.0 - damage.clamp(0.0, 1.0)) * pressure_pa
    } else {
        pressure_pa
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const BASALT: Weibull = Weibull {
        k_per_m3: 5e34,
        m: 8.5,
        max_flaws_per_particle: 32,
        crack_speed_fraction: 0.4,
        seed: 0,
    };

    #[test]
    fn flaw_statistics_for_a_seed() {
        let n = 2000;
        // Two volume classes, 1:3, to check the draw is by volume.
        let volumes: Vec<f64> = (0..n)
            .map(|i| if i % 2 == 0 { 1e-6 } else { 3e-6 })
            .collect();
        let total: f64 = volumes.iter().sum();
        let flaws = BASALT.distribute_flaws(&volumes, 42).unwrap();
        assert_eq!(flaws.len(), n);
        let n_random = ((n as f64) * (n as f64).ln()).ceil() as usize;
        assert!(flaws.total() >= n_random && flaws.total() <= n_random + n);
        let mut all = Vec::with_capacity(flaws.total());
        let (mut small, mut large) = (0usize, 0usize);
        for i in 0..n {
            let t = flaws.thresholds(i);
            assert!(
                !t.is_empty() && t.len() <= 32,
                "particle {i}: {} flaws",
                t.len()
            );
            assert!(t.windows(2).all(|w| w[0] < w[1]), "particle {i} unsorted");
            all.extend_from_slice(t);
            if i % 2 == 0 {
                small += t.len()
            } else {
                large += t.len()
            }
        }
        // The union is exactly flaws 1..=N_total: n(ε_k) = kVε_k^m = k.
        all.sort_by(f64::total_cmp);
        for (k, e) in all.iter().enumerate() {
            let expect = BASALT.threshold(k + 1, total);
            assert!((e / expect - 1.0).abs() < 1e-12);
            let n_eps = BASALT.k_per_m3 * total * e.powf(BASALT.m);
            assert!((n_eps / (k + 1) as f64 - 1.0).abs() < 1e-9);
        }
        // By volume: the large half gets ≈ 3× the draws (binomial σ ≈ 0.01 on the ratio's
        // share; the fill-up of empty particles only adds to the small ones).
        let share = large as f64 / (small + large) as f64;
        eprintln!("share of flaws on the large particles: {share:.4}");
        assert!(
            (share - 0.75).abs() < 0.03,
            "share of large particles {share}"
        );
        // Same seed same flaws; another seed differs.
        assert_eq!(BASALT.distribute_flaws(&volumes, 42).unwrap(), flaws);
        assert_ne!(BASALT.distribute_flaws(&volumes, 43).unwrap(), flaws);
        // Active counting.
        let t = flaws.thresholds(0);
        assert_eq!(flaws.active(0, t[0]), 0);
        assert_eq!(flaws.active(0, t[0] * (1.0 + 1e-12)), 1);
        assert_eq!(flaws.active(0, f64::INFINITY), flaws.count(0));
    }

    #[test]
    fn flaw_errors_name_the_particle() {
        assert_eq!(BASALT.distribute_flaws(&[], 1), Err(FlawError::NoParticles));
        let err = BASALT.distribute_flaws(&[1.0, -2.0], 1).unwrap_err();
        assert!(err.to_string().contains("particle 1"), "{err}");
        let bad = Weibull { m: 0.0, ..BASALT };
        assert!(
            bad.distribute_flaws(&[1.0], 1)
                .unwrap_err()
                .to_string()
                .contains("`m`")
        );
        // A single particle still gets one flaw (N ln N = 0).
        let one = BASALT.distribute_flaws(&[1.0], 1).unwrap();
        assert_eq!(one.count(0), 1);
    }

    /// Drives one particle with a prescribed strain history ε(t) = ε̇t and integrates
    /// d(D^{1/3}) explicitly. Analytic: flaw j (threshold ε_j, onset t_j = ε_j/ε̇) contributes
    /// c_g/R_s·(t − t_j) once active, so without the cap D^{1/3}(t) = (c_g/R_s)Σ_j (t − t_j)⁺;
    /// once every flaw is active the cap is 1 and D = 1 is reached where that sum is R_s/c_g.
    #[test]
    fn tensile_history_reaches_full_damage_in_the_analytic_time() {
        let volumes = vec![1e-6; 50];
        let flaws = BASALT.distribute_flaws(&volumes, 7).unwrap();
        let i = (0..50).max_by_key(|&i| flaws.count(i)).unwrap();
        let t = flaws.thresholds(i).to_vec();
        let n = t.len();
        assert!(n >= 3);
        let (cg, rs) = (1800.0, 1e-2);
        // Strain rate so that the last flaw activates at t = 1 µs (fast enough that damage is
        // still growing then).
        let eps_rate = t[n - 1] / 1e-6;
        // Analytic time T for Σ_j (T − t_j) = R_s/c_g after all flaws are active.
        let onsets: Vec<f64> = t.iter().map(|e| e / eps_rate).collect();
        let t_full = (rs / cg + onsets.iter().sum::<f64>()) / n as f64;
        assert!(
            t_full > onsets[n - 1],
            "flaws must all be active before D = 1"
        );
        let dt = t_full / 200_000.0;
        let mut d = 0.0;
        let mut time = 0.0;
        let mut reached = None;
        while time < 2.0 * t_full {
            // Mid-step strain, so activation times are resolved to O(dt²).
            let strain = eps_rate * (time + 0.5 * dt);
            let active = t.partition_point(|&e| e < strain);
            d = advance_damage_cuberoot(d, active, n, cg, rs, dt);
            time += dt;
            if d >= 1.0 && reached.is_none() {
                reached = Some(time);
            }
        }
        let reached = reached.expect("never fully damaged");
        eprintln!("D = 1 at {reached:e} s, analytic {t_full:e} s");
        assert!(
            (reached / t_full - 1.0).abs() < 1e-4,
            "{reached} vs {t_full}"
        );
    }

    #[test]
    fn compression_alone_does_not_damage() {
        let flaws = BASALT.distribute_flaws(&[1e-6; 10], 3).unwrap();
        let ey = young_modulus_pa(26.7e9, 22.7e9);
        // Hydrostatic and uniaxial compression up to 10 GPa: σ1 ≤ 0, no active flaws, D stays 0.
        let mut d = 0.0;
        for k in 0..1000 {
            let p = 1e7 * k as f64;
            let sigma = [[-p, 0.0, 0.0], [0.0, -0.3 * p, 0.0], [0.0, 0.0, -0.3 * p]];
            let eps = local_strain(max_principal_stress_pa(&sigma), d, ey);
            assert!(eps <= 0.0);
            let active = flaws.active(0, eps);
            assert_eq!(active, 0);
            d = advance_damage_cuberoot(d, active, flaws.count(0), 1800.0, 1e-2, 1e-6);
        }
        assert_eq!(d, 0.0);
    }

    #[test]
    fn elastic_helpers_and_damage_effects() {
        // validation.md §5: E_Y = 53.06 GPa for basalt.
        let ey = young_modulus_pa(26.7e9, 22.7e9);
        assert!((ey / 53.06e9 - 1.0).abs() < 1e-3, "{ey}");
        // c_g = 0.4 c_L intact (c_L = 4593 m/s at 2700), 0.4 c_bulk fully damaged.
        let cg = crack_speed_ms(0.4, 26.7e9, 22.7e9, 0.0, 2700.0);
        assert!((cg / (0.4 * 4593.0) - 1.0).abs() < 1e-3, "{cg}");
        let cg = crack_speed_ms(0.4, 26.7e9, 22.7e9, 1.0, 2700.0);
        assert!((cg / (0.4 * 3145.0) - 1.0).abs() < 1e-3, "{cg}");
        assert_eq!(local_strain(1e6, 0.5, 1e9), 2e-3);
        assert_eq!(local_strain(1e6, 1.0, 1e9), 0.0);
        assert_eq!(damaged_pressure_pa(-1e6, 0.25), -0.75e6);
        assert_eq!(damaged_pressure_pa(1e6, 1.0), 1e6);
        assert_eq!(max_damage_cuberoot(1, 8), 0.5);
        assert_eq!(max_damage_cuberoot(0, 0), 0.0);
        // Δt limit: d = 0 gives 0.7·0.15/ḋ = 0.105/ḋ; d = 0.5 gives 0.15/ḋ; no growth, no limit.
        assert!((damage_time_step_limit(0.0, 1e3) - 1.05e-4).abs() < 1e-18);
        assert!((damage_time_step_limit(0.5, 1e3) - 1.5e-4).abs() < 1e-18);
        assert_eq!(damage_time_step_limit(0.5, 0.0), f64::INFINITY);
        // Damage never decreases, even if the cap falls (fewer active flaws).
        assert_eq!(advance_damage_cuberoot(0.8, 1, 8, 1e3, 1e-2, 1e-6), 0.8);
        // Principal stress of a rotated uniaxial tension.
        let (s, c) = 0.3f64.sin_cos();
        let sigma = [
            [5e6 * c * c, 5e6 * s * c, 0.0],
            [5e6 * s * c, 5e6 * s * s, 0.0],
            [0.0, 0.0, -1e6],
        ];
        assert!((max_principal_stress_pa(&sigma) - 5e6).abs() < 1e-6);
    }

    #[test]
    fn calibration_reproduces_the_strength() {
        // physics.md §6: with k = 1e61, m = 16, a 2.5 m-diameter boulder has σ_t ≈ 7 MPa.
        let ey = young_modulus_pa(26.7e9, 22.7e9);
        let v = std::f64::consts::PI / 6.0 * 2.5f64.powi(3);
        let nakamura = Weibull {
            k_per_m3: 1e61,
            m: 16.0,
            ..BASALT
        };
        let st = nakamura.static_strength_pa(ey, v);
        assert!((st / 7.2e6 - 1.0).abs() < 0.02, "{st}");
        let cal = Weibull::calibrated(10e6, ey, v, 16.0);
        assert!((cal.static_strength_pa(ey, v) / 10e6 - 1.0).abs() < 1e-12);
        cal.validate().unwrap();
        let w: Weibull = toml::from_str("k_per_m3 = 5e34\nm = 8.5\n").unwrap();
        assert_eq!(w, BASALT);
    }
}
