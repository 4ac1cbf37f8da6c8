//! Figures (plotters, SVG). Rendering only: callers hand in the numbers and write the bytes
//! atomically themselves.

pub mod allan;
pub mod font;
