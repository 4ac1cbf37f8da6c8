//! One file per command.

pub mod allan;
pub mod compare;
pub mod plot;
pub mod report;
pub mod run;
