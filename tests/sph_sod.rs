//! Sod shock tube (validation.md §1) against the exact Riemann solution.

mod common;

use std::path::Path;

use common::sod_tube_blocks;

use ejecta::sph::exact::RiemannSolution;
use ejecta::sph::integrator::Simulation;
use ejecta::sph::scenario::Scenario;

fn scenario(particles_left: usize, extra: &str) -> String {
    format!(
        r#"
[run]
dimension = 1
end_time_s = 0.2

[sph]
{extra}
{}"#,
        sod_tube_blocks(particles_left)
    )
}

/// Runs to t = 0.2 and returns (x, ρ, P, v) sorted by x.
fn run(particles_left: usize, extra: &str) -> Vec<(f64, f64, f64, f64)> {
    let s = Scenario::from_toml(&scenario(particles_left, extra), Path::new("sod")).unwrap();
    let setup = s.build(Path::new("sod"), Path::new(".")).unwrap();
    let mut sim = Simulation::new(setup.particles, setup.materials, setup.solver).unwrap();
    while sim.time_s < 0.2 {
        let left = 0.2 - sim.time_s;
        sim.advance(left).unwrap();
    }
    let p = &sim.particles;
    let mut rows: Vec<_> = (0..p.len())
        .map(|i| {
            (
                p.position_m[i][0],
                p.density_kgm3[i],
                p.pressure_pa[i],
                p.velocity_ms[i][0],
            )
        })
        .collect();
    rows.sort_by(|a, b| a.0.total_cmp(&b.0));
    rows
}

/// L1 norm of ρ − ρ_exact over [0, 1] (trapezoid over particles, which sample the line).
fn l1_density(rows: &[(f64, f64, f64, f64)], ex: &RiemannSolution) -> f64 {
    let pts: Vec<(f64, f64)> = rows
        .iter()
        .filter(|r| (0.0..=1.0).contains(&r.0))
        .map(|r| (r.0, (r.1 - ex.sample((r.0 - 0.5) / 0.2).density).abs()))
        .collect();
    pts.windows(2)
        .map(|w| 0.5 * (w[0].1 + w[1].1) * (w[1].0 - w[0].0))
        .sum()
}

/// Rightmost x where ρ crosses `level` going down left to right, inside (lo, hi).
fn crossing(rows: &[(f64, f64, f64, f64)], level: f64, lo: f64, hi: f64) -> f64 {
    let mut found = f64::NAN;
    for w in rows.windows(2) {
        let (a, b) = (w[0], w[1]);
        if a.0 > lo && b.0 < hi && a.1 >= level && b.1 < level {
            found = a.0 + (a.1 - level) / (a.1 - b.1) * (b.0 - a.0);
        }
    }
    found
}

/// The gates of validation.md §1 at N_left = 800 (≈ 0.7 s in release), plus first-order
/// convergence of the L1 density error over N_left = 200, 400, 800.
///
/// L1 bound: at a discontinuity SPH smears the jump over ~2 h, so L1 ≈ Σ|Δρ|·w with the jumps
/// of the contact and the shock (0.16 + 0.14) and w ≈ 2h = 4Δx_L = 0.005 at N_left = 800,
/// i.e. ≈ 1.5·10⁻³, plus the rounded rarefaction corners. Measured: 3.7·10⁻³ (and 1.27·10⁻²,
/// 7.2·10⁻³, 1.9·10⁻³ at 200, 400, 1600: order ≈ 0.9). The bound 5·10⁻³ leaves ≈ 35 % margin
/// and fails for any loss of resolution or a wrong wave speed (a 2 % shock error alone adds
/// 0.14 × 0.017 ≈ 2.4·10⁻³).
#[test]
fn sod_matches_exact_riemann_solution() {
    let ex = RiemannSolution::sod();
    let extra = "density = \"summation\"";
    let l1: Vec<f64> = [200, 400]
        .iter()
        .map(|&n| l1_density(&run(n, extra), &ex))
        .collect();
    let rows = run(800, extra);
    let l1_800 = l1_density(&rows, &ex);
    let rho_l = ex.star_density(true);
    let rho_r = ex.star_density(false);
    let shock = crossing(&rows, 0.5 * (rho_r + 0.125), 0.75, 0.95);
    let contact = crossing(&rows, 0.5 * (rho_l + rho_r), 0.6, 0.78);
    let shock_exact = 0.5 + ex.right_wave_speed() * 0.2;
    let contact_exact = 0.5 + ex.u_star * 0.2;
    // Plateau between contact and shock: p and u within 1 % of p*, u* (validation.md gate).
    let plateau: Vec<_> = rows
        .iter()
        .filter(|r| r.0 > contact_exact + 0.03 && r.0 < shock_exact - 0.03)
        .collect();
    let p_mean = plateau.iter().map(|r| r.2).sum::<f64>() / plateau.len() as f64;
    let u_mean = plateau.iter().map(|r| r.3).sum::<f64>() / plateau.len() as f64;
    let order = (l1[0] / l1_800).log2() / 2.0;
    eprintln!(
        "L1(ρ) = {:.5} {:.5} {l1_800:.5} (order {order:.2}); shock {shock:.5} (exact \
         {shock_exact:.5}), contact {contact:.5} (exact {contact_exact:.5}), plateau p \
         {p_mean:.5} u {u_mean:.5}",
        l1[0], l1[1]
    );
    assert!((shock / shock_exact - 1.0).abs() < 0.02, "shock at {shock}");
    assert!(
        (contact / contact_exact - 1.0).abs() < 0.02,
        "contact at {contact}"
    );
    assert!(plateau.len() > 20);
    assert!(
        (p_mean / ex.p_star - 1.0).abs() < 0.01,
        "plateau p = {p_mean}"
    );
    assert!(
        (u_mean / ex.u_star - 1.0).abs() < 0.01,
        "plateau u = {u_mean}"
    );
    assert!(l1_800 < 5e-3, "L1 = {l1_800}");
    assert!(
        l1[0] > l1[1] && l1[1] > l1_800,
        "L1 must fall with N: {l1:?} {l1_800}"
    );
    assert!(order >= 0.8, "L1 convergence order {order} < 0.8");
}
