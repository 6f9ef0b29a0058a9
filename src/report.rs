//! `report.md`: the paper's tables with each figure under its table, and the claims.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use crate::error::Result;
use crate::output::write_text;
use crate::paper::PaperReport;

/// Writes `dir/report.md` for a paper run whose figures are in `dir` (see
/// [`crate::plot::plot_dir`]), and returns its path.
///
/// # Errors
/// [`crate::Error::Io`].
pub fn write_report(dir: &Path, report: &PaperReport) -> Result<PathBuf> {
    let tables = report.to_markdown();
    // Split the tables at their headings and put each figure under its table.
    let figures: [(&str, &[&str]); 4] = [
        ("### Table 2", &["fig7_continuous.svg"]),
        ("### Table 3", &["fig8_constant.svg"]),
        ("### Table 4: ", &["fig9_parameter.svg"]),
        (
            "### Claims",
            &[
                "fig5_estimation_errors.svg",
                "fig6a_regulation_outputs.svg",
                "fig6b_regulation_torques.svg",
            ],
        ),
    ];
    let mut s = String::from("# twip: the paper reproduced\n\n");
    let mut rest = tables.as_str();
    for (heading, figs) in figures {
        match rest.find(heading) {
            Some(i) => {
                let (before, after) = rest.split_at(i);
                s.push_str(before);
                if heading == "### Claims" {
                    let _ = writeln!(s, "### Regulation (Fig. 5–6)\n");
                }
                for f in figs
                    .iter()
                    .filter(|f| heading == "### Claims" && dir.join(f).exists())
                {
                    let _ = writeln!(s, "![{f}]({f})\n");
                }
                rest = after;
                // Figures of a table go after the table: find the end of this section.
                if heading != "### Claims" {
                    let end = rest[heading.len()..]
                        .find("\n### ")
                        .map_or(rest.len(), |j| j + heading.len() + 1);
                    s.push_str(&rest[..end]);
                    for f in figs.iter().filter(|f| dir.join(f).exists()) {
                        let _ = writeln!(s, "![{f}]({f})\n");
                    }
                    rest = &rest[end..];
                }
            }
            None => continue,
        }
    }
    s.push_str(rest);
    let path = dir.join("report.md");
    write_text(&path, &s)?;
    Ok(path)
}
