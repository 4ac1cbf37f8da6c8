//! CSV records: a header line, then one line of comma-separated numbers per sample.

use std::fs::File;
use std::io::{BufRead, BufReader, BufWriter, Write};
use std::path::Path;

use super::{CHUNK_ROWS, Chunk, Columns, RecordError, TIME_COLUMN, check_finite};

fn io<'a>(path: &'a Path, action: &'static str) -> impl Fn(std::io::Error) -> RecordError + 'a {
    move |source| RecordError::Io {
        path: path.to_path_buf(),
        action,
        source,
    }
}

/// The header of a CSV record: its column names (trimmed, quotes removed).
#[derive(Debug, Clone)]
pub(super) struct CsvHeader {
    pub(super) names: Vec<String>,
}

impl CsvHeader {
    pub(super) fn read(path: &Path) -> Result<Self, RecordError> {
        let file = File::open(path).map_err(io(path, "open"))?;
        let mut line = String::new();
        BufReader::new(file)
            .read_line(&mut line)
            .map_err(io(path, "read"))?;
        let names = line
            .trim_end_matches(['\n', '\r'])
            .split(',')
            .map(|s| s.trim().trim_matches('"').to_string())
            .filter(|s| !s.is_empty())
            .collect();
        Ok(Self { names })
    }
}

/// Streams the rows of a CSV record in chunks of [`CHUNK_ROWS`].
pub(super) fn for_each_chunk<E: From<RecordError>>(
    path: &Path,
    header: &CsvHeader,
    columns: &Columns,
    f: &mut impl FnMut(&Chunk) -> Result<(), E>,
) -> Result<(), E> {
    let file = File::open(path).map_err(io(path, "open"))?;
    let mut reader = BufReader::with_capacity(1 << 20, file);
    let index = |name: &str| header.names.iter().position(|n| n == name);
    let gyro_idx: [usize; 3] =
        std::array::from_fn(|i| index(&columns.gyro[i]).expect("resolved against the header"));
    let time_idx = columns.time.then(|| index(TIME_COLUMN).expect("resolved"));
    let layout = LineLayout {
        path,
        wanted: [
            Some(gyro_idx[0]),
            Some(gyro_idx[1]),
            Some(gyro_idx[2]),
            time_idx,
        ],
        expected: header.names.len(),
    };
    let mut chunk = Chunk {
        first_row: 1,
        time: time_idx.map(|_| Vec::with_capacity(CHUNK_ROWS)),
        gyro: std::array::from_fn(|_| Vec::with_capacity(CHUNK_ROWS)),
    };
    let mut line = String::new();
    let (mut line_no, mut row) = (1u64, 0u64);
    reader.read_line(&mut line).map_err(io(path, "read"))?; // the header
    let mut blank_at: Option<u64> = None;
    loop {
        line.clear();
        if reader.read_line(&mut line).map_err(io(path, "read"))? == 0 {
            break;
        }
        line_no += 1;
        let text = line.trim_end_matches(['\n', '\r']);
        if text.trim().is_empty() {
            blank_at.get_or_insert(line_no);
            continue;
        }
        if let Some(blank) = blank_at {
            // A blank line is only allowed at the end of the file.
            return Err(layout.field_count(blank, 0).into());
        }
        row += 1;
        let picked = layout.fields(text, line_no)?;
        for ((field, name), values) in picked.iter().zip(&columns.gyro).zip(&mut chunk.gyro) {
            values.push(layout.value(field, name, row, line_no)?);
        }
        if let Some(t) = chunk.time.as_mut() {
            t.push(layout.value(picked[3], TIME_COLUMN, row, line_no)?);
        }
        if chunk.len() == CHUNK_ROWS {
            f(&chunk)?;
            chunk.restart(row + 1);
        }
    }
    if !chunk.is_empty() {
        f(&chunk)?;
    }
    Ok(())
}

/// Where the wanted fields (x, y, z and the optional time) sit in a line, and how many fields a
/// line has.
struct LineLayout<'a> {
    path: &'a Path,
    wanted: [Option<usize>; 4],
    expected: usize,
}

impl LineLayout<'_> {
    fn field_count(&self, line: u64, found: usize) -> RecordError {
        RecordError::FieldCount {
            path: self.path.to_path_buf(),
            line,
            found,
            expected: self.expected,
        }
    }

    /// The wanted fields of `text` (x, y, z, t; t empty without a time column), checking the
    /// number of fields.
    fn fields<'t>(&self, text: &'t str, line_no: u64) -> Result<[&'t str; 4], RecordError> {
        let mut picked = [""; 4];
        let mut found = 0;
        for (i, field) in text.split(',').enumerate() {
            found += 1;
            for (slot, want) in self.wanted.iter().enumerate() {
                if *want == Some(i) {
                    picked[slot] = field;
                }
            }
        }
        if found != self.expected {
            return Err(self.field_count(line_no, found));
        }
        Ok(picked)
    }

    /// The number in field `raw` of column `name`: finite, or an error naming row and column.
    fn value(&self, raw: &str, name: &str, row: u64, line_no: u64) -> Result<f64, RecordError> {
        let raw = raw.trim();
        let problem = if raw.is_empty() {
            "empty".to_string()
        } else {
            match raw.parse::<f64>() {
                Ok(v) => return check_finite(self.path, row, Some(line_no), name, v),
                Err(_) => format!("{raw:?} is not a number"),
            }
        };
        Err(RecordError::Value {
            path: self.path.to_path_buf(),
            row,
            line: Some(line_no),
            column: name.to_string(),
            problem,
        })
    }
}

/// Starts a CSV record: the header.
pub(super) fn start<'a>(
    file: &'a mut File,
    path: &Path,
) -> Result<BufWriter<&'a mut File>, RecordError> {
    let mut w = BufWriter::with_capacity(1 << 20, file);
    let l = super::written_layout();
    writeln!(w, "{TIME_COLUMN},{},{},{}", l.gyro[0], l.gyro[1], l.gyro[2])
        .map_err(io(path, "write"))?;
    Ok(w)
}

/// Appends rows; `{:e}` is the shortest form that reads back to the same `f64`.
pub(super) fn write_rows(
    w: &mut BufWriter<&mut File>,
    path: &Path,
    time: &[f64],
    gyro: [&[f64]; 3],
) -> Result<(), RecordError> {
    for (k, t) in time.iter().enumerate() {
        writeln!(
            w,
            "{t:e},{:e},{:e},{:e}",
            gyro[0][k], gyro[1][k], gyro[2][k]
        )
        .map_err(io(path, "write"))?;
    }
    Ok(())
}

/// Flushes the buffered lines.
pub(super) fn finish(mut w: BufWriter<&mut File>, path: &Path) -> Result<(), RecordError> {
    w.flush().map_err(io(path, "write"))
}
