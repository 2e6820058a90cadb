//! A file read as a table of untyped cells, whatever its format, so that every check of
//! an import names the file, row and column the same way.

use std::path::{Path, PathBuf};

use crate::error::DatasetError;

/// One cell as read from the file.
#[derive(Debug, Clone, PartialEq)]
pub enum Cell {
    /// Empty (CSV) or null (Parquet).
    Missing,
    /// Text (every CSV cell, Parquet strings).
    Text(String),
    /// A number (Parquet numeric columns).
    Number(f64),
    /// A Parquet timestamp, microseconds since 1970.
    Timestamp(i64),
    /// A boolean (Parquet boolean columns).
    Bool(bool),
}

impl Cell {
    /// The cell as a number, if it is one (text is parsed).
    pub fn number(&self) -> Option<f64> {
        match self {
            Cell::Number(v) => Some(*v),
            Cell::Text(t) => t.trim().parse().ok(),
            Cell::Bool(b) => Some(f64::from(u8::from(*b))),
            Cell::Missing | Cell::Timestamp(_) => None,
        }
    }

    /// The cell as written, for messages.
    pub fn shown(&self) -> String {
        match self {
            Cell::Missing => "an empty cell".into(),
            Cell::Text(t) => format!("`{t}`"),
            Cell::Number(v) => format!("{v}"),
            Cell::Bool(b) => format!("{b}"),
            Cell::Timestamp(us) => format!("timestamp {us} µs"),
        }
    }
}

/// How rows are named in messages.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Numbering {
    /// CSV: the line in the file (the header is line 1).
    Line,
    /// Parquet: the data row, from 1.
    Row,
}

/// A file as a table.
#[derive(Debug, Clone)]
pub struct Table {
    /// The file.
    pub path: PathBuf,
    /// Column names.
    pub header: Vec<String>,
    /// Rows of cells, each as long as the header.
    pub rows: Vec<Vec<Cell>>,
    /// Line (CSV) or row (Parquet) number of each row.
    pub numbers: Vec<u64>,
    /// What those numbers are.
    pub numbering: Numbering,
    /// SHA-256 of the file's bytes, hex (for provenance).
    pub sha256: String,
}

impl Table {
    /// Where row `i` is, for messages: `line 7` or `row 7`.
    pub fn location(&self, i: usize) -> String {
        let number = self.numbers.get(i).map_or_else(|| format!("{} of the file", i + 1), u64::to_string);
        match self.numbering {
            Numbering::Line => format!("line {number}"),
            Numbering::Row => format!("row {number}"),
        }
    }

    /// The index of column `name`.
    pub fn column(&self, name: &str) -> Option<usize> {
        self.header.iter().position(|h| h == name)
    }

    /// An error about the cell at row `i`, column `c`.
    pub fn cell_error(&self, i: usize, c: usize, problem: impl Into<String>) -> DatasetError {
        let column = self.header.get(c).cloned().unwrap_or_else(|| format!("#{}", c + 1));
        DatasetError::Cell { path: self.path.clone(), location: self.location(i), column, problem: problem.into() }
    }

    /// An error about the whole file.
    pub fn error(&self, problem: impl Into<String>) -> DatasetError {
        DatasetError::invalid(&self.path, problem)
    }
}

/// Reads `path` as CSV or Parquet, by its extension (`.parquet`, `.pq`: Parquet); the
/// file is read once, for both its content and its hash.
pub fn read(path: &Path, delimiter: Option<u8>) -> Result<Table, DatasetError> {
    let parquet =
        path.extension().and_then(|e| e.to_str()).is_some_and(|e| e.eq_ignore_ascii_case("parquet") || e.eq_ignore_ascii_case("pq"));
    let bytes = std::fs::read(path).map_err(DatasetError::io(path))?;
    let sha256 = crate::store::hex_digest(&bytes);
    let mut table = if parquet { super::parquet_table::read(path, bytes)? } else { super::csv_table::read(path, &bytes, delimiter)? };
    table.sha256 = sha256;
    if table.rows.is_empty() {
        return Err(table.error("no data rows (an empty file, or a header only)"));
    }
    Ok(table)
}
