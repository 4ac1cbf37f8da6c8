//! Analysis of finished runs.

pub mod allan;
pub mod compare;
pub mod verify;
