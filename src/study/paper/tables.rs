//! The paper's tables beside ours, as structured tables (for the terminal and `report.md`)
//! and as CSV rows (`paper_tables.csv`, `paper_table4_edge.csv`).

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

use serde::Serialize;

use crate::control::ismc::ControllerKind;
use crate::error::Result;
use crate::io::atomic::write_text;
use crate::io::csv::write_csv;
use crate::io::report::{Report, Section, Table};
use crate::plant::model::OUTPUT_NAMES;
use crate::study::paper::configs::PaperScenario;
use crate::study::paper::figures::PaperFigure;
use crate::study::paper::published::IndexKind;
use crate::study::paper::{Comparison, PaperReport};

/// The heading of each paper table.
fn table_title(scenario: PaperScenario) -> &'static str {
    match scenario {
        PaperScenario::Continuous => {
            "Table 2: continuous disturbance, d_L = 0.3 sin t, d_R = 0.3 cos t"
        }
        PaperScenario::Constant => {
            "Table 3: constant disturbance, d_L = 0.3 N·m for 10 s ≤ t < 30 s"
        }
        PaperScenario::Parameter => {
            "Table 4: parameter variation, plant at 1.45 × the design parameters"
        }
        PaperScenario::Regulation => "Regulation (Fig. 5–6)",
    }
}

/// One table of the paper beside ours, with a note on the runs that fell.
fn comparison_section(title: String, cells: &[&Comparison]) -> Section {
    let mut table = Table::new(
        &[
            "index", "control", "x1 paper", "x1 ours", "ratio", "x3 paper", "x3 ours", "ratio",
            "x5 paper", "x5 ours", "ratio",
        ],
        &[2, 3, 4, 5, 6, 7, 8, 9, 10],
    );
    for index in [IndexKind::Itse, IndexKind::Itae] {
        for kind in [ControllerKind::Ismc, ControllerKind::StateFeedback] {
            let mut row = vec![index.name().to_uppercase(), kind.paper_label().to_string()];
            for c in cells
                .iter()
                .filter(|c| c.cell.index == index && c.cell.controller == kind)
            {
                let (ours, ratio) = match (c.ours, c.ratio) {
                    (Some(v), Some(r)) => (format!("{v:.4}"), format!("{r:.2}")),
                    _ => (c.outcome.short_name().to_string(), "–".into()),
                };
                row.extend([format!("{:.3}", c.cell.paper), ours, ratio]);
            }
            table.rows.push(row);
        }
    }
    let falls: BTreeSet<String> = cells
        .iter()
        .filter(|c| !c.outcome.completed())
        .map(|c| format!("{}: {}", c.cell.controller.paper_label(), c.outcome))
        .collect();
    let mut notes = Vec::new();
    if !falls.is_empty() {
        notes.push(format!(
            "Our runs: {}.",
            falls.into_iter().collect::<Vec<_>>().join("; ")
        ));
    }
    Section {
        title,
        table: Some(table),
        notes,
        figures: Vec::new(),
        pages: Vec::new(),
    }
}

impl PaperReport {
    /// The tables and claims as a structured report, each paper figure under its table.
    #[must_use]
    pub fn report(&self) -> Report {
        let mut sections = Vec::new();
        for scenario in [
            PaperScenario::Continuous,
            PaperScenario::Constant,
            PaperScenario::Parameter,
        ] {
            let cells: Vec<&Comparison> = self
                .comparisons
                .iter()
                .filter(|c| c.cell.scenario == scenario)
                .collect();
            let mut sec = comparison_section(table_title(scenario).to_string(), &cells);
            sec.figures = PaperFigure::of(scenario)
                .map(|f| f.file().to_string())
                .collect();
            sections.push(sec);
        }
        if let Some(e) = &self.edge {
            let title = format!(
                "Table 4 at the \"LQR\" loop's edge: plant at {:.3} × the design parameters",
                e.scale
            );
            let mut sec = comparison_section(title, &e.comparisons.iter().collect::<Vec<_>>());
            sec.notes.push(format!(
                "Found by bisection on `variation.scale` ({} runs, then {} more inside the range \
                 to check that holding switches once): {}.",
                e.limit.evaluations - e.limit.checks.len(),
                e.limit.checks.len(),
                e.limit
            ));
            sections.push(sec);
        }
        sections.push(Section {
            title: table_title(PaperScenario::Regulation).to_string(),
            table: None,
            notes: Vec::new(),
            figures: PaperFigure::of(PaperScenario::Regulation)
                .map(|f| f.file().to_string())
                .collect(),
            pages: Vec::new(),
        });
        let mut claims = Table::new(&["claim", "ours", "verdict"], &[]);
        for c in &self.claims {
            claims.rows.push(vec![
                c.text.clone(),
                c.ours.clone(),
                if c.held { "held" } else { "not held" }.to_string(),
            ]);
        }
        sections.push(Section {
            title: "Claims of the text".into(),
            table: Some(claims),
            notes: Vec::new(),
            figures: Vec::new(),
            pages: Vec::new(),
        });
        sections.push(Section {
            title: "Each scenario's runs, animated (`twip view`)".into(),
            table: None,
            notes: Vec::new(),
            figures: Vec::new(),
            pages: PaperScenario::ALL
                .iter()
                .map(|s| format!("{}/{}", s.name(), crate::io::view::PAGE))
                .collect(),
        });
        Report {
            preamble: vec![format!("Design: {}", self.design_label)],
            sections,
        }
    }

    /// The tables and claims as Markdown (also readable on a terminal).
    #[must_use]
    pub fn to_markdown(&self) -> String {
        self.report().to_markdown()
    }

    /// The rows of `paper_tables.csv`.
    #[must_use]
    pub fn table_rows(&self) -> Vec<PaperTableRow> {
        table_rows(&self.comparisons)
    }

    /// Writes `paper_tables.csv`, `paper_table4_edge.csv` (when the edge was found) and
    /// `paper_tables.md` into `dir`.
    ///
    /// # Errors
    /// [`crate::Error::Io`] / [`crate::Error::Csv`].
    pub fn write(&self, dir: &Path) -> Result<Vec<PathBuf>> {
        let csv = dir.join("paper_tables.csv");
        let md = dir.join("paper_tables.md");
        write_csv(&csv, &self.table_rows())?;
        let mut written = vec![csv];
        if let Some(e) = &self.edge {
            let edge_csv = dir.join("paper_table4_edge.csv");
            let rows: Vec<EdgeRow> = table_rows(&e.comparisons)
                .into_iter()
                .map(|r| EdgeRow {
                    scale: e.scale,
                    table: r.table,
                    scenario: r.scenario,
                    index: r.index,
                    controller: r.controller,
                    output: r.output,
                    paper: r.paper,
                    ours: r.ours,
                    ratio: r.ratio,
                })
                .collect();
            write_csv(&edge_csv, &rows)?;
            written.push(edge_csv);
        }
        write_text(
            &md,
            &format!(
                "# twip: the paper's tables beside ours\n\n{}",
                self.to_markdown()
            ),
        )?;
        written.push(md);
        Ok(written)
    }

    /// Writes `report.md` into `dir`, the folder of a paper run with its figures (see
    /// [`crate::study::figures::plot_dir`]), and returns its path.
    ///
    /// # Errors
    /// [`crate::Error::Io`].
    pub fn write_report(&self, dir: &Path) -> Result<PathBuf> {
        self.report().write(dir, "twip: the paper reproduced")
    }
}

/// One row of `paper_tables.csv`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PaperTableRow {
    /// 2, 3 or 4.
    pub table: u8,
    /// `continuous`, `constant` or `parameter`.
    pub scenario: String,
    /// `itse` or `itae`.
    pub index: String,
    /// `ismc` or `state_feedback`.
    pub controller: String,
    /// `x1`, `x3` or `x5`.
    pub output: String,
    /// The printed value.
    pub paper: f64,
    /// Our value, or `fell` / `diverged` where our run did not complete.
    pub ours: String,
    /// ours / paper; empty where our run did not complete.
    pub ratio: String,
}

/// One row of `paper_table4_edge.csv`: the scale used, then the fields of a
/// `paper_tables.csv` row.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EdgeRow {
    /// The `variation.scale` of the run.
    pub scale: f64,
    /// 4.
    pub table: u8,
    /// `parameter`.
    pub scenario: String,
    /// `itse` or `itae`.
    pub index: String,
    /// `ismc` or `state_feedback`.
    pub controller: String,
    /// `x1`, `x3` or `x5`.
    pub output: String,
    /// The printed value.
    pub paper: f64,
    /// Our value, or `fell` / `diverged`.
    pub ours: String,
    /// ours / paper.
    pub ratio: String,
}

/// The CSV rows of a set of comparisons.
fn table_rows(comparisons: &[Comparison]) -> Vec<PaperTableRow> {
    comparisons
        .iter()
        .map(|c| PaperTableRow {
            table: c.cell.table,
            scenario: c.cell.scenario.name().to_string(),
            index: c.cell.index.name().to_string(),
            controller: c.cell.controller.name().to_string(),
            output: OUTPUT_NAMES[c.cell.output].to_string(),
            paper: c.cell.paper,
            ours: c
                .ours
                .map_or(c.outcome.short_name().to_string(), |v| v.to_string()),
            ratio: c.ratio.map_or(String::new(), |r| r.to_string()),
        })
        .collect()
}
