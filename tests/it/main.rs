//! fogcal's integration tests, in one binary (issue 12) so that they link the library and its
//! dependencies (polars above all) once: one module per subject, and `support` for what they
//! share (running the binary, temporary folders and sweep files, reading and comparing tables).
//!
//! `cargo nextest run` runs them all; one module with `-E 'test(/^sweep::/)'`, one test with
//! `-E 'test(issue_3_threads_do_not_change_tables)'`.

mod support;

mod accelerometers;
mod allan;
mod any_axis;
mod axes;
mod cli_verify;
mod compare;
mod config_fuzz;
mod edges;
mod first_use;
mod lanes;
mod large_tables;
mod layering;
mod plot_axes;
mod predict;
mod recovery;
mod schemes;
mod shard;
mod slurm;
mod soak;
mod sweep;
