//! Self-gravity: a Barnes–Hut octree with quadrupole moments for the runs, and direct N²
//! summation as the reference for tests (physics.md §7, validation.md §10).
//!
//! Both work on plain slices (positions in m, masses in kg) and return per-target
//! accelerations (m/s²) and potentials (J/kg). Forces are softened with a uniform-sphere
//! ("max") kernel: a source of mass m at distance r pulls with `G m r⃗ / max(r, ε)³`, i.e.
//! linearly inside the softening length ε, and the matching potential is `−G m/r` for r ≥ ε and
//! `−G m (3ε² − r²)/(2ε³)` inside (the field of a homogeneous ball of radius ε, continuous with
//! its derivative at r = ε). A source at exactly the target position (the particle itself) is
//! skipped. Each target is summed sequentially, so results do not depend on the thread count.

mod barnes_hut;
mod direct;
mod field;

pub use barnes_hut::Octree;
pub use direct::accelerations_direct;
pub use field::{GravityField, GravityModel};

/// Gravitational constant (CODATA 2018), m³ kg⁻¹ s⁻².
pub const G_SI: f64 = 6.674_30e-11;

/// Parameters of the gravity solvers.
#[derive(Clone, Copy, Debug, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct GravitySettings {
    /// Barnes–Hut opening angle θ: a node of side ℓ is used as a multipole when its distance
    /// d from the target satisfies d > ℓ/θ + δ (δ: offset of its centre of mass from the
    /// geometric centre). Default 0.5.
    pub opening_angle: f64,
    /// Softening length ε (m) of the uniform-sphere kernel; 0 gives pure Newtonian forces.
    pub softening_m: f64,
    /// Gravitational constant used (m³ kg⁻¹ s⁻²); default [`G_SI`].
    pub g: f64,
    /// In a run: recompute the tree field every this many steps and keep it (as the model
    /// fields [`GRAVITY_FIELDS`], so checkpoints carry it) in between. 1 (the default)
    /// evaluates it at every right-hand side. Worth it where the field changes slowly on the
    /// step's scale, as in the late stage of an impact on a small body.
    pub update_every_steps: u64,
    /// In a run: keep a cached field (as for `update_every_steps`) for at least this long (s)
    /// of simulated time; it is renewed at the first step that both schedules allow. 0 (the
    /// default) sets no time. Worth it where the steps are far shorter than the time on which
    /// the body's field changes, as in a resolved shock phase (steps of 10⁻⁴ s).
    pub update_every_s: f64,
}

/// Model-field names of the cached self-gravity acceleration (m/s²) when the field is cached.
pub const GRAVITY_FIELDS: [&str; 3] = ["gravity_ax", "gravity_ay", "gravity_az"];

/// Model field holding the time (s) at which the cached field was computed (the same for
/// every particle).
pub const GRAVITY_TIME_FIELD: &str = "gravity_time";

impl Default for GravitySettings {
    fn default() -> Self {
        GravitySettings {
            opening_angle: 0.5,
            softening_m: 0.0,
            g: G_SI,
            update_every_steps: 1,
            update_every_s: 0.0,
        }
    }
}

/// Invalid gravity settings.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GravityError {
    /// A setting is non-finite or out of range.
    #[error("gravity setting `{key}` = {value} is invalid: {requirement}")]
    InvalidSetting {
        /// Key as written in TOML.
        key: &'static str,
        /// Offending value.
        value: f64,
        /// What the value must satisfy.
        requirement: &'static str,
    },
}

impl GravitySettings {
    /// Checks 0 < θ ≤ 1, ε ≥ 0, G ≥ 0 and `update_every_s` ≥ 0 (all finite).
    pub fn validate(&self) -> Result<(), GravityError> {
        let checks: [(&'static str, f64, &'static str, bool); 4] = [
            (
                "opening_angle",
                self.opening_angle,
                "must be in (0, 1]",
                self.opening_angle > 0.0 && self.opening_angle <= 1.0,
            ),
            (
                "softening_m",
                self.softening_m,
                "must be >= 0",
                self.softening_m >= 0.0,
            ),
            ("g", self.g, "must be >= 0", self.g >= 0.0),
            (
                "update_every_s",
                self.update_every_s,
                "must be >= 0",
                self.update_every_s >= 0.0,
            ),
        ];
        for (key, value, requirement, ok) in checks {
            if !(value.is_finite() && ok) {
                return Err(GravityError::InvalidSetting {
                    key,
                    value,
                    requirement,
                });
            }
        }
        Ok(())
    }
}

/// Adds the softened pull of one source (mass `m`, offset `dx` = target − source, `r2` = |dx|²,
/// softening `eps`, `eps2` = ε²) to `acc` and `pot`, both still to be multiplied by G.
/// Returns without effect for a coincident source.
#[inline]
pub(crate) fn add_softened(
    acc: &mut [f64; 3],
    pot: &mut f64,
    m: f64,
    dx: [f64; 3],
    r2: f64,
    eps: f64,
    eps2: f64,
) {
    if r2 == 0.0 {
        return;
    }
    let (inv_r3, phi) = if r2 < eps2 {
        let inv_e3 = 1.0 / (eps2 * eps);
        (inv_e3, 0.5 * (3.0 * eps2 - r2) * inv_e3)
    } else {
        let inv_r = 1.0 / r2.sqrt();
        (inv_r * inv_r * inv_r, inv_r)
    };
    let f = m * inv_r3;
    acc[0] -= f * dx[0];
    acc[1] -= f * dx[1];
    acc[2] -= f * dx[2];
    *pot -= m * phi;
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn settings_default_and_validation() {
        let s = GravitySettings::default();
        assert_eq!(s.opening_angle, 0.5);
        assert!(s.validate().is_ok());
        let parsed: GravitySettings = toml::from_str("softening_m = 2.0\n").unwrap();
        assert_eq!(parsed.softening_m, 2.0);
        assert_eq!(parsed.g, G_SI);
        assert!(toml::from_str::<GravitySettings>("theta = 0.5\n").is_err());
        let bad = GravitySettings {
            opening_angle: 0.0,
            ..s
        };
        let err = bad.validate().unwrap_err().to_string();
        assert!(err.contains("opening_angle"), "{err}");
        let bad = GravitySettings {
            softening_m: f64::NAN,
            ..s
        };
        assert!(bad.validate().is_err());
    }

    #[test]
    fn softened_kernel_is_continuous_at_eps() {
        let eps = 2.0;
        let eval = |r: f64| {
            let (mut a, mut p) = ([0.0; 3], 0.0);
            add_softened(&mut a, &mut p, 3.0, [r, 0.0, 0.0], r * r, eps, eps * eps);
            (a[0], p)
        };
        let (a_in, p_in) = eval(eps * (1.0 - 1e-12));
        let (a_out, p_out) = eval(eps * (1.0 + 1e-12));
        assert!((a_in - a_out).abs() / a_out.abs() < 1e-9);
        assert!((p_in - p_out).abs() / p_out.abs() < 1e-9);
        // Outside: Newtonian; inside: linear force, homogeneous-ball potential.
        let (a, p) = eval(4.0);
        assert!((a + 3.0 / 16.0).abs() < 1e-15 && (p + 0.75).abs() < 1e-15);
        let (a, p) = eval(1.0);
        assert!((a + 3.0 / 8.0).abs() < 1e-15);
        assert!((p + 3.0 * (3.0 * 4.0 - 1.0) / 16.0).abs() < 1e-15);
        assert_eq!(eval(0.0), (0.0, 0.0));
    }
}
