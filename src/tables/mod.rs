//! Parquet tables (being written).
