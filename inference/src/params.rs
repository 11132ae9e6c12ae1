//! Parameter space with priors.
//!
//! Design choice: the sampler works in the **constrained** (physical) space. The affine-invariant
//! ensemble moves are valid for any target density, so a proposal outside a prior's support simply gets
//! `ln p = −∞` and is rejected. This avoids Jacobian bookkeeping and keeps the stored chain in physical
//! units. For a log-uniform prior the density in physical space is `1/(x ln(max/min))`, so the sampler
//! explores it correctly (stretch moves are scale-free, which suits a quantity spanning decades).

use rand::RngExt;
use rand::rngs::StdRng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};
use statrs::distribution::{ContinuousCDF, Normal};
use thiserror::Error;

use crate::likelihood::ln_normal_cdf;

/// ln √(2π), used by the normal densities.
const LN_SQRT_2PI: f64 = 0.918_938_533_204_672_8;

/// Smallest accepted ln(probability) of a truncated normal's window.
const MIN_LN_TRUNCATED_MASS: f64 = -400.0;

/// Why a prior or parameter space is invalid.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum PriorError {
    /// A bound or moment is NaN or infinite.
    #[error("parameter `{name}`: {field} = {value} is not finite")]
    NotFinite {
        /// Parameter name (empty when the prior is built on its own).
        name: String,
        /// Which field.
        field: &'static str,
        /// The offending value.
        value: f64,
    },
    /// `min >= max`.
    #[error("parameter `{name}`: min = {min} must be < max = {max}")]
    EmptyRange {
        /// Parameter name.
        name: String,
        /// Lower bound.
        min: f64,
        /// Upper bound.
        max: f64,
    },
    /// A log-uniform prior with `min <= 0`.
    #[error("parameter `{name}`: log-uniform prior needs min > 0, got min = {min}")]
    NonPositiveLogMin {
        /// Parameter name.
        name: String,
        /// Lower bound.
        min: f64,
    },
    /// A normal prior with `sd <= 0`.
    #[error("parameter `{name}`: sd = {sd} must be > 0")]
    NonPositiveSd {
        /// Parameter name.
        name: String,
        /// Standard deviation.
        sd: f64,
    },
    /// A truncated normal whose window holds (numerically) no probability.
    #[error("parameter `{name}`: truncated normal has no mass in [{min}, {max}]")]
    NoMass {
        /// Parameter name.
        name: String,
        /// Lower bound.
        min: f64,
        /// Upper bound.
        max: f64,
    },
    /// Two parameters share a name.
    #[error("duplicate parameter name `{name}`")]
    DuplicateName {
        /// The repeated name.
        name: String,
    },
    /// The space has no parameters.
    #[error("parameter space is empty")]
    Empty,
    /// A parameter vector of the wrong length was passed.
    #[error("expected {expected} parameter values, got {got}")]
    WrongLength {
        /// Dimension of the space.
        expected: usize,
        /// Length passed.
        got: usize,
    },
}

/// A one-dimensional prior distribution.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Prior {
    /// Uniform on `[min, max]`.
    Uniform {
        /// Lower bound.
        min: f64,
        /// Upper bound.
        max: f64,
    },
    /// Uniform in `ln x` on `[min, max]`, `min > 0`: density `1 / (x ln(max/min))`.
    LogUniform {
        /// Lower bound (> 0).
        min: f64,
        /// Upper bound.
        max: f64,
    },
    /// Normal with the given mean and standard deviation (unbounded support).
    Normal {
        /// Mean.
        mean: f64,
        /// Standard deviation (> 0).
        sd: f64,
    },
    /// Normal restricted to `[min, max]` and renormalised.
    TruncatedNormal {
        /// Mean of the parent normal.
        mean: f64,
        /// Standard deviation of the parent normal (> 0).
        sd: f64,
        /// Lower bound.
        min: f64,
        /// Upper bound.
        max: f64,
    },
}

fn finite(name: &str, field: &'static str, value: f64) -> Result<(), PriorError> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(PriorError::NotFinite {
            name: name.to_string(),
            field,
            value,
        })
    }
}

/// ln(Φ(b) − Φ(a)) for a < b, computed on the side of the distribution where it does not cancel.
fn ln_normal_mass(a: f64, b: f64) -> f64 {
    // Mirror to the lower tail, where Φ is small and the difference is well conditioned.
    let (lo, hi) = if a > 0.0 { (-b, -a) } else { (a, b) };
    let ln_hi = ln_normal_cdf(hi);
    let ln_lo = ln_normal_cdf(lo);
    ln_hi + (-(ln_lo - ln_hi).exp()).ln_1p()
}

impl Prior {
    /// Uniform prior on `[min, max]`.
    pub fn uniform(min: f64, max: f64) -> Result<Self, PriorError> {
        let p = Prior::Uniform { min, max };
        p.validate("")?;
        Ok(p)
    }

    /// Log-uniform prior on `[min, max]`, `0 < min < max`.
    pub fn log_uniform(min: f64, max: f64) -> Result<Self, PriorError> {
        let p = Prior::LogUniform { min, max };
        p.validate("")?;
        Ok(p)
    }

    /// Normal prior.
    pub fn normal(mean: f64, sd: f64) -> Result<Self, PriorError> {
        let p = Prior::Normal { mean, sd };
        p.validate("")?;
        Ok(p)
    }

    /// Truncated normal prior.
    pub fn truncated_normal(mean: f64, sd: f64, min: f64, max: f64) -> Result<Self, PriorError> {
        let p = Prior::TruncatedNormal { mean, sd, min, max };
        p.validate("")?;
        Ok(p)
    }

    /// Checks the prior's fields; `name` is only used in the error message.
    pub fn validate(&self, name: &str) -> Result<(), PriorError> {
        let range = |min: f64, max: f64| {
            finite(name, "min", min)?;
            finite(name, "max", max)?;
            if min < max {
                Ok(())
            } else {
                Err(PriorError::EmptyRange {
                    name: name.to_string(),
                    min,
                    max,
                })
            }
        };
        let normal = |mean: f64, sd: f64| {
            finite(name, "mean", mean)?;
            finite(name, "sd", sd)?;
            if sd > 0.0 {
                Ok(())
            } else {
                Err(PriorError::NonPositiveSd {
                    name: name.to_string(),
                    sd,
                })
            }
        };
        match *self {
            Prior::Uniform { min, max } => range(min, max),
            Prior::LogUniform { min, max } => {
                range(min, max)?;
                if min > 0.0 {
                    Ok(())
                } else {
                    Err(PriorError::NonPositiveLogMin {
                        name: name.to_string(),
                        min,
                    })
                }
            }
            Prior::Normal { mean, sd } => normal(mean, sd),
            Prior::TruncatedNormal { mean, sd, min, max } => {
                normal(mean, sd)?;
                range(min, max)?;
                // Windows beyond ~28 sd hold < e^-400 of the mass: the inverse-CDF sampler would
                // underflow, and such a prior is a mistake rather than a belief.
                if ln_normal_mass((min - mean) / sd, (max - mean) / sd) > MIN_LN_TRUNCATED_MASS {
                    Ok(())
                } else {
                    Err(PriorError::NoMass {
                        name: name.to_string(),
                        min,
                        max,
                    })
                }
            }
        }
    }

    /// The support `(lower, upper)`; infinite for an unbounded normal.
    pub fn support(&self) -> (f64, f64) {
        match *self {
            Prior::Uniform { min, max }
            | Prior::LogUniform { min, max }
            | Prior::TruncatedNormal { min, max, .. } => (min, max),
            Prior::Normal { .. } => (f64::NEG_INFINITY, f64::INFINITY),
        }
    }

    /// A finite range for plotting: the support, or mean ± 4 sd for an unbounded normal.
    pub fn plot_range(&self) -> (f64, f64) {
        match *self {
            Prior::Normal { mean, sd } => (mean - 4.0 * sd, mean + 4.0 * sd),
            _ => self.support(),
        }
    }

    /// Whether `x` lies in the support (bounds included).
    pub fn in_support(&self, x: f64) -> bool {
        let (lo, hi) = self.support();
        x.is_finite() && x >= lo && x <= hi
    }

    /// Natural log of the normalised prior density at `x`; `−∞` outside the support.
    pub fn ln_pdf(&self, x: f64) -> f64 {
        if !self.in_support(x) {
            return f64::NEG_INFINITY;
        }
        match *self {
            Prior::Uniform { min, max } => -(max - min).ln(),
            Prior::LogUniform { min, max } => -x.ln() - (max / min).ln().ln(),
            Prior::Normal { mean, sd } => {
                let z = (x - mean) / sd;
                -0.5 * z * z - sd.ln() - LN_SQRT_2PI
            }
            Prior::TruncatedNormal { mean, sd, min, max } => {
                let z = (x - mean) / sd;
                -0.5 * z * z
                    - sd.ln()
                    - LN_SQRT_2PI
                    - ln_normal_mass((min - mean) / sd, (max - mean) / sd)
            }
        }
    }

    /// One draw from the prior.
    pub fn sample(&self, rng: &mut StdRng) -> f64 {
        match *self {
            Prior::Uniform { min, max } => min + (max - min) * rng.random::<f64>(),
            Prior::LogUniform { min, max } => {
                (min.ln() + (max / min).ln() * rng.random::<f64>()).exp()
            }
            Prior::Normal { mean, sd } => {
                let z: f64 = StandardNormal.sample(rng);
                mean + sd * z
            }
            Prior::TruncatedNormal { mean, sd, min, max } => {
                // Inverse-CDF sampling on the mirrored (lower-tail) side keeps precision when the
                // window lies far in a tail.
                let std = Normal::standard();
                let (a, b) = ((min - mean) / sd, (max - mean) / sd);
                let flip = a > 0.0;
                let (lo, hi) = if flip { (-b, -a) } else { (a, b) };
                let (plo, phi) = (std.cdf(lo), std.cdf(hi));
                let u = plo + (phi - plo) * rng.random::<f64>();
                let z = std.inverse_cdf(u).clamp(lo, hi);
                let z = if flip { -z } else { z };
                (mean + sd * z).clamp(min, max)
            }
        }
    }
}

/// A named parameter with its prior (deserialisation validates the prior).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "RawParameter")]
pub struct Parameter {
    /// Column name, with units where ambiguous (e.g. `cohesion_pa`).
    pub name: String,
    /// Prior distribution.
    pub prior: Prior,
}

/// Unvalidated serde form of [`Parameter`].
#[derive(Deserialize)]
struct RawParameter {
    name: String,
    prior: Prior,
}

impl TryFrom<RawParameter> for Parameter {
    type Error = PriorError;
    fn try_from(raw: RawParameter) -> Result<Self, PriorError> {
        Parameter::new(raw.name, raw.prior)
    }
}

/// Unvalidated serde form of [`ParameterSpace`].
#[derive(Deserialize)]
struct RawSpace {
    params: Vec<Parameter>,
}

impl TryFrom<RawSpace> for ParameterSpace {
    type Error = PriorError;
    fn try_from(raw: RawSpace) -> Result<Self, PriorError> {
        ParameterSpace::new(raw.params)
    }
}

impl Parameter {
    /// A parameter; the prior is validated.
    pub fn new(name: impl Into<String>, prior: Prior) -> Result<Self, PriorError> {
        let name = name.into();
        prior.validate(&name)?;
        Ok(Parameter { name, prior })
    }
}

/// An ordered list of parameters with independent priors (deserialisation validates it).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "RawSpace")]
pub struct ParameterSpace {
    params: Vec<Parameter>,
}

impl ParameterSpace {
    /// Builds the space, validating every prior and the uniqueness of names.
    pub fn new(params: Vec<Parameter>) -> Result<Self, PriorError> {
        if params.is_empty() {
            return Err(PriorError::Empty);
        }
        for (i, p) in params.iter().enumerate() {
            p.prior.validate(&p.name)?;
            if params[..i].iter().any(|q| q.name == p.name) {
                return Err(PriorError::DuplicateName {
                    name: p.name.clone(),
                });
            }
        }
        Ok(ParameterSpace { params })
    }

    /// Number of parameters.
    pub fn dim(&self) -> usize {
        self.params.len()
    }

    /// The parameters in order.
    pub fn parameters(&self) -> &[Parameter] {
        &self.params
    }

    /// Parameter names in order.
    pub fn names(&self) -> Vec<String> {
        self.params.iter().map(|p| p.name.clone()).collect()
    }

    /// Per-parameter plotting ranges (see [`Prior::plot_range`]).
    pub fn plot_ranges(&self) -> Vec<(f64, f64)> {
        self.params.iter().map(|p| p.prior.plot_range()).collect()
    }

    /// Whether every coordinate lies in its prior's support.
    pub fn in_support(&self, x: &[f64]) -> bool {
        x.len() == self.params.len()
            && self
                .params
                .iter()
                .zip(x)
                .all(|(p, &v)| p.prior.in_support(v))
    }

    /// Joint log prior density (sum of the independent priors); `−∞` outside the support.
    pub fn ln_prior(&self, x: &[f64]) -> Result<f64, PriorError> {
        if x.len() != self.params.len() {
            return Err(PriorError::WrongLength {
                expected: self.params.len(),
                got: x.len(),
            });
        }
        Ok(self
            .params
            .iter()
            .zip(x)
            .map(|(p, &v)| p.prior.ln_pdf(v))
            .sum())
    }

    /// Fills `out` (length [`Self::dim`]) with a draw from the joint prior.
    pub fn sample_into(&self, rng: &mut StdRng, out: &mut [f64]) {
        for (o, p) in out.iter_mut().zip(&self.params) {
            *o = p.prior.sample(rng);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use rand::SeedableRng;

    #[test]
    fn constructors_reject_invalid_priors() {
        assert!(matches!(
            Prior::uniform(2.0, 1.0),
            Err(PriorError::EmptyRange { .. })
        ));
        assert!(matches!(
            Prior::uniform(1.0, 1.0),
            Err(PriorError::EmptyRange { .. })
        ));
        assert!(matches!(
            Prior::log_uniform(0.0, 1.0),
            Err(PriorError::NonPositiveLogMin { .. })
        ));
        assert!(matches!(
            Prior::normal(0.0, 0.0),
            Err(PriorError::NonPositiveSd { .. })
        ));
        assert!(matches!(
            Prior::normal(f64::NAN, 1.0),
            Err(PriorError::NotFinite { field: "mean", .. })
        ));
        assert!(matches!(
            Prior::truncated_normal(0.0, 1.0, 1.0, -1.0),
            Err(PriorError::EmptyRange { .. })
        ));
        assert!(matches!(
            Prior::truncated_normal(0.0, 1.0, 60.0, 61.0),
            Err(PriorError::NoMass { .. })
        ));
        let err = Parameter::new(
            "cohesion_pa",
            Prior::LogUniform {
                min: -1.0,
                max: 1.0,
            },
        )
        .unwrap_err()
        .to_string();
        assert!(err.contains("cohesion_pa"), "{err}");
        let a = Parameter::new("a", Prior::uniform(0.0, 1.0).unwrap()).unwrap();
        assert!(matches!(
            ParameterSpace::new(vec![a.clone(), a]),
            Err(PriorError::DuplicateName { .. })
        ));
        assert!(matches!(
            ParameterSpace::new(vec![]),
            Err(PriorError::Empty)
        ));
    }

    #[test]
    fn densities_match_hand_values() {
        let u = Prior::uniform(1.0, 5.0).unwrap();
        assert_relative_eq!(u.ln_pdf(2.0), -(4.0f64).ln(), epsilon = 1e-14);
        assert_eq!(u.ln_pdf(5.1), f64::NEG_INFINITY);
        let l = Prior::log_uniform(1.0, 100.0).unwrap();
        assert_relative_eq!(
            l.ln_pdf(10.0),
            -(10.0f64 * 100.0f64.ln()).ln(),
            epsilon = 1e-14
        );
        let n = Prior::normal(1.0, 2.0).unwrap();
        // N(3 | 1, 2) = exp(-0.5) / (2 √(2π))
        assert_relative_eq!(
            n.ln_pdf(3.0),
            (-0.5f64).exp().ln() - (2.0 * (2.0 * std::f64::consts::PI).sqrt()).ln(),
            epsilon = 1e-14
        );
        // Half-normal: truncation at the mean doubles the density.
        let t = Prior::truncated_normal(0.0, 1.0, 0.0, 50.0).unwrap();
        let full = Prior::normal(0.0, 1.0).unwrap();
        assert_relative_eq!(
            t.ln_pdf(0.7),
            full.ln_pdf(0.7) + 2.0f64.ln(),
            epsilon = 1e-12
        );
        // Far-tail window (mass ≈ Φ(-10)) stays finite and correctly normalised: integrate numerically.
        let tail = Prior::truncated_normal(0.0, 1.0, 10.0, 12.0).unwrap();
        let n_int = 20_000;
        let h = 2.0 / n_int as f64;
        let integral: f64 = (0..n_int)
            .map(|i| tail.ln_pdf(10.0 + (i as f64 + 0.5) * h).exp() * h)
            .sum();
        assert_relative_eq!(integral, 1.0, epsilon = 1e-6);
    }

    #[test]
    fn prior_draws_have_the_right_moments_and_support() {
        let mut rng = StdRng::seed_from_u64(3);
        let n = 40_000;
        let t = Prior::truncated_normal(0.0, 1.0, 0.0, 10.0).unwrap();
        let xs: Vec<f64> = (0..n).map(|_| t.sample(&mut rng)).collect();
        assert!(xs.iter().all(|&x| t.in_support(x)));
        let mean = xs.iter().sum::<f64>() / n as f64;
        // Half-normal mean √(2/π) = 0.7979; MC error ≈ 0.6/√n = 0.003.
        assert!(
            (mean - (2.0 / std::f64::consts::PI).sqrt()).abs() < 0.012,
            "{mean}"
        );
        let l = Prior::log_uniform(1e-2, 1e2).unwrap();
        let ln_mean = (0..n).map(|_| l.sample(&mut rng).ln()).sum::<f64>() / n as f64;
        assert!(ln_mean.abs() < 0.05, "{ln_mean}");
        let tail = Prior::truncated_normal(0.0, 1.0, 10.0, 12.0).unwrap();
        let m = (0..2000).map(|_| tail.sample(&mut rng)).sum::<f64>() / 2000.0;
        // Mean of the tail window ≈ 10 + 1/10 (Mills ratio).
        assert!((m - 10.098).abs() < 0.02, "{m}");
    }
}
