//! Shared plumbing: column specifications, schema validation, typed column extraction, and the
//! one Parquet writer and reader every table goes through.

use crate::config::AxisValue;
use crate::model::names::Named;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering as AtomicOrdering};

use polars::io::HiveOptions;
use polars::prelude::*;
use polars_arrow::bitmap::Bitmap;

use super::{TableError, write_atomic};

/// The logical type of a table column, as stored in Parquet.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Kind {
    /// UInt32, no nulls.
    U32,
    /// Float64, finite, no nulls.
    F64,
    /// Float64, finite or null.
    OptF64,
    /// String (UTF-8), no nulls.
    Str,
}

impl Kind {
    pub(crate) fn dtype(self) -> DataType {
        match self {
            Kind::U32 => DataType::UInt32,
            Kind::F64 | Kind::OptF64 => DataType::Float64,
            Kind::Str => DataType::String,
        }
    }

    fn describe(self) -> &'static str {
        match self {
            Kind::U32 => "UInt32",
            Kind::F64 => "Float64",
            Kind::OptF64 => "nullable Float64",
            Kind::Str => "String",
        }
    }
}

/// One column of a table: name, type.
pub(crate) type ColumnSpec = (&'static str, Kind);

/// Checks that `schema` has every column of `spec` with the right type (extra columns are
/// ignored).
pub(crate) fn validate_schema(
    path: &Path,
    table: &'static str,
    schema: &Schema,
    spec: &[ColumnSpec],
) -> Result<(), TableError> {
    for &(name, kind) in spec {
        match schema.get(name) {
            None => {
                return Err(TableError::MissingColumn {
                    path: path.to_path_buf(),
                    table,
                    column: name.to_string(),
                    expected: kind.describe().to_string(),
                });
            }
            Some(dt) if *dt != kind.dtype() => {
                return Err(TableError::WrongType {
                    path: path.to_path_buf(),
                    table,
                    column: name.to_string(),
                    expected: kind.describe().to_string(),
                    found: format!("{dt:?}"),
                });
            }
            Some(_) => {}
        }
    }
    Ok(())
}

/// Runs a polars call on a file, turning an error or a panic (polars does not check every
/// corruption) into a [`TableError`] naming the file.
pub(crate) fn guarded<T>(
    path: &Path,
    f: impl FnOnce() -> PolarsResult<T>,
) -> Result<T, TableError> {
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(Ok(v)) => Ok(v),
        Ok(Err(source)) => Err(TableError::ParquetRead {
            path: path.to_path_buf(),
            source,
        }),
        Err(payload) => Err(TableError::ReaderPanic {
            path: path.to_path_buf(),
            message: panic_message(payload.as_ref()),
        }),
    }
}

pub(crate) fn panic_message(payload: &(dyn std::any::Any + Send)) -> String {
    if let Some(s) = payload.downcast_ref::<&str>() {
        (*s).to_string()
    } else if let Some(s) = payload.downcast_ref::<String>() {
        s.clone()
    } else {
        "panic".to_string()
    }
}

/// What the footer of a Parquet file says, read without decoding the data.
pub(crate) struct Footer {
    pub schema: Schema,
    pub rows: usize,
    /// The content checksum written by this module (see [`content_checksum`]), if any.
    pub checksum: Option<u64>,
}

/// File-level key-value metadata entry holding the content checksum (16 hex digits).
pub(crate) const CHECKSUM_KEY: &str = "fogcal.content_checksum";

pub(crate) fn open_footer(path: &Path) -> Result<(Footer, ParquetReader<File>), TableError> {
    let file = File::open(path).map_err(TableError::io(path, "open"))?;
    let (footer, reader, raw) = guarded(path, || {
        let mut reader = ParquetReader::new(file);
        let arrow = reader.schema()?;
        let rows = reader.num_rows()?;
        let raw = reader
            .get_metadata()?
            .key_value_metadata
            .as_ref()
            .and_then(|kv| kv.iter().find(|e| e.key == CHECKSUM_KEY))
            .map(|e| e.value.clone().unwrap_or_default());
        let footer = Footer {
            schema: Schema::from_arrow_schema(arrow.as_ref()),
            rows,
            checksum: None,
        };
        Ok((footer, reader, raw))
    })?;
    let checksum = match raw {
        None => None,
        Some(hex) => {
            Some(
                u64::from_str_radix(&hex, 16).map_err(|_| TableError::ChecksumMismatch {
                    path: path.to_path_buf(),
                    detail: format!("the stored checksum `{hex}` is not 16 hex digits"),
                })?,
            )
        }
    };
    Ok((Footer { checksum, ..footer }, reader))
}

/// Reads the footer of a Parquet file: schema, number of rows, content checksum.
pub(crate) fn read_footer(path: &Path) -> Result<Footer, TableError> {
    open_footer(path).map(|(footer, _)| footer)
}

/// The rows of the Parquet files `paths` together, read from their footers.
pub fn parquet_rows(paths: &[impl AsRef<Path>]) -> Result<usize, TableError> {
    paths
        .iter()
        .map(|p| read_footer(p.as_ref()).map(|f| f.rows))
        .sum()
}

/// Columns fogcal writes that the tables written before them lack, so that those still read:
/// `unit` (issue 13, follows from `quantity`), `filter_std` (issue 17, null but on the Kalman
/// filter's rows). The checksum covers them when present.
const OPTIONAL_COLUMNS: &[&str] = &["unit", super::estimates::FILTER_STD_COLUMN];

/// The columns of a file of schema `schema` that its content checksum covers: those of `spec`,
/// the [`OPTIONAL_COLUMNS`] it has and its sweep-axis columns.
pub(crate) fn checksum_columns(schema: &Schema, spec: &[ColumnSpec]) -> Vec<String> {
    spec.iter()
        .map(|(n, _)| n.to_string())
        .chain(
            OPTIONAL_COLUMNS
                .iter()
                .filter(|c| schema.get(c).is_some())
                .map(|c| c.to_string()),
        )
        .chain(axis_names(schema))
        .collect()
}

/// Reads a whole Parquet file, validates its schema against `spec` and, if the file carries a
/// content checksum, verifies it (Parquet pages have no checksum: a flipped bit in a data page
/// can decode to a wrong value without any error).
pub(crate) fn read_frame(
    path: &Path,
    table: &'static str,
    spec: &[ColumnSpec],
) -> Result<DataFrame, TableError> {
    let (footer, reader) = open_footer(path)?;
    // Check the schema before decoding, so that a foreign file gets a schema error.
    validate_schema(path, table, &footer.schema, spec)?;
    // Every column is decoded, not only the spec's: the content checksum covers them all (the
    // sweep axes of issue 7, the prediction columns that issue 15 adds to the summary).
    let columns: Vec<String> = footer.schema.iter_names().map(|n| n.to_string()).collect();
    let df = guarded(path, || reader.with_columns(Some(columns)).finish())?;
    validate_schema(path, table, df.schema(), spec)?;
    if df.height() != footer.rows {
        return Err(TableError::ChecksumMismatch {
            path: path.to_path_buf(),
            detail: format!(
                "{} rows decoded, the footer says {}",
                df.height(),
                footer.rows
            ),
        });
    }
    if let Some(stored) = footer.checksum {
        let actual = guarded(path, || content_checksum(&df))?;
        if actual != stored {
            return Err(TableError::ChecksumMismatch {
                path: path.to_path_buf(),
                detail: format!("content hashes to {actual:016x}, the footer says {stored:016x}"),
            });
        }
    }
    Ok(df)
}

/// Files of at most this many rows (one row group of the merged tables) are verified by
/// [`verify_checksum`] in one read: a streaming query's fixed cost (~4 ms, measured on a table
/// of 2 640 rows, against ~1.3 ms for the read) is most of the time on small tables, and the
/// memory of one row group is small (tens of MB at the summary's 34 columns).
const VERIFY_AT_ONCE_ROWS: usize = 65_536;

/// Verifies the content checksum of a Parquet file (if it has one). `columns` are the columns
/// the checksum covers (the table's schema columns). A file of up to [`VERIFY_AT_ONCE_ROWS`]
/// rows is decoded at once; a larger one is streamed through polars in batches, so with
/// bounded memory. The checksum is a sum over rows: the same however the rows are cut.
pub(crate) fn verify_checksum(path: &Path, columns: &[&str]) -> Result<(), TableError> {
    let (footer, reader) = open_footer(path)?;
    let Some(stored) = footer.checksum else {
        return Ok(());
    };
    let actual = if footer.rows <= VERIFY_AT_ONCE_ROWS {
        let columns: Vec<String> = columns.iter().map(|c| c.to_string()).collect();
        let df = guarded(path, || reader.with_columns(Some(columns)).finish())?;
        guarded(path, || content_checksum(&df))?
    } else {
        drop(reader);
        streamed_checksum(path, columns)?
    };
    if actual != stored {
        return Err(TableError::ChecksumMismatch {
            path: path.to_path_buf(),
            detail: format!("content hashes to {actual:016x}, the footer says {stored:016x}"),
        });
    }
    Ok(())
}

/// The content checksum of the columns `columns` of a Parquet file, streamed in batches.
fn streamed_checksum(path: &Path, columns: &[&str]) -> Result<u64, TableError> {
    let sum = Arc::new(AtomicU64::new(0));
    let acc = Arc::clone(&sum);
    let callback = PlanCallback::new(move |batch: DataFrame| {
        // fetch_add wraps around on overflow, like the wrapping sum of content_checksum.
        acc.fetch_add(content_checksum(&batch)?, AtomicOrdering::Relaxed);
        Ok(false)
    });
    let args = ScanArgsParquet {
        glob: false,
        hive_options: HiveOptions::new_disabled(),
        ..Default::default()
    };
    let exprs: Vec<Expr> = columns.iter().map(|c| col(*c)).collect();
    guarded(path, || {
        LazyFrame::scan_parquet(PlRefPath::try_from_path(path)?, args)?
            .select(exprs)
            .sink_batches(callback, false, None)?
            .collect_with_engine(Engine::Streaming)
            .map(|_| ())
    })?;
    Ok(sum.load(AtomicOrdering::Relaxed))
}

/// Prefix of the sweep-axis columns, `axis_<name>` (Float64, Boolean or String), one per axis
/// beyond sigma.
pub(crate) const AXIS_PREFIX: &str = "axis_";

/// The sweep-axis columns of a schema, in file order.
pub(crate) fn axis_names(schema: &Schema) -> Vec<String> {
    schema
        .iter_names()
        .filter(|n| n.starts_with(AXIS_PREFIX))
        .map(|n| n.to_string())
        .collect()
}

/// The sweep-axis columns of `rows`: the names of the first row, in its order (every row of a
/// table has the same axes), each of its values' type: Float64, Boolean or String.
pub(crate) fn axis_columns<R>(
    rows: &[R],
    axes: impl Fn(&R) -> &[(String, AxisValue)],
) -> Vec<Column> {
    let Some(first) = rows.first() else {
        return Vec::new();
    };
    let axes = &axes;
    let values = |i: usize| rows.iter().map(move |r| &axes(r)[i].1);
    axes(first)
        .iter()
        .enumerate()
        .map(|(i, (name, v))| match v {
            AxisValue::Number(_) => optional_float_column(name, rows, |r| match axes(r)[i].1 {
                AxisValue::Number(x) => Some(x),
                _ => None,
            }),
            AxisValue::Bool(_) => Column::new(
                name.as_str().into(),
                values(i)
                    .map(|v| match v {
                        AxisValue::Bool(b) => Some(*b),
                        _ => None,
                    })
                    .collect::<Vec<_>>(),
            ),
            AxisValue::Text(_) => Column::new(
                name.as_str().into(),
                values(i)
                    .map(|v| match v {
                        AxisValue::Text(s) => Some(s.as_str()),
                        _ => None,
                    })
                    .collect::<Vec<_>>(),
            ),
        })
        .collect()
}

/// The sweep-axis values of every row of a frame read by [`read_frame`], typed by their
/// columns.
pub(crate) fn read_axes(c: &Columns<'_>) -> Result<Vec<Vec<(String, AxisValue)>>, TableError> {
    let names = axis_names(c.df.schema());
    let values = names
        .iter()
        .map(|n| c.axis_values(n))
        .collect::<Result<Vec<_>, _>>()?;
    Ok((0..c.df.height())
        .map(|i| {
            names
                .iter()
                .zip(&values)
                .map(|(n, v)| (n.clone(), v[i].clone()))
                .collect()
        })
        .collect())
}

/// The String column `name` of the [`Named`] values `of` `rows`: their spellings, gathered by
/// index from the type's list of names (building each of a table's 550 000 strings one by one
/// cost more than the frame's float columns together). The same values as a column of the
/// spellings themselves.
pub(crate) fn named_column<R, T: Named>(
    path: &Path,
    name: &str,
    rows: &[R],
    of: impl Fn(&R) -> T,
) -> Result<Column, TableError> {
    let spellings: Vec<&str> = T::NAMES.iter().map(|(s, _)| *s).collect();
    let indices = IdxCa::from_vec(
        PlSmallStr::EMPTY,
        rows.iter().map(|r| of(r).name_index() as IdxSize).collect(),
    );
    let names = StringChunked::from_slice(name.into(), &spellings);
    match names.take(&indices) {
        Ok(column) => Ok(column.into_column()),
        Err(source) => Err(TableError::ParquetWrite {
            path: path.to_path_buf(),
            source,
        }),
    }
}

/// A Float64 column of every row's value, `None` a null: the values and their validity bits
/// are gathered here, in fogcal's optimised code, where polars' own builder of options takes
/// them one call per value through code built at a low optimisation level. The array is the
/// builder's: no validity when nothing is null, a null's slot zero (tested).
pub(crate) fn optional_float_column<R>(
    name: &str,
    rows: &[R],
    f: impl Fn(&R) -> Option<f64>,
) -> Column {
    let mut values = Vec::with_capacity(rows.len());
    let mut valid = Vec::with_capacity(rows.len());
    for r in rows {
        let v = f(r);
        values.push(v.unwrap_or(0.0));
        valid.push(v.is_some());
    }
    let validity = valid
        .contains(&false)
        .then(|| Bitmap::from_iter(valid.iter().copied()));
    Float64Chunked::from_vec_validity(name.into(), values, validity).into_column()
}

/// One column's values, taken from every row.
pub(crate) fn column_of<'a, R, T>(rows: &'a [R], f: impl Fn(&'a R) -> T) -> Vec<T> {
    rows.iter().map(f).collect()
}

/// The rows of `pieces` (each a `Result`: the first error is returned) as one frame of
/// `frame_of`'s columns (`path` names the table in errors), built `rows_per_chunk` rows at a
/// time: the rows of a whole table are never held at once beside their frame, and each chunk
/// of the frame is a row group of the merged tables.
pub(crate) fn stacked_frame<R>(
    path: &Path,
    pieces: impl IntoIterator<Item = Result<Vec<R>, TableError>>,
    rows_per_chunk: usize,
    frame_of: impl Fn(&Path, &[R]) -> Result<DataFrame, TableError>,
) -> Result<DataFrame, TableError> {
    let mut stacked: Option<DataFrame> = None;
    let mut rows: Vec<R> = Vec::with_capacity(rows_per_chunk);
    let flush = |rows: &mut Vec<R>, stacked: &mut Option<DataFrame>| {
        let chunk = frame_of(path, rows)?;
        rows.clear();
        match stacked {
            None => *stacked = Some(chunk),
            Some(df) => {
                df.vstack_mut_owned(chunk)
                    .map_err(|source| TableError::ParquetWrite {
                        path: path.to_path_buf(),
                        source,
                    })?;
            }
        }
        Ok::<(), TableError>(())
    };
    for piece in pieces {
        for row in piece? {
            rows.push(row);
            if rows.len() == rows_per_chunk {
                flush(&mut rows, &mut stacked)?;
            }
        }
    }
    if !rows.is_empty() || stacked.is_none() {
        flush(&mut rows, &mut stacked)?;
    }
    Ok(stacked.expect("at least one chunk"))
}

/// Writes a frame to `path` atomically as zstd-compressed Parquet with its content checksum,
/// after checking that every float column is finite (or null), with polars' in-memory writer
/// (the checkpoints; the tables of a run folder go through [`super::merge`]'s sink).
pub(crate) fn write_frame(path: &Path, df: &mut DataFrame) -> Result<(), TableError> {
    check_finite(path, df)?;
    let checksum = content_checksum(df).map_err(|source| TableError::ParquetWrite {
        path: path.to_path_buf(),
        source,
    })?;
    write_atomic(path, |file| {
        // polars' writer hands every thrift field of the page headers and the footer to the
        // file on its own (one system call per byte or so: ~5 000 for a summary table); the
        // buffer makes them a few writes of the same bytes.
        let mut buffered = BufWriter::with_capacity(WRITE_BUFFER_BYTES, &mut *file);
        ParquetWriter::new(&mut buffered)
            .with_compression(ParquetCompression::Zstd(None))
            .with_key_value_metadata(Some(checksum_metadata(checksum)))
            .finish(df)
            .map_err(|source| TableError::ParquetWrite {
                path: path.to_path_buf(),
                source,
            })?;
        buffered.flush().map_err(TableError::io(path, "write"))?;
        Ok(())
    })
}

/// The buffer between polars' Parquet writer and the file.
const WRITE_BUFFER_BYTES: usize = 1 << 16;

pub(crate) fn checksum_metadata(checksum: u64) -> KeyValueMetadata {
    KeyValueMetadata::from_static(vec![(CHECKSUM_KEY.to_string(), format!("{checksum:016x}"))])
}

const FNV_OFFSET: u64 = 0xcbf2_9ce4_8422_2325;
const FNV_PRIME: u64 = 0x0000_0100_0000_01b3;

fn feed(state: &mut u64, bytes: &[u8]) {
    for &b in bytes {
        *state = (*state ^ u64::from(b)).wrapping_mul(FNV_PRIME);
    }
}

/// Final avalanche of a row hash (splitmix64), so that the sum over rows mixes well.
fn finish(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// Feeds each value of a numeric column into its row's hash (`1` then its bytes; `0` for a
/// null), on the arrays' own slices: the chunked array's iterator of options cost several times
/// the hash.
fn feed_primitive<T: PolarsNumericType, const N: usize>(
    state: &mut [u64],
    ca: &ChunkedArray<T>,
    bytes: impl Fn(T::Native) -> [u8; N],
) {
    let mut rows = state.iter_mut();
    for arr in ca.downcast_iter() {
        let values = arr.values().as_slice();
        match arr.validity().filter(|v| v.unset_bits() > 0) {
            None => {
                // The chunk's values first: zip asks its first side first, and stops there.
                for (&x, s) in values.iter().zip(rows.by_ref()) {
                    feed(s, &[1]);
                    feed(s, &bytes(x));
                }
            }
            Some(valid) => {
                for ((&x, ok), s) in values.iter().zip(valid.iter()).zip(rows.by_ref()) {
                    if ok {
                        feed(s, &[1]);
                        feed(s, &bytes(x));
                    } else {
                        feed(s, &[0]);
                    }
                }
            }
        }
    }
}

/// Checksum of a frame's content that does not depend on the order of rows or columns: the
/// wrapping sum over rows of a 64-bit hash (FNV-1a + splitmix64 finaliser) of the row's values,
/// taken in column-name order. Because it ignores row order, the checksum of a merged file is
/// the wrapping sum of the checksums of its inputs; a frame of more than [`CHECKSUM_CHUNK_ROWS`]
/// rows is hashed in chunks of that many rows on rayon's threads, and their sums added (the
/// same value: a wrapping sum in any order).
pub(crate) fn content_checksum(df: &DataFrame) -> PolarsResult<u64> {
    use rayon::prelude::*;
    if df.height() <= CHECKSUM_CHUNK_ROWS {
        return rows_checksum(df);
    }
    let chunks: Vec<DataFrame> = (0..df.height())
        .step_by(CHECKSUM_CHUNK_ROWS)
        .map(|offset| df.slice(offset as i64, CHECKSUM_CHUNK_ROWS))
        .collect();
    chunks
        .par_iter()
        .map(rows_checksum)
        .try_reduce(|| 0, |a, b| Ok(a.wrapping_add(b)))
}

/// Rows of a frame [`content_checksum`] hashes on one thread: the hash costs ~1 ns per byte, a
/// table of 550 000 rows ~80 ms on one core, which the other core then waits for.
const CHECKSUM_CHUNK_ROWS: usize = 1 << 16;

/// [`content_checksum`] of `df` on the calling thread.
fn rows_checksum(df: &DataFrame) -> PolarsResult<u64> {
    let mut state = vec![FNV_OFFSET; df.height()];
    let mut columns: Vec<&Column> = df.columns().iter().collect();
    columns.sort_by(|a, b| a.name().cmp(b.name()));
    for c in columns {
        match c.dtype() {
            DataType::UInt32 => feed_primitive(&mut state, c.u32()?, u32::to_le_bytes),
            DataType::Float64 => {
                feed_primitive(&mut state, c.f64()?, |x| x.to_bits().to_le_bytes())
            }
            DataType::Boolean => {
                for (s, v) in state.iter_mut().zip(c.bool()?.iter()) {
                    match v {
                        None => feed(s, &[0]),
                        Some(x) => feed(s, &[1, u8::from(x)]),
                    }
                }
            }
            DataType::String => {
                for (s, v) in state.iter_mut().zip(c.str()?.iter()) {
                    match v {
                        None => feed(s, &[0]),
                        Some(x) => {
                            feed(s, &[1]);
                            feed(s, &(x.len() as u64).to_le_bytes());
                            feed(s, x.as_bytes());
                        }
                    }
                }
            }
            dt => {
                polars_bail!(ComputeError: "no content checksum for column `{}` of type {dt:?}", c.name())
            }
        }
    }
    Ok(state.into_iter().map(finish).fold(0, u64::wrapping_add))
}

/// The float columns of a row type, in its frame's order: name and value (`None` = null).
pub(crate) type FloatColumns<R> = [(&'static str, fn(&R) -> Option<f64>)];

/// [`check_finite`] on rows before they become a frame (no polars frame per unit: building one
/// cost more than simulating a short unit): the same error for the same rows, found in the same
/// order, column by column as the frame would hold them (`floats`, then the numeric sweep axes
/// of `axes`), row by row.
pub(crate) fn check_rows_finite<R>(
    path: &Path,
    rows: &[R],
    floats: &FloatColumns<R>,
    axes: impl Fn(&R) -> &[(String, AxisValue)],
) -> Result<(), TableError> {
    let non_finite = |column: &str, row: usize, value: f64| TableError::NonFinite {
        path: path.to_path_buf(),
        column: column.to_string(),
        row,
        value,
    };
    for (name, value) in floats {
        if let Some((row, x)) = rows
            .iter()
            .enumerate()
            .find_map(|(i, r)| value(r).filter(|x| !x.is_finite()).map(|x| (i, x)))
        {
            return Err(non_finite(name, row, x));
        }
    }
    let Some(first) = rows.first() else {
        return Ok(());
    };
    for (a, (name, _)) in axes(first).iter().enumerate() {
        if let Some((row, x)) = rows
            .iter()
            .enumerate()
            .find_map(|(i, r)| match axes(r)[a].1 {
                AxisValue::Number(x) if !x.is_finite() => Some((i, x)),
                _ => None,
            })
        {
            return Err(non_finite(name, row, x));
        }
    }
    Ok(())
}

/// Errors on the first NaN or infinity in a Float64 column.
pub(crate) fn check_finite(path: &Path, df: &DataFrame) -> Result<(), TableError> {
    for c in df.columns() {
        if c.dtype() != &DataType::Float64 {
            continue;
        }
        let ca = c.f64().map_err(|source| TableError::ParquetRead {
            path: path.to_path_buf(),
            source,
        })?;
        if let Some((row, value)) = ca
            .iter()
            .enumerate()
            .find_map(|(i, v)| v.filter(|x| !x.is_finite()).map(|x| (i, x)))
        {
            return Err(TableError::NonFinite {
                path: path.to_path_buf(),
                column: c.name().to_string(),
                row,
                value,
            });
        }
    }
    Ok(())
}

/// Typed access to the columns of a validated frame.
pub(crate) struct Columns<'a> {
    pub path: &'a Path,
    pub df: &'a DataFrame,
}

impl Columns<'_> {
    fn column(&self, name: &str) -> Result<&Column, TableError> {
        self.df
            .column(name)
            .map_err(|source| TableError::ParquetRead {
                path: self.path.to_path_buf(),
                source,
            })
    }

    fn err(&self, source: PolarsError) -> TableError {
        TableError::ParquetRead {
            path: self.path.to_path_buf(),
            source,
        }
    }

    fn null(&self, name: &str, row: usize) -> TableError {
        TableError::UnexpectedNull {
            path: self.path.to_path_buf(),
            column: name.to_string(),
            row,
        }
    }

    pub fn u32(&self, name: &str) -> Result<Vec<u32>, TableError> {
        let ca = self.column(name)?.u32().map_err(|e| self.err(e))?;
        ca.iter()
            .enumerate()
            .map(|(i, v)| v.ok_or_else(|| self.null(name, i)))
            .collect()
    }

    /// Float64 values as stored, NaN and infinities included.
    pub fn raw_f64(&self, name: &str) -> Result<Vec<Option<f64>>, TableError> {
        let ca = self.column(name)?.f64().map_err(|e| self.err(e))?;
        Ok(ca.iter().collect())
    }

    pub fn opt_f64(&self, name: &str) -> Result<Vec<Option<f64>>, TableError> {
        self.raw_f64(name)?
            .into_iter()
            .enumerate()
            .map(|(row, v)| match v {
                Some(x) if !x.is_finite() => Err(TableError::NonFinite {
                    path: self.path.to_path_buf(),
                    column: name.to_string(),
                    row,
                    value: x,
                }),
                v => Ok(v),
            })
            .collect()
    }

    /// [`Self::opt_f64`] of a column that the tables written before it lack: all null there.
    pub fn opt_f64_or_null(&self, name: &str) -> Result<Vec<Option<f64>>, TableError> {
        match self.df.column(name) {
            Ok(_) => self.opt_f64(name),
            Err(_) => Ok(vec![None; self.df.height()]),
        }
    }

    pub fn f64(&self, name: &str) -> Result<Vec<f64>, TableError> {
        self.opt_f64(name)?
            .into_iter()
            .enumerate()
            .map(|(i, v)| v.ok_or_else(|| self.null(name, i)))
            .collect()
    }

    /// The values of a sweep-axis column of any of its types (Float64, Boolean, String).
    pub fn axis_values(&self, name: &str) -> Result<Vec<AxisValue>, TableError> {
        let column = self.column(name)?;
        match column.dtype() {
            DataType::Boolean => {
                let ca = column.bool().map_err(|e| self.err(e))?;
                ca.iter()
                    .enumerate()
                    .map(|(i, v)| v.map(AxisValue::Bool).ok_or_else(|| self.null(name, i)))
                    .collect()
            }
            DataType::String => Ok(self.str(name)?.into_iter().map(AxisValue::Text).collect()),
            _ => Ok(self.f64(name)?.into_iter().map(AxisValue::Number).collect()),
        }
    }

    pub fn str(&self, name: &str) -> Result<Vec<String>, TableError> {
        let ca = self.column(name)?.str().map_err(|e| self.err(e))?;
        ca.iter()
            .enumerate()
            .map(|(i, v)| v.map(str::to_owned).ok_or_else(|| self.null(name, i)))
            .collect()
    }
}

/// Builds a frame from named columns of equal length `height`.
pub(crate) fn frame(
    path: &Path,
    height: usize,
    columns: Vec<Column>,
) -> Result<DataFrame, TableError> {
    DataFrame::new(height, columns).map_err(|source| TableError::ParquetWrite {
        path: path.to_path_buf(),
        source,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The row hash written out on polars' iterator of options, one value at a time: what the
    /// checksum was defined as (and what the committed tables carry).
    fn plain_checksum(df: &DataFrame) -> u64 {
        let mut state = vec![FNV_OFFSET; df.height()];
        let mut columns: Vec<&Column> = df.columns().iter().collect();
        columns.sort_by(|a, b| a.name().cmp(b.name()));
        let mut put = |i: usize, bytes: Option<Vec<u8>>| match bytes {
            None => feed(&mut state[i], &[0]),
            Some(b) => {
                feed(&mut state[i], &[1]);
                feed(&mut state[i], &b);
            }
        };
        for c in columns {
            match c.dtype() {
                DataType::UInt32 => c
                    .u32()
                    .unwrap()
                    .iter()
                    .enumerate()
                    .for_each(|(i, v)| put(i, v.map(|x| x.to_le_bytes().to_vec()))),
                DataType::Float64 => c
                    .f64()
                    .unwrap()
                    .iter()
                    .enumerate()
                    .for_each(|(i, v)| put(i, v.map(|x| x.to_bits().to_le_bytes().to_vec()))),
                dt => panic!("{dt:?}"),
            }
        }
        state.into_iter().map(finish).fold(0, u64::wrapping_add)
    }

    #[test]
    fn the_checksum_on_array_slices_is_the_row_hash_over_chunks_and_nulls() {
        let part = |k: u32, nulls: bool| {
            let n = 5 + k as usize;
            DataFrame::new_infer_height(vec![
                Column::new(
                    "seed".into(),
                    (0..n as u32).map(|i| i * 7 + k).collect::<Vec<_>>(),
                ),
                Column::new(
                    "x".into(),
                    (0..n)
                        .map(|i| (!nulls || i % 3 != 0).then_some(i as f64 * -0.37 + f64::from(k)))
                        .collect::<Vec<_>>(),
                ),
                Column::new(
                    "a".into(),
                    (0..n).map(|i| 1e-9 * i as f64).collect::<Vec<_>>(),
                ),
            ])
            .unwrap()
        };
        // Several chunks, with and without nulls: the slices must follow the rows across them.
        let mut df = part(0, false);
        df.vstack_mut(&part(1, true)).unwrap();
        df.vstack_mut(&part(2, false)).unwrap();
        assert!(df.column("x").unwrap().as_materialized_series().n_chunks() > 1);
        assert_eq!(content_checksum(&df).unwrap(), plain_checksum(&df));
        let mut one_chunk = df.clone();
        one_chunk.rechunk_mut();
        assert_eq!(
            content_checksum(&df).unwrap(),
            content_checksum(&one_chunk).unwrap()
        );
    }

    #[test]
    fn a_named_column_is_the_column_of_the_spellings() {
        use crate::model::coefficients::Quantity;
        // Every quantity (aliases among the names included), in an order with repeats.
        let rows: Vec<Quantity> = (0..5)
            .flat_map(|_| Quantity::NAMES.iter().map(|(_, q)| *q))
            .rev()
            .collect();
        let path = Path::new("estimates.parquet");
        let got = named_column(path, "quantity", &rows, |q| *q).unwrap();
        let want = Column::new("quantity".into(), column_of(&rows, |q| q.spelling()));
        assert_eq!(got.dtype(), &DataType::String);
        assert!(got.equals(&want), "{got:?} vs {want:?}");
        let empty = named_column(path, "quantity", &rows[..0], |q| *q).unwrap();
        assert_eq!(empty.len(), 0);
    }

    #[test]
    fn an_optional_float_column_is_the_column_polars_builds_from_options() {
        // Nulls here and there (the first and the last row among them), none, all, no rows.
        let mixed: Vec<Option<f64>> = (0..200)
            .map(|i| (i % 7 != 0 && i != 199).then_some(i as f64 * 0.25 - 3.0))
            .collect();
        let cases = [
            mixed,
            (0..70).map(|i| Some(f64::from(i))).collect(),
            vec![None; 9],
            Vec::new(),
        ];
        for values in cases {
            let got = optional_float_column("x", &values, |v| *v);
            let want = Column::new("x".into(), values.clone());
            assert_eq!(got.dtype(), &DataType::Float64);
            assert_eq!(got.null_count(), want.null_count());
            assert!(got.equals_missing(&want), "{got:?} vs {want:?}");
            // The checksum sees the same nulls and bits.
            let frame = |c: Column| DataFrame::new_infer_height(vec![c]).unwrap();
            assert_eq!(
                content_checksum(&frame(got)).unwrap(),
                content_checksum(&frame(want)).unwrap()
            );
        }
    }

    #[test]
    fn a_frame_of_many_chunks_of_rows_has_the_checksum_of_its_rows() {
        // Hashed in chunks of CHECKSUM_CHUNK_ROWS on several threads: the plain row hash.
        for rows in [
            CHECKSUM_CHUNK_ROWS,
            CHECKSUM_CHUNK_ROWS + 1,
            3 * CHECKSUM_CHUNK_ROWS + 17,
        ] {
            let df = DataFrame::new_infer_height(vec![
                Column::new(
                    "seed".into(),
                    (0..rows as u32)
                        .map(|i| i.wrapping_mul(2_654_435_761))
                        .collect::<Vec<_>>(),
                ),
                Column::new(
                    "x".into(),
                    (0..rows)
                        .map(|i| (i % 5 != 0).then_some(i as f64 * 0.37 - 5.0))
                        .collect::<Vec<_>>(),
                ),
            ])
            .unwrap();
            assert_eq!(
                content_checksum(&df).unwrap(),
                plain_checksum(&df),
                "{rows} rows"
            );
        }
    }

    #[test]
    fn the_checksum_is_verified_at_once_or_streamed_and_a_wrong_one_is_caught_either_way() {
        let dir = tempfile::tempdir().unwrap();
        for rows in [10, VERIFY_AT_ONCE_ROWS, VERIFY_AT_ONCE_ROWS + 1] {
            let mut df = DataFrame::new_infer_height(vec![
                Column::new("seed".into(), (0..rows as u32).collect::<Vec<_>>()),
                Column::new(
                    "x".into(),
                    (0..rows).map(|i| i as f64 * 0.37 - 5.0).collect::<Vec<_>>(),
                ),
            ])
            .unwrap();
            let truth = content_checksum(&df).unwrap();
            let path = dir.path().join(format!("t{rows}.parquet"));
            for stored in [truth, truth ^ 1] {
                ParquetWriter::new(File::create(&path).unwrap())
                    .with_key_value_metadata(Some(checksum_metadata(stored)))
                    .finish(&mut df)
                    .unwrap();
                let verified = verify_checksum(&path, &["seed", "x"]);
                if stored == truth {
                    verified.unwrap();
                } else {
                    let e = verified.unwrap_err();
                    assert!(
                        matches!(&e, TableError::ChecksumMismatch { path: p, .. } if *p == path),
                        "{rows} rows: {e}"
                    );
                }
            }
            // Both ways compute the same sum.
            assert_eq!(streamed_checksum(&path, &["seed", "x"]).unwrap(), truth);
        }
    }
}
