//! Smoothing kernels: Monaghan's cubic B-spline and Wendland C2, in 1, 2 and 3 dimensions.
//!
//! Convention (see `physics.md` §1.1): every kernel here has compact support `2h`, i.e. the
//! smoothing length `h` is half the support radius. For Wendland C2 that means `H = 2h` in the
//! usual `(1 − r/H)⁴(1 + 4r/H)` form, so switching kernels never silently halves h.

use serde::{Deserialize, Serialize};

use super::lanes::Real;

/// Kernel family, selectable per run (`kernel = "cubic-spline" | "wendland-c2"`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum KernelKind {
    /// Monaghan & Lattanzio (1985) cubic B-spline, support 2h.
    #[default]
    CubicSpline,
    /// Wendland (1995) C2 kernel (Dehnen & Aly 2012 forms), support 2h.
    WendlandC2,
}

/// A kernel of a given family in a given number of dimensions, with its normalisation folded in.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Kernel {
    kind: KernelKind,
    dimension: usize,
    /// Normalisation σ_d such that W = σ_d/h^d · f(q) with q = r/h.
    sigma: f64,
}

/// Support radius in units of h (the same for both families by the convention above).
pub const SUPPORT_IN_H: f64 = 2.0;

impl Kernel {
    /// Builds a kernel; `dimension` must be 1, 2 or 3 (checked by the scenario layer).
    pub fn new(kind: KernelKind, dimension: usize) -> Self {
        use std::f64::consts::PI;
        let sigma = match (kind, dimension) {
            (KernelKind::CubicSpline, 1) => 2.0 / 3.0,
            (KernelKind::CubicSpline, 2) => 10.0 / (7.0 * PI),
            (KernelKind::CubicSpline, _) => 1.0 / PI,
            // Wendland with H = 2h: σ_H/H^d = σ_H/(2^d h^d).
            // 1D uses the C2 function (1 − q)³(1 + 3q) with σ_H = 5/4.
            (KernelKind::WendlandC2, 1) => 5.0 / 4.0 / 2.0,
            (KernelKind::WendlandC2, 2) => 7.0 / PI / 4.0,
            (KernelKind::WendlandC2, _) => 21.0 / (2.0 * PI) / 8.0,
        };
        Self {
            kind,
            dimension: dimension.clamp(1, 3),
            sigma,
        }
    }

    /// The kernel family.
    pub fn kind(&self) -> KernelKind {
        self.kind
    }

    /// Number of spatial dimensions.
    pub fn dimension(&self) -> usize {
        self.dimension
    }

    fn h_pow_d(&self, h: f64) -> f64 {
        match self.dimension {
            1 => h,
            2 => h * h,
            _ => h * h * h,
        }
    }

    /// Kernel value W(r, h).
    #[inline]
    pub fn w(&self, r: f64, h: f64) -> f64 {
        let q = r / h;
        self.sigma / self.h_pow_d(h) * self.f(q)
    }

    /// Radial derivative ∂W/∂r (≤ 0); the gradient is `dw_dr · x/r`. Generic over [`Real`], so
    /// the pair loop evaluates it for four neighbours at once.
    #[inline]
    pub fn dw_dr<T: Real>(&self, r: T, h: T) -> T {
        // One division: the pair loop calls this for every neighbour.
        let inv_h = T::splat(1.0) / h;
        let inv_hd1 = match self.dimension {
            1 => inv_h * inv_h,
            2 => inv_h * inv_h * inv_h,
            _ => (inv_h * inv_h) * (inv_h * inv_h),
        };
        T::splat(self.sigma) * inv_hd1 * self.df(r * inv_h)
    }

    /// Shape function f(q), support q < 2.
    #[inline]
    fn f(&self, q: f64) -> f64 {
        match self.kind {
            KernelKind::CubicSpline => {
                if q < 1.0 {
                    1.0 - 1.5 * q * q + 0.75 * q * q * q
                } else if q < 2.0 {
                    let t = 2.0 - q;
                    0.25 * t * t * t
                } else {
                    0.0
                }
            }
            KernelKind::WendlandC2 => {
                let s = 0.5 * q;
                if s >= 1.0 {
                    return 0.0;
                }
                let t = 1.0 - s;
                if self.dimension == 1 {
                    t * t * t * (1.0 + 3.0 * s)
                } else {
                    let t2 = t * t;
                    t2 * t2 * (1.0 + 4.0 * s)
                }
            }
        }
    }

    /// df/dq. Both pieces are computed and one is selected (no branch on q), with the values of
    /// the piecewise form.
    #[inline]
    fn df<T: Real>(&self, q: T) -> T {
        let (zero, one, two) = (T::splat(0.0), T::splat(1.0), T::splat(2.0));
        match self.kind {
            KernelKind::CubicSpline => {
                let inner = T::splat(-3.0) * q + T::splat(2.25) * q * q;
                let t = two - q;
                let outer = T::splat(-0.75) * t * t;
                q.lt_select(one, inner, q.lt_select(two, outer, zero))
            }
            KernelKind::WendlandC2 => {
                let s = T::splat(0.5) * q;
                let t = one - s;
                // d/dq = ½ d/ds.
                let d = if self.dimension == 1 {
                    // d/ds[(1−s)³(1+3s)] = −12 s (1−s)².
                    T::splat(0.5) * (T::splat(-12.0) * s * t * t)
                } else {
                    // d/ds[(1−s)⁴(1+4s)] = −20 s (1−s)³.
                    T::splat(0.5) * (T::splat(-20.0) * s * t * t * t)
                };
                s.lt_select(one, d, zero)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    /// ∫ W dV over the support, by the midpoint rule in r with the d-sphere surface factor.
    fn integral(k: &Kernel, h: f64, f: impl Fn(&Kernel, f64, f64) -> f64) -> f64 {
        let n = 200_000;
        let rmax = SUPPORT_IN_H * h;
        let dr = rmax / n as f64;
        (0..n)
            .map(|i| {
                let r = (i as f64 + 0.5) * dr;
                let area = match k.dimension() {
                    1 => 2.0,
                    2 => 2.0 * PI * r,
                    _ => 4.0 * PI * r * r,
                };
                f(k, r, h) * area * dr
            })
            .sum()
    }

    #[test]
    fn kernels_are_normalised_in_every_dimension() {
        for kind in [KernelKind::CubicSpline, KernelKind::WendlandC2] {
            for d in 1..=3 {
                let k = Kernel::new(kind, d);
                for h in [0.37, 1.0, 2.5] {
                    let i = integral(&k, h, |k, r, h| k.w(r, h));
                    assert!((i - 1.0).abs() < 1e-6, "{kind:?} {d}D h={h}: ∫W = {i}");
                }
            }
        }
    }

    #[test]
    fn derivative_matches_finite_difference_and_vanishes_at_support() {
        for kind in [KernelKind::CubicSpline, KernelKind::WendlandC2] {
            for d in 1..=3 {
                let k = Kernel::new(kind, d);
                let h = 0.8;
                for i in 1..40 {
                    let r = i as f64 * 0.04;
                    let eps = 1e-6;
                    let fd = (k.w(r + eps, h) - k.w(r - eps, h)) / (2.0 * eps);
                    let an = k.dw_dr(r, h);
                    assert!(
                        (fd - an).abs() < 1e-6 * (1.0 + an.abs()),
                        "{kind:?} {d}D r={r}"
                    );
                    assert!(an <= 0.0);
                }
                assert_eq!(k.w(2.0 * h, h), 0.0);
                assert_eq!(k.dw_dr(2.0 * h, h), 0.0);
                assert_eq!(k.w(3.0 * h, h), 0.0);
            }
        }
    }

    #[test]
    fn gradient_integrates_to_zero_on_a_lattice() {
        // Σ_j ΔV ∇W(x_i − x_j) over a regular 3D lattice: zero by symmetry of ∇W (odd),
        // and Σ_j ΔV W ≈ 1 (the lattice quadrature of the normalisation).
        for kind in [KernelKind::CubicSpline, KernelKind::WendlandC2] {
            let k = Kernel::new(kind, 3);
            let dx = 0.1;
            let h = 1.3 * dx;
            let c = [0.013, -0.021, 0.007];
            let (mut g, mut s) = ([0.0f64; 3], 0.0);
            for i in -5..=5 {
                for j in -5..=5 {
                    for l in -5..=5 {
                        let x = [
                            i as f64 * dx - c[0],
                            j as f64 * dx - c[1],
                            l as f64 * dx - c[2],
                        ];
                        let r = (x[0] * x[0] + x[1] * x[1] + x[2] * x[2]).sqrt();
                        s += dx.powi(3) * k.w(r, h);
                        if r > 0.0 {
                            for a in 0..3 {
                                g[a] += dx.powi(3) * k.dw_dr(r, h) * x[a] / r;
                            }
                        }
                    }
                }
            }
            assert!((s - 1.0).abs() < 0.02, "{kind:?}: lattice ΣW ΔV = {s}");
            // Offset centre breaks the symmetry: the sum is small but not exactly zero.
            let gmax = g.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            assert!(gmax < 0.05 / h, "{kind:?}: |Σ∇W ΔV| = {gmax}");
            // The continuous integral of ∇W vanishes (radial integral of dW/dr times area
            // weighted by the direction cosine is zero by symmetry); check the radial part
            // instead: ∫ dW/dr dr = −W(0).
            let n = 100_000;
            let dr = 2.0 * h / n as f64;
            let radial: f64 = (0..n).map(|i| k.dw_dr((i as f64 + 0.5) * dr, h) * dr).sum();
            assert!((radial + k.w(0.0, h)).abs() < 1e-6 * k.w(0.0, h));
        }
    }
}
