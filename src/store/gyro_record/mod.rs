//! Gyro records on disk: reading a recorded (or simulated) three-axis gyro record in bounded
//! memory, and writing one. The statistics of the record belong to
//! [`crate::analysis::allan::record`]; this module only turns files into chunks of numbers and
//! back, naming the row and the column of anything that is not a finite number.
//!
//! # Format
//!
//! Parquet (`.parquet`, `.pq`) or CSV (`.csv`), one row per sample:
//!
//! | column | unit | |
//! |---|---|---|
//! | `t_s` | s | optional time stamp of the sample (without it, the caller gives the rate) |
//! | `gx_<u>`, `gy_<u>`, `gz_<u>` | [`Unit`] `<u>` | the three gyro axes, rates or angle increments |
//!
//! The gyro columns are named by their unit (`gx_rad_s` for rad/s, `gx_deg_h` for deg/h,
//! `gx_arcsec` for angle increments in arcsec, ...), or chosen freely ([`Layout::with_columns`]).
//! Other columns are ignored. CSV: a header line of comma-separated names, then one line per
//! sample of comma-separated numbers (Rust's `f64` syntax, which reads any decimal or exponent
//! notation), with the same number of fields as the header; empty lines only at the end.
//! Parquet: any numeric column type (read as Float64), no nulls.
//!
//! Rows are numbered from 1 (the first sample); a CSV error also gives the file's line number.
//!
//! # Memory
//!
//! [`RecordReader::for_each_chunk`] reads at most [`CHUNK_ROWS`] rows at a time (Parquet: one row
//! group, or a slice of it), so a record of any length is read in bounded memory.
//! [`write_record`] writes Parquet row groups of [`CHUNK_ROWS`] rows (LZ4) or CSV lines in the
//! shortest decimal form that reads back to the same `f64` (so a CSV and a Parquet copy of a
//! record are the same numbers), atomically (a temporary file renamed into place).

mod csv;
mod parquet;

use std::fs::File;
use std::path::{Path, PathBuf};
use std::str::FromStr;

/// Rows read at a time, at most.
pub const CHUNK_ROWS: usize = 1 << 18;

/// The unit of the gyro columns: a rate, or an angle increment per sample.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Unit {
    /// Rate, rad/s.
    RadPerS,
    /// Rate, deg/s.
    DegPerS,
    /// Rate, deg/h.
    DegPerH,
    /// Angle increment per sample, rad.
    Rad,
    /// Angle increment per sample, deg.
    Deg,
    /// Angle increment per sample, arcsec.
    Arcsec,
}

impl Unit {
    /// Every unit, in the order of the documentation.
    pub const ALL: [Unit; 6] = [
        Unit::RadPerS,
        Unit::DegPerS,
        Unit::DegPerH,
        Unit::Rad,
        Unit::Deg,
        Unit::Arcsec,
    ];

    /// The name on the command line: `rad/s`, `deg/s`, `deg/h`, `rad`, `deg`, `arcsec`.
    pub fn name(self) -> &'static str {
        match self {
            Unit::RadPerS => "rad/s",
            Unit::DegPerS => "deg/s",
            Unit::DegPerH => "deg/h",
            Unit::Rad => "rad",
            Unit::Deg => "deg",
            Unit::Arcsec => "arcsec",
        }
    }

    /// The suffix of the default column names (`gx_<suffix>`).
    pub fn suffix(self) -> &'static str {
        match self {
            Unit::RadPerS => "rad_s",
            Unit::DegPerS => "deg_s",
            Unit::DegPerH => "deg_h",
            Unit::Rad => "rad",
            Unit::Deg => "deg",
            Unit::Arcsec => "arcsec",
        }
    }

    /// Whether the columns are angle increments per sample (else rates).
    pub fn is_increment(self) -> bool {
        matches!(self, Unit::Rad | Unit::Deg | Unit::Arcsec)
    }

    /// The factor to rad/s (rates) or rad (increments).
    pub fn to_si(self) -> f64 {
        let deg = std::f64::consts::PI / 180.0;
        match self {
            Unit::RadPerS | Unit::Rad => 1.0,
            Unit::DegPerS | Unit::Deg => deg,
            Unit::DegPerH => deg / 3600.0,
            Unit::Arcsec => deg / 3600.0,
        }
    }
}

impl FromStr for Unit {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        Unit::ALL
            .into_iter()
            .find(|u| u.name() == s)
            .ok_or_else(|| {
                let names: Vec<_> = Unit::ALL.iter().map(|u| u.name()).collect();
                format!(
                    "unknown unit {s:?}: use one of {} (the last three are angle increments per sample)",
                    names.join(", ")
                )
            })
    }
}

/// The time column's name.
pub const TIME_COLUMN: &str = "t_s";

/// Which columns hold the record.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Layout {
    /// The x, y and z gyro columns.
    pub gyro: [String; 3],
    /// The unit of the gyro columns.
    pub unit: Unit,
}

impl Layout {
    /// The default columns of `unit`: `gx_<suffix>`, `gy_<suffix>`, `gz_<suffix>`.
    pub fn for_unit(unit: Unit) -> Self {
        Self {
            gyro: ["x", "y", "z"].map(|a| format!("g{a}_{}", unit.suffix())),
            unit,
        }
    }

    /// Columns named by the caller, in `unit`.
    pub fn with_columns(gyro: [String; 3], unit: Unit) -> Self {
        Self { gyro, unit }
    }
}

/// Consecutive rows of a record.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Chunk {
    /// Row number of the first row, counting from 1.
    pub first_row: u64,
    /// Time stamps, s (when the file has `t_s`).
    pub time: Option<Vec<f64>>,
    /// The x, y and z gyro values, in the layout's unit.
    pub gyro: [Vec<f64>; 3],
}

impl Chunk {
    /// Rows in the chunk.
    pub fn len(&self) -> usize {
        self.gyro[0].len()
    }

    /// Whether the chunk has no row.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// What is wrong with a record file; every message names the file, and the row and column where
/// the problem is one of values.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    /// The file cannot be opened, read or written.
    #[error("cannot {action} `{}`: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// What was tried.
        action: &'static str,
        /// The system's error.
        #[source]
        source: std::io::Error,
    },
    /// Neither `.parquet`/`.pq` nor `.csv`.
    #[error("`{}`: unknown record format; name the file *.parquet, *.pq or *.csv", path.display())]
    Format {
        /// The file.
        path: PathBuf,
    },
    /// A required column is missing.
    #[error("`{}`: no column `{column}` (the file has: {found}); {hint}", path.display())]
    MissingColumn {
        /// The file.
        path: PathBuf,
        /// The missing column.
        column: String,
        /// The columns the file has.
        found: String,
        /// How to name the columns.
        hint: String,
    },
    /// A Parquet column is not numeric.
    #[error("`{}`: column `{column}` is {found}, not a number", path.display())]
    ColumnType {
        /// The file.
        path: PathBuf,
        /// The column.
        column: String,
        /// Its type.
        found: String,
    },
    /// A value is missing, unreadable, NaN or infinite.
    #[error("`{}`: row {row}{}, column `{column}`: {problem}; every sample must be a finite number", path.display(), line.map_or(String::new(), |l| format!(" (line {l})")))]
    Value {
        /// The file.
        path: PathBuf,
        /// Row number, from 1.
        row: u64,
        /// CSV line number, from 1.
        line: Option<u64>,
        /// The column.
        column: String,
        /// What is wrong (`NaN`, `inf`, `empty`, `"abc" is not a number`, `null`).
        problem: String,
    },
    /// A CSV line with the wrong number of fields.
    #[error("`{}`: line {line} has {found} fields, the header has {expected}", path.display())]
    FieldCount {
        /// The file.
        path: PathBuf,
        /// Line number, from 1.
        line: u64,
        /// Fields on the line.
        found: usize,
        /// Fields in the header.
        expected: usize,
    },
    /// polars cannot read or write the Parquet file.
    #[error("`{}`: {message}; is it a complete Parquet file?", path.display())]
    Parquet {
        /// The file.
        path: PathBuf,
        /// polars' message.
        message: String,
    },
}

/// The format of a record file, from its extension.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// Apache Parquet.
    Parquet,
    /// Comma-separated values with a header line.
    Csv,
}

impl Format {
    /// The format of `path` by its extension.
    pub fn of(path: &Path) -> Result<Self, RecordError> {
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase);
        match ext.as_deref() {
            Some("parquet" | "pq") => Ok(Format::Parquet),
            Some("csv") => Ok(Format::Csv),
            _ => Err(RecordError::Format {
                path: path.to_path_buf(),
            }),
        }
    }
}

/// The columns to read, resolved against a file's header.
#[derive(Debug, Clone)]
struct Columns {
    /// Indices (CSV) or names (Parquet) of x, y, z and of `t_s` when present.
    gyro: [String; 3],
    time: bool,
}

fn missing(path: &Path, column: &str, found: &[String], unit: Unit) -> RecordError {
    RecordError::MissingColumn {
        path: path.to_path_buf(),
        column: column.to_string(),
        found: if found.is_empty() {
            "no columns".to_string()
        } else {
            found.join(", ")
        },
        hint: format!(
            "the gyro columns are gx_{0}, gy_{0}, gz_{0} for --units {1}; name others with --columns X,Y,Z",
            unit.suffix(),
            unit.name()
        ),
    }
}

/// Checks that `header` has the layout's gyro columns; says whether it has `t_s`.
fn resolve(path: &Path, header: &[String], layout: &Layout) -> Result<Columns, RecordError> {
    for c in &layout.gyro {
        if !header.contains(c) {
            return Err(missing(path, c, header, layout.unit));
        }
    }
    Ok(Columns {
        gyro: layout.gyro.clone(),
        time: header.iter().any(|h| h == TIME_COLUMN),
    })
}

/// An open record file.
#[derive(Debug)]
pub struct RecordReader {
    path: PathBuf,
    layout: Layout,
    columns: Columns,
    source: Source,
}

#[derive(Debug)]
enum Source {
    Csv(csv::CsvHeader),
    Parquet(parquet::ParquetSource),
}

impl RecordReader {
    /// Opens `path` (format by extension) and checks that it has the layout's columns.
    pub fn open(path: &Path, layout: &Layout) -> Result<Self, RecordError> {
        let (source, header) = match Format::of(path)? {
            Format::Csv => {
                let h = csv::CsvHeader::read(path)?;
                let names = h.names.clone();
                (Source::Csv(h), names)
            }
            Format::Parquet => {
                let p = parquet::ParquetSource::open(path)?;
                let names = p.names();
                (Source::Parquet(p), names)
            }
        };
        let columns = resolve(path, &header, layout)?;
        if let Source::Parquet(p) = &source {
            p.check_numeric(path, &columns)?;
        }
        Ok(Self {
            path: path.to_path_buf(),
            layout: layout.clone(),
            columns,
            source,
        })
    }

    /// Whether the record has time stamps (`t_s`).
    pub fn has_time(&self) -> bool {
        self.columns.time
    }

    /// The number of rows, when the file says so without being read (Parquet).
    pub fn rows(&self) -> Option<u64> {
        match &self.source {
            Source::Csv(_) => None,
            Source::Parquet(p) => Some(p.rows()),
        }
    }

    /// The file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The layout the file is read with.
    pub fn layout(&self) -> &Layout {
        &self.layout
    }

    /// Reads the record from the start, calling `f` with each chunk of at most [`CHUNK_ROWS`]
    /// rows, in order; stops at the first error (the file's or `f`'s).
    pub fn for_each_chunk<E: From<RecordError>>(
        &self,
        mut f: impl FnMut(&Chunk) -> Result<(), E>,
    ) -> Result<(), E> {
        match &self.source {
            Source::Csv(h) => csv::for_each_chunk(&self.path, h, &self.columns, &mut f),
            Source::Parquet(p) => p.for_each_chunk(&self.path, &self.columns, &mut f),
        }
    }
}

/// The value check shared by both readers: finite, or an error naming row and column.
fn check_finite(
    path: &Path,
    row: u64,
    line: Option<u64>,
    column: &str,
    v: f64,
) -> Result<f64, RecordError> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(RecordError::Value {
            path: path.to_path_buf(),
            row,
            line,
            column: column.to_string(),
            problem: format!("{v}"),
        })
    }
}

/// Where [`write_record`]'s caller puts the rows of a record.
pub struct RecordSink<'a> {
    inner: SinkKind<'a>,
    path: PathBuf,
    rows: u64,
}

enum SinkKind<'a> {
    Csv(std::io::BufWriter<&'a mut File>),
    Parquet(Box<parquet::ParquetSink<'a>>),
}

impl RecordSink<'_> {
    /// Appends rows: time stamps (s) and the three axes' rates (rad/s), equal lengths.
    pub fn write(&mut self, time: &[f64], gyro: [&[f64]; 3]) -> Result<(), RecordError> {
        debug_assert!(gyro.iter().all(|g| g.len() == time.len()));
        match &mut self.inner {
            SinkKind::Csv(w) => csv::write_rows(w, &self.path, time, gyro)?,
            SinkKind::Parquet(p) => p.write(&self.path, time, gyro)?,
        }
        self.rows += time.len() as u64;
        Ok(())
    }
}

/// The columns [`write_record`] writes: `t_s` and the rad/s gyro columns.
pub fn written_layout() -> Layout {
    Layout::for_unit(Unit::RadPerS)
}

/// Writes a record to `path` (format by extension), atomically: `fill` writes the rows into the
/// sink; if it fails, nothing is left at `path`. Returns the rows written.
pub fn write_record<E: From<RecordError>>(
    path: &Path,
    fill: impl FnOnce(&mut RecordSink) -> Result<(), E>,
) -> Result<u64, E> {
    let format = Format::of(path)?;
    let wrap = |e: crate::store::tables::TableError| match e {
        crate::store::tables::TableError::Io {
            path,
            action,
            source,
        } => RecordError::Io {
            path,
            action,
            source,
        },
        other => RecordError::Parquet {
            path: path.to_path_buf(),
            message: other.to_string(),
        },
    };
    let result = crate::store::tables::write_atomic(
        path,
        |file: &mut File| -> Result<u64, AtomicError<E>> {
            let inner = match format {
                Format::Csv => SinkKind::Csv(csv::start(file, path).map_err(AtomicError::Inner)?),
                Format::Parquet => SinkKind::Parquet(Box::new(
                    parquet::ParquetSink::start(file, path).map_err(AtomicError::Inner)?,
                )),
            };
            let mut sink = RecordSink {
                inner,
                path: path.to_path_buf(),
                rows: 0,
            };
            fill(&mut sink).map_err(AtomicError::Caller)?;
            let rows = sink.rows;
            match sink.inner {
                SinkKind::Csv(w) => csv::finish(w, path).map_err(AtomicError::Inner)?,
                SinkKind::Parquet(p) => p.finish(path).map_err(AtomicError::Inner)?,
            }
            Ok(rows)
        },
    );
    match result {
        Ok(rows) => Ok(rows),
        Err(AtomicError::Caller(e)) => Err(e),
        Err(AtomicError::Inner(e)) => Err(e.into()),
        Err(AtomicError::Table(e)) => Err(wrap(e).into()),
    }
}

/// The errors inside an atomic write: the caller's, the record's, the file system's.
enum AtomicError<E> {
    Caller(E),
    Inner(RecordError),
    Table(crate::store::tables::TableError),
}

impl<E> From<crate::store::tables::TableError> for AtomicError<E> {
    fn from(e: crate::store::tables::TableError) -> Self {
        AtomicError::Table(e)
    }
}

#[cfg(test)]
mod tests;
