//! Writing a series dataset folder atomically and reading it back with its checks.

use crate::atomic::write_dir;
use crate::error::DatasetError;
use crate::parquet_io::{Columns, make_batch, write_batch};
use crate::series::{SERIES_FORMAT_VERSION, SERIES_KIND, Series, SeriesCounts, SeriesDataset, SeriesManifest};
use crate::store::{MANIFEST_FILE, SERIES_DATASET, STEPS_FILE, read_verified, sha256_hex, take, write_manifest};
use arrow_array::{ArrayRef, BooleanArray, Float64Array, StringArray, UInt32Array};
use arrow_schema::{DataType, Field};
use std::fs;
use std::path::Path;
use std::sync::Arc;

/// Writes `dataset` at `dir` (staged in a hidden sibling and renamed into place); an
/// existing `dir` is an error unless `replace` is set. Returns the manifest with hashes.
pub fn write(dir: &Path, dataset: &SeriesDataset, replace: bool) -> Result<SeriesManifest, DatasetError> {
    let mut manifest = dataset.manifest.clone();
    manifest.counts = SeriesCounts::of(&dataset.series);
    write_dir(dir, replace, &SERIES_DATASET, |staging: &Path| -> Result<(), DatasetError> {
        let steps = staging.join(STEPS_FILE);
        write_steps(&steps, &manifest.channel_names(), &dataset.series)?;
        manifest.content_sha256.insert(STEPS_FILE.into(), sha256_hex(&steps)?);
        write_manifest(staging, &manifest)
    })?;
    Ok(manifest)
}

fn write_steps(path: &Path, channels: &[String], series: &[Series]) -> Result<(), DatasetError> {
    let rows: usize = series.iter().map(Series::len).sum();
    let mut ids = Vec::with_capacity(rows);
    let mut files = Vec::with_capacity(rows);
    let mut sets = Vec::with_capacity(rows);
    let mut times = Vec::with_capacity(rows);
    let mut values: Vec<Vec<f64>> = channels.iter().map(|_| Vec::with_capacity(rows)).collect();
    let mut anomalous = Vec::with_capacity(rows);
    let mut change_point = Vec::with_capacity(rows);
    for s in series {
        for (((&t, row), &a), &cp) in s.time_s.iter().zip(&s.values).zip(&s.anomalous).zip(&s.change_point) {
            ids.push(s.series_id);
            files.push(s.file.as_str());
            sets.push(s.set.as_str());
            times.push(t);
            for (column, v) in values.iter_mut().zip(row) {
                column.push(*v);
            }
            anomalous.push(a);
            change_point.push(cp);
        }
    }
    let mut columns: Vec<(Field, ArrayRef)> = vec![
        (Field::new("series_id", DataType::UInt32, false), Arc::new(UInt32Array::from(ids))),
        (Field::new("file", DataType::Utf8, false), Arc::new(StringArray::from(files))),
        (Field::new("set", DataType::Utf8, false), Arc::new(StringArray::from(sets))),
        (Field::new("time_s", DataType::Float64, false), Arc::new(Float64Array::from(times))),
    ];
    for (name, column) in channels.iter().zip(values) {
        columns.push((Field::new(name, DataType::Float64, false), Arc::new(Float64Array::from(column))));
    }
    columns.push((Field::new("anomalous", DataType::Boolean, false), Arc::new(BooleanArray::from(anomalous))));
    columns.push((Field::new("change_point", DataType::Boolean, false), Arc::new(BooleanArray::from(change_point))));
    write_batch(path, &make_batch(path, columns)?)
}

/// Reads the manifest of the series dataset at `dir`, checking kind and version.
pub fn read_manifest(dir: &Path) -> Result<SeriesManifest, DatasetError> {
    let path = dir.join(MANIFEST_FILE);
    let text = fs::read_to_string(&path).map_err(DatasetError::io(&path))?;
    let manifest: SeriesManifest = serde_json::from_str(&text).map_err(|error| DatasetError::Manifest { path: path.clone(), error })?;
    if manifest.kind != SERIES_KIND {
        return Err(DatasetError::invalid(&path, format!("kind `{}`, expected `{SERIES_KIND}`", manifest.kind)));
    }
    if manifest.format_version != SERIES_FORMAT_VERSION {
        return Err(DatasetError::invalid(
            &path,
            format!("series format version {} (this build reads {SERIES_FORMAT_VERSION})", manifest.format_version),
        ));
    }
    Ok(manifest)
}

/// Reads the series dataset at `dir`: manifest, content hash, table, counts.
pub fn read(dir: &Path) -> Result<SeriesDataset, DatasetError> {
    let manifest = read_manifest(dir)?;
    let mut files = read_verified(dir, &manifest.content_sha256)?;
    let path = dir.join(STEPS_FILE);
    let table = Columns::from_bytes(&path, take(&mut files, &path)?)?;
    let ids = table.u32s("series_id")?;
    let files = table.strs("file")?;
    let sets = table.strs("set")?;
    let times = table.f64s("time_s")?;
    let names = manifest.channel_names();
    let channels = names.iter().map(|n| table.f64s(n)).collect::<Result<Vec<_>, _>>()?;
    let anomalous = table.bools("anomalous")?;
    let change_point = table.bools("change_point")?;
    let mut series: Vec<Series> = Vec::new();
    for row in 0..ids.len() {
        let id = ids.value(row);
        if series.last().is_none_or(|s| s.series_id != id) {
            if id as usize != series.len() {
                return Err(DatasetError::invalid(&path, format!("row {row}: series {id} out of order (expected {})", series.len())));
            }
            series.push(Series {
                series_id: id,
                file: files.value(row).to_string(),
                set: sets.value(row).to_string(),
                time_s: Vec::new(),
                values: Vec::new(),
                anomalous: Vec::new(),
                change_point: Vec::new(),
            });
        }
        let s = series.last_mut().ok_or_else(|| DatasetError::invalid(&path, "no series"))?;
        let mut values = Vec::with_capacity(channels.len());
        for (name, column) in names.iter().zip(&channels) {
            let v = column.value(row);
            if !v.is_finite() {
                return Err(DatasetError::Column {
                    path: path.clone(),
                    column: name.clone(),
                    problem: format!("row {row} (series {id}): non-finite value {v}"),
                });
            }
            values.push(v);
        }
        s.time_s.push(times.value(row));
        s.values.push(values);
        s.anomalous.push(anomalous.value(row));
        s.change_point.push(change_point.value(row));
    }
    if SeriesCounts::of(&series) != manifest.counts {
        return Err(DatasetError::invalid(dir, "the table's counts differ from manifest.json"));
    }
    Ok(SeriesDataset { dir: dir.to_path_buf(), manifest, series })
}
