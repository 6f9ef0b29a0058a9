//! `--columns`: which of a log's columns holds what, in which unit.
//!
//! `NAME=COL[:UNIT][:ground],…`: NAME is `t`, `cmd_l`, `cmd_r`, `battery` or a reading
//! ([`READING_NAMES`]); COL a header's name or a 1-based column number; UNIT one of those
//! [`unit_of`] takes; `ground` marks a wheel's angle or speed measured against the floor. The
//! default is a `twip` trace's: `t=t, position=y1, pitch=y2, heading=y3, cmd_l=cmd_l,
//! cmd_r=cmd_r`.

use crate::error::{Error, Result};
use crate::study::identify::reading::{Quantity, READING_NAMES, Unit, unit_of};

/// Where a column is: by its header's name, or by its 1-based number.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Column {
    /// The header's name (a trace's `cmd_l[V]` answers to `cmd_l`).
    Name(String),
    /// The 1-based column number.
    Number(usize),
}

impl std::fmt::Display for Column {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Column::Name(n) => write!(f, "`{n}`"),
            Column::Number(n) => write!(f, "{n}"),
        }
    }
}

/// One entry of the mapping.
#[derive(Debug, Clone, PartialEq)]
pub struct Entry {
    /// What it holds: `t`, `cmd_l`, `cmd_r`, `battery` or a reading's name.
    pub what: String,
    /// Where.
    pub column: Column,
    /// In which unit.
    pub unit: Unit,
    /// The reading, for a reading's entry (`ground` and m/s applied).
    pub reading: Option<Quantity>,
}

/// A log's mapping of columns onto quantities.
#[derive(Debug, Clone, PartialEq)]
pub struct ColumnMap {
    /// The entries, in the order given.
    pub entries: Vec<Entry>,
    /// Encoder counts per wheel revolution (`--counts-per-rev`), for angles in counts.
    pub counts_per_rev: Option<f64>,
}

/// The error of the mapping.
fn bad(why: String) -> Error {
    Error::input("columns", why)
}

impl Default for ColumnMap {
    /// A `twip` trace's columns.
    fn default() -> Self {
        ColumnMap::parse(
            "t=t,position=y1,pitch=y2,heading=y3,cmd_l=cmd_l,cmd_r=cmd_r",
            None,
        )
        .unwrap_or(ColumnMap {
            entries: Vec::new(),
            counts_per_rev: None,
        })
    }
}

impl ColumnMap {
    /// The mapping of `text` (see the module docs).
    ///
    /// # Errors
    /// [`Error::InvalidInput`] (`--columns`): an entry that is not NAME=COL, an unknown
    /// quantity or unit, a quantity or a column named twice, no `t` or no command, no reading,
    /// a duty without a battery, counts without `counts_per_rev`.
    pub fn parse(text: &str, counts_per_rev: Option<f64>) -> Result<ColumnMap> {
        let mut entries: Vec<Entry> = Vec::new();
        for item in text.split(',').map(str::trim).filter(|s| !s.is_empty()) {
            let (what, rest) = item
                .split_once('=')
                .ok_or_else(|| bad(format!("`{item}` is not NAME=COLUMN[:UNIT]")))?;
            let what = what.trim();
            let mut parts = rest.split(':').map(str::trim);
            let col = parts.next().unwrap_or("");
            let mut unit_text = None;
            let mut ground = false;
            for p in parts {
                if p == "ground" {
                    ground = true;
                } else if unit_text.is_none() {
                    unit_text = Some(p);
                } else {
                    return Err(bad(format!("`{item}` has more than one unit")));
                }
            }
            let unit = unit_of(what, unit_text)?;
            let column = match col.parse::<usize>() {
                Ok(0) => return Err(bad(format!("`{item}`: columns count from 1"))),
                Ok(n) => Column::Number(n),
                Err(_) if col.is_empty() => {
                    return Err(bad(format!("`{item}` names no column")));
                }
                Err(_) => Column::Name(col.to_string()),
            };
            let reading = Quantity::of_name(what).map(|q| with_modifiers(q, unit, ground));
            if ground
                && !matches!(
                    reading,
                    Some(Quantity::WheelAngle { .. } | Quantity::WheelSpeed { .. })
                )
            {
                return Err(bad(format!(
                    "`{item}`: only a wheel's angle or speed is measured against the ground"
                )));
            }
            if unit == Unit::Counts && !counts_per_rev.is_some_and(|c| c.is_finite() && c > 0.0) {
                return Err(bad(format!(
                    "`{item}` is in counts: give `counts_per_rev` (the encoder's counts per \
                     wheel revolution, > 0)"
                )));
            }
            if entries.iter().any(|e| e.what == what) {
                return Err(bad(format!("{what} is mapped twice")));
            }
            if let Some(e) = entries.iter().find(|e| e.column == column) {
                return Err(bad(format!(
                    "column {column} is mapped twice: to {} and to {what}",
                    e.what
                )));
            }
            entries.push(Entry {
                what: what.to_string(),
                column,
                unit,
                reading,
            });
        }
        let has = |w: &str| entries.iter().any(|e| e.what == w);
        for need in ["t", "cmd_l", "cmd_r"] {
            if !has(need) {
                return Err(bad(format!(
                    "no `{need}`: a log needs t, cmd_l, cmd_r and at least one reading"
                )));
            }
        }
        if !entries.iter().any(|e| e.reading.is_some()) {
            return Err(bad(format!(
                "no reading: map at least one of {}",
                READING_NAMES.join(", ")
            )));
        }
        if entries.iter().any(|e| matches!(e.unit, Unit::Duty(_))) && !has("battery") {
            return Err(bad(
                "a command in duty needs the battery's voltage: map `battery=COL`".into(),
            ));
        }
        Ok(ColumnMap {
            entries,
            counts_per_rev,
        })
    }

    /// The entry for `what`.
    #[must_use]
    pub fn entry(&self, what: &str) -> Option<&Entry> {
        self.entries.iter().find(|e| e.what == what)
    }

    /// The readings, in the order mapped.
    #[must_use]
    pub fn readings(&self) -> Vec<Quantity> {
        self.entries.iter().filter_map(|e| e.reading).collect()
    }

    /// The mapping as text (for the report).
    #[must_use]
    pub fn text(&self) -> String {
        self.entries
            .iter()
            .map(|e| format!("{}={}", e.what, e.column))
            .collect::<Vec<_>>()
            .join(", ")
    }
}

/// `q` measured against the ground, or in m/s at the tyre.
fn with_modifiers(q: Quantity, unit: Unit, ground: bool) -> Quantity {
    match q {
        Quantity::WheelAngle { side, .. } => Quantity::WheelAngle { side, ground },
        Quantity::WheelSpeed { side, .. } => Quantity::WheelSpeed {
            side,
            ground,
            linear: unit == Unit::Linear,
        },
        other => other,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_foreign_mapping_parses_and_bad_ones_are_named() {
        let m = ColumnMap::parse(
            "t=1:ms, cmd_l=4, cmd_r=5, wheel_speed_l=6:m/s, wheel_speed_r=7:m/s:ground, pitch=11",
            None,
        )
        .expect("valid");
        assert_eq!(m.entry("t").map(|e| e.unit), Some(Unit::Scale(1e-3)));
        assert_eq!(
            m.readings()[1],
            Quantity::WheelSpeed {
                side: crate::study::identify::reading::Side::Right,
                ground: true,
                linear: true
            }
        );
        let cases = [
            ("t=1,cmd_l=2,cmd_r=3", "no reading"),
            ("t=1,cmd_l=2,cmd_r=3,pitch=2", "column 2 is mapped twice"),
            ("t=1,cmd_l=2:duty,cmd_r=3:duty,pitch=4", "battery"),
            ("t=1,cmd_l=2,pitch=4", "no `cmd_r`"),
            ("t=1,cmd_l=2,cmd_r=3,tilt=4", "`tilt` is not a quantity"),
            (
                "t=1,cmd_l=2,cmd_r=3,pitch=4:grad",
                "`grad` is not a unit of pitch",
            ),
            (
                "t=1,cmd_l=2,cmd_r=3,wheel_angle_l=4:counts",
                "counts_per_rev",
            ),
            ("t=0,cmd_l=2,cmd_r=3,pitch=4", "count from 1"),
            (
                "t=1,cmd_l=2,cmd_r=3,pitch=4,pitch=5",
                "pitch is mapped twice",
            ),
        ];
        for (text, needle) in cases {
            let e = ColumnMap::parse(text, None).unwrap_err().to_string();
            assert!(e.contains(needle), "{text}: {e}");
        }
        assert_eq!(ColumnMap::default().entries.len(), 6);
    }
}
