//! `ejecta campaign tabulate`: a table of finished runs made outside a campaign.
//!
//! A study run by hand (a resolution series, a boulder series with several seeds, another
//! group's runs written by `ejecta simulate`) has no `design.csv`, so `collect` cannot table it.
//! Here each row is one run folder: `id` (the folder's name), the columns (each a number read
//! from the run's `summary.toml` by a dotted key path), `status` (`ok`), and the provenance
//! columns of [`collect`](super::collect) without the design's seed, plus the scenario's file
//! name and SHA-256. The table feeds `ejecta plot runs` and, with parameter columns added by
//! `--column`, `ejecta train`.
//!
//! Only finished runs are tabled: a folder without a run report, or a report without one of the
//! columns' keys, is an error naming the folder, the file and the key, since a table that
//! silently dropped a run would bias whatever is fitted or plotted from it.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use super::collect::{Table, cell};
use super::runner::{SUMMARY_FILE, SummaryFile, read_summary};
use super::spec::RESERVED_COLUMNS;
use super::{CampaignError, keypath};

/// One column: its name in the table and the key path it is read from in `summary.toml`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Column {
    /// Column name (header).
    pub name: String,
    /// Dotted key path into `summary.toml`, e.g. `impact.beta`.
    pub key: String,
}

/// The columns every impact run's summary has (docs/diagnostics.md §1 and §8), used unless
/// the caller asks for its own columns only.
pub const IMPACT_COLUMNS: [(&str, &str); 11] = [
    ("boulder_volume_fraction", "target.boulder_volume_fraction"),
    ("bulk_density_kgm3", "target.bulk_density_kgm3"),
    ("target_mass_kg", "target.mass_kg"),
    ("beta", "impact.beta"),
    ("beta_sd", "impact.beta_sd"),
    ("beta_a", "impact.beta_a"),
    ("beta_b", "impact.beta_b"),
    ("ejecta_mass_kg", "impact.ejecta_mass_kg"),
    ("cone_angle_deg", "impact.cone_angle_deg"),
    ("cone_angle_1_10mps_deg", "impact.cone_angle_1_10mps_deg"),
    ("time_s", "run.time_s"),
];

/// The provenance columns, after `status`, each with its key path in `summary.toml`.
pub const PROVENANCE_COLUMNS: [(&str, &str); 7] = [
    ("ejecta_version", "provenance.ejecta_version"),
    ("git_commit", "provenance.git_commit"),
    ("scenario", "provenance.scenario"),
    ("scenario_sha256", "provenance.scenario_sha256"),
    ("particles", "run.particles"),
    ("spacing_m", "target.spacing_m"),
    ("wall_time_s", "run.wall_time_s"),
];

impl Column {
    /// Parses `NAME=KEY` (the command line's `--column`); the error says what is wrong.
    pub fn parse(spec: &str) -> Result<Column, String> {
        let (name, key) = spec
            .split_once('=')
            .ok_or_else(|| format!("`{spec}` is not NAME=KEY (e.g. `beta=impact.beta`)"))?;
        let (name, key) = (name.trim(), key.trim());
        let bare = |c: char| c.is_ascii_alphanumeric() || c == '_' || c == '-';
        if name.is_empty() || !name.chars().all(bare) {
            return Err(format!(
                "`{spec}`: the column name `{name}` must be letters, digits, `_` or `-`"
            ));
        }
        keypath::validate(key).map_err(|e| format!("`{spec}`: {e}"))?;
        Ok(Column {
            name: name.to_string(),
            key: key.to_string(),
        })
    }
}

/// The columns of a table: the impact columns (unless `defaults` is false) followed by `extra`.
/// Duplicate names, and names the table reserves for itself, are refused.
pub fn columns(defaults: bool, extra: &[Column]) -> Result<Vec<Column>, String> {
    let mut all: Vec<Column> = if defaults {
        IMPACT_COLUMNS
            .iter()
            .map(|(name, key)| Column {
                name: name.to_string(),
                key: key.to_string(),
            })
            .collect()
    } else {
        Vec::new()
    };
    all.extend(extra.iter().cloned());
    if all.is_empty() {
        return Err("no columns: give at least one --column NAME=KEY".into());
    }
    let mut seen = BTreeMap::new();
    for c in &all {
        if RESERVED_COLUMNS.contains(&c.name.as_str())
            || PROVENANCE_COLUMNS.iter().any(|(name, _)| *name == c.name)
        {
            return Err(format!(
                "column `{}` is a name the table uses for itself; choose another",
                c.name
            ));
        }
        if let Some(key) = seen.insert(c.name.as_str(), c.key.as_str()) {
            return Err(format!(
                "column `{}` is given twice (`{key}` and `{}`)",
                c.name, c.key
            ));
        }
    }
    Ok(all)
}

/// The id of a run folder: its last path component (`runs/b30-seed2` gives `b30-seed2`).
fn folder_id(dir: &Path) -> String {
    dir.file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| dir.display().to_string())
}

/// Builds the table of the finished runs in `dirs` (rows in the order given).
pub fn tabulate(dirs: &[PathBuf], columns: &[Column]) -> Result<Table, CampaignError> {
    let mut header = vec!["id".to_string()];
    header.extend(columns.iter().map(|c| c.name.clone()));
    header.push("status".into());
    header.extend(PROVENANCE_COLUMNS.map(|(name, _)| name.to_string()));
    let mut rows = Vec::with_capacity(dirs.len());
    let mut ids: BTreeMap<String, &Path> = BTreeMap::new();
    for dir in dirs {
        let id = folder_id(dir);
        if let Some(first) = ids.insert(id.clone(), dir) {
            return Err(CampaignError::RunFolder {
                path: dir.clone(),
                message: format!(
                    "its id `{id}` is also that of {}: rename one folder so that ids are unique",
                    first.display()
                ),
            });
        }
        let path = dir.join(SUMMARY_FILE);
        let s = match read_summary(dir) {
            SummaryFile::Report(s) => s,
            SummaryFile::Missing => {
                return Err(CampaignError::RunFolder {
                    path,
                    message: "missing: the run has not finished, or the folder is not a run \
                              folder"
                        .into(),
                });
            }
            SummaryFile::Corrupt(why) => {
                // `why` names the file already.
                return Err(CampaignError::RunFolder {
                    path: dir.clone(),
                    message: why,
                });
            }
        };
        let mut row = vec![id];
        for c in columns {
            let x = keypath::get_number(&s, &c.key).map_err(|message| CampaignError::KeyPath {
                path: path.clone(),
                key: c.key.clone(),
                message: if IMPACT_COLUMNS.contains(&(c.name.as_str(), c.key.as_str())) {
                    format!(
                        "column `{}`: {message} (an impact column: for runs that are not \
                         impacts, give --no-impact-columns)",
                        c.name
                    )
                } else {
                    format!("column `{}`: {message}", c.name)
                },
            })?;
            row.push(format!("{x}"));
        }
        row.push("ok".into());
        for (_, key) in PROVENANCE_COLUMNS {
            row.push(
                keypath::get(&s, key)
                    .ok()
                    .and_then(cell)
                    .unwrap_or_default(),
            );
        }
        rows.push(row);
    }
    Ok(Table {
        header,
        ok: rows.len(),
        rows,
        failed: 0,
        pending: 0,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(dir: &Path, name: &str, beta: &str) -> PathBuf {
        let d = dir.join(name);
        std::fs::create_dir_all(&d).unwrap();
        let text = format!(
            "[provenance]\nejecta_version = \"0.1.0\"\ngit_commit = \"abc\"\nscenario = \"s.toml\"\n\
             scenario_sha256 = \"00ff\"\n[run]\nsteps = 10\ntime_s = 600.0\nparticles = 8\n\
             wall_time_s = 1.5\n[impact]\nbeta = {beta}\n"
        );
        std::fs::write(d.join(SUMMARY_FILE), text).unwrap();
        d
    }

    #[test]
    fn tables_runs_in_the_order_given_with_provenance() {
        let t = tempfile::tempdir().unwrap();
        let a = run(t.path(), "b30-seed2", "1.25");
        let b = run(t.path(), "b15", "2");
        let cols = vec![Column::parse("beta=impact.beta").unwrap()];
        let table = tabulate(&[a, b], &cols).unwrap();
        assert_eq!(
            table.header[..4],
            ["id", "beta", "status", "ejecta_version"]
        );
        assert_eq!(table.header.len(), 3 + PROVENANCE_COLUMNS.len());
        assert_eq!(
            table.rows[0],
            [
                "b30-seed2",
                "1.25",
                "ok",
                "0.1.0",
                "abc",
                "s.toml",
                "00ff",
                "8",
                "",
                "1.5"
            ]
        );
        // An integer in the summary is a number too.
        assert_eq!(table.rows[1][..3], ["b15", "2", "ok"]);
        assert_eq!(table.ok, 2);
    }

    #[test]
    fn missing_reports_keys_and_duplicate_ids_are_errors_naming_them() {
        let t = tempfile::tempdir().unwrap();
        let a = run(t.path(), "a", "1.2");
        let cols = vec![Column::parse("m=impact.ejecta_mass_kg").unwrap()];
        let e = tabulate(std::slice::from_ref(&a), &cols)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("summary.toml") && e.contains("impact.ejecta_mass_kg"),
            "{e}"
        );
        assert!(e.contains("column `m`"), "{e}");

        let cols = vec![Column::parse("beta=impact.beta").unwrap()];
        let unfinished = t.path().join("unfinished");
        std::fs::create_dir_all(&unfinished).unwrap();
        let e = tabulate(&[a.clone(), unfinished], &cols)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("unfinished") && e.contains("has not finished"),
            "{e}"
        );

        let other = t.path().join("x");
        let dup = run(&other, "a", "1.3");
        let e = tabulate(&[a, dup], &cols).unwrap_err().to_string();
        assert!(e.contains("id `a`"), "{e}");
    }

    #[test]
    fn column_specs_are_checked() {
        assert_eq!(
            Column::parse(" seed_target = settings.initial[0].target.seed ").unwrap(),
            Column {
                name: "seed_target".into(),
                key: "settings.initial[0].target.seed".into()
            }
        );
        for bad in [
            "beta",
            "=impact.beta",
            "be ta=impact.beta",
            "beta=impact..beta",
        ] {
            assert!(Column::parse(bad).is_err(), "{bad}");
        }
        let beta = Column::parse("beta=impact.beta").unwrap();
        assert!(
            columns(true, std::slice::from_ref(&beta))
                .unwrap_err()
                .contains("twice")
        );
        assert!(columns(false, &[]).unwrap_err().contains("no columns"));
        let seed = Column::parse("seed=run.steps").unwrap();
        assert!(
            columns(false, &[seed])
                .unwrap_err()
                .contains("uses for itself")
        );
        let all = columns(true, &[Column::parse("y0=run.steps").unwrap()]).unwrap();
        assert_eq!(all.len(), IMPACT_COLUMNS.len() + 1);
        assert_eq!(all.last().unwrap().name, "y0");
    }
}
