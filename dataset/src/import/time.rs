//! Time columns: numbers of seconds, or ISO 8601 datetimes.

use chrono::{DateTime, NaiveDateTime};

use super::table::Cell;

/// Formats tried for datetimes without a zone (read as UTC).
const NAIVE_FORMATS: [&str; 4] = ["%Y-%m-%d %H:%M:%S%.f", "%Y-%m-%dT%H:%M:%S%.f", "%Y-%m-%d %H:%M", "%Y-%m-%dT%H:%M"];

/// Seconds of a time cell: a number as is, an ISO datetime as seconds since 1970 (UTC
/// where no zone is given); `None` if it is neither.
///
/// # Examples
/// ```
/// use feedlab_dataset::import::table::Cell;
/// use feedlab_dataset::import::time::seconds;
/// assert_eq!(seconds(&Cell::Text("0.25".into())), Some(0.25));
/// let a = seconds(&Cell::Text("2020-03-09 10:14:33".into())).unwrap();
/// let b = seconds(&Cell::Text("2020-03-09T10:14:34.5Z".into())).unwrap();
/// assert_eq!(b - a, 1.5);
/// assert_eq!(seconds(&Cell::Text("yesterday".into())), None);
/// ```
pub fn seconds(cell: &Cell) -> Option<f64> {
    if let Some(v) = cell.number() {
        return v.is_finite().then_some(v);
    }
    let Cell::Text(text) = cell else { return None };
    let text = text.trim();
    if let Ok(t) = DateTime::parse_from_rfc3339(text) {
        return Some(t.timestamp_micros() as f64 / 1e6);
    }
    NAIVE_FORMATS
        .iter()
        .find_map(|f| NaiveDateTime::parse_from_str(text, f).ok())
        .map(|t| t.and_utc().timestamp_micros() as f64 / 1e6)
}

/// Whether the cell is a datetime (rather than a number of seconds).
pub fn is_datetime(cell: &Cell) -> bool {
    cell.number().is_none() && seconds(cell).is_some()
}
