//! The model: pure numerics of the calibration experiment.

pub mod alignment;
pub mod bound;
pub mod calibration;
pub mod coefficients;
pub mod error_model;
pub mod experiment;
pub mod identification;
pub mod imu;
pub mod names;
pub mod navigator;
pub mod noise;
pub mod output_errors;
pub mod polyfit;
pub mod prediction;
pub mod site;
pub mod spec;
pub mod streams;
pub mod turntable;
pub mod units;
