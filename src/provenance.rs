//! Provenance shared by every output file: tool version, git commit, UTC time, input hashes.

use std::fs;
use std::path::Path;
use std::time::{SystemTime, UNIX_EPOCH};

use anyhow::{Context, Result};
use sha2::{Digest, Sha256};

/// `ejecta` version from Cargo.toml.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");
/// Git commit the binary was built from (`-dirty` when the tree had changes), or `unknown`.
pub const GIT_COMMIT: &str = env!("EJECTA_GIT_COMMIT");

/// Current UTC time as RFC 3339 (`2026-12-13T12:00:00Z`), without a date-time dependency.
pub fn now_utc_rfc3339() -> String {
    let secs = SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| d.as_secs())
        .unwrap_or(0);
    let days = (secs / 86_400) as i64;
    let rem = secs % 86_400;
    let (y, m, d) = civil_from_days(days);
    format!(
        "{y:04}-{m:02}-{d:02}T{:02}:{:02}:{:02}Z",
        rem / 3600,
        (rem % 3600) / 60,
        rem % 60
    )
}

/// Days since 1970-01-01 to a proleptic Gregorian date (H. Hinnant's `civil_from_days`).
fn civil_from_days(z: i64) -> (i64, u32, u32) {
    let z = z + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = (doy - (153 * mp + 2) / 5 + 1) as u32;
    let m = if mp < 10 { mp + 3 } else { mp - 9 } as u32;
    let y = yoe + era * 400 + i64::from(m <= 2);
    (y, m, d)
}

/// SHA-256 of a file's bytes, hex encoded (streamed; the same helper the surrogate files use).
pub fn sha256_file(path: &Path) -> Result<String> {
    Ok(surrogates::sha256_file(path)?)
}

/// SHA-256 of a byte slice, hex encoded.
pub fn sha256_hex(bytes: &[u8]) -> String {
    hex(&Sha256::digest(bytes))
}

/// Lowercase hex of bytes.
pub fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

/// Writes `bytes` to `path` atomically: a temporary file in the same folder, then a rename. On
/// failure the temporary file is removed.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    if let Some(dir) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
        fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    }
    crate::sph::io::write_atomic(path, bytes)
        .with_context(|| format!("cannot write {}", path.display()))
}

/// Refuses an output path that is one of the inputs (or an existing directory), so a command never
/// overwrites what it reads.
pub fn ensure_distinct(output: &Path, inputs: &[&Path]) -> Result<()> {
    if output.is_dir() {
        anyhow::bail!("output {} is an existing directory", output.display());
    }
    let canon = |p: &Path| fs::canonicalize(p).ok();
    if let Some(out) = canon(output) {
        for input in inputs {
            if canon(input).as_ref() == Some(&out) {
                anyhow::bail!(
                    "output {} is also an input ({}); choose another output path",
                    output.display(),
                    input.display()
                );
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn civil_dates() {
        assert_eq!(civil_from_days(0), (1970, 1, 1));
        // 2022-09-26, the DART impact date: 19261 days after the epoch.
        assert_eq!(civil_from_days(19_261), (2022, 9, 26));
        assert_eq!(civil_from_days(11_016), (2000, 2, 29));
    }

    #[test]
    fn outputs_must_differ_from_inputs() {
        let dir = std::env::temp_dir().join(format!("ejecta-prov-{}", std::process::id()));
        fs::create_dir_all(&dir).unwrap();
        let a = dir.join("a.csv");
        fs::write(&a, "x").unwrap();
        assert!(ensure_distinct(&a, &[&a]).is_err());
        assert!(ensure_distinct(&dir.join("./a.csv"), &[&a]).is_err());
        assert!(ensure_distinct(&dir.join("b.csv"), &[&a]).is_ok());
        assert!(ensure_distinct(&dir, &[&a]).is_err());
        // A failed write leaves no temporary file behind.
        fs::create_dir_all(dir.join("blocked")).unwrap();
        assert!(write_atomic(&dir.join("blocked"), b"x").is_err());
        assert!(!dir.join("blocked.tmp").exists());
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn sha_of_abc() {
        assert_eq!(
            sha256_hex(b"abc"),
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
        );
    }
}
