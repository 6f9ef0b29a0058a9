//! The paper's four scenarios, its Tables 2–4 and its claims, beside ours.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use serde::Serialize;

use crate::batch::{OutputOptions, RunResult, find, run_all, run_all_with_progress};
use crate::error::{Error, Result};
use crate::ismc::ControllerKind;
use crate::model::{OUTPUT_NAMES, X1, X5};
use crate::output::{write_csv, write_text};
use crate::scenario::Scenario;

/// The names of the paper's four scenarios, in order.
pub const SCENARIO_NAMES: [&str; 4] = ["regulation", "continuous", "constant", "parameter"];

/// The shipped scenario files (`configs/*.toml`), embedded in the binary.
pub const EMBEDDED_DECOUPLED: [(&str, &str); 4] = [
    ("regulation", include_str!("../configs/regulation.toml")),
    ("continuous", include_str!("../configs/continuous.toml")),
    ("constant", include_str!("../configs/constant.toml")),
    ("parameter", include_str!("../configs/parameter.toml")),
];

/// The same four scenarios with the paper's own gain K_paper recovered from its published
/// numbers (REPRODUCTION.md §2b; `configs/recovered/*.toml`), embedded in the binary.
pub const EMBEDDED_RECOVERED: [(&str, &str); 4] = [
    (
        "regulation",
        include_str!("../configs/recovered/regulation.toml"),
    ),
    (
        "continuous",
        include_str!("../configs/recovered/continuous.toml"),
    ),
    (
        "constant",
        include_str!("../configs/recovered/constant.toml"),
    ),
    (
        "parameter",
        include_str!("../configs/recovered/parameter.toml"),
    ),
];

/// The two gains the embedded paper scenarios come with.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PaperDesign {
    /// The decoupled K derived from the paper's poles (REPRODUCTION.md §2), the default.
    Decoupled,
    /// K_paper, recovered from the paper's published numbers (REPRODUCTION.md §2b).
    Recovered,
}

impl PaperDesign {
    /// The four embedded scenarios with this design.
    ///
    /// # Errors
    /// [`Error::Scenario`] (a bug in a shipped file, caught by the tests).
    pub fn scenarios(self) -> Result<Vec<Scenario>> {
        embedded(match self {
            PaperDesign::Decoupled => &EMBEDDED_DECOUPLED,
            PaperDesign::Recovered => &EMBEDDED_RECOVERED,
        })
    }

    /// A heading for reports.
    #[must_use]
    pub fn label(self) -> &'static str {
        match self {
            PaperDesign::Decoupled => {
                "decoupled K from the paper's poles (REPRODUCTION.md §2), embedded configs"
            }
            PaperDesign::Recovered => {
                "K_paper recovered from the paper's numbers (REPRODUCTION.md §2b), embedded configs"
            }
        }
    }
}

/// Parses a set of embedded scenario texts.
///
/// # Errors
/// [`Error::Scenario`] (a bug in a shipped file, caught by the tests).
pub fn embedded(set: &[(&str, &str)]) -> Result<Vec<Scenario>> {
    set.iter()
        .map(|(name, text)| Scenario::from_toml(text, Path::new(&format!("<embedded:{name}>"))))
        .collect()
}

/// Loads the four paper scenarios from `dir/<name>.toml`.
///
/// # Errors
/// As [`Scenario::load`], and [`Error::Scenario`] when a file's `name` is not its stem.
pub fn load_dir(dir: &Path) -> Result<Vec<Scenario>> {
    SCENARIO_NAMES
        .iter()
        .map(|name| {
            let path = dir.join(format!("{name}.toml"));
            let s = Scenario::load(&path)?;
            if s.name != *name {
                return Err(Error::Scenario {
                    path,
                    message: format!(
                        "name = {:?}: the paper's tables need it to be {name:?}",
                        s.name
                    ),
                });
            }
            Ok(s)
        })
        .collect()
}

/// ITSE or ITAE.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum IndexKind {
    /// ∫ t·e² dt.
    Itse,
    /// ∫ t·|e| dt.
    Itae,
}

impl IndexKind {
    /// `itse` / `itae`.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            IndexKind::Itse => "itse",
            IndexKind::Itae => "itae",
        }
    }
}

/// One printed cell of Tables 2–4.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PaperCell {
    /// 2, 3 or 4.
    pub table: u8,
    /// `continuous`, `constant` or `parameter`.
    pub scenario: &'static str,
    /// ITSE or ITAE.
    pub index: IndexKind,
    /// ISMC or the "LQR" (state feedback) baseline.
    pub controller: ControllerKind,
    /// 0, 1, 2 for x1, x3, x5.
    pub output: usize,
    /// The printed value.
    pub paper: f64,
}

/// Tables 2–4 as printed (REPRODUCTION.md §8).
#[must_use]
pub fn paper_cells() -> Vec<PaperCell> {
    use ControllerKind::{Ismc, StateFeedback};
    use IndexKind::{Itae, Itse};
    let rows: [(u8, &str, IndexKind, ControllerKind, [f64; 3]); 12] = [
        (2, "continuous", Itse, Ismc, [0.060, 0.005, 0.018]),
        (2, "continuous", Itse, StateFeedback, [0.225, 0.017, 0.700]),
        (2, "continuous", Itae, Ismc, [1.300, 0.350, 1.240]),
        (2, "continuous", Itae, StateFeedback, [13.00, 3.400, 27.00]),
        (3, "constant", Itse, Ismc, [0.060, 0.005, 0.018]),
        (3, "constant", Itse, StateFeedback, [0.130, 0.006, 0.050]),
        (3, "constant", Itae, Ismc, [0.900, 0.150, 0.280]),
        (3, "constant", Itae, StateFeedback, [6.200, 0.310, 4.000]),
        (4, "parameter", Itse, Ismc, [0.055, 0.021, 0.019]),
        (4, "parameter", Itse, StateFeedback, [0.640, 1.100, 1.100]),
        (4, "parameter", Itae, Ismc, [0.480, 0.250, 0.240]),
        (4, "parameter", Itae, StateFeedback, [10.00, 13.00, 14.00]),
    ];
    rows.iter()
        .flat_map(|&(table, scenario, index, controller, values)| {
            values
                .into_iter()
                .enumerate()
                .map(move |(output, paper)| PaperCell {
                    table,
                    scenario,
                    index,
                    controller,
                    output,
                    paper,
                })
        })
        .collect()
}

/// A paper cell beside our value.
#[derive(Debug, Clone, PartialEq)]
pub struct Comparison {
    /// The printed cell.
    pub cell: PaperCell,
    /// Our value; `None` when our run fell or diverged.
    pub ours: Option<f64>,
    /// ours / paper.
    pub ratio: Option<f64>,
    /// How our run ended.
    pub outcome: crate::simulate::Outcome,
}

/// A claim of the paper's text, with our figure and whether it holds.
#[derive(Debug, Clone, PartialEq)]
pub struct Claim {
    /// What the paper says.
    pub text: String,
    /// Our figure.
    pub ours: String,
    /// Whether our run bears the claim out.
    pub held: bool,
}

/// Table 4 taken just inside the stability edge of the state-feedback loop (REPRODUCTION.md
/// §7): the scale found by bisection, and both controllers run there.
#[derive(Debug, Clone)]
pub struct EdgeTable {
    /// The bisection's result.
    pub limit: crate::sweep::Limit,
    /// The `variation.scale` used: the largest value found to hold.
    pub scale: f64,
    /// Table 4's cells beside ours at that scale.
    pub comparisons: Vec<Comparison>,
    /// The runs (ISMC, state feedback).
    pub runs: Vec<RunResult>,
}

/// The tolerance of the edge search on `variation.scale`.
pub const EDGE_TOLERANCE: f64 = 0.002;

/// Everything `twip paper` reports.
#[derive(Debug, Clone)]
pub struct PaperReport {
    /// Every cell of Tables 2–4 beside ours.
    pub comparisons: Vec<Comparison>,
    /// Table 4 at the state-feedback loop's edge, when the literal run is past it.
    pub edge: Option<EdgeTable>,
    /// The claims of the text.
    pub claims: Vec<Claim>,
    /// The runs behind them.
    pub runs: Vec<RunResult>,
    /// Which design the scenarios use (a label for the headings).
    pub design_label: String,
}

/// The time just before the constant disturbance is removed, where the steady-state errors are
/// read \[s\].
pub const STEADY_PROBE: f64 = 30.0;

/// The "LQR" steady-state errors under the constant disturbance the paper reports (x1, x5).
pub const PAPER_STEADY_ERRORS: [f64; 2] = [0.02, 0.01];

fn value(run: &RunResult, index: IndexKind, output: usize) -> Option<f64> {
    if !run.summary.outcome.completed() {
        return None;
    }
    let e = &run.summary.outputs[output];
    Some(match index {
        IndexKind::Itse => e.itse,
        IndexKind::Itae => e.itae,
    })
}

fn max_settling(errors: &[crate::indices::ErrorIndices; 3]) -> Option<f64> {
    errors
        .iter()
        .map(|e| e.settling_time)
        .try_fold(0.0f64, |m, s| s.map(|s| m.max(s)))
}

fn fmt_small(v: f64) -> String {
    if v != 0.0 && v.abs() < 1e-3 {
        format!("{v:.1e}")
    } else {
        format!("{v:.4}")
    }
}

fn fmt_time(t: Option<f64>) -> String {
    t.map_or("not settled".into(), |t| format!("{t:.2} s"))
}

/// Runs the four paper scenarios (named as [`SCENARIO_NAMES`]) with ISMC and state feedback and
/// compares with the paper. Writes traces and indices under `out.dir` when set.
///
/// # Errors
/// [`Error::InvalidInput`] when a scenario is missing or lacks a controller; output errors.
pub fn run_paper(
    scenarios: &[Scenario],
    out: &OutputOptions,
    design_label: &str,
) -> Result<PaperReport> {
    run_paper_with_progress(scenarios, out, design_label, &|_, _, _| {})
}

/// [`run_paper`] with a progress callback (see [`run_all_with_progress`]).
///
/// # Errors
/// As [`run_paper`].
pub fn run_paper_with_progress(
    scenarios: &[Scenario],
    out: &OutputOptions,
    design_label: &str,
    progress: &(dyn Fn(usize, usize, &RunResult) + Sync),
) -> Result<PaperReport> {
    for name in SCENARIO_NAMES {
        let s = scenarios.iter().find(|s| s.name == name).ok_or_else(|| {
            Error::input(
                "scenarios",
                format!("the paper scenario `{name}` is missing"),
            )
        })?;
        for kind in [ControllerKind::Ismc, ControllerKind::StateFeedback] {
            if !s.controllers.contains(&kind) {
                return Err(Error::Scenario {
                    path: s.origin.clone(),
                    message: format!("controllers: the paper's tables need `{}`", kind.name()),
                });
            }
        }
    }
    let parameter = scenarios
        .iter()
        .find(|s| s.name == "parameter")
        .ok_or_else(|| Error::input("scenarios", "the paper scenario `parameter` is missing"))?;
    let (runs, edge) = rayon::join(
        || run_all_with_progress(scenarios, out, &[STEADY_PROBE], progress),
        || edge_table(parameter),
    );
    let (runs, edge) = (runs?, edge?);
    let get = |scenario: &str, kind| {
        find(&runs, scenario, kind)
            .ok_or_else(|| Error::input("scenarios", format!("{scenario} was not run")))
    };
    let mut comparisons = Vec::new();
    for cell in paper_cells() {
        let run = get(cell.scenario, cell.controller)?;
        let ours = value(run, cell.index, cell.output);
        comparisons.push(Comparison {
            cell,
            ours,
            ratio: ours.map(|v| v / cell.paper),
            outcome: run.summary.outcome,
        });
    }

    let mut claims = Vec::new();
    let reg = get("regulation", ControllerKind::Ismc)?;
    let est = max_settling(&reg.summary.estimation);
    claims.push(Claim {
        text: "regulation: the observer's estimation errors of x2, x4, x6 reach zero in < 2 s (Fig. 5)".into(),
        ours: format!("settled (2 % band) by {}", fmt_time(est)),
        held: est.is_some_and(|t| t < 2.0),
    });
    let out_settle = max_settling(&reg.summary.outputs);
    claims.push(Claim {
        text: "regulation: the outputs x1, x3, x5 settle within 5 s (Fig. 6a)".into(),
        ours: format!(
            "slowest output settled (2 % band) by {}",
            fmt_time(out_settle)
        ),
        held: out_settle.is_some_and(|t| t <= 5.0),
    });
    let steady = |kind| -> Result<Option<[f64; 2]>> {
        let run = get("constant", kind)?;
        Ok(run.probes[0]
            .filter(|_| run.summary.outcome.completed())
            .map(|s| [s.x[X1].abs(), s.x[X5].abs()]))
    };
    let ismc_ss = steady(ControllerKind::Ismc)?;
    let sf_ss = steady(ControllerKind::StateFeedback)?;
    let fmt_ss = |v: Option<[f64; 2]>| {
        v.map_or("run fell".into(), |[a, b]| {
            format!("x1 = {}, x5 = {} (absolute)", fmt_small(a), fmt_small(b))
        })
    };
    claims.push(Claim {
        text: "constant disturbance: ISMC has zero steady-state error (Fig. 8)".into(),
        ours: format!("at t = {STEADY_PROBE} s: {}", fmt_ss(ismc_ss)),
        held: ismc_ss.is_some_and(|[a, b]| a < 1e-3 && b < 1e-3),
    });
    claims.push(Claim {
        text: "constant disturbance: \"LQR\" keeps steady-state errors 0.02 (x1) and 0.01 (x5)"
            .into(),
        ours: format!("at t = {STEADY_PROBE} s: {}", fmt_ss(sf_ss)),
        held: sf_ss.is_some_and(|v| {
            v.iter()
                .zip(PAPER_STEADY_ERRORS)
                .all(|(o, p)| (0.5..=2.0).contains(&(o / p)))
        }),
    });
    let pi = get("parameter", ControllerKind::Ismc)?;
    let ps = get("parameter", ControllerKind::StateFeedback)?;
    let ti = max_settling(&pi.summary.outputs).filter(|_| pi.summary.outcome.completed());
    let ts = max_settling(&ps.summary.outputs).filter(|_| ps.summary.outcome.completed());
    let (ours, held) = match (&pi.summary.outcome, &ps.summary.outcome, ti, ts) {
        (oi, os, _, _) if !oi.completed() || !os.completed() => {
            let describe = |o: &crate::simulate::Outcome, t: Option<f64>| {
                if o.completed() {
                    format!("settled by {}", fmt_time(t))
                } else {
                    o.to_string()
                }
            };
            (
                format!("ISMC {}; \"LQR\" {}", describe(oi, ti), describe(os, ts)),
                false,
            )
        }
        (_, _, Some(a), Some(b)) => (
            format!(
                "ISMC settled by {a:.2} s, \"LQR\" by {b:.2} s: ×{:.1}",
                b / a
            ),
            b / a >= 5.0,
        ),
        _ => (
            format!(
                "ISMC settled by {}, \"LQR\" by {}",
                fmt_time(ti),
                fmt_time(ts)
            ),
            false,
        ),
    };
    claims.push(Claim {
        text: "parameter variation: ISMC settles five times faster than \"LQR\", which oscillates until 30 s (Fig. 9)".into(),
        ours,
        held,
    });
    if let Some(e) = &edge {
        let ti = max_settling(&e.runs[0].summary.outputs);
        let ts = max_settling(&e.runs[1].summary.outputs);
        let (ours, held) = match (ti, ts) {
            (Some(a), Some(b)) => (
                format!(
                    "at scale {:.3}: ISMC settled by {a:.2} s, \"LQR\" by {b:.2} s: ×{:.1}",
                    e.scale,
                    b / a
                ),
                b / a >= 5.0,
            ),
            _ => (
                format!(
                    "at scale {:.3}: ISMC by {}, \"LQR\" by {}",
                    e.scale,
                    fmt_time(ti),
                    fmt_time(ts)
                ),
                false,
            ),
        };
        claims.push(Claim {
            text: "parameter variation at the \"LQR\" loop's edge: ISMC settles five times faster"
                .into(),
            ours,
            held,
        });
    }
    Ok(PaperReport {
        comparisons,
        edge,
        claims,
        runs,
        design_label: design_label.to_string(),
    })
}

/// Bisects `variation.scale` of the parameter scenario between 1 and its own scale for the
/// edge of the state-feedback loop, and runs Table 4 there. `None` when the literal scale
/// already holds or the loop fails even without variation.
fn edge_table(parameter: &Scenario) -> Result<Option<EdgeTable>> {
    let literal = parameter
        .plant
        .variation()
        .factors
        .iter()
        .copied()
        .fold(1.0f64, f64::max);
    if literal <= 1.0 {
        return Ok(None);
    }
    // Plain bisection: the fewest runs, while the main runs keep the other cores busy.
    let limit = crate::sweep::find_limit_with(
        parameter,
        ControllerKind::StateFeedback,
        "variation.scale",
        (1.0, literal),
        EDGE_TOLERANCE,
        1,
    )?;
    let crate::sweep::LimitFinding::Edge { holds: scale, .. } = limit.finding else {
        return Ok(None);
    };
    let at_edge = crate::sweep::with_overrides(parameter, &[("variation.scale".into(), scale)])?;
    let runs = run_all(
        std::slice::from_ref(&at_edge),
        &OutputOptions {
            dir: None,
            every: 1,
        },
        &[],
    )?;
    let mut comparisons = Vec::new();
    for cell in paper_cells().into_iter().filter(|c| c.table == 4) {
        let run = find(&runs, "parameter", cell.controller)
            .ok_or_else(|| Error::input("scenarios", "parameter was not run at the edge"))?;
        let ours = value(run, cell.index, cell.output);
        comparisons.push(Comparison {
            cell,
            ours,
            ratio: ours.map(|v| v / cell.paper),
            outcome: run.summary.outcome,
        });
    }
    let runs = [ControllerKind::Ismc, ControllerKind::StateFeedback]
        .iter()
        .filter_map(|&k| find(&runs, "parameter", k).cloned())
        .collect();
    Ok(Some(EdgeTable {
        limit,
        scale,
        comparisons,
        runs,
    }))
}

/// One table of the paper beside ours, as Markdown.
fn render_table(s: &mut String, title: &str, cells: &[&Comparison]) {
    let _ = writeln!(s, "### {title}\n");
    let _ = writeln!(
        s,
        "| index | control | x1 paper | x1 ours | ratio | x3 paper | x3 ours | ratio | x5 paper | x5 ours | ratio |"
    );
    let _ = writeln!(s, "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|");
    for index in [IndexKind::Itse, IndexKind::Itae] {
        for kind in [ControllerKind::Ismc, ControllerKind::StateFeedback] {
            let _ = write!(
                s,
                "| {} | {} |",
                index.name().to_uppercase(),
                kind.paper_label()
            );
            for c in cells
                .iter()
                .filter(|c| c.cell.index == index && c.cell.controller == kind)
            {
                let (ours, ratio) = match (c.ours, c.ratio) {
                    (Some(v), Some(r)) => (format!("{v:.4}"), format!("{r:.2}")),
                    _ => ("fell".into(), "–".into()),
                };
                let _ = write!(s, " {:.3} | {ours} | {ratio} |", c.cell.paper);
            }
            s.push('\n');
        }
    }
    let falls: std::collections::BTreeSet<String> = cells
        .iter()
        .filter(|c| !c.outcome.completed())
        .map(|c| format!("{}: {}", c.cell.controller.paper_label(), c.outcome))
        .collect();
    if !falls.is_empty() {
        let _ = writeln!(
            s,
            "\nOur runs: {}.",
            falls.into_iter().collect::<Vec<_>>().join("; ")
        );
    }
    s.push('\n');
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
    /// Our value, or `fell` where our run fell or diverged.
    pub ours: String,
    /// ours / paper; empty where our run fell.
    pub ratio: String,
}

/// The CSV rows of a set of comparisons.
fn table_rows(comparisons: &[Comparison]) -> Vec<PaperTableRow> {
    comparisons
        .iter()
        .map(|c| PaperTableRow {
            table: c.cell.table,
            scenario: c.cell.scenario.to_string(),
            index: c.cell.index.name().to_string(),
            controller: c.cell.controller.name().to_string(),
            output: OUTPUT_NAMES[c.cell.output].to_string(),
            paper: c.cell.paper,
            ours: c.ours.map_or("fell".into(), |v| v.to_string()),
            ratio: c.ratio.map_or(String::new(), |r| r.to_string()),
        })
        .collect()
}

/// One row of `paper_table4_edge.csv`: a `paper_tables.csv` row with the scale used.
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
    /// Our value, or `fell`.
    pub ours: String,
    /// ours / paper.
    pub ratio: String,
}

impl PaperReport {
    /// The rows of `paper_tables.csv`.
    #[must_use]
    pub fn table_rows(&self) -> Vec<PaperTableRow> {
        table_rows(&self.comparisons)
    }

    /// The tables and claims as Markdown (also readable on a terminal).
    #[must_use]
    pub fn to_markdown(&self) -> String {
        let mut s = String::new();
        let titles = [
            (
                2,
                "Table 2: continuous disturbance, d_L = 0.3 sin t, d_R = 0.3 cos t",
            ),
            (
                3,
                "Table 3: constant disturbance, d_L = 0.3 N·m for 10 s ≤ t < 30 s",
            ),
            (
                4,
                "Table 4: parameter variation, plant at 1.45 × the design parameters",
            ),
        ];
        let _ = writeln!(s, "Design: {}\n", self.design_label);
        for (table, title) in titles {
            let cells: Vec<&Comparison> = self
                .comparisons
                .iter()
                .filter(|c| c.cell.table == table)
                .collect();
            render_table(&mut s, title, &cells);
        }
        if let Some(e) = &self.edge {
            let title = format!(
                "Table 4 at the \"LQR\" loop's edge: plant at {:.3} × the design parameters",
                e.scale
            );
            render_table(&mut s, &title, &e.comparisons.iter().collect::<Vec<_>>());
            let _ = writeln!(
                s,
                "Found by bisection on `variation.scale` ({} runs): {}.\n",
                e.limit.evaluations, e.limit
            );
        }
        let _ = writeln!(s, "### Claims of the text\n");
        let _ = writeln!(s, "| claim | ours | verdict |");
        let _ = writeln!(s, "|---|---|---|");
        for c in &self.claims {
            let _ = writeln!(
                s,
                "| {} | {} | {} |",
                c.text,
                c.ours,
                if c.held { "held" } else { "not held" }
            );
        }
        s
    }

    /// Writes `paper_tables.csv` and `paper_tables.md` into `dir`.
    ///
    /// # Errors
    /// [`Error::Io`] / [`Error::Csv`].
    pub fn write(&self, dir: &Path) -> Result<Vec<PathBuf>> {
        let csv = dir.join("paper_tables.csv");
        let md = dir.join("paper_tables.md");
        write_csv(&csv, &self.table_rows())?;
        let mut written = vec![csv.clone()];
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
}
