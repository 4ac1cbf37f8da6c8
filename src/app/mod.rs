//! The application: the only code that prints, exits, reads the environment or handles signals.
//!
//! [`cli`] parses the command line and dispatches to [`commands`] (one file per command);
//! [`progress`] draws progress on stderr, [`memory`] samples the process's memory for the
//! manifest, [`env`](mod@env) reads the host name and Slurm's variables, [`slurm`] writes and submits
//! sbatch scripts; [`error`] is the error of the binary, into which every layer's error
//! converts. Everything printed goes through [`output`] (a closed stdout ends the output
//! quietly); the commands that fogcal prints for the user to paste are built by [`invocation`]
//! and quoted by [`crate::store::shell`].

pub mod cli;
pub mod commands;
pub mod env;
pub mod error;
pub mod invocation;
pub mod memory;
pub mod output;
pub mod progress;
pub mod slurm;
