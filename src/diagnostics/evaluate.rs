//! All diagnostics of one snapshot in one call: what `ejecta analyze` prints and what a run
//! records per output time (β_A, β_B, ejected and displaced mass, shape, cone per band).

use super::DiagnosticsError;
use super::beta::{Beta, Impact, beta};
use super::cone::{ConeBand, ConeSettings, SpeedBand, cone_angles};
use super::ejecta::{
    Classification, EscapeSettings, ParticleView, classify, displaced_mass_kg, ejected_mass_kg,
};
use super::shape::{Shape, shape};

/// What to evaluate and how.
#[derive(Clone, Debug, PartialEq)]
pub struct Settings {
    /// Bound/escaping split.
    pub escape: EscapeSettings,
    /// The impact (normalises β).
    pub impact: Impact,
    /// Cone geometry.
    pub cone: ConeSettings,
    /// Ejecta speed bands of the cone.
    pub bands: Vec<SpeedBand>,
}

/// Pre-impact positions for the displaced mass.
#[derive(Clone, Copy, Debug)]
pub struct Displacement<'a> {
    /// Position of every particle before the impact (m), same order as the snapshot.
    pub initial_position_m: &'a [[f64; 3]],
    /// Displacement beyond which bound material counts as displaced (m).
    pub threshold_m: f64,
}

/// The diagnostics of one snapshot.
#[derive(Clone, Debug, PartialEq)]
pub struct Diagnostics {
    /// The bound/escaping split.
    pub classification: Classification,
    /// β by both methods.
    pub beta: Beta,
    /// Mass of escaping material (kg).
    pub ejected_mass_kg: f64,
    /// Bound mass displaced beyond the threshold (kg), when initial positions were given.
    pub displaced_mass_kg: Option<f64>,
    /// Shape of the bound body.
    pub shape: Shape,
    /// Cone opening angle per band.
    pub cones: Vec<ConeBand>,
}

/// Evaluates every diagnostic of the snapshot `p`.
pub fn evaluate(
    p: &ParticleView,
    s: &Settings,
    displacement: Option<Displacement>,
) -> Result<Diagnostics, DiagnosticsError> {
    let c = classify(p, &s.escape)?;
    let b = beta(p, &c, &s.impact)?;
    let displaced = match displacement {
        Some(d) => Some(displaced_mass_kg(
            p,
            &c,
            d.initial_position_m,
            d.threshold_m,
        )?),
        None => None,
    };
    let bound: Vec<bool> = c.escaping.iter().map(|&e| !e).collect();
    let sh = shape(p.position_m, p.mass_kg, &bound)?;
    let cones = cone_angles(
        &c.relative_velocity_ms,
        p.mass_kg,
        &c.escaping,
        &s.bands,
        &s.cone,
    )?;
    Ok(Diagnostics {
        ejected_mass_kg: ejected_mass_kg(p, &c),
        classification: c,
        beta: b,
        displaced_mass_kg: displaced,
        shape: sh,
        cones,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::diagnostics::ejecta::PotentialModel;

    /// A lattice ball of 1e6 kg particles and 400 ejecta of 1 kg at 30 m on a 60° half-angle
    /// cone about +z at 1–2 m/s (G = 1e-9 so that v_esc at 30 m ≈ 0.17 m/s).
    fn state() -> (Vec<[f64; 3]>, Vec<[f64; 3]>, Vec<f64>) {
        let (mut x, mut v, mut m) = (Vec::new(), Vec::new(), Vec::new());
        for i in -6i32..=6 {
            for j in -6i32..=6 {
                for k in -6i32..=6 {
                    if i * i + j * j + k * k <= 36 {
                        x.push([f64::from(i), f64::from(j), f64::from(k)]);
                        v.push([0.0; 3]);
                        m.push(1e6);
                    }
                }
            }
        }
        for e in 0..400 {
            let phi = f64::from(e) * std::f64::consts::TAU / 400.0;
            let t = 60f64.to_radians();
            let d = [t.sin() * phi.cos(), t.sin() * phi.sin(), t.cos()];
            let speed = 1.0 + f64::from(e % 7) / 7.0;
            x.push(d.map(|c| 30.0 * c));
            v.push(d.map(|c| speed * c));
            m.push(1.0);
        }
        (x, v, m)
    }

    #[test]
    fn evaluate_is_thread_count_independent_and_consistent() {
        let (x, v, m) = state();
        let p = ParticleView {
            position_m: &x,
            velocity_ms: &v,
            mass_kg: &m,
        };
        let s = Settings {
            escape: EscapeSettings {
                potential: PotentialModel::Tree {
                    opening_angle: 0.5,
                    softening_m: 0.5,
                },
                g: 1e-9,
                max_iterations: 20,
            },
            impact: Impact {
                impactor_mass_kg: 1.0,
                impact_velocity_ms: [0.0, 0.0, -100.0],
                initial_target_velocity_ms: [0.0; 3],
                excess_momentum_kgms: [0.0; 3],
            },
            cone: ConeSettings::around([0.0, 0.0, 1.0]),
            bands: vec![SpeedBand {
                lo_ms: 0.5,
                hi_ms: 3.0,
            }],
        };
        let run = |threads| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| evaluate(&p, &s, None).unwrap())
        };
        let (one, two) = (run(1), run(2));
        assert_eq!(one, two);
        assert_eq!(one.ejected_mass_kg, 400.0);
        assert_eq!(one.cones[0].particles, 400);
        assert!((one.cones[0].omega_deg.unwrap() - 120.0).abs() < 1.0);
        assert!(one.beta.beta_a > 1.0);
        assert_eq!(one.displaced_mass_kg, None);
    }
}
