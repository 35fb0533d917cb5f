//! Writers: typed result tables and series -> CSV, Markdown and SVG files.
//!
//! This is the last stage of the pipeline (case -> model -> sweep -> results -> **writers**).
//! It knows nothing about gears: it receives [`Table`]s (rows = speed points, one column per
//! quantity with its SI unit in the column name, e.g. `"speed_rpm"`, `"dslr_max"`,
//! `"dte_rms_m"`) and point series, and turns them into files.
//!
//! * [`table`]: [`Table`] of numeric / text [`Cell`]s; CSV written with shortest
//!   round-trip number formatting (`f64` `Display`/`LowerExp`, which Rust guarantees to parse back
//!   to the identical bits), so a golden file read back compares bit for bit; Markdown for
//!   reports (4 significant digits); [`read_csv`] and [`compare_tables`] for golden tests and
//!   user-supplied tables (e.g. an STE table over one mesh period).
//! * [`plot`]: [`LinePlot`], [`BarChart`] and [`Panels`] drawn with plotters' SVG backend. The
//!   crate is built without plotters' `ttf` feature, so plotters uses its "naive" font module,
//!   which only *estimates* text extents (0.7 em per character); the SVG backend itself writes
//!   every string as a `<text>` element, so titles, axis labels, tick labels and legends are
//!   present in the SVG and rendered by the viewer's fonts.
//!
//! Non-finite numbers never reach a file: a table refuses them with an error naming the file,
//! column and row; a plot treats them as gaps ("do not connect"), which is how non-converged
//! speed points are shown.

pub mod dynamic_factor;
pub mod folder;
pub mod modes;
pub mod montecarlo;
pub mod optimize;
pub mod plot;
pub mod probes;
pub mod simulate;
pub mod ste;
pub mod study;
pub mod support;
pub mod sweep;
pub mod table;

pub use plot::{
    BarChart, BarGroup, LineKind, LinePlot, Marker, Panels, RefLine, Rgb, Scale, Series,
    SeriesStyle, ThinnedCurve,
};
pub use table::{compare_tables, read_csv, Cell, CsvWriter, RowSpool, Table};

use std::path::{Path, PathBuf};

/// Everything that can go wrong while building or writing an output file.
///
/// Variants that concern a file carry its path, so a message read in a log says which output
/// failed.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    /// The output folder cannot be used (a file in its place, another run writing into it).
    #[error("{}: {reason}", path.display())]
    Folder {
        /// The output folder.
        path: PathBuf,
        /// Why it cannot be used.
        reason: String,
    },
    /// The operating system refused to create or read a file.
    #[error("{}: {source}", path.display())]
    Io {
        /// File that could not be written or read.
        path: PathBuf,
        /// Underlying I/O error.
        #[source]
        source: std::io::Error,
    },
    /// A table was declared with no columns, an empty column name or a repeated column name.
    #[error("invalid table: {reason}")]
    InvalidTable {
        /// What is wrong with the column list.
        reason: String,
    },
    /// A row pushed into a table does not have one cell per column.
    #[error("table row {row} has {found} cells but the table has {expected} columns")]
    RowWidth {
        /// Index (0-based, data rows only) the row would have had.
        row: usize,
        /// Number of columns of the table.
        expected: usize,
        /// Number of cells supplied.
        found: usize,
    },
    /// A named column does not exist, or holds text where numbers were asked for.
    #[error("column \"{column}\": {reason}")]
    Column {
        /// Column name asked for.
        column: String,
        /// Why it cannot be returned.
        reason: String,
    },
    /// A table to be written holds NaN or an infinity; nothing was written.
    #[error(
        "{}: column \"{column}\", row {row}: value {value} is not finite (refusing to write it)",
        path.display()
    )]
    NonFinite {
        /// File that was to be written.
        path: PathBuf,
        /// Column name of the offending cell.
        column: String,
        /// Data-row index (0-based, header not counted) of the offending cell.
        row: usize,
        /// The offending value.
        value: f64,
    },
    /// A CSV file could not be parsed.
    #[error("{}: line {line}: {reason}", path.display())]
    Parse {
        /// File being read.
        path: PathBuf,
        /// 1-based line number in the file where the bad record starts.
        line: usize,
        /// What is wrong.
        reason: String,
    },
    /// A plot has nothing drawable: no series, or no point with finite coordinates (or, on a
    /// log axis, no positive coordinates).
    #[error("{}: nothing to plot: {reason}", path.display())]
    NoData {
        /// SVG file that was to be written.
        path: PathBuf,
        /// Which plot or series is empty and why.
        reason: String,
    },
    /// A plot was configured with values that cannot be drawn (bad axis range, non-finite
    /// reference line, too small a canvas, mismatched bar-chart group, ...).
    #[error("{}: invalid plot: {reason}", path.display())]
    InvalidPlot {
        /// SVG file that was to be written.
        path: PathBuf,
        /// What is wrong with the configuration.
        reason: String,
    },
    /// plotters reported an error while drawing into the in-memory SVG.
    #[error("{}: drawing failed: {message}", path.display())]
    Drawing {
        /// SVG file that was to be written.
        path: PathBuf,
        /// plotters' description of the failure.
        message: String,
    },
}

/// Write `contents` to `path`, creating missing parent directories (outputs go to
/// `out/<case-name>/`, which usually does not exist before the first run).
fn write_text_file(path: &Path, contents: &str) -> Result<(), OutputError> {
    let io_err = |source| OutputError::Io {
        path: path.to_path_buf(),
        source,
    };
    if let Some(parent) = path.parent() {
        if !parent.as_os_str().is_empty() {
            std::fs::create_dir_all(parent).map_err(io_err)?;
        }
    }
    std::fs::write(path, contents).map_err(io_err)
}

/// Format a finite number to `digits` significant digits for humans (Markdown tables, tick
/// labels): fixed notation for magnitudes in [1e-3, 1e6), scientific otherwise, so neither tiny
/// nor huge values produce long runs of zeros. Non-finite input is formatted as Rust does
/// (callers reject it before).
fn format_significant(value: f64, digits: usize) -> String {
    if !value.is_finite() {
        return format!("{value}");
    }
    if value == 0.0 {
        return "0".to_string();
    }
    let digits = digits.clamp(1, 17);
    // Round once in scientific form so the exponent is the one *after* rounding
    // (9999.7 to 4 digits is 1.000e4, not 9.9997e3).
    let sci = format!("{:.*e}", digits - 1, value);
    let exponent: i32 = sci
        .rsplit_once('e')
        .and_then(|(_, e)| e.parse().ok())
        .unwrap_or(0);
    if (-3..6).contains(&exponent) {
        let decimals = (digits as i32 - 1 - exponent).max(0) as usize;
        format!("{value:.decimals$}")
    } else {
        sci
    }
}

#[cfg(test)]
mod tests {
    use super::format_significant;

    #[test]
    fn significant_digits_formatting() {
        assert_eq!(format_significant(1234.5678, 4), "1235");
        assert_eq!(format_significant(0.0012345, 4), "0.001234");
        assert_eq!(format_significant(1.5, 4), "1.500");
        assert_eq!(format_significant(-2.0e-7, 4), "-2.000e-7");
        assert_eq!(format_significant(9999.7, 4), "10000");
        assert_eq!(format_significant(3.0e9, 4), "3.000e9");
        assert_eq!(format_significant(0.0, 4), "0");
    }
}
