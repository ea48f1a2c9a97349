//! Reports: pure functions from result types to Markdown, JSON, CSV and SVG.
//! Nothing here computes; it only presents what the numerical layers returned.

pub mod analysis;
pub mod bench;
pub mod direct;
pub mod figures;
pub mod indirect;
pub mod reference_check;
pub mod structure;
pub mod structure_summary;
pub mod svg;

/// Text for a Markdown table cell: `|` would end the cell, so it is escaped.
pub fn markdown_cell(text: &str) -> String {
    text.replace('|', "\\|")
}
