//! The scores file an external detector writes for `feedlab evaluate`: one row per scored
//! step of every test execution of every fold.
//!
//! Columns (integers of any width, floats of 32 or 64 bits, so pandas' defaults do):
//! `fold` and `execution_id` as in the folds file ([`crate::folds_file`]; an execution
//! is scored in its study fold and, if normal, in the cross-fit folds that test it, a
//! set of rows per (fold, execution)), `time_s` the
//! step's time copied from the dataset, `margin` (higher is more anomalous; `-inf` for
//! never alarms), and optionally `threshold`, the detector's own per-step threshold
//! (its alarm is then `margin - threshold > 0`). Rows of one execution come in time
//! order; every step the study scores must be there, and nothing else.
//!
//! A file that breaks any of that is refused, naming the row (counted from 0, as pandas
//! does) and the column.

use crate::error::DatasetError;
use crate::parquet_io::Columns;
use arrow_array::{Array, Float64Array, Int64Array};
use std::collections::BTreeMap;
use std::path::Path;

/// The largest scores file read (it is read whole).
pub const MAX_FILE_BYTES: u64 = 1 << 30;

/// How close, s, a row's time must be to a step of the dataset to be that step (far
/// below any sampling interval; allows a detector that keeps times as float32).
pub const TIME_TOLERANCE_S: f64 = 1e-4;

/// The steps a study scores: for every (fold, test execution of that fold), the times of
/// its scored steps (increasing).
#[derive(Debug, Clone, Default)]
pub struct Expected {
    /// Number of folds (`fold` runs from 0 to this less 1), cross-fit folds included.
    pub folds: u32,
    /// Per (fold, execution id): step times in s.
    pub executions: BTreeMap<(u32, u32), Vec<f64>>,
    /// Per cross-fit fold, the study fold whose c it chooses.
    pub calibrates: BTreeMap<u32, u32>,
}

impl Expected {
    /// The folds that score execution `id`.
    fn folds_of(&self, id: u32) -> Vec<u32> {
        self.executions.keys().filter(|(_, e)| *e == id).map(|(f, _)| *f).collect()
    }
}

/// An external detector's margins, aligned with [`Expected`]'s step times.
#[derive(Debug, Clone, PartialEq)]
pub struct ExternalScores {
    /// Per (fold, execution id): one margin per expected step (less the detector's own
    /// threshold when the file has one).
    pub margins: BTreeMap<(u32, u32), Vec<f64>>,
    /// Whether the file gave its own per-step threshold.
    pub own_threshold: bool,
}

struct Row<'a> {
    path: &'a Path,
    row: usize,
}

impl Row<'_> {
    fn error(&self, column: &str, problem: impl Into<String>) -> DatasetError {
        DatasetError::Cell {
            path: self.path.to_path_buf(),
            location: format!("row {}", self.row),
            column: column.to_string(),
            problem: problem.into(),
        }
    }

    fn int(&self, array: &Int64Array, column: &str) -> Result<i64, DatasetError> {
        if array.is_null(self.row) {
            return Err(self.error(column, "empty (null)"));
        }
        Ok(array.value(self.row))
    }

    fn float(&self, array: &Float64Array, column: &str) -> Result<f64, DatasetError> {
        if array.is_null(self.row) {
            return Err(self.error(column, "empty (null; pandas writes NaN as null)"));
        }
        let v = array.value(self.row);
        if v.is_nan() {
            return Err(self.error(column, "NaN"));
        }
        Ok(v)
    }
}

/// Where each (fold, execution)'s rows have got to: the last step index and its row.
type Progress = BTreeMap<(u32, u32), (usize, usize)>;

/// Reads and checks the scores file at `path` against the steps `expected`.
pub fn read(path: &Path, expected: &Expected) -> Result<ExternalScores, DatasetError> {
    let size = std::fs::metadata(path).map_err(DatasetError::io(path))?.len();
    if size > MAX_FILE_BYTES {
        return Err(DatasetError::invalid(
            path,
            format!("{size} bytes: larger than the {MAX_FILE_BYTES} bytes a scores file may hold (it is read whole)"),
        ));
    }
    let bytes = bytes::Bytes::from(std::fs::read(path).map_err(DatasetError::io(path))?);
    let columns = Columns::from_bytes(path, bytes)?;
    let fold = columns.ints("fold")?;
    let execution = columns.ints("execution_id")?;
    let time = columns.floats("time_s")?;
    let margin = columns.floats("margin")?;
    let threshold = columns.has("threshold").then(|| columns.floats("threshold")).transpose()?;
    let mut margins: BTreeMap<(u32, u32), Vec<Option<f64>>> =
        expected.executions.iter().map(|(key, times)| (*key, vec![None; times.len()])).collect();
    let mut progress = Progress::new();
    for row in 0..columns.rows() {
        let at = Row { path, row };
        let (key, step) = locate(&at, expected, &fold, &execution, &time, &mut progress)?;
        let mut m = at.float(&margin, "margin")?;
        if let Some(threshold) = &threshold {
            let t = at.float(threshold, "threshold")?;
            if !t.is_finite() {
                return Err(at.error("threshold", format!("{t}: a threshold must be finite (a margin of -inf never alarms)")));
            }
            m -= t;
        }
        if let Some(slot) = margins.get_mut(&key).and_then(|v| v.get_mut(step)) {
            *slot = Some(m);
        }
    }
    let margins = complete(path, expected, margins)?;
    Ok(ExternalScores { margins, own_threshold: threshold.is_some() })
}

/// The (fold, execution) and step index of row `at`, checking its fold, execution, time
/// and order.
fn locate(
    at: &Row,
    expected: &Expected,
    fold: &Int64Array,
    execution: &Int64Array,
    time: &Float64Array,
    progress: &mut Progress,
) -> Result<((u32, u32), usize), DatasetError> {
    let f = at.int(fold, "fold")?;
    let Some(f) = u32::try_from(f).ok().filter(|&f| f < expected.folds) else {
        return Err(at.error("fold", format!("{f}: the study's folds are 0 to {}", i64::from(expected.folds) - 1)));
    };
    let raw_id = at.int(execution, "execution_id")?;
    let unknown =
        || at.error("execution_id", format!("{raw_id} is not a test execution of this study (the folds file lists them with role `test`)"));
    let id = u32::try_from(raw_id).map_err(|_| unknown())?;
    // One lookup per row; the scan of every (fold, execution) only to word an error.
    let Some(times) = expected.executions.get(&(f, id)) else {
        let folds: Vec<String> = expected.folds_of(id).iter().map(u32::to_string).collect();
        if folds.is_empty() {
            return Err(unknown());
        }
        return Err(at.error("fold", format!("{f}: execution {id} is tested in fold {}, not in fold {f}", folds.join(", "))));
    };
    let t = at.float(time, "time_s")?;
    let step = nearest(times, t).ok_or_else(|| {
        let span = match (times.first(), times.last()) {
            (Some(a), Some(b)) => format!("its scored steps run from {a} to {b} s"),
            _ => "it has no scored step".to_string(),
        };
        at.error(
            "time_s",
            format!("{t} s is not a scored step of execution {id} (the feeding window, phases approach and retreat: {span})"),
        )
    })?;
    if let Some(&(last, last_row)) = progress.get(&(f, id)) {
        if step == last {
            return Err(at.error("time_s", format!("{t} s of execution {id} is duplicated (also row {last_row})")));
        }
        if step < last {
            let before = times.get(last).copied().unwrap_or(f64::NAN);
            return Err(at.error(
                "time_s",
                format!("{t} s of execution {id} comes after {before} s (row {last_row}): rows of an execution must be in time order"),
            ));
        }
    }
    progress.insert((f, id), (step, at.row));
    Ok(((f, id), step))
}

/// The index of the time in `times` (increasing) within [`TIME_TOLERANCE_S`] of `t`.
fn nearest(times: &[f64], t: f64) -> Option<usize> {
    let i = times.partition_point(|&x| x < t);
    let off = |k: usize| times.get(k).map_or(f64::INFINITY, |x| (x - t).abs());
    [i.checked_sub(1), Some(i)].into_iter().flatten().filter(|&k| off(k) <= TIME_TOLERANCE_S).min_by(|&a, &b| off(a).total_cmp(&off(b)))
}

/// Every expected step's margin, or an error naming the first (fold, execution) with
/// steps missing.
fn complete(
    path: &Path,
    expected: &Expected,
    margins: BTreeMap<(u32, u32), Vec<Option<f64>>>,
) -> Result<BTreeMap<(u32, u32), Vec<f64>>, DatasetError> {
    let lacking: Vec<((u32, u32), usize)> =
        margins.iter().map(|(key, v)| (*key, v.iter().filter(|m| m.is_none()).count())).filter(|(_, n)| *n > 0).collect();
    if let Some(&((fold, id), missing)) = lacking.first() {
        let times = expected.executions.get(&(fold, id)).map_or(&[][..], Vec::as_slice);
        let first = margins
            .get(&(fold, id))
            .and_then(|v| v.iter().position(Option::is_none))
            .and_then(|i| times.get(i))
            .copied()
            .unwrap_or(f64::NAN);
        let cross_fit = expected.calibrates.get(&fold).map_or_else(String::new, |of| format!(", a cross-fit fold choosing fold {of}'s c"));
        let what = if missing == times.len() {
            format!("execution {id} (fold {fold}{cross_fit}) has no rows")
        } else {
            format!(
                "execution {id} (fold {fold}{cross_fit}): {missing} of its {} scored steps have no row, the first at {first} s",
                times.len()
            )
        };
        let others =
            if lacking.len() > 1 { format!("; {} (fold, execution) pairs in all lack steps", lacking.len()) } else { String::new() };
        let hint = if cross_fit.is_empty() {
            ""
        } else {
            "; a folds file written before 2026-12-23 has no cross-fit folds: write it again with `feedlab folds` and score every fold it lists"
        };
        return Err(DatasetError::invalid(
            path,
            format!("{what}{others} (every step of every test execution of every fold needs a margin{hint})"),
        ));
    }
    Ok(margins.into_iter().map(|(key, v)| (key, v.into_iter().flatten().collect())).collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::parquet_io::write_columns;
    use arrow_array::{ArrayRef, Float32Array, StringArray};
    use arrow_schema::{DataType, Field};
    use std::sync::Arc;

    /// Execution 1 tested in fold 0 at 0, 0.05 and 0.1 s; execution 2 in fold 1 at 0 and
    /// 0.05 s; fold 2 a cross-fit of fold 0 that tests nothing (see the cross-fit test).
    fn expected() -> Expected {
        Expected {
            folds: 3,
            executions: BTreeMap::from([((0, 1), vec![0.0, 0.05, 0.1]), ((1, 2), vec![0.0, 0.05])]),
            calibrates: BTreeMap::from([(2, 0)]),
        }
    }

    type Rows = Vec<(i64, i64, f64, f64)>;
    /// A bad-file case: its name, how it spoils good rows, and what the error must say.
    type Case = (&'static str, Box<dyn Fn(&mut Rows)>, &'static [&'static str]);

    fn good() -> Rows {
        vec![(0, 1, 0.0, 1.0), (0, 1, 0.05, 2.0), (0, 1, 0.1, 3.0), (1, 2, 0.0, -1.0), (1, 2, 0.05, f64::NEG_INFINITY)]
    }

    /// Writes `rows` as pandas would (int64 and float64), plus `extra` columns.
    fn file(dir: &Path, rows: &Rows, extra: Vec<(Field, ArrayRef)>) -> std::path::PathBuf {
        let path = dir.join("scores.parquet");
        let mut columns: Vec<(Field, ArrayRef)> = vec![
            (Field::new("fold", DataType::Int64, false), Arc::new(Int64Array::from(rows.iter().map(|r| r.0).collect::<Vec<_>>()))),
            (Field::new("execution_id", DataType::Int64, false), Arc::new(Int64Array::from(rows.iter().map(|r| r.1).collect::<Vec<_>>()))),
            (Field::new("time_s", DataType::Float64, false), Arc::new(Float64Array::from(rows.iter().map(|r| r.2).collect::<Vec<_>>()))),
            (Field::new("margin", DataType::Float64, false), Arc::new(Float64Array::from(rows.iter().map(|r| r.3).collect::<Vec<_>>()))),
        ];
        columns.retain(|(f, _)| !extra.iter().any(|(g, _)| g.name() == f.name()));
        columns.extend(extra);
        write_columns(&path, columns).expect("written");
        path
    }

    fn refused(rows: Rows, extra: Vec<(Field, ArrayRef)>) -> String {
        let dir = tempfile::tempdir().expect("dir");
        read(&file(dir.path(), &rows, extra), &expected()).expect_err("refused").to_string()
    }

    #[test]
    fn a_complete_file_gives_every_step_its_margin() {
        let dir = tempfile::tempdir().expect("dir");
        // Rows of the two executions interleaved: only each execution's own order counts.
        let rows: Rows = [0, 3, 1, 4, 2].iter().map(|&i| good()[i]).collect();
        let scores = read(&file(dir.path(), &rows, vec![]), &expected()).expect("read");
        assert_eq!(scores.margins[&(0, 1)], vec![1.0, 2.0, 3.0]);
        assert_eq!(scores.margins[&(1, 2)], vec![-1.0, f64::NEG_INFINITY]);
        assert!(!scores.own_threshold);
    }

    /// Execution 2 is also scored in cross-fit fold 2: its rows there are its own, and a
    /// file that lacks them names the fold as a cross-fit and how to list it.
    #[test]
    fn an_execution_is_scored_in_each_fold_that_tests_it() {
        let dir = tempfile::tempdir().expect("dir");
        let mut expected = expected();
        expected.executions.insert((2, 2), vec![0.0, 0.05]);
        let mut rows = good();
        rows.extend([(2, 2, 0.0, 7.0), (2, 2, 0.05, 8.0)]);
        let scores = read(&file(dir.path(), &rows, vec![]), &expected).expect("read");
        assert_eq!(scores.margins[&(1, 2)], vec![-1.0, f64::NEG_INFINITY]);
        assert_eq!(scores.margins[&(2, 2)], vec![7.0, 8.0]);
        let err = read(&file(dir.path(), &good(), vec![]), &expected).expect_err("refused").to_string();
        assert!(
            err.contains("execution 2 (fold 2, a cross-fit fold choosing fold 0's c) has no rows") && err.contains("feedlab folds"),
            "{err}"
        );
        rows[0].0 = 2;
        let err = read(&file(dir.path(), &rows, vec![]), &expected).expect_err("refused").to_string();
        assert!(err.contains("row 0") && err.contains("execution 1 is tested in fold 0, not in fold 2"), "{err}");
    }

    #[test]
    fn an_own_threshold_is_taken_off_the_margin_and_float32_times_are_the_steps() {
        let dir = tempfile::tempdir().expect("dir");
        let rows = good();
        let threshold: ArrayRef = Arc::new(Float64Array::from(vec![0.5; rows.len()]));
        let times: ArrayRef = Arc::new(Float32Array::from(rows.iter().map(|r| r.2 as f32).collect::<Vec<_>>()));
        let extra =
            vec![(Field::new("threshold", DataType::Float64, false), threshold), (Field::new("time_s", DataType::Float32, false), times)];
        let scores = read(&file(dir.path(), &rows, extra), &expected()).expect("read");
        assert_eq!(scores.margins[&(0, 1)], vec![0.5, 1.5, 2.5]);
        assert!(scores.own_threshold);
    }

    #[test]
    fn bad_rows_are_refused_naming_row_and_column() {
        let cases: Vec<Case> = vec![
            ("NaN margin", Box::new(|r| r[2].3 = f64::NAN), &["row 2", "`margin`", "NaN"]),
            ("wrong fold", Box::new(|r| r[3].0 = 0), &["row 3", "`fold`", "tested in fold 1"]),
            ("no such fold", Box::new(|r| r[0].0 = 7), &["row 0", "`fold`", "0 to 2"]),
            ("unknown execution", Box::new(|r| r[4].1 = 9), &["row 4", "`execution_id`", "9 is not a test execution"]),
            ("negative execution", Box::new(|r| r[4].1 = -2), &["row 4", "`execution_id`", "-2"]),
            ("not a step", Box::new(|r| r[1].2 = 0.07), &["row 1", "`time_s`", "not a scored step of execution 1", "0 to 0.1 s"]),
            ("unsorted", Box::new(|r| r.swap(0, 2)), &["row 1", "`time_s`", "comes after 0.1 s (row 0)"]),
            ("duplicated", Box::new(|r| r[1].2 = 0.0), &["row 1", "`time_s`", "duplicated (also row 0)"]),
            (
                "missing step",
                Box::new(|r| {
                    r.remove(1);
                }),
                &["execution 1 (fold 0): 1 of its 3 scored steps have no row, the first at 0.05 s"],
            ),
            ("missing execution", Box::new(|r| r.truncate(3)), &["execution 2 (fold 1) has no rows"]),
        ];
        for (what, edit, needles) in cases {
            let mut rows = good();
            edit(&mut rows);
            let err = refused(rows, vec![]);
            assert!(err.contains("scores.parquet"), "{what}: {err}");
            for n in needles {
                assert!(err.contains(n), "{what}: `{n}` not in: {err}");
            }
        }
    }

    #[test]
    fn bad_columns_are_refused_naming_the_column() {
        let err = refused(good(), vec![(Field::new("margin", DataType::Utf8, false), Arc::new(StringArray::from(vec!["x"; 5])))]);
        assert!(err.contains("`margin`") && err.contains("expected floats"), "{err}");
        let nulls: ArrayRef = Arc::new(Float64Array::from(vec![Some(1.0), None, Some(1.0), Some(1.0), Some(1.0)]));
        let err = refused(good(), vec![(Field::new("margin", DataType::Float64, true), nulls)]);
        assert!(err.contains("row 1") && err.contains("`margin`") && err.contains("null"), "{err}");
        let inf: ArrayRef = Arc::new(Float64Array::from(vec![0.0, 0.0, f64::INFINITY, 0.0, 0.0]));
        let err = refused(good(), vec![(Field::new("threshold", DataType::Float64, false), inf)]);
        assert!(err.contains("row 2") && err.contains("`threshold`") && err.contains("finite"), "{err}");
        let dir = tempfile::tempdir().expect("dir");
        let path = dir.path().join("scores.parquet");
        write_columns(&path, vec![(Field::new("fold", DataType::Int64, false), Arc::new(Int64Array::from(vec![0])) as ArrayRef)])
            .expect("written");
        let err = read(&path, &expected()).expect_err("refused").to_string();
        assert!(err.contains("`execution_id`") && err.contains("missing"), "{err}");
    }
}
