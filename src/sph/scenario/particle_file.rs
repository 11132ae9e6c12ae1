//! `type = "file"`: particles read from a csv file with the header
//! `x,y,z,vx,vy,vz,mass,density,internal_energy` (any column order, SI units).

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::ScenarioError;
use crate::sph::particles::Particles;

/// `[[initial]] type = "file"`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FileSpec {
    /// Material name given to every particle of the file.
    pub material: String,
    /// csv path, relative to the scenario file's folder unless absolute.
    pub path: PathBuf,
}

/// Column names a particle file must have.
pub const COLUMNS: [&str; 9] = [
    "x",
    "y",
    "z",
    "vx",
    "vy",
    "vz",
    "mass",
    "density",
    "internal_energy",
];

/// Reads a particle file; h starts at `h_factor (m/ρ)^{1/d}`, coordinates beyond `dim` are
/// zeroed, and errors name the row and column.
pub fn read_particle_file(
    path: &Path,
    dim: usize,
    h_factor: f64,
    material: u16,
) -> Result<Particles, ScenarioError> {
    read(path, dim, h_factor, material)
}

fn read(path: &Path, dim: usize, h_factor: f64, material: u16) -> Result<Particles, ScenarioError> {
    let err = |row: usize, column: &str, message: String| ScenarioError::ParticleFile {
        path: path.to_path_buf(),
        row,
        column: column.to_string(),
        message,
    };
    let mut reader = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .from_path(path)
        .map_err(|e| err(0, "", e.to_string()))?;
    let header = reader
        .headers()
        .map_err(|e| err(0, "", e.to_string()))?
        .clone();
    let mut col = [usize::MAX; 9];
    for (k, name) in header.iter().enumerate() {
        match COLUMNS.iter().position(|c| *c == name) {
            Some(c) if col[c] == usize::MAX => col[c] = k,
            Some(_) => return Err(err(0, name, "column appears twice".into())),
            None => {
                return Err(err(
                    0,
                    name,
                    format!("unknown column (expected {})", COLUMNS.join(",")),
                ));
            }
        }
    }
    if let Some(c) = col.iter().position(|&k| k == usize::MAX) {
        return Err(err(0, COLUMNS[c], "missing column".into()));
    }
    let mut p = Particles::default();
    for (r, record) in reader.records().enumerate() {
        let row = r + 1;
        let record = record.map_err(|e| err(row, "", e.to_string()))?;
        let mut v = [0.0f64; 9];
        for (c, value) in v.iter_mut().enumerate() {
            let text = record.get(col[c]).unwrap_or("");
            *value = text
                .parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .ok_or_else(|| err(row, COLUMNS[c], format!("`{text}` is not a finite number")))?;
        }
        if v[6] <= 0.0 {
            return Err(err(row, "mass", format!("{} must be > 0", v[6])));
        }
        if v[7] <= 0.0 {
            return Err(err(row, "density", format!("{} must be > 0", v[7])));
        }
        if v[8] < 0.0 {
            return Err(err(row, "internal_energy", format!("{} must be ≥ 0", v[8])));
        }
        let mut x = [v[0], v[1], v[2]];
        let mut vel = [v[3], v[4], v[5]];
        for a in dim..3 {
            x[a] = 0.0;
            vel[a] = 0.0;
        }
        let h = h_factor * (v[6] / v[7]).powf(1.0 / dim as f64);
        p.push(x, vel, v[6], v[7], v[8], h, material);
    }
    Ok(p)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_and_reports_bad_cells() {
        let dir = tempfile::tempdir().unwrap();
        let f = dir.path().join("p.csv");
        std::fs::write(
            &f,
            "mass,x,y,z,vx,vy,vz,density,internal_energy\n1,0,0,0,1,0,0,2,3\n1,1,0,0,0,0,0,2,3\n",
        )
        .unwrap();
        let p = read_particle_file(&f, 3, 1.2, 0).unwrap();
        assert_eq!(p.len(), 2);
        assert_eq!(p.velocity_ms[0], [1.0, 0.0, 0.0]);
        assert!((p.smoothing_length_m[0] - 1.2 * 0.5f64.cbrt()).abs() < 1e-15);

        std::fs::write(
            &f,
            "x,y,z,vx,vy,vz,mass,density,internal_energy\n0,0,0,0,0,0,1,2,3\n0,0,0,0,0,0,1,abc,3\n",
        )
        .unwrap();
        let e = read_particle_file(&f, 3, 1.2, 0).unwrap_err().to_string();
        assert!(
            e.contains("row 2") && e.contains("`density`") && e.contains("abc"),
            "{e}"
        );

        std::fs::write(&f, "x,y,z,vx,vy,vz,mass,density\n").unwrap();
        let e = read_particle_file(&f, 3, 1.2, 0).unwrap_err().to_string();
        assert!(
            e.contains("internal_energy") && e.contains("missing"),
            "{e}"
        );
    }
}
