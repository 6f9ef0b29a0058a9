//! How a run ended: completed, fell, or diverged.

use serde::Serialize;

/// How a run ended.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(tag = "outcome", rename_all = "snake_case")]
pub enum Outcome {
    /// The run reached its end time.
    Completed,
    /// The pendulum fell: |x3| ≥ π/2 at time t.
    Fell {
        /// The time of the first sample with |x3| ≥ π/2 \[s\].
        t: f64,
        /// The pitch x3 there \[rad\].
        pitch: f64,
    },
    /// The state stopped being finite between t − dt and t.
    NonFinite {
        /// The time of the first non-finite state \[s\].
        t: f64,
        /// The first loop state found non-finite: `x1`..`x6`, `s1`, `s2`, `q1`..`q3` (the
        /// observer's states); or, in a sampled run, `cmd_l` or `cmd_r`, a command the law
        /// computed as NaN or ∞ (a fault: the run ends at that tick, the command unsent).
        variable: &'static str,
    },
}

impl Outcome {
    /// Whether the run reached its end.
    #[must_use]
    pub fn completed(&self) -> bool {
        matches!(self, Outcome::Completed)
    }

    /// One word for tables: `completed`, `fell` or `diverged`.
    #[must_use]
    pub fn short_name(&self) -> &'static str {
        match self {
            Outcome::Completed => "completed",
            Outcome::Fell { .. } => "fell",
            Outcome::NonFinite { .. } => "diverged",
        }
    }
}

impl std::fmt::Display for Outcome {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Outcome::Completed => write!(f, "completed"),
            Outcome::Fell { t, pitch } => write!(f, "fell at t = {t:.3} s (pitch {pitch:.3} rad)"),
            Outcome::NonFinite { t, variable } => {
                write!(f, "diverged ({variable} not finite) at t = {t:.3} s")
            }
        }
    }
}
