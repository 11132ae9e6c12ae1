//! 3D Sedov–Taylor blast (validation.md §2), γ = 5/3, E = 1, ρ0 = 1, t = 0.1.

use std::path::Path;

use ejecta::sph::conservation::Conserved;
use ejecta::sph::integrator::Simulation;
use ejecta::sph::scenario::Scenario;

fn scenario(n: usize, extra: &str) -> String {
    let dx = 1.0 / n as f64;
    format!(
        r#"
[run]
dimension = 3
end_time_s = 0.1

[sph]
{extra}

[materials.gas]
eos = {{ type = "ideal-gas", gamma = 1.6666666666666667 }}

[[initial]]
type = "blast"
material = "gas"
region = {{ shape = "box", min_m = [-0.5, -0.5, -0.5], max_m = [0.5, 0.5, 0.5] }}
spacing_m = {dx}
density_kgm3 = 1.0
background_energy_jkg = 1e-6
blast_energy_j = 1.0
deposit_radius_m = {r}
"#,
        r = 2.0 * dx
    )
}

#[test]
fn sedov_taylor_shock_radius_and_peak_density() {
    let extra = std::env::var("SEDOV_EXTRA").unwrap_or_default().replace(';', "\n");
    let n: usize = std::env::var("SEDOV_N").ok().and_then(|s| s.parse().ok()).unwrap_or(24);
    let text = scenario(n, &extra);
    let s = Scenario::from_toml(&text, Path::new("sedov")).unwrap();
    let setup = s.build(Path::new("sedov"), Path::new(".")).unwrap();
    let t0 = std::time::Instant::now();
    let mut sim = Simulation::new(setup.particles, setup.materials, setup.solver).unwrap();
    let e0 = Conserved::of(&sim.particles);
    while sim.time_s < 0.1 {
        let left = 0.1 - sim.time_s;
        sim.advance(left).unwrap();
    }
    let e1 = Conserved::of(&sim.particles);
    let p = &sim.particles;
    let dx = 1.0 / n as f64;
    let bin = 0.5 * dx;
    let nb = (0.8 / bin) as usize;
    let mut sum = vec![0.0; nb];
    let mut cnt = vec![0usize; nb];
    for i in 0..p.len() {
        let x = p.position_m[i];
        let r = (x[0] * x[0] + x[1] * x[1] + x[2] * x[2]).sqrt();
        let b = (r / bin) as usize;
        if b < nb {
            sum[b] += p.density_kgm3[i];
            cnt[b] += 1;
        }
    }
    let (mut best, mut peak) = (0, 0.0);
    for b in 0..nb {
        if cnt[b] > 0 && sum[b] / cnt[b] as f64 > peak {
            peak = sum[b] / cnt[b] as f64;
            best = b;
        }
    }
    let r_peak = (best as f64 + 0.5) * bin;
    // Outer half-height of the front: first bin beyond the peak below (ρ_peak + ρ0)/2.
    let half = 0.5 * (peak + 1.0);
    let mut r_half = f64::NAN;
    for b in best..nb - 1 {
        let (ra, rb) = (sum[b] / cnt[b].max(1) as f64, sum[b + 1] / cnt[b + 1].max(1) as f64);
        if ra >= half && rb < half {
            r_half = (b as f64 + 0.5 + (ra - half) / (ra - rb)) * bin;
            break;
        }
    }
    eprintln!("r_half {r_half:.4}");
    let xi0 = 1.15167;
    let r_exact = xi0 * (1.0f64 * 0.1 * 0.1 / 1.0).powf(0.2);
    let max_rho = p.density_kgm3.iter().fold(0.0f64, |a, &b| a.max(b));
    eprintln!(
        "N={n}^3 ({} particles), {} steps, {:.1} s: R_peak {r_peak:.4} (exact {r_exact:.4}, {:+.2} %), \
         binned peak ρ {peak:.3}, max particle ρ {max_rho:.3}, ΔE/E {:.2e}, |P|/Σm|v| {:.1e}",
        p.len(),
        sim.step,
        t0.elapsed().as_secs_f64(),
        100.0 * (r_peak / r_exact - 1.0),
        (e1.total_energy_j - e0.total_energy_j) / e0.total_energy_j,
        e1.momentum_kgms.iter().fold(0.0f64, |a, &b| a.max(b.abs())) / e1.momentum_scale_kgms
    );
    assert!((r_peak / r_exact - 1.0).abs() < 0.03);
}
