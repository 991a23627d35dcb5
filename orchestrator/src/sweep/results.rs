//! The results table of a sweep: one row per run with every axis value, every metric kept, the
//! wall time, the exit code and a failed run's message; written as `results.csv` and
//! `results.parquet` (the same columns and types).
//!
//! Column types: an axis of integers is `Int64`, of numbers `Float64` (integers among them
//! widened), of strings `Utf8`, of booleans `Boolean`, anything else (arrays, tables) `Utf8`
//! holding its TOML. Metrics are `Float64`, null where a run has none (a failed run, a
//! statistic of a window the run did not reach). CSV writes numbers in Rust's shortest form
//! that reads back to the same `f64` and nulls as empty fields.

use std::path::Path;
use std::sync::Arc;

use arrow_array::{
    ArrayRef, BooleanArray, Float64Array, Int32Array, Int64Array, RecordBatch, StringArray,
    UInt32Array,
};
use arrow_schema::{DataType, Field, Schema};

use super::execute::RunRecord;
use super::experiment::{Experiment, PlannedRun};
use crate::summary::Summary;

/// One column's values.
#[derive(Clone, Debug, PartialEq)]
pub enum Values {
    /// Whole numbers.
    Int(Vec<Option<i64>>),
    /// Numbers.
    Float(Vec<Option<f64>>),
    /// Text.
    Text(Vec<Option<String>>),
    /// Switches.
    Bool(Vec<Option<bool>>),
}

impl Values {
    /// The value of row `i` as text for CSV (empty for null).
    fn cell(&self, i: usize) -> String {
        match self {
            Values::Int(v) => v[i].map_or(String::new(), |x| x.to_string()),
            Values::Float(v) => v[i].map_or(String::new(), |x| format!("{x:?}")),
            Values::Text(v) => v[i].clone().unwrap_or_default(),
            Values::Bool(v) => v[i].map_or(String::new(), |x| x.to_string()),
        }
    }

    /// As floats (for figures); `None` for text.
    pub fn as_f64(&self) -> Option<Vec<Option<f64>>> {
        match self {
            Values::Int(v) => Some(v.iter().map(|x| x.map(|x| x as f64)).collect()),
            Values::Float(v) => Some(v.clone()),
            Values::Bool(v) => Some(v.iter().map(|x| x.map(|b| b as u8 as f64)).collect()),
            Values::Text(_) => None,
        }
    }
}

/// A named column.
#[derive(Clone, Debug, PartialEq)]
pub struct Column {
    /// Its name.
    pub name: String,
    /// Its values, one per run.
    pub values: Values,
}

/// The table.
#[derive(Clone, Debug, PartialEq)]
pub struct Results {
    /// Columns: `run`, the axes, the metrics, `wall_time_s`, `exit_code`, `message`.
    pub columns: Vec<Column>,
    /// Rows.
    pub rows: usize,
}

/// The columns of one axis's values.
fn axis_values(values: Vec<&toml::Value>) -> Values {
    use toml::Value as V;
    if values.iter().all(|v| matches!(v, V::Integer(_))) {
        Values::Int(values.iter().map(|v| v.as_integer()).collect())
    } else if values
        .iter()
        .all(|v| matches!(v, V::Integer(_) | V::Float(_)))
    {
        Values::Float(
            values
                .iter()
                .map(|v| v.as_float().or(v.as_integer().map(|i| i as f64)))
                .collect(),
        )
    } else if values.iter().all(|v| matches!(v, V::Boolean(_))) {
        Values::Bool(values.iter().map(|v| v.as_bool()).collect())
    } else {
        Values::Text(
            values
                .iter()
                .map(|v| Some(v.as_str().map_or_else(|| v.to_string(), str::to_string)))
                .collect(),
        )
    }
}

impl Results {
    /// The table of `runs` with their records and summaries (`None`: not finished, or failed).
    pub fn build(
        e: &Experiment,
        runs: &[PlannedRun],
        records: &[Option<RunRecord>],
        summaries: &[Option<Summary>],
    ) -> Self {
        let mut columns = vec![Column {
            name: "run".into(),
            values: Values::Int(runs.iter().map(|r| Some(r.index as i64)).collect()),
        }];
        for (a, axis) in e.axes.iter().enumerate() {
            columns.push(Column {
                name: axis.path.clone(),
                values: axis_values(runs.iter().map(|r| &r.values[a]).collect()),
            });
        }
        // Robots with a metric, across all runs (a formation axis changes their number).
        let mut ids: Vec<u32> = summaries
            .iter()
            .flatten()
            .flat_map(|s| s.robots.iter().map(|r| r.id))
            .collect();
        ids.sort_unstable();
        ids.dedup();
        for m in &e.metrics {
            let per_run: Vec<Vec<(u32, f64)>> = summaries
                .iter()
                .map(|s| {
                    s.iter()
                        .flat_map(|s| &s.robots)
                        .filter_map(|r| m.of(r).map(|v| (r.id, v)))
                        .collect()
                })
                .collect();
            for agg in &e.aggregates {
                columns.push(Column {
                    name: format!("{}.{}", m.name, agg.name()),
                    values: Values::Float(
                        per_run
                            .iter()
                            .map(|v| agg.of(&v.iter().map(|x| x.1).collect::<Vec<_>>()))
                            .collect(),
                    ),
                });
            }
            if e.per_robot {
                for &id in &ids {
                    let values: Vec<Option<f64>> = per_run
                        .iter()
                        .map(|v| v.iter().find(|x| x.0 == id).map(|x| x.1))
                        .collect();
                    if values.iter().any(Option::is_some) {
                        columns.push(Column {
                            name: format!("robot{id}.{}", m.name),
                            values: Values::Float(values),
                        });
                    }
                }
            }
        }
        columns.push(Column {
            name: "wall_time_s".into(),
            values: Values::Float(
                records
                    .iter()
                    .map(|r| r.as_ref().map(|r| r.wall_time_s))
                    .collect(),
            ),
        });
        columns.push(Column {
            name: "exit_code".into(),
            values: Values::Int(
                records
                    .iter()
                    .map(|r| r.as_ref().and_then(|r| r.exit_code.map(i64::from)))
                    .collect(),
            ),
        });
        columns.push(Column {
            name: "message".into(),
            values: Values::Text(
                records
                    .iter()
                    .map(|r| r.as_ref().and_then(|r| r.message.clone()))
                    .collect(),
            ),
        });
        Self {
            columns,
            rows: runs.len(),
        }
    }

    /// The column named `name`.
    pub fn column(&self, name: &str) -> Option<&Column> {
        self.columns.iter().find(|c| c.name == name)
    }

    /// `results.csv`: a header, then one line per run (RFC 4180 quoting).
    pub fn write_csv(&self, path: &Path) -> anyhow::Result<()> {
        let tmp = path.with_file_name(".results.csv.tmp");
        {
            let mut w = csv::Writer::from_path(&tmp)?;
            w.write_record(self.columns.iter().map(|c| c.name.as_str()))?;
            for i in 0..self.rows {
                w.write_record(self.columns.iter().map(|c| c.values.cell(i)))?;
            }
            w.flush()?;
        }
        std::fs::rename(&tmp, path)?;
        Ok(())
    }

    /// `results.parquet`: one file, the same columns.
    pub fn write_parquet(&self, path: &Path) -> anyhow::Result<()> {
        let mut fields = Vec::new();
        let mut arrays: Vec<ArrayRef> = Vec::new();
        for c in &self.columns {
            let (ty, array): (DataType, ArrayRef) = match (&c.name[..], &c.values) {
                ("run", Values::Int(v)) => (
                    DataType::UInt32,
                    Arc::new(UInt32Array::from_iter(
                        v.iter().map(|x| x.map(|x| x as u32)),
                    )),
                ),
                ("exit_code", Values::Int(v)) => (
                    DataType::Int32,
                    Arc::new(Int32Array::from_iter(v.iter().map(|x| x.map(|x| x as i32)))),
                ),
                (_, Values::Int(v)) => (DataType::Int64, Arc::new(Int64Array::from(v.clone()))),
                (_, Values::Float(v)) => {
                    (DataType::Float64, Arc::new(Float64Array::from(v.clone())))
                }
                (_, Values::Bool(v)) => {
                    (DataType::Boolean, Arc::new(BooleanArray::from(v.clone())))
                }
                (_, Values::Text(v)) => (
                    DataType::Utf8,
                    Arc::new(StringArray::from_iter(v.iter().map(|x| x.as_deref()))),
                ),
            };
            fields.push(Field::new(&c.name, ty, c.name != "run"));
            arrays.push(array);
        }
        let batch = RecordBatch::try_new(Arc::new(Schema::new(fields)), arrays)?;
        lockstep::log::parquet::write_parquet(path, &batch)?;
        Ok(())
    }
}
