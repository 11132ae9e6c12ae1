//! Time-series helpers on the diagnostics history: plateau detection (an optional stop
//! criterion on β and the ejected mass) and the time at which crater growth stops.

use super::{DiagnosticsError, check_len, check_value};

/// Checks matching lengths, at least two samples, finite values and increasing times.
fn check_series(times_s: &[f64], values: &[f64]) -> Result<(), DiagnosticsError> {
    check_len("values", times_s.len(), values.len())?;
    if times_s.len() < 2 {
        return Err(DiagnosticsError::Empty(
            "a time series needs at least two samples",
        ));
    }
    for (i, (&t, &v)) in times_s.iter().zip(values).enumerate() {
        check_value("time_s", t, i == 0 || t > times_s[i - 1], "must increase")?;
        check_value("value", v, true, "must be finite")?;
    }
    Ok(())
}

/// Outcome of a plateau test.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Plateau {
    /// Whether the series is on a plateau.
    pub reached: bool,
    /// Largest |v − v_last| / |v_last| over the window.
    pub max_relative_change: f64,
}

/// Is the series on a plateau? True when the run covers at least `window_s` and every sample
/// in the last `window_s` (times ≥ t_last − window_s) lies within `rel_tol` × |v_last| of the
/// last value. validation.md §12 asks for < 2 % over the last 20 % of a run.
pub fn plateau(
    times_s: &[f64],
    values: &[f64],
    window_s: f64,
    rel_tol: f64,
) -> Result<Plateau, DiagnosticsError> {
    check_series(times_s, values)?;
    check_value("window_s", window_s, window_s > 0.0, "must be > 0")?;
    check_value("rel_tol", rel_tol, rel_tol > 0.0, "must be > 0")?;
    let n = values.len();
    let (t_last, v_last) = (times_s[n - 1], values[n - 1]);
    let covered = t_last - times_s[0] >= window_s;
    let mut max_rel: f64 = 0.0;
    for i in (0..n).filter(|&i| times_s[i] >= t_last - window_s) {
        let d = (values[i] - v_last).abs();
        max_rel = max_rel.max(if v_last == 0.0 {
            if d == 0.0 { 0.0 } else { f64::INFINITY }
        } else {
            d / v_last.abs()
        });
    }
    Ok(Plateau {
        reached: covered && max_rel < rel_tol,
        max_relative_change: max_rel,
    })
}

/// Time (s) at which crater growth stops, measured on a growth series such as the displaced
/// mass: the earliest sample time after which every later value stays within `rel_tol` ×
/// |final| of the final value. `None` when only the last sample qualifies (growth has not been
/// seen to stop) or the final value is 0.
pub fn growth_stop_time_s(
    times_s: &[f64],
    values: &[f64],
    rel_tol: f64,
) -> Result<Option<f64>, DiagnosticsError> {
    check_series(times_s, values)?;
    check_value("rel_tol", rel_tol, rel_tol > 0.0, "must be > 0")?;
    let n = values.len();
    let last = values[n - 1];
    if last == 0.0 {
        return Ok(None);
    }
    let mut first = n - 1;
    while first > 0 && (values[first - 1] - last).abs() <= rel_tol * last.abs() {
        first -= 1;
    }
    Ok((first < n - 1).then_some(times_s[first]))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Saturating growth 1 − exp(−t/τ), τ = 100 s, sampled every 10 s up to 1 h.
    fn saturating() -> (Vec<f64>, Vec<f64>) {
        let t: Vec<f64> = (0..=360).map(|i| f64::from(i) * 10.0).collect();
        let v = t.iter().map(|&t| 1.0 - (-t / 100.0).exp()).collect();
        (t, v)
    }

    #[test]
    fn plateau_of_saturating_curve() {
        let (t, v) = saturating();
        // Over the last 720 s the curve moves by e^{-28.8}-e^{-36}: a plateau.
        let p = plateau(&t, &v, 720.0, 0.02).unwrap();
        assert!(p.reached && p.max_relative_change < 1e-9);
        // Up to t = 200 s it still grows by 1 − (1 − e^{−2})/(1 − e^{−1.6}) ≈ 8 % over 40 s.
        let p = plateau(&t[..=20], &v[..=20], 40.0, 0.02).unwrap();
        assert!(!p.reached);
        let expect =
            ((1.0 - (-1.6f64).exp()) - (1.0 - (-2.0f64).exp())).abs() / (1.0 - (-2.0f64).exp());
        assert!((p.max_relative_change - expect).abs() < 1e-12);
        // A window longer than the run is never a plateau.
        assert!(!plateau(&t[..3], &v[..3], 100.0, 1.0).unwrap().reached);
    }

    #[test]
    fn growth_stop_of_saturating_curve() {
        let (t, v) = saturating();
        // Within 5 % of the final (≈1) once e^{−t/100} ≤ 0.05: t ≥ 100 ln 20 = 299.6 s → 300 s.
        let stop = growth_stop_time_s(&t, &v, 0.05).unwrap().unwrap();
        assert_eq!(stop, 300.0);
        // Still growing at the end: no stop time.
        let grow = t.clone();
        assert_eq!(growth_stop_time_s(&t, &grow, 1e-6).unwrap(), None);
        // Times must increase.
        assert!(growth_stop_time_s(&[0.0, 0.0], &[1.0, 1.0], 0.1).is_err());
    }
}
