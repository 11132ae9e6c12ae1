//! 3D Sedov–Taylor blast (validation.md §2), γ = 5/3, E = 1, ρ0 = 1, t = 0.1.

use std::path::Path;

use ejecta::sph::conservation::Conserved;
use ejecta::sph::integrator::Simulation;
use ejecta::sph::scenario::Scenario;

fn scenario(n: usize) -> String {
    let dx = 1.0 / n as f64;
    format!(
        r#"
[run]
dimension = 3
end_time_s = 0.1

[materials.gas]
eos = {{ type = "ideal-gas", gamma = 1.6666666666666667 }}

# The energy goes into the particles within 0.15 (cubic-spline weights): a point-like deposit
# leaves a hot, low-density core that keeps part of E and slows the shock (−6 % at 1/28 with
# a 2Δx deposit).
[[initial]]
type = "blast"
material = "gas"
region = {{ shape = "sphere", center_m = [0.0, 0.0, 0.0], radius_m = 0.56 }}
spacing_m = {dx}
density_kgm3 = 1.0
background_energy_jkg = 1e-6
blast_energy_j = 1.0
deposit_radius_m = 0.15
"#
    )
}

/// Runs the blast to t = 0.1 and checks the gates of validation.md §2 that a CI-sized run can
/// meet: 16 135 particles (lattice spacing 1/28 in a sphere of radius 0.56), ≈ 10 s in release.
///
/// - Shock radius: the outer half-height of the radially binned density front is within 3 % of
///   ξ0 (E t²/ρ0)^{1/5} = 0.45849 (ξ0 = 1.15167). The density *peak* lags the front by about
///   one smoothing length at this resolution (measured −8.5 %), so it is reported, not gated.
/// - Peak density: the densest particle reaches ≥ 2.5 ρ0 (measured 2.65); the binned radial
///   average peaks lower (2.2; the analytic 4 ρ0 needs ≫ 64³ particles), gated at ≥ 2.0.
/// - Conservation: total momentum stays at round-off (≤ 10⁻¹³ of Σ m|v|) and the total energy
///   drifts by less than 10⁻³ (measured 3·10⁻⁴).
#[test]
fn sedov_taylor_shock_radius_and_peak_density() {
    let n = 28;
    let s = Scenario::from_toml(&scenario(n), Path::new("sedov")).unwrap();
    let setup = s.build(Path::new("sedov"), Path::new(".")).unwrap();
    let mut sim = Simulation::new(setup.particles, setup.materials, setup.solver).unwrap();
    let e0 = Conserved::of(&sim.particles);
    while sim.time_s < 0.1 {
        let left = 0.1 - sim.time_s;
        sim.advance(left).unwrap();
    }
    let e1 = Conserved::of(&sim.particles);
    let p = &sim.particles;
    let bin = 0.5 / n as f64;
    let nb = (0.8 / bin) as usize;
    let mut sum = vec![0.0; nb];
    let mut cnt = vec![0usize; nb];
    for i in 0..p.len() {
        let x = p.position_m[i];
        let b = ((x[0] * x[0] + x[1] * x[1] + x[2] * x[2]).sqrt() / bin) as usize;
        if b < nb {
            sum[b] += p.density_kgm3[i];
            cnt[b] += 1;
        }
    }
    let mean = |b: usize| sum[b] / cnt[b].max(1) as f64;
    let best = (0..nb).fold(0, |a, b| if mean(b) > mean(a) { b } else { a });
    let peak = mean(best);
    let r_peak = (best as f64 + 0.5) * bin;
    let half = 0.5 * (peak + 1.0);
    let r_front = (best..nb - 1)
        .find(|&b| mean(b) >= half && mean(b + 1) < half)
        .map(|b| (b as f64 + 0.5 + (mean(b) - half) / (mean(b) - mean(b + 1))) * bin)
        .unwrap_or(f64::NAN);
    let r_exact = 1.15167 * (1.0f64 * 0.1 * 0.1 / 1.0).powf(0.2);
    let max_rho = p.density_kgm3.iter().fold(0.0f64, |a, &b| a.max(b));
    let drift = (e1.total_energy_j - e0.total_energy_j) / e0.total_energy_j;
    let p_max = e1.momentum_kgms.iter().fold(0.0f64, |a, &b| a.max(b.abs()));
    eprintln!(
        "{} particles, {} steps: front {r_front:.4}, peak at {r_peak:.4} (exact {r_exact:.4}), \
         binned peak ρ {peak:.3}, max ρ {max_rho:.3}, ΔE/E {drift:.2e}, |P|/Σm|v| {:.1e}",
        p.len(),
        sim.step,
        p_max / e1.momentum_scale_kgms
    );
    assert!((r_front / r_exact - 1.0).abs() < 0.03, "front at {r_front}");
    assert!(max_rho >= 2.5, "max density {max_rho}");
    assert!(peak >= 2.0, "binned peak density {peak}");
    assert!(p_max <= 1e-13 * e1.momentum_scale_kgms, "momentum {p_max}");
    assert!(drift.abs() < 1e-3, "energy drift {drift}");
}
