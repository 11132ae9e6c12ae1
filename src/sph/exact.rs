//! Exact Riemann solver for an ideal gas (Toro 2009, *Riemann Solvers and Numerical Methods
//! for Fluid Dynamics*, ch. 4): the reference solution of the shock-tube validation.

/// Primitive state of a 1D ideal gas.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GasState {
    /// Density.
    pub density: f64,
    /// Velocity.
    pub velocity: f64,
    /// Pressure.
    pub pressure: f64,
}

/// The Riemann problem could not be solved.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RiemannError {
    /// A state is unphysical or γ ≤ 1.
    #[error("invalid Riemann problem: {0}")]
    Invalid(&'static str),
    /// The initial states generate a vacuum, which this solver does not treat.
    #[error("the initial states generate a vacuum")]
    Vacuum,
}

/// Solution of a Riemann problem: star-region values and self-similar sampling.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RiemannSolution {
    /// Left state.
    pub left: GasState,
    /// Right state.
    pub right: GasState,
    /// Adiabatic index.
    pub gamma: f64,
    /// Star-region pressure p*.
    pub p_star: f64,
    /// Star-region velocity u* (the contact speed).
    pub u_star: f64,
}

impl RiemannSolution {
    /// The standard Sod (1978) shock tube: (ρ, u, P) = (1, 0, 1) left of (0.125, 0, 0.1), γ = 1.4
    /// (validation.md §1).
    pub fn sod() -> Self {
        Self::solve(
            GasState {
                density: 1.0,
                velocity: 0.0,
                pressure: 1.0,
            },
            GasState {
                density: 0.125,
                velocity: 0.0,
                pressure: 0.1,
            },
            1.4,
        )
        .expect("the Sod states are a valid Riemann problem")
    }

    /// Solves for p*, u* by Newton iteration on the pressure function.
    pub fn solve(left: GasState, right: GasState, gamma: f64) -> Result<Self, RiemannError> {
        if gamma.is_nan() || gamma <= 1.0 {
            return Err(RiemannError::Invalid("gamma must be > 1"));
        }
        for s in [left, right] {
            if !(s.density > 0.0 && s.pressure > 0.0 && s.velocity.is_finite()) {
                return Err(RiemannError::Invalid("density and pressure must be > 0"));
            }
        }
        let cl = (gamma * left.pressure / left.density).sqrt();
        let cr = (gamma * right.pressure / right.density).sqrt();
        let du = right.velocity - left.velocity;
        if 2.0 / (gamma - 1.0) * (cl + cr) <= du {
            return Err(RiemannError::Vacuum);
        }
        // Two-rarefaction guess (Toro eq. 4.46), robust for all non-vacuum problems.
        let z = (gamma - 1.0) / (2.0 * gamma);
        let mut p = ((cl + cr - 0.5 * (gamma - 1.0) * du)
            / (cl / left.pressure.powf(z) + cr / right.pressure.powf(z)))
        .powf(1.0 / z)
        .max(1e-12 * left.pressure.min(right.pressure));
        for _ in 0..100 {
            let (fl, dfl) = pressure_function(p, left, gamma);
            let (fr, dfr) = pressure_function(p, right, gamma);
            let next = (p - (fl + fr + du) / (dfl + dfr)).max(1e-14 * p);
            let change = 2.0 * (next - p).abs() / (next + p);
            p = next;
            if change < 1e-14 {
                break;
            }
        }
        let (fl, _) = pressure_function(p, left, gamma);
        let (fr, _) = pressure_function(p, right, gamma);
        let u = 0.5 * (left.velocity + right.velocity) + 0.5 * (fr - fl);
        Ok(Self {
            left,
            right,
            gamma,
            p_star: p,
            u_star: u,
        })
    }

    /// Density in the star region next to the left (`left = true`) or right state.
    pub fn star_density(&self, left: bool) -> f64 {
        let (s, g, p) = (
            if left { self.left } else { self.right },
            self.gamma,
            self.p_star,
        );
        if p > s.pressure {
            let r = p / s.pressure;
            let k = (g - 1.0) / (g + 1.0);
            s.density * (r + k) / (r * k + 1.0)
        } else {
            s.density * (p / s.pressure).powf(1.0 / g)
        }
    }

    /// Speed of the right wave: shock speed if p* > p_R, else the rarefaction head speed.
    pub fn right_wave_speed(&self) -> f64 {
        let (s, g) = (self.right, self.gamma);
        let c = (g * s.pressure / s.density).sqrt();
        if self.p_star > s.pressure {
            s.velocity
                + c * ((g + 1.0) / (2.0 * g) * self.p_star / s.pressure + (g - 1.0) / (2.0 * g))
                    .sqrt()
        } else {
            s.velocity + c
        }
    }

    /// Head and tail speeds of the left wave if it is a rarefaction (None for a shock).
    pub fn left_rarefaction_speeds(&self) -> Option<(f64, f64)> {
        let (s, g) = (self.left, self.gamma);
        if self.p_star > s.pressure {
            return None;
        }
        let c = (g * s.pressure / s.density).sqrt();
        let c_star = c * (self.p_star / s.pressure).powf((g - 1.0) / (2.0 * g));
        Some((s.velocity - c, self.u_star - c_star))
    }

    /// The state at similarity coordinate ξ = (x − x₀)/t.
    pub fn sample(&self, xi: f64) -> GasState {
        let g = self.gamma;
        let (p, u) = (self.p_star, self.u_star);
        if xi <= u {
            let s = self.left;
            let c = (g * s.pressure / s.density).sqrt();
            if p > s.pressure {
                let speed = s.velocity
                    - c * ((g + 1.0) / (2.0 * g) * p / s.pressure + (g - 1.0) / (2.0 * g)).sqrt();
                if xi <= speed { s } else { self.star(true) }
            } else {
                let head = s.velocity - c;
                let c_star = c * (p / s.pressure).powf((g - 1.0) / (2.0 * g));
                let tail = u - c_star;
                if xi <= head {
                    s
                } else if xi >= tail {
                    self.star(true)
                } else {
                    let k = 2.0 / (g + 1.0) + (g - 1.0) / ((g + 1.0) * c) * (s.velocity - xi);
                    GasState {
                        density: s.density * k.powf(2.0 / (g - 1.0)),
                        velocity: 2.0 / (g + 1.0) * (c + 0.5 * (g - 1.0) * s.velocity + xi),
                        pressure: s.pressure * k.powf(2.0 * g / (g - 1.0)),
                    }
                }
            }
        } else {
            let s = self.right;
            let c = (g * s.pressure / s.density).sqrt();
            if p > s.pressure {
                if xi >= self.right_wave_speed() {
                    s
                } else {
                    self.star(false)
                }
            } else {
                let head = s.velocity + c;
                let c_star = c * (p / s.pressure).powf((g - 1.0) / (2.0 * g));
                let tail = u + c_star;
                if xi >= head {
                    s
                } else if xi <= tail {
                    self.star(false)
                } else {
                    let k = 2.0 / (g + 1.0) - (g - 1.0) / ((g + 1.0) * c) * (s.velocity - xi);
                    GasState {
                        density: s.density * k.powf(2.0 / (g - 1.0)),
                        velocity: 2.0 / (g + 1.0) * (-c + 0.5 * (g - 1.0) * s.velocity + xi),
                        pressure: s.pressure * k.powf(2.0 * g / (g - 1.0)),
                    }
                }
            }
        }
    }

    fn star(&self, left: bool) -> GasState {
        GasState {
            density: self.star_density(left),
            velocity: self.u_star,
            pressure: self.p_star,
        }
    }
}

/// Toro's f_K(p) and its derivative (eqs. 4.6–4.7, 4.37).
fn pressure_function(p: f64, s: GasState, g: f64) -> (f64, f64) {
    let c = (g * s.pressure / s.density).sqrt();
    if p > s.pressure {
        let a = 2.0 / ((g + 1.0) * s.density);
        let b = (g - 1.0) / (g + 1.0) * s.pressure;
        let q = (a / (p + b)).sqrt();
        (
            (p - s.pressure) * q,
            q * (1.0 - 0.5 * (p - s.pressure) / (b + p)),
        )
    } else {
        let r = p / s.pressure;
        (
            2.0 * c / (g - 1.0) * (r.powf((g - 1.0) / (2.0 * g)) - 1.0),
            r.powf(-(g + 1.0) / (2.0 * g)) / (s.density * c),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sod_matches_reference_values() {
        // validation.md §1 (derived there with an exact solver; 5 significant digits).
        let s = RiemannSolution::sod();
        assert!((s.p_star - 0.30313).abs() < 1e-5, "{}", s.p_star);
        assert!((s.u_star - 0.92745).abs() < 1e-5);
        assert!((s.star_density(true) - 0.42632).abs() < 1e-5);
        assert!((s.star_density(false) - 0.26557).abs() < 1e-5);
        assert!((s.right_wave_speed() - 1.75216).abs() < 1e-5);
        let (head, tail) = s.left_rarefaction_speeds().unwrap();
        let t = 0.2;
        assert!((0.5 + head * t - 0.26336).abs() < 1e-5);
        assert!((0.5 + tail * t - 0.48595).abs() < 1e-5);
        assert!((0.5 + s.u_star * t - 0.68549).abs() < 1e-5);
        assert!((0.5 + s.right_wave_speed() * t - 0.85043).abs() < 1e-5);
    }

    #[test]
    fn sampling_is_continuous_across_the_rarefaction() {
        let s = RiemannSolution::sod();
        let (head, tail) = s.left_rarefaction_speeds().unwrap();
        let eps = 1e-9;
        for xi in [head, tail] {
            let a = s.sample(xi - eps);
            let b = s.sample(xi + eps);
            assert!((a.density - b.density).abs() < 1e-6);
            assert!((a.pressure - b.pressure).abs() < 1e-6);
        }
        assert_eq!(s.sample(-10.0).density, 1.0);
        assert_eq!(s.sample(10.0).density, 0.125);
        assert!((s.sample(0.9).density - 0.42632).abs() < 1e-5);
        assert!((s.sample(1.0).density - 0.26557).abs() < 1e-5);
    }

    #[test]
    fn two_shock_problem_is_symmetric() {
        let a = GasState {
            density: 1.0,
            velocity: 1.0,
            pressure: 1.0,
        };
        let b = GasState {
            density: 1.0,
            velocity: -1.0,
            pressure: 1.0,
        };
        let s = RiemannSolution::solve(a, b, 1.4).unwrap();
        assert!(s.u_star.abs() < 1e-12);
        assert!(s.p_star > 1.0);
        let l = s.sample(-0.1);
        let r = s.sample(0.1);
        assert!((l.density - r.density).abs() < 1e-12);
    }
}
