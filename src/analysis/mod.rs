//! Analysis of the experiment and of finished runs: each module returns values (reports,
//! tables of numbers) and prints nothing; the binary (`app/`) shows them.
//!
//! - [`verify`]: the noiseless verification of the paper's section 3 (`fogcal verify`);
//! - [`compare`]: has the accuracy changed between two runs (`fogcal compare`)? Exact per
//!   estimate for the same configuration, statistical per cell otherwise;
//! - [`allan`]: the Allan deviation of a gyro record (simulated or recorded) with confidence
//!   intervals, and its noise parameters fitted as a sweep's `[noise]` block (`fogcal allan`).

pub mod allan;
pub mod compare;
pub mod predict;
pub mod verify;
