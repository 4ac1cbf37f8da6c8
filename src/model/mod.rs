//! The model: the pure numerics of one calibration experiment (fig. 1 of the paper): units, the
//! site, the turntable's orientations, the gyro error model and noise (with its random streams),
//! the IMU, the onboard computer, the output errors and the error model, identification and
//! calibration, and [`experiment`], which chains them pass by pass; on a continuous table sequence
//! ([`table_sequence`]) the Kalman filter of systematic calibration ([`systematic`], [`kalman`])
//! and [`sequence_experiment`], which chains it. Built from
//! [`spec::ExperimentSpec`]; it uses no other layer of the crate, no file format and no threads.

pub mod accelerometer;
pub mod alignment;
pub mod bound;
pub mod calibration;
pub mod chain;
pub mod coefficients;
pub mod error_model;
pub mod experiment;
pub mod identification;
pub mod imu;
pub mod kalman;
pub mod lanes;
pub mod names;
pub mod navigator;
pub mod noise;
pub mod output_errors;
pub mod polyfit;
pub mod prediction;
pub mod rng;
pub mod sequence_experiment;
pub mod site;
pub mod spec;
pub mod streams;
pub mod systematic;
pub mod table_sequence;
pub mod turntable;
pub mod units;
