//! Markdown reports from structured tables: a [`Report`] is a list of [`Section`]s, each a
//! heading, an optional [`Table`], notes and figures. `twip paper` prints one to the terminal
//! and writes it, with its figures, as `report.md`.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use crate::error::Result;
use crate::io::atomic::write_text;

/// Column alignment.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Align {
    /// Text columns.
    Left,
    /// Number columns.
    Right,
}

/// A table: a header, the alignment of each column, rows of cells.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Table {
    /// Column headings.
    pub header: Vec<String>,
    /// Alignment per column (missing entries are left-aligned).
    pub align: Vec<Align>,
    /// The rows, each as many cells as the header.
    pub rows: Vec<Vec<String>>,
}

impl Table {
    /// A table with this header, every column left-aligned but those in `right`.
    #[must_use]
    pub fn new(header: &[&str], right: &[usize]) -> Self {
        Table {
            header: header.iter().map(|h| h.to_string()).collect(),
            align: (0..header.len())
                .map(|i| {
                    if right.contains(&i) {
                        Align::Right
                    } else {
                        Align::Left
                    }
                })
                .collect(),
            rows: Vec::new(),
        }
    }

    /// The table as a Markdown pipe table.
    #[must_use]
    pub fn to_markdown(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(s, "| {} |", self.header.join(" | "));
        let sep: Vec<&str> = (0..self.header.len())
            .map(|i| match self.align.get(i) {
                Some(Align::Right) => "---:",
                _ => "---",
            })
            .collect();
        let _ = writeln!(s, "|{}|", sep.join("|"));
        for row in &self.rows {
            let _ = writeln!(s, "| {} |", row.join(" | "));
        }
        s
    }
}

/// The figures and the pages of `sec` that `show` keeps.
fn shown<'a>(sec: &'a Section, show: &dyn Fn(&str) -> bool) -> (Vec<&'a String>, Vec<&'a String>) {
    let keep = |files: &'a [String]| files.iter().filter(|f| show(f)).collect();
    (keep(&sec.figures), keep(&sec.pages))
}

/// One section of a report.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Section {
    /// The heading (a level-3 heading in Markdown).
    pub title: String,
    /// The table, if the section has one.
    pub table: Option<Table>,
    /// Paragraphs after the table.
    pub notes: Vec<String>,
    /// Figure files (relative to the report) shown after the notes, where they exist.
    pub figures: Vec<String>,
    /// Pages (relative to the report) linked after the figures, where they exist.
    pub pages: Vec<String>,
}

/// A report: a preamble and sections.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Report {
    /// Paragraphs before the first section.
    pub preamble: Vec<String>,
    /// The sections, in order.
    pub sections: Vec<Section>,
}

impl Report {
    /// The report as Markdown, showing the figures for which `show(file)` is true.
    #[must_use]
    pub fn to_markdown_with(&self, show: &dyn Fn(&str) -> bool) -> String {
        let mut s = String::new();
        for p in &self.preamble {
            let _ = writeln!(s, "{p}\n");
        }
        let drawn = |sec: &Section| {
            let (figures, pages) = shown(sec, show);
            sec.table.is_some() || !sec.notes.is_empty() || !figures.is_empty() || !pages.is_empty()
        };
        // Sections are separated by a blank line; the last one drawn ends without one.
        let last = self.sections.iter().rposition(drawn).unwrap_or(0);
        for (i, sec) in self.sections.iter().enumerate() {
            if !drawn(sec) {
                continue;
            }
            let (figures, pages) = shown(sec, show);
            let _ = writeln!(s, "### {}\n", sec.title);
            if let Some(t) = &sec.table {
                s.push_str(&t.to_markdown());
            }
            for n in &sec.notes {
                let _ = writeln!(s, "\n{n}");
            }
            if i < last || !figures.is_empty() || !pages.is_empty() {
                s.push('\n');
            }
            for f in figures {
                let _ = writeln!(s, "![{f}]({f})\n");
            }
            for p in &pages {
                let _ = writeln!(s, "- [{p}]({p})");
            }
            if !pages.is_empty() && i < last {
                s.push('\n');
            }
        }
        s
    }

    /// The report as Markdown without figures (for the terminal).
    #[must_use]
    pub fn to_markdown(&self) -> String {
        self.to_markdown_with(&|_| false)
    }

    /// Writes `dir/report.md` headed `title`, with the figures and pages that exist in `dir`, and
    /// returns its path.
    ///
    /// # Errors
    /// [`crate::Error::Io`].
    pub fn write(&self, dir: &Path, title: &str) -> Result<PathBuf> {
        let body = self.to_markdown_with(&|f| dir.join(f).exists());
        let path = dir.join("report.md");
        write_text(&path, &format!("# {title}\n\n{body}"))?;
        Ok(path)
    }
}
