//! `feedlab import`: labelled multivariate time series from CSV or Parquet files into a
//! series dataset ([`crate::series`]).
//!
//! Each file is one execution or one continuous series. Which rows detectors may be
//! fitted on is decided here, once: whole anomaly-free files (a glob), or the first N
//! rows of each file. Every malformed value is reported with its file, row (CSV: line)
//! and column.

pub mod csv_table;
pub mod parquet_table;
pub mod resample;
pub mod table;
pub mod time;

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::error::DatasetError;
use crate::manifest::ChannelSpec;
use crate::series::{
    ImportedFile, SERIES_FORMAT_VERSION, SERIES_KIND, Series, SeriesCounts, SeriesDataset, SeriesManifest, TEST_SET, TRAIN_SET,
};
use resample::Rows;
use table::{Cell, Table};

/// How normal training rows are told from test rows.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Split {
    /// Files whose path or name matches this glob are anomaly-free training files; the
    /// others are test files.
    TrainFiles(String),
    /// The first N rows of every file are training rows, the rest test rows.
    TrainRows(usize),
}

/// What to import and how, as given.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ImportParams {
    /// The files, in order.
    pub inputs: Vec<PathBuf>,
    /// CSV delimiter; sniffed from the header line when `None`.
    pub delimiter: Option<char>,
    /// Time column (seconds or ISO datetimes); rows are `1 / rate_hz` apart when `None`.
    pub time_column: Option<String>,
    /// Signal columns; `None`: every column (other than time, label and change point)
    /// whose first value is a number.
    pub signals: Option<Vec<String>>,
    /// Label column: 0/1 (or false/true) per row. Training files matched by
    /// [`Split::TrainFiles`] may lack it (all normal).
    pub label_column: String,
    /// Change-point column (0/1 per row), if any (training files may lack it).
    pub change_point_column: Option<String>,
    /// Sampling rate, Hz; `None`: the first file's median rate (1 Hz without a time
    /// column). Files sampled unevenly or at another rate are resampled to it.
    pub rate_hz: Option<f64>,
    /// The training/test split.
    pub split: Split,
}

/// Import parameters checked once; trusted by [`import`].
#[derive(Debug, Clone)]
pub struct CheckedImport {
    params: ImportParams,
    delimiter: Option<u8>,
    train_glob: Option<glob::Pattern>,
}

impl ImportParams {
    /// Checks the parameters on their own (the files are checked when read).
    pub fn check(self) -> Result<CheckedImport, DatasetError> {
        let bad = |m: String| Err(DatasetError::Options(m));
        if self.inputs.is_empty() {
            return bad("no input file given".into());
        }
        let delimiter = match self.delimiter {
            None => None,
            Some(d) if d.is_ascii() && d != '"' && d != '\n' => Some(d as u8),
            Some(d) => return bad(format!("delimiter `{d}`: must be one ASCII character other than a quote or newline")),
        };
        if let Some(r) = self.rate_hz
            && !(r.is_finite() && r > 0.0)
        {
            return bad(format!("rate {r} Hz: must be a positive number"));
        }
        let train_glob = match &self.split {
            Split::TrainFiles(g) => Some(glob::Pattern::new(g).map_err(|e| DatasetError::Options(format!("--train-files `{g}`: {e}")))?),
            Split::TrainRows(0) => return bad("--train-rows must be at least 1".into()),
            Split::TrainRows(_) => None,
        };
        Ok(CheckedImport { params: self, delimiter, train_glob })
    }
}

impl CheckedImport {
    fn is_train_file(&self, path: &Path) -> bool {
        self.train_glob.as_ref().is_some_and(|g| g.matches_path(path) || path.file_name().is_some_and(|n| g.matches(&n.to_string_lossy())))
    }
}

/// The columns of one file, by role.
struct Layout {
    time: Option<usize>,
    label: Option<usize>,
    change_point: Option<usize>,
    signals: Vec<usize>,
}

fn layout(table: &Table, params: &ImportParams, train_file: bool) -> Result<Layout, DatasetError> {
    let find = |name: &str, what: &str| {
        table.column(name).ok_or_else(|| table.error(format!("no {what} column `{name}` (columns: {})", table.header.join(", "))))
    };
    let time = params.time_column.as_deref().map(|n| find(n, "time")).transpose()?;
    // Anomaly-free training files may come without labels or change points.
    let label = if train_file { table.column(&params.label_column) } else { Some(find(&params.label_column, "label")?) };
    let change_point = match params.change_point_column.as_deref() {
        Some(n) if train_file => table.column(n),
        Some(n) => Some(find(n, "change-point")?),
        None => None,
    };
    let roles = [time, label, change_point];
    let signals = match &params.signals {
        Some(names) => names.iter().map(|n| find(n, "signal")).collect::<Result<Vec<_>, _>>()?,
        None => (0..table.header.len())
            .filter(|c| !roles.contains(&Some(*c)) && table.header[*c] != params.label_column)
            .filter(|&c| table.rows[0][c].number().is_some())
            .collect(),
    };
    if signals.is_empty() {
        return Err(table.error("no signal column (no numeric column besides time, label and change point)"));
    }
    Ok(Layout { time, label, change_point, signals })
}

fn flag(table: &Table, i: usize, c: usize, what: &str) -> Result<bool, DatasetError> {
    match &table.rows[i][c] {
        Cell::Bool(b) => Ok(*b),
        Cell::Text(t) if t.eq_ignore_ascii_case("true") => Ok(true),
        Cell::Text(t) if t.eq_ignore_ascii_case("false") => Ok(false),
        cell => match cell.number() {
            Some(0.0) => Ok(false),
            Some(1.0) => Ok(true),
            _ => Err(table.cell_error(i, c, format!("{what} must be 0 or 1, found {}", cell.shown()))),
        },
    }
}

/// Parses every row of `table`: times (s), signal values, labels. `rate_hz` spaces rows
/// without a time column.
fn parse(table: &Table, layout: &Layout, rate_hz: f64) -> Result<Rows, DatasetError> {
    let n = table.rows.len();
    let mut rows = Rows {
        time_s: Vec::with_capacity(n),
        values: Vec::with_capacity(n),
        anomalous: Vec::with_capacity(n),
        change_point: Vec::with_capacity(n),
    };
    let datetimes = layout.time.is_some_and(|c| time::datetime_micros(&table.rows[0][c]).is_some());
    let mut t0_us = None;
    for i in 0..n {
        let row = &table.rows[i];
        let t = match layout.time {
            None => i as f64 / rate_hz,
            Some(c) => {
                let cell = &row[c];
                let kind = if datetimes { "an ISO datetime like the first row's" } else { "a number of seconds" };
                let bad = || table.cell_error(i, c, format!("time must be {kind}, found {}", cell.shown()));
                if datetimes {
                    // Datetimes count from the file's first row, in exact microseconds.
                    let us = time::datetime_micros(cell).ok_or_else(bad)?;
                    (us - *t0_us.get_or_insert(us)) as f64 / 1e6
                } else {
                    time::numeric_seconds(cell).ok_or_else(bad)?
                }
            }
        };
        if let (Some(c), Some(&prev)) = (layout.time, rows.time_s.last())
            && t <= prev
        {
            return Err(table.cell_error(i, c, format!("time {t} s does not increase (previous row: {prev} s)")));
        }
        let mut values = Vec::with_capacity(layout.signals.len());
        for &c in &layout.signals {
            let cell = &row[c];
            let v = cell.number().ok_or_else(|| table.cell_error(i, c, format!("not a number: {}", cell.shown())))?;
            if !v.is_finite() {
                return Err(table.cell_error(i, c, format!("{v} is not a finite signal value")));
            }
            values.push(v);
        }
        rows.time_s.push(t);
        rows.values.push(values);
        rows.anomalous.push(match layout.label {
            Some(c) => flag(table, i, c, "the label")?,
            None => false,
        });
        rows.change_point.push(match layout.change_point {
            Some(c) => flag(table, i, c, "the change point")?,
            None => false,
        });
    }
    Ok(rows)
}

fn part(rows: &Rows, range: std::ops::Range<usize>) -> Rows {
    Rows {
        time_s: rows.time_s[range.clone()].to_vec(),
        values: rows.values[range.clone()].to_vec(),
        anomalous: rows.anomalous[range.clone()].to_vec(),
        change_point: rows.change_point[range].to_vec(),
    }
}

/// The largest input file `import` reads, and the most it reads in all: files are read
/// whole and the parsed cells take about 7 times a CSV's size (116 MB for a 17.6 MB CSV,
/// measured), so 2 GiB of input needs about 14 GB of memory. Larger data: import it in
/// several datasets.
pub const MAX_FILE_BYTES: u64 = 1 << 30;
/// See [`MAX_FILE_BYTES`].
pub const MAX_TOTAL_BYTES: u64 = 2 << 30;

/// Refuses, before reading anything, inputs too large to hold in memory.
fn check_sizes(inputs: &[PathBuf]) -> Result<(), DatasetError> {
    let mut total = 0;
    for path in inputs {
        let size = std::fs::metadata(path).map_err(DatasetError::io(path))?.len();
        if size > MAX_FILE_BYTES {
            return Err(DatasetError::invalid(
                path,
                format!("{size} bytes: larger than the {MAX_FILE_BYTES} bytes `import` reads per file (files are read whole; split it)"),
            ));
        }
        total += size;
    }
    if total > MAX_TOTAL_BYTES {
        return Err(DatasetError::Options(format!(
            "the {} input files hold {total} bytes: more than the {MAX_TOTAL_BYTES} one import reads (about 7 bytes of memory per byte of CSV); import them as several datasets",
            inputs.len()
        )));
    }
    Ok(())
}

/// Reads, checks and splits every input file into a series dataset (not yet written;
/// see [`crate::series_store::write`]).
pub fn import(checked: &CheckedImport) -> Result<SeriesDataset, DatasetError> {
    let params = &checked.params;
    check_sizes(&params.inputs)?;
    let mut series: Vec<Series> = Vec::new();
    let mut inputs = Vec::new();
    let mut channels: Option<(Vec<String>, PathBuf)> = None;
    let mut rate_hz = params.rate_hz;
    for path in &params.inputs {
        let table = table::read(path, checked.delimiter)?;
        let train_file = checked.is_train_file(path);
        let layout = layout(&table, params, train_file)?;
        let names: Vec<String> = layout.signals.iter().map(|&c| table.header[c].clone()).collect();
        match &channels {
            None => channels = Some((names.clone(), path.clone())),
            Some((first, first_path)) if *first != names => {
                return Err(table.error(format!(
                    "signal columns {} differ from {}'s {} (name them with --signals)",
                    names.join(","),
                    first_path.display(),
                    first.join(",")
                )));
            }
            Some(_) => {}
        }
        let rows = parse(&table, &layout, rate_hz.unwrap_or(1.0))?;
        let file_rate = match layout.time {
            None => rate_hz.unwrap_or(1.0),
            Some(_) => median_rate(&table, &rows)?,
        };
        let rate = *rate_hz.get_or_insert(file_rate);
        let name = path.display().to_string();
        let parts: Vec<(&str, Rows)> = match &params.split {
            Split::TrainFiles(_) if train_file => {
                if let Some(i) = rows.anomalous.iter().position(|&a| a) {
                    let c = layout.label.unwrap_or(0);
                    return Err(table.cell_error(i, c, "labelled anomalous in a file that --train-files names as anomaly-free"));
                }
                vec![(TRAIN_SET, rows)]
            }
            Split::TrainFiles(_) => vec![(TEST_SET, rows)],
            Split::TrainRows(n) => {
                let n = *n;
                if n + 2 > rows.time_s.len() {
                    return Err(table.error(format!("--train-rows {n} leaves fewer than 2 test rows of the file's {}", rows.time_s.len())));
                }
                if let Some(i) = rows.anomalous[..n].iter().position(|&a| a) {
                    let c = layout.label.unwrap_or(0);
                    return Err(table.cell_error(
                        i,
                        c,
                        format!("labelled anomalous within the first {n} rows (--train-rows: training rows must be normal)"),
                    ));
                }
                vec![(TRAIN_SET, part(&rows, 0..n)), (TEST_SET, part(&rows, n..rows.time_s.len()))]
            }
        };
        let sets: Vec<&str> = parts.iter().map(|(s, _)| *s).collect();
        for (set, rows) in parts {
            let rows =
                if rows.time_s.len() >= 2 && !resample::is_even(&rows.time_s, rate) { resample::resample(&rows, rate) } else { rows };
            series.push(Series {
                series_id: series.len() as u32,
                file: name.clone(),
                set: set.to_string(),
                time_s: rows.time_s,
                values: rows.values,
                anomalous: rows.anomalous,
                change_point: rows.change_point,
            });
        }
        inputs.push(ImportedFile { path: name, sha256: table.sha256.clone(), rows: table.rows.len(), sets: sets.join("+") });
    }
    if !series.iter().any(|s| s.set == TRAIN_SET) {
        return Err(DatasetError::Options(format!("no training data: no input matches --train-files {:?}", params.split)));
    }
    // A dataset of training series only is recordings of normal operation: `feedlab
    // train` fits a model to deploy on it; a study needs test series and says so.
    let (names, _) = channels.ok_or_else(|| DatasetError::Options("no input file given".into()))?;
    let manifest = SeriesManifest {
        kind: SERIES_KIND.into(),
        format_version: SERIES_FORMAT_VERSION,
        generator: format!("feedlab-dataset {}", env!("CARGO_PKG_VERSION")),
        inputs,
        options: serde_json::to_value(params).map_err(|e| DatasetError::Options(format!("options: {e}")))?,
        sample_rate_hz: rate_hz.unwrap_or(1.0),
        channels: names
            .iter()
            .map(|n| ChannelSpec { name: n.clone(), unit: String::new(), description: format!("imported column `{n}`") })
            .collect(),
        counts: SeriesCounts::of(&series),
        content_sha256: Default::default(),
    };
    Ok(SeriesDataset { dir: PathBuf::new(), manifest, series })
}

fn median_rate(table: &Table, rows: &Rows) -> Result<f64, DatasetError> {
    resample::median_rate_hz(&rows.time_s).ok_or_else(|| table.error("one row only: the sampling rate cannot be told"))
}
