//! Reader for particle snapshots in the csv schema of `docs/diagnostics.md`, so snapshots of
//! our runs (`crate::sph::io::csv`) and of other codes can be analysed alike.
//!
//! Required columns (any order, any extra columns ignored): `x,y,z` (m), `vx,vy,vz` (m/s),
//! `mass` (kg). Optional: `density` (kg/m³, for the particle spacing) and `material` (a name or
//! an index, kept as text). Lines starting with `#` are comments; fields may be padded with
//! spaces.

use std::path::{Path, PathBuf};

/// Errors reading a snapshot: each names the file and, where it applies, the line and column.
#[derive(Debug, thiserror::Error)]
pub enum SnapshotError {
    /// The file cannot be opened or read.
    #[error("cannot read snapshot {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// Underlying error.
        source: std::io::Error,
    },
    /// The csv structure is broken (e.g. a row with the wrong number of fields).
    #[error("snapshot {path}, line {line}: {message}")]
    Csv {
        /// The file.
        path: PathBuf,
        /// 1-based line number (0 when unknown).
        line: u64,
        /// What the csv parser reports.
        message: String,
    },
    /// A required column is absent from the header.
    #[error("snapshot {path}: required column `{column}` is missing from the header")]
    MissingColumn {
        /// The file.
        path: PathBuf,
        /// The missing column.
        column: &'static str,
    },
    /// A field is not a finite number (or a mass is not positive).
    #[error("snapshot {path}, line {line}, column `{column}`: {value:?} {problem}")]
    BadValue {
        /// The file.
        path: PathBuf,
        /// 1-based line number.
        line: u64,
        /// Column name.
        column: &'static str,
        /// The text found.
        value: String,
        /// What is wrong with it.
        problem: &'static str,
    },
    /// The file has a header but no particle rows.
    #[error("snapshot {path} has no particle rows")]
    Empty {
        /// The file.
        path: PathBuf,
    },
}

/// The per-particle arrays of a snapshot.
#[derive(Clone, Debug, PartialEq)]
pub struct Snapshot {
    /// Positions (m).
    pub position_m: Vec<[f64; 3]>,
    /// Velocities (m/s).
    pub velocity_ms: Vec<[f64; 3]>,
    /// Masses (kg).
    pub mass_kg: Vec<f64>,
    /// Densities (kg/m³), when the file has a `density` column.
    pub density_kgm3: Option<Vec<f64>>,
    /// Material names or indices as text, when the file has a `material` column.
    pub material: Option<Vec<String>>,
}

/// Numeric columns, in the order they are stored.
const NUMERIC: [&str; 7] = ["x", "y", "z", "vx", "vy", "vz", "mass"];

/// Reads a csv snapshot from `path`.
pub fn read(path: &Path) -> Result<Snapshot, SnapshotError> {
    let file = std::fs::File::open(path).map_err(|source| SnapshotError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    parse(std::io::BufReader::new(file), path)
}

/// Parses a csv snapshot from `reader`; `path` is only used in error messages.
pub fn parse<R: std::io::Read>(reader: R, path: &Path) -> Result<Snapshot, SnapshotError> {
    let csv_err = |e: csv::Error| SnapshotError::Csv {
        path: path.to_path_buf(),
        line: e.position().map_or(0, csv::Position::line),
        message: match e.kind() {
            csv::ErrorKind::UnequalLengths {
                expected_len, len, ..
            } => format!("{len} fields where the header has {expected_len}"),
            _ => e.to_string(),
        },
    };
    let mut rdr = csv::ReaderBuilder::new()
        .comment(Some(b'#'))
        .trim(csv::Trim::All)
        .from_reader(reader);
    let header = rdr.headers().map_err(csv_err)?.clone();
    let find = |name: &str| header.iter().position(|h| h == name);
    let mut cols = [0usize; 7];
    for (slot, name) in cols.iter_mut().zip(NUMERIC) {
        *slot = find(name).ok_or(SnapshotError::MissingColumn {
            path: path.to_path_buf(),
            column: name,
        })?;
    }
    let density_col = find("density");
    let material_col = find("material");
    let mut snap = Snapshot {
        position_m: Vec::new(),
        velocity_ms: Vec::new(),
        mass_kg: Vec::new(),
        density_kgm3: density_col.map(|_| Vec::new()),
        material: material_col.map(|_| Vec::new()),
    };
    for rec in rdr.records() {
        let rec = rec.map_err(csv_err)?;
        let line = rec.position().map_or(0, csv::Position::line);
        let number = |col: usize, name: &'static str| -> Result<f64, SnapshotError> {
            let text = rec.get(col).unwrap_or("");
            let bad = |problem| SnapshotError::BadValue {
                path: path.to_path_buf(),
                line,
                column: name,
                value: text.to_string(),
                problem,
            };
            let v: f64 = text.parse().map_err(|_| bad("is not a number"))?;
            if !v.is_finite() {
                return Err(bad("is not finite"));
            }
            Ok(v)
        };
        let mut v = [0.0; 7];
        for (k, (&col, name)) in cols.iter().zip(NUMERIC).enumerate() {
            v[k] = number(col, name)?;
        }
        if v[6] <= 0.0 {
            return Err(SnapshotError::BadValue {
                path: path.to_path_buf(),
                line,
                column: "mass",
                value: rec.get(cols[6]).unwrap_or("").to_string(),
                problem: "must be > 0",
            });
        }
        snap.position_m.push([v[0], v[1], v[2]]);
        snap.velocity_ms.push([v[3], v[4], v[5]]);
        snap.mass_kg.push(v[6]);
        if let (Some(col), Some(d)) = (density_col, snap.density_kgm3.as_mut()) {
            d.push(number(col, "density")?);
        }
        if let (Some(col), Some(m)) = (material_col, snap.material.as_mut()) {
            m.push(rec.get(col).unwrap_or("").to_string());
        }
    }
    if snap.mass_kg.is_empty() {
        return Err(SnapshotError::Empty {
            path: path.to_path_buf(),
        });
    }
    Ok(snap)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p(text: &str) -> Result<Snapshot, SnapshotError> {
        parse(text.as_bytes(), Path::new("snap.csv"))
    }

    #[test]
    fn reads_our_schema_and_other_column_orders() {
        let ours = "x,y,z,vx,vy,vz,mass,density,pressure,internal_energy,smoothing_length,material,damage\n\
                    1,2,3,0.1,0.2,0.3,5,1500,0,0,1,matrix,0.5\n\
                    -1,-2,-3,0,0,-1e3,0.25,2700,1,2,1,projectile,0\n";
        let s = p(ours).unwrap();
        assert_eq!(s.position_m[1], [-1.0, -2.0, -3.0]);
        assert_eq!(s.velocity_ms[1], [0.0, 0.0, -1000.0]);
        assert_eq!(s.mass_kg, vec![5.0, 0.25]);
        assert_eq!(s.density_kgm3, Some(vec![1500.0, 2700.0]));
        assert_eq!(s.material.unwrap()[1], "projectile");
        let other = "# written by another code\nmass, vz, vy, vx, z, y, x\n2, 3, 0, 0, 1, 0, 0\n";
        let s = p(other).unwrap();
        assert_eq!(s.velocity_ms[0], [0.0, 0.0, 3.0]);
        assert_eq!(s.position_m[0], [0.0, 0.0, 1.0]);
        assert_eq!(s.density_kgm3, None);
    }

    #[test]
    fn errors_name_line_and_column() {
        let e = p("x,y,z,vx,vy,mass\n").unwrap_err().to_string();
        assert!(e.contains("`vz`"), "{e}");
        let e = p("x,y,z,vx,vy,vz,mass\n0,0,0,0,0,0,1\n0,0,zero,0,0,0,1\n")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("line 3") && e.contains("`z`") && e.contains("\"zero\""),
            "{e}"
        );
        let e = p("x,y,z,vx,vy,vz,mass\n0,0,0,0,0,0,-1\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("line 2") && e.contains("`mass`"), "{e}");
        let e = p("x,y,z,vx,vy,vz,mass\n0,0,0,0,0,0\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("line 2") && e.contains("6 fields"), "{e}");
        assert!(matches!(
            p("x,y,z,vx,vy,vz,mass\n"),
            Err(SnapshotError::Empty { .. })
        ));
    }
}
