//! The crate's one error type.
//!
//! Every fallible function in `twip` returns [`Result<T>`](Result). Errors carry the context a
//! user needs to fix the input: which parameter, which key of which file, at what time.

use std::path::PathBuf;

/// Everything that can go wrong in `twip`, with context.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// One or more physical parameters are NaN, infinite or non-physical.
    #[error("invalid parameters: {}", .problems.join("; "))]
    InvalidParameters {
        /// One message per bad field, naming the field and its value.
        problems: Vec<String>,
    },
    /// A study's spec ([`crate::study::tune::TuneSpec`], …) with fields that cannot be right:
    /// every problem at once, each naming the field (`spread`, `max_hf`), never a CLI flag.
    #[error("invalid {spec}: {}", .problems.iter().map(|(f, w)| format!("{f}: {w}")).collect::<Vec<_>>().join("; "))]
    Spec {
        /// Which spec (`tune spec`).
        spec: String,
        /// Each bad field's name and why its value was refused.
        problems: Vec<(String, String)>,
    },
    /// A study stopped early at a request ([`crate::study::interrupt`]); nothing was written.
    #[error("{0}: interrupted")]
    Interrupted(String),
    /// A value passed to a library function is out of its domain.
    #[error("invalid {what}: {why}")]
    InvalidInput {
        /// The argument or quantity concerned.
        what: String,
        /// Why it was refused.
        why: String,
    },
    /// Matrix shapes that do not fit together.
    #[error("shape mismatch: {0}")]
    Shape(String),
    /// A pole set that cannot be placed on the given system.
    #[error("pole placement failed: {0}")]
    Placement(String),
    /// A numerical routine did not succeed (singular matrix, no convergence).
    #[error("numerical failure: {0}")]
    Numerical(String),
    /// A scenario file that cannot be read or does not describe a valid scenario.
    #[error("{}: {message}", .path.display())]
    Scenario {
        /// The file (or `<embedded:NAME>` for a built-in scenario).
        path: PathBuf,
        /// What is wrong, naming the key path where there is one.
        message: String,
    },
    /// A key of a scenario file whose value cannot be right.
    #[error("{}: {key}: {why}", .path.display())]
    ScenarioKey {
        /// The file (or `<embedded:NAME>` for a built-in scenario).
        path: PathBuf,
        /// The key path, e.g. `simulation.dt` or `disturbance.left[0].amplitude`.
        key: String,
        /// Why the value was refused, with the value.
        why: String,
    },
    /// A number given on the command line for a scenario key (`--set`, `--perturb`,
    /// `--find-limit`, `--max-steps`) that the scenario refuses. It names the flag and the key,
    /// not a line of the file: the user never wrote the overridden text.
    #[error("{flag} {key} = {value:?}: {why} (in scenario {})", .path.display())]
    Override {
        /// The flag the value came from (`--set`, `--perturb`, …; `override` when the
        /// library was called directly).
        flag: String,
        /// The key path.
        key: String,
        /// The value that was refused.
        value: f64,
        /// Why.
        why: String,
        /// The scenario file.
        path: PathBuf,
    },
    /// A robot's log (`twip identify`) that cannot be right: a missing column, a cell that is
    /// not a number, time that does not increase, ticks off the period, too few ticks.
    #[error("{}: {}{why}", .path.display(), .line.map_or(String::new(), |n| format!("line {n}: ")))]
    Log {
        /// The log file (or `<columns>` for columns passed from Python).
        path: PathBuf,
        /// The line of the file (the header is line 1), where one line is at fault.
        line: Option<usize>,
        /// What is wrong, with the value.
        why: String,
    },
    /// A figure that could not be drawn.
    #[error("figure \"{title}\": drawing failed: {message}")]
    Figure {
        /// The figure's title.
        title: String,
        /// The drawing backend's message.
        message: String,
    },
    /// A value that could not be written as JSON.
    #[error("JSON output: {0}")]
    Json(#[from] serde_json::Error),
    /// An input file that cannot be read (missing, unreadable), naming it.
    #[error("{}: {source}", .path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// An input that is not there at all (a shard of a sweep that no folder holds).
    #[error("{what}")]
    MissingInput {
        /// What is missing, and where it was looked for.
        what: String,
    },
    /// An output file or folder that cannot be created, naming it.
    #[error("{}: cannot create: {source}", .path.display())]
    Create {
        /// The file or folder.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// An output path that twip refuses to write, before any work: the same file as an input,
    /// a folder where a file goes (or a file where a folder goes), a folder that does not exist.
    /// Nothing was written.
    #[error("{flag} {}: {why}", .path.display())]
    Output {
        /// The flag that named the path (`--out`, `--plot`, …).
        flag: String,
        /// The path as given.
        path: PathBuf,
        /// Why it is refused.
        why: String,
    },
    /// An I/O failure, naming the file.
    #[error("{}: {source}", .path.display())]
    Io {
        /// The file or folder concerned.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// A CSV writing failure, naming the file.
    #[error("{}: {source}", .path.display())]
    Csv {
        /// The file concerned.
        path: PathBuf,
        /// The underlying error.
        source: csv::Error,
    },
}

/// What kind of failure an [`Error`] is: what the CLI's exit status and the Python binding's
/// exception class are chosen by (each maps every kind, so a new error variant is placed once,
/// here).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ErrorKind {
    /// A scenario that is not valid: its parameters, keys, overrides, a design that cannot
    /// be placed.
    Scenario,
    /// A value passed in (a flag's, an argument's) out of its domain.
    Argument,
    /// A numerical computation that failed.
    Numerical,
    /// A robot's log, or another input file's content (a ragged CSV), that cannot be right.
    Log,
    /// An input that is not there.
    Missing,
    /// An input that is there but cannot be read.
    Unreadable,
    /// An output path refused before any work.
    Output,
    /// An output that cannot be created.
    Create,
    /// A failure while writing.
    Write,
    /// A failure inside twip (a figure that cannot be drawn, JSON output).
    Internal,
    /// A study stopped at a request ([`crate::study::interrupt`]).
    Interrupted,
}

impl Error {
    /// The kind of this error.
    #[must_use]
    pub fn kind(&self) -> ErrorKind {
        match self {
            Error::InvalidParameters { .. }
            | Error::Scenario { .. }
            | Error::ScenarioKey { .. }
            | Error::Override { .. }
            | Error::Placement(_) => ErrorKind::Scenario,
            Error::InvalidInput { .. } | Error::Spec { .. } => ErrorKind::Argument,
            Error::Shape(_) | Error::Numerical(_) => ErrorKind::Numerical,
            Error::Log { .. } => ErrorKind::Log,
            Error::Read { source, .. } if source.kind() == std::io::ErrorKind::NotFound => {
                ErrorKind::Missing
            }
            Error::MissingInput { .. } => ErrorKind::Missing,
            Error::Read { .. } => ErrorKind::Unreadable,
            Error::Output { .. } => ErrorKind::Output,
            Error::Create { .. } => ErrorKind::Create,
            // A CSV that does not parse (ragged rows, not UTF-8) is bad data, not a failed
            // write; only the CSV layer's own I/O failures are.
            Error::Csv { source, .. } if !source.is_io_error() => ErrorKind::Log,
            Error::Io { .. } | Error::Csv { .. } => ErrorKind::Write,
            Error::Figure { .. } | Error::Json(_) => ErrorKind::Internal,
            Error::Interrupted(_) => ErrorKind::Interrupted,
        }
    }
}

/// `text` with each field named in backticks (`` `max_steps` ``) named as `name_of` says; the
/// rest of the text, and backticked words that are not fields (lower-case letters and `_`),
/// as they are.
fn renamed_in_ticks(text: &str, name_of: &impl Fn(&str) -> String) -> String {
    let mut out = String::with_capacity(text.len());
    let mut parts = text.split('`');
    if let Some(first) = parts.next() {
        out.push_str(first);
    }
    // Odd parts lie between a pair of backticks (an unpaired last one is kept as written).
    let rest: Vec<&str> = parts.collect();
    for (i, part) in rest.iter().enumerate() {
        out.push('`');
        let inside = i % 2 == 0 && i + 1 < rest.len();
        let field = !part.is_empty() && part.chars().all(|c| c.is_ascii_lowercase() || c == '_');
        if inside && field {
            out.push_str(&name_of(part));
        } else {
            out.push_str(part);
        }
    }
    out
}

/// `Result` with the crate's [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;

impl Error {
    /// A [`Error::ScenarioKey`] whose file is filled in by [`Error::in_file`].
    pub(crate) fn key(key: impl Into<String>, why: impl Into<String>) -> Self {
        Error::ScenarioKey {
            path: PathBuf::new(),
            key: key.into(),
            why: why.into(),
        }
    }

    /// The error with its scenario file named (for the scenario variants).
    #[must_use]
    pub(crate) fn in_file(self, file: &std::path::Path) -> Self {
        match self {
            Error::ScenarioKey { key, why, .. } => Error::ScenarioKey {
                path: file.to_path_buf(),
                key,
                why,
            },
            Error::Scenario { message, .. } => Error::Scenario {
                path: file.to_path_buf(),
                message,
            },
            other => other,
        }
    }

    /// An [`Error::Override`] whose key `flag_of` knows, with that flag filled in; any other
    /// error as it is.
    #[must_use]
    pub fn with_flag(self, flag_of: impl Fn(&str) -> Option<String>) -> Self {
        match self {
            Error::Override {
                flag,
                key,
                value,
                why,
                path,
            } => Error::Override {
                flag: flag_of(&key).unwrap_or(flag),
                key,
                value,
                why,
                path,
            },
            other => other,
        }
    }

    /// The error with each field it names (a [`Error::Spec`]'s problems, an
    /// [`Error::InvalidInput`]'s `what` up to its first blank, an [`Error::Output`]'s and an
    /// [`Error::Override`]'s argument, and any field in backticks in an input's or an
    /// override's reason) named as `name_of` says: the CLI's flags, where the library names the field
    /// (`max_hf`, `out`); any other error as it is.
    #[must_use]
    pub fn with_field_names(self, name_of: impl Fn(&str) -> String) -> Self {
        match self {
            Error::Spec { spec, problems } => Error::Spec {
                spec,
                problems: problems
                    .into_iter()
                    .map(|(f, w)| (name_of(&f), w))
                    .collect(),
            },
            Error::InvalidInput { what, why } => {
                let what = match what.split_once(' ') {
                    Some((field, rest)) => format!("{} {rest}", name_of(field)),
                    None => name_of(&what),
                };
                let why = renamed_in_ticks(&why, &name_of);
                Error::InvalidInput { what, why }
            }
            Error::Output { flag, path, why } => Error::Output {
                flag: name_of(&flag),
                path,
                why,
            },
            Error::Override {
                flag,
                key,
                value,
                why,
                path,
            } => Error::Override {
                flag: name_of(&flag),
                key,
                value,
                why: renamed_in_ticks(&why, &name_of),
                path,
            },
            other => other,
        }
    }

    /// A spec's verdict: `Ok` when `problems` is empty, else [`Error::Spec`] of `spec` (`tune
    /// spec`) with every problem, each its field's name and why.
    ///
    /// # Errors
    /// [`Error::Spec`] when there is a problem.
    pub fn spec_verdict(spec: &str, problems: Vec<(String, String)>) -> Result<()> {
        if problems.is_empty() {
            Ok(())
        } else {
            Err(Error::Spec {
                spec: spec.to_string(),
                problems,
            })
        }
    }

    /// Shorthand for [`Error::Output`].
    #[must_use]
    pub fn output(flag: &str, path: &std::path::Path, why: impl Into<String>) -> Self {
        Error::Output {
            flag: flag.to_string(),
            path: path.to_path_buf(),
            why: why.into(),
        }
    }

    /// Shorthand for [`Error::InvalidInput`] (a flag's, an argument's or a quantity's name,
    /// and why its value was refused).
    #[must_use]
    pub fn input(what: impl Into<String>, why: impl Into<String>) -> Self {
        Error::InvalidInput {
            what: what.into(),
            why: why.into(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn field_names_become_the_callers_names_in_what_and_in_backticks_only() {
        let flag = |f: &str| match f {
            "max_steps" => "--max-steps".to_string(),
            "hold_out" => "--hold-out".to_string(),
            other => other.to_string(),
        };
        let e = Error::input(
            "hold_out",
            "max_steps stays; `max_steps` and `hold_out` change, `ismc` and `Max_steps` do \
             not, nor an unpaired `max_steps",
        )
        .with_field_names(flag);
        assert_eq!(
            e.to_string(),
            "invalid --hold-out: max_steps stays; `--max-steps` and `--hold-out` change, \
             `ismc` and `Max_steps` do not, nor an unpaired `max_steps"
        );
        let e = Error::input("set plant.l", "why").with_field_names(|f| format!("--{f}"));
        assert_eq!(e.to_string(), "invalid --set plant.l: why");
    }
}
