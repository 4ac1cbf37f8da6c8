//! The store: the only file I/O.

pub mod gyro_record;
pub mod merge;
pub mod records;
pub mod shard;
pub mod tables;
