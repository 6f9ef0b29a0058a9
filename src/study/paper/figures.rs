//! The paper's Fig. 5–9: which scenario and controllers each shows, over which time, and the
//! file it is drawn to.

use std::collections::BTreeMap;

use crate::error::Result;
use crate::io::figure::{Figure, estimation_figure, outputs_figure, torques_figure};
use crate::io::read::Trace;
use crate::study::paper::configs::PaperScenario;

/// One of the paper's figures.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum PaperFigure {
    /// Fig. 5: the estimation errors of x2, x4, x6 in regulation (ISMC).
    Fig5,
    /// Fig. 6(a): the outputs in regulation (ISMC).
    Fig6a,
    /// Fig. 6(b): the wheel torques in regulation (ISMC).
    Fig6b,
    /// Fig. 7: the outputs under the continuous disturbance.
    Fig7,
    /// Fig. 8: the outputs under the constant disturbance.
    Fig8,
    /// Fig. 9: the outputs under parameter variation.
    Fig9,
}

impl PaperFigure {
    /// All six, in the paper's order.
    pub const ALL: [PaperFigure; 6] = [
        PaperFigure::Fig5,
        PaperFigure::Fig6a,
        PaperFigure::Fig6b,
        PaperFigure::Fig7,
        PaperFigure::Fig8,
        PaperFigure::Fig9,
    ];

    /// The figures of one scenario.
    pub fn of(scenario: PaperScenario) -> impl Iterator<Item = PaperFigure> {
        Self::ALL
            .into_iter()
            .filter(move |f| f.scenario() == scenario)
    }

    /// The scenario it shows.
    #[must_use]
    pub fn scenario(self) -> PaperScenario {
        match self {
            PaperFigure::Fig5 | PaperFigure::Fig6a | PaperFigure::Fig6b => {
                PaperScenario::Regulation
            }
            PaperFigure::Fig7 => PaperScenario::Continuous,
            PaperFigure::Fig8 => PaperScenario::Constant,
            PaperFigure::Fig9 => PaperScenario::Parameter,
        }
    }

    /// The SVG file's name.
    #[must_use]
    pub fn file(self) -> &'static str {
        match self {
            PaperFigure::Fig5 => "fig5_estimation_errors.svg",
            PaperFigure::Fig6a => "fig6a_regulation_outputs.svg",
            PaperFigure::Fig6b => "fig6b_regulation_torques.svg",
            PaperFigure::Fig7 => "fig7_continuous.svg",
            PaperFigure::Fig8 => "fig8_constant.svg",
            PaperFigure::Fig9 => "fig9_parameter.svg",
        }
    }

    /// The controllers it shows (trace names).
    #[must_use]
    pub fn controllers(self) -> &'static [&'static str] {
        match self {
            PaperFigure::Fig5 | PaperFigure::Fig6a | PaperFigure::Fig6b => &["ismc"],
            _ => &["ismc", "state_feedback"],
        }
    }

    /// The figure drawn from a scenario's traces (by controller name); `None` when none of
    /// its controllers is among them.
    ///
    /// # Errors
    /// When a trace lacks a column.
    pub fn draw(self, traces: &BTreeMap<String, Trace>) -> Result<Option<Figure>> {
        let shown: BTreeMap<String, Trace> = traces
            .iter()
            .filter(|(k, _)| self.controllers().contains(&k.as_str()))
            .map(|(k, v)| (k.clone(), v.clone()))
            .collect();
        if shown.is_empty() {
            return Ok(None);
        }
        let t_end = shown
            .values()
            .filter_map(|t| t.columns.get("t").and_then(|c| c.last().copied()))
            .fold(0.0, f64::max)
            .max(1e-9);
        let fig = match self {
            PaperFigure::Fig5 => estimation_figure(
                "Fig. 5: estimation errors of x2, x4, x6 (regulation, ISMC)",
                &shown,
                (0.0, 5.0),
            )?,
            PaperFigure::Fig6a => {
                outputs_figure("Fig. 6(a): regulation, outputs (ISMC)", &shown, (0.0, 10.0))?
            }
            PaperFigure::Fig6b => torques_figure(
                "Fig. 6(b): regulation, wheel torques (ISMC)",
                &shown,
                (0.0, 10.0),
            )?,
            PaperFigure::Fig7 => outputs_figure(
                "Fig. 7: continuous disturbance d_L = 0.3 sin t, d_R = 0.3 cos t",
                &shown,
                (0.0, t_end),
            )?,
            PaperFigure::Fig8 => outputs_figure(
                "Fig. 8: constant disturbance d_L = 0.3 N·m, 10 s ≤ t < 30 s",
                &shown,
                (0.0, t_end),
            )?,
            PaperFigure::Fig9 => {
                outputs_figure("Fig. 9: parameter variation", &shown, (0.0, t_end))?
                    .zoomed((0.0, 5.0))
            }
        };
        Ok(Some(fig))
    }
}
