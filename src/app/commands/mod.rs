//! One file per command.

pub mod compare;
pub mod plot;
pub mod predict;
pub mod report;
pub mod run;
