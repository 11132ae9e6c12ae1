//! Files a run writes: snapshots (`vtu`, `csv`), checkpoints, and the atomic-write helper.

pub mod checkpoint;
pub mod csv;
pub mod vtu;

use std::io::Write;
use std::path::Path;

/// Writes `bytes` to `path` atomically: a sibling `*.tmp` file is written, flushed to disk and
/// renamed over the target, so readers never see a half-written file.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".tmp");
    let tmp = std::path::PathBuf::from(tmp);
    {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
    }
    std::fs::rename(&tmp, path)
}

/// Names of the material indices, for writers.
pub fn material_names(materials: &[crate::sph::material_table::SphMaterial]) -> Vec<&str> {
    materials.iter().map(|m| m.name.as_str()).collect()
}
