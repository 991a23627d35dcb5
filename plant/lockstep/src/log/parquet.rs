//! The Parquet form of the per-tick logs (`--log-format parquet`): each log is a directory of
//! parts, `trajectory.parquet/part-00000.parquet`, `part-00001.parquet`, ..., each part a
//! complete Parquet file (one row group, Snappy) holding whole ticks, and the next part starting
//! where the last one ended.
//!
//! A Parquet file is unreadable without its footer, so a part is written whole when it closes:
//! into a hidden `.part-NNNNN.parquet.tmp`, renamed to its name once its footer is written. A
//! run cut short (`kill -9`, a full disk) loses at most the part under way; every part on disk
//! reads whole, and readers (ours, pyarrow's datasets) skip the hidden one. The cut of a broken
//! run ([`super::cut_to_common_tick`]) keeps the parts every per-tick log has.
//!
//! The columns are the CSV files' (docs/cli.md): the same names in the same order, integers as
//! unsigned integers (`tick`, `sent_tick`, `age_ticks`: UInt64; `robot`, `leader`: UInt32),
//! numbers as Float64, and a CSV's empty cells as nulls.
//!
//! [`ParquetParts`] is the writer of any table in parts (its rows as arrow [`RecordBatch`]es),
//! and [`write_parquet`] writes one table into one file, for other tables than the logs (a
//! sweep's results).

use std::fs;
use std::io::{self, Write as _};
use std::path::{Path, PathBuf};
use std::sync::Arc;

use arrow_array::cast::AsArray;
use arrow_array::types::{Float64Type, UInt32Type, UInt64Type};
use arrow_array::{
    Array, ArrayRef, ArrowPrimitiveType, Float64Array, PrimitiveArray, RecordBatch, UInt32Array,
    UInt64Array,
};
use arrow_schema::{DataType, Field, Schema, SchemaRef};
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use parquet::arrow::arrow_writer::{compute_leaves, ArrowColumnChunk, ArrowColumnWriter};
use parquet::arrow::ArrowWriter;
use parquet::basic::Compression;
use parquet::file::properties::WriterProperties;
use rayon::prelude::*;

use super::file::LogFile;
use super::schema::{AdaptationRow, LinkRow, TrajectoryRow};
use plant::{BodyState, FormationError};

/// Rows of a part (of `trajectory`, which the other per-tick logs follow) after which the part
/// closes at the next tick boundary: a kill -9 loses at most this many rows of each log
/// (about 65 ticks of 1000 robots, 21,845 of 3).
pub const PART_ROWS: usize = 1 << 16;

/// The writer settings of every part: Snappy, one row group per part.
fn properties(rows: usize) -> WriterProperties {
    WriterProperties::builder()
        .set_compression(Compression::SNAPPY)
        .set_max_row_group_row_count(Some(rows.max(1)))
        .build()
}

/// `e` with what was done to which file.
fn named(doing: &str, path: &Path, e: impl std::fmt::Display) -> io::Error {
    io::Error::other(format!("{doing} {}: {e}", path.display()))
}

/// The name of part `n`.
pub fn part_name(n: usize) -> String {
    format!("part-{n:05}.parquet")
}

/// The finished parts of a log directory, in order (the hidden one under way skipped).
pub fn parts(dir: &Path) -> io::Result<Vec<PathBuf>> {
    let mut parts: Vec<PathBuf> = fs::read_dir(dir)?
        .filter_map(|e| e.ok())
        .map(|e| e.path())
        .filter(|p| {
            p.file_name()
                .and_then(|n| n.to_str())
                .is_some_and(|n| n.starts_with("part-") && n.ends_with(".parquet"))
        })
        .collect();
    parts.sort();
    Ok(parts)
}

/// Writes one table into `path` whole (through a hidden file renamed once complete): a
/// results table, say.
pub fn write_parquet(path: &Path, batch: &RecordBatch) -> io::Result<()> {
    let tmp = hidden(path);
    let written = (|| {
        let file = LogFile::create(&tmp)?;
        let mut w = ArrowWriter::try_new(file, batch.schema(), Some(properties(batch.num_rows())))
            .map_err(|e| named("cannot write", &tmp, e))?;
        w.write(batch).map_err(|e| named("cannot write", &tmp, e))?;
        w.into_inner()
            .map_err(|e| named("cannot write", &tmp, e))?
            .flush()?;
        fs::rename(&tmp, path).map_err(|e| named("cannot rename to", path, e))
    })();
    if written.is_err() {
        let _ = fs::remove_file(&tmp);
    }
    written
}

/// `dir/.NAME.tmp` of `dir/NAME`.
fn hidden(path: &Path) -> PathBuf {
    let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("part");
    path.with_file_name(format!(".{name}.tmp"))
}

/// A table written as a directory of Parquet parts: rows are added as batches, and
/// [`close_part`](Self::close_part) writes the rows since the last part into the next one.
/// After its first failed write it writes nothing more (the error is returned again).
pub struct ParquetParts {
    dir: PathBuf,
    schema: SchemaRef,
    batches: Vec<RecordBatch>,
    rows: usize,
    next: usize,
    failed: Option<(io::ErrorKind, String)>,
}

impl ParquetParts {
    /// Starts the table in `dir`: creates it, or empties it of the parts of an earlier run.
    pub fn create(dir: &Path, schema: SchemaRef) -> io::Result<Self> {
        fs::create_dir_all(dir).map_err(|e| named("cannot create", dir, e))?;
        for entry in fs::read_dir(dir).map_err(|e| named("cannot read", dir, e))? {
            let p = entry.map_err(|e| named("cannot read", dir, e))?.path();
            if p.extension().is_some_and(|x| x == "parquet" || x == "tmp") {
                fs::remove_file(&p).map_err(|e| named("cannot remove", &p, e))?;
            }
        }
        Ok(Self {
            dir: dir.to_path_buf(),
            schema,
            batches: Vec::new(),
            rows: 0,
            next: 0,
            failed: None,
        })
    }

    /// Its directory.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// Rows added since the last part closed.
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// Adds rows to the part under way.
    pub fn push(&mut self, batch: RecordBatch) {
        self.rows += batch.num_rows();
        self.batches.push(batch);
    }

    /// Writes the rows since the last part into the next part, if there are any.
    pub fn close_part(&mut self) -> io::Result<()> {
        if let Some((kind, message)) = &self.failed {
            return Err(io::Error::new(*kind, message.clone()));
        }
        if self.rows == 0 {
            return Ok(());
        }
        let path = self.dir.join(part_name(self.next));
        let tmp = hidden(&path);
        let written = (|| {
            let file = LogFile::create(&tmp)?;
            let w = ArrowWriter::try_new(file, self.schema.clone(), Some(properties(self.rows)))
                .map_err(|e| named("cannot write", &tmp, e))?;
            write_row_group(w, &self.schema, &self.batches)
                .map_err(|e| unwrap_io(&tmp, e))?
                .flush()?;
            fs::rename(&tmp, &path).map_err(|e| named("cannot rename to", &path, e))
        })();
        if let Err(e) = &written {
            let _ = fs::remove_file(&tmp);
            self.failed = Some((e.kind(), e.to_string()));
        }
        written?;
        self.batches.clear();
        self.rows = 0;
        self.next += 1;
        Ok(())
    }

    /// Closes the last part.
    pub fn finish(mut self) -> io::Result<()> {
        self.close_part()
    }
}

/// Writes `batches` into `w` as one row group, and its footer; returns the file: a part of
/// docs/model.md §8 ("The Parquet form"). The same bytes as [`ArrowWriter::write`] of each
/// batch and [`ArrowWriter::into_inner`]: that writer encodes each column into its own chunk
/// in memory, every column batch after batch, and appends the chunks in column order. Here a
/// column is encoded whole, through all the batches, before the next (one column's dictionary
/// in memory at a time, not every column's); the columns of a part of at least
/// [`plant::parallel::PARALLEL_FROM`] rows are encoded a column to a task on rayon's pool
/// (a column's chunk is the same whichever thread encodes it), and the chunks appended in
/// column order by the calling thread. Fewer rows, or a pool of one thread (`--threads 1`),
/// are encoded on the calling thread.
fn write_row_group<W: io::Write + Send>(
    w: ArrowWriter<W>,
    schema: &SchemaRef,
    batches: &[RecordBatch],
) -> parquet::errors::Result<W> {
    let rows: usize = batches.iter().map(RecordBatch::num_rows).sum();
    let (mut file, columns) = w.into_serialized_writer()?;
    let writers = columns.create_column_writers(0)?;
    let fields = schema.fields();
    // One leaf per column: the logs' tables are flat.
    if writers.len() != fields.len() {
        return Err(parquet::errors::ParquetError::General(format!(
            "{} columns of {} fields: a nested schema",
            writers.len(),
            fields.len()
        )));
    }
    let encode = |(i, mut writer): (usize, ArrowColumnWriter)| {
        // As ArrowWriter::write, which skips an empty batch.
        for b in batches.iter().filter(|b| b.num_rows() > 0) {
            for leaf in compute_leaves(&fields[i], b.column(i))? {
                writer.write(&leaf)?;
            }
        }
        writer.close()
    };
    let chunks: Vec<ArrowColumnChunk> = if plant::parallel::is_parallel(rows) {
        writers
            .into_par_iter()
            .enumerate()
            .map(encode)
            .collect::<Result<_, _>>()?
    } else {
        writers
            .into_iter()
            .enumerate()
            .map(encode)
            .collect::<Result<_, _>>()?
    };
    if rows > 0 {
        let mut group = file.next_row_group()?;
        for c in chunks {
            c.append_to_row_group(&mut group)?;
        }
        group.close()?;
    }
    file.into_inner()
}

/// A parquet error as an `io::Error`, keeping the kind (a full disk) of one from the file.
fn unwrap_io(path: &Path, e: parquet::errors::ParquetError) -> io::Error {
    match e {
        // LogFile's errors name the file already.
        parquet::errors::ParquetError::External(inner) => match inner.downcast::<io::Error>() {
            Ok(io) => *io,
            Err(other) => named("cannot write", path, other),
        },
        e => named("cannot write", path, e),
    }
}

/// A row type with a Parquet form: its schema, its columns built from rows, and rows read
/// back from a batch.
pub trait ParquetRow: Sized {
    /// The columns being built.
    type Columns: Default;
    /// The schema: the CSV file's columns, in order.
    fn schema() -> SchemaRef;
    /// Adds a row to `columns`.
    fn append(&self, columns: &mut Self::Columns);
    /// The rows of `columns` as a batch, emptying them.
    fn batch(columns: &mut Self::Columns) -> RecordBatch;
    /// The rows of `batch`, appended to `out`.
    fn read(batch: &RecordBatch, out: &mut Vec<Self>) -> Result<(), String>;
}

fn field(name: &str, ty: DataType, nullable: bool) -> Field {
    Field::new(name, ty, nullable)
}

fn f64s(v: &mut Vec<f64>) -> ArrayRef {
    Arc::new(Float64Array::from(std::mem::take(v)))
}
fn opt_f64s(v: &mut Vec<Option<f64>>) -> ArrayRef {
    Arc::new(Float64Array::from(std::mem::take(v)))
}
fn u64s(v: &mut Vec<u64>) -> ArrayRef {
    Arc::new(UInt64Array::from(std::mem::take(v)))
}
fn opt_u64s(v: &mut Vec<Option<u64>>) -> ArrayRef {
    Arc::new(UInt64Array::from(std::mem::take(v)))
}
fn u32s(v: &mut Vec<u32>) -> ArrayRef {
    Arc::new(UInt32Array::from(std::mem::take(v)))
}

/// The column `name` of `batch`, of type `T`.
fn column<'a, T: ArrowPrimitiveType>(
    batch: &'a RecordBatch,
    name: &str,
) -> Result<&'a PrimitiveArray<T>, String> {
    let c = batch
        .column_by_name(name)
        .ok_or_else(|| format!("no column `{name}`"))?;
    let a = c.as_primitive_opt::<T>().ok_or_else(|| {
        format!(
            "column `{name}` is {}, expected {}",
            c.data_type(),
            T::DATA_TYPE
        )
    })?;
    Ok(a)
}

/// A Float64 column whose numbers are finite (a run never logs NaN or infinities).
fn floats<'a>(batch: &'a RecordBatch, name: &str) -> Result<&'a Float64Array, String> {
    let a = column::<Float64Type>(batch, name)?;
    match (0..a.len()).find(|&i| a.is_valid(i) && !a.value(i).is_finite()) {
        Some(i) => Err(format!(
            "column `{name}`, row {}: `{}` is not a finite number",
            i + 1,
            a.value(i)
        )),
        None => Ok(a),
    }
}

/// A column without nulls.
fn required<'a, T: ArrowPrimitiveType>(
    batch: &'a RecordBatch,
    name: &str,
) -> Result<&'a PrimitiveArray<T>, String> {
    let a = column::<T>(batch, name)?;
    if T::DATA_TYPE == DataType::Float64 {
        floats(batch, name)?;
    }
    match (0..a.len()).find(|&i| a.is_null(i)) {
        Some(i) => Err(format!("column `{name}`, row {}: null", i + 1)),
        None => Ok(a),
    }
}

fn get<T: ArrowPrimitiveType>(a: &PrimitiveArray<T>, i: usize) -> Option<T::Native> {
    a.is_valid(i).then(|| a.value(i))
}

/// The columns of `trajectory`.
#[derive(Default)]
pub struct TrajectoryColumns {
    tick: Vec<u64>,
    t: Vec<f64>,
    robot: Vec<u32>,
    f: [Vec<f64>; 7],
    o: [Vec<Option<f64>>; 5],
}

const TRAJECTORY_F: [&str; 7] = ["x", "y", "theta", "v", "omega", "u_r", "u_l"];
const TRAJECTORY_O: [&str; 5] = ["sep_err", "bearing_err", "e1", "e2", "e3"];

impl ParquetRow for TrajectoryRow {
    type Columns = TrajectoryColumns;

    fn schema() -> SchemaRef {
        let mut fields = vec![
            field("tick", DataType::UInt64, false),
            field("t", DataType::Float64, false),
            field("robot", DataType::UInt32, false),
        ];
        fields.extend(TRAJECTORY_F.map(|n| field(n, DataType::Float64, false)));
        fields.extend(TRAJECTORY_O.map(|n| field(n, DataType::Float64, true)));
        Arc::new(Schema::new(fields))
    }

    fn append(&self, c: &mut TrajectoryColumns) {
        let s = &self.state;
        c.tick.push(self.tick);
        c.t.push(self.t);
        c.robot.push(self.robot);
        for (col, v) in
            c.f.iter_mut()
                .zip([s.x, s.y, s.theta, s.v, s.w, self.u[0], self.u[1]])
        {
            col.push(v);
        }
        let f = self.formation.map(|f| [f.separation, f.bearing]);
        let o = [
            f.map(|f| f[0]),
            f.map(|f| f[1]),
            self.e.map(|e| e[0]),
            self.e.map(|e| e[1]),
            self.e.map(|e| e[2]),
        ];
        for (col, v) in c.o.iter_mut().zip(o) {
            col.push(v);
        }
    }

    fn batch(c: &mut TrajectoryColumns) -> RecordBatch {
        let mut columns = vec![u64s(&mut c.tick), f64s(&mut c.t), u32s(&mut c.robot)];
        columns.extend(c.f.iter_mut().map(f64s));
        columns.extend(c.o.iter_mut().map(opt_f64s));
        RecordBatch::try_new(Self::schema(), columns).expect("columns of the schema")
    }

    fn read(b: &RecordBatch, out: &mut Vec<Self>) -> Result<(), String> {
        let tick = required::<UInt64Type>(b, "tick")?;
        let t = required::<Float64Type>(b, "t")?;
        let robot = required::<UInt32Type>(b, "robot")?;
        let f = TRAJECTORY_F
            .iter()
            .map(|n| required::<Float64Type>(b, n))
            .collect::<Result<Vec<_>, _>>()?;
        let o = TRAJECTORY_O
            .iter()
            .map(|n| floats(b, n))
            .collect::<Result<Vec<_>, _>>()?;
        for i in 0..b.num_rows() {
            let v = |k: usize| f[k].value(i);
            let formation = match (get(o[0], i), get(o[1], i)) {
                (Some(separation), Some(bearing)) => Some(FormationError {
                    separation,
                    bearing,
                }),
                (None, None) => None,
                _ => {
                    return Err(format!(
                        "row {}: sep_err and bearing_err must both be given or both null",
                        i + 1
                    ))
                }
            };
            let e = match (get(o[2], i), get(o[3], i), get(o[4], i)) {
                (Some(a), Some(b), Some(c)) => Some([a, b, c]),
                (None, None, None) => None,
                _ => {
                    return Err(format!(
                        "row {}: e1, e2 and e3 must all be given or all null",
                        i + 1
                    ))
                }
            };
            out.push(TrajectoryRow {
                tick: tick.value(i),
                t: t.value(i),
                robot: robot.value(i),
                state: BodyState {
                    x: v(0),
                    y: v(1),
                    theta: v(2),
                    v: v(3),
                    w: v(4),
                },
                u: [v(5), v(6)],
                formation,
                e,
            });
        }
        Ok(())
    }
}

/// The columns of `adaptation`.
#[derive(Default)]
pub struct AdaptationColumns {
    tick: Vec<u64>,
    t: Vec<f64>,
    robot: Vec<u32>,
    o: [Vec<Option<f64>>; 3],
}

const ADAPTATION_O: [&str; 3] = ["w1_norm", "w2_norm", "rho_hat"];

impl ParquetRow for AdaptationRow {
    type Columns = AdaptationColumns;

    fn schema() -> SchemaRef {
        let mut fields = vec![
            field("tick", DataType::UInt64, false),
            field("t", DataType::Float64, false),
            field("robot", DataType::UInt32, false),
        ];
        fields.extend(ADAPTATION_O.map(|n| field(n, DataType::Float64, true)));
        Arc::new(Schema::new(fields))
    }

    fn append(&self, c: &mut AdaptationColumns) {
        c.tick.push(self.tick);
        c.t.push(self.t);
        c.robot.push(self.robot);
        for (col, v) in
            c.o.iter_mut()
                .zip([self.w1_norm, self.w2_norm, self.rho_hat])
        {
            col.push(v);
        }
    }

    fn batch(c: &mut AdaptationColumns) -> RecordBatch {
        let mut columns = vec![u64s(&mut c.tick), f64s(&mut c.t), u32s(&mut c.robot)];
        columns.extend(c.o.iter_mut().map(opt_f64s));
        RecordBatch::try_new(Self::schema(), columns).expect("columns of the schema")
    }

    fn read(b: &RecordBatch, out: &mut Vec<Self>) -> Result<(), String> {
        let tick = required::<UInt64Type>(b, "tick")?;
        let t = required::<Float64Type>(b, "t")?;
        let robot = required::<UInt32Type>(b, "robot")?;
        let o = ADAPTATION_O
            .iter()
            .map(|n| floats(b, n))
            .collect::<Result<Vec<_>, _>>()?;
        for i in 0..b.num_rows() {
            out.push(AdaptationRow {
                tick: tick.value(i),
                t: t.value(i),
                robot: robot.value(i),
                w1_norm: get(o[0], i),
                w2_norm: get(o[1], i),
                rho_hat: get(o[2], i),
            });
        }
        Ok(())
    }
}

/// The columns of `link`.
#[derive(Default)]
pub struct LinkColumns {
    tick: Vec<u64>,
    t: Vec<f64>,
    robot: Vec<u32>,
    leader: Vec<u32>,
    sent: Vec<Option<u64>>,
    age: Vec<Option<u64>>,
}

impl ParquetRow for LinkRow {
    type Columns = LinkColumns;

    fn schema() -> SchemaRef {
        Arc::new(Schema::new(vec![
            field("tick", DataType::UInt64, false),
            field("t", DataType::Float64, false),
            field("robot", DataType::UInt32, false),
            field("leader", DataType::UInt32, false),
            field("sent_tick", DataType::UInt64, true),
            field("age_ticks", DataType::UInt64, true),
        ]))
    }

    fn append(&self, c: &mut LinkColumns) {
        c.tick.push(self.tick);
        c.t.push(self.t);
        c.robot.push(self.robot);
        c.leader.push(self.leader);
        c.sent.push(self.sent);
        c.age.push(self.sent.map(|s| self.tick.saturating_sub(s)));
    }

    fn batch(c: &mut LinkColumns) -> RecordBatch {
        let columns = vec![
            u64s(&mut c.tick),
            f64s(&mut c.t),
            u32s(&mut c.robot),
            u32s(&mut c.leader),
            opt_u64s(&mut c.sent),
            opt_u64s(&mut c.age),
        ];
        RecordBatch::try_new(Self::schema(), columns).expect("columns of the schema")
    }

    fn read(b: &RecordBatch, out: &mut Vec<Self>) -> Result<(), String> {
        let tick = required::<UInt64Type>(b, "tick")?;
        let t = required::<Float64Type>(b, "t")?;
        let robot = required::<UInt32Type>(b, "robot")?;
        let leader = required::<UInt32Type>(b, "leader")?;
        let sent = column::<UInt64Type>(b, "sent_tick")?;
        let age = column::<UInt64Type>(b, "age_ticks")?;
        for i in 0..b.num_rows() {
            let (k, s, a) = (tick.value(i), get(sent, i), get(age, i));
            match (s, a) {
                (Some(s), Some(a)) if k.checked_sub(s) == Some(a) => {}
                (None, None) => {}
                _ => {
                    return Err(format!(
                        "row {}: age_ticks is not tick - sent_tick, or only one is null",
                        i + 1
                    ))
                }
            }
            out.push(LinkRow {
                tick: k,
                t: t.value(i),
                robot: robot.value(i),
                leader: leader.value(i),
                sent: s,
            });
        }
        Ok(())
    }
}

/// One per-tick log in parts: rows are buffered as columns, and handed to its
/// [`ParquetParts`] in batches.
pub struct ParquetLog<R: ParquetRow> {
    parts: ParquetParts,
    columns: R::Columns,
    buffered: usize,
}

/// Rows buffered as columns before they become a batch.
const BATCH_ROWS: usize = 1 << 13;

impl<R: ParquetRow> ParquetLog<R> {
    /// Starts the log in directory `dir`.
    pub fn create(dir: &Path) -> io::Result<Self> {
        Ok(Self {
            parts: ParquetParts::create(dir, R::schema())?,
            columns: R::Columns::default(),
            buffered: 0,
        })
    }

    /// Adds a row.
    pub fn push(&mut self, row: &R) {
        row.append(&mut self.columns);
        self.buffered += 1;
        if self.buffered >= BATCH_ROWS {
            self.parts.push(R::batch(&mut self.columns));
            self.buffered = 0;
        }
    }

    /// Rows in the part under way.
    pub fn rows(&self) -> usize {
        self.parts.rows() + self.buffered
    }

    /// Writes the rows since the last part into the next part.
    pub fn close_part(&mut self) -> io::Result<()> {
        if self.buffered > 0 {
            self.parts.push(R::batch(&mut self.columns));
            self.buffered = 0;
        }
        self.parts.close_part()
    }

    /// Whether a write failed.
    pub fn failed(&self) -> Option<io::Error> {
        self.parts
            .failed
            .as_ref()
            .map(|(kind, message)| io::Error::new(*kind, message.clone()))
    }
}

/// Reads every finished part of the log in `dir`, in order.
pub fn read_parts<R: ParquetRow>(dir: &Path) -> Result<Vec<R>, (PathBuf, String)> {
    let parts = parts(dir).map_err(|e| (dir.to_path_buf(), e.to_string()))?;
    let mut rows = Vec::new();
    for p in parts {
        read_part(&p, &mut rows).map_err(|e| (p.clone(), e))?;
    }
    Ok(rows)
}

/// Reads one part.
pub fn read_part<R: ParquetRow>(path: &Path, rows: &mut Vec<R>) -> Result<(), String> {
    let file = fs::File::open(path).map_err(|e| e.to_string())?;
    let reader = ParquetRecordBatchReaderBuilder::try_new(file)
        .and_then(|b| b.build())
        .map_err(|e| e.to_string())?;
    let want = R::schema();
    for batch in reader {
        let batch = batch.map_err(|e| e.to_string())?;
        let names: Vec<&str> = batch
            .schema_ref()
            .fields()
            .iter()
            .map(|f| f.name().as_str())
            .collect();
        let expected: Vec<&str> = want.fields().iter().map(|f| f.name().as_str()).collect();
        if names != expected {
            return Err(format!(
                "columns are `{}`, expected `{}`",
                names.join(","),
                expected.join(",")
            ));
        }
        R::read(&batch, rows)?;
    }
    Ok(())
}

/// The last tick of a part (its last row's), if it has rows.
pub fn last_tick_of(path: &Path) -> Option<u64> {
    let file = fs::File::open(path).ok()?;
    let reader = ParquetRecordBatchReaderBuilder::try_new(file)
        .ok()?
        .build()
        .ok()?;
    let mut last = None;
    for batch in reader {
        let batch = batch.ok()?;
        let tick = batch
            .column_by_name("tick")?
            .as_primitive_opt::<UInt64Type>()?;
        if !tick.is_empty() {
            last = Some(tick.value(tick.len() - 1));
        }
    }
    last
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(tick: u64, robot: u32) -> TrajectoryRow {
        TrajectoryRow {
            tick,
            t: tick as f64 * 1e-3,
            robot,
            state: BodyState {
                x: -2.5,
                y: 1.0 / 3.0,
                theta: 1e-300,
                v: -0.0,
                w: 0.1 + 0.2,
            },
            u: [f64::MIN_POSITIVE, -1.7e-5],
            formation: (robot > 0).then_some(FormationError {
                separation: 0.5,
                bearing: -std::f64::consts::PI,
            }),
            e: (robot == 0).then_some([1.0, 2.0, 3.0]),
        }
    }

    #[test]
    fn rows_round_trip_through_parts_bit_for_bit() {
        let dir = std::env::temp_dir().join(format!("pq-parts-{}", std::process::id()));
        let mut log = ParquetLog::<TrajectoryRow>::create(&dir).unwrap();
        let mut want = Vec::new();
        for tick in 0..3000 {
            for robot in 0..3 {
                let r = row(tick, robot);
                log.push(&r);
                want.push(r);
            }
            if tick % 1000 == 999 {
                log.close_part().unwrap();
            }
        }
        log.close_part().unwrap();
        assert_eq!(parts(&dir).unwrap().len(), 3);
        let back: Vec<TrajectoryRow> = read_parts(&dir).unwrap();
        assert_eq!(format!("{back:?}"), format!("{want:?}"));
        assert_eq!(back[0].state.v.to_bits(), (-0.0f64).to_bits());
        assert_eq!(last_tick_of(&parts(&dir).unwrap()[1]), Some(1999));
        // A hidden part (one under way at a crash) is not read; a new log empties the directory.
        std::fs::write(dir.join(".part-00003.parquet.tmp"), b"PAR1 cut").unwrap();
        assert_eq!(read_parts::<TrajectoryRow>(&dir).unwrap().len(), want.len());
        ParquetLog::<TrajectoryRow>::create(&dir).unwrap();
        assert!(std::fs::read_dir(&dir).unwrap().next().is_none());
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn a_part_encoded_a_column_to_a_task_is_the_bytes_arrow_writer_writes() {
        // Two batches of BATCH_ROWS and a short one; then a part below the threshold.
        for n in [2 * BATCH_ROWS + 1000, 100] {
            let rows: Vec<TrajectoryRow> = (0..n as u64)
                .map(|i| {
                    let mut r = row(i / 300, (i % 300) as u32);
                    r.state.x = (i as f64).sqrt();
                    r
                })
                .collect();
            let mut want = Vec::new();
            let mut w = ArrowWriter::try_new(
                &mut want,
                TrajectoryRow::schema(),
                Some(properties(rows.len())),
            )
            .unwrap();
            let mut c = TrajectoryColumns::default();
            for batch in rows.chunks(BATCH_ROWS) {
                batch.iter().for_each(|r| r.append(&mut c));
                w.write(&TrajectoryRow::batch(&mut c)).unwrap();
            }
            w.close().unwrap();
            for threads in [1, 2, 3] {
                let dir = std::env::temp_dir()
                    .join(format!("pq-threads-{}-{n}-{threads}", std::process::id()));
                let pool = rayon::ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .build()
                    .unwrap();
                pool.install(|| {
                    let mut log = ParquetLog::<TrajectoryRow>::create(&dir).unwrap();
                    rows.iter().for_each(|r| log.push(r));
                    log.close_part().unwrap();
                });
                let got = std::fs::read(dir.join(part_name(0))).unwrap();
                assert!(got == want, "{n} rows on {threads} threads");
                let _ = std::fs::remove_dir_all(&dir);
            }
        }
    }

    #[test]
    fn a_table_written_whole_reads_back() {
        let p = std::env::temp_dir().join(format!("pq-table-{}.parquet", std::process::id()));
        let mut c = AdaptationColumns::default();
        for robot in 0..4 {
            AdaptationRow {
                tick: 7,
                t: 0.007,
                robot,
                w1_norm: (robot % 2 == 0).then_some(0.25),
                w2_norm: None,
                rho_hat: Some(1.0 / 3.0),
            }
            .append(&mut c);
        }
        write_parquet(&p, &AdaptationRow::batch(&mut c)).unwrap();
        let mut rows = Vec::new();
        read_part::<AdaptationRow>(&p, &mut rows).unwrap();
        assert_eq!(rows.len(), 4);
        assert_eq!(rows[1].w1_norm, None);
        assert_eq!(rows[2].w1_norm, Some(0.25));
        let _ = std::fs::remove_file(&p);
    }
}
