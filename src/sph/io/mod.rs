//! Files a run writes: snapshots (`vtu`, `csv`, and `h5part` with the `hdf5` feature),
//! checkpoints, the output folder's bookkeeping, the atomic-write helper, and the progress
//! report on stderr.

pub mod checkpoint;
pub mod csv;
#[cfg(feature = "hdf5")]
pub mod h5part;
pub mod out_dir;
pub mod progress;
pub mod vtu;

use std::io::Write;
use std::path::Path;

/// Writes `bytes` to `path` atomically: a sibling `*.tmp` file is written, flushed to disk and
/// renamed over the target, so readers never see a half-written file; on failure the temporary
/// file is removed.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".tmp");
    let tmp = std::path::PathBuf::from(tmp);
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        drop(f);
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        // Leave nothing half-written behind.
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// Writes snapshot `index` of `particles` at `time_s` to `path` in `format`, atomically.
/// `material_names[k]` names material index k.
pub fn write_snapshot(
    path: &Path,
    format: crate::sph::scenario::SnapshotFormat,
    particles: &crate::sph::particles::Particles,
    material_names: &[&str],
    index: u64,
    time_s: f64,
) -> std::io::Result<()> {
    use crate::sph::scenario::SnapshotFormat;
    let text = match format {
        SnapshotFormat::Csv => csv::render(particles, material_names),
        SnapshotFormat::Vtu => vtu::render(particles, time_s),
        #[cfg(feature = "hdf5")]
        SnapshotFormat::Hdf5 => {
            return h5part::write(path, particles, material_names, index, time_s)
                .map_err(std::io::Error::other);
        }
        #[cfg(not(feature = "hdf5"))]
        SnapshotFormat::Hdf5 => {
            // Scenario validation and `--format` parsing refuse it first; this is the
            // library-level guard for callers that build `RunOptions` themselves.
            return Err(std::io::Error::other(format!(
                "snapshot {index}: {}",
                crate::sph::scenario::HDF5_UNAVAILABLE
            )));
        }
    };
    write_atomic(path, text.as_bytes())
}

/// Names of the material indices, for writers.
pub fn material_names(materials: &[crate::sph::material_table::SphMaterial]) -> Vec<&str> {
    materials.iter().map(|m| m.name.as_str()).collect()
}

/// Appends `v` in the shortest text that parses back to the same bits: plain decimal for
/// moderate magnitudes, scientific notation otherwise (Rust's `{}` would spell out 1e-300 with
/// 300 zeros).
pub fn push_number(s: &mut String, v: f64) {
    use std::fmt::Write as _;
    let a = v.abs();
    // Writing into a String cannot fail.
    let _ = if a == 0.0 || (1e-5..1e16).contains(&a) || !v.is_finite() {
        write!(s, "{v}")
    } else {
        write!(s, "{v:e}")
    };
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_round_trip_and_stay_short() {
        for v in [
            0.0,
            -0.0,
            1.0,
            0.1,
            -2.5e-17,
            1e-300,
            6.02e23,
            123456.789,
            f64::MIN_POSITIVE,
        ] {
            let mut s = String::new();
            push_number(&mut s, v);
            assert!(s.len() <= 24, "{s}");
            assert_eq!(s.parse::<f64>().unwrap().to_bits(), v.to_bits(), "{s}");
        }
    }
}
