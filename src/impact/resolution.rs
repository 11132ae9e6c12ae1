//! Resolution presets of impact scenarios (`ejecta simulate --resolution coarse|medium|fine`).
//!
//! A preset sets the particle count of every `target` initial condition and scales the gravity
//! softening with the spacing, (N_file/N_preset)^{1/3}, so one scenario file serves the
//! resolution study (validation.md §12: each preset has twice the particles of the previous one).

use crate::sph::gravity::GravityModel;
use crate::sph::scenario::{InitialCondition, Scenario};

/// A named resolution.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Resolution {
    /// 8 000 target particles (spacing ≈ 6.2 m for Dimorphos): the campaign preset.
    Coarse,
    /// 16 000 particles (≈ 4.9 m).
    Medium,
    /// 32 000 particles (≈ 3.9 m).
    Fine,
}

impl Resolution {
    /// Target particle count of the preset.
    pub fn target_particles(self) -> usize {
        match self {
            Resolution::Coarse => 8_000,
            Resolution::Medium => 16_000,
            Resolution::Fine => 32_000,
        }
    }

    /// Name as written on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Resolution::Coarse => "coarse",
            Resolution::Medium => "medium",
            Resolution::Fine => "fine",
        }
    }

    /// Applies the preset to `s`; false when the scenario has no target to resize.
    pub fn apply(self, s: &mut Scenario) -> bool {
        let n = self.target_particles();
        let mut scale = None;
        for ic in &mut s.initial {
            if let InitialCondition::Target(t) = ic {
                scale.get_or_insert((t.target.particle_count as f64 / n as f64).cbrt());
                t.target.particle_count = n;
            }
        }
        if let (Some(f), GravityModel::SelfGravity(g)) = (scale, &mut s.gravity) {
            g.softening_m *= f;
        }
        scale.is_some()
    }
}

impl std::str::FromStr for Resolution {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "coarse" => Ok(Resolution::Coarse),
            "medium" => Ok(Resolution::Medium),
            "fine" => Ok(Resolution::Fine),
            _ => Err(format!(
                "unknown resolution `{s}` (expected coarse, medium or fine)"
            )),
        }
    }
}

impl std::fmt::Display for Resolution {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}
