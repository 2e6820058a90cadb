//! The two Parquet tables of a dataset: `steps.parquet` (one row per 20 Hz sample)
//! and `executions.parquet` (one row per execution).

use crate::channels::{FEATURES, N_FEATURES, N_SIGNALS, SIGNALS};
use crate::error::DatasetError;
use crate::record::{Execution, ExecutionInfo, Label, Phase, Sample};
use arrow_array::{Array, ArrayRef, BooleanArray, Float64Array, Int64Array, RecordBatch, StringArray, UInt32Array};
use arrow_schema::{DataType, Field, Schema};
use parquet::arrow::ArrowWriter;
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use parquet::basic::Compression;
use parquet::file::properties::WriterProperties;
use std::collections::BTreeMap;
use std::fs::File;
use std::path::Path;
use std::sync::Arc;

fn writer_properties() -> WriterProperties {
    // Row groups of a fixed size keep files identical for identical content.
    WriterProperties::builder().set_compression(Compression::SNAPPY).set_max_row_group_row_count(Some(65_536)).build()
}

pub(crate) fn write_batch(path: &Path, batch: &RecordBatch) -> Result<(), DatasetError> {
    let file = File::create(path).map_err(DatasetError::io(path))?;
    let parquet_err = |error| DatasetError::Parquet { path: path.to_path_buf(), error };
    let mut writer = ArrowWriter::try_new(file, batch.schema(), Some(writer_properties())).map_err(parquet_err)?;
    writer.write(batch).map_err(parquet_err)?;
    let file = writer.into_inner().map_err(parquet_err)?;
    file.sync_all().map_err(DatasetError::io(path))
}

fn f64_column(values: Vec<f64>) -> ArrayRef {
    Arc::new(Float64Array::from(values))
}

fn opt_f64_column(values: Vec<Option<f64>>) -> ArrayRef {
    Arc::new(Float64Array::from(values))
}

pub(crate) fn make_batch(path: &Path, columns: Vec<(Field, ArrayRef)>) -> Result<RecordBatch, DatasetError> {
    let (fields, arrays): (Vec<Field>, Vec<ArrayRef>) = columns.into_iter().unzip();
    RecordBatch::try_new(Arc::new(Schema::new(fields)), arrays).map_err(|error| DatasetError::Arrow { path: path.to_path_buf(), error })
}

/// Writes one table of named columns to `path`, atomically: to a temporary sibling
/// first, renamed into place only once complete (for result tables such as scores).
pub fn write_columns(path: &Path, columns: Vec<(Field, ArrayRef)>) -> Result<(), DatasetError> {
    let batch = make_batch(path, columns)?;
    crate::atomic::write_with(path, |partial| write_batch(partial, &batch))
}

/// Writes `steps.parquet`: one row per sample of every execution.
pub fn write_steps(path: &Path, executions: &[Execution]) -> Result<(), DatasetError> {
    let rows = executions.iter().map(|e| e.samples.len()).sum();
    let mut execution_id = Vec::with_capacity(rows);
    let mut participant_id = Vec::with_capacity(rows);
    let mut set = Vec::with_capacity(rows);
    let mut time_s = Vec::with_capacity(rows);
    let mut phase = Vec::with_capacity(rows);
    let mut signals: Vec<Vec<f64>> = (0..N_SIGNALS).map(|_| Vec::with_capacity(rows)).collect();
    let mut features: Vec<Vec<Option<f64>>> = (0..N_FEATURES).map(|_| Vec::with_capacity(rows)).collect();
    let mut anomalous = Vec::with_capacity(rows);
    let mut anomaly_type = Vec::with_capacity(rows);
    let mut onset_s = Vec::with_capacity(rows);
    let mut end_s = Vec::with_capacity(rows);
    for e in executions {
        for s in &e.samples {
            execution_id.push(e.info.execution_id);
            participant_id.push(e.info.participant_id);
            set.push(e.info.set.as_str());
            time_s.push(s.time_s);
            phase.push(s.phase.as_str());
            for (column, v) in signals.iter_mut().zip(s.signals) {
                column.push(v);
            }
            match s.features {
                Some(f) => features.iter_mut().zip(f).for_each(|(column, v)| column.push(Some(v))),
                None => features.iter_mut().for_each(|column| column.push(None)),
            }
            anomalous.push(e.label.is_anomalous());
            anomaly_type.push(e.label.anomaly_type.as_deref());
            onset_s.push(e.label.onset_s);
            end_s.push(e.label.end_s);
        }
    }
    let mut columns: Vec<(Field, ArrayRef)> = vec![
        (Field::new("execution_id", DataType::UInt32, false), Arc::new(UInt32Array::from(execution_id))),
        (Field::new("participant_id", DataType::UInt32, false), Arc::new(UInt32Array::from(participant_id))),
        (Field::new("set", DataType::Utf8, false), Arc::new(StringArray::from(set))),
        (Field::new("time_s", DataType::Float64, false), f64_column(time_s)),
        (Field::new("phase", DataType::Utf8, false), Arc::new(StringArray::from(phase))),
    ];
    for (channel, values) in SIGNALS.iter().zip(signals) {
        columns.push((Field::new(channel.name, DataType::Float64, false), f64_column(values)));
    }
    for (channel, values) in FEATURES.iter().zip(features) {
        columns.push((Field::new(channel.name, DataType::Float64, true), opt_f64_column(values)));
    }
    columns.push((Field::new("anomalous", DataType::Boolean, false), Arc::new(BooleanArray::from(anomalous))));
    columns.push((Field::new("anomaly_type", DataType::Utf8, true), Arc::new(StringArray::from(anomaly_type))));
    columns.push((Field::new("anomaly_onset_s", DataType::Float64, true), opt_f64_column(onset_s)));
    columns.push((Field::new("anomaly_end_s", DataType::Float64, true), opt_f64_column(end_s)));
    write_batch(path, &make_batch(path, columns)?)
}

/// Writes `executions.parquet`: one row per execution with its facts and labels.
pub fn write_executions(path: &Path, executions: &[Execution]) -> Result<(), DatasetError> {
    let strings =
        |f: fn(&Execution) -> Option<&str>| -> ArrayRef { Arc::new(StringArray::from(executions.iter().map(f).collect::<Vec<_>>())) };
    let floats = |f: fn(&Execution) -> f64| f64_column(executions.iter().map(f).collect());
    let opt_floats = |f: fn(&Execution) -> Option<f64>| opt_f64_column(executions.iter().map(f).collect());
    let uints = |f: fn(&Execution) -> u32| -> ArrayRef { Arc::new(UInt32Array::from(executions.iter().map(f).collect::<Vec<_>>())) };
    let bools = |f: fn(&Execution) -> bool| -> ArrayRef { Arc::new(BooleanArray::from(executions.iter().map(f).collect::<Vec<_>>())) };
    // Drawn anomaly parameters as a JSON object per execution (null when normal).
    let params_json: Vec<Option<String>> =
        executions.iter().map(|e| e.label.is_anomalous().then(|| serde_json::to_string(&e.label.params).unwrap_or_default())).collect();
    let params: ArrayRef = Arc::new(StringArray::from(params_json));
    let mut columns = vec![
        (Field::new("execution_id", DataType::UInt32, false), uints(|e| e.info.execution_id)),
        (Field::new("participant_id", DataType::UInt32, false), uints(|e| e.info.participant_id)),
        (Field::new("set", DataType::Utf8, false), strings(|e| Some(e.info.set.as_str()))),
        (Field::new("food", DataType::Utf8, false), strings(|e| Some(e.info.food.as_str()))),
        (Field::new("utensil", DataType::Utf8, false), strings(|e| Some(e.info.utensil.as_str()))),
        (Field::new("n_samples", DataType::UInt32, false), uints(|e| e.samples.len() as u32)),
        (Field::new("n_feeding_samples", DataType::UInt32, false), uints(|e| e.feeding_window().count() as u32)),
        (Field::new("anomalous", DataType::Boolean, false), bools(|e| e.label.is_anomalous())),
        (Field::new("anomaly_type", DataType::Utf8, true), strings(|e| e.label.anomaly_type.as_deref())),
        (Field::new("anomaly_onset_s", DataType::Float64, true), opt_floats(|e| e.label.onset_s)),
        (Field::new("anomaly_end_s", DataType::Float64, true), opt_floats(|e| e.label.end_s)),
        (Field::new("anomaly_params", DataType::Utf8, true), params),
        (Field::new("min_tip_mouth_distance_m", DataType::Float64, false), floats(|e| e.info.min_tip_mouth_distance_m)),
        (Field::new("max_contact_force_n", DataType::Float64, false), floats(|e| e.info.max_contact_force_n)),
        (Field::new("lip_contact", DataType::Boolean, false), bools(|e| e.info.lip_contact)),
        (Field::new("max_ik_residual_m", DataType::Float64, false), floats(|e| e.info.max_ik_residual_m)),
        (Field::new("mujoco_warnings", DataType::UInt32, false), uints(|e| e.info.mujoco_warnings)),
    ];
    // The person's and the robot's drawn behaviour, as a JSON object per execution. An
    // ideal simulator draws none, and its tables stay as they were without the column.
    if executions.iter().any(|e| !e.info.behaviour.is_empty()) {
        let behaviour: Vec<Option<String>> = executions
            .iter()
            .map(|e| (!e.info.behaviour.is_empty()).then(|| serde_json::to_string(&e.info.behaviour).unwrap_or_default()))
            .collect();
        columns.push((Field::new("behaviour", DataType::Utf8, true), Arc::new(StringArray::from(behaviour))));
    }
    write_batch(path, &make_batch(path, columns)?)
}

/// Serialises the swaps of the panic hook below.
static QUIET: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// Runs `f`, turning a panic into `Err` with its message (and keeping the panic's own
/// report off standard error: the caller reports the failure as an error).
fn without_panics<T>(f: impl FnOnce() -> T) -> Result<T, String> {
    let _guard = QUIET.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
    let hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(|_| {}));
    let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(f));
    std::panic::set_hook(hook);
    result.map_err(|payload| crate::panic_message(payload.as_ref()).unwrap_or_else(|| "a panic".to_string()))
}

/// Decodes a whole Parquet file into one batch.
fn decode(path: &Path, bytes: bytes::Bytes) -> Result<RecordBatch, DatasetError> {
    let parquet_err = |error| DatasetError::Parquet { path: path.to_path_buf(), error };
    let reader = ParquetRecordBatchReaderBuilder::try_new(bytes).map_err(parquet_err)?.build().map_err(parquet_err)?;
    let mut batches = Vec::new();
    let mut schema = None;
    for batch in reader {
        let batch = batch.map_err(|error| DatasetError::Arrow { path: path.to_path_buf(), error })?;
        schema.get_or_insert_with(|| batch.schema());
        batches.push(batch);
    }
    let schema = schema.ok_or_else(|| DatasetError::invalid(path, "the file holds no rows"))?;
    // One batch per file keeps column access simple; files are read whole anyway.
    arrow_select::concat::concat_batches(&schema, &batches).map_err(|error| DatasetError::Arrow { path: path.to_path_buf(), error })
}

/// Typed access to the columns of one file, with errors that name the file and column.
pub(crate) struct Columns<'a> {
    pub(crate) path: &'a Path,
    pub(crate) batch: RecordBatch,
}

impl<'a> Columns<'a> {
    /// Decodes `bytes`, the content of `path` (named in errors). A decoder that panics on
    /// corrupt bytes (arrow-ipc 58 does on some embedded schemas, found by fuzzing) gives
    /// an error instead.
    pub(crate) fn from_bytes(path: &'a Path, bytes: bytes::Bytes) -> Result<Self, DatasetError> {
        let batch = without_panics(|| decode(path, bytes)).unwrap_or_else(|message| {
            Err(DatasetError::invalid(path, format!("not a readable Parquet file (its decoder failed: {message})")))
        })?;
        Ok(Columns { path, batch })
    }

    fn problem(&self, name: &str, problem: String) -> DatasetError {
        DatasetError::Column { path: self.path.to_path_buf(), column: name.to_string(), problem }
    }

    /// Column `name`, or an error naming it as missing.
    fn array(&self, name: &str) -> Result<&ArrayRef, DatasetError> {
        self.batch.column_by_name(name).ok_or_else(|| self.problem(name, "missing".to_string()))
    }

    fn column<T: Array + 'static>(&self, name: &str, expected: &str) -> Result<&T, DatasetError> {
        let array = self.array(name)?;
        array.as_any().downcast_ref::<T>().ok_or_else(|| self.problem(name, format!("expected {expected}, found {}", array.data_type())))
    }

    pub(crate) fn f64s(&self, name: &str) -> Result<&Float64Array, DatasetError> {
        self.column(name, "float64")
    }
    pub(crate) fn u32s(&self, name: &str) -> Result<&UInt32Array, DatasetError> {
        self.column(name, "uint32")
    }
    pub(crate) fn strs(&self, name: &str) -> Result<&StringArray, DatasetError> {
        self.column(name, "utf8")
    }
    pub(crate) fn bools(&self, name: &str) -> Result<&BooleanArray, DatasetError> {
        self.column(name, "boolean")
    }

    /// Whether the file has a column `name`.
    pub(crate) fn has(&self, name: &str) -> bool {
        self.batch.column_by_name(name).is_some()
    }

    /// The number of rows.
    pub(crate) fn rows(&self) -> usize {
        self.batch.num_rows()
    }

    /// Column `name` of any integer type, as 64-bit integers (nulls kept).
    pub(crate) fn ints(&self, name: &str) -> Result<Int64Array, DatasetError> {
        self.cast(name, &DataType::Int64, "integers", DataType::is_integer)
    }

    /// Column `name` of any float type, as 64-bit floats (nulls kept).
    pub(crate) fn floats(&self, name: &str) -> Result<Float64Array, DatasetError> {
        self.cast(name, &DataType::Float64, "floats", DataType::is_floating)
    }

    fn cast<T: Array + Clone + 'static>(
        &self,
        name: &str,
        to: &DataType,
        expected: &str,
        accept: fn(&DataType) -> bool,
    ) -> Result<T, DatasetError> {
        let array = self.array(name)?;
        let wrong = || self.problem(name, format!("expected {expected}, found {}", array.data_type()));
        if !accept(array.data_type()) {
            return Err(wrong());
        }
        let cast = arrow_cast::cast(array, to).map_err(|e| self.problem(name, e.to_string()))?;
        cast.as_any().downcast_ref::<T>().cloned().ok_or_else(wrong)
    }
}

fn opt(array: &Float64Array, i: usize) -> Option<f64> {
    (!array.is_null(i)).then(|| array.value(i))
}

/// Reads both tables back into executions, checking that they agree.
pub(crate) fn read(steps: &Columns, table: &Columns) -> Result<Vec<Execution>, DatasetError> {
    let (steps_path, executions_path) = (steps.path, table.path);
    let ids = table.u32s("execution_id")?;
    let participants = table.u32s("participant_id")?;
    let sets = table.strs("set")?;
    let foods = table.strs("food")?;
    let utensils = table.strs("utensil")?;
    let types = table.strs("anomaly_type")?;
    let onsets = table.f64s("anomaly_onset_s")?;
    let ends = table.f64s("anomaly_end_s")?;
    let params = table.strs("anomaly_params")?;
    let min_distance = table.f64s("min_tip_mouth_distance_m")?;
    let max_force = table.f64s("max_contact_force_n")?;
    let lip_contact = table.bools("lip_contact")?;
    let ik_residual = table.f64s("max_ik_residual_m")?;
    let warnings = table.u32s("mujoco_warnings")?;
    let behaviour = if table.has("behaviour") { Some(table.strs("behaviour")?) } else { None };
    let json_map = |column: &str, values: &StringArray, i: usize| -> Result<BTreeMap<String, f64>, DatasetError> {
        if values.is_null(i) {
            return Ok(BTreeMap::new());
        }
        serde_json::from_str(values.value(i)).map_err(|e| DatasetError::Column {
            path: executions_path.to_path_buf(),
            column: column.into(),
            problem: format!("row {i}: not a JSON object of numbers ({e})"),
        })
    };
    let mut executions = Vec::with_capacity(ids.len());
    let mut position = BTreeMap::new();
    for i in 0..ids.len() {
        position.insert(ids.value(i), i);
        executions.push(Execution {
            info: ExecutionInfo {
                execution_id: ids.value(i),
                participant_id: participants.value(i),
                set: sets.value(i).to_string(),
                food: foods.value(i).to_string(),
                utensil: utensils.value(i).to_string(),
                min_tip_mouth_distance_m: min_distance.value(i),
                max_contact_force_n: max_force.value(i),
                lip_contact: lip_contact.value(i),
                max_ik_residual_m: ik_residual.value(i),
                mujoco_warnings: warnings.value(i),
                behaviour: match behaviour {
                    Some(values) => json_map("behaviour", values, i)?,
                    None => BTreeMap::new(),
                },
            },
            label: Label {
                anomaly_type: (!types.is_null(i)).then(|| types.value(i).to_string()),
                onset_s: opt(onsets, i),
                end_s: opt(ends, i),
                params: json_map("anomaly_params", params, i)?,
            },
            samples: Vec::new(),
        });
    }

    let step_ids = steps.u32s("execution_id")?;
    let times = steps.f64s("time_s")?;
    let phases = steps.strs("phase")?;
    // Plain slices: a part is read row by row, and per-element array access costs more
    // than the decoding in an unoptimised build.
    let signals = SIGNALS.iter().map(|c| steps.f64s(c.name).map(|a| a.values().as_ref())).collect::<Result<Vec<&[f64]>, _>>()?;
    let features = FEATURES.iter().map(|c| steps.f64s(c.name)).collect::<Result<Vec<_>, _>>()?;
    let feature_values = features.iter().map(|a| a.values().as_ref()).collect::<Vec<&[f64]>>();
    let (step_id_values, time_values) = (step_ids.values().as_ref(), times.values().as_ref());
    // An execution's steps are consecutive rows: look its place up once per run of rows.
    let mut current: Option<(u32, usize)> = None;
    // Every column of a record batch has the batch's length; `cell` still checks.
    let cell = |column: &[f64], name: &str, row: usize| -> Result<f64, DatasetError> {
        column.get(row).copied().ok_or_else(|| DatasetError::Column {
            path: steps_path.to_path_buf(),
            column: name.into(),
            problem: format!("row {row}: the column is shorter than the table"),
        })
    };
    for (row, (&id, &time_s)) in step_id_values.iter().zip(time_values).enumerate() {
        let place = match current {
            Some((last, i)) if last == id => Some(i),
            _ => position.get(&id).copied(),
        };
        let execution = place.and_then(|i| {
            current = Some((id, i));
            executions.get_mut(i)
        });
        let execution = execution.ok_or_else(|| {
            DatasetError::invalid(steps_path, format!("row {row}: execution {id} is not in {}", executions_path.display()))
        })?;
        let phase = Phase::parse(phases.value(row)).ok_or_else(|| DatasetError::Column {
            path: steps_path.to_path_buf(),
            column: "phase".into(),
            problem: format!("row {row}: unknown phase `{}`", phases.value(row)),
        })?;
        let mut values = [0.0; N_SIGNALS];
        for ((v, column), channel) in values.iter_mut().zip(&signals).zip(&SIGNALS) {
            *v = cell(column, channel.name, row)?;
            if !v.is_finite() {
                return Err(DatasetError::Column {
                    path: steps_path.to_path_buf(),
                    column: channel.name.into(),
                    problem: format!("row {row} (execution {id}): non-finite value {v}"),
                });
            }
        }
        let feature_row = if features.iter().all(|f| !f.is_null(row)) {
            let mut f = [0.0; N_FEATURES];
            for ((v, column), channel) in f.iter_mut().zip(&feature_values).zip(&FEATURES) {
                *v = cell(column, channel.name, row)?;
            }
            Some(f)
        } else {
            None
        };
        execution.samples.push(Sample { time_s, phase, signals: values, features: feature_row });
    }
    Ok(executions)
}
