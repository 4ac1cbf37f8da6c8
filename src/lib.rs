//! fogcal: calibration of the fiber-optic gyros of a strapdown inertial navigation system (SINS)
//! from its navigation errors, after S.G. Nikolaev and I.V. Ivshina, "Identification of
//! instrumental errors of fiber-optic gyroscopes of strapdown inertial navigation system"
//! (Perm National Research Polytechnic University, 2014), and Monte Carlo studies of it.
//!
//! Data flows one way: [`config`] -> [`experiment`] (per orientation: [`imu`] -> [`navigator`] ->
//! [`output_errors`] -> [`polyfit`] / [`identification`]; per pass: [`calibration`]) -> reports
//! ([`verify`]) and tables ([`tables`]). Module docs state the conventions with the paper's
//! equation numbers; in short: navigation axes north, up, east; body axes x, y, z of the gyro
//! triad; errors = computed - true; radians and rad/s inside, degrees and deg/h at the edges.

pub mod alignment;
pub mod allan;
pub mod allan_report;
pub mod calibration;
pub mod cli;
pub mod coefficients;
pub mod compare;
pub mod config;
pub mod error;
pub mod error_model;
pub mod experiment;
pub mod identification;
pub mod imu;
pub mod memory;
pub mod navigator;
pub mod noise;
pub mod output_errors;
pub mod plot;
pub mod polyfit;
pub mod progress;
pub mod report;
pub mod run;
pub mod shard;
pub mod site;
pub mod slurm;
pub mod streams;
pub mod summary;
pub mod sweep;
pub mod table;
pub mod tables;
pub mod units;
pub mod verify;
