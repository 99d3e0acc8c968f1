//! A sweep's rows on disk, committed in atomic batches so that a sweep
//! killed part-way loses no finished run and can be resumed.
//!
//! A store is a directory:
//!
//! | file | what |
//! |---|---|
//! | `sweep.json` | the sweep's name, its [fingerprint](super::Sweep::fingerprint) and its columns (name and kind), written first |
//! | `rows/part-NNNNNN.parquet` | one Parquet file per committed batch of rows (any order of runs) |
//! | `rows.csv` | at the end ([`Store::finish`]): every row of every part, sorted by run |
//! | `sweep.lock` | held (advisory `flock`) while a process writes the store |
//!
//! Every file is written under a temporary name in its own directory
//! (`.NAME.tmp`), flushed to the disk (`fsync`) and renamed, and the
//! directory is synced: a file with its final name is always complete. A
//! process killed while writing leaves at most a temporary, which the next
//! [`Store::open`] deletes; the runs of that batch simply run again.
//!
//! # Parquet
//!
//! Written with the `parquet` crate's low-level [`SerializedFileWriter`]
//! (no Arrow), one row group per part, snappy-compressed, a flat schema
//! from the columns: [`Kind::Int`] → `INT64` required, [`Kind::Float`] →
//! `DOUBLE` optional (null where the run has no value), [`Kind::Text`] →
//! `BYTE_ARRAY` (`UTF8`/string) required. pandas (`pd.read_parquet(dir +
//! "/rows")`) and pyarrow read the parts as one data set. Each part's
//! key-value metadata carries `orrery.sweep` and `orrery.fingerprint`.
//!
//! # Resuming
//!
//! [`Store::open`] on a directory holding a store of the same fingerprint
//! reads its parts: [`Store::done`] is the set of runs already written,
//! and new parts continue the numbering. A store of another fingerprint
//! (another sweep, or the same sweep file after an edit of it, its model
//! or its scenario) is refused unless `fresh` is given, which deletes the
//! store's own files (never other files of the directory). A non-empty
//! directory that is not a store is refused either way.

use super::row::{Column, Kind, Row, Value};
use parquet::basic::{Compression, LogicalType, Repetition, Type as PhysicalType};
use parquet::data_type::{ByteArray, ByteArrayType, DoubleType, Int64Type};
use parquet::file::metadata::KeyValue;
use parquet::file::properties::WriterProperties;
use parquet::file::reader::{FileReader, SerializedFileReader};
use parquet::file::writer::SerializedFileWriter;
use parquet::record::Field;
use parquet::schema::types::Type;
use serde::{Deserialize, Serialize};
use std::collections::BTreeSet;
use std::fs::{self, File};
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// The manifest's file name.
pub const MANIFEST: &str = "sweep.json";
/// The directory of the Parquet parts.
pub const ROWS_DIR: &str = "rows";
/// The merged rows, written by [`Store::finish`].
pub const ROWS_CSV: &str = "rows.csv";
/// The lock file held while a process writes the store.
pub const LOCK: &str = "sweep.lock";

/// What went wrong with a store: the file or directory, and what.
#[derive(Debug, thiserror::Error)]
#[error("{}: {message}", path.display())]
pub struct StoreError {
    /// The file or directory concerned.
    pub path: PathBuf,
    /// What is wrong, and what to do about it.
    pub message: String,
}

impl StoreError {
    fn new(path: &Path, message: impl Into<String>) -> StoreError {
        StoreError {
            path: path.to_path_buf(),
            message: message.into(),
        }
    }

    fn io(path: &Path, what: &str, e: std::io::Error) -> StoreError {
        StoreError::new(path, format!("cannot {what}: {e}"))
    }
}

/// `sweep.json`: what decides whether a directory's rows belong to a sweep.
#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct Manifest {
    /// Format of the store; a later incompatible layout gets another.
    format: u32,
    name: String,
    fingerprint: String,
    columns: Vec<ManifestColumn>,
}

const FORMAT: u32 = 1;

#[derive(Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
struct ManifestColumn {
    name: String,
    /// `Int`, `Float` or `Text` (the [`Kind`]'s name).
    kind: String,
}

fn kind_name(kind: Kind) -> &'static str {
    match kind {
        Kind::Int => "Int",
        Kind::Float => "Float",
        Kind::Text => "Text",
    }
}

fn kind_of(name: &str) -> Option<Kind> {
    match name {
        "Int" => Some(Kind::Int),
        "Float" => Some(Kind::Float),
        "Text" => Some(Kind::Text),
        _ => None,
    }
}

/// A store open for writing (see the [module docs](self)).
pub struct Store {
    dir: PathBuf,
    name: String,
    fingerprint: String,
    columns: Vec<Column>,
    schema: Arc<Type>,
    done: BTreeSet<usize>,
    next_part: usize,
    resumed: bool,
    /// Held for the store's lifetime: a second writer is refused.
    _lock: File,
}

impl Store {
    /// Opens the store of the sweep `name` with `fingerprint` and `columns`
    /// in `dir`: creates it (and `dir`) when missing, resumes it when it
    /// holds the same sweep, refuses another sweep's store unless `fresh`
    /// (which deletes the old store's files first), and refuses a
    /// non-empty directory that is not a store.
    pub fn open(
        dir: &Path,
        name: &str,
        fingerprint: &str,
        columns: &[Column],
        fresh: bool,
    ) -> Result<Store, StoreError> {
        if columns.first().map(|c| (c.name.as_str(), c.kind)) != Some(("run", Kind::Int)) {
            return Err(StoreError::new(
                dir,
                "internal error: a sweep's first column must be `run` (Int)",
            ));
        }
        let schema = Arc::new(schema(columns).map_err(|e| StoreError::new(dir, e))?);
        if dir.exists() && !dir.is_dir() {
            return Err(StoreError::new(
                dir,
                "is not a directory; pass another --out",
            ));
        }
        fs::create_dir_all(dir).map_err(|e| StoreError::io(dir, "create the directory", e))?;
        let lock = lock(dir)?;
        let manifest_path = dir.join(MANIFEST);
        let mut resumed = false;
        if manifest_path.exists() {
            let old = read_manifest(dir)?;
            let same = old.fingerprint == fingerprint && old.columns == manifest_columns(columns);
            if fresh {
                clear(dir)?;
            } else if !same {
                return Err(StoreError::new(
                    dir,
                    format!(
                        "holds the rows of another sweep (`{}`, fingerprint {}; this is `{name}`, fingerprint {fingerprint}: \
                         the sweep file, its model or its scenario differ); pass --fresh to replace them, or another --out",
                        old.name, old.fingerprint
                    ),
                ));
            } else {
                resumed = true;
            }
        } else {
            // A `rows` directory with parts but no manifest is not ours to delete.
            let rows_is_empty = parts(dir)?.is_empty();
            let foreign: Vec<String> = fs::read_dir(dir)
                .map_err(|e| StoreError::io(dir, "list the directory", e))?
                .filter_map(|e| e.ok())
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .filter(|n| n != LOCK && !(n == ROWS_DIR && rows_is_empty) && !is_temporary(n))
                .collect();
            if !foreign.is_empty() {
                return Err(StoreError::new(
                    dir,
                    format!(
                        "is not empty and holds no sweep store ({MANIFEST} is missing; found `{}`); pass another --out",
                        foreign[0]
                    ),
                ));
            }
            // A store whose manifest was never written has no part either
            // (the manifest comes first); only temporaries can be left.
            clear(dir)?;
        }
        if !resumed {
            let manifest = Manifest {
                format: FORMAT,
                name: name.to_string(),
                fingerprint: fingerprint.to_string(),
                columns: manifest_columns(columns),
            };
            let text = serde_json::to_string_pretty(&manifest)
                .map_err(|e| StoreError::new(&manifest_path, format!("cannot encode: {e}")))?;
            write_atomic(&manifest_path, |w| w.write_all((text + "\n").as_bytes()))?;
        }
        let rows_dir = dir.join(ROWS_DIR);
        fs::create_dir_all(&rows_dir)
            .map_err(|e| StoreError::io(&rows_dir, "create the directory", e))?;
        remove_temporaries(dir)?;
        remove_temporaries(&rows_dir)?;
        let parts = parts(dir)?;
        let mut done = BTreeSet::new();
        for (_, path) in &parts {
            for row in read_part(path, columns)? {
                let run = row.run().ok_or_else(|| {
                    StoreError::new(path, "a row has no valid `run` (not a part of this store?)")
                })?;
                if !done.insert(run) {
                    return Err(StoreError::new(
                        path,
                        format!("run {run} is in two parts; pass --fresh to start over"),
                    ));
                }
            }
        }
        let next_part = parts.last().map_or(0, |(n, _)| n + 1);
        Ok(Store {
            dir: dir.to_path_buf(),
            name: name.to_string(),
            fingerprint: fingerprint.to_string(),
            columns: columns.to_vec(),
            schema,
            done,
            next_part,
            resumed,
            _lock: lock,
        })
    }

    /// [`Store::open`] for a loaded sweep.
    pub fn for_sweep(dir: &Path, sweep: &super::Sweep, fresh: bool) -> Result<Store, StoreError> {
        Store::open(
            dir,
            sweep.name(),
            &sweep.fingerprint(),
            sweep.columns(),
            fresh,
        )
    }

    /// The store's directory.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// The columns every row has.
    pub fn columns(&self) -> &[Column] {
        &self.columns
    }

    /// The runs whose rows are in complete parts: a resumed sweep skips them.
    pub fn done(&self) -> &BTreeSet<usize> {
        &self.done
    }

    /// Whether the store already existed with this sweep (a resumed sweep).
    pub fn resumed(&self) -> bool {
        self.resumed
    }

    /// Writes `rows` as one new part, atomically: after it returns they
    /// survive a kill; before, none of them is in the store. A row whose
    /// values do not match the columns, or whose run is already in the
    /// store (or twice in `rows`), is an error and nothing is written.
    pub fn commit(&mut self, rows: &[Row]) -> Result<(), StoreError> {
        if rows.is_empty() {
            return Ok(());
        }
        let path = self
            .dir
            .join(ROWS_DIR)
            .join(format!("part-{:06}.parquet", self.next_part));
        let mut runs = BTreeSet::new();
        for row in rows {
            check_row(row, &self.columns).map_err(|e| StoreError::new(&path, e))?;
            let run = row
                .run()
                .ok_or_else(|| StoreError::new(&path, "a row without a run"))?;
            if self.done.contains(&run) || !runs.insert(run) {
                return Err(StoreError::new(
                    &path,
                    format!("internal error: run {run} is already in the store"),
                ));
            }
        }
        let props = Arc::new(
            WriterProperties::builder()
                .set_compression(Compression::SNAPPY)
                .set_created_by(format!("orrery {}", env!("CARGO_PKG_VERSION")))
                .set_key_value_metadata(Some(vec![
                    KeyValue::new("orrery.sweep".into(), self.name.clone()),
                    KeyValue::new("orrery.fingerprint".into(), self.fingerprint.clone()),
                ]))
                .build(),
        );
        let schema = self.schema.clone();
        let columns = &self.columns;
        write_atomic(&path, |w| {
            write_part(w, schema, props, columns, rows).map_err(std::io::Error::other)
        })?;
        self.next_part += 1;
        self.done.extend(runs);
        Ok(())
    }

    /// Merges every part into `rows.csv` (sorted by run, written
    /// atomically) and returns the rows in that order.
    pub fn finish(&self) -> Result<Vec<Row>, StoreError> {
        let rows = read_parts(&self.dir, &self.columns)?;
        let path = self.dir.join(ROWS_CSV);
        write_atomic(&path, |w| write_csv(w, &self.columns, &rows))?;
        Ok(rows)
    }
}

/// The columns of the store in `dir` (from its `sweep.json`).
pub fn read_columns(dir: &Path) -> Result<Vec<Column>, StoreError> {
    let manifest = read_manifest(dir)?;
    manifest_to_columns(dir, &manifest)
}

/// Every row of the store in `dir`, from its complete parts (temporaries
/// are ignored), sorted by run.
pub fn read_rows(dir: &Path) -> Result<Vec<Row>, StoreError> {
    let columns = read_columns(dir)?;
    read_parts(dir, &columns)
}

fn manifest_columns(columns: &[Column]) -> Vec<ManifestColumn> {
    columns
        .iter()
        .map(|c| ManifestColumn {
            name: c.name.clone(),
            kind: kind_name(c.kind).to_string(),
        })
        .collect()
}

fn manifest_to_columns(dir: &Path, manifest: &Manifest) -> Result<Vec<Column>, StoreError> {
    manifest
        .columns
        .iter()
        .map(|c| {
            Ok(Column {
                name: c.name.clone(),
                kind: kind_of(&c.kind).ok_or_else(|| {
                    StoreError::new(
                        &dir.join(MANIFEST),
                        format!(
                            "column `{}` has kind `{}`; expected `Int`, `Float` or `Text`",
                            c.name, c.kind
                        ),
                    )
                })?,
            })
        })
        .collect()
}

fn read_manifest(dir: &Path) -> Result<Manifest, StoreError> {
    let path = dir.join(MANIFEST);
    let text = fs::read_to_string(&path).map_err(|e| StoreError::io(&path, "read", e))?;
    let manifest: Manifest = serde_json::from_str(&text).map_err(|e| {
        StoreError::new(
            &path,
            format!(
                "is not a sweep manifest ({e}); pass --fresh to replace the store, or another --out"
            ),
        )
    })?;
    if manifest.format != FORMAT {
        return Err(StoreError::new(
            &path,
            format!(
                "store format {} (this orrery writes {FORMAT}); pass --fresh or another --out",
                manifest.format
            ),
        ));
    }
    Ok(manifest)
}

/// Holds `dir/sweep.lock` (released by the OS when the process dies).
fn lock(dir: &Path) -> Result<File, StoreError> {
    let path = dir.join(LOCK);
    let file = File::options()
        .create(true)
        .truncate(false)
        .write(true)
        .open(&path)
        .map_err(|e| StoreError::io(&path, "create the lock file", e))?;
    match file.try_lock() {
        Ok(()) => Ok(file),
        Err(fs::TryLockError::WouldBlock) => Err(StoreError::new(
            dir,
            "another process is writing this sweep store; wait for it, or pass another --out",
        )),
        Err(fs::TryLockError::Error(e)) => Err(StoreError::io(&path, "lock", e)),
    }
}

/// Deletes the store's own files (manifest, parts, merged rows), keeping
/// anything else the directory holds (the figures are rewritten by the
/// next sweep's end).
fn clear(dir: &Path) -> Result<(), StoreError> {
    for name in [MANIFEST, ROWS_CSV] {
        let path = dir.join(name);
        if path.exists() {
            fs::remove_file(&path).map_err(|e| StoreError::io(&path, "delete", e))?;
        }
    }
    let rows = dir.join(ROWS_DIR);
    if rows.is_dir() {
        for entry in fs::read_dir(&rows).map_err(|e| StoreError::io(&rows, "list", e))? {
            let entry = entry.map_err(|e| StoreError::io(&rows, "list", e))?;
            let name = entry.file_name().to_string_lossy().into_owned();
            if part_number(&name).is_some() || is_temporary(&name) {
                let path = entry.path();
                fs::remove_file(&path).map_err(|e| StoreError::io(&path, "delete", e))?;
            }
        }
    }
    remove_temporaries(dir)
}

fn is_temporary(name: &str) -> bool {
    name.starts_with('.') && name.ends_with(".tmp")
}

fn remove_temporaries(dir: &Path) -> Result<(), StoreError> {
    if !dir.is_dir() {
        return Ok(());
    }
    for entry in fs::read_dir(dir).map_err(|e| StoreError::io(dir, "list", e))? {
        let entry = entry.map_err(|e| StoreError::io(dir, "list", e))?;
        if is_temporary(&entry.file_name().to_string_lossy()) {
            let path = entry.path();
            fs::remove_file(&path).map_err(|e| StoreError::io(&path, "delete the leftover", e))?;
        }
    }
    Ok(())
}

/// `part-000012.parquet` → 12.
fn part_number(name: &str) -> Option<usize> {
    let digits = name.strip_prefix("part-")?.strip_suffix(".parquet")?;
    if digits.len() >= 6 && digits.bytes().all(|b| b.is_ascii_digit()) {
        digits.parse().ok()
    } else {
        None
    }
}

/// The complete parts of the store in `dir`, by number.
fn parts(dir: &Path) -> Result<Vec<(usize, PathBuf)>, StoreError> {
    let rows = dir.join(ROWS_DIR);
    if !rows.is_dir() {
        return Ok(Vec::new());
    }
    let mut parts = Vec::new();
    for entry in fs::read_dir(&rows).map_err(|e| StoreError::io(&rows, "list", e))? {
        let entry = entry.map_err(|e| StoreError::io(&rows, "list", e))?;
        if let Some(n) = part_number(&entry.file_name().to_string_lossy()) {
            parts.push((n, entry.path()));
        }
    }
    parts.sort();
    Ok(parts)
}

fn read_parts(dir: &Path, columns: &[Column]) -> Result<Vec<Row>, StoreError> {
    let mut rows = Vec::new();
    for (_, path) in parts(dir)? {
        rows.extend(read_part(&path, columns)?);
    }
    rows.sort_by_key(|r| r.run());
    for pair in rows.windows(2) {
        if pair[0].run() == pair[1].run() {
            return Err(StoreError::new(
                &dir.join(ROWS_DIR),
                format!(
                    "run {} is in two parts; pass --fresh to start over",
                    pair[0].run().unwrap_or_default()
                ),
            ));
        }
    }
    Ok(rows)
}

/// The Parquet schema of `columns`.
fn schema(columns: &[Column]) -> Result<Type, String> {
    let fields = columns
        .iter()
        .map(|c| {
            let builder = match c.kind {
                Kind::Int => Type::primitive_type_builder(&c.name, PhysicalType::INT64)
                    .with_repetition(Repetition::REQUIRED),
                Kind::Float => Type::primitive_type_builder(&c.name, PhysicalType::DOUBLE)
                    .with_repetition(Repetition::OPTIONAL),
                Kind::Text => Type::primitive_type_builder(&c.name, PhysicalType::BYTE_ARRAY)
                    .with_repetition(Repetition::REQUIRED)
                    .with_logical_type(Some(LogicalType::String)),
            };
            builder
                .build()
                .map(Arc::new)
                .map_err(|e| format!("column `{}`: {e}", c.name))
        })
        .collect::<Result<Vec<_>, String>>()?;
    Type::group_type_builder("sweep")
        .with_fields(fields)
        .build()
        .map_err(|e| e.to_string())
}

fn check_row(row: &Row, columns: &[Column]) -> Result<(), String> {
    if row.values.len() != columns.len() {
        return Err(format!(
            "internal error: a row of {} values for {} columns",
            row.values.len(),
            columns.len()
        ));
    }
    for (v, c) in row.values.iter().zip(columns) {
        let ok = matches!(
            (v, c.kind),
            (Value::Int(_), Kind::Int)
                | (Value::Float(_), Kind::Float)
                | (Value::Text(_), Kind::Text)
        );
        if !ok {
            return Err(format!(
                "internal error: column `{}` is {} but a row has {v:?}",
                c.name,
                kind_name(c.kind)
            ));
        }
    }
    Ok(())
}

fn write_part<W: Write + Send>(
    out: W,
    schema: Arc<Type>,
    props: Arc<WriterProperties>,
    columns: &[Column],
    rows: &[Row],
) -> Result<(), parquet::errors::ParquetError> {
    let mut writer = SerializedFileWriter::new(out, schema, props)?;
    let mut group = writer.next_row_group()?;
    let mut k = 0;
    while let Some(mut col) = group.next_column()? {
        let values = rows.iter().map(|r| &r.values[k]);
        match columns[k].kind {
            Kind::Int => {
                let v: Vec<i64> = values
                    .map(|v| if let Value::Int(i) = v { *i } else { 0 })
                    .collect();
                col.typed::<Int64Type>().write_batch(&v, None, None)?;
            }
            Kind::Float => {
                let cells: Vec<Option<f64>> = values
                    .map(|v| if let Value::Float(f) = v { *f } else { None })
                    .collect();
                let present: Vec<f64> = cells.iter().flatten().copied().collect();
                let levels: Vec<i16> = cells.iter().map(|c| i16::from(c.is_some())).collect();
                col.typed::<DoubleType>()
                    .write_batch(&present, Some(&levels), None)?;
            }
            Kind::Text => {
                let v: Vec<ByteArray> = values
                    .map(|v| match v {
                        Value::Text(s) => ByteArray::from(s.as_str()),
                        _ => ByteArray::from(""),
                    })
                    .collect();
                col.typed::<ByteArrayType>().write_batch(&v, None, None)?;
            }
        }
        col.close()?;
        k += 1;
    }
    group.close()?;
    writer.close()?;
    Ok(())
}

/// The rows of one part, checked against `columns` (names, kinds, nulls).
fn read_part(path: &Path, columns: &[Column]) -> Result<Vec<Row>, StoreError> {
    let bad = |m: String| {
        StoreError::new(
            path,
            format!("{m}; the store is damaged: pass --fresh to start over, or another --out"),
        )
    };
    let file = File::open(path).map_err(|e| StoreError::io(path, "open", e))?;
    let reader = SerializedFileReader::new(file).map_err(|e| bad(format!("not Parquet ({e})")))?;
    let fields = reader.metadata().file_metadata().schema().get_fields();
    let names: Vec<&str> = fields.iter().map(|f| f.name()).collect();
    let expected: Vec<&str> = columns.iter().map(|c| c.name.as_str()).collect();
    if names != expected {
        return Err(bad(format!(
            "has the columns {names:?}, not those of the sweep ({expected:?})"
        )));
    }
    let iter = reader
        .get_row_iter(None)
        .map_err(|e| bad(format!("cannot read ({e})")))?;
    let mut rows = Vec::new();
    for record in iter {
        let record = record.map_err(|e| bad(format!("cannot read ({e})")))?;
        let mut values = Vec::with_capacity(columns.len());
        for ((name, field), column) in record.get_column_iter().zip(columns) {
            let value = match (column.kind, field) {
                (Kind::Int, Field::Long(i)) => Value::Int(*i),
                (Kind::Float, Field::Double(f)) => Value::Float(Some(*f)),
                (Kind::Float, Field::Null) => Value::Float(None),
                (Kind::Text, Field::Str(s)) => Value::Text(s.clone()),
                (kind, other) => {
                    return Err(bad(format!(
                        "column `{name}` holds {other:?}, expected {}",
                        kind_name(kind)
                    )));
                }
            };
            values.push(value);
        }
        rows.push(Row { values });
    }
    Ok(rows)
}

/// `rows.csv`: a header of column names, a line per row; ints as decimals,
/// floats as their shortest round-tripping decimals (empty when null),
/// text quoted where CSV needs it.
fn write_csv<W: Write>(out: W, columns: &[Column], rows: &[Row]) -> std::io::Result<()> {
    let mut w = csv::Writer::from_writer(out);
    let err = |e: csv::Error| std::io::Error::other(e.to_string());
    w.write_record(columns.iter().map(|c| c.name.as_str()))
        .map_err(err)?;
    let mut buf = ryu::Buffer::new();
    for row in rows {
        for v in &row.values {
            match v {
                Value::Int(i) => w.write_field(i.to_string()),
                Value::Float(Some(f)) => w.write_field(buf.format(*f)),
                Value::Float(None) => w.write_field(""),
                Value::Text(s) => w.write_field(s),
            }
            .map_err(err)?;
        }
        w.write_record(None::<&[u8]>).map_err(err)?;
    }
    w.flush()
}

/// Writes `path` through a temporary in the same directory, synced and
/// renamed, then syncs the directory: `path` is whole or absent.
fn write_atomic(
    path: &Path,
    write: impl FnOnce(&mut BufWriter<File>) -> std::io::Result<()>,
) -> Result<(), StoreError> {
    let dir = path.parent().unwrap_or(Path::new("."));
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = dir.join(format!(".{name}.tmp"));
    let result = (|| {
        let file = File::create(&tmp)?;
        let mut w = BufWriter::new(file);
        write(&mut w)?;
        let file = w.into_inner().map_err(|e| e.into_error())?;
        file.sync_all()?;
        drop(file);
        fs::rename(&tmp, path)?;
        // The rename itself reaches the disk with the directory.
        File::open(dir)?.sync_all()
    })();
    result.map_err(|e| {
        let _ = fs::remove_file(&tmp);
        StoreError::io(path, "write", e)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn columns() -> Vec<Column> {
        let c = |name: &str, kind| Column {
            name: name.into(),
            kind,
        };
        vec![
            c("run", Kind::Int),
            c("x", Kind::Float),
            c("status", Kind::Text),
            c("error", Kind::Text),
            c("steps", Kind::Int),
            c("m", Kind::Float),
        ]
    }

    fn row(run: i64, x: f64, m: Option<f64>, error: &str) -> Row {
        Row {
            values: vec![
                Value::Int(run),
                Value::Float(Some(x)),
                Value::Text(if error.is_empty() { "ok" } else { "failed" }.into()),
                Value::Text(error.into()),
                Value::Int(if error.is_empty() { run % 1000 + 1 } else { 0 }),
                Value::Float(m),
            ],
        }
    }

    #[test]
    fn parts_round_trip_ints_nulls_and_text() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("store");
        let mut store = Store::open(&out, "t", "f1", &columns(), false).unwrap();
        assert!(store.done().is_empty());
        assert!(!store.resumed());
        let a = vec![
            row(3, 0.1, Some(-1.5e-300), ""),
            row(
                0,
                -2.0,
                None,
                "step size 1e-14 at t = 0.3 s, \"quoted\", ünïcode\nline 2",
            ),
        ];
        let b = vec![
            row(1, 1.0 / 3.0, Some(f64::MAX), ""),
            row(i64::MAX, 0.0, None, ""),
        ];
        store.commit(&a).unwrap();
        store.commit(&b).unwrap();
        store.commit(&[]).unwrap();
        assert_eq!(
            store.done().iter().copied().collect::<Vec<_>>(),
            vec![0, 1, 3, i64::MAX as usize]
        );
        assert!(out.join("rows/part-000000.parquet").is_file());
        assert!(out.join("rows/part-000001.parquet").is_file());
        assert!(!out.join("rows/part-000002.parquet").exists());
        let rows = store.finish().unwrap();
        let expected = vec![b[0].clone(), a[1].clone(), a[0].clone(), b[1].clone()];
        let expected = {
            let mut e = expected;
            e.sort_by_key(|r| r.run());
            e
        };
        assert_eq!(rows, expected);
        assert_eq!(read_rows(&out).unwrap(), expected);
        assert_eq!(read_columns(&out).unwrap(), columns());

        // The CSV: read back independently with the csv crate.
        let mut csv = csv::Reader::from_path(out.join(ROWS_CSV)).unwrap();
        let header: Vec<String> = csv.headers().unwrap().iter().map(String::from).collect();
        assert_eq!(header, ["run", "x", "status", "error", "steps", "m"]);
        let records: Vec<csv::StringRecord> = csv.records().map(|r| r.unwrap()).collect();
        assert_eq!(records.len(), 4);
        assert_eq!(&records[0][0], "0");
        assert_eq!(&records[0][1], "-2.0");
        assert_eq!(&records[0][2], "failed");
        assert_eq!(
            &records[0][3],
            "step size 1e-14 at t = 0.3 s, \"quoted\", ünïcode\nline 2"
        );
        assert_eq!(&records[0][5], "");
        assert_eq!(records[1][1].parse::<f64>().unwrap(), 1.0 / 3.0);
        assert_eq!(records[2][5].parse::<f64>().unwrap(), -1.5e-300);
        assert_eq!(&records[3][0], &i64::MAX.to_string());
    }

    #[test]
    fn reopening_resumes_and_a_torn_temporary_is_removed() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path();
        {
            let mut store = Store::open(out, "t", "f1", &columns(), false).unwrap();
            store.commit(&[row(5, 1.0, Some(2.0), "")]).unwrap();
        }
        // A killed writer's half-written part: the first bytes of a real one.
        let whole = fs::read(out.join("rows/part-000000.parquet")).unwrap();
        let torn = out.join("rows/.part-000001.parquet.tmp");
        fs::write(&torn, &whole[..whole.len() / 2]).unwrap();
        let csv_tmp = out.join(".rows.csv.tmp");
        fs::write(&csv_tmp, "run,x\n1,").unwrap();

        assert_eq!(read_rows(out).unwrap(), vec![row(5, 1.0, Some(2.0), "")]);
        let mut store = Store::open(out, "t", "f1", &columns(), false).unwrap();
        assert!(store.resumed());
        assert!(!torn.exists() && !csv_tmp.exists());
        assert_eq!(store.done().iter().copied().collect::<Vec<_>>(), vec![5]);
        store.commit(&[row(6, 1.0, None, "")]).unwrap();
        assert!(out.join("rows/part-000001.parquet").is_file());
        // A run already in the store is refused, and nothing is written.
        let err = store.commit(&[row(7, 0.0, None, ""), row(5, 0.0, None, "")]);
        assert!(err.unwrap_err().message.contains("run 5 is already"));
        assert!(!out.join("rows/part-000002.parquet").exists());
        assert_eq!(store.finish().unwrap().len(), 2);
    }

    #[test]
    fn another_sweeps_store_is_refused_unless_fresh() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path();
        {
            let mut store = Store::open(out, "a", "f1", &columns(), false).unwrap();
            store.commit(&[row(0, 1.0, None, "")]).unwrap();
            store.finish().unwrap();
        }
        let err = Store::open(out, "b", "f2", &columns(), false)
            .err()
            .unwrap()
            .to_string();
        assert!(err.starts_with(&out.display().to_string()), "{err}");
        assert!(err.contains("--fresh") && err.contains("--out"), "{err}");
        assert!(err.contains("`a`") && err.contains("`b`"), "{err}");
        // Same fingerprint, other columns: also another sweep.
        let mut fewer = columns();
        fewer.pop();
        assert!(Store::open(out, "a", "f1", &fewer, false).is_err());

        fs::write(out.join("notes.txt"), "mine").unwrap();
        let store = Store::open(out, "b", "f2", &columns(), true).unwrap();
        assert!(store.done().is_empty() && !store.resumed());
        assert!(!out.join(ROWS_CSV).exists());
        assert!(
            out.join("notes.txt").exists(),
            "--fresh deletes only the store's files"
        );
        assert_eq!(read_rows(out).unwrap(), Vec::<Row>::new());
    }

    #[test]
    fn a_directory_that_is_not_a_store_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        fs::write(dir.path().join("results.csv"), "t\n0\n").unwrap();
        for fresh in [false, true] {
            let err = Store::open(dir.path(), "a", "f", &columns(), fresh)
                .err()
                .unwrap();
            assert!(err.message.contains("results.csv"), "{err}");
        }
        assert!(dir.path().join("results.csv").exists());
    }

    #[test]
    fn a_second_writer_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        let _first = Store::open(dir.path(), "a", "f", &columns(), false).unwrap();
        let err = Store::open(dir.path(), "a", "f", &columns(), false)
            .err()
            .unwrap();
        assert!(err.message.contains("another process"), "{err}");
    }

    #[test]
    fn a_row_of_the_wrong_shape_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        let mut store = Store::open(dir.path(), "a", "f", &columns(), false).unwrap();
        let mut bad = row(0, 1.0, None, "");
        bad.values[1] = Value::Int(1);
        assert!(store.commit(&[bad]).is_err());
        let mut short = row(0, 1.0, None, "");
        short.values.pop();
        assert!(store.commit(&[short]).is_err());
        assert!(store.done().is_empty());
    }

    #[test]
    fn part_names() {
        assert_eq!(part_number("part-000012.parquet"), Some(12));
        assert_eq!(part_number("part-1234567.parquet"), Some(1234567));
        assert_eq!(part_number("part-12.parquet"), None);
        assert_eq!(part_number(".part-000012.parquet.tmp"), None);
        assert!(is_temporary(".part-000012.parquet.tmp"));
    }
}
