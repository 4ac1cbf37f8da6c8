//! Parquet records, read one row group (or a slice of at most `CHUNK_ROWS` rows of it) at a time.
//!
//! Each slice is read by a fresh `ParquetReader` on the file with the footer parsed once: polars
//! maps the file and decodes only the row groups of the slice, and the mapping ends with the
//! reader, so the resident memory is one slice, not the file.

use std::fs::File;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::Path;

use polars::io::parquet::metadata::FileMetadataRef;
use polars::prelude::*;

use super::{CHUNK_ROWS, Chunk, Columns, RecordError, TIME_COLUMN, check_finite};

/// Runs a polars call, turning its error or panic into a [`RecordError`] naming the file.
fn guarded<T>(path: &Path, f: impl FnOnce() -> PolarsResult<T>) -> Result<T, RecordError> {
    let message = match catch_unwind(AssertUnwindSafe(f)) {
        Ok(Ok(v)) => return Ok(v),
        Ok(Err(e)) => e.to_string(),
        Err(p) => p
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| p.downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "polars panicked".to_string()),
    };
    Err(RecordError::Parquet {
        path: path.to_path_buf(),
        message,
    })
}

fn open(path: &Path) -> Result<File, RecordError> {
    File::open(path).map_err(|source| RecordError::Io {
        path: path.to_path_buf(),
        action: "open",
        source,
    })
}

/// An open Parquet record: its footer and schema.
#[derive(Debug)]
pub(super) struct ParquetSource {
    metadata: FileMetadataRef,
    schema: Schema,
}

impl ParquetSource {
    pub(super) fn open(path: &Path) -> Result<Self, RecordError> {
        let file = open(path)?;
        guarded(path, || {
            let mut reader = ParquetReader::new(file);
            let schema = Schema::from_arrow_schema(reader.schema()?.as_ref());
            let metadata = reader.get_metadata()?.clone();
            Ok(Self { metadata, schema })
        })
    }

    pub(super) fn names(&self) -> Vec<String> {
        self.schema.iter_names().map(|n| n.to_string()).collect()
    }

    pub(super) fn rows(&self) -> u64 {
        self.metadata.num_rows as u64
    }

    /// Every column to read is numeric.
    pub(super) fn check_numeric(&self, path: &Path, columns: &Columns) -> Result<(), RecordError> {
        let time = columns.time.then_some(TIME_COLUMN);
        for name in columns.gyro.iter().map(String::as_str).chain(time) {
            let dt = self.schema.get(name).expect("resolved against the schema");
            if !dt.is_primitive_numeric() {
                return Err(RecordError::ColumnType {
                    path: path.to_path_buf(),
                    column: name.to_string(),
                    found: format!("{dt}"),
                });
            }
        }
        Ok(())
    }

    /// The slices read: each row group, cut into pieces of at most `CHUNK_ROWS` rows.
    fn slices(&self) -> Vec<(usize, usize)> {
        let mut out = Vec::new();
        let mut offset = 0;
        for rg in &self.metadata.row_groups {
            let n = rg.num_rows();
            let mut done = 0;
            while done < n {
                let len = (n - done).min(CHUNK_ROWS);
                out.push((offset + done, len));
                done += len;
            }
            offset += n;
        }
        out
    }

    pub(super) fn for_each_chunk<E: From<RecordError>>(
        &self,
        path: &Path,
        columns: &Columns,
        f: &mut impl FnMut(&Chunk) -> Result<(), E>,
    ) -> Result<(), E> {
        let mut names: Vec<String> = columns.gyro.to_vec();
        if columns.time {
            names.push(TIME_COLUMN.to_string());
        }
        for (offset, len) in self.slices() {
            let file = open(path)?;
            let df = guarded(path, || {
                let mut reader = ParquetReader::new(file)
                    .with_columns(Some(names.clone()))
                    .with_slice(Some((offset, len)));
                reader.set_metadata(self.metadata.clone());
                reader.finish()
            })?;
            let first_row = offset as u64 + 1;
            let values = |name: &str| column_values(path, &df, name, first_row);
            let chunk = Chunk {
                first_row,
                time: if columns.time {
                    Some(values(TIME_COLUMN)?)
                } else {
                    None
                },
                gyro: [
                    values(&columns.gyro[0])?,
                    values(&columns.gyro[1])?,
                    values(&columns.gyro[2])?,
                ],
            };
            f(&chunk)?;
        }
        Ok(())
    }
}

/// A column of a slice as finite `f64`s (any numeric type is cast), or the error of its first
/// null or non-finite value.
fn column_values(
    path: &Path,
    df: &DataFrame,
    name: &str,
    first_row: u64,
) -> Result<Vec<f64>, RecordError> {
    let ca = guarded(path, || {
        let c = df.column(name)?.cast(&DataType::Float64)?;
        Ok(c.f64()?.clone())
    })?;
    let mut out = Vec::with_capacity(ca.len());
    for (i, v) in ca.iter().enumerate() {
        let row = first_row + i as u64;
        match v {
            Some(v) => out.push(check_finite(path, row, None, name, v)?),
            None => {
                return Err(RecordError::Value {
                    path: path.to_path_buf(),
                    row,
                    line: None,
                    column: name.to_string(),
                    problem: "null".to_string(),
                });
            }
        }
    }
    Ok(out)
}

/// A Parquet record being written, one row group per call.
pub(super) struct ParquetSink<'a> {
    writer: polars::io::parquet::write::BatchedWriter<&'a mut File>,
    schema: Schema,
}

impl<'a> ParquetSink<'a> {
    pub(super) fn start(file: &'a mut File, path: &Path) -> Result<Self, RecordError> {
        let l = super::written_layout();
        let schema = Schema::from_iter(
            std::iter::once(TIME_COLUMN.to_string())
                .chain(l.gyro.iter().cloned())
                .map(|n| Field::new(n.into(), DataType::Float64)),
        );
        let writer = guarded(path, || {
            ParquetWriter::new(file)
                .with_compression(ParquetCompression::Lz4Raw)
                .batched(&schema)
        })?;
        Ok(Self { writer, schema })
    }

    pub(super) fn write(
        &mut self,
        path: &Path,
        time: &[f64],
        gyro: [&[f64]; 3],
    ) -> Result<(), RecordError> {
        for start in (0..time.len()).step_by(CHUNK_ROWS) {
            let end = (start + CHUNK_ROWS).min(time.len());
            let names: Vec<&PlSmallStr> = self.schema.iter_names().collect();
            let columns = vec![
                Column::new(names[0].clone(), &time[start..end]),
                Column::new(names[1].clone(), &gyro[0][start..end]),
                Column::new(names[2].clone(), &gyro[1][start..end]),
                Column::new(names[3].clone(), &gyro[2][start..end]),
            ];
            guarded(path, || {
                let df = DataFrame::new(end - start, columns)?;
                self.writer.write_batch(&df)
            })?;
        }
        Ok(())
    }

    pub(super) fn finish(self, path: &Path) -> Result<(), RecordError> {
        guarded(path, || self.writer.finish().map(|_| ()))
    }
}
