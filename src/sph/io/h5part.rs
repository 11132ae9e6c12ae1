//! HDF5 snapshots in the H5Part layout (cargo feature `hdf5`; needs the system HDF5 library).
//!
//! Snapshot k is the file `snapshots/NNNNN.h5part` holding one group `/Step#k` with one 1-D
//! dataset per particle field: `x, y, z, vx, vy, vz, mass, density, pressure,
//! internal_energy, smoothing_length` (float64, SI units), `material` (int32, an index into
//! the materials in name order, as in vtu snapshots) and one float64 dataset per model field
//! (`damage`, `distension`, …). The group's attributes are `TimeValue` (simulated time, s: the
//! H5Part name that ParaView and VisIt read) and `MaterialNames` (the names of the material
//! indices). One file per snapshot keeps every write atomic (temporary file + rename) and lets
//! a resumed run simply overwrite the snapshots after its checkpoint.

use std::path::{Path, PathBuf};

use hdf5_metno as hdf5;
use hdf5_metno::types::VarLenUnicode;

use crate::sph::particles::{ModelField, Particles};

/// Names of the float64 datasets every step holds, in writing order (`material` follows).
pub const FLOAT_FIELDS: [&str; 11] = [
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
];

/// Prefix of an H5Part step group.
pub const STEP_PREFIX: &str = "Step#";

/// An H5Part snapshot could not be written or read.
#[derive(Debug, thiserror::Error)]
pub enum H5PartError {
    /// The HDF5 library reported an error.
    #[error("{}: HDF5: {source}", path.display())]
    Hdf5 {
        /// File.
        path: PathBuf,
        /// Library error.
        source: hdf5::Error,
    },
    /// Renaming or syncing the file failed.
    #[error("{}: {source}", path.display())]
    Io {
        /// File.
        path: PathBuf,
        /// OS error.
        source: std::io::Error,
    },
    /// The file is readable HDF5 but not a snapshot of this layout.
    #[error("{}: {message}", path.display())]
    Layout {
        /// File.
        path: PathBuf,
        /// What is missing or inconsistent.
        message: String,
    },
}

/// One step read back from an H5Part file.
#[derive(Clone, Debug, PartialEq)]
pub struct Step {
    /// The N of `/Step#N` (the snapshot index).
    pub index: u64,
    /// `TimeValue`, s.
    pub time_s: f64,
    /// Names of the material indices (`MaterialNames`).
    pub material_names: Vec<String>,
    /// The particles. Sound speeds are not stored and read as zero; model fields come in
    /// name order.
    pub particles: Particles,
}

fn h5(path: &Path) -> impl FnOnce(hdf5::Error) -> H5PartError + '_ {
    move |source| H5PartError::Hdf5 {
        path: path.to_path_buf(),
        source,
    }
}

/// Writes snapshot `index` of `p` at `time_s` to `path`, atomically (a sibling `*.tmp` file
/// is written, flushed and renamed over `path`).
pub fn write(
    path: &Path,
    p: &Particles,
    material_names: &[&str],
    index: u64,
    time_s: f64,
) -> Result<(), H5PartError> {
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".tmp");
    let tmp = PathBuf::from(tmp);
    let result = write_file(&tmp, p, material_names, index, time_s).and_then(|()| {
        let io = |source| H5PartError::Io {
            path: tmp.clone(),
            source,
        };
        std::fs::File::open(&tmp)
            .and_then(|f| f.sync_all())
            .map_err(io)?;
        std::fs::rename(&tmp, path).map_err(io)
    });
    if result.is_err() {
        // Leave nothing half-written behind.
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

fn write_file(
    path: &Path,
    p: &Particles,
    material_names: &[&str],
    index: u64,
    time_s: f64,
) -> Result<(), H5PartError> {
    let e = h5(path);
    let file = hdf5::File::create(path).map_err(h5(path))?;
    let step = file
        .create_group(&format!("{STEP_PREFIX}{index}"))
        .map_err(h5(path))?;
    step.new_attr::<f64>()
        .create("TimeValue")
        .and_then(|a| a.write_scalar(&time_s))
        .map_err(h5(path))?;
    let names = material_names
        .iter()
        .map(|n| {
            n.parse::<VarLenUnicode>()
                .map_err(|err| H5PartError::Layout {
                    path: path.to_path_buf(),
                    message: format!("material name `{n}`: {err}"),
                })
        })
        .collect::<Result<Vec<_>, _>>()?;
    if !names.is_empty() {
        step.new_attr_builder()
            .with_data(names.as_slice())
            .create("MaterialNames")
            .map_err(h5(path))?;
    }
    let float = |name: &str, values: &[f64]| {
        step.new_dataset_builder()
            .with_data(values)
            .create(name)
            .map(|_| ())
    };
    let component = |v: &[[f64; 3]], k: usize| v.iter().map(|x| x[k]).collect::<Vec<f64>>();
    let columns: [Vec<f64>; 6] = [
        component(&p.position_m, 0),
        component(&p.position_m, 1),
        component(&p.position_m, 2),
        component(&p.velocity_ms, 0),
        component(&p.velocity_ms, 1),
        component(&p.velocity_ms, 2),
    ];
    for (name, values) in FLOAT_FIELDS.iter().zip(&columns) {
        float(name, values).map_err(h5(path))?;
    }
    for (name, values) in FLOAT_FIELDS[6..].iter().zip([
        &p.mass_kg,
        &p.density_kgm3,
        &p.pressure_pa,
        &p.internal_energy_jkg,
        &p.smoothing_length_m,
    ]) {
        float(name, values).map_err(h5(path))?;
    }
    let material: Vec<i32> = p.material.iter().map(|&m| i32::from(m)).collect();
    step.new_dataset_builder()
        .with_data(material.as_slice())
        .create("material")
        .map_err(h5(path))?;
    for f in &p.model_fields {
        float(&f.name, &f.values).map_err(h5(path))?;
    }
    file.close().map_err(e)
}

/// Reads every `/Step#N` group of the H5Part file at `path`, in increasing N.
pub fn read(path: &Path) -> Result<Vec<Step>, H5PartError> {
    let layout = |message: String| H5PartError::Layout {
        path: path.to_path_buf(),
        message,
    };
    let file = hdf5::File::open(path).map_err(h5(path))?;
    let mut steps = Vec::new();
    for name in file.member_names().map_err(h5(path))? {
        let Some(index) = name
            .strip_prefix(STEP_PREFIX)
            .and_then(|s| s.parse::<u64>().ok())
        else {
            continue;
        };
        let g = file.group(&name).map_err(h5(path))?;
        let time_s = g
            .attr("TimeValue")
            .and_then(|a| a.read_scalar::<f64>())
            .map_err(h5(path))?;
        let material_names = if g
            .attr_names()
            .map_err(h5(path))?
            .iter()
            .any(|a| a == "MaterialNames")
        {
            g.attr("MaterialNames")
                .and_then(|a| a.read_raw::<VarLenUnicode>())
                .map_err(h5(path))?
                .iter()
                .map(|s| s.as_str().to_string())
                .collect()
        } else {
            Vec::new()
        };
        let floats = |field: &str| -> Result<Vec<f64>, H5PartError> {
            g.dataset(field)
                .and_then(|d| d.read_raw::<f64>())
                .map_err(h5(path))
        };
        let mut cols = Vec::with_capacity(FLOAT_FIELDS.len());
        for field in FLOAT_FIELDS {
            cols.push(floats(field)?);
        }
        let n = cols[0].len();
        if let Some(k) = cols.iter().position(|c| c.len() != n) {
            return Err(layout(format!(
                "{name}/{} has {} values, {name}/x has {n}",
                FLOAT_FIELDS[k],
                cols[k].len()
            )));
        }
        let material = g
            .dataset("material")
            .and_then(|d| d.read_raw::<i32>())
            .map_err(h5(path))?
            .into_iter()
            .map(|m| u16::try_from(m).map_err(|_| layout(format!("{name}/material: index {m}"))))
            .collect::<Result<Vec<u16>, _>>()?;
        if material.len() != n {
            return Err(layout(format!(
                "{name}/material has {} values, {name}/x has {n}",
                material.len()
            )));
        }
        let mut model_fields = Vec::new();
        for field in g.member_names().map_err(h5(path))? {
            if FLOAT_FIELDS.contains(&field.as_str()) || field == "material" {
                continue;
            }
            let values = floats(&field)?;
            if values.len() != n {
                return Err(layout(format!(
                    "{name}/{field} has {} values, {name}/x has {n}",
                    values.len()
                )));
            }
            model_fields.push(ModelField {
                name: field,
                values,
            });
        }
        let vec3 = |a: &[f64], b: &[f64], c: &[f64]| -> Vec<[f64; 3]> {
            (0..n).map(|i| [a[i], b[i], c[i]]).collect()
        };
        let particles = Particles {
            position_m: vec3(&cols[0], &cols[1], &cols[2]),
            velocity_ms: vec3(&cols[3], &cols[4], &cols[5]),
            mass_kg: cols[6].clone(),
            density_kgm3: cols[7].clone(),
            pressure_pa: cols[8].clone(),
            internal_energy_jkg: cols[9].clone(),
            smoothing_length_m: cols[10].clone(),
            material,
            sound_speed_ms: vec![0.0; n],
            model_fields,
        };
        steps.push(Step {
            index,
            time_s,
            material_names,
            particles,
        });
    }
    steps.sort_by_key(|s| s.index);
    Ok(steps)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn snapshot_round_trips_bit_for_bit() {
        let tmp = tempfile::tempdir().unwrap();
        let path = tmp.path().join("00007.h5part");
        let mut p = Particles::default();
        p.push(
            [0.1, -0.2, 1e-300],
            [1.0, -2.0, 3.5],
            0.5,
            1.25,
            2.5,
            0.01,
            1,
        );
        p.push([4.0, 5.0, 6.0], [-0.0, 0.0, 7.0], 0.25, 2.0, 1e6, 0.02, 0);
        p.pressure_pa = vec![101325.0, -3.0];
        p.field_mut("distension")[1] = 1.5;
        p.field_mut("damage")[0] = 0.25;
        write(&path, &p, &["basalt", "gas"], 7, 0.125).unwrap();
        assert!(!tmp.path().join("00007.h5part.tmp").exists());
        let steps = read(&path).unwrap();
        assert_eq!(steps.len(), 1);
        let s = &steps[0];
        assert_eq!((s.index, s.time_s), (7, 0.125));
        assert_eq!(s.material_names, ["basalt", "gas"]);
        // Model fields come back in name order; sound speed is not stored.
        let mut expected = p.clone();
        expected.model_fields.sort_by(|a, b| a.name.cmp(&b.name));
        expected.sound_speed_ms = vec![0.0; 2];
        assert_eq!(s.particles, expected);
        assert_eq!(s.particles.velocity_ms[1][0].to_bits(), (-0.0f64).to_bits());
        // Overwriting (a resumed run) replaces the file.
        p.mass_kg[0] = 9.0;
        write(&path, &p, &["basalt", "gas"], 7, 0.125).unwrap();
        assert_eq!(read(&path).unwrap()[0].particles.mass_kg[0], 9.0);
        // Not HDF5 at all: a typed error naming the file.
        std::fs::write(&path, "not hdf5").unwrap();
        let e = read(&path).unwrap_err().to_string();
        assert!(e.contains("00007.h5part") && e.contains("HDF5"), "{e}");
    }
}
