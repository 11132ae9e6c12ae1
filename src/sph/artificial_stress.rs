//! Artificial stress against the SPH tensile instability (Monaghan 2000, JCP 159, 290;
//! Gray, Monaghan & Swift 2001, CMAME 190, 6641; physics.md §1.3).
//!
//! In the principal frame of σ_i (tension positive), R_aa = −ε·σ_aa/ρ_i² where σ_aa > 0 and 0
//! otherwise; R_i is that diagonal tensor rotated back. The pair term
//! `m_j f_ijⁿ (R_i + R_j)·∇_iW_ij`, with `f_ij = W(r_ij)/W(Δp)` and Δp the initial particle
//! spacing, is added to dv_i/dt. It is antisymmetric in i ↔ j like the stress term, so linear
//! momentum is conserved.

use crate::sph::strength::tensor::{self, Tensor3};
use crate::sph::strength::{ParameterError, check_param};

fn default_epsilon() -> f64 {
    0.3
}

fn default_exponent() -> f64 {
    4.0
}

/// Artificial-stress settings (Gray et al. 2001: ε = 0.3, n = 4).
#[derive(Clone, Copy, Debug, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct ArtificialStress {
    /// Switch; the ring test needs it on, impact runs may leave it off.
    #[serde(default)]
    pub enabled: bool,
    /// Strength ε of the repulsion (dimensionless).
    #[serde(default = "default_epsilon")]
    pub epsilon: f64,
    /// Exponent n of the pair factor f_ij.
    #[serde(default = "default_exponent")]
    pub exponent: f64,
}

impl Default for ArtificialStress {
    fn default() -> Self {
        ArtificialStress {
            enabled: false,
            epsilon: default_epsilon(),
            exponent: default_exponent(),
        }
    }
}

impl ArtificialStress {
    /// Checks every parameter.
    pub fn validate(&self) -> Result<(), ParameterError> {
        const M: &str = "artificial_stress";
        check_param(M, "epsilon", self.epsilon, "finite and >= 0", |v| v >= 0.0)?;
        check_param(M, "exponent", self.exponent, "finite and > 0", |v| v > 0.0)
    }

    /// R_i (Pa·m⁶/kg², the units of σ/ρ²) for total stress `sigma` (tension positive) at
    /// density `density_kgm3`. Zero when disabled or in pure compression.
    pub fn stress_tensor(&self, sigma: &Tensor3, density_kgm3: f64) -> Tensor3 {
        if !self.enabled {
            return tensor::ZERO;
        }
        let (values, axes) = tensor::principal(sigma);
        if values[0] <= 0.0 {
            return tensor::ZERO;
        }
        let scale = -self.epsilon / (density_kgm3 * density_kgm3);
        let r = values.map(|s| if s > 0.0 { scale * s } else { 0.0 });
        tensor::from_principal(r, &axes)
    }

    /// Pair factor f_ijⁿ = (W(r_ij)/W(Δp))ⁿ from the two kernel values.
    #[inline]
    pub fn pair_factor(&self, w_r: f64, w_spacing: f64) -> f64 {
        (w_r / w_spacing).powf(self.exponent)
    }
}

/// The pair acceleration `m_j f_ijⁿ (R_i + R_j)·∇_iW_ij` (m/s²) added to dv_i/dt;
/// `factor` is [`ArtificialStress::pair_factor`].
#[inline]
pub fn acceleration(
    m_j: f64,
    factor: f64,
    r_i: &Tensor3,
    r_j: &Tensor3,
    grad_w: [f64; 3],
) -> [f64; 3] {
    let sum = tensor::add(r_i, r_j);
    tensor::mul_vec(&sum, grad_w).map(|a| m_j * factor * a)
}

/// The pair power `−½ v_ij·a_ij` (W/kg) added to du_i/dt, `pair_acceleration` being
/// [`acceleration`]: its work split equally between the two particles, so the artificial stress
/// exchanges kinetic and internal energy instead of creating either.
#[inline]
pub fn power(v_ij: [f64; 3], pair_acceleration: [f64; 3]) -> f64 {
    let a = pair_acceleration;
    -0.5 * (v_ij[0] * a[0] + v_ij[1] * a[1] + v_ij[2] * a[2])
}

#[cfg(test)]
mod tests {
    use super::*;

    const ON: ArtificialStress = ArtificialStress {
        enabled: true,
        epsilon: 0.3,
        exponent: 4.0,
    };

    /// σ has principal stresses 2000 (along (cos 30°, sin 30°, 0)), −1000 (in-plane normal)
    /// and 500 (along z), ρ = 10. Then r1 = −0.3·2000/100 = −6, r2 = 0 (compression),
    /// r3 = −0.3·500/100 = −1.5, and rotating back by hand:
    /// R_xx = −6cos²30° = −4.5, R_xy = −6 sin30°cos30° = −2.598076…, R_yy = −6 sin²30° = −1.5,
    /// R_zz = −1.5.
    #[test]
    fn rotated_principal_frame_by_hand() {
        let th = 30f64.to_radians();
        let (s, c) = th.sin_cos();
        let n1 = [c, s, 0.0];
        let n2 = [-s, c, 0.0];
        let n3 = [0.0, 0.0, 1.0];
        let sigma = tensor::from_principal([2000.0, -1000.0, 500.0], &[n1, n2, n3]);
        // Off-diagonal in the lab frame: σ_xy = 3000 sin30° cos30°.
        assert!((sigma[0][1] - 3000.0 * s * c).abs() < 1e-9);
        let r = ON.stress_tensor(&sigma, 10.0);
        let expect = [
            [-4.5, -1.5 * 3f64.sqrt(), 0.0],
            [-1.5 * 3f64.sqrt(), -1.5, 0.0],
            [0.0, 0.0, -1.5],
        ];
        for a in 0..3 {
            for b in 0..3 {
                assert!((r[a][b] - expect[a][b]).abs() < 1e-12, "{r:?}");
            }
        }
        // Compression and the switch give nothing.
        let compression = tensor::from_principal([-1.0, -2.0, -3.0], &[n1, n2, n3]);
        assert_eq!(ON.stress_tensor(&compression, 10.0), tensor::ZERO);
        assert_eq!(
            ArtificialStress::default().stress_tensor(&sigma, 10.0),
            tensor::ZERO
        );
    }

    #[test]
    fn pair_factor_and_antisymmetric_acceleration() {
        assert_eq!(ON.pair_factor(0.5, 1.0), 0.0625);
        assert_eq!(ON.pair_factor(1.0, 1.0), 1.0);
        let r_i = [[-1.0, 0.5, 0.0], [0.5, -2.0, 0.0], [0.0, 0.0, 0.0]];
        let r_j = [[-3.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, -1.0]];
        let g = [0.2, -0.1, 0.4];
        let a_i = acceleration(2.0, 0.5, &r_i, &r_j, g);
        // (R_i + R_j)·g = (−4·0.2 + 0.5·(−0.1), 0.5·0.2 − 2·(−0.1), −1·0.4) = (−0.85, 0.3, −0.4).
        let expect = [-0.85, 0.3, -0.4];
        for k in 0..3 {
            assert!((a_i[k] - expect[k]).abs() < 1e-15, "{a_i:?}");
        }
        // Pair j feels the opposite force: m_i a_i = −m_j a_j with ∇_jW = −∇_iW.
        let (m_i, m_j) = (3.0, 2.0);
        let a_i = acceleration(m_j, 0.5, &r_i, &r_j, g);
        let a_j = acceleration(m_i, 0.5, &r_j, &r_i, g.map(|x| -x));
        for k in 0..3 {
            assert!((m_i * a_i[k] + m_j * a_j[k]).abs() < 1e-14);
        }
    }

    #[test]
    fn toml_defaults_and_validation() {
        let a: ArtificialStress = toml::from_str("enabled = true\n").unwrap();
        assert_eq!(a, ON);
        let bad = ArtificialStress {
            epsilon: -0.1,
            ..ON
        };
        assert!(bad.validate().unwrap_err().to_string().contains("epsilon"));
    }
}
