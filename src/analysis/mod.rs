//! Analysis of finished runs.

pub mod allan;
pub mod allan_study;
pub mod compare;
pub mod predict;
pub mod verify;
