//! Merging the partial (checkpoint) files of one table into one sorted file.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use polars::io::HiveOptions;
use polars::io::utils::sync_on_close::SyncOnCloseType;
use polars::prelude::*;

use super::TableError;
use super::atomic::write_atomic_with_path;
use super::frame::{
    check_finite, checksum_metadata, content_checksum, panic_message, read_footer, verify_checksum,
};

/// Concatenates the Parquet files `inputs` (partial files of one table, all with the same
/// schema) into `output`, sorted by the columns `sort_by` (ascending, in that priority; rows with
/// equal keys keep the order of `inputs`; no keys = plain concatenation in input order).
/// `output` is written atomically (zstd Parquet) and may be one of the inputs.
///
/// Before anything is decoded, every input's footer is checked: an unreadable file or a schema
/// that differs from the first input's is an error naming that file. The output carries the sum
/// of the inputs' content checksums and is verified before it is renamed into place, so a
/// partial file that decodes to wrong values fails the merge (naming that file).
///
/// Memory: the files are scanned and written by polars' streaming engine (`sink`, no collect),
/// but polars 0.55's streaming sort is done in memory, so a sorted merge holds all rows at once
/// (measured: ~630 MB peak for 2 M `estimates` rows in 400 files, 46 MB of Parquet). Without
/// sort keys the merge is fully streaming (~190 MB peak for the same files, mostly polars'
/// buffers).
pub fn merge_parquet(
    inputs: &[PathBuf],
    output: &Path,
    sort_by: &[&str],
) -> Result<(), TableError> {
    let footers = Footers::check(inputs, output, sort_by)?;
    write_atomic_with_path(output, |_file, tmp| {
        sink_merged(
            inputs,
            output,
            tmp,
            &footers.schema,
            sort_by,
            footers.checksum,
        )?;
        verify_merged(inputs, output, tmp, &footers)
    })
}

/// What the inputs' footers say, checked before anything is decoded.
struct Footers {
    /// The schema they share.
    schema: Schema,
    /// Their rows together.
    total_rows: usize,
    /// The sum of their content checksums (`None` if one has none).
    checksum: Option<u64>,
}

impl Footers {
    /// Reads every footer: an unreadable file, a schema that differs from the first input's or
    /// a sort key that is no column is an error naming the file.
    fn check(inputs: &[PathBuf], output: &Path, sort_by: &[&str]) -> Result<Self, TableError> {
        let first = inputs.first().ok_or_else(|| TableError::NoInputs {
            output: output.to_path_buf(),
        })?;
        let footer = read_footer(first)?;
        let schema = footer.schema;
        if let Some(key) = sort_by.iter().find(|key| schema.get(key).is_none()) {
            return Err(TableError::UnknownSortKey {
                output: output.to_path_buf(),
                input: first.clone(),
                column: key.to_string(),
            });
        }
        let mut total_rows = footer.rows;
        // Row order does not enter the checksum: the merged file's is the sum of the inputs'.
        let mut checksum = footer.checksum;
        for p in &inputs[1..] {
            let footer = read_footer(p)?;
            total_rows += footer.rows;
            checksum = checksum
                .zip(footer.checksum)
                .map(|(a, b)| a.wrapping_add(b));
            if footer.schema != schema {
                return Err(TableError::SchemaMismatch {
                    path: p.clone(),
                    first: first.clone(),
                    detail: schema_difference(&schema, &footer.schema),
                });
            }
        }
        Ok(Self {
            schema,
            total_rows,
            checksum,
        })
    }
}

fn query_error(output: &Path) -> impl Fn(PolarsError) -> TableError + '_ {
    query_error_of(MERGING, output)
}

/// What a merge does, in its errors.
const MERGING: &str = "merging Parquet files";

fn query_error_of<'a>(
    what: &'static str,
    output: &'a Path,
) -> impl Fn(PolarsError) -> TableError + 'a {
    move |source| TableError::Query {
        what,
        output: output.to_path_buf(),
        source,
    }
}

/// The rows of a row group of a merged table.
pub(crate) const MERGED_ROW_GROUP_ROWS: usize = 65_536;

/// Scans `inputs` and writes them, sorted by `sort_by` (none: concatenated), to the temporary
/// file `tmp` of `output` with polars' streaming engine; `checksum` goes into its metadata.
fn sink_merged(
    inputs: &[PathBuf],
    output: &Path,
    tmp: &Path,
    schema: &Schema,
    sort_by: &[&str],
    checksum: Option<u64>,
) -> Result<(), TableError> {
    let query_err = query_error(output);
    let paths = inputs
        .iter()
        .map(|p| PlRefPath::try_from_path(p))
        .collect::<PolarsResult<Vec<_>>>()
        .map_err(&query_err)?;
    let args = ScanArgsParquet {
        // Names are file names, not patterns; no hive partitioning from directory names.
        glob: false,
        hive_options: HiveOptions::new_disabled(),
        schema: Some(Arc::new(schema.clone())),
        ..Default::default()
    };
    let sort_options = SortMultipleOptions::default().with_maintain_order(true);
    let sort_cols: Vec<PlSmallStr> = sort_by.iter().map(|s| PlSmallStr::from(*s)).collect();
    let query = || -> PolarsResult<LazyFrame> {
        let mut lf = LazyFrame::scan_parquet_files(paths.into(), args)?;
        if !sort_cols.is_empty() {
            lf = lf.sort(sort_cols, sort_options);
        }
        Ok(lf)
    };
    let context = format!("while merging {} files", inputs.len());
    sink(query, output, tmp, checksum, (MERGING, &context))
}

/// Writes the rows of the query `query` with polars' streaming sink to the temporary file
/// `tmp` of `output`, `checksum` in its metadata; `what` names the query in its errors and
/// says what was being done in a panic's message. The final tables of a run folder (`runs`,
/// `estimates`, `summary`) go through here: the sink stores the strings as `LargeUtf8`, which
/// pyarrow compares and filters (polars' in-memory writer stores `Utf8View`, pyarrow's
/// `string_view`, which it cannot), and the row groups are of [`MERGED_ROW_GROUP_ROWS`].
fn sink(
    query: impl FnOnce() -> PolarsResult<LazyFrame>,
    output: &Path,
    tmp: &Path,
    checksum: Option<u64>,
    (what, context): (&'static str, &str),
) -> Result<(), TableError> {
    let query_err = query_error_of(what, output);
    let format = FileWriteFormat::Parquet(Arc::new(ParquetWriteOptions {
        compression: ParquetCompression::Zstd(None),
        key_value_metadata: checksum.map(checksum_metadata),
        // Row groups of exactly this many rows (the last one shorter): without a size the sink
        // splits where its input morsels end, so the bytes of the file would follow the
        // checkpoint batches and the shards; with it they depend on the rows alone.
        row_group_size: Some(MERGED_ROW_GROUP_ROWS),
        ..Default::default()
    }));
    let sink_args = UnifiedSinkArgs {
        maintain_order: true,
        sync_on_close: SyncOnCloseType::All,
        ..Default::default()
    };
    let target = SinkTarget::Path(PlRefPath::try_from_path(tmp).map_err(&query_err)?);
    let run = || -> PolarsResult<()> {
        query()?
            .sink(SinkDestination::File { target }, format, sink_args)?
            .collect_with_engine(Engine::Streaming)?;
        Ok(())
    };
    match std::panic::catch_unwind(std::panic::AssertUnwindSafe(run)) {
        Ok(r) => r.map_err(&query_err),
        Err(payload) => Err(TableError::ReaderPanic {
            path: output.to_path_buf(),
            message: format!("{context}: {}", panic_message(payload.as_ref())),
        }),
    }
}

/// Writes the frame `df` (its floats finite) to `path` atomically through the streaming sink
/// of the merged tables ([`sink`]), with its content checksum, verified like a merge's before the
/// file is renamed into place: the bytes a merge of a file of these rows writes.
pub(crate) fn sink_frame(path: &Path, df: DataFrame) -> Result<(), TableError> {
    const WRITING: &str = "writing a table";
    check_finite(path, &df)?;
    let checksum = content_checksum(&df).map_err(|source| TableError::ParquetWrite {
        path: path.to_path_buf(),
        source,
    })?;
    let rows = df.height();
    let columns: Vec<String> = df.schema().iter_names().map(|n| n.to_string()).collect();
    write_atomic_with_path(path, |_file, tmp| {
        let what = (WRITING, "while writing the table");
        sink(|| Ok(df.lazy()), path, tmp, Some(checksum), what)?;
        check_rows_written(query_error_of(WRITING, path), tmp, rows, "the frame")?;
        let columns: Vec<&str> = columns.iter().map(String::as_str).collect();
        verify_checksum(tmp, &columns)
    })
}

/// The sink wrote `tmp` by name: an error (made by `error`) unless its footer counts `expected`
/// rows, those of `source` (named in the message).
fn check_rows_written(
    error: impl Fn(PolarsError) -> TableError,
    tmp: &Path,
    expected: usize,
    source: &str,
) -> Result<(), TableError> {
    let rows = read_footer(tmp)?.rows;
    if rows != expected {
        return Err(error(PolarsError::ComputeError(
            format!("the file written has {rows} rows, {source} {expected}").into(),
        )));
    }
    Ok(())
}

/// The sink wrote by name: checks what is about to be renamed into place, its row count and
/// (when the inputs carry checksums) its content.
fn verify_merged(
    inputs: &[PathBuf],
    output: &Path,
    tmp: &Path,
    footers: &Footers,
) -> Result<(), TableError> {
    check_rows_written(query_error(output), tmp, footers.total_rows, "the inputs")?;
    let columns: Vec<String> = footers.schema.iter_names().map(|n| n.to_string()).collect();
    let columns: Vec<&str> = columns.iter().map(String::as_str).collect();
    // The merged file carries the sum of the inputs' checksums: verifying it checks every
    // input row (a partial file that decodes to wrong values is caught here).
    if footers.checksum.is_some()
        && let Err(e) = verify_checksum(tmp, &columns)
    {
        // Name the culprit if there is one.
        for p in inputs {
            verify_checksum(p, &columns)?;
        }
        return Err(e);
    }
    Ok(())
}

fn schema_difference(first: &Schema, other: &Schema) -> String {
    let mut parts = Vec::new();
    for (name, dt) in first.iter() {
        match other.get(name) {
            None => parts.push(format!("column `{name}` is missing")),
            Some(o) if o != dt => parts.push(format!("column `{name}` is {o:?}, not {dt:?}")),
            Some(_) => {}
        }
    }
    for (name, _) in other.iter() {
        if first.get(name).is_none() {
            parts.push(format!("extra column `{name}`"));
        }
    }
    if parts.is_empty() {
        parts.push("the columns are in another order".to_string());
    }
    parts.join(", ")
}
