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
    let expected = header.names.len();
    let mut chunk = Chunk {
        first_row: 1,
        time: time_idx.map(|_| Vec::with_capacity(CHUNK_ROWS)),
        gyro: std::array::from_fn(|_| Vec::with_capacity(CHUNK_ROWS)),
    };
    let mut line = String::new();
    let (mut line_no, mut row) = (1u64, 0u64);
    reader.read_line(&mut line).map_err(io(path, "read"))?; // the header
    let wanted = [
        Some(gyro_idx[0]),
        Some(gyro_idx[1]),
        Some(gyro_idx[2]),
        time_idx,
    ];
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
            return Err(RecordError::FieldCount {
                path: path.to_path_buf(),
                line: blank,
                found: 0,
                expected,
            }
            .into());
        }
        row += 1;
        // The wanted fields (x, y, z, t), and the number of fields.
        let mut picked = [""; 4];
        let mut found = 0;
        for (i, field) in text.split(',').enumerate() {
            found += 1;
            for (slot, want) in wanted.iter().enumerate() {
                if *want == Some(i) {
                    picked[slot] = field;
                }
            }
        }
        if found != expected {
            return Err(RecordError::FieldCount {
                path: path.to_path_buf(),
                line: line_no,
                found,
                expected,
            }
            .into());
        }
        let value = |slot: usize, name: &str| -> Result<f64, RecordError> {
            let raw = picked[slot].trim();
            let problem = if raw.is_empty() {
                "empty".to_string()
            } else {
                match raw.parse::<f64>() {
                    Ok(v) => return check_finite(path, row, Some(line_no), name, v),
                    Err(_) => format!("{raw:?} is not a number"),
                }
            };
            Err(RecordError::Value {
                path: path.to_path_buf(),
                row,
                line: Some(line_no),
                column: name.to_string(),
                problem,
            })
        };
        for a in 0..3 {
            let v = value(a, &columns.gyro[a])?;
            chunk.gyro[a].push(v);
        }
        if let Some(t) = chunk.time.as_mut() {
            t.push(value(3, TIME_COLUMN)?);
        }
        if chunk.len() == CHUNK_ROWS {
            f(&chunk)?;
            chunk.first_row = row + 1;
            chunk.gyro.iter_mut().for_each(Vec::clear);
            if let Some(t) = chunk.time.as_mut() {
                t.clear();
            }
        }
    }
    if !chunk.is_empty() {
        f(&chunk)?;
    }
    Ok(())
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
