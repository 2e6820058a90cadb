//! Parquet files: numeric, boolean, string and timestamp columns.

use std::path::Path;

use arrow_array::cast::AsArray;
use arrow_array::types::{Float64Type, Int64Type};
use arrow_array::{Array, ArrayRef};
use arrow_schema::{DataType, TimeUnit};

use super::table::{Cell, Numbering, Table};
use crate::error::DatasetError;
use crate::parquet_io::Columns;

fn cells(path: &Path, name: &str, array: &ArrayRef) -> Result<Vec<Cell>, DatasetError> {
    let cast = |to: &DataType| {
        arrow_cast::cast(array, to).map_err(|error| DatasetError::Column {
            path: path.to_path_buf(),
            column: name.to_string(),
            problem: format!("cannot read {} as {to} ({error})", array.data_type()),
        })
    };
    let n = array.len();
    Ok(match array.data_type() {
        DataType::Boolean => {
            let a = array.as_boolean();
            (0..n).map(|i| if a.is_null(i) { Cell::Missing } else { Cell::Bool(a.value(i)) }).collect()
        }
        DataType::Utf8 | DataType::LargeUtf8 | DataType::Utf8View => {
            let a = cast(&DataType::Utf8)?;
            let a = a.as_string::<i32>();
            (0..n).map(|i| if a.is_null(i) { Cell::Missing } else { Cell::Text(a.value(i).to_string()) }).collect()
        }
        DataType::Timestamp(unit, _) => {
            let micros = |v: i64| match unit {
                TimeUnit::Second => v.saturating_mul(1_000_000),
                TimeUnit::Millisecond => v.saturating_mul(1_000),
                TimeUnit::Microsecond => v,
                TimeUnit::Nanosecond => v / 1_000,
            };
            let a = cast(&DataType::Int64)?;
            let a = a.as_primitive::<Int64Type>();
            (0..n).map(|i| if a.is_null(i) { Cell::Missing } else { Cell::Timestamp(micros(a.value(i))) }).collect()
        }
        t if t.is_numeric() => {
            let a = cast(&DataType::Float64)?;
            let a = a.as_primitive::<Float64Type>();
            (0..n).map(|i| if a.is_null(i) { Cell::Missing } else { Cell::Number(a.value(i)) }).collect()
        }
        other => {
            return Err(DatasetError::Column {
                path: path.to_path_buf(),
                column: name.to_string(),
                problem: format!("unsupported type {other} (numbers, booleans, strings and timestamps are read)"),
            });
        }
    })
}

/// Decodes `bytes`, the content of the Parquet file `path`, whole.
pub fn read(path: &Path, bytes: Vec<u8>) -> Result<Table, DatasetError> {
    let columns = Columns::from_bytes(path, bytes::Bytes::from(bytes))?;
    let schema = columns.batch.schema();
    let header: Vec<String> = schema.fields().iter().map(|f| f.name().clone()).collect();
    let by_column =
        header.iter().zip(columns.batch.columns()).map(|(name, array)| cells(path, name, array)).collect::<Result<Vec<_>, _>>()?;
    let n = columns.batch.num_rows();
    let mut by_column: Vec<std::vec::IntoIter<Cell>> = by_column.into_iter().map(Vec::into_iter).collect();
    let rows = (0..n).map(|_| by_column.iter_mut().map(|c| c.next().unwrap_or(Cell::Missing)).collect()).collect();
    Ok(Table {
        path: path.to_path_buf(),
        header,
        rows,
        numbers: (1..=n as u64).collect(),
        numbering: Numbering::Row,
        sha256: String::new(),
    })
}
