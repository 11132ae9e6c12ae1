//! Input and output transforms.
//!
//! # Inputs
//! Each input `x_j` is first transformed, `t_j = x_j` ([`InputTransform::Linear`]) or
//! `t_j = log10(x_j + offset)` ([`InputTransform::Log10`]), then mapped to the unit cube with the
//! training range in transformed space, `u_j = (t_j − lo_j) / (hi_j − lo_j)`, where `lo_j`/`hi_j`
//! are the min/max of `t_j` over the training points. Lengthscales are reported in these
//! unit-cube units. The chain rule for gradients uses `∂u_j/∂x_j = t_j'(x_j) / (hi_j − lo_j)`
//! with `t' = 1` (linear) or `t' = 1 / ((x + offset) ln 10)` (log10).
//!
//! # Outputs
//! Each output is transformed, `z = g(y)`, with `g` = identity, `ln y` ([`OutputTransform::Log`]),
//! `ln(y − 1)` ([`OutputTransform::LogMinusOne`], for quantities ≥ 1 such as the momentum
//! enhancement factor β) or `ln(y + c)` ([`OutputTransform::LogShift`], for a quantity that can
//! be zero at the resolution of the runs, such as an ejected mass below one particle), then
//! standardised, `s = (z − mean_z) / sd_z` (mean and sample sd,
//! n − 1 denominator, of the transformed training outputs). The GP models `s`.
//!
//! # Back-transformed predictive moments
//! The GP gives a Gaussian `z ~ N(m, v)` in transformed (unstandardised) space. In original units:
//!
//! * Identity: mean `m`, variance `v`.
//! * Log (y = e^z, lognormal): mean `e^{m + v/2}`, variance `(e^{v} − 1) e^{2m + v}`.
//! * LogMinusOne (y = 1 + e^z, shifted lognormal): mean `1 + e^{m + v/2}`,
//!   variance `(e^{v} − 1) e^{2m + v}`.
//! * LogShift (y = e^z − c): mean `e^{m + v/2} − c`, variance `(e^{v} − 1) e^{2m + v}`.
//!
//! Quantiles are exact for all four (the maps are monotone): the `p` quantile is
//! `g⁻¹(m + √v Φ⁻¹(p))`; the median is `g⁻¹(m)` (`e^m`, `1 + e^m`), which is below the mean for the
//! log transforms.
//!
//! # Known noise (delta method)
//! A known per-run sd `σ_y` in original units becomes `σ_z ≈ |g'(y)| σ_y` in transformed space:
//! identity `σ_y`; log `σ_y / y`; log(y − 1) `σ_y / (y − 1)`; log(y + c) `σ_y / (y + c)`. It enters the GP as the diagonal
//! variance `σ_z² / sd_z²` (standardised units).

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

/// Per-input transform applied before the unit-cube scaling.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, Default)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum InputTransform {
    /// `t = x`.
    #[default]
    Linear,
    /// `t = log10(x + offset)`; requires `x + offset > 0`.
    Log10 {
        /// Added before taking the log (0 for strictly positive inputs).
        offset: f64,
    },
}

impl InputTransform {
    /// Forward transform; `None` outside the domain.
    #[inline]
    pub fn forward(self, x: f64) -> Option<f64> {
        match self {
            InputTransform::Linear => Some(x),
            InputTransform::Log10 { offset } => {
                let s = x + offset;
                if s > 0.0 { Some(s.log10()) } else { None }
            }
        }
    }
    /// dt/dx.
    #[inline]
    pub fn derivative(self, x: f64) -> f64 {
        match self {
            InputTransform::Linear => 1.0,
            InputTransform::Log10 { offset } => 1.0 / ((x + offset) * std::f64::consts::LN_10),
        }
    }
    /// Inverse transform.
    #[inline]
    pub fn inverse(self, t: f64) -> f64 {
        match self {
            InputTransform::Linear => t,
            InputTransform::Log10 { offset } => 10f64.powf(t) - offset,
        }
    }
}

impl fmt::Display for InputTransform {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            InputTransform::Linear => write!(f, "linear"),
            InputTransform::Log10 { offset } if *offset == 0.0 => write!(f, "log10"),
            InputTransform::Log10 { offset } => write!(f, "log10:{offset}"),
        }
    }
}

impl FromStr for InputTransform {
    type Err = String;
    /// `linear`, `log10` (offset 0) or `log10:OFFSET`.
    fn from_str(s: &str) -> Result<Self, String> {
        let s = s.trim();
        if s.eq_ignore_ascii_case("linear") || s.eq_ignore_ascii_case("lin") {
            return Ok(InputTransform::Linear);
        }
        if s.eq_ignore_ascii_case("log10") || s.eq_ignore_ascii_case("log") {
            return Ok(InputTransform::Log10 { offset: 0.0 });
        }
        if let Some(rest) = s.strip_prefix("log10:").or_else(|| s.strip_prefix("log:")) {
            let offset: f64 = rest
                .trim()
                .parse()
                .map_err(|_| format!("bad log10 offset '{rest}'"))?;
            if !offset.is_finite() {
                return Err(format!("log10 offset must be finite, got '{rest}'"));
            }
            return Ok(InputTransform::Log10 { offset });
        }
        Err(format!(
            "unknown input transform '{s}' (expected linear, log10 or log10:OFFSET)"
        ))
    }
}

/// Per-output transform applied before standardisation.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum OutputTransform {
    /// `z = y`.
    #[default]
    Identity,
    /// `z = ln y`; requires `y > 0`.
    Log,
    /// `z = ln(y − 1)`; requires `y > 1` (e.g. momentum enhancement β).
    LogMinusOne,
    /// `z = ln(y + offset)`; requires `y > −offset`. A positive offset keeps zeros (nothing
    /// resolved) in the domain; −1 + δ does the same for β = 1.
    LogShift {
        /// Added to y before taking the log.
        offset: f64,
    },
}

impl OutputTransform {
    /// Name used in messages.
    pub fn name(self) -> &'static str {
        match self {
            OutputTransform::Identity => "identity",
            OutputTransform::Log => "log",
            OutputTransform::LogMinusOne => "log(y-1)",
            OutputTransform::LogShift { .. } => "log(y+c)",
        }
    }
    /// Domain condition in words.
    pub fn requirement(self) -> String {
        match self {
            OutputTransform::Identity => "a finite value".into(),
            OutputTransform::Log => "y > 0".into(),
            OutputTransform::LogMinusOne => "y > 1".into(),
            OutputTransform::LogShift { offset } => format!("y > {}", -offset),
        }
    }
    /// `z = g(y)`; `None` outside the domain.
    #[inline]
    pub fn forward(self, y: f64) -> Option<f64> {
        match self {
            OutputTransform::Identity => Some(y),
            OutputTransform::Log => (y > 0.0).then(|| y.ln()),
            OutputTransform::LogMinusOne => (y > 1.0).then(|| (y - 1.0).ln()),
            OutputTransform::LogShift { offset } => (y + offset > 0.0).then(|| (y + offset).ln()),
        }
    }
    /// `y = g⁻¹(z)`.
    #[inline]
    pub fn inverse(self, z: f64) -> f64 {
        match self {
            OutputTransform::Identity => z,
            OutputTransform::Log => z.exp(),
            OutputTransform::LogMinusOne => 1.0 + z.exp(),
            OutputTransform::LogShift { offset } => z.exp() - offset,
        }
    }
    /// Delta method: sd in transformed space from a known sd in original units at value `y`:
    /// `σ_z = |g'(y)| σ_y` (identity: `σ_y`; log: `σ_y / y`; log(y − 1): `σ_y / (y − 1)`;
    /// log(y + c): `σ_y / (y + c)`).
    #[inline]
    pub fn sd_to_transformed(self, y: f64, sd: f64) -> f64 {
        match self {
            OutputTransform::Identity => sd,
            OutputTransform::Log => sd / y,
            OutputTransform::LogMinusOne => sd / (y - 1.0),
            OutputTransform::LogShift { offset } => sd / (y + offset),
        }
    }
    /// Mean and variance in original units of `g⁻¹(z)` for `z ~ N(m, v)`:
    /// identity `(m, v)`; log `(e^{m+v/2}, (e^v − 1) e^{2m+v})`; log(y − 1) `1 +` the log case
    /// for the mean, log(y + c) `− c`; same variance.
    #[inline]
    pub fn moments(self, m: f64, v: f64) -> (f64, f64) {
        let shift = match self {
            OutputTransform::Identity => return (m, v),
            OutputTransform::Log => 0.0,
            OutputTransform::LogMinusOne => 1.0,
            OutputTransform::LogShift { offset } => -offset,
        };
        let mean = (m + 0.5 * v).exp();
        let var = v.exp_m1() * (2.0 * m + v).exp();
        (shift + mean, var)
    }
    /// Gradients of the back-transformed mean and variance given the gradients `dm`, `dv` of the
    /// transformed-space mean and variance (chain rule):
    /// identity `(dm, dv)`; the log transforms: `dE = e^{m+v/2} (dm + dv/2)`,
    /// `dVar = e^{2m+v} [e^v dv + (e^v − 1)(2 dm + dv)]`.
    #[inline]
    pub fn moment_gradients(self, m: f64, v: f64, dm: f64, dv: f64) -> (f64, f64) {
        match self {
            OutputTransform::Identity => (dm, dv),
            _ => {
                let e = (m + 0.5 * v).exp();
                let e2 = (2.0 * m + v).exp();
                (
                    e * (dm + 0.5 * dv),
                    e2 * (v.exp() * dv + v.exp_m1() * (2.0 * dm + dv)),
                )
            }
        }
    }
}

impl fmt::Display for OutputTransform {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            OutputTransform::Identity => f.write_str("identity"),
            OutputTransform::Log => f.write_str("log"),
            OutputTransform::LogMinusOne => f.write_str("log_minus_one"),
            OutputTransform::LogShift { offset } => write!(f, "log:{offset}"),
        }
    }
}

impl FromStr for OutputTransform {
    type Err = String;
    /// `identity`/`linear`, `log`/`ln`, `log_minus_one`/`log-1`/`logm1`, `log:OFFSET`
    /// (ln(y + OFFSET), a finite number).
    fn from_str(s: &str) -> Result<Self, String> {
        let s = s.trim().to_ascii_lowercase();
        if let Some(offset) = s.strip_prefix("log:") {
            return match offset.trim().parse::<f64>() {
                Ok(offset) if offset.is_finite() => Ok(OutputTransform::LogShift { offset }),
                _ => Err(format!(
                    "output transform '{s}': the offset after 'log:' must be a finite number"
                )),
            };
        }
        match s.as_str() {
            "identity" | "linear" | "none" => Ok(OutputTransform::Identity),
            "log" | "ln" => Ok(OutputTransform::Log),
            "log_minus_one" | "log-minus-one" | "log-1" | "log(y-1)" | "logm1" => {
                Ok(OutputTransform::LogMinusOne)
            }
            other => Err(format!(
                "unknown output transform '{other}' (expected identity, log, log_minus_one or log:OFFSET)"
            )),
        }
    }
}

/// Maps one input to the unit cube: `u = (t(x) − lo) / (hi − lo)`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct InputScaler {
    /// The transform.
    pub transform: InputTransform,
    /// Training minimum of `t(x)`.
    pub lo: f64,
    /// Training maximum of `t(x)`.
    pub hi: f64,
}

impl InputScaler {
    /// Unit-cube coordinate; `None` outside the transform's domain.
    #[inline]
    pub fn to_unit(&self, x: f64) -> Option<f64> {
        self.transform
            .forward(x)
            .map(|t| (t - self.lo) / (self.hi - self.lo))
    }
    /// `du/dx`.
    #[inline]
    pub fn du_dx(&self, x: f64) -> f64 {
        self.transform.derivative(x) / (self.hi - self.lo)
    }
    /// Original-unit value of unit-cube coordinate `u`.
    pub fn from_unit(&self, u: f64) -> f64 {
        self.transform.inverse(self.lo + u * (self.hi - self.lo))
    }
}

/// Transforms and standardises one output: `s = (g(y) − mean) / sd`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct OutputScaler {
    /// The transform `g`.
    pub transform: OutputTransform,
    /// Mean of `g(y)` over the training points.
    pub mean: f64,
    /// Sample sd of `g(y)` over the training points.
    pub sd: f64,
}

impl OutputScaler {
    /// Standardised value; `None` outside the transform's domain.
    #[inline]
    pub fn standardise(&self, y: f64) -> Option<f64> {
        self.transform.forward(y).map(|z| (z - self.mean) / self.sd)
    }
    /// Known variance in standardised units for an sd `sd_y` at value `y` (delta method).
    #[inline]
    pub fn known_variance(&self, y: f64, sd_y: f64) -> f64 {
        let s = self.transform.sd_to_transformed(y, sd_y) / self.sd;
        s * s
    }
}

/// Standard normal quantile function Φ⁻¹(p).
pub fn normal_quantile(p: f64) -> f64 {
    use statrs::distribution::{ContinuousCDF, Normal};
    Normal::standard().inverse_cdf(p)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parse_and_display_round_trip() {
        for t in [
            InputTransform::Linear,
            InputTransform::Log10 { offset: 0.0 },
            InputTransform::Log10 { offset: 0.5 },
        ] {
            assert_eq!(t.to_string().parse::<InputTransform>().unwrap(), t);
        }
        for t in [
            OutputTransform::Identity,
            OutputTransform::Log,
            OutputTransform::LogMinusOne,
            OutputTransform::LogShift { offset: 4.9e5 },
            OutputTransform::LogShift { offset: -0.99 },
        ] {
            assert_eq!(t.to_string().parse::<OutputTransform>().unwrap(), t);
        }
        assert!("cubic".parse::<InputTransform>().is_err());
        assert!("sqrt".parse::<OutputTransform>().is_err());
        assert!("log:".parse::<OutputTransform>().is_err());
        assert!("log:inf".parse::<OutputTransform>().is_err());
    }

    #[test]
    fn forward_inverse() {
        for t in [
            OutputTransform::Identity,
            OutputTransform::Log,
            OutputTransform::LogMinusOne,
            OutputTransform::LogShift { offset: 0.25 },
        ] {
            let y = 3.7;
            assert!((t.inverse(t.forward(y).unwrap()) - y).abs() < 1e-14);
        }
        // A shift keeps zero in the domain; the moments are the log ones shifted back.
        let shifted = OutputTransform::LogShift { offset: 0.25 };
        assert_eq!(shifted.forward(0.0), Some(0.25f64.ln()));
        assert!(shifted.forward(-0.25).is_none());
        let (m, v) = (0.3, 0.2);
        let (log_mean, log_var) = OutputTransform::Log.moments(m, v);
        assert_eq!(shifted.moments(m, v), (log_mean - 0.25, log_var));
        assert!((shifted.sd_to_transformed(1.0, 0.5) - 0.4).abs() < 1e-15);
        assert!(OutputTransform::Log.forward(0.0).is_none());
        assert!(OutputTransform::LogMinusOne.forward(1.0).is_none());
        let it = InputTransform::Log10 { offset: 1.0 };
        assert!(it.forward(-1.0).is_none());
        assert!((it.inverse(it.forward(9.0).unwrap()) - 9.0).abs() < 1e-12);
    }
}
