//! Stationary ARD kernels on the unit cube.
//!
//! With the scaled distance `r² = Σ_j ((u_j − u'_j)/ℓ_j)²` and signal variance `σ²`:
//!
//! * Matérn 5/2 (default): `k = σ² (1 + √5 r + 5r²/3) e^{−√5 r}`.
//! * Squared exponential: `k = σ² e^{−r²/2}`.
//!
//! Both derivatives used by the code are written through one function
//! `G(r²) = −(1/r) ∂k/∂r / σ²`: Matérn 5/2 `G = (5/3)(1 + √5 r) e^{−√5 r}`, SE `G = e^{−r²/2}`.
//! Then `∂k/∂ln ℓ_j = σ² G (Δ_j/ℓ_j)²` and `∂k/∂u_j = −σ² G Δ_j / ℓ_j²` (Δ = u − u'),
//! both smooth at r = 0.

use serde::{Deserialize, Serialize};

/// Kernel family.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum KernelKind {
    /// ARD Matérn ν = 5/2 (twice differentiable; default).
    #[default]
    Matern52,
    /// ARD squared exponential (infinitely differentiable).
    SquaredExponential,
}

const SQRT5: f64 = 2.236_067_977_499_79;

impl KernelKind {
    /// Correlation `k(r²)/σ²`.
    #[inline(always)]
    pub fn corr(self, r2: f64) -> f64 {
        match self {
            KernelKind::Matern52 => {
                let s5r = SQRT5 * r2.sqrt();
                (1.0 + s5r + (5.0 / 3.0) * r2) * (-s5r).exp()
            }
            KernelKind::SquaredExponential => (-0.5 * r2).exp(),
        }
    }
    /// `(k(r²)/σ², G(r²))`, see the module docs.
    #[inline(always)]
    pub fn corr_and_g(self, r2: f64) -> (f64, f64) {
        match self {
            KernelKind::Matern52 => {
                let s5r = SQRT5 * r2.sqrt();
                let e = (-s5r).exp();
                let a = 1.0 + s5r;
                ((a + (5.0 / 3.0) * r2) * e, (5.0 / 3.0) * a * e)
            }
            KernelKind::SquaredExponential => {
                let e = (-0.5 * r2).exp();
                (e, e)
            }
        }
    }
    /// Name for reports.
    pub fn name(self) -> &'static str {
        match self {
            KernelKind::Matern52 => "matern52",
            KernelKind::SquaredExponential => "squared_exponential",
        }
    }
}

impl std::str::FromStr for KernelKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s
            .trim()
            .to_ascii_lowercase()
            .replace(['-', ' '], "_")
            .as_str()
        {
            "matern52" | "matern_52" | "matern5/2" | "matern" => Ok(KernelKind::Matern52),
            "squared_exponential" | "se" | "rbf" | "gaussian" => Ok(KernelKind::SquaredExponential),
            o => Err(format!(
                "unknown kernel '{o}' (expected matern52 or se / squared_exponential)"
            )),
        }
    }
}

/// Mean function of the GP (in unit-cube inputs).
///
/// The coefficients are not hyperparameters: given the kernel hyperparameters they are the
/// generalised-least-squares estimate `β̂ = (Hᵀ K⁻¹ H)⁻¹ Hᵀ K⁻¹ y` (H: basis matrix), i.e. the
/// marginal likelihood is profiled over β. Predictions include the extra variance from the
/// uncertainty of β̂ ("universal kriging", Rasmussen & Williams 2006 eq. 2.42), and the
/// closed-form leave-one-out re-estimates β̂ consistently (Dubrule 1983).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum MeanKind {
    /// Constant mean `β₀` (default).
    #[default]
    Constant,
    /// Linear mean `β₀ + Σ_j β_j u_j`.
    Linear,
}

impl MeanKind {
    /// Number of basis functions for `d` inputs.
    #[inline]
    pub fn n_basis(self, d: usize) -> usize {
        match self {
            MeanKind::Constant => 1,
            MeanKind::Linear => d + 1,
        }
    }
    /// Basis functions at `u` written into `out` (length [`MeanKind::n_basis`]).
    #[inline]
    pub fn basis(self, u: &[f64], out: &mut [f64]) {
        out[0] = 1.0;
        if self == MeanKind::Linear {
            out[1..].copy_from_slice(u);
        }
    }
}

impl std::str::FromStr for MeanKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s.trim().to_ascii_lowercase().as_str() {
            "constant" | "const" => Ok(MeanKind::Constant),
            "linear" => Ok(MeanKind::Linear),
            o => Err(format!("unknown mean '{o}' (expected constant or linear)")),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn g_is_minus_dk_dr_over_r() {
        for k in [KernelKind::Matern52, KernelKind::SquaredExponential] {
            for &r in &[0.05, 0.3, 1.0, 2.5] {
                let h = 1e-6;
                let dk = (k.corr((r + h) * (r + h)) - k.corr((r - h) * (r - h))) / (2.0 * h);
                let (_, g) = k.corr_and_g(r * r);
                assert!(
                    (g + dk / r).abs() < 1e-7,
                    "{k:?} r={r}: g={g} vs {}",
                    -dk / r
                );
            }
            assert_eq!(k.corr(0.0), 1.0);
        }
    }
}
