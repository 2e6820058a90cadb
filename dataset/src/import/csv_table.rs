//! CSV files with any single-byte delimiter, sniffed from the header when not given.

use std::path::Path;

use super::table::{Cell, Numbering, Table};
use crate::error::DatasetError;

/// Delimiters tried when none is given, most common first.
const CANDIDATES: [u8; 4] = [b',', b';', b'\t', b'|'];

/// The candidate delimiter that occurs most often in `header_line` (`,` if none does).
///
/// # Examples
/// ```
/// use feedlab_dataset::import::csv_table::sniff;
/// assert_eq!(sniff("time;a;b"), b';');
/// assert_eq!(sniff("time,a"), b',');
/// assert_eq!(sniff("only"), b',');
/// ```
pub fn sniff(header_line: &str) -> u8 {
    let count = |d: u8| header_line.bytes().filter(|&b| b == d).count();
    CANDIDATES.into_iter().fold(b',', |best, d| if count(d) > count(best) { d } else { best })
}

/// Parses `bytes`, the content of the CSV file `path`, whose first line is the header.
pub fn read(path: &Path, bytes: &[u8], delimiter: Option<u8>) -> Result<Table, DatasetError> {
    let text = std::str::from_utf8(bytes).map_err(|e| DatasetError::invalid(path, format!("not UTF-8 text ({e})")))?;
    let first_line = text.lines().next().unwrap_or("");
    if first_line.trim().is_empty() {
        return Err(DatasetError::invalid(path, "empty file (no header line)"));
    }
    let delimiter = delimiter.unwrap_or_else(|| sniff(first_line));
    // `flexible` so that a ragged row reaches our own check, which names the line.
    let mut reader = csv::ReaderBuilder::new().delimiter(delimiter).flexible(true).has_headers(true).from_reader(text.as_bytes());
    let csv_error = |e: csv::Error| DatasetError::invalid(path, format!("malformed CSV ({e})"));
    let header: Vec<String> = reader.headers().map_err(csv_error)?.iter().map(|h| h.trim().to_string()).collect();
    if let Some(dup) = header.iter().enumerate().find_map(|(i, h)| header.iter().take(i).any(|x| x == h).then_some(h)) {
        return Err(DatasetError::invalid(path, format!("column `{dup}` appears twice in the header")));
    }
    let mut rows = Vec::new();
    let mut numbers = Vec::new();
    for record in reader.records() {
        let record = record.map_err(csv_error)?;
        let line = record.position().map_or(0, |p| p.line());
        if record.len() == 1 && record.get(0).is_some_and(|f| f.trim().is_empty()) {
            continue; // A blank line.
        }
        if record.len() != header.len() {
            return Err(DatasetError::Cell {
                path: path.to_path_buf(),
                location: format!("line {line}"),
                column: header.get(record.len().min(header.len().saturating_sub(1))).cloned().unwrap_or_default(),
                problem: format!(
                    "a ragged row: {} fields, the header has {} (delimiter `{}`)",
                    record.len(),
                    header.len(),
                    char::from(delimiter)
                ),
            });
        }
        rows.push(record.iter().map(|f| if f.trim().is_empty() { Cell::Missing } else { Cell::Text(f.trim().to_string()) }).collect());
        numbers.push(line);
    }
    Ok(Table { path: path.to_path_buf(), header, rows, numbers, numbering: Numbering::Line, sha256: String::new() })
}
