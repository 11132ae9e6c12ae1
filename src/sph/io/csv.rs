//! csv snapshots: one row per particle.
//!
//! Header `x,y,z,vx,vy,vz,mass,density,pressure,internal_energy,smoothing_length,material`
//! followed by the model fields; SI units; `material` is the material name. Numbers are written
//! in their shortest round-trip form, so the text identifies every bit of the state.

use super::push_number;
use crate::sph::particles::Particles;

/// Fixed leading columns of a csv snapshot.
pub const HEADER: [&str; 12] = [
    "x",
    "y",
    "z",
    "vx",
    "vy",
    "vz",
    "mass",
    "density",
    "pressure",
    "internal_energy",
    "smoothing_length",
    "material",
];

/// Renders a csv snapshot; `material_names[k]` names material index k.
pub fn render(p: &Particles, material_names: &[&str]) -> String {
    let mut s = String::with_capacity(p.len() * 220 + 256);
    s.push_str(&HEADER.join(","));
    for f in &p.model_fields {
        s.push(',');
        s.push_str(&f.name);
    }
    s.push('\n');
    for i in 0..p.len() {
        let (x, v) = (p.position_m[i], p.velocity_ms[i]);
        let name = material_names
            .get(p.material[i] as usize)
            .copied()
            .unwrap_or("?");
        for v in [
            x[0],
            x[1],
            x[2],
            v[0],
            v[1],
            v[2],
            p.mass_kg[i],
            p.density_kgm3[i],
            p.pressure_pa[i],
            p.internal_energy_jkg[i],
            p.smoothing_length_m[i],
        ] {
            push_number(&mut s, v);
            s.push(',');
        }
        s.push_str(name);
        for f in &p.model_fields {
            s.push(',');
            push_number(&mut s, f.values[i]);
        }
        s.push('\n');
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn header_and_rows() {
        let mut p = Particles::default();
        p.push([0.1, 0.2, 0.3], [1.0, -2.0, 0.0], 0.5, 1.25, 2.5, 0.01, 1);
        p.field_mut("damage")[0] = 0.25;
        let text = render(&p, &["air", "gas"]);
        let mut lines = text.lines();
        assert_eq!(
            lines.next().unwrap(),
            "x,y,z,vx,vy,vz,mass,density,pressure,internal_energy,smoothing_length,material,damage"
        );
        assert_eq!(
            lines.next().unwrap(),
            "0.1,0.2,0.3,1,-2,0,0.5,1.25,0,2.5,0.01,gas,0.25"
        );
        assert!(lines.next().is_none());
    }
}
