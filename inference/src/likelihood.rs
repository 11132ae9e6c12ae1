//! Per-observation likelihoods with the emulator variance folded into the observation variance.
//!
//! Notation: `μ` is the forward model's predicted mean, `σ_emu²` its predictive (emulator) variance,
//! `σ_mod` the observation's optional model-error σ, and for every likelihood
//! `σ_tot² = σ_obs² + σ_emu² + σ_mod²` (`σ_emu²` is dropped when the emulator variance is switched off).
//! Φ is the standard normal CDF.
//!
//! | likelihood | ln L |
//! |---|---|
//! | `Gaussian{value, sigma}` | `−½ (μ − value)²/σ_tot² − ln σ_tot − ½ ln 2π` |
//! | `AsymmetricGaussian{value, sigma_lower, sigma_upper}` | split normal: `σ_s = σ_lower,tot` if `μ < value` else `σ_upper,tot`; `−½ (μ − value)²/σ_s² + ln 2 − ln(σ_lower,tot + σ_upper,tot) − ½ ln 2π` (continuous at `μ = value`, normalised) |
//! | `LowerBound{value, sigma}` | `ln Φ((μ − value)/σ_tot)` (soft "μ ≳ value") |
//! | `UpperBound{value, sigma}` | `ln Φ((value − μ)/σ_tot)` |
//! | `Interval{min, max, sigma}` | `ln[Φ((μ − min)/σ_tot) − Φ((μ − max)/σ_tot)]`: a box convolved with a Gaussian of width σ_tot; with `σ_tot = 0` a hard box (0 inside, −∞ outside) |
//!
//! The bound and interval likelihoods have maximum 1 (ln L ≤ 0) and are not normalised in the observed
//! value, which is irrelevant for inference over the parameters. With `σ_tot = 0` the bounds are hard
//! too (0 on the allowed side, −∞ otherwise).

use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::forward::Predicted;

/// ½ ln 2π.
const HALF_LN_2PI: f64 = 0.918_938_533_204_672_8;

/// Natural log of the standard normal CDF, accurate over the whole real line.
///
/// For `z ≥ −30` it uses `erfc` (relative accuracy in the tail, no cancellation); below, where
/// Φ(z) underflows towards the subnormal range, the asymptotic expansion
/// `ln Φ(z) = −z²/2 − ln(−z) − ½ ln 2π + ln(1 − 1/z² + 3/z⁴ − 15/z⁶ + 105/z⁸)`
/// (Abramowitz & Stegun 26.2.12), whose truncation error at `z = −30` is below 10⁻¹². The relative
/// accuracy of Φ itself is that of statrs' `erfc`, about 10⁻¹⁰, ample for MCMC.
pub fn ln_normal_cdf(z: f64) -> f64 {
    if z.is_nan() {
        return f64::NAN;
    }
    if z > 5.0 {
        // Φ(z) = 1 − Φ(−z): log1p keeps the tiny complement.
        (-0.5 * statrs::function::erf::erfc(z / std::f64::consts::SQRT_2)).ln_1p()
    } else if z >= -30.0 {
        (0.5 * statrs::function::erf::erfc(-z / std::f64::consts::SQRT_2)).ln()
    } else if z == f64::NEG_INFINITY {
        f64::NEG_INFINITY
    } else {
        let r = 1.0 / (z * z);
        let series = 1.0 - r * (1.0 - r * (3.0 - r * (15.0 - 105.0 * r)));
        -0.5 * z * z - (-z).ln() - HALF_LN_2PI + series.ln()
    }
}

/// ln(Φ(b) − Φ(a)) for `a ≤ b`, evaluated on the tail where it does not cancel.
fn ln_normal_interval(a: f64, b: f64) -> f64 {
    if a >= b {
        return f64::NEG_INFINITY;
    }
    // Mirror so that the interval's upper end is the one nearer −∞ side, where Φ is small and exact.
    let (lo, hi) = if a > -b { (-b, -a) } else { (a, b) };
    let ln_hi = ln_normal_cdf(hi);
    let ln_lo = ln_normal_cdf(lo);
    ln_hi + (-(ln_lo - ln_hi).exp()).ln_1p()
}

/// Why an observation is invalid.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum LikelihoodError {
    /// A value or σ is NaN/infinite.
    #[error("observation `{name}`: {field} = {value} is not finite")]
    NotFinite {
        /// Observation name.
        name: String,
        /// Field.
        field: &'static str,
        /// Offending value.
        value: f64,
    },
    /// A σ that must be positive (or non-negative) is not.
    #[error("observation `{name}`: {field} = {value} must be {requirement}")]
    BadSigma {
        /// Observation name.
        name: String,
        /// Field.
        field: &'static str,
        /// Offending value.
        value: f64,
        /// "> 0" or ">= 0".
        requirement: &'static str,
    },
    /// An interval with `min >= max`.
    #[error("observation `{name}`: interval min = {min} must be < max = {max}")]
    EmptyInterval {
        /// Observation name.
        name: String,
        /// Lower end.
        min: f64,
        /// Upper end.
        max: f64,
    },
    /// `quantity_index` does not name a forward-model output.
    #[error(
        "observation `{name}`: quantity index {index} out of range (model has {n_quantities} quantities)"
    )]
    QuantityIndex {
        /// Observation name.
        name: String,
        /// Index given.
        index: usize,
        /// Number of model quantities.
        n_quantities: usize,
    },
}

/// The likelihood of one observed quantity given the predicted mean (formulas in the module docs).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Likelihood {
    /// Symmetric Gaussian error.
    Gaussian {
        /// Observed value.
        value: f64,
        /// Observation σ (> 0).
        sigma: f64,
    },
    /// Split-normal error with different lower and upper σ.
    AsymmetricGaussian {
        /// Observed value.
        value: f64,
        /// σ below the value (> 0).
        sigma_lower: f64,
        /// σ above the value (> 0).
        sigma_upper: f64,
    },
    /// Soft lower limit: the quantity is at least `value`.
    LowerBound {
        /// The limit.
        value: f64,
        /// Softness σ (≥ 0).
        sigma: f64,
    },
    /// Soft upper limit: the quantity is at most `value`.
    UpperBound {
        /// The limit.
        value: f64,
        /// Softness σ (≥ 0).
        sigma: f64,
    },
    /// The quantity lies in `[min, max]`, with Gaussian-softened edges.
    Interval {
        /// Lower end.
        min: f64,
        /// Upper end.
        max: f64,
        /// Edge softness σ (≥ 0; 0 = hard edges).
        sigma: f64,
    },
}

impl Likelihood {
    fn validate(&self, name: &str) -> Result<(), LikelihoodError> {
        let fin = |field: &'static str, value: f64| {
            if value.is_finite() {
                Ok(())
            } else {
                Err(LikelihoodError::NotFinite {
                    name: name.to_string(),
                    field,
                    value,
                })
            }
        };
        let pos = |field: &'static str, value: f64, strict: bool| {
            fin(field, value)?;
            if (strict && value > 0.0) || (!strict && value >= 0.0) {
                Ok(())
            } else {
                Err(LikelihoodError::BadSigma {
                    name: name.to_string(),
                    field,
                    value,
                    requirement: if strict { "> 0" } else { ">= 0" },
                })
            }
        };
        match *self {
            Likelihood::Gaussian { value, sigma } => {
                fin("value", value)?;
                pos("sigma", sigma, true)
            }
            Likelihood::AsymmetricGaussian {
                value,
                sigma_lower,
                sigma_upper,
            } => {
                fin("value", value)?;
                pos("sigma_lower", sigma_lower, true)?;
                pos("sigma_upper", sigma_upper, true)
            }
            Likelihood::LowerBound { value, sigma } | Likelihood::UpperBound { value, sigma } => {
                fin("value", value)?;
                pos("sigma", sigma, false)
            }
            Likelihood::Interval { min, max, sigma } => {
                fin("min", min)?;
                fin("max", max)?;
                pos("sigma", sigma, false)?;
                if min < max {
                    Ok(())
                } else {
                    Err(LikelihoodError::EmptyInterval {
                        name: name.to_string(),
                        min,
                        max,
                    })
                }
            }
        }
    }

    /// ln L for predicted mean `mu`, with `extra_variance = σ_emu² + σ_mod²` added to every σ².
    pub fn ln_likelihood(&self, mu: f64, extra_variance: f64) -> f64 {
        let tot = |s: f64| (s * s + extra_variance).sqrt();
        // Hard one-sided limit when σ_tot = 0.
        let hard = |ok: bool| if ok { 0.0 } else { f64::NEG_INFINITY };
        match *self {
            Likelihood::Gaussian { value, sigma } => {
                let s = tot(sigma);
                let r = (mu - value) / s;
                -0.5 * r * r - s.ln() - HALF_LN_2PI
            }
            Likelihood::AsymmetricGaussian {
                value,
                sigma_lower,
                sigma_upper,
            } => {
                let (sl, su) = (tot(sigma_lower), tot(sigma_upper));
                let s = if mu < value { sl } else { su };
                let r = (mu - value) / s;
                -0.5 * r * r + std::f64::consts::LN_2 - (sl + su).ln() - HALF_LN_2PI
            }
            Likelihood::LowerBound { value, sigma } => {
                let s = tot(sigma);
                if s == 0.0 {
                    hard(mu >= value)
                } else {
                    ln_normal_cdf((mu - value) / s)
                }
            }
            Likelihood::UpperBound { value, sigma } => {
                let s = tot(sigma);
                if s == 0.0 {
                    hard(mu <= value)
                } else {
                    ln_normal_cdf((value - mu) / s)
                }
            }
            Likelihood::Interval { min, max, sigma } => {
                let s = tot(sigma);
                if s == 0.0 {
                    hard(mu >= min && mu <= max)
                } else {
                    ln_normal_interval((mu - max) / s, (mu - min) / s)
                }
            }
        }
    }
}

/// One observation: which forward-model quantity it constrains and how.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Observation {
    /// Name for messages and output (usually the quantity name).
    pub name: String,
    /// Index into the forward model's output.
    pub quantity_index: usize,
    /// The likelihood.
    pub likelihood: Likelihood,
    /// Model-error σ added in quadrature (0 for none).
    #[serde(default)]
    pub model_sigma: f64,
}

impl Observation {
    /// Checks the likelihood's fields, `model_sigma ≥ 0` and that `quantity_index < n_quantities`.
    pub fn validate(&self, n_quantities: usize) -> Result<(), LikelihoodError> {
        self.likelihood.validate(&self.name)?;
        if !(self.model_sigma.is_finite() && self.model_sigma >= 0.0) {
            return Err(LikelihoodError::BadSigma {
                name: self.name.clone(),
                field: "model_sigma",
                value: self.model_sigma,
                requirement: ">= 0",
            });
        }
        if self.quantity_index >= n_quantities {
            return Err(LikelihoodError::QuantityIndex {
                name: self.name.clone(),
                index: self.quantity_index,
                n_quantities,
            });
        }
        Ok(())
    }

    /// The total extra variance `σ_mod² (+ σ_emu²)` for this prediction.
    pub fn extra_variance(&self, pred: &Predicted, use_emulator_variance: bool) -> f64 {
        let emu = if use_emulator_variance {
            pred.variance.max(0.0)
        } else {
            0.0
        };
        self.model_sigma * self.model_sigma + emu
    }

    /// ln L of this observation given the prediction of its quantity.
    pub fn ln_likelihood(&self, pred: &Predicted, use_emulator_variance: bool) -> f64 {
        self.likelihood
            .ln_likelihood(pred.mean, self.extra_variance(pred, use_emulator_variance))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn ln_normal_cdf_matches_high_precision_values() {
        // Reference values from mpmath (40 digits).
        let cases = [
            (-40.0, -804.608_442_013_753_8),
            (-30.0, -454.321_243_956_343_2),
            (-5.0, -15.064_998_393_988_726),
            (-1.3, -2.335_103_278_662_442_5),
            (0.5, -0.368_946_415_288_656_4),
        ];
        for (z, want) in cases {
            assert_relative_eq!(ln_normal_cdf(z), want, max_relative = 1e-10);
        }
        // Continuity across the erfc/asymptotic switch.
        let below = ln_normal_cdf(-30.0 - 1e-9);
        let above = ln_normal_cdf(-30.0 + 1e-9);
        assert!((below - above).abs() < 1e-6);
        assert!(ln_normal_cdf(-1e4).is_finite());
        // Upper tail: ln Φ(10) ≈ −Φ(−10) = −7.62e-24.
        assert_relative_eq!(
            ln_normal_cdf(10.0),
            -7.619_853_024_160_527e-24,
            max_relative = 1e-9
        );
    }

    #[test]
    fn likelihood_formulas_match_hand_computations() {
        let ln2pi = (2.0 * std::f64::consts::PI).ln();
        let g = Likelihood::Gaussian {
            value: 1.0,
            sigma: 3.0,
        };
        // σ_tot = √(9 + 16) = 5, r = (4 − 1)/5 = 0.6.
        assert_relative_eq!(
            g.ln_likelihood(4.0, 16.0),
            -0.5 * 0.36 - 5.0f64.ln() - 0.5 * ln2pi,
            epsilon = 1e-14
        );
        let a = Likelihood::AsymmetricGaussian {
            value: 0.0,
            sigma_lower: 1.0,
            sigma_upper: 2.0,
        };
        let norm = (2.0f64 / 3.0).ln() - 0.5 * ln2pi;
        assert_relative_eq!(a.ln_likelihood(-1.0, 0.0), norm - 0.5, epsilon = 1e-14);
        assert_relative_eq!(a.ln_likelihood(2.0, 0.0), norm - 0.5, epsilon = 1e-14);
        // Normalised: ∫ exp(ln L) dμ = 1.
        let h = 1e-3;
        let total: f64 = (-12_000..24_000)
            .map(|i| a.ln_likelihood(i as f64 * h, 0.0).exp() * h)
            .sum();
        assert_relative_eq!(total, 1.0, epsilon = 1e-6);
        let lb = Likelihood::LowerBound {
            value: 2.0,
            sigma: 0.5,
        };
        // (μ − value)/σ = −2.6 → ln Φ(−2.6) = ln 0.004661188.
        assert_relative_eq!(
            lb.ln_likelihood(0.7, 0.0),
            0.004_661_188_023_718_75f64.ln(),
            max_relative = 1e-9
        );
        let ub = Likelihood::UpperBound {
            value: 2.0,
            sigma: 0.5,
        };
        assert_relative_eq!(
            ub.ln_likelihood(3.3, 0.0),
            lb.ln_likelihood(0.7, 0.0),
            epsilon = 1e-12
        );
        // Hard bounds.
        let hard = Likelihood::UpperBound {
            value: 2.0,
            sigma: 0.0,
        };
        assert_eq!(hard.ln_likelihood(1.9, 0.0), 0.0);
        assert_eq!(hard.ln_likelihood(2.1, 0.0), f64::NEG_INFINITY);
        let box_ = Likelihood::Interval {
            min: -1.0,
            max: 1.0,
            sigma: 1.0,
        };
        // At the centre: Φ(1) − Φ(−1) = 0.682689492 (mpmath: ln = −0.381715146302126).
        assert_relative_eq!(
            box_.ln_likelihood(0.0, 0.0),
            -0.381_715_146_302_126_07,
            max_relative = 1e-9
        );
        // Far outside it stays finite and equals the one-sided tail to leading order.
        let far = box_.ln_likelihood(41.0, 0.0);
        assert!(far.is_finite());
        assert_relative_eq!(far, ln_normal_cdf(-40.0), max_relative = 1e-6);
        let hard_box = Likelihood::Interval {
            min: -1.0,
            max: 1.0,
            sigma: 0.0,
        };
        assert_eq!(hard_box.ln_likelihood(0.5, 0.0), 0.0);
        assert_eq!(hard_box.ln_likelihood(1.5, 0.0), f64::NEG_INFINITY);
        // Emulator variance softens a hard box.
        assert!(hard_box.ln_likelihood(1.5, 0.25).is_finite());
    }

    #[test]
    fn emulator_variance_switch_and_model_sigma_change_sigma_tot() {
        let obs = Observation {
            name: "q".into(),
            quantity_index: 0,
            likelihood: Likelihood::Gaussian {
                value: 0.0,
                sigma: 3.0,
            },
            model_sigma: 0.0,
        };
        let pred = Predicted {
            mean: 2.0,
            variance: 16.0,
        };
        assert_eq!(obs.extra_variance(&pred, true), 16.0);
        assert_eq!(obs.extra_variance(&pred, false), 0.0);
        let with = obs.ln_likelihood(&pred, true);
        let without = obs.ln_likelihood(&pred, false);
        let ln2pi = (2.0 * std::f64::consts::PI).ln();
        assert_relative_eq!(
            with,
            -0.5 * 4.0 / 25.0 - 5.0f64.ln() - 0.5 * ln2pi,
            epsilon = 1e-14
        );
        assert_relative_eq!(
            without,
            -0.5 * 4.0 / 9.0 - 3.0f64.ln() - 0.5 * ln2pi,
            epsilon = 1e-14
        );
        let with_model = Observation {
            model_sigma: 4.0,
            ..obs.clone()
        };
        assert_relative_eq!(
            with_model.ln_likelihood(&pred, false),
            with,
            epsilon = 1e-14
        );
    }

    #[test]
    fn invalid_observations_are_rejected_with_their_name() {
        let bad = Observation {
            name: "beta".into(),
            quantity_index: 0,
            likelihood: Likelihood::Gaussian {
                value: 1.0,
                sigma: 0.0,
            },
            model_sigma: 0.0,
        };
        let e = bad.validate(1).unwrap_err();
        assert!(matches!(
            e,
            LikelihoodError::BadSigma { field: "sigma", .. }
        ));
        assert!(e.to_string().contains("beta"));
        let idx = Observation {
            likelihood: Likelihood::Gaussian {
                value: 1.0,
                sigma: 1.0,
            },
            quantity_index: 3,
            ..bad.clone()
        };
        assert!(matches!(
            idx.validate(2),
            Err(LikelihoodError::QuantityIndex { index: 3, .. })
        ));
        let interval = Observation {
            likelihood: Likelihood::Interval {
                min: 2.0,
                max: 1.0,
                sigma: 0.0,
            },
            ..idx.clone()
        };
        assert!(matches!(
            interval.validate(5),
            Err(LikelihoodError::EmptyInterval { .. })
        ));
        let neg_model = Observation {
            model_sigma: -1.0,
            quantity_index: 0,
            likelihood: Likelihood::LowerBound {
                value: 0.0,
                sigma: 0.0,
            },
            ..bad
        };
        assert!(matches!(
            neg_model.validate(1),
            Err(LikelihoodError::BadSigma {
                field: "model_sigma",
                ..
            })
        ));
    }
}
