//! The trade-off front of a search: the designs it met that no other design it met beats on
//! pitch ITSE, torque variation, the share of samples that fell and disk margin at once; its
//! CSV (`--front`), read back (`--from-front`), and its figure (`--front-plot`).
//!
//! A disk margin costs tens of milliseconds, so the search measures it only for the designs
//! that stay upright and meet the torque goals. The front is therefore taken in two steps:
//! the designs not dominated on the three simulated measures, together with every design
//! whose margins the search measured, have their margins measured; the front is the designs
//! among them not dominated on all four. A design left out was dominated on the simulated
//! three by one of them and its margin was never measured.

use super::design::apply;
use super::evaluate::{Judged, base_table, judge};
use super::{TuneSpec, held_out_seed};
use crate::study::scenario::Scenario;
use crate::study::scenario::written::{comment_path, comment_text, scenario_text};
use std::path::Path;

use plotters::prelude::*;

use crate::control::ismc::ControllerKind;
use crate::error::{Error, Result};
use crate::io::atomic::write_text;
use crate::sim::indices::output::{PITCH, POSITION, YAW};
use crate::study::tune::Evaluation;
use crate::study::tune::design::Family;

/// One design of the front, or a design marked beside it.
#[derive(Debug, Clone, PartialEq)]
pub struct Point {
    /// The design's values, in [`Family::columns`] order (empty for the untuned design).
    pub values: Vec<f64>,
    /// How it did in the training samples.
    pub eval: Evaluation,
    /// The nominal loop's disk margin and delay margin, the least over both wheels (`None`:
    /// the loop has none).
    pub margins: Option<(f64, f64)>,
    /// This is the design written to `--out`.
    pub written: bool,
}

impl Point {
    /// The share of the samples that fell.
    #[must_use]
    pub fn fell(&self) -> f64 {
        self.eval.fell_share()
    }

    /// The four measures, each to be made smaller (the disk margin negated; no margin: 0).
    fn measures(&self) -> [f64; 4] {
        [
            self.eval.itse[PITCH],
            self.eval.variation,
            self.fell(),
            -self.margins.map_or(0.0, |m| m.0),
        ]
    }
}

/// Whether `a` is no worse than `b` on every measure and better on one.
fn dominates<const N: usize>(a: &[f64; N], b: &[f64; N]) -> bool {
    a.iter().zip(b).all(|(x, y)| x <= y) && a.iter().zip(b).any(|(x, y)| x < y)
}

/// The indices of `points` no other point dominates, with one of each set of equal measures
/// (the first).
pub(crate) fn non_dominated<const N: usize>(measures: &[[f64; N]]) -> Vec<usize> {
    (0..measures.len())
        .filter(|&i| {
            let m = &measures[i];
            !measures
                .iter()
                .enumerate()
                .any(|(j, o)| dominates(o, m) || (j < i && o == m))
        })
        .collect()
}

/// Design values in lexicographic order (each by `total_cmp`): the order the front's rows and
/// the search's record are sorted in, whatever order the threads finished in.
pub(crate) fn by_values(a: &[f64], b: &[f64]) -> std::cmp::Ordering {
    a.iter()
        .zip(b)
        .fold(std::cmp::Ordering::Equal, |o, (x, y)| {
            o.then(x.total_cmp(y))
        })
}

/// The simulated three of the four measures.
pub(crate) fn simulated(e: &Evaluation) -> [f64; 3] {
    [e.itse[PITCH], e.variation, e.fell_share()]
}

/// A search's trade-off front.
#[derive(Debug, Clone, PartialEq)]
pub struct Front {
    /// The controller tuned.
    pub kind: ControllerKind,
    /// The non-dominated designs, by pitch ITSE; the written design among them (marked)
    /// even when another dominates it on these four measures (it may be the one that meets
    /// the delay margin or the goal above 10 Hz).
    pub rows: Vec<Point>,
    /// The untuned design, in the same samples.
    pub untuned: Point,
}

/// The front's measures, each its column's name and its cell for the row at index i: the one
/// list the CSV's header, its cells, [`Front::table`] and the reader go by (a new measure is
/// one entry). The controller's name, a text, is the CSV's second column.
type Measure = (&'static str, fn(usize, &Point) -> f64);

/// Every measure, in the CSV's order (after `row`, `controller` comes second).
const MEASURES: [Measure; 11] = [
    ("row", |i, _| (i + 1) as f64),
    ("written", |_, p| f64::from(u8::from(p.written))),
    ("pitch_itse", |_, p| p.eval.itse[PITCH]),
    ("position_itse", |_, p| p.eval.itse[POSITION]),
    ("yaw_itse", |_, p| p.eval.itse[YAW]),
    ("torque_variation", |_, p| p.eval.variation),
    ("hf_share", |_, p| p.eval.hf_share),
    ("fell_share", |_, p| p.fell()),
    ("disk_margin", |_, p| p.margins.map_or(f64::NAN, |m| m.0)),
    ("delay_margin", |_, p| p.margins.map_or(f64::NAN, |m| m.1)),
    ("cost", |_, p| p.eval.cost),
];

/// The CSV's columns before the design's values: the measures' names with `controller`
/// second.
#[must_use]
pub fn measure_columns() -> Vec<&'static str> {
    let mut names: Vec<&'static str> = MEASURES.iter().map(|(n, _)| *n).collect();
    names.insert(1, "controller");
    names
}

impl Front {
    /// Puts the points in order (pitch ITSE, then the values) — the front's rows.
    pub(crate) fn new(kind: ControllerKind, mut rows: Vec<Point>, untuned: Point) -> Self {
        rows.sort_by(|a, b| {
            a.eval.itse[PITCH]
                .total_cmp(&b.eval.itse[PITCH])
                .then_with(|| by_values(&a.values, &b.values))
        });
        Front {
            kind,
            rows,
            untuned,
        }
    }

    /// The four measures of every candidate `points`, their non-dominated set.
    pub(crate) fn select(points: &[Point]) -> Vec<usize> {
        let m: Vec<[f64; 4]> = points.iter().map(Point::measures).collect();
        non_dominated(&m)
    }

    /// The front's numeric columns, one entry per row: the measures (`MEASURES`),
    /// then the design's values ([`Family::columns`]); `row` counts from 1, `written` is 1 or
    /// 0, a margin the loop does not have is NaN (an infinite delay margin is infinite).
    #[must_use]
    pub fn table(&self) -> Vec<(&'static str, Vec<f64>)> {
        let nan = f64::NAN;
        let mut out: Vec<(&'static str, Vec<f64>)> = MEASURES
            .iter()
            .map(|(c, cell)| {
                let column = self.rows.iter().enumerate().map(|(i, p)| cell(i, p));
                (*c, column.collect())
            })
            .collect();
        for (j, c) in Family::columns(self.kind).into_iter().enumerate() {
            let column = self
                .rows
                .iter()
                .map(|p| p.values.get(j).copied().unwrap_or(nan));
            out.push((c, column.collect()));
        }
        out
    }

    /// The front as CSV: [`measure_columns`], then the design's values, one row per design
    /// (the cells of [`Front::table`], the controller's name in the second column, a margin
    /// the loop does not have empty).
    #[must_use]
    pub fn to_csv(&self) -> String {
        let table = self.table();
        let mut names: Vec<&str> = table.iter().map(|(c, _)| *c).collect();
        names.insert(1, "controller");
        let mut out = names.join(",") + "\n";
        for i in 0..self.rows.len() {
            let mut cells: Vec<String> = table
                .iter()
                .map(|(_, col)| {
                    let v = col[i];
                    if v.is_nan() {
                        String::new()
                    } else {
                        format!("{v}")
                    }
                })
                .collect();
            cells.insert(1, self.kind.name().to_string());
            out.push_str(&cells.join(","));
            out.push('\n');
        }
        out
    }

    /// Writes [`Front::to_csv`] to `path` (atomically).
    ///
    /// # Errors
    /// As [`write_text`].
    pub fn write_csv(&self, path: &Path) -> Result<()> {
        write_text(path, &self.to_csv())
    }

    /// The front as an SVG: pitch ITSE (logarithmic) against torque variation, each design a
    /// dot whose size grows with its disk margin, filled when it stayed upright in every
    /// sample and hollow when it fell in some; the written design and the untuned one marked.
    ///
    /// # Errors
    /// [`Error::Figure`] when plotters fails to draw.
    pub fn render_svg(&self, title: &str) -> Result<String> {
        let err = |message: String| Error::Figure {
            title: title.to_string(),
            message,
        };
        let all: Vec<&Point> = self.rows.iter().chain([&self.untuned]).collect();
        let finite = |f: fn(&Point) -> f64| {
            all.iter()
                .map(|p| f(p))
                .filter(|v| v.is_finite() && *v > 0.0)
                .fold((f64::INFINITY, 0.0f64), |(lo, hi), v| {
                    (lo.min(v), hi.max(v))
                })
        };
        let (x_lo, x_hi) = finite(|p| p.eval.variation);
        let (y_lo, y_hi) = finite(|p| p.eval.itse[PITCH]);
        let (x_lo, x_hi) = if x_lo < x_hi {
            (0.0, x_hi * 1.08)
        } else {
            (0.0, 1.0)
        };
        let (y_lo, y_hi) = if y_lo < y_hi {
            (y_lo / 1.3, y_hi * 1.3)
        } else {
            (1e-3, 1.0)
        };
        let blue = RGBColor(0x00, 0x72, 0xB2);
        let orange = RGBColor(0xD5, 0x5E, 0x00);
        let (width, height) = (900u32, 600u32);
        let mut svg = String::new();
        {
            let root = SVGBackend::with_string(&mut svg, (width, height)).into_drawing_area();
            root.fill(&WHITE).map_err(|e| err(e.to_string()))?;
            let root = root
                .titled(title, ("sans-serif", 20))
                .map_err(|e| err(e.to_string()))?;
            let mut chart = ChartBuilder::on(&root)
                .margin(14)
                .x_label_area_size(45)
                .y_label_area_size(70)
                .build_cartesian_2d(x_lo..x_hi, (y_lo..y_hi).log_scale())
                .map_err(|e| err(e.to_string()))?;
            chart
                .configure_mesh()
                .x_desc("mean torque variation [N·m/s]")
                .y_desc("mean pitch ITSE")
                .draw()
                .map_err(|e| err(e.to_string()))?;
            let size =
                |p: &Point| 3 + (6.0 * p.margins.map_or(0.0, |m| m.0).clamp(0.0, 2.0)) as i32;
            let (upright, fell): (Vec<&Point>, Vec<&Point>) = self
                .rows
                .iter()
                .partition(|p| p.eval.upright == p.eval.samples);
            chart
                .draw_series(upright.iter().map(|p| {
                    Circle::new(
                        (p.eval.variation, p.eval.itse[PITCH]),
                        size(p),
                        blue.filled(),
                    )
                }))
                .map_err(|e| err(e.to_string()))?
                .label("upright in every sample (size: disk margin)")
                .legend(move |(x, y)| Circle::new((x + 10, y), 5, blue.filled()));
            chart
                .draw_series(fell.iter().map(|p| {
                    Circle::new(
                        (p.eval.variation, p.eval.itse[PITCH]),
                        size(p),
                        orange.stroke_width(2),
                    )
                }))
                .map_err(|e| err(e.to_string()))?
                .label("fell in some samples")
                .legend(move |(x, y)| Circle::new((x + 10, y), 5, orange.stroke_width(2)));
            let mut mark = |p: &Point, name: &str, color: RGBColor| {
                let at = (p.eval.variation, p.eval.itse[PITCH]);
                chart
                    .draw_series([EmptyElement::at(at)
                        + Cross::new((0, 0), 9, color.stroke_width(3))
                        + Text::new(
                            name.to_string(),
                            (10, -16),
                            ("sans-serif", 15).into_font().color(&color),
                        )])
                    .map(|_| ())
                    .map_err(|e| err(e.to_string()))
            };
            if let Some(w) = self.rows.iter().find(|p| p.written) {
                mark(w, "written", BLACK)?;
            }
            let name = if self.untuned.written {
                "untuned (written)"
            } else {
                "untuned"
            };
            mark(&self.untuned, name, RGBColor(0xCC, 0x00, 0x00))?;
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.9))
                .border_style(RGBColor(0x99, 0x99, 0x99))
                .position(SeriesLabelPosition::UpperRight)
                .draw()
                .map_err(|e| err(e.to_string()))?;
            root.present().map_err(|e| err(e.to_string()))?;
        }
        Ok(svg)
    }
}

/// A row read back from a front's CSV.
#[derive(Debug, Clone, PartialEq)]
pub struct FrontRow {
    /// The controller of the front.
    pub kind: ControllerKind,
    /// The design's values, in [`Family::columns`] order.
    pub values: Vec<f64>,
    /// The row's cells of [`measure_columns`] as written (for the comment block).
    pub measures: Vec<(String, String)>,
}

/// Reads row `row` (its `row` column) of the front CSV `path`.
///
/// # Errors
/// [`Error::Read`] when the file cannot be read; [`Error::InvalidInput`] naming `--from-front`
/// or `--row` for a file that is not a front (a column missing, a cell not a number, an
/// unknown controller) or a row it does not have.
pub fn read_row(path: &Path, row: usize) -> Result<FrontRow> {
    let bad = |m: String| Error::input("from_front", format!("{}: {m}", path.display()));
    let text = crate::io::input::read_text(path)?;
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(true)
        .from_reader(text.as_bytes());
    let header: Vec<String> = reader
        .headers()
        .map_err(|e| bad(format!("not a CSV: {e}")))?
        .iter()
        .map(str::to_string)
        .collect();
    let col = |name: &str| {
        header.iter().position(|h| h == name).ok_or_else(|| {
            bad(format!(
                "no `{name}` column: not a front file of `twip tune`"
            ))
        })
    };
    let (row_at, kind_at) = (col("row")?, col("controller")?);
    let mut rows = 0;
    for (line, record) in reader.records().enumerate() {
        let record = record.map_err(|e| bad(format!("line {}: {e}", line + 2)))?;
        rows += 1;
        let cell = |i: usize| record.get(i).unwrap_or("").trim();
        if cell(row_at).parse::<usize>().ok() != Some(row) {
            continue;
        }
        let kind = ControllerKind::from_name(cell(kind_at)).map_err(|_| {
            bad(format!(
                "line {}: unknown controller `{}`",
                line + 2,
                cell(kind_at)
            ))
        })?;
        let values = Family::columns(kind)
            .into_iter()
            .map(|c| {
                let at = col(c)?;
                cell(at)
                    .parse::<f64>()
                    .ok()
                    .filter(|v| v.is_finite())
                    .ok_or_else(|| {
                        bad(format!(
                            "line {}, column `{c}`: `{}` is not a number",
                            line + 2,
                            cell(at)
                        ))
                    })
            })
            .collect::<Result<Vec<f64>>>()?;
        let measures = measure_columns()
            .iter()
            .filter_map(|c| {
                header
                    .iter()
                    .position(|h| h == c)
                    .map(|i| ((*c).to_string(), cell(i).to_string()))
            })
            .collect();
        return Ok(FrontRow {
            kind,
            values,
            measures,
        });
    }
    Err(Error::input(
        "row",
        format!(
            "{row}: {} has no such row (its rows are 1 to {rows})",
            path.display()
        ),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_non_dominated_set_keeps_each_trade_off_once() {
        let m = [
            [1.0, 5.0],
            [2.0, 2.0],
            [3.0, 3.0], // dominated by [2, 2]
            [5.0, 1.0],
            [2.0, 2.0], // equal to an earlier one
            [1.0, 6.0], // dominated by [1, 5]
        ];
        assert_eq!(non_dominated(&m), vec![0, 1, 3]);
    }
}

/// A row of a front written as a scenario ([`from_front`]).
#[derive(Debug, Clone, PartialEq)]
pub struct FromFront {
    /// The scenario, as TOML (comment block first).
    pub text: String,
    /// The row's design in the held-out samples.
    pub held: Judged,
    /// The untuned design in the same samples.
    pub held_untuned: Judged,
}

/// The base scenario with the design of row `k` of the front `path` (read as `row`), judged
/// on `spec`'s held-out samples beside the untuned design, as [`super::tune`] judges its result.
///
/// # Errors
/// [`Error::InvalidInput`] naming `--controller` when `spec.controller` is not the front's;
/// [`Error::Scenario`] when the row's design cannot be built for the base scenario; as
/// [`judge`].
pub fn from_front(
    base: &Scenario,
    row: &FrontRow,
    path: &std::path::Path,
    k: usize,
    spec: &TuneSpec,
) -> Result<FromFront> {
    spec.validate()?;
    if row.kind != spec.controller {
        return Err(Error::input(
            "controller",
            format!(
                "`{}`, but the front {} is of `{}`",
                spec.controller.name(),
                path.display(),
                row.kind.name()
            ),
        ));
    }
    let table = base_table(base)?;
    let chosen = apply(&table, row.kind, &row.values);
    let text = toml::to_string(&chosen)
        .map_err(|e| Error::Numerical(format!("the scenario as TOML: {e}")))?;
    let scenario = Scenario::from_toml(&text, &base.origin).map_err(|e| {
        Error::input(
            format!("row {k} of {}", path.display()),
            format!(
                "its design does not make a valid scenario of {}: {e}",
                base.origin.display()
            ),
        )
    })?;
    let held = |s: &Scenario| {
        judge(
            s,
            row.kind,
            spec.held_out,
            spec.spread,
            held_out_seed(spec.seed),
        )
    };
    let judged = held(&scenario)?;
    let held_untuned = held(base)?;
    let measures: Vec<String> = row
        .measures
        .iter()
        .filter(|(c, _)| c != "row" && c != "controller")
        .map(|(c, v)| format!("{c} {}", comment_text(v)))
        .collect();
    let header = format!(
        "# Row {k} of the front {} (`twip tune --from-front`, twip {}), for `{}` from {}.\n\
         # in the search's samples: {}.\n\
         # held out: {} samples (× (1 ± {}), seed {}), nominal margins:\n\
         # {}\n\
         # {}\n\
         # The [design] below is the one design of this file: every controller listed runs it.\n\n",
        comment_path(path),
        env!("CARGO_PKG_VERSION"),
        row.kind.name(),
        comment_path(&base.origin),
        measures.join(", "),
        spec.held_out,
        spec.spread,
        held_out_seed(spec.seed),
        judged.line("row"),
        held_untuned.line("untuned"),
    );
    Ok(FromFront {
        text: scenario_text(&header, &chosen, &base.origin)?,
        held: judged,
        held_untuned,
    })
}
