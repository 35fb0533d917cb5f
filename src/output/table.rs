//! Result tables: rows = speed points (or positions, harmonics, variants), one column per
//! quantity with its SI unit in the name (`"speed_rpm"`, `"dte_rms_m"`, `"bearing_force_n"`).
//!
//! CSV format (RFC 4180 subset): one header row, then data rows; comma separator; `\n` line
//! ends (CRLF accepted on reading); a text cell is quoted (`"` doubled inside) when it contains a
//! comma, quote, line break or leading/trailing blank, is empty, or would otherwise be read back
//! as a number.
//!
//! Numbers are written with the shortest representation that parses back to the same `f64`
//! (Rust's `Display` for 1e-4 <= |x| < 1e15, `LowerExp` otherwise; both are round-trip exact by
//! the standard library's contract), so `write_csv` followed by [`read_csv`] returns identical
//! bits, and golden files do not change from digit noise of the formatter. The digits come
//! from the zmij crate, laid out as those two would lay them out, character for character
//! (a test compares them on a few million values). NaN and infinities
//! are refused, never written: a non-finite value in a result is a bug or a non-converged point,
//! and must be marked as such by the producer (e.g. a status column), not by a `NaN` that
//! spreadsheet tools read differently.
//!
//! Markdown output is for reports: GitHub table syntax, numbers to 4 significant digits (enough
//! to read a DSLR or a frequency; the CSV holds the full value).
//!
//! [`compare_tables`] accepts `|actual - expected| <= abs_tol + rel_tol * |expected|` (the
//! numpy `isclose` rule): `abs_tol` covers values that should be zero, `rel_tol` everything else.

use std::fmt::Write as _;
use std::fs::File;
use std::io::{BufWriter, Write as _};
use std::path::{Path, PathBuf};

use super::{format_significant, write_text_file, OutputError};

/// Maximum number of differences [`compare_tables`] lists one by one; beyond it a summary line
/// counts the rest, so a completely wrong golden file gives a readable message.
const MAX_LISTED_DIFFERENCES: usize = 50;

/// One table cell: a number (SI units, as named by its column) or a text label (variant name,
/// convergence status, ...).
#[derive(Debug, Clone, PartialEq)]
pub enum Cell {
    /// A numeric value.
    Num(f64),
    /// A text value.
    Text(String),
}

impl Cell {
    /// The number held by this cell, or `None` for text.
    pub fn as_f64(&self) -> Option<f64> {
        match self {
            Cell::Num(v) => Some(*v),
            Cell::Text(_) => None,
        }
    }
}

impl From<f64> for Cell {
    fn from(v: f64) -> Self {
        Cell::Num(v)
    }
}

impl From<usize> for Cell {
    /// Counts (harmonic number, iteration count) are stored as numbers; exact below 2^53.
    fn from(v: usize) -> Self {
        Cell::Num(v as f64)
    }
}

impl From<&str> for Cell {
    fn from(v: &str) -> Self {
        Cell::Text(v.to_string())
    }
}

impl From<String> for Cell {
    fn from(v: String) -> Self {
        Cell::Text(v)
    }
}

/// A rectangular table: named columns, rows of [`Cell`]s, every row as wide as the header.
#[derive(Debug, Clone, PartialEq)]
pub struct Table {
    columns: Vec<String>,
    rows: Vec<Vec<Cell>>,
}

impl Table {
    /// An empty table with the given column names (units in the names, e.g. `"speed_rpm"`).
    ///
    /// Errors if there are no columns, a name is empty (after trimming blanks) or a name is
    /// repeated.
    pub fn new<I, S>(columns: I) -> Result<Self, OutputError>
    where
        I: IntoIterator<Item = S>,
        S: Into<String>,
    {
        let columns: Vec<String> = columns.into_iter().map(Into::into).collect();
        validate_columns(&columns)?;
        Ok(Self {
            columns,
            rows: Vec::new(),
        })
    }

    /// A numeric table from whole columns `(name, values)`; all columns must have the same
    /// length (it becomes the number of rows).
    pub fn from_numeric_columns<S: Into<String>>(
        columns: Vec<(S, Vec<f64>)>,
    ) -> Result<Self, OutputError> {
        let (names, values): (Vec<String>, Vec<Vec<f64>>) =
            columns.into_iter().map(|(n, v)| (n.into(), v)).unzip();
        let mut table = Table::new(names)?;
        let n_rows = values.first().map_or(0, Vec::len);
        for (name, col) in table.columns.iter().zip(&values) {
            if col.len() != n_rows {
                return Err(OutputError::Column {
                    column: name.clone(),
                    reason: format!(
                        "has {} values but column \"{}\" has {n_rows}",
                        col.len(),
                        table.columns[0]
                    ),
                });
            }
        }
        table.rows = (0..n_rows)
            .map(|r| values.iter().map(|c| Cell::Num(c[r])).collect())
            .collect();
        Ok(table)
    }

    /// Append one row; errors (and leaves the table unchanged) unless it has exactly one cell
    /// per column. Non-finite numbers are accepted here and refused by the writers, which know
    /// the file name to report.
    pub fn push_row<I, C>(&mut self, row: I) -> Result<(), OutputError>
    where
        I: IntoIterator<Item = C>,
        C: Into<Cell>,
    {
        let row: Vec<Cell> = row.into_iter().map(Into::into).collect();
        if row.len() != self.columns.len() {
            return Err(OutputError::RowWidth {
                row: self.rows.len(),
                expected: self.columns.len(),
                found: row.len(),
            });
        }
        self.rows.push(row);
        Ok(())
    }

    /// Column names, in order.
    pub fn columns(&self) -> &[String] {
        &self.columns
    }

    /// Data rows (header excluded), in order.
    pub fn rows(&self) -> &[Vec<Cell>] {
        &self.rows
    }

    /// Number of data rows.
    pub fn n_rows(&self) -> usize {
        self.rows.len()
    }

    /// Position of the column called `name`, if any.
    pub fn column_index(&self, name: &str) -> Option<usize> {
        self.columns.iter().position(|c| c == name)
    }

    /// All values of the numeric column `name`; errors if the column does not exist or any of
    /// its cells is text.
    pub fn numeric_column(&self, name: &str) -> Result<Vec<f64>, OutputError> {
        let idx = self.column_index(name).ok_or_else(|| OutputError::Column {
            column: name.to_string(),
            reason: format!("no such column (columns are: {})", self.columns.join(", ")),
        })?;
        self.rows
            .iter()
            .enumerate()
            .map(|(r, row)| match &row[idx] {
                Cell::Num(v) => Ok(*v),
                Cell::Text(t) => Err(OutputError::Column {
                    column: name.to_string(),
                    reason: format!("row {r} holds text \"{t}\", not a number"),
                }),
            })
            .collect()
    }

    /// Write the table as CSV (header row, then data rows) with round-trip number formatting.
    ///
    /// Errors, without creating the file, if any number is NaN or infinite (the error names the
    /// file, column and 0-based data row). Missing parent directories are created.
    pub fn write_csv(&self, path: impl AsRef<Path>) -> Result<(), OutputError> {
        let path = path.as_ref();
        self.check_finite(path)?;
        let mut out = CsvWriter::create(path, self.columns.clone())?;
        for row in &self.rows {
            out.write_cells(row)?;
        }
        out.finish()
    }

    /// Write the table as a GitHub Markdown table, numbers to 4 significant digits (a column
    /// of whole numbers without decimals); numeric columns are right-aligned. Non-finite numbers are refused as in [`Table::write_csv`].
    pub fn write_markdown(&self, path: impl AsRef<Path>) -> Result<(), OutputError> {
        let path = path.as_ref();
        self.check_finite(path)?;
        let mut out = String::new();
        push_markdown_row(&mut out, self.columns.iter().map(|c| markdown_text(c)));
        let numeric: Vec<bool> = (0..self.columns.len())
            .map(|c| {
                !self.rows.is_empty() && self.rows.iter().all(|r| matches!(r[c], Cell::Num(_)))
            })
            .collect();
        push_markdown_row(
            &mut out,
            numeric
                .iter()
                .map(|&n| if n { "---:" } else { ":---" }.to_string()),
        );
        // A column of whole numbers (point counts, speeds on a grid) is printed without
        // decimals: `2`, not `2.000`.
        let whole: Vec<bool> = (0..self.columns.len())
            .map(|c| {
                numeric[c]
                    && self.rows.iter().all(|r| match r[c] {
                        Cell::Num(v) => v.fract() == 0.0 && v.abs() < 1e15,
                        Cell::Text(_) => false,
                    })
            })
            .collect();
        for row in &self.rows {
            push_markdown_row(
                &mut out,
                row.iter().zip(&whole).map(|(cell, &whole)| match cell {
                    Cell::Num(v) if whole => format!("{v:.0}"),
                    Cell::Num(v) => format_significant(*v, 4),
                    Cell::Text(t) => markdown_text(t),
                }),
            );
        }
        write_text_file(path, &out)
    }

    fn check_finite(&self, path: &Path) -> Result<(), OutputError> {
        for (r, row) in self.rows.iter().enumerate() {
            for (c, cell) in row.iter().enumerate() {
                if let Cell::Num(v) = cell {
                    if !v.is_finite() {
                        return Err(OutputError::NonFinite {
                            path: path.to_path_buf(),
                            column: self.columns[c].clone(),
                            row: r,
                            value: *v,
                        });
                    }
                }
            }
        }
        Ok(())
    }
}

/// A CSV file written row by row: the streaming form of [`Table::write_csv`], the same
/// format byte for byte, so that a long sweep's tables (10^5 speeds x 2 directions x 50
/// columns) never sit in memory whole. Rows go to a `.partial` file beside the target, which
/// [`CsvWriter::finish`] renames over it; a refused row (wrong width, a non-finite number) or
/// a writer dropped unfinished removes the partial file, so a failed write leaves no file, as
/// `write_csv`'s does.
pub struct CsvWriter {
    path: PathBuf,
    partial: PathBuf,
    out: Option<BufWriter<File>>,
    columns: Vec<String>,
    rows: usize,
    line: String,
}

impl CsvWriter {
    /// Start the CSV file `path` with its header row (column names as in [`Table::new`]).
    /// Missing parent directories are created.
    pub fn create(path: impl AsRef<Path>, columns: Vec<String>) -> Result<Self, OutputError> {
        let path = path.as_ref().to_path_buf();
        validate_columns(&columns)?;
        let io_err = |p: &Path| {
            let p = p.to_path_buf();
            move |source| OutputError::Io { path: p, source }
        };
        if let Some(parent) = path.parent() {
            if !parent.as_os_str().is_empty() {
                std::fs::create_dir_all(parent).map_err(io_err(&path))?;
            }
        }
        let mut name = path.file_name().unwrap_or_default().to_os_string();
        name.push(".partial");
        let partial = path.with_file_name(name);
        let file = File::create(&partial).map_err(io_err(&path))?;
        let mut w = CsvWriter {
            path,
            partial,
            out: Some(BufWriter::new(file)),
            columns,
            rows: 0,
            line: String::new(),
        };
        push_csv_record(&mut w.line, w.columns.iter().map(|c| csv_text(c)));
        w.flush_line()?;
        Ok(w)
    }

    fn flush_line(&mut self) -> Result<(), OutputError> {
        let result = match self.out.as_mut() {
            Some(out) => out.write_all(self.line.as_bytes()),
            None => Ok(()),
        };
        self.line.clear();
        result.map_err(|source| {
            self.fail(OutputError::Io {
                path: self.path.clone(),
                source,
            })
        })
    }

    /// Give up the file (remove the partial one) and pass `e` on.
    fn fail(&mut self, e: OutputError) -> OutputError {
        if self.out.take().is_some() {
            let _ = std::fs::remove_file(&self.partial);
        }
        e
    }

    /// Append one data row. Errors, and removes the partial file, unless it has one cell per
    /// column and every number is finite (the error names the file, column and 0-based data
    /// row, as [`Table::write_csv`]'s does).
    pub fn write_cells(&mut self, row: &[Cell]) -> Result<(), OutputError> {
        if self.out.is_none() {
            return Err(self.given_up());
        }
        if let Err(e) = format_row(&self.path, &self.columns, self.rows, row, &mut self.line) {
            self.line.clear();
            return Err(self.fail(e));
        }
        self.rows += 1;
        self.flush_line()
    }

    /// Append the rows of `spool` (made for this file, see [`RowSpool`]) in the order they
    /// were made, or reversed if it was created so; its temporary file is removed. An error
    /// gives up this file too.
    pub fn append_spool(&mut self, spool: RowSpool) -> Result<(), OutputError> {
        if self.out.is_none() {
            return Err(self.given_up());
        }
        let rows = spool.ends.len();
        let reversed = spool.reversed;
        let copied = spool.copy_into(self.out.as_mut().expect("checked above"), reversed);
        match copied {
            Ok(()) => {
                self.rows += rows;
                Ok(())
            }
            Err(source) => {
                let e = OutputError::Io {
                    path: self.path.clone(),
                    source,
                };
                Err(self.fail(e))
            }
        }
    }

    /// [`CsvWriter::write_cells`] for any cells.
    pub fn write_row<I, C>(&mut self, row: I) -> Result<(), OutputError>
    where
        I: IntoIterator<Item = C>,
        C: Into<Cell>,
    {
        let row: Vec<Cell> = row.into_iter().map(Into::into).collect();
        self.write_cells(&row)
    }

    /// Number of data rows written so far.
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// The error of a writer used after it refused a row.
    fn given_up(&self) -> OutputError {
        OutputError::Io {
            path: self.path.clone(),
            source: std::io::Error::other("an earlier row was refused; the file was not written"),
        }
    }

    /// Flush the rows and put the file in place (an error if a row was refused before).
    pub fn finish(mut self) -> Result<(), OutputError> {
        let Some(out) = self.out.take() else {
            return Err(self.given_up());
        };
        let io = |source| OutputError::Io {
            path: self.path.clone(),
            source,
        };
        let done = out
            .into_inner()
            .map_err(|e| e.into_error())
            .and_then(|_| std::fs::rename(&self.partial, &self.path));
        if let Err(e) = done {
            let _ = std::fs::remove_file(&self.partial);
            return Err(io(e));
        }
        Ok(())
    }
}

/// Check `row` (one cell per column, every number finite; errors name `path`, the column and
/// the 0-based data row `row_index`) and append it, CSV-formatted, to `line`.
fn format_row(
    path: &Path,
    columns: &[String],
    row_index: usize,
    row: &[Cell],
    line: &mut String,
) -> Result<(), OutputError> {
    if row.len() != columns.len() {
        return Err(OutputError::RowWidth {
            row: row_index,
            expected: columns.len(),
            found: row.len(),
        });
    }
    for (c, cell) in row.iter().enumerate() {
        if let Cell::Num(v) = cell {
            if !v.is_finite() {
                return Err(OutputError::NonFinite {
                    path: path.to_path_buf(),
                    column: columns[c].clone(),
                    row: row_index,
                    value: *v,
                });
            }
        }
    }
    // Written straight into the line: no String per cell (a sweep writes ~10^5 cells).
    for (c, cell) in row.iter().enumerate() {
        if c > 0 {
            line.push(',');
        }
        match cell {
            Cell::Num(v) => push_round_trip(line, *v),
            Cell::Text(t) => push_csv_text(line, t),
        }
    }
    line.push('\n');
    Ok(())
}

/// Rows of a CSV file made in another order than the file lists them (a run-down sweep's
/// points come in descending speed), or while another part of the file is still being
/// written: each row, checked and formatted as [`CsvWriter::write_cells`] does it, goes to a
/// temporary file beside the target (`<file>.<tag>.partial`), and only its end offset is
/// held (8 bytes a row); [`CsvWriter::append_spool`] puts the rows into the file. A spool
/// dropped unused, or that refused a row, removes its file.
pub struct RowSpool {
    path: PathBuf,
    spool: PathBuf,
    out: Option<BufWriter<File>>,
    columns: Vec<String>,
    /// End offset of every row in the spool file, in the order made.
    ends: Vec<u64>,
    /// Data row (0-based, in the target file) of the first row and whether the rows fill
    /// the file downwards from it (true) or upwards (false): for the error of a refused row.
    first_row: usize,
    reversed: bool,
    expected_rows: usize,
    line: String,
}

impl RowSpool {
    /// A spool of rows for the CSV file `path` with `columns`, its temporary file tagged
    /// `tag`. The rows will be the target's data rows from `first_row` on, in the order made
    /// (`reversed` false) or reversed (true, `expected_rows` of them); the error of a refused
    /// row names that row.
    pub fn create(
        path: impl AsRef<Path>,
        columns: Vec<String>,
        tag: &str,
        first_row: usize,
        reversed: bool,
        expected_rows: usize,
    ) -> Result<Self, OutputError> {
        let path = path.as_ref().to_path_buf();
        validate_columns(&columns)?;
        let mut name = path.file_name().unwrap_or_default().to_os_string();
        name.push(format!(".{tag}.partial"));
        let spool = path.with_file_name(name);
        let file = File::create(&spool).map_err(|source| OutputError::Io {
            path: path.clone(),
            source,
        })?;
        Ok(RowSpool {
            path,
            spool,
            out: Some(BufWriter::new(file)),
            columns,
            ends: Vec::with_capacity(expected_rows),
            first_row,
            reversed,
            expected_rows,
            line: String::new(),
        })
    }

    /// Spool one row (refused as [`CsvWriter::write_cells`] refuses one; the spool is then
    /// given up).
    pub fn write_cells(&mut self, row: &[Cell]) -> Result<(), OutputError> {
        let given_up = || OutputError::Io {
            path: self.path.clone(),
            source: std::io::Error::other("an earlier row was refused; the file was not written"),
        };
        if self.out.is_none() {
            return Err(given_up());
        }
        // The error names the row as the file will have it.
        let made = self.ends.len();
        let row_index = if self.reversed {
            self.first_row + self.expected_rows.saturating_sub(made + 1)
        } else {
            self.first_row + made
        };
        let checked = format_row(&self.path, &self.columns, row_index, row, &mut self.line);
        let written = checked.and_then(|()| {
            let out = self.out.as_mut().expect("checked above");
            out.write_all(self.line.as_bytes())
                .map_err(|source| OutputError::Io {
                    path: self.path.clone(),
                    source,
                })
        });
        let end = self.ends.last().copied().unwrap_or(0) + self.line.len() as u64;
        self.line.clear();
        if let Err(e) = written {
            self.give_up();
            return Err(e);
        }
        self.ends.push(end);
        Ok(())
    }

    /// Number of rows spooled.
    pub fn rows(&self) -> usize {
        self.ends.len()
    }

    fn give_up(&mut self) {
        if self.out.take().is_some() {
            let _ = std::fs::remove_file(&self.spool);
        }
    }

    /// Copy the spooled rows into `into`, in the order made or reversed, and remove the
    /// spool's file.
    fn copy_into(mut self, into: &mut impl std::io::Write, reversed: bool) -> std::io::Result<()> {
        use std::io::{Read, Seek, SeekFrom};
        let Some(out) = self.out.take() else {
            return Err(std::io::Error::other(
                "an earlier row was refused; the file was not written",
            ));
        };
        let copied = (|| {
            drop(out.into_inner().map_err(|e| e.into_error())?);
            let mut file = File::open(&self.spool)?;
            if !reversed {
                std::io::copy(&mut file, into)?;
                return Ok(());
            }
            // Backwards, a block of rows at a time (about 1 MB, at least one row).
            const BLOCK: u64 = 1 << 20;
            let start = |k: usize| if k == 0 { 0 } else { self.ends[k - 1] };
            let mut buf = Vec::new();
            let mut k = self.ends.len();
            while k > 0 {
                let end = self.ends[k - 1];
                let mut j = k - 1;
                while j > 0 && end - start(j - 1) <= BLOCK {
                    j -= 1;
                }
                let from = start(j);
                buf.resize((end - from) as usize, 0);
                file.seek(SeekFrom::Start(from))?;
                file.read_exact(&mut buf)?;
                for r in (j..k).rev() {
                    let (a, b) = ((start(r) - from) as usize, (self.ends[r] - from) as usize);
                    into.write_all(&buf[a..b])?;
                }
                k = j;
            }
            Ok(())
        })();
        let _ = std::fs::remove_file(&self.spool);
        copied
    }
}

impl Drop for RowSpool {
    fn drop(&mut self) {
        self.give_up();
    }
}

impl Drop for CsvWriter {
    fn drop(&mut self) {
        if self.out.take().is_some() {
            let _ = std::fs::remove_file(&self.partial);
        }
    }
}

/// Refuse an empty column list, an empty (blank) column name or a repeated one.
fn validate_columns(columns: &[String]) -> Result<(), OutputError> {
    if columns.is_empty() {
        return Err(OutputError::InvalidTable {
            reason: "a table needs at least one column".to_string(),
        });
    }
    for (i, name) in columns.iter().enumerate() {
        if name.trim().is_empty() {
            return Err(OutputError::InvalidTable {
                reason: format!("column {i} has an empty name"),
            });
        }
        if columns[..i].contains(name) {
            return Err(OutputError::InvalidTable {
                reason: format!("column name \"{name}\" is used twice"),
            });
        }
    }
    Ok(())
}

/// Shortest string that parses back to exactly `v` (see the module comment for the ranges).
#[cfg(test)]
fn format_round_trip(v: f64) -> String {
    let mut out = String::new();
    push_round_trip(&mut out, v);
    out
}

/// [`format_round_trip`] appended to `out`, character for character what
/// [`std_round_trip`] writes.
///
/// The digits come from zmij (Schubfach: the shortest digit string that parses back to `v`
/// and, of several, the nearest to it, which is what the standard library's Grisu with its
/// Dragon fallback gives), laid out here as `Display` and `LowerExp` lay them out. The
/// standard library's formatting was about 5 % of a Kubo sweep's instructions (issue 11);
/// the test `zmij_layout_is_the_standard_librarys` compares the two on a few million values.
fn push_round_trip(out: &mut String, v: f64) {
    if v == 0.0 || !v.is_finite() {
        // Zeros ("0", "-0") and the non-finite values that cells refuse before writing.
        std_round_trip(out, v);
        return;
    }
    let mut buffer = zmij::Buffer::new();
    let zmij_text = buffer.format_finite(v);
    if !may_be_halfway(v) {
        // zmij's own layout is the standard library's but for a ".0" after whole numbers in
        // its fixed notation (which covers 1e-4 <= |v| < 1e15, `Display`'s range here) and
        // the "+" of positive exponents: most cells need only these two edits.
        let fixed_range = (1e-4..1e15).contains(&v.abs());
        match zmij_text.bytes().rposition(|c| c == b'e') {
            None if fixed_range => {
                out.push_str(zmij_text.strip_suffix(".0").unwrap_or(zmij_text));
                return;
            }
            Some(i) if !fixed_range => {
                let (mantissa, exponent) = zmij_text.split_at(i + 1);
                out.push_str(mantissa);
                out.push_str(exponent.strip_prefix('+').unwrap_or(exponent));
                return;
            }
            _ => {}
        }
    }
    let Some(text) = round_trip_text(v, zmij_text.as_bytes()) else {
        // Not a layout this code knows: the standard library's text.
        std_round_trip(out, v);
        return;
    };
    match std::str::from_utf8(text.as_slice()) {
        Ok(t) => out.push_str(t),
        Err(_) => std_round_trip(out, v),
    }
}

/// Up to 32 ASCII bytes of a number's text, on the stack.
struct ShortText {
    bytes: [u8; 32],
    len: usize,
}

impl ShortText {
    fn push(&mut self, c: u8) {
        self.bytes[self.len] = c;
        self.len += 1;
    }

    fn extend(&mut self, cs: &[u8]) {
        self.bytes[self.len..self.len + cs.len()].copy_from_slice(cs);
        self.len += cs.len();
    }

    fn as_slice(&self) -> &[u8] {
        &self.bytes[..self.len]
    }
}

/// The standard library's layout of `v` ([`std_round_trip`]) from zmij's text of it; `None`
/// for a text this parser does not know.
fn round_trip_text(v: f64, zmij_text: &[u8]) -> Option<ShortText> {
    let (negative, text) = match zmij_text.split_first() {
        Some((b'-', rest)) => (true, rest),
        _ => (false, zmij_text),
    };
    let (mantissa, exponent) = match text.iter().position(|&c| c == b'e' || c == b'E') {
        Some(i) => {
            let (sign, digits) = match &text[i + 1..] {
                [b'-', rest @ ..] => (-1, rest),
                [b'+', rest @ ..] => (1, rest),
                rest => (1, rest),
            };
            if digits.is_empty() || digits.len() > 4 {
                return None;
            }
            let mut e = 0i32;
            for &c in digits {
                if !c.is_ascii_digit() {
                    return None;
                }
                e = 10 * e + i32::from(c - b'0');
            }
            (&text[..i], sign * e)
        }
        None => (text, 0),
    };
    // The digits without the point, and how many stood before it: v = 0.DIGITS x 10^(before
    // + exponent).
    let mut digits = [0u8; 32];
    let mut count = 0;
    let mut before = None;
    for &c in mantissa {
        match c {
            b'.' if before.is_none() => before = Some(count),
            b'0'..=b'9' if count < digits.len() => {
                digits[count] = c;
                count += 1;
            }
            _ => return None,
        }
    }
    let before = before.unwrap_or(count) as i32;
    let first = digits[..count].iter().take_while(|&&c| c == b'0').count();
    let mut last = count
        - digits[..count]
            .iter()
            .rev()
            .take_while(|&&c| c == b'0')
            .count();
    if first >= last || last - first > 17 {
        return None;
    }
    // v = d0.d1d2... x 10^power.
    let mut power = before + exponent - first as i32 - 1;
    // Where v lies exactly halfway between this digit string and the next one up, zmij
    // rounds to the even one and the standard library up: take the one up.
    let whole: u64 = digits[first..last]
        .iter()
        .fold(0, |d, &c| d * 10 + u64::from(c - b'0'));
    let place = power - (last - first) as i32 + 1;
    if halfway_above(v, 2 * u128::from(whole) + 1, place) {
        let mut i = last;
        loop {
            if i == first {
                // 99..9 + 1: a one and zeros, one power up.
                digits[first] = b'1';
                last = first + 1;
                power += 1;
                break;
            }
            i -= 1;
            if digits[i] == b'9' {
                digits[i] = b'0';
            } else {
                digits[i] += 1;
                break;
            }
        }
        while last > first + 1 && digits[last - 1] == b'0' {
            last -= 1;
        }
    }
    let significant = &digits[first..last];
    let mut out = ShortText {
        bytes: [0; 32],
        len: 0,
    };
    if negative {
        out.push(b'-');
    }
    if (1e-4..1e15).contains(&v.abs()) {
        // `Display`: every digit, no exponent, no trailing point (at most 23 bytes with the
        // sign: "0.000" and 17 digits; the exponent form below at most 24).
        if power < 0 {
            out.extend(b"0.");
            (0..-power - 1).for_each(|_| out.push(b'0'));
            out.extend(significant);
        } else {
            let whole = power as usize + 1;
            if significant.len() <= whole {
                out.extend(significant);
                (significant.len()..whole).for_each(|_| out.push(b'0'));
            } else {
                out.extend(&significant[..whole]);
                out.push(b'.');
                out.extend(&significant[whole..]);
            }
        }
    } else {
        // `LowerExp`: d.ddd e power, the point only with more than one digit.
        out.push(significant[0]);
        if significant.len() > 1 {
            out.push(b'.');
            out.extend(&significant[1..]);
        }
        out.push(b'e');
        if power < 0 {
            out.push(b'-');
        }
        let p = power.unsigned_abs();
        let mut started = false;
        for scale in [100, 10, 1] {
            let d = (p / scale) % 10;
            if d != 0 || started || scale == 1 {
                out.push(b'0' + d as u8);
                started = true;
            }
        }
    }
    Some(out)
}

/// Whether v could lie exactly halfway between two digit strings of at most 17 digits
/// ([`halfway_above`]): 2|v| = m 2^t with m odd must be an odd integer times 10^place, so
/// t = place, and m 5^-place < 2e17 + 1 needs place >= -24. Most computed values have
/// t near -50 and are ruled out by this test alone.
fn may_be_halfway(v: f64) -> bool {
    let (m, e) = binary_parts(v);
    m != 0 && e + 1 + m.trailing_zeros() as i32 >= -24
}

/// |v| = m 2^e exactly, with the integer significand m (< 2^53) and the exponent e.
fn binary_parts(v: f64) -> (u64, i32) {
    let bits = v.abs().to_bits();
    let biased = (bits >> 52) as i32;
    let fraction = bits & ((1u64 << 52) - 1);
    if biased == 0 {
        (fraction, -1074)
    } else {
        (fraction | (1u64 << 52), biased - 1075)
    }
}

/// Whether |v| = (odd / 2) x 10^place exactly: halfway between two digit strings of the
/// same length (`odd` = 2 D + 1 for the lower one, D).
fn halfway_above(v: f64, odd: u128, place: i32) -> bool {
    let (m, e) = binary_parts(v);
    if m == 0 {
        return false;
    }
    let zeros = m.trailing_zeros() as i32;
    let m_odd = u128::from(m >> zeros);
    // 2 |v| = m_odd 2^twos and odd x 10^place = odd 5^place 2^place: equal only if the
    // powers of two match and the odd parts do.
    let twos = e + 1 + zeros;
    if twos != place {
        return false;
    }
    let Some(fives) = 5u128.checked_pow(place.unsigned_abs()) else {
        return false;
    };
    if place >= 0 {
        odd.checked_mul(fives) == Some(m_odd)
    } else {
        m_odd.checked_mul(fives) == Some(odd)
    }
}

/// The standard library's shortest round-trip text of `v`: `Display` for 0 and
/// 1e-4 <= |v| < 1e15, `LowerExp` otherwise (the reference of [`push_round_trip`]).
fn std_round_trip(out: &mut String, v: f64) {
    let a = v.abs();
    // Writing to a String cannot fail.
    let _ = if a == 0.0 || (1e-4..1e15).contains(&a) {
        write!(out, "{v}")
    } else {
        write!(out, "{v:e}")
    };
}

/// A text cell as a CSV field, quoted when reading it back unquoted would change it.
fn csv_text(t: &str) -> String {
    let mut out = String::new();
    push_csv_text(&mut out, t);
    out
}

/// [`csv_text`] appended to `out`.
fn push_csv_text(out: &mut String, t: &str) {
    let needs_quotes = t.is_empty()
        || t.contains([',', '"', '\n', '\r'])
        || t.trim() != t
        || t.starts_with('\u{feff}')
        || t.parse::<f64>().is_ok();
    if needs_quotes {
        out.push('"');
        out.push_str(&t.replace('"', "\"\""));
        out.push('"');
    } else {
        out.push_str(t);
    }
}

fn push_csv_record(out: &mut String, fields: impl Iterator<Item = String>) {
    for (i, f) in fields.enumerate() {
        if i > 0 {
            out.push(',');
        }
        out.push_str(&f);
    }
    out.push('\n');
}

fn markdown_text(t: &str) -> String {
    t.replace('|', "\\|")
        .replace("\r\n", " ")
        .replace(['\n', '\r'], " ")
}

fn push_markdown_row(out: &mut String, cells: impl Iterator<Item = String>) {
    out.push('|');
    for c in cells {
        let _ = write!(out, " {c} |");
    }
    out.push('\n');
}

/// One parsed CSV field: its text and whether it was quoted (quoted fields are always text).
struct Field {
    text: String,
    quoted: bool,
}

/// Split CSV text into records; each record is returned with its 1-based starting line.
fn parse_records(path: &Path, text: &str) -> Result<Vec<(usize, Vec<Field>)>, OutputError> {
    let parse_err = |line: usize, reason: String| OutputError::Parse {
        path: path.to_path_buf(),
        line,
        reason,
    };
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let mut records = Vec::new();
    let mut chars = text.chars().peekable();
    let mut line = 1usize;
    while chars.peek().is_some() {
        let start_line = line;
        let mut fields = Vec::new();
        let mut end_of_record = false;
        while !end_of_record {
            let mut field = Field {
                text: String::new(),
                quoted: false,
            };
            // Leading blanks before an opening quote are allowed and dropped.
            while matches!(chars.peek(), Some(' ') | Some('\t')) {
                field.text.push(chars.next().unwrap_or(' '));
            }
            if chars.peek() == Some(&'"') {
                chars.next();
                field.quoted = true;
                field.text.clear();
                loop {
                    match chars.next() {
                        None => {
                            return Err(parse_err(
                                start_line,
                                "quoted field is not closed before the end of the file".to_string(),
                            ))
                        }
                        Some('"') if chars.peek() == Some(&'"') => {
                            chars.next();
                            field.text.push('"');
                        }
                        Some('"') => break,
                        Some(c) => {
                            if c == '\n' {
                                line += 1;
                            }
                            field.text.push(c);
                        }
                    }
                }
                while matches!(chars.peek(), Some(' ') | Some('\t')) {
                    chars.next();
                }
            }
            loop {
                match chars.next() {
                    None => {
                        end_of_record = true;
                        break;
                    }
                    Some(',') => break,
                    Some('\n') => {
                        line += 1;
                        end_of_record = true;
                        break;
                    }
                    Some('\r') if chars.peek() == Some(&'\n') => {}
                    Some(c) => {
                        if field.quoted {
                            return Err(parse_err(
                                line,
                                format!(
                                    "unexpected character '{c}' after closing quote of field {}",
                                    fields.len() + 1
                                ),
                            ));
                        }
                        field.text.push(c);
                    }
                }
            }
            fields.push(field);
        }
        let blank = fields.len() == 1 && !fields[0].quoted && fields[0].text.trim().is_empty();
        if !blank {
            records.push((start_line, fields));
        }
    }
    Ok(records)
}

/// Read a CSV file written by [`Table::write_csv`] or by hand / a spreadsheet.
///
/// The first non-blank record is the header. Unquoted fields are trimmed; an unquoted field that
/// parses as a finite `f64` becomes [`Cell::Num`], anything else [`Cell::Text`]; quoted fields are
/// always text. Blank lines are skipped. Errors name the file and line: unclosed quotes, a row
/// whose width differs from the header, an unquoted `NaN`/`inf`, an invalid header.
pub fn read_csv(path: impl AsRef<Path>) -> Result<Table, OutputError> {
    let path = path.as_ref();
    let text = std::fs::read_to_string(path).map_err(|source| OutputError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let mut records = parse_records(path, &text)?.into_iter();
    let (header_line, header) = records.next().ok_or_else(|| OutputError::Parse {
        path: path.to_path_buf(),
        line: 1,
        reason: "file is empty (no header row)".to_string(),
    })?;
    let names: Vec<String> = header
        .into_iter()
        .map(|f| {
            if f.quoted {
                f.text
            } else {
                f.text.trim().to_string()
            }
        })
        .collect();
    let mut table = Table::new(names).map_err(|e| OutputError::Parse {
        path: path.to_path_buf(),
        line: header_line,
        reason: format!("header: {e}"),
    })?;
    for (line, fields) in records {
        if fields.len() != table.columns.len() {
            return Err(OutputError::Parse {
                path: path.to_path_buf(),
                line,
                reason: format!(
                    "row has {} fields but the header has {}",
                    fields.len(),
                    table.columns.len()
                ),
            });
        }
        let mut row = Vec::with_capacity(fields.len());
        for (c, f) in fields.into_iter().enumerate() {
            if f.quoted {
                row.push(Cell::Text(f.text));
                continue;
            }
            let t = f.text.trim();
            match t.parse::<f64>() {
                Ok(v) if v.is_finite() => row.push(Cell::Num(v)),
                Ok(v) => {
                    return Err(OutputError::Parse {
                        path: path.to_path_buf(),
                        line,
                        reason: format!(
                            "column \"{}\": non-finite number {v} (\"{t}\")",
                            table.columns[c]
                        ),
                    })
                }
                Err(_) => row.push(Cell::Text(t.to_string())),
            }
        }
        table.rows.push(row);
    }
    Ok(table)
}

/// Compare two tables cell by cell for golden tests.
///
/// Columns must have the same names in the same order and the tables the same number of rows.
/// Two numbers match when `|actual - expected| <= abs_tol + rel_tol * |expected|`; text must be
/// equal; a number never matches text; NaN never matches (equal infinities do). Returns every
/// difference as a readable line (`column "dslr_max", row 3: expected 1.2345, actual 1.25 ...`),
/// the first 50 listed and the rest counted. Negative or non-finite tolerances are reported as a
/// difference rather than silently accepted.
pub fn compare_tables(
    expected: &Table,
    actual: &Table,
    rel_tol: f64,
    abs_tol: f64,
) -> Result<(), Vec<String>> {
    let mut diffs = Vec::new();
    if !(rel_tol >= 0.0 && rel_tol.is_finite() && abs_tol >= 0.0 && abs_tol.is_finite()) {
        return Err(vec![format!(
            "invalid tolerances rel_tol = {rel_tol}, abs_tol = {abs_tol} (must be finite and >= 0)"
        )]);
    }
    if expected.columns != actual.columns {
        diffs.push(format!(
            "columns differ: expected [{}], actual [{}]",
            expected.columns.join(", "),
            actual.columns.join(", ")
        ));
        return Err(diffs);
    }
    if expected.rows.len() != actual.rows.len() {
        diffs.push(format!(
            "row count differs: expected {}, actual {}",
            expected.rows.len(),
            actual.rows.len()
        ));
    }
    let mut n_diff = 0usize;
    for (r, (er, ar)) in expected.rows.iter().zip(&actual.rows).enumerate() {
        for (c, (e, a)) in er.iter().zip(ar).enumerate() {
            let msg = match (e, a) {
                (Cell::Num(e), Cell::Num(a)) => {
                    let tol = abs_tol + rel_tol * e.abs();
                    let ok = if e.is_finite() && a.is_finite() {
                        (a - e).abs() <= tol
                    } else {
                        e == a
                    };
                    (!ok).then(|| {
                        format!(
                            "expected {e}, actual {a} (|difference| {} > tolerance {tol})",
                            (a - e).abs()
                        )
                    })
                }
                (Cell::Text(e), Cell::Text(a)) => {
                    (e != a).then(|| format!("expected \"{e}\", actual \"{a}\""))
                }
                (Cell::Num(e), Cell::Text(a)) => {
                    Some(format!("expected number {e}, actual text \"{a}\""))
                }
                (Cell::Text(e), Cell::Num(a)) => {
                    Some(format!("expected text \"{e}\", actual number {a}"))
                }
            };
            if let Some(msg) = msg {
                n_diff += 1;
                if n_diff <= MAX_LISTED_DIFFERENCES {
                    diffs.push(format!(
                        "column \"{}\", row {r}: {msg}",
                        expected.columns[c]
                    ));
                }
            }
        }
    }
    if n_diff > MAX_LISTED_DIFFERENCES {
        diffs.push(format!(
            "... and {} more differing cells ({n_diff} in total)",
            n_diff - MAX_LISTED_DIFFERENCES
        ));
    }
    if diffs.is_empty() {
        Ok(())
    } else {
        Err(diffs)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_format_is_exact_and_short() {
        for v in [
            0.1,
            -0.0,
            1.0 / 3.0,
            1e-300,
            5e-324,
            f64::MAX,
            f64::MIN_POSITIVE,
            123456.789,
            1e15,
            9.99e-5,
        ] {
            let s = format_round_trip(v);
            assert_eq!(s.parse::<f64>().unwrap().to_bits(), v.to_bits(), "{s}");
        }
        assert_eq!(format_round_trip(0.1), "0.1");
        assert_eq!(format_round_trip(1e-7), "1e-7");
    }

    /// The zmij digits laid out by [`push_round_trip`] are the standard library's text,
    /// character for character: on random bit patterns (every exponent, subnormals), on
    /// values spread over the ranges the tables hold, and around the layout's boundaries
    /// (1e-4, 1e15) and the powers of ten.
    #[test]
    fn zmij_layout_is_the_standard_librarys() {
        let mut state = 0x9e37_79b9_7f4a_7c15_u64;
        let mut next = move || {
            // xorshift64*: a fixed stream, enough for coverage.
            state ^= state >> 12;
            state ^= state << 25;
            state ^= state >> 27;
            state.wrapping_mul(0x2545_f491_4f6c_dd1d)
        };
        let mut values: Vec<f64> = Vec::new();
        for _ in 0..1_000_000 {
            let v = f64::from_bits(next());
            if v.is_finite() {
                values.push(v);
            }
        }
        for _ in 0..1_000_000 {
            // Log-uniform over 1e-12 .. 1e18, both signs, and a short-digit variant.
            let u = (next() >> 11) as f64 / (1u64 << 53) as f64;
            let v = 10f64.powf(-12.0 + 30.0 * u);
            let v = if next() & 1 == 0 { v } else { -v };
            values.push(v);
            values.push((v * 1e3).round() / 1e3);
        }
        for p in -20..=20 {
            let t = 10f64.powi(p);
            let mut v = t;
            for _ in 0..3 {
                v = f64::from_bits(v.to_bits() - 1);
            }
            for _ in 0..7 {
                values.push(v);
                values.push(-v);
                v = f64::from_bits(v.to_bits() + 1);
            }
        }
        for _ in 0..1_000_000 {
            // Quarters, eighths and halves of large integers: where the exact value can lie
            // halfway between two 16- or 17-digit strings.
            let m = (next() >> 11) as f64;
            let shift = (next() % 8) as i32;
            values.push(m * 2f64.powi(-shift));
            values.push(-(m * 2f64.powi(-shift)));
            values.push(((next() >> 40) as f64) * 2f64.powi(-shift) * 1e-3);
        }
        values.extend([
            f64::from_bits(0x4313_d27d_a8ac_08c1),
            1e-4,
            1e15,
            9.999999999999999e14,
            0.5,
            1.0,
            123456.0,
            f64::MAX,
            f64::MIN_POSITIVE,
            5e-324,
            -5e-324,
            0.0,
            -0.0,
        ]);
        let (mut mine, mut reference) = (String::new(), String::new());
        for v in values {
            mine.clear();
            reference.clear();
            push_round_trip(&mut mine, v);
            std_round_trip(&mut reference, v);
            assert_eq!(mine, reference, "bits {:#018x}", v.to_bits());
        }
    }

    #[test]
    fn text_quoting() {
        assert_eq!(csv_text("plain"), "plain");
        assert_eq!(csv_text("a,b"), "\"a,b\"");
        assert_eq!(csv_text("say \"hi\""), "\"say \"\"hi\"\"\"");
        assert_eq!(csv_text("12"), "\"12\"");
        assert_eq!(csv_text("NaN"), "\"NaN\"");
        assert_eq!(csv_text(""), "\"\"");
    }
}
