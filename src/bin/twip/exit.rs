//! The exit statuses, in the sysexits tradition (README, "Exit status").

use twip::study::stop::Stop;
use twip::{Error, ErrorKind};

/// Every run completed or fell; everything was written.
pub const OK: u8 = 0;
/// A bad command line (clap's own status).
#[allow(dead_code)] // clap exits with it itself; listed here to document it
pub const USAGE: u8 = 2;
/// Everything was written, but at least one run diverged (a non-finite state).
pub const DIVERGED: u8 = 3;
/// A limit search found holding not monotone in the key (`--allow-non-monotone` accepts it).
pub const NON_MONOTONE: u8 = 4;
/// A search (`tune`, `identify`) ran out of its evaluation budget before it converged
/// (`stop: budget`): its best point is reported, and written where the verb writes one.
pub const BUDGET: u8 = 5;
/// A search found no point that meets the hard goals (`stop: infeasible`): its best point is
/// reported, and no tuned scenario is written.
pub const INFEASIBLE: u8 = 6;
/// EX_DATAERR: a scenario file or a flag's value that cannot be right.
pub const DATA: u8 = 65;
/// EX_NOINPUT: an input file that is missing or unreadable.
pub const NO_INPUT: u8 = 66;
/// EX_SOFTWARE: a failure inside twip (a figure that cannot be drawn, JSON output).
pub const SOFTWARE: u8 = 70;
/// EX_CANTCREAT: an output file or folder that cannot be created.
pub const CANT_CREATE: u8 = 73;
/// EX_IOERR: a failure while writing (a full disk, a broken rename).
pub const IO: u8 = 74;
/// Interrupted by SIGINT or SIGTERM (128 + SIGINT); temporary outputs removed.
pub const INTERRUPTED: u8 = 130;

/// The exit status of an error, by its kind.
pub fn status(e: &Error) -> u8 {
    match e.kind() {
        ErrorKind::Scenario | ErrorKind::Argument | ErrorKind::Numerical | ErrorKind::Log => DATA,
        ErrorKind::Missing | ErrorKind::Unreadable => NO_INPUT,
        ErrorKind::Output | ErrorKind::Create => CANT_CREATE,
        ErrorKind::Write => IO,
        ErrorKind::Internal => SOFTWARE,
        ErrorKind::Interrupted => INTERRUPTED,
    }
}

/// The exit status of a search that stopped for `stop`.
pub fn of_stop(stop: Stop) -> u8 {
    match stop {
        Stop::Converged => OK,
        Stop::Budget => BUDGET,
        Stop::Infeasible => INFEASIBLE,
    }
}
