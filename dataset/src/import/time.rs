//! Time columns: numbers of seconds, or ISO 8601 datetimes.

use chrono::{DateTime, NaiveDateTime};

use super::table::Cell;

/// Formats tried for datetimes without a zone (read as UTC).
const NAIVE_FORMATS: [&str; 4] = ["%Y-%m-%d %H:%M:%S%.f", "%Y-%m-%dT%H:%M:%S%.f", "%Y-%m-%d %H:%M", "%Y-%m-%dT%H:%M"];

/// Microseconds since 1970 of a datetime cell: an ISO 8601 string (UTC where no zone is
/// given) or a Parquet timestamp; `None` otherwise. Kept as integers so that offsets from
/// a file's first row are exact.
///
/// # Examples
/// ```
/// use feedlab_dataset::import::table::Cell;
/// use feedlab_dataset::import::time::datetime_micros;
/// let a = datetime_micros(&Cell::Text("2020-03-09 10:14:33".into())).unwrap();
/// let b = datetime_micros(&Cell::Text("2020-03-09T10:14:34.5Z".into())).unwrap();
/// assert_eq!(b - a, 1_500_000);
/// assert_eq!(datetime_micros(&Cell::Text("yesterday".into())), None);
/// assert_eq!(datetime_micros(&Cell::Text("0.25".into())), None);
/// ```
pub fn datetime_micros(cell: &Cell) -> Option<i64> {
    let text = match cell {
        Cell::Timestamp(us) => return Some(*us),
        Cell::Text(t) => t.trim(),
        _ => return None,
    };
    if let Ok(t) = DateTime::parse_from_rfc3339(text) {
        return Some(t.timestamp_micros());
    }
    NAIVE_FORMATS.iter().find_map(|f| NaiveDateTime::parse_from_str(text, f).ok()).map(|t| t.and_utc().timestamp_micros())
}

/// Seconds of a numeric time cell (`None` for anything else, NaN and infinities included).
pub fn numeric_seconds(cell: &Cell) -> Option<f64> {
    cell.number().filter(|v| v.is_finite())
}
