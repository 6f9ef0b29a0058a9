//! Writing and reading results: atomic files and CSV ([`csv`]), traces and index tables read
//! back by their headers ([`read`]), SVG figures ([`figure`]) and Markdown reports built from
//! structured tables ([`report`]).

pub mod csv;
pub mod figure;
pub mod read;
pub mod report;
