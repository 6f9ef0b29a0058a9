//! A request to stop the long studies early: sweeps (checked before each block of runs, so
//! within a block's time, well under a second), tunes (each candidate is a sweep) and fits
//! (checked before each filter pass). A study that sees the request returns
//! [`Error::Interrupted`]; nothing it would have written is written.
//!
//! The request is one flag for the process, as a Ctrl-C is: the Python binding sets it when
//! Python reports a `KeyboardInterrupt` during a study and clears it when the study has
//! stopped. The CLI does not use it: its signal handler removes the unfinished outputs and
//! exits.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use crate::error::{Error, Result};

static REQUESTED: AtomicBool = AtomicBool::new(false);

/// Asks every study running in this process to stop.
pub fn request() {
    REQUESTED.store(true, Ordering::Relaxed);
}

/// Withdraws the request (before a new study starts, after the interrupted one has stopped).
pub fn clear() {
    REQUESTED.store(false, Ordering::Relaxed);
}

/// Whether a stop has been requested.
#[must_use]
pub fn requested() -> bool {
    REQUESTED.load(Ordering::Relaxed)
}

/// `Ok` unless a stop has been requested.
///
/// # Errors
/// [`Error::Interrupted`] naming `what` was stopped.
pub fn check(what: &str) -> Result<()> {
    if requested() {
        Err(Error::Interrupted(what.to_string()))
    } else {
        Ok(())
    }
}

/// How often [`watched`] asks whether to stop.
const POLL: Duration = Duration::from_millis(50);

/// Runs `work` on a thread of its own, calling `stop` on this one every 50 ms: when `stop`
/// says yes, the request is made, `work` (which checks it) is waited for, and the request is
/// withdrawn. Returns what `work` returned: [`Error::Interrupted`] when it stopped at the
/// request. A panic in `work` is resumed on this thread.
///
/// # Errors
/// As `work`.
pub fn watched<T: Send>(
    work: impl FnOnce() -> Result<T> + Send,
    mut stop: impl FnMut() -> bool,
) -> Result<T> {
    clear();
    std::thread::scope(|scope| {
        let worker = scope.spawn(work);
        let mut asked = false;
        while !worker.is_finished() {
            let start = Instant::now();
            while !worker.is_finished() && start.elapsed() < POLL {
                std::thread::sleep(Duration::from_millis(1));
            }
            if !asked && !worker.is_finished() && stop() {
                request();
                asked = true;
            }
        }
        let out = worker.join();
        clear();
        out.unwrap_or_else(|p| std::panic::resume_unwind(p))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_watched_study_stops_soon_after_stop_says_so() {
        let started = Instant::now();
        let mut polls = 0;
        let out: Result<u32> = watched(
            || {
                // A study that would run for a minute, checking the request as studies do.
                while started.elapsed() < Duration::from_secs(60) {
                    check("the test")?;
                    std::thread::sleep(Duration::from_millis(1));
                }
                Ok(1)
            },
            || {
                polls += 1;
                polls == 3
            },
        );
        assert!(
            matches!(out, Err(Error::Interrupted(ref w)) if w == "the test"),
            "{out:?}"
        );
        assert_eq!(polls, 3);
        assert!(
            started.elapsed() < Duration::from_secs(2),
            "{:?}",
            started.elapsed()
        );
        assert!(!requested(), "the request is withdrawn");
        // Unasked, the work's own result comes back.
        assert_eq!(watched(|| Ok(7), || false).expect("ran"), 7);
    }
}
