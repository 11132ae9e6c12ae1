//! The number type of the pair terms: a plain `f64`, or four neighbours at once.
//!
//! The pair loop (`derivatives.rs`) evaluates the pair terms of `interactions.rs` for four
//! neighbours of a particle at a time in a [`F64x4`] (two SSE2 or one AVX register, depending on
//! the build's target features), so one set of pair functions serves the vector loop and the
//! scalar callers. Every operation is the lane-wise IEEE one (no fused multiply–add), and
//! conditions are selects that compute both sides: the four lanes give bit for bit what four
//! scalar calls give, whichever instruction set the build uses (up to the sign of a zero from
//! [`Real::max`]).

use std::ops::{Add, AddAssign, Div, Mul, Neg, Sub, SubAssign};

/// Four f64 lanes.
pub type F64x4 = wide::f64x4;

/// Arithmetic the pair terms need, lane-wise.
pub trait Real:
    Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + AddAssign
    + SubAssign
{
    /// Every lane equal to `x`.
    fn splat(x: f64) -> Self;
    /// Square root.
    fn sqrt(self) -> Self;
    /// The larger of `self` and `other` (operands are never NaN in the pair loop; of two zeros
    /// of opposite sign, either may come back).
    fn max(self, other: Self) -> Self;
    /// `then` in the lanes where `self < other`, `otherwise` elsewhere.
    fn lt_select(self, other: Self, then: Self, otherwise: Self) -> Self;
}

impl Real for f64 {
    #[inline]
    fn splat(x: f64) -> Self {
        x
    }
    #[inline]
    fn sqrt(self) -> Self {
        f64::sqrt(self)
    }
    #[inline]
    fn max(self, other: Self) -> Self {
        f64::max(self, other)
    }
    #[inline]
    fn lt_select(self, other: Self, then: Self, otherwise: Self) -> Self {
        if self < other { then } else { otherwise }
    }
}

impl Real for F64x4 {
    #[inline]
    fn splat(x: f64) -> Self {
        F64x4::splat(x)
    }
    #[inline]
    fn sqrt(self) -> Self {
        F64x4::sqrt(self)
    }
    #[inline]
    fn max(self, other: Self) -> Self {
        F64x4::max(self, other)
    }
    #[inline]
    fn lt_select(self, other: Self, then: Self, otherwise: Self) -> Self {
        self.simd_lt(other).select(then, otherwise)
    }
}

/// The lanes of `v` added in a fixed order, ((0 + 1) + (2 + 3)), the same on every target.
#[inline]
pub fn lane_sum(v: F64x4) -> f64 {
    let a = v.to_array();
    (a[0] + a[1]) + (a[2] + a[3])
}

/// The largest lane of `v`, and 0 if all are below.
#[inline]
pub fn lane_max_or_zero(v: F64x4) -> f64 {
    v.to_array().iter().fold(0.0f64, |m, &x| m.max(x))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lanes_equal_scalar_calls() {
        let a = [0.3, -1.7, 2.5, 0.0];
        let b = [1.1, -2.0, 2.5, -0.5];
        let (va, vb) = (F64x4::new(a), F64x4::new(b));
        let sel = va.lt_select(vb, va / vb, va.max(vb).sqrt()).to_array();
        for l in 0..4 {
            let s = a[l].lt_select(b[l], a[l] / b[l], a[l].max(b[l]).sqrt());
            assert_eq!(sel[l].to_bits(), s.to_bits(), "lane {l}");
        }
        // ((1 + 1e16) + (−1e16 + 1)) = 0, where the running sum would give 1.
        assert_eq!(lane_sum(F64x4::new([1.0, 1e16, -1e16, 1.0])), 0.0);
        assert_eq!(lane_max_or_zero(F64x4::new([-1.0, -2.0, -0.5, -3.0])), 0.0);
        assert_eq!(lane_max_or_zero(F64x4::new([-1.0, 2.0, 0.5, -3.0])), 2.0);
    }
}
