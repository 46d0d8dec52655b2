//! Generic Parquet table I/O shared by every table of the pipeline (replay, map, metrics, eval).
//!
//! Writing goes to `<path>.tmp`, is fsynced and then renamed, so a crash never leaves a
//! half-written file under the real name. Every file carries Parquet key-value metadata with
//! [`SCHEMA_KEY`] (a version string such as `replay/1`) and [`ENV_KEY`] plus table-specific keys;
//! it is plain file metadata, so `pyarrow.parquet.read_metadata(path).metadata` shows it.
//!
//! Reading validates before trusting: the file must parse as Parquet, carry the required keys and
//! the expected schema version, and hold the expected columns with the expected Arrow types.
//! Every failure is an [`Error::Table`] naming the file and the problem.
use std::collections::BTreeMap;
use std::fmt;
use std::fs::{self, File};
use std::path::{Path, PathBuf};
use std::str::FromStr;
use std::sync::Arc;

use arrow::array::{
    Array, ArrayRef, BooleanArray, FixedSizeListArray, Float32Array, LargeListArray, ListArray,
    OffsetSizeTrait, PrimitiveArray, StringArray,
};
use arrow::datatypes::{ArrowPrimitiveType, DataType, Field, FieldRef, SchemaRef};
use arrow::record_batch::{RecordBatch, RecordBatchReader};
use parquet::arrow::ArrowSchemaConverter;
use parquet::arrow::ArrowWriter;
use parquet::arrow::ProjectionMask;
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use parquet::basic::{Compression, Type as PhysicalType};
use parquet::file::metadata::KeyValue;
use parquet::file::properties::WriterProperties;

use crate::error::{Error, Result};

/// Metadata key holding the table's schema version (e.g. `replay/1`).
pub const SCHEMA_KEY: &str = "landmark.schema";
/// Metadata key holding the name of the env the table was produced with.
pub const ENV_KEY: &str = "landmark.env";

/// Key-value metadata of a table file: the schema version, the env name and any extra keys.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct TableMeta {
    pairs: BTreeMap<String, String>,
}

impl TableMeta {
    /// Metadata with the two required keys set, and the process's provenance
    /// ([`crate::provenance::entries`]: revision, machine, command line, ...).
    pub fn new(schema: impl Into<String>, env: impl Into<String>) -> Self {
        let mut pairs = crate::provenance::entries();
        pairs.insert(SCHEMA_KEY.to_string(), schema.into());
        pairs.insert(ENV_KEY.to_string(), env.into());
        TableMeta { pairs }
    }

    /// Add (or replace) an extra key, builder style.
    pub fn with(mut self, key: impl Into<String>, value: impl ToString) -> Self {
        self.insert(key, value);
        self
    }

    /// Add (or replace) an extra key.
    pub fn insert(&mut self, key: impl Into<String>, value: impl ToString) {
        self.pairs.insert(key.into(), value.to_string());
    }

    /// The schema version.
    pub fn schema(&self) -> &str {
        self.pairs.get(SCHEMA_KEY).map(String::as_str).unwrap_or("")
    }

    /// The env name.
    pub fn env(&self) -> &str {
        self.pairs.get(ENV_KEY).map(String::as_str).unwrap_or("")
    }

    /// The value under `key`, if present.
    pub fn get(&self, key: &str) -> Option<&str> {
        self.pairs.get(key).map(String::as_str)
    }

    /// All pairs, sorted by key.
    pub fn iter(&self) -> impl Iterator<Item = (&str, &str)> {
        self.pairs.iter().map(|(k, v)| (k.as_str(), v.as_str()))
    }

    fn to_key_values(&self) -> Vec<KeyValue> {
        self.pairs.iter().map(|(k, v)| KeyValue::new(k.clone(), v.clone())).collect()
    }
}

/// What to do when the destination of a write already exists.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum WriteMode {
    /// Replace it atomically (tables a stage rewrites whole: map, metrics, eval).
    Replace,
    /// Refuse with [`Error::Table`] (append-only tables such as replay shards).
    CreateNew,
}

/// A table being written: batches go to `<path>.tmp`; [`TableWriter::finish`] fsyncs and moves
/// the file to its real name. Dropping an unfinished writer deletes the temporary file.
pub struct TableWriter {
    path: PathBuf,
    tmp: PathBuf,
    /// The schema with the table's metadata, which every batch is written under.
    schema: SchemaRef,
    mode: WriteMode,
    writer: Option<ArrowWriter<File>>,
}

impl TableWriter {
    /// Start writing a table with `schema` and `meta` to `path` (parent folders are created).
    pub fn create(path: &Path, schema: SchemaRef, meta: &TableMeta, mode: WriteMode) -> Result<Self> {
        if mode == WriteMode::CreateNew && path.exists() {
            return Err(Error::table(path, "already exists; refusing to overwrite it"));
        }
        if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
            fs::create_dir_all(parent).map_err(|e| Error::io(parent, e))?;
        }
        let tmp = tmp_path(path);
        let file = File::create(&tmp).map_err(|e| Error::io(&tmp, e))?;
        let mut props = WriterProperties::builder()
            .set_compression(Compression::SNAPPY)
            .set_key_value_metadata(Some(meta.to_key_values()));
        // No dictionary for floating-point columns (observations, goals, actions, values):
        // their values hardly repeat, so the encoder would hash every value into a dictionary
        // it then abandons. That was most of a replay shard's write time (`table_io` bench).
        let leaves = ArrowSchemaConverter::new()
            .convert(&schema)
            .map_err(|e| Error::caused(format!("{}: schema has no Parquet form", path.display()), e))?;
        for column in leaves.columns() {
            if matches!(column.physical_type(), PhysicalType::FLOAT | PhysicalType::DOUBLE) {
                props = props.set_column_dictionary_enabled(column.path().clone(), false);
            }
        }
        let props = props.build();
        // The metadata goes in the Arrow schema too (stored in the footer's `ARROW:schema`), where
        // `pyarrow.parquet.read_schema(f).metadata` and most readers look for it.
        let metadata: std::collections::HashMap<String, String> = meta.pairs.clone().into_iter().collect();
        let schema = Arc::new(schema.as_ref().clone().with_metadata(metadata));
        let writer = ArrowWriter::try_new(file, schema.clone(), Some(props))
            .map_err(|e| Error::caused(format!("{}: cannot start Parquet writer", tmp.display()), e))?;
        Ok(TableWriter { path: path.to_path_buf(), tmp, schema, mode, writer: Some(writer) })
    }

    /// Append one record batch (its schema must be the writer's).
    pub fn write(&mut self, batch: &RecordBatch) -> Result<()> {
        let writer = self.writer.as_mut().expect("TableWriter used after finish");
        let batch = batch
            .clone()
            .with_schema(self.schema.clone())
            .map_err(|e| Error::caused(format!("{}: batch does not fit the table", self.tmp.display()), e))?;
        writer
            .write(&batch)
            .map_err(|e| Error::caused(format!("{}: cannot write batch", self.tmp.display()), e))
    }

    /// Close the file, fsync it and move it to its real name; returns that name.
    pub fn finish(mut self) -> Result<PathBuf> {
        let writer = self.writer.take().expect("TableWriter finished twice");
        let file = writer
            .into_inner()
            .map_err(|e| Error::caused(format!("{}: cannot finish Parquet file", self.tmp.display()), e))?;
        file.sync_all().map_err(|e| Error::io(&self.tmp, e))?;
        drop(file);
        let result = commit(&self.tmp, &self.path, self.mode);
        if result.is_err() {
            let _ = fs::remove_file(&self.tmp);
        }
        result?;
        sync_parent(&self.path);
        Ok(self.path.clone())
    }
}

impl Drop for TableWriter {
    fn drop(&mut self) {
        if self.writer.take().is_some() {
            let _ = fs::remove_file(&self.tmp);
        }
    }
}

/// Write one record batch as the whole table at `path`, atomically replacing any old file.
pub fn write_table(path: &Path, batch: &RecordBatch, meta: &TableMeta) -> Result<PathBuf> {
    write_table_with(path, batch, meta, WriteMode::Replace)
}

/// [`write_table`] with an explicit [`WriteMode`].
pub fn write_table_with(
    path: &Path,
    batch: &RecordBatch,
    meta: &TableMeta,
    mode: WriteMode,
) -> Result<PathBuf> {
    let mut writer = TableWriter::create(path, batch.schema(), meta, mode)?;
    writer.write(batch)?;
    writer.finish()
}

/// Write `bytes` as the whole file at `path` the way tables are written: to `<path>.tmp`, fsynced,
/// then renamed over any old file (parent folders are created). For small non-Parquet files of a
/// run, such as its resolved `config.toml`.
pub fn write_file_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    use std::io::Write as _;
    if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
        fs::create_dir_all(parent).map_err(|e| Error::io(parent, e))?;
    }
    let tmp = tmp_path(path);
    let written = (|| {
        let mut file = File::create(&tmp)?;
        file.write_all(bytes)?;
        file.sync_all()
    })();
    if let Err(e) = written {
        let _ = fs::remove_file(&tmp);
        return Err(Error::io(&tmp, e));
    }
    if let Err(e) = fs::rename(&tmp, path) {
        let _ = fs::remove_file(&tmp);
        return Err(Error::io(path, e));
    }
    sync_parent(path);
    Ok(())
}

/// The stem and part `(i, n)` of a shard's file name `STEM-i-of-n.parquet` (what `ablate --shard
/// i/n` writes for the table `STEM.parquet`); `None` for any other name.
pub fn shard_of(name: &str) -> Option<(&str, u32, u32)> {
    let (rest, n) = name.strip_suffix(".parquet")?.rsplit_once("-of-")?;
    let (stem, i) = rest.rsplit_once('-')?;
    let number =
        |x: &str| if !x.is_empty() && x.bytes().all(|b| b.is_ascii_digit()) { x.parse().ok() } else { None };
    Some((stem, number(i)?, number(n)?))
}

/// The temporary name a table is written under before the rename: `<path>.tmp`.
pub fn tmp_path(path: &Path) -> PathBuf {
    let mut name = path.file_name().map(|n| n.to_os_string()).unwrap_or_default();
    name.push(".tmp");
    path.with_file_name(name)
}

fn commit(tmp: &Path, path: &Path, mode: WriteMode) -> Result<()> {
    match mode {
        WriteMode::Replace => fs::rename(tmp, path).map_err(|e| Error::io(path, e)),
        WriteMode::CreateNew => {
            // A hard link fails if the name is taken, so two writers can never clobber each
            // other; fall back to a checked rename on file systems without hard links.
            match fs::hard_link(tmp, path) {
                Ok(()) => fs::remove_file(tmp).map_err(|e| Error::io(tmp, e)),
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
                    Err(Error::table(path, "already exists; refusing to overwrite it"))
                }
                Err(_) if path.exists() => {
                    Err(Error::table(path, "already exists; refusing to overwrite it"))
                }
                Err(_) => fs::rename(tmp, path).map_err(|e| Error::io(path, e)),
            }
        }
    }
}

/// Make the rename durable; best effort, since not every platform can open a folder.
fn sync_parent(path: &Path) {
    if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty())
        && let Ok(dir) = File::open(parent)
    {
        let _ = dir.sync_all();
    }
}

/// The Arrow type a column must have.
#[derive(Clone, Debug, PartialEq)]
pub enum ColumnType {
    /// Exactly this type (for list types, see [`ColumnType::Vector`] instead).
    Exact(DataType),
    /// `FixedSizeList<Float32>`: of this width, or of any width with `None`. The name and
    /// nullability of the list's item field are not checked (writers differ on them).
    Vector(Option<usize>),
}

impl ColumnType {
    /// A `FixedSizeList<Float32>` of width `width`.
    pub fn vector(width: usize) -> Self {
        ColumnType::Vector(Some(width))
    }

    /// Whether `found` satisfies this type.
    pub fn matches(&self, found: &DataType) -> bool {
        match (self, found) {
            (ColumnType::Exact(t), f) => t == f,
            (ColumnType::Vector(width), DataType::FixedSizeList(item, w)) => {
                item.data_type() == &DataType::Float32 && width.is_none_or(|width| *w as usize == width)
            }
            // Without an embedded Arrow schema (some writers drop it) Parquet only knows
            // variable lists; accept them and check the row lengths when reading.
            (ColumnType::Vector(_), DataType::List(item) | DataType::LargeList(item)) => {
                item.data_type() == &DataType::Float32
            }
            (ColumnType::Vector(_), _) => false,
        }
    }
}

impl fmt::Display for ColumnType {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ColumnType::Exact(t) => write!(f, "{t}"),
            ColumnType::Vector(Some(w)) => write!(f, "FixedSizeList({w} x Float32)"),
            ColumnType::Vector(None) => write!(f, "FixedSizeList(Float32)"),
        }
    }
}

/// The item field used for every vector column: non-nullable `Float32` named `item`.
pub fn vector_item_field() -> FieldRef {
    Arc::new(Field::new("item", DataType::Float32, false))
}

/// The Arrow type of a vector column of width `width`.
pub fn vector_type(width: usize) -> DataType {
    DataType::FixedSizeList(vector_item_field(), to_i32_width(width))
}

/// A table's columns as they are assembled, each field written beside its array (its type is
/// the array's), so a writer lists every column once and schema and data cannot drift apart.
#[derive(Default)]
pub struct Columns {
    fields: Vec<Field>,
    arrays: Vec<ArrayRef>,
}

impl Columns {
    /// No columns yet.
    pub fn new() -> Self {
        Self::default()
    }

    /// Add the non-nullable column `name` holding `array`.
    pub fn with(self, name: &str, array: impl Array + 'static) -> Self {
        self.push(name, false, Arc::new(array))
    }

    /// Add the nullable column `name` holding `array`.
    pub fn with_nullable(self, name: &str, array: impl Array + 'static) -> Self {
        self.push(name, true, Arc::new(array))
    }

    fn push(mut self, name: &str, nullable: bool, array: ArrayRef) -> Self {
        self.fields.push(Field::new(name, array.data_type().clone(), nullable));
        self.arrays.push(array);
        self
    }

    /// The record batch of the columns; `what` names the table in an error.
    pub fn batch(self, what: &str) -> Result<RecordBatch> {
        RecordBatch::try_new(Arc::new(arrow::datatypes::Schema::new(self.fields)), self.arrays)
            .map_err(|e| Error::caused(format!("cannot assemble {what}"), e))
    }
}

/// A non-nullable vector column field named `name` of width `width`.
pub fn vector_field(name: &str, width: usize) -> Field {
    Field::new(name, vector_type(width), false)
}

/// A vector column from flat row-major `values`, `width` values per row.
///
/// Panics if `width` is zero or does not divide `values.len()` (a programming error).
pub fn vector_array(values: &[f32], width: usize) -> FixedSizeListArray {
    assert!(width > 0, "vector columns need a positive width");
    assert!(values.len().is_multiple_of(width), "{} values do not split into rows of {width}", values.len());
    let values: ArrayRef = Arc::new(Float32Array::from(values.to_vec()));
    FixedSizeListArray::try_new(vector_item_field(), to_i32_width(width), values, None)
        .expect("vector column parts are consistent by construction")
}

fn to_i32_width(width: usize) -> i32 {
    i32::try_from(width).expect("vector width fits in i32")
}

/// Fail with [`Error::NonFinite`] if any of `values` (column `column` of `path`) is NaN or ±∞.
/// `width` is the number of values per row, used to report the row.
pub fn check_finite(path: &Path, column: &str, values: &[f32], width: usize) -> Result<()> {
    match values.iter().position(|v| !v.is_finite()) {
        None => Ok(()),
        Some(i) => Err(Error::NonFinite(format!(
            "column `{column}` of {} holds {} at row {}",
            path.display(),
            values[i],
            i / width.max(1)
        ))),
    }
}

/// The key–value metadata of an opened Parquet file.
fn meta_of(builder: &ParquetRecordBatchReaderBuilder<File>) -> TableMeta {
    let mut pairs = BTreeMap::new();
    if let Some(kvs) = builder.metadata().file_metadata().key_value_metadata() {
        for kv in kvs {
            if let Some(v) = &kv.value {
                pairs.insert(kv.key.clone(), v.clone());
            }
        }
    }
    TableMeta { pairs }
}

/// The key–value metadata of the Parquet table at `path`, whatever its schema version (for
/// readers such as the report that accept every version): an error where it is not Parquet.
pub fn read_meta(path: &Path) -> Result<TableMeta> {
    let file = File::open(path).map_err(|e| Error::io(path, e))?;
    let builder = ParquetRecordBatchReaderBuilder::try_new(file).map_err(|e| {
        Error::table(path, format!("not a readable Parquet file (truncated or corrupt?): {e}"))
    })?;
    Ok(meta_of(&builder))
}

/// A table file opened for reading: it parsed as Parquet and carries the expected schema
/// version; the columns are checked and read by [`TableFile::read`].
pub struct TableFile {
    path: PathBuf,
    meta: TableMeta,
    builder: ParquetRecordBatchReaderBuilder<File>,
}

impl TableFile {
    /// Open `path`, check that it is Parquet with [`SCHEMA_KEY`] = `schema` and an [`ENV_KEY`].
    pub fn open(path: &Path, schema: &str) -> Result<Self> {
        let file = File::open(path).map_err(|e| match e.kind() {
            std::io::ErrorKind::NotFound => Error::table(path, "no such table file"),
            _ => Error::io(path, e),
        })?;
        let builder = ParquetRecordBatchReaderBuilder::try_new(file).map_err(|e| {
            Error::table(path, format!("not a readable Parquet file (truncated or corrupt?): {e}"))
        })?;
        let meta = meta_of(&builder);
        for key in [SCHEMA_KEY, ENV_KEY] {
            if meta.get(key).is_none() {
                return Err(Error::table(path, format!("missing file metadata key `{key}`")));
            }
        }
        if meta.schema() != schema {
            return Err(Error::table(
                path,
                format!("schema version is `{}`, expected `{schema}`", meta.schema()),
            ));
        }
        Ok(TableFile { path: path.to_path_buf(), meta, builder })
    }

    /// The file's path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The file's key-value metadata.
    pub fn meta(&self) -> &TableMeta {
        &self.meta
    }

    /// The value of a required metadata key.
    pub fn meta_str(&self, key: &str) -> Result<&str> {
        self.meta
            .get(key)
            .ok_or_else(|| Error::table(&self.path, format!("missing file metadata key `{key}`")))
    }

    /// A required metadata key parsed as `T`.
    pub fn meta_parse<T: FromStr>(&self, key: &str) -> Result<T> {
        let raw = self.meta_str(key)?;
        raw.parse().map_err(|_| {
            Error::table(
                &self.path,
                format!("file metadata `{key}` = `{raw}` is not a valid {}", std::any::type_name::<T>()),
            )
        })
    }

    /// Number of rows in the file.
    pub fn num_rows(&self) -> usize {
        usize::try_from(self.builder.metadata().file_metadata().num_rows()).unwrap_or(0)
    }

    /// Check that `columns` exist with their types and read them (only them) into a [`Table`].
    /// Extra columns in the file are allowed and skipped.
    pub fn read(self, columns: &[(&str, ColumnType)]) -> Result<Table> {
        let schema = self.builder.schema().clone();
        let mut indices = Vec::with_capacity(columns.len());
        for (name, expected) in columns {
            let Some((index, field)) = schema.column_with_name(name) else {
                return Err(Error::table(&self.path, format!("missing column `{name}`")));
            };
            if !expected.matches(field.data_type()) {
                return Err(Error::table(
                    &self.path,
                    format!("column `{name}` has type {}, expected {expected}", field.data_type()),
                ));
            }
            indices.push(index);
        }
        // Arrow's top-level fields are the Parquet schema's root columns, in order.
        let mask = ProjectionMask::roots(self.builder.parquet_schema(), indices);
        let path = self.path;
        let reader = self
            .builder
            .with_projection(mask)
            .build()
            .map_err(|e| Error::table(&path, format!("cannot read: {e}")))?;
        let projected = reader.schema();
        let batches = reader
            .collect::<std::result::Result<Vec<_>, _>>()
            .map_err(|e| Error::table(&path, format!("corrupt data: {e}")))?;
        let batch = arrow::compute::concat_batches(&projected, &batches)
            .map_err(|e| Error::table(&path, format!("cannot assemble batches: {e}")))?;
        Ok(Table { path, meta: self.meta, batch })
    }
}

/// A validated table read into memory as one record batch.
pub struct Table {
    path: PathBuf,
    meta: TableMeta,
    batch: RecordBatch,
}

impl Table {
    /// The file it was read from.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The file's key-value metadata.
    pub fn meta(&self) -> &TableMeta {
        &self.meta
    }

    /// Number of rows.
    pub fn num_rows(&self) -> usize {
        self.batch.num_rows()
    }

    /// The columns that were read, as one batch.
    pub fn batch(&self) -> &RecordBatch {
        &self.batch
    }

    /// The column `name` (one of those passed to [`TableFile::read`]).
    pub fn column(&self, name: &str) -> Result<&ArrayRef> {
        self.batch
            .column_by_name(name)
            .ok_or_else(|| Error::table(&self.path, format!("missing column `{name}`")))
    }

    fn no_nulls(&self, name: &str, array: &dyn Array) -> Result<()> {
        match array.logical_null_count() {
            0 => Ok(()),
            n => Err(Error::table(&self.path, format!("column `{name}` holds {n} null value(s)"))),
        }
    }

    /// A primitive column without nulls, as a vector of its native values.
    pub fn primitive<T: ArrowPrimitiveType>(&self, name: &str) -> Result<Vec<T::Native>> {
        let column = self.column(name)?;
        let array = column.as_any().downcast_ref::<PrimitiveArray<T>>().ok_or_else(|| {
            Error::table(
                &self.path,
                format!("column `{name}` has type {}, expected {}", column.data_type(), T::DATA_TYPE),
            )
        })?;
        self.no_nulls(name, array)?;
        Ok(array.values().to_vec())
    }

    /// A boolean column without nulls.
    pub fn bools(&self, name: &str) -> Result<Vec<bool>> {
        let column = self.column(name)?;
        let array = column.as_any().downcast_ref::<BooleanArray>().ok_or_else(|| {
            Error::table(
                &self.path,
                format!("column `{name}` has type {}, expected Boolean", column.data_type()),
            )
        })?;
        self.no_nulls(name, array)?;
        Ok(array.values().iter().collect())
    }

    /// A `Utf8` column without nulls, as owned strings.
    pub fn strings(&self, name: &str) -> Result<Vec<String>> {
        let column = self.column(name)?;
        let array = column.as_any().downcast_ref::<StringArray>().ok_or_else(|| {
            Error::table(
                &self.path,
                format!("column `{name}` has type {}, expected Utf8", column.data_type()),
            )
        })?;
        self.no_nulls(name, array)?;
        Ok(array.iter().map(|s| s.unwrap_or_default().to_string()).collect())
    }

    /// A `Float32` column without nulls whose values must all be finite.
    pub fn finite_f32(&self, name: &str) -> Result<Vec<f32>> {
        let values = self.primitive::<arrow::datatypes::Float32Type>(name)?;
        check_finite(&self.path, name, &values, 1)?;
        Ok(values)
    }

    /// A vector column of width `width` as flat row-major values: no null rows or items, and
    /// every value finite (NaN/∞ → [`Error::NonFinite`]).
    pub fn vectors(&self, name: &str, width: usize) -> Result<Vec<f32>> {
        let column = self.column(name)?;
        let expected = ColumnType::vector(width);
        if !expected.matches(column.data_type()) {
            return Err(Error::table(
                &self.path,
                format!("column `{name}` has type {}, expected {expected}", column.data_type()),
            ));
        }
        self.no_nulls(name, column)?;
        let any = column.as_any();
        let (items, start) = if let Some(a) = any.downcast_ref::<FixedSizeListArray>() {
            (a.values(), 0)
        } else if let Some(a) = any.downcast_ref::<ListArray>() {
            (a.values(), self.check_lengths(name, a.value_offsets(), width)?)
        } else if let Some(a) = any.downcast_ref::<LargeListArray>() {
            (a.values(), self.check_lengths(name, a.value_offsets(), width)?)
        } else {
            unreachable!("matched vector types are lists")
        };
        let items = items
            .as_any()
            .downcast_ref::<Float32Array>()
            .ok_or_else(|| Error::table(&self.path, format!("column `{name}` does not hold Float32 items")))?
            .slice(start, column.len() * width);
        self.no_nulls(name, &items)?;
        let values = items.values().to_vec();
        check_finite(&self.path, name, &values, width)?;
        Ok(values)
    }

    /// Check that every row of a variable list column has `width` items; returns the first
    /// row's offset into the items.
    fn check_lengths<O: OffsetSizeTrait>(&self, name: &str, offsets: &[O], width: usize) -> Result<usize> {
        for (row, pair) in offsets.windows(2).enumerate() {
            let n = (pair[1] - pair[0]).as_usize();
            if n != width {
                return Err(Error::table(
                    &self.path,
                    format!("column `{name}` row {row} holds {n} values, expected {width}"),
                ));
            }
        }
        Ok(offsets.first().map_or(0, |o| o.as_usize()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use arrow::array::UInt32Array;
    use arrow::datatypes::{Schema, UInt32Type};

    fn sample(path: &Path, values: &[f32]) -> Result<PathBuf> {
        let schema =
            Arc::new(Schema::new(vec![Field::new("id", DataType::UInt32, false), vector_field("v", 2)]));
        let n = values.len() / 2;
        let batch = RecordBatch::try_new(
            schema,
            vec![Arc::new(UInt32Array::from_iter_values(0..n as u32)), Arc::new(vector_array(values, 2))],
        )
        .unwrap();
        write_table(path, &batch, &TableMeta::new("test/1", "line").with("k", 7))
    }

    fn columns() -> Vec<(&'static str, ColumnType)> {
        vec![("id", ColumnType::Exact(DataType::UInt32)), ("v", ColumnType::vector(2))]
    }

    #[test]
    fn round_trip_keeps_values_and_metadata() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("sub/t.parquet");
        let values = [0.5, -1.25, f32::MIN_POSITIVE, -0.0, 3.0, 1e30];
        assert_eq!(sample(&path, &values).unwrap(), path);
        assert!(!tmp_path(&path).exists(), "temporary file left behind");
        let file = TableFile::open(&path, "test/1").unwrap();
        assert_eq!(file.meta().env(), "line");
        assert_eq!(file.meta_parse::<u32>("k").unwrap(), 7);
        assert_eq!(file.num_rows(), 3);
        let table = file.read(&columns()).unwrap();
        assert_eq!(table.primitive::<UInt32Type>("id").unwrap(), vec![0, 1, 2]);
        let back = table.vectors("v", 2).unwrap();
        let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&back), bits(&values));
    }

    #[test]
    fn metadata_is_parquet_key_value_metadata() {
        // What pyarrow's `read_metadata(path).metadata` shows: the footer's key-value pairs.
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("t.parquet");
        sample(&path, &[1.0, 2.0]).unwrap();
        let reader =
            parquet::file::serialized_reader::SerializedFileReader::new(File::open(&path).unwrap()).unwrap();
        use parquet::file::reader::FileReader;
        let kvs = reader.metadata().file_metadata().key_value_metadata().unwrap();
        let get = |k: &str| kvs.iter().find(|kv| kv.key == k).and_then(|kv| kv.value.clone());
        assert_eq!(get(SCHEMA_KEY).as_deref(), Some("test/1"));
        assert_eq!(get(ENV_KEY).as_deref(), Some("line"));
        assert_eq!(get("k").as_deref(), Some("7"));
        // And what `pyarrow.parquet.read_schema(path).metadata` shows: the Arrow schema's.
        let builder = ParquetRecordBatchReaderBuilder::try_new(File::open(&path).unwrap()).unwrap();
        let meta = builder.schema().metadata();
        assert_eq!(meta.get(SCHEMA_KEY).map(String::as_str), Some("test/1"));
        assert_eq!(meta.get(ENV_KEY).map(String::as_str), Some("line"));
        assert_eq!(meta.get("k").map(String::as_str), Some("7"));
        // read_meta reads the same pairs whatever the schema version; not Parquet is an error.
        let read = read_meta(&path).unwrap();
        assert_eq!((read.schema(), read.get("k")), ("test/1", Some("7")));
        fs::write(dir.path().join("x.parquet"), b"not parquet").unwrap();
        assert!(
            read_meta(&dir.path().join("x.parquet"))
                .unwrap_err()
                .to_string()
                .contains("not a readable Parquet")
        );
    }

    #[test]
    fn float_columns_are_written_without_a_dictionary_and_integers_with_one() {
        // Repeated values, which a dictionary would encode if it were on for the floats.
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("t.parquet");
        sample(&path, &[1.0; 2000]).unwrap();
        let reader =
            parquet::file::serialized_reader::SerializedFileReader::new(File::open(&path).unwrap()).unwrap();
        use parquet::file::reader::FileReader;
        let group = reader.metadata().row_group(0);
        let dictionary = |name: &str| {
            let column = group.columns().iter().find(|c| c.column_path().parts()[0] == name).unwrap();
            column.dictionary_page_offset().is_some()
        };
        // The control: the same writer still uses a dictionary where it is on.
        assert!(dictionary("id"), "the integer column has a dictionary");
        assert!(!dictionary("v"), "the float column has no dictionary");
    }

    #[test]
    fn rejects_truncated_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("t.parquet");
        sample(&path, &[1.0, 2.0, 3.0, 4.0]).unwrap();
        let bytes = fs::read(&path).unwrap();
        fs::write(&path, &bytes[..bytes.len() / 2]).unwrap();
        let err = TableFile::open(&path, "test/1").err().unwrap();
        assert!(matches!(err, Error::Table { .. }), "{err:?}");
        let msg = err.to_string();
        assert!(msg.contains("t.parquet") && msg.contains("not a readable Parquet file"), "{msg}");
    }

    #[test]
    fn rejects_wrong_version_missing_key_and_column_types() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("t.parquet");
        sample(&path, &[1.0, 2.0]).unwrap();
        let msg = TableFile::open(&path, "test/2").err().unwrap().to_string();
        assert!(msg.contains("schema version is `test/1`, expected `test/2`"), "{msg}");

        let file = TableFile::open(&path, "test/1").unwrap();
        let msg = file.meta_str("absent").err().unwrap().to_string();
        assert!(msg.contains("missing file metadata key `absent`"), "{msg}");

        let file = TableFile::open(&path, "test/1").unwrap();
        let msg = file.read(&[("id", ColumnType::Exact(DataType::UInt64))]).err().unwrap().to_string();
        assert!(msg.contains("column `id` has type UInt32, expected UInt64"), "{msg}");

        let file = TableFile::open(&path, "test/1").unwrap();
        let msg = file.read(&[("v", ColumnType::vector(3))]).err().unwrap().to_string();
        assert!(msg.contains("column `v`") && msg.contains("expected FixedSizeList(3 x Float32)"), "{msg}");

        let file = TableFile::open(&path, "test/1").unwrap();
        let msg = file.read(&[("w", ColumnType::vector(2))]).err().unwrap().to_string();
        assert!(msg.contains("missing column `w`"), "{msg}");
    }

    #[test]
    fn rejects_missing_required_key() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("t.parquet");
        let schema = Arc::new(Schema::new(vec![Field::new("id", DataType::UInt32, false)]));
        let batch = RecordBatch::try_new(schema.clone(), vec![Arc::new(UInt32Array::from(vec![1]))]).unwrap();
        // A Parquet file written without our metadata at all.
        let mut w = ArrowWriter::try_new(File::create(&path).unwrap(), schema, None).unwrap();
        w.write(&batch).unwrap();
        w.close().unwrap();
        let msg = TableFile::open(&path, "test/1").err().unwrap().to_string();
        assert!(msg.contains("missing file metadata key `landmark.schema`"), "{msg}");
    }

    #[test]
    fn rejects_non_finite_vectors() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("t.parquet");
        sample(&path, &[1.0, 2.0, 3.0, f32::INFINITY]).unwrap();
        let table = TableFile::open(&path, "test/1").unwrap().read(&columns()).unwrap();
        let err = table.vectors("v", 2).err().unwrap();
        assert!(matches!(err, Error::NonFinite(_)), "{err:?}");
        let msg = err.to_string();
        assert!(msg.contains("column `v`") && msg.contains("t.parquet") && msg.contains("row 1"), "{msg}");
    }

    #[test]
    fn create_new_refuses_to_overwrite_and_replace_replaces() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("t.parquet");
        sample(&path, &[1.0, 2.0]).unwrap();
        sample(&path, &[3.0, 4.0, 5.0, 6.0]).unwrap();
        assert_eq!(TableFile::open(&path, "test/1").unwrap().num_rows(), 2);
        let schema = Arc::new(Schema::new(vec![Field::new("id", DataType::UInt32, false)]));
        let batch = RecordBatch::try_new(schema, vec![Arc::new(UInt32Array::from(vec![1]))]).unwrap();
        let err = write_table_with(&path, &batch, &TableMeta::new("test/1", "line"), WriteMode::CreateNew)
            .err()
            .unwrap();
        assert!(err.to_string().contains("already exists"), "{err}");
        assert_eq!(TableFile::open(&path, "test/1").unwrap().num_rows(), 2);
    }

    #[test]
    fn dropped_writer_leaves_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("t.parquet");
        let schema = Arc::new(Schema::new(vec![Field::new("id", DataType::UInt32, false)]));
        let w = TableWriter::create(&path, schema, &TableMeta::new("test/1", "line"), WriteMode::Replace)
            .unwrap();
        assert!(tmp_path(&path).exists());
        drop(w);
        assert!(!tmp_path(&path).exists() && !path.exists());
    }

    #[test]
    fn variable_lists_are_accepted_as_vectors_of_checked_width() {
        // What a writer that drops the embedded Arrow schema leaves: plain lists.
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("t.parquet");
        let rows = |lens: &[usize]| {
            let mut b = arrow::array::ListBuilder::new(arrow::array::Float32Builder::new());
            let mut x = 0.0;
            for &n in lens {
                for _ in 0..n {
                    b.values().append_value(x);
                    x += 1.0;
                }
                b.append(true);
            }
            b.finish()
        };
        let write = |lens: &[usize]| {
            let list = rows(lens);
            let schema = Arc::new(Schema::new(vec![Field::new("v", list.data_type().clone(), true)]));
            let batch = RecordBatch::try_new(schema, vec![Arc::new(list)]).unwrap();
            write_table(&path, &batch, &TableMeta::new("test/1", "line")).unwrap();
            TableFile::open(&path, "test/1").unwrap().read(&[("v", ColumnType::vector(2))]).unwrap()
        };
        assert_eq!(write(&[2, 2, 2]).vectors("v", 2).unwrap(), vec![0.0, 1.0, 2.0, 3.0, 4.0, 5.0]);
        let msg = write(&[2, 3]).vectors("v", 2).err().unwrap().to_string();
        assert!(msg.contains("column `v` row 1 holds 3 values, expected 2"), "{msg}");
    }

    #[test]
    fn shard_names_parse_to_their_table_and_part() {
        assert_eq!(shard_of("ablation-1-of-4.parquet"), Some(("ablation", 1, 4)));
        assert_eq!(shard_of("ablation-samplers-500-2-of-3.parquet"), Some(("ablation-samplers-500", 2, 3)));
        for other in [
            "ablation.parquet",
            "ablation-samplers-500.parquet",
            "a-x-of-2.parquet",
            "a-1-of-.parquet",
            "a-1-of-2.csv",
        ] {
            assert_eq!(shard_of(other), None, "{other}");
        }
    }
}
