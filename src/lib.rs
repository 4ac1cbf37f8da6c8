//! fogcal: calibration of the fiber-optic gyros of a strapdown inertial navigation system (SINS)
//! from its navigation errors, after S.G. Nikolaev and I.V. Ivshina, "Identification of
//! instrumental errors of fiber-optic gyroscopes of strapdown inertial navigation system"
//! (Perm National Research Polytechnic University, 2014), and Monte Carlo studies of it.
//!
//! # Layers
//!
//! One folder per layer. A module uses only its own layer and the layers below it, so every
//! arrow points down (the integration test `layering` reads the sources and keeps it so):
//!
//! ```text
//! app       the command line, one file per command, progress, memory, Slurm scripts:
//!  |        the only code that prints, exits, reads the environment or handles signals
//! report    documents: fogcal report (HTML, Markdown), fogcal summary's text table
//!  |
//! plot      figures (plotters): against sigma, across an axis grid, the Allan figure
//!  |
//! analysis  verify, compare, the Allan deviation: values, no printing
//!  |
//! store     the file I/O: Parquet tables, checkpoints, shards and their merge
//!  |
//! engine    the plan of a sweep and its scheduler on a rayon pool: threads, no files
//!  |
//! config    the sweep file: TOML -> a validated Config, a grid of model specifications
//!  |
//! model     pure numerics of one experiment, built from model::spec::ExperimentSpec:
//!           no serde, TOML, polars, clap, indicatif, rayon, files or threads
//! ```
//!
//! # Data flow
//!
//! One way: configuration -> tasks -> per-task results -> aggregation -> tables -> reports.
//!
//! 1. **Configuration** ([`config`]): [`config::Config::from_file`] parses the TOML strictly
//!    ([`config::RawConfig`]) and validates it into a grid of [`config::GridPoint`]s (sigma x the
//!    `[[axis]]` values), one [`model::spec::ExperimentSpec`] each, in internal units.
//! 2. **Tasks** ([`engine`]): [`engine::plan::units`] lists the units (grid point, seed) in a
//!    fixed order and [`engine::plan::experiments`] builds one [`model::experiment::Experiment`]
//!    per grid point; [`engine::scheduler::run`] runs every pass of every unit as tasks of as
//!    many orientations as the kernels have vector lanes on a rayon pool (units of a grid point
//!    in groups that fill the lanes) (`fogcal run` adds the
//!    predicted spreads as one more task, [`engine::scheduler::run_beside`]). `--shard I/N` runs
//!    a block of the units ([`store::shard`]).
//! 3. **Per-task results** ([`model`]): [`model::experiment::Experiment::run_requests`]:
//!    IMU -> navigator -> output errors X(t) -> polynomial fit -> F, for both methods.
//! 4. **Aggregation**: per pass, [`model::experiment::Experiment::reduce`] (S_d(k), the solvers,
//!    the feedback); per unit, [`store::records::rows`] (table rows), gathered into checkpoint
//!    batches by [`store::checkpoint::Checkpointer`] (a writer thread), driven by
//!    [`app::commands::run`].
//! 5. **Tables** ([`store::tables`]): the checkpoints merged into `runs.parquet` and
//!    `estimates.parquet`, the statistics over seeds in `summary.parquet`, and `manifest.json`
//!    ([`app::commands::run`]); shards merged into the same tables by [`store::merge`].
//! 6. **Reports**: `fogcal summary` ([`report::text`]), `verify` ([`analysis::verify`]),
//!    `compare` ([`analysis::compare`]), `plot` ([`plot`]), `report` ([`report`]) and `allan`
//!    ([`analysis::allan`], [`app::commands::allan`]).
//!
//! `docs/architecture.md` in the repository says where each concept lives.

#![warn(missing_docs)]

pub mod analysis;
pub mod app;
pub mod config;
pub mod engine;
pub mod model;
pub mod plot;
pub mod report;
pub mod store;
