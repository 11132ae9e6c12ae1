//! PNG figures with plotters: corner plots ([`corner`]) and trace plots ([`trace`]).
//!
//! Text needs a registered font (plotters' `ab_glyph` backend has no system fonts): DejaVu Sans is
//! registered once per process. Files are written atomically (`name.tmp.png`, then renamed).

pub mod corner;
pub mod trace;

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use plotters::style::{FontStyle, register_font};
use thiserror::Error;

/// Why a figure could not be drawn.
#[derive(Debug, Error)]
pub enum PlotError {
    /// The font could not be registered.
    #[error("could not register the plot font: {0}")]
    Font(String),
    /// Inconsistent input.
    #[error("plot input: {0}")]
    Input(String),
    /// plotters failed while drawing or encoding.
    #[error("drawing {path}: {message}")]
    Drawing {
        /// Output file.
        path: PathBuf,
        /// plotters' message.
        message: String,
    },
    /// The finished file could not be moved into place.
    #[error("writing {path}: {source}")]
    Io {
        /// Output file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
}

/// Registers DejaVu Sans (regular and bold) as "sans-serif", once per process.
pub fn ensure_fonts() -> Result<(), PlotError> {
    static FONTS: OnceLock<Result<(), String>> = OnceLock::new();
    FONTS
        .get_or_init(|| {
            register_font("sans-serif", FontStyle::Normal, dejavu::sans::regular())
                .map_err(|_| "DejaVu Sans regular rejected".to_string())?;
            register_font("sans-serif", FontStyle::Bold, dejavu::sans::bold())
                .map_err(|_| "DejaVu Sans bold rejected".to_string())
        })
        .clone()
        .map_err(PlotError::Font)
}

/// The temporary path a figure is drawn to before the atomic rename (keeps the `.png` extension,
/// which plotters uses to pick the encoder).
pub(crate) fn temp_path(path: &Path) -> PathBuf {
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    path.with_file_name(format!("{stem}.tmp.png"))
}

/// Moves the drawn temporary file to its final name.
pub(crate) fn finish(tmp: &Path, path: &Path) -> Result<(), PlotError> {
    std::fs::rename(tmp, path).map_err(|source| {
        // Leave nothing half-done behind.
        let _ = std::fs::remove_file(tmp);
        PlotError::Io {
            path: path.to_path_buf(),
            source,
        }
    })
}

/// Wraps a plotters error with the output path.
pub(crate) fn drawing_error(path: &Path) -> impl Fn(&dyn std::fmt::Display) -> PlotError + '_ {
    move |e| PlotError::Drawing {
        path: path.to_path_buf(),
        message: e.to_string(),
    }
}

/// Tick label for a plotting coordinate (10^v on log axes).
pub(crate) fn tick(v: f64, log: bool) -> String {
    let x = if log { 10f64.powf(v) } else { v };
    if x == 0.0 {
        return "0".into();
    }
    let a = x.abs();
    if !(1e-2..1e4).contains(&a) {
        if log && v.fract() == 0.0 {
            format!("1e{v:.0}")
        } else {
            format!("{x:.1e}")
        }
    } else if a >= 10.0 {
        format!("{x:.0}")
    } else if a >= 1.0 {
        format!("{x:.1}")
    } else {
        format!("{x:.2}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tick_labels_are_short() {
        assert_eq!(tick(5.0, true), "1e5");
        assert_eq!(tick(3.0, true), "1000");
        assert_eq!(tick(0.5, false), "0.50");
        assert_eq!(tick(-20.0, false), "-20");
        assert_eq!(tick(1.5e5, false), "1.5e5");
    }
}
