//! Why a search stopped: the `stop` field of what `twip tune` and `twip identify` return, in
//! the CLI's JSON and in Python's dict, beside the best point the search found. A search that
//! ran but did not reach its goal is a result with its reason, not an error, so the best
//! point is not lost (argmin's `TerminationReason`, python-control's `success`).

/// Why a search stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Stop {
    /// It met its own convergence test (identify: Levenberg–Marquardt's tolerances on the
    /// cost and the step; tune: the whole budget searched and the result judged).
    Converged,
    /// The evaluation budget ran out before the convergence test was met (identify's
    /// `max_evaluations`); the best point so far is the result.
    Budget,
    /// No point meets the hard goals (tune: no design upright in every sample, or none that
    /// meets every margin and torque goal); the best point found is reported and not written.
    Infeasible,
}

impl Stop {
    /// Every reason, in the order the docs list them.
    pub const ALL: [Stop; 3] = [Stop::Converged, Stop::Budget, Stop::Infeasible];

    /// Its name in JSON and Python: `converged`, `budget`, `infeasible`.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Stop::Converged => "converged",
            Stop::Budget => "budget",
            Stop::Infeasible => "infeasible",
        }
    }

    /// Whether the search reached its goal.
    #[must_use]
    pub fn success(self) -> bool {
        self == Stop::Converged
    }

    /// The worse of two stages' reasons (a search of several stages stops as its worst).
    #[must_use]
    pub fn and(self, other: Stop) -> Stop {
        if other == Stop::Converged {
            self
        } else {
            other
        }
    }
}

crate::names::closed_set!(Stop, "stop");

impl std::fmt::Display for Stop {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}
