//! Reports: pure functions from result types to Markdown, JSON, CSV and SVG.
//! Nothing here computes; it only presents what the numerical layers returned.

pub mod analysis;
pub mod direct;
pub mod indirect;
pub mod structure;
