//! Impact diagnostics from one particle snapshot or a time series of them (physics.md §10):
//! which material escapes, β by two methods, ejected and displaced mass, the ejecta-cone opening
//! angle per speed band, the post-impact shape, where the ejecta were launched, the crater profile, plateau and
//! crater-growth-stop detection.
//!
//! Everything works on plain slices (positions in m, velocities in m/s, masses in kg), so the
//! same code serves our own runs and snapshots written by other SPH codes
//! ([`snapshot`] reads the csv schema of `docs/diagnostics.md`). Definitions: `docs/diagnostics.md`.

pub mod beta;
pub mod cone;
pub mod crater;
pub mod ejecta;
pub mod evaluate;
pub mod launch;
pub mod shape;
pub mod snapshot;
pub mod timeseries;

/// Errors of the diagnostics: each names the quantity and the offending value.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DiagnosticsError {
    /// Two per-particle (or per-sample) arrays that must match differ in length.
    #[error("`{what}` has {got} entries, expected {expected}")]
    LengthMismatch {
        /// Which array.
        what: &'static str,
        /// Length it must have.
        expected: usize,
        /// Length it has.
        got: usize,
    },
    /// A setting or input value is out of range or not finite.
    #[error("`{key}` = {value} is invalid: {requirement}")]
    Invalid {
        /// Name of the setting or input.
        key: &'static str,
        /// Offending value.
        value: f64,
        /// What the value must satisfy.
        requirement: &'static str,
    },
    /// A diagnostic needs a non-empty set of particles (or samples) and got none.
    #[error("{0}")]
    Empty(&'static str),
}

/// Checks that `got` entries were given where `expected` are needed.
pub(crate) fn check_len(
    what: &'static str,
    expected: usize,
    got: usize,
) -> Result<(), DiagnosticsError> {
    if expected == got {
        Ok(())
    } else {
        Err(DiagnosticsError::LengthMismatch {
            what,
            expected,
            got,
        })
    }
}

/// Checks that `value` is finite and satisfies `ok`.
pub(crate) fn check_value(
    key: &'static str,
    value: f64,
    ok: bool,
    requirement: &'static str,
) -> Result<(), DiagnosticsError> {
    if value.is_finite() && ok {
        Ok(())
    } else {
        Err(DiagnosticsError::Invalid {
            key,
            value,
            requirement,
        })
    }
}

/// Dot product of two 3-vectors.
pub(crate) fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// Height of `x` along the unit vector `e` and its distance from the line through `point`
/// along `e` (m); an error naming `key` if a coordinate of `x − point` is not finite.
pub(crate) fn axial(
    key: &'static str,
    x: [f64; 3],
    point: [f64; 3],
    e: [f64; 3],
) -> Result<(f64, f64), DiagnosticsError> {
    let d = [0, 1, 2].map(|k| x[k] - point[k]);
    for &c in &d {
        check_value(key, c, true, "must be finite")?;
    }
    let h = dot(d, e);
    Ok((h, (dot(d, d) - h * h).max(0.0).sqrt()))
}

/// Euclidean norm of a 3-vector.
pub(crate) fn norm(a: [f64; 3]) -> f64 {
    dot(a, a).sqrt()
}

/// `a` scaled to unit length; an error naming `key` if it is zero or not finite.
pub(crate) fn unit(key: &'static str, a: [f64; 3]) -> Result<[f64; 3], DiagnosticsError> {
    let n = norm(a);
    check_value(key, n, n > 0.0, "must be a non-zero finite vector")?;
    Ok([a[0] / n, a[1] / n, a[2] / n])
}

/// Cross product a × b.
pub(crate) fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}
