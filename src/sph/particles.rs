//! Particle state as a structure of arrays.
//!
//! The hydrodynamic fields are always present. Models that need more per-particle state (damage,
//! distension, stress, …) register named [`ModelField`]s, which are carried through snapshots and
//! checkpoints without the core having to know what they mean.

use rayon::prelude::*;

use super::strength::tensor;

/// Model-field names of the six independent components of the deviatoric stress S (Pa), in
/// the order xx, yy, zz, xy, xz, yz. S is symmetric; the stored trace is the integrated one.
pub const STRESS_FIELDS: [&str; 6] = [
    "stress_xx",
    "stress_yy",
    "stress_zz",
    "stress_xy",
    "stress_xz",
    "stress_yz",
];

/// Model-field name of the P-α distension α = ρ_s/ρ ≥ 1 (physics.md §4).
pub const DISTENSION_FIELD: &str = "distension";

/// Model-field name of the removal flag: 1 for a particle taken out of the SPH (escaped ejecta
/// far from the body), which then moves as a point mass in the body's field; 0 otherwise.
pub const REMOVED_FIELD: &str = "removed";

/// Model-field name of the energy budget's viscous heating (J/kg): the internal energy the
/// artificial viscosity has deposited in a particle since the field was added (at t = 0 by
/// `[output] viscous_heating = true`), integrated with the same step as u. Σ m·q is the kinetic
/// energy the viscosity has turned into heat.
pub const VISCOUS_HEATING_FIELD: &str = "viscous_heating";

/// (row, column) of each [`STRESS_FIELDS`] entry.
const STRESS_COMPONENTS: [(usize, usize); 6] = [(0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2)];

/// A named per-particle scalar owned by a physics model (written as an extra snapshot column).
#[derive(Clone, Debug, PartialEq)]
pub struct ModelField {
    /// Column name in snapshots (`damage`, `distension`, …).
    pub name: String,
    /// One value per particle.
    pub values: Vec<f64>,
}

/// Particle state. Every vector has one entry per particle; positions and velocities are
/// always 3-vectors (unused components stay zero in 1D/2D runs).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Particles {
    /// Position, m.
    pub position_m: Vec<[f64; 3]>,
    /// Velocity, m/s.
    pub velocity_ms: Vec<[f64; 3]>,
    /// Mass, kg.
    pub mass_kg: Vec<f64>,
    /// Density, kg/m³.
    pub density_kgm3: Vec<f64>,
    /// Specific internal energy, J/kg.
    pub internal_energy_jkg: Vec<f64>,
    /// Smoothing length h (support 2h), m.
    pub smoothing_length_m: Vec<f64>,
    /// Index into the run's material table.
    pub material: Vec<u16>,
    /// Pressure from the EOS at the last derivative evaluation, Pa (diagnostic, not state).
    pub pressure_pa: Vec<f64>,
    /// Sound speed from the EOS at the last derivative evaluation, m/s (diagnostic, not state).
    pub sound_speed_ms: Vec<f64>,
    /// Extra per-particle fields of optional models.
    pub model_fields: Vec<ModelField>,
}

impl Particles {
    /// Number of particles.
    pub fn len(&self) -> usize {
        self.mass_kg.len()
    }

    /// True when there are no particles.
    pub fn is_empty(&self) -> bool {
        self.mass_kg.is_empty()
    }

    /// Appends one particle with zero pressure/sound speed and zero model fields.
    #[allow(clippy::too_many_arguments)]
    pub fn push(
        &mut self,
        position_m: [f64; 3],
        velocity_ms: [f64; 3],
        mass_kg: f64,
        density_kgm3: f64,
        internal_energy_jkg: f64,
        smoothing_length_m: f64,
        material: u16,
    ) {
        self.position_m.push(position_m);
        self.velocity_ms.push(velocity_ms);
        self.mass_kg.push(mass_kg);
        self.density_kgm3.push(density_kgm3);
        self.internal_energy_jkg.push(internal_energy_jkg);
        self.smoothing_length_m.push(smoothing_length_m);
        self.material.push(material);
        self.pressure_pa.push(0.0);
        self.sound_speed_ms.push(0.0);
        for f in &mut self.model_fields {
            f.values.push(0.0);
        }
    }

    /// Appends all particles of `other` (model fields are matched by name; missing ones are zero).
    pub fn extend(&mut self, other: &Particles) {
        let n_before = self.len();
        self.position_m.extend_from_slice(&other.position_m);
        self.velocity_ms.extend_from_slice(&other.velocity_ms);
        self.mass_kg.extend_from_slice(&other.mass_kg);
        self.density_kgm3.extend_from_slice(&other.density_kgm3);
        self.internal_energy_jkg
            .extend_from_slice(&other.internal_energy_jkg);
        self.smoothing_length_m
            .extend_from_slice(&other.smoothing_length_m);
        self.material.extend_from_slice(&other.material);
        self.pressure_pa.extend_from_slice(&other.pressure_pa);
        self.sound_speed_ms.extend_from_slice(&other.sound_speed_ms);
        for f in &other.model_fields {
            let dst = self.field_mut_or_insert(&f.name, n_before);
            dst.truncate(n_before);
            dst.extend_from_slice(&f.values);
        }
        let n = self.len();
        for f in &mut self.model_fields {
            f.values.resize(n, 0.0);
        }
    }

    /// The values of model field `name`, if registered.
    pub fn field(&self, name: &str) -> Option<&[f64]> {
        field_in(&self.model_fields, name)
    }

    /// Registers (zero-filled) or returns model field `name`, sized to `len` entries.
    fn field_mut_or_insert(&mut self, name: &str, len: usize) -> &mut Vec<f64> {
        let idx = match self.model_fields.iter().position(|f| f.name == name) {
            Some(i) => i,
            None => {
                self.model_fields.push(ModelField {
                    name: name.to_string(),
                    values: vec![0.0; len],
                });
                self.model_fields.len() - 1
            }
        };
        &mut self.model_fields[idx].values
    }

    /// The deviatoric stress S (Pa) per particle from the [`STRESS_FIELDS`] model fields
    /// (zero where they are not registered).
    pub fn deviatoric_stress(&self) -> Vec<[[f64; 3]; 3]> {
        let cols: Vec<Option<&[f64]>> = STRESS_FIELDS.iter().map(|n| self.field(n)).collect();
        let get = |c: usize, i: usize| cols[c].map_or(0.0, |v| v[i]);
        (0..self.len())
            .into_par_iter()
            // STRESS_FIELDS are in the component order of `tensor::Sym3`.
            .map(|i| tensor::from_sym(&std::array::from_fn(|c| get(c, i))))
            .collect()
    }

    /// Stores the symmetric deviatoric stress `s` (Pa) in the [`STRESS_FIELDS`] model fields,
    /// registering them if needed (so snapshots and checkpoints carry S).
    pub fn set_deviatoric_stress(&mut self, s: &[[[f64; 3]; 3]]) {
        for (c, name) in STRESS_FIELDS.iter().enumerate() {
            let (a, b) = STRESS_COMPONENTS[c];
            let dst = self.field_mut(name);
            dst.par_iter_mut().zip(s).for_each(|(d, t)| *d = t[a][b]);
        }
    }

    /// A 3-vector per particle from the model fields `names` (x, y, z components), if all three
    /// are registered.
    pub fn vector_field(&self, names: &[&str; 3]) -> Option<Vec<[f64; 3]>> {
        let [x, y, z] = names.map(|n| self.field(n));
        let (x, y, z) = (x?, y?, z?);
        Some((0..self.len()).map(|i| [x[i], y[i], z[i]]).collect())
    }

    /// Stores one 3-vector per particle in the model fields `names`, registering them if needed.
    pub fn set_vector_field(&mut self, names: &[&str; 3], values: &[[f64; 3]]) {
        for (k, name) in names.iter().enumerate() {
            let v: Vec<f64> = values.iter().map(|a| a[k]).collect();
            *self.field_mut(name) = v;
        }
    }

    /// Per-particle removal flags from [`REMOVED_FIELD`] (empty when the field is absent).
    pub fn removed_mask(&self) -> Vec<bool> {
        self.field(REMOVED_FIELD)
            .map(|v| v.iter().map(|&r| r != 0.0).collect())
            .unwrap_or_default()
    }

    /// Registers model field `name` (zero-filled) if absent and returns its values.
    pub fn field_mut(&mut self, name: &str) -> &mut Vec<f64> {
        let n = self.len();
        self.field_mut_or_insert(name, n)
    }
}

/// The values of field `name` among `fields`: [`Particles::field`] for a caller that holds
/// another column of the same particles mutably.
pub fn field_in<'a>(fields: &'a [ModelField], name: &str) -> Option<&'a [f64]> {
    fields
        .iter()
        .find(|f| f.name == name)
        .map(|f| f.values.as_slice())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn extend_matches_model_fields_by_name() {
        let mut a = Particles::default();
        a.push([0.0; 3], [0.0; 3], 1.0, 1.0, 1.0, 0.1, 0);
        a.field_mut("damage")[0] = 0.5;
        let mut b = Particles::default();
        b.push([1.0; 3], [0.0; 3], 2.0, 1.0, 1.0, 0.1, 1);
        b.push([2.0; 3], [0.0; 3], 2.0, 1.0, 1.0, 0.1, 1);
        b.field_mut("distension").fill(1.5);
        a.extend(&b);
        assert_eq!(a.len(), 3);
        assert_eq!(a.field("damage"), Some(&[0.5, 0.0, 0.0][..]));
        assert_eq!(a.field("distension"), Some(&[0.0, 1.5, 1.5][..]));
        assert_eq!(a.material, vec![0, 1, 1]);
    }
}
