//! Writing and reading results: atomic files ([`atomic`]), the one door of every input file
//! ([`input`]), the firmware's C header ([`c_header`]), CSV tables ([`csv`]), streamed
//! traces ([`trace`]), traces and index tables read back by their headers ([`read`]), SVG
//! figures ([`figure`]) and Bode diagrams ([`bode`]), the animated page of a run ([`view`]), the memory available ([`memory`]), SHA-256 digests ([`digest`]), Markdown reports built from structured tables ([`report`]), and a
//! sampled law's constants for firmware ([`export`]).

pub mod atomic;
pub mod bode;
pub mod c_header;
pub mod csv;
pub mod digest;
pub mod export;
pub mod figure;
pub mod input;
pub mod memory;
pub mod read;
pub mod report;
pub mod trace;
pub mod view;
