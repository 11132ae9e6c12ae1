//! Small dense 3×3 tensor helpers for stresses and velocity gradients.
//!
//! Tensors are plain `[[f64; 3]; 3]` arrays indexed `[row][column]`, so they can live in
//! structure-of-arrays particle storage without conversion. Principal axes come from
//! nalgebra's symmetric eigen-solver.

/// A 3×3 tensor, indexed `[row][column]`.
pub type Tensor3 = [[f64; 3]; 3];

/// The zero tensor.
pub const ZERO: Tensor3 = [[0.0; 3]; 3];

/// The identity tensor.
pub const IDENTITY: Tensor3 = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];

/// A symmetric 3×3 tensor by its six independent components `[xx, yy, zz, xy, xz, yz]`: the
/// pair loop reads and sums half the numbers of a full [`Tensor3`].
pub type Sym3 = [f64; 6];

/// The upper triangle of `a` as a [`Sym3`] (exact for a symmetric `a`).
#[inline]
pub fn to_sym(a: &Tensor3) -> Sym3 {
    [a[0][0], a[1][1], a[2][2], a[0][1], a[0][2], a[1][2]]
}

/// The full tensor of a [`Sym3`].
#[inline]
pub fn from_sym(s: &Sym3) -> Tensor3 {
    [[s[0], s[3], s[4]], [s[3], s[1], s[5]], [s[4], s[5], s[2]]]
}

/// Trace `A^{αα}`.
#[inline]
pub fn trace(a: &Tensor3) -> f64 {
    a[0][0] + a[1][1] + a[2][2]
}

/// Transpose `Aᵀ`.
#[inline]
pub fn transpose(a: &Tensor3) -> Tensor3 {
    std::array::from_fn(|i| std::array::from_fn(|j| a[j][i]))
}

/// Element-wise `A + B`.
#[inline]
pub fn add(a: &Tensor3, b: &Tensor3) -> Tensor3 {
    std::array::from_fn(|i| std::array::from_fn(|j| a[i][j] + b[i][j]))
}

/// `s·A`.
#[inline]
pub fn scale(a: &Tensor3, s: f64) -> Tensor3 {
    std::array::from_fn(|i| std::array::from_fn(|j| s * a[i][j]))
}

/// Matrix product `A·B`.
#[inline]
pub fn matmul(a: &Tensor3, b: &Tensor3) -> Tensor3 {
    std::array::from_fn(|i| {
        std::array::from_fn(|j| a[i][0] * b[0][j] + a[i][1] * b[1][j] + a[i][2] * b[2][j])
    })
}

/// Matrix–vector product `A·v`.
#[inline]
pub fn mul_vec(a: &Tensor3, v: [f64; 3]) -> [f64; 3] {
    std::array::from_fn(|i| a[i][0] * v[0] + a[i][1] * v[1] + a[i][2] * v[2])
}

/// Double contraction `A:B = A^{αβ}B^{αβ}`.
#[inline]
pub fn double_dot(a: &Tensor3, b: &Tensor3) -> f64 {
    (0..3)
        .map(|i| a[i][0] * b[i][0] + a[i][1] * b[i][1] + a[i][2] * b[i][2])
        .sum()
}

/// Deviatoric part `A − ⅓tr(A)I`.
#[inline]
pub fn deviator(a: &Tensor3) -> Tensor3 {
    let third = trace(a) / 3.0;
    std::array::from_fn(|i| std::array::from_fn(|j| a[i][j] - if i == j { third } else { 0.0 }))
}

/// Second invariant `J2 = ½S:S` of a deviatoric tensor `S`.
#[inline]
pub fn j2(s: &Tensor3) -> f64 {
    0.5 * double_dot(s, s)
}

/// Principal values and axes of a symmetric tensor: `(values, axes)` with the values in
/// descending order and `axes[k]` the unit eigenvector of `values[k]`.
///
/// Only the symmetric part of `a` is used, so round-off asymmetry cannot produce complex
/// eigenvalues.
pub fn principal(a: &Tensor3) -> ([f64; 3], [[f64; 3]; 3]) {
    let m = nalgebra::Matrix3::from_fn(|i, j| 0.5 * (a[i][j] + a[j][i]));
    let eig = m.symmetric_eigen();
    let mut order = [0usize, 1, 2];
    order.sort_by(|&p, &q| eig.eigenvalues[q].total_cmp(&eig.eigenvalues[p]));
    let values = order.map(|k| eig.eigenvalues[k]);
    let axes = order.map(|k| std::array::from_fn(|i| eig.eigenvectors[(i, k)]));
    (values, axes)
}

/// Principal values of a symmetric tensor in descending order, in closed form (the
/// trigonometric solution of the characteristic cubic); several times cheaper than
/// [`principal`] when the axes are not needed (e.g. σ1 for fracture). Accurate to better
/// than 10⁻⁷ of the largest component (tested); nearly repeated values lose the most, through
/// the arccos.
pub fn principal_values(a: &Tensor3) -> [f64; 3] {
    let (a01, a02, a12) = (
        0.5 * (a[0][1] + a[1][0]),
        0.5 * (a[0][2] + a[2][0]),
        0.5 * (a[1][2] + a[2][1]),
    );
    let p1 = a01 * a01 + a02 * a02 + a12 * a12;
    let q = trace(a) / 3.0;
    let (d0, d1, d2) = (a[0][0] - q, a[1][1] - q, a[2][2] - q);
    let p2 = d0 * d0 + d1 * d1 + d2 * d2 + 2.0 * p1;
    if p2 == 0.0 {
        return [q; 3];
    }
    let p = (p2 / 6.0).sqrt();
    // det((A − qI)/p)/2, clamped against round-off.
    let det =
        d0 * (d1 * d2 - a12 * a12) - a01 * (a01 * d2 - a12 * a02) + a02 * (a01 * a12 - d1 * a02);
    let r = (det / (2.0 * p * p * p)).clamp(-1.0, 1.0);
    let phi = r.acos() / 3.0;
    let largest = q + 2.0 * p * phi.cos();
    let smallest = q + 2.0 * p * (phi + 2.0 * std::f64::consts::FRAC_PI_3).cos();
    [largest, 3.0 * q - largest - smallest, smallest]
}

/// Builds `Σ_k values[k]·axes[k] ⊗ axes[k]` (the inverse of [`principal`]).
pub fn from_principal(values: [f64; 3], axes: &[[f64; 3]; 3]) -> Tensor3 {
    std::array::from_fn(|i| {
        std::array::from_fn(|j| (0..3).map(|k| values[k] * axes[k][i] * axes[k][j]).sum())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn invariants_by_hand() {
        let a = [[1.0, 2.0, 3.0], [4.0, 5.0, 6.0], [7.0, 8.0, 10.0]];
        assert_eq!(trace(&a), 16.0);
        assert_eq!(transpose(&a)[0][2], 7.0);
        assert_eq!(double_dot(&a, &IDENTITY), 16.0);
        let d = deviator(&a);
        assert!(trace(&d).abs() < 1e-14);
        assert!((d[0][0] - (1.0 - 16.0 / 3.0)).abs() < 1e-14);
        let s = [[2.0, 1.0, 0.0], [1.0, -1.0, 0.0], [0.0, 0.0, -1.0]];
        // ½(4 + 1 + 1 + 1 + 1) = 4.
        assert_eq!(j2(&s), 4.0);
        let p = matmul(&a, &IDENTITY);
        assert_eq!(p, a);
        assert_eq!(mul_vec(&a, [1.0, 0.0, 0.0]), [1.0, 4.0, 7.0]);
        assert_eq!(add(&a, &scale(&a, -1.0)), ZERO);
    }

    #[test]
    fn principal_round_trip_and_order() {
        let a = [[3.0, 1.0, 0.5], [1.0, -2.0, 0.25], [0.5, 0.25, 1.0]];
        let (values, axes) = principal(&a);
        assert!(values[0] >= values[1] && values[1] >= values[2]);
        let back = from_principal(values, &axes);
        for i in 0..3 {
            for j in 0..3 {
                assert!((back[i][j] - a[i][j]).abs() < 1e-12, "{back:?}");
            }
        }
        assert!((values.iter().sum::<f64>() - trace(&a)).abs() < 1e-12);
        // The closed form agrees, also for diagonal, repeated and scaled tensors.
        let cases = [
            a,
            [[5.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, 2.0]],
            [[2.0, 0.0, 0.0], [0.0, 2.0, 0.0], [0.0, 0.0, 2.0]],
            [[1e9, 3e8, 0.0], [3e8, 1e9, 0.0], [0.0, 0.0, 1e9]],
            [[0.0, 1.0, 1.0], [1.0, 0.0, 1.0], [1.0, 1.0, 0.0]],
        ];
        for c in cases {
            let reference = principal(&c).0;
            let fast = principal_values(&c);
            let scale = c.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs()));
            for k in 0..3 {
                assert!(
                    (fast[k] - reference[k]).abs() <= 1e-7 * scale,
                    "{c:?}: {fast:?} vs {reference:?}"
                );
            }
        }
    }
}
