//! Checkpoints: the complete solver state in a small versioned binary format.
//!
//! Layout (little-endian): magic `EJCKPT\0\0`, format version `u32`, payload length `u64`,
//! payload, SHA-256 of the payload (32 bytes). The payload holds the scenario's SHA-256 (a
//! checkpoint only resumes the scenario that wrote it), step, time, output counter, h bounds,
//! the conservation diagnostics of the run's initial state (so that a resumed run reports the
//! true start, not the checkpoint's), every particle field and the derivatives at the stored
//! state, so that resuming repeats the uninterrupted run bit for bit. Files are `DIR/checkpoints/NNNNNNNNNN.ckpt`, written atomically.

use std::path::{Path, PathBuf};

use sha2::{Digest, Sha256};

use crate::sph::conservation::Conserved;
use crate::sph::derivatives::Derivatives;
use crate::sph::particles::{ModelField, Particles};

/// File magic.
pub const MAGIC: &[u8; 8] = b"EJCKPT\0\0";
/// Current format version; readers reject any other. Version 2 added the stress rate,
/// version 3 the initial conservation diagnostics, version 4 the viscous heating rate.
pub const VERSION: u32 = 4;

/// Everything a run needs to continue.
#[derive(Clone, Debug, PartialEq)]
pub struct Checkpoint {
    /// SHA-256 of the scenario file that started the run.
    pub scenario_sha256: [u8; 32],
    /// Completed steps.
    pub step: u64,
    /// Simulated time, s.
    pub time_s: f64,
    /// Index of the next snapshot to write.
    pub next_output: u64,
    /// Lower bound on h, m (fixed at the start of the run).
    pub h_min_m: f64,
    /// Upper bound on h, m.
    pub h_max_m: f64,
    /// Conservation diagnostics of the run's state at t = 0.
    pub initial: Conserved,
    /// Particle state.
    pub particles: Particles,
    /// Derivatives at the stored state.
    pub derivatives: Derivatives,
}

/// Why a checkpoint file was rejected.
#[derive(Debug, thiserror::Error)]
pub enum CheckpointError {
    /// Read failure.
    #[error("{0}")]
    Io(#[from] std::io::Error),
    /// Not a checkpoint file.
    #[error("not an ejecta checkpoint (bad magic)")]
    BadMagic,
    /// Written by another format version.
    #[error("checkpoint format version {found}, this build reads version {VERSION}")]
    Version {
        /// Version in the file.
        found: u32,
    },
    /// Truncated, or the checksum does not match.
    #[error("checkpoint is corrupt: {0}")]
    Corrupt(&'static str),
}

struct Writer(Vec<u8>);

impl Writer {
    fn u64(&mut self, v: u64) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn f64(&mut self, v: f64) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn f64s(&mut self, v: &[f64]) {
        for &x in v {
            self.f64(x);
        }
    }
    fn vec3s(&mut self, v: &[[f64; 3]]) {
        for x in v {
            self.f64s(x);
        }
    }
}

struct Reader<'a>(&'a [u8]);

impl Reader<'_> {
    fn take(&mut self, n: usize) -> Result<&[u8], CheckpointError> {
        if self.0.len() < n {
            return Err(CheckpointError::Corrupt("truncated payload"));
        }
        let (a, b) = self.0.split_at(n);
        self.0 = b;
        Ok(a)
    }
    fn u64(&mut self) -> Result<u64, CheckpointError> {
        let b = self.take(8)?;
        Ok(u64::from_le_bytes(
            b.try_into().map_err(|_| CheckpointError::Corrupt("u64"))?,
        ))
    }
    fn len(&mut self) -> Result<usize, CheckpointError> {
        let v = self.u64()?;
        // A length can never exceed the bytes left; this also guards huge allocations.
        if v > self.0.len() as u64 {
            return Err(CheckpointError::Corrupt("length exceeds payload"));
        }
        Ok(v as usize)
    }
    fn f64(&mut self) -> Result<f64, CheckpointError> {
        Ok(f64::from_bits(self.u64()?))
    }
    fn f64s(&mut self, n: usize) -> Result<Vec<f64>, CheckpointError> {
        (0..n).map(|_| self.f64()).collect()
    }
    fn vec3s(&mut self, n: usize) -> Result<Vec<[f64; 3]>, CheckpointError> {
        (0..n)
            .map(|_| Ok([self.f64()?, self.f64()?, self.f64()?]))
            .collect()
    }
}

/// Serialises a checkpoint (header, payload, checksum).
pub fn encode(c: &Checkpoint) -> Vec<u8> {
    let p = &c.particles;
    let d = &c.derivatives;
    let n = p.len();
    let mut w = Writer(Vec::with_capacity(n * 8 * 30 + 1024));
    w.0.extend_from_slice(&c.scenario_sha256);
    w.u64(c.step);
    w.f64(c.time_s);
    w.u64(c.next_output);
    w.f64(c.h_min_m);
    w.f64(c.h_max_m);
    let i = &c.initial;
    w.f64(i.mass_kg);
    w.f64s(&i.momentum_kgms);
    w.f64s(&i.angular_momentum_kgm2s);
    w.f64(i.kinetic_energy_j);
    w.f64(i.internal_energy_j);
    w.f64(i.gravitational_energy_j);
    w.f64(i.total_energy_j);
    w.f64(i.momentum_scale_kgms);
    w.u64(n as u64);
    w.vec3s(&p.position_m);
    w.vec3s(&p.velocity_ms);
    w.f64s(&p.mass_kg);
    w.f64s(&p.density_kgm3);
    w.f64s(&p.internal_energy_jkg);
    w.f64s(&p.smoothing_length_m);
    for &m in &p.material {
        w.0.extend_from_slice(&m.to_le_bytes());
    }
    w.f64s(&p.pressure_pa);
    w.f64s(&p.sound_speed_ms);
    w.u64(p.model_fields.len() as u64);
    for f in &p.model_fields {
        w.u64(f.name.len() as u64);
        w.0.extend_from_slice(f.name.as_bytes());
        w.f64s(&f.values);
    }
    w.vec3s(&d.acceleration_ms2);
    w.f64s(&d.density_rate);
    w.f64s(&d.energy_rate);
    w.f64s(&d.viscous_heating_rate);
    w.f64s(&d.max_mu_ms);
    w.f64s(&d.density_kgm3);
    w.f64s(&d.pressure_pa);
    w.f64s(&d.sound_speed_ms);
    w.u64(d.pair_count as u64);
    w.u64(d.stress_rate.len() as u64);
    for t in &d.stress_rate {
        for row in t {
            w.f64s(row);
        }
    }
    let payload = w.0;
    let mut out = Vec::with_capacity(payload.len() + 52);
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&VERSION.to_le_bytes());
    out.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    out.extend_from_slice(&payload);
    out.extend_from_slice(&Sha256::digest(&payload));
    out
}

/// Parses and verifies a checkpoint.
pub fn decode(bytes: &[u8]) -> Result<Checkpoint, CheckpointError> {
    if bytes.len() < 20 || &bytes[..8] != MAGIC {
        return Err(CheckpointError::BadMagic);
    }
    let version = u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]);
    if version != VERSION {
        return Err(CheckpointError::Version { found: version });
    }
    let mut len8 = [0u8; 8];
    len8.copy_from_slice(&bytes[12..20]);
    let len = u64::from_le_bytes(len8);
    if bytes.len() as u64 != 20 + len + 32 {
        return Err(CheckpointError::Corrupt(
            "file length does not match header",
        ));
    }
    let payload = &bytes[20..20 + len as usize];
    if Sha256::digest(payload).as_slice() != &bytes[20 + len as usize..] {
        return Err(CheckpointError::Corrupt("SHA-256 mismatch"));
    }
    let mut r = Reader(payload);
    let mut scenario_sha256 = [0u8; 32];
    scenario_sha256.copy_from_slice(r.take(32)?);
    let step = r.u64()?;
    let time_s = r.f64()?;
    let next_output = r.u64()?;
    let h_min_m = r.f64()?;
    let h_max_m = r.f64()?;
    // A struct literal (no `..Default`), so a new diagnostic cannot be forgotten here.
    let initial = Conserved {
        mass_kg: r.f64()?,
        momentum_kgms: [r.f64()?, r.f64()?, r.f64()?],
        angular_momentum_kgm2s: [r.f64()?, r.f64()?, r.f64()?],
        kinetic_energy_j: r.f64()?,
        internal_energy_j: r.f64()?,
        gravitational_energy_j: r.f64()?,
        total_energy_j: r.f64()?,
        momentum_scale_kgms: r.f64()?,
    };
    let n = r.len()?;
    let position_m = r.vec3s(n)?;
    let velocity_ms = r.vec3s(n)?;
    let mass_kg = r.f64s(n)?;
    let density_kgm3 = r.f64s(n)?;
    let internal_energy_jkg = r.f64s(n)?;
    let smoothing_length_m = r.f64s(n)?;
    let material = (0..n)
        .map(|_| {
            let b = r.take(2)?;
            Ok(u16::from_le_bytes([b[0], b[1]]))
        })
        .collect::<Result<Vec<u16>, CheckpointError>>()?;
    let pressure_pa = r.f64s(n)?;
    let sound_speed_ms = r.f64s(n)?;
    let nf = r.len()?;
    let mut model_fields = Vec::with_capacity(nf);
    for _ in 0..nf {
        let l = r.len()?;
        let name = String::from_utf8(r.take(l)?.to_vec())
            .map_err(|_| CheckpointError::Corrupt("field name is not UTF-8"))?;
        let values = r.f64s(n)?;
        model_fields.push(ModelField { name, values });
    }
    let mut derivatives = Derivatives {
        acceleration_ms2: r.vec3s(n)?,
        density_rate: r.f64s(n)?,
        energy_rate: r.f64s(n)?,
        viscous_heating_rate: r.f64s(n)?,
        max_mu_ms: r.f64s(n)?,
        density_kgm3: r.f64s(n)?,
        pressure_pa: r.f64s(n)?,
        sound_speed_ms: r.f64s(n)?,
        pair_count: r.u64()? as usize,
        stress_rate: Vec::new(),
    };
    let ns = r.len()?;
    if ns != 0 && ns != n {
        return Err(CheckpointError::Corrupt(
            "stress-rate count differs from particle count",
        ));
    }
    derivatives.stress_rate = (0..ns)
        .map(|_| {
            let v = r.f64s(9)?;
            Ok(std::array::from_fn(|a| {
                std::array::from_fn(|b| v[3 * a + b])
            }))
        })
        .collect::<Result<Vec<_>, CheckpointError>>()?;
    if !r.0.is_empty() {
        return Err(CheckpointError::Corrupt("trailing bytes in payload"));
    }
    Ok(Checkpoint {
        scenario_sha256,
        step,
        time_s,
        next_output,
        h_min_m,
        h_max_m,
        initial,
        particles: Particles {
            position_m,
            velocity_ms,
            mass_kg,
            density_kgm3,
            internal_energy_jkg,
            smoothing_length_m,
            material,
            pressure_pa,
            sound_speed_ms,
            model_fields,
        },
        derivatives,
    })
}

/// Path of the checkpoint of `step` in `dir`.
pub fn path_for(dir: &Path, step: u64) -> PathBuf {
    dir.join(format!("{step:010}.ckpt"))
}

/// Checkpoint files in `dir`, newest (highest step) first.
pub fn list(dir: &Path) -> std::io::Result<Vec<PathBuf>> {
    let mut found: Vec<(u64, PathBuf)> = Vec::new();
    match std::fs::read_dir(dir) {
        Ok(entries) => {
            for e in entries {
                let path = e?.path();
                let step = path
                    .file_name()
                    .and_then(|n| n.to_str())
                    .and_then(|n| n.strip_suffix(".ckpt"))
                    .and_then(|s| s.parse::<u64>().ok());
                if let Some(step) = step {
                    found.push((step, path));
                }
            }
        }
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
        Err(e) => return Err(e),
    }
    found.sort_by_key(|f| std::cmp::Reverse(f.0));
    Ok(found.into_iter().map(|(_, p)| p).collect())
}

/// Writes `c` atomically into `dir` and deletes all but the newest `keep` checkpoints.
pub fn write(dir: &Path, c: &Checkpoint, keep: usize) -> std::io::Result<PathBuf> {
    std::fs::create_dir_all(dir)?;
    let path = path_for(dir, c.step);
    super::write_atomic(&path, &encode(c))?;
    for old in list(dir)?.into_iter().skip(keep.max(1)) {
        std::fs::remove_file(old)?;
    }
    Ok(path)
}

/// The newest checkpoint in `dir` that passes all checks, plus the rejected newer files and
/// why they were rejected.
pub type Latest = (
    Option<(PathBuf, Checkpoint)>,
    Vec<(PathBuf, CheckpointError)>,
);

/// Finds the newest valid checkpoint in `dir` (see [`Latest`]).
pub fn load_latest(dir: &Path) -> std::io::Result<Latest> {
    let mut rejected = Vec::new();
    for path in list(dir)? {
        match std::fs::read(&path)
            .map_err(CheckpointError::from)
            .and_then(|b| decode(&b))
        {
            Ok(c) => return Ok((Some((path, c)), rejected)),
            Err(e) => rejected.push((path, e)),
        }
    }
    Ok((None, rejected))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> Checkpoint {
        let mut p = Particles::default();
        p.push([0.1, 0.2, 0.3], [1.0, 2.0, 3.0], 0.5, 1.5, 2.5, 0.05, 3);
        p.push(
            [-0.1, 0.0, 1e-300],
            [0.0, -0.0, 7.0],
            0.5,
            1.5,
            2.5,
            0.05,
            0,
        );
        p.field_mut("damage")[1] = 0.75;
        Checkpoint {
            scenario_sha256: [7; 32],
            step: 42,
            time_s: 0.125,
            next_output: 3,
            h_min_m: 0.001,
            h_max_m: 1.0,
            initial: Conserved {
                mass_kg: 1.0,
                momentum_kgms: [0.5, -0.0, 1e-300],
                angular_momentum_kgm2s: [1.0, 2.0, 3.0],
                kinetic_energy_j: 4.0,
                internal_energy_j: 5.0,
                gravitational_energy_j: -6.0,
                total_energy_j: 3.0,
                momentum_scale_kgms: 7.0,
            },
            particles: p,
            derivatives: Derivatives {
                acceleration_ms2: vec![[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]],
                density_rate: vec![0.1, 0.2],
                energy_rate: vec![-0.1, f64::MIN_POSITIVE],
                viscous_heating_rate: vec![0.0, 2.5e-3],
                max_mu_ms: vec![0.0, 3.0],
                density_kgm3: vec![1.5, 1.5],
                pressure_pa: vec![1.0, 1.0],
                sound_speed_ms: vec![1.2, 1.2],
                pair_count: 2,
                stress_rate: vec![[[1.0, -2.0, 3.5], [0.0, 1e-300, 2.0], [-0.0, 4.0, 5.0]]; 2],
            },
        }
    }

    #[test]
    fn round_trip_is_exact_and_corruption_is_detected() {
        let c = sample();
        let bytes = encode(&c);
        let back = decode(&bytes).unwrap();
        assert_eq!(back, c);
        assert_eq!(
            back.particles.velocity_ms[1][1].to_bits(),
            (-0.0f64).to_bits()
        );

        let mut flipped = bytes.clone();
        flipped[100] ^= 1;
        assert!(matches!(decode(&flipped), Err(CheckpointError::Corrupt(_))));
        assert!(matches!(
            decode(&bytes[..bytes.len() - 1]),
            Err(CheckpointError::Corrupt(_))
        ));
        let mut v2 = bytes.clone();
        v2[8] = 2;
        assert!(matches!(
            decode(&v2),
            Err(CheckpointError::Version { found: 2 })
        ));
        assert!(matches!(
            decode(b"hello world, not a checkpoint"),
            Err(CheckpointError::BadMagic)
        ));
    }

    #[test]
    fn latest_valid_is_found_and_old_ones_pruned() {
        let dir = tempfile::tempdir().unwrap();
        let mut c = sample();
        for step in [10, 20, 30] {
            c.step = step;
            write(dir.path(), &c, 2).unwrap();
        }
        let files = list(dir.path()).unwrap();
        assert_eq!(
            files,
            vec![path_for(dir.path(), 30), path_for(dir.path(), 20)]
        );
        // Damage the newest: the loader falls back to step 20 and says why.
        std::fs::write(path_for(dir.path(), 30), b"EJCKPT\0\0garbage-garbage").unwrap();
        let (found, rejected) = load_latest(dir.path()).unwrap();
        let (path, ck) = found.unwrap();
        assert_eq!(path, path_for(dir.path(), 20));
        assert_eq!(ck.step, 20);
        assert_eq!(rejected.len(), 1);
    }
}
