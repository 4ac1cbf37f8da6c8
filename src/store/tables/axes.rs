//! Extra sweep axes of a table: the columns whose names start with [`AXIS_PREFIX`].
//!
//! A sweep over more than the noise level records each further axis as a column
//! `axis_<name>` of the `estimates` and `summary` tables. Readers that group cells (`fogcal
//! compare`, `fogcal plot`) take every such column into their keys, whatever its type, through
//! the text form of its values, so they need no change when an axis is added.

use std::fs::File;
use std::path::Path;

use polars::prelude::*;

use super::TableError;
use super::frame::{guarded, read_footer};

/// Name prefix of the columns of extra sweep axes.
pub const AXIS_PREFIX: &str = "axis_";

/// One extra axis column: its name and the text form of its value on each row.
#[derive(Debug, Clone, PartialEq)]
pub struct AxisColumn {
    /// The axis name (the column is `axis_<name>`).
    pub name: String,
    /// Its value on each row, as text.
    pub values: Vec<String>,
}

/// Reads the `axis_*` columns of the Parquet file `path` (none for a single-axis sweep). A null
/// reads as `"null"`.
pub fn read_axis_columns(path: &Path) -> Result<Vec<AxisColumn>, TableError> {
    let footer = read_footer(path)?;
    let names: Vec<String> = footer
        .schema
        .iter_names()
        .filter(|n| n.starts_with(AXIS_PREFIX))
        .map(|n| n.to_string())
        .collect();
    if names.is_empty() {
        return Ok(Vec::new());
    }
    let file = File::open(path).map_err(TableError::io(path, "open"))?;
    let df = guarded(path, || {
        ParquetReader::new(file)
            .with_columns(Some(names.clone()))
            .finish()
    })?;
    names
        .into_iter()
        .map(|name| {
            let column = guarded(path, || df.column(&name).cloned())?;
            let values = (0..column.len())
                .map(|i| match column.get(i) {
                    Ok(AnyValue::Null) => Ok("null".to_string()),
                    Ok(AnyValue::String(s)) => Ok(s.to_string()),
                    Ok(AnyValue::StringOwned(s)) => Ok(s.to_string()),
                    Ok(v) => Ok(v.to_string()),
                    Err(source) => Err(TableError::ParquetRead {
                        path: path.to_path_buf(),
                        source,
                    }),
                })
                .collect::<Result<_, _>>()?;
            Ok(AxisColumn { name, values })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::store::tables::frame::{frame, write_frame};

    #[test]
    fn axis_columns_of_any_type_are_read_as_text() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("t.parquet");
        let columns = vec![
            Column::new("sigma_index".into(), vec![0u32, 1]),
            Column::new("axis_rate_hz".into(), vec![50.0f64, 100.0]),
            Column::new("axis_alignment".into(), vec!["reference", "sensors"]),
            Column::new("axis_seedless".into(), vec![Some(3u32), None]),
        ];
        let mut df = frame(&path, 2, columns).unwrap();
        write_frame(&path, &mut df).unwrap();
        let axes = read_axis_columns(&path).unwrap();
        let by_name = |n: &str| axes.iter().find(|a| a.name == n).unwrap().values.clone();
        assert_eq!(axes.len(), 3, "sigma_index is not an axis column");
        assert_eq!(by_name("axis_rate_hz"), ["50.0", "100.0"]);
        assert_eq!(by_name("axis_alignment"), ["reference", "sensors"]);
        assert_eq!(by_name("axis_seedless"), ["3", "null"]);
    }

    #[test]
    fn a_table_without_axes_has_none() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("t.parquet");
        let mut df = frame(&path, 1, vec![Column::new("pass".into(), vec![0u32])]).unwrap();
        write_frame(&path, &mut df).unwrap();
        assert!(read_axis_columns(&path).unwrap().is_empty());
    }
}
