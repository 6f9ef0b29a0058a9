//! The machine's memory, for refusing a count before allocating for it: what the system has
//! available, and a size in words.

use crate::error::{Error, Result};

/// The memory the system has available \[bytes\] (`MemAvailable` of `/proc/meminfo`), `None`
/// where that cannot be read (not Linux).
#[must_use]
pub fn available_bytes() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    kib.checked_mul(1024)
}

/// A size in bytes in words: `1.500 GB`.
#[must_use]
pub fn human(bytes: u128) -> String {
    crate::sim::human_bytes(bytes as f64)
}

/// Refuses a request for `bytes` more than half the memory the system has available (from
/// [`available_bytes`]; 2 TiB where that cannot be read), before anything is allocated for it.
///
/// # Errors
/// [`Error::InvalidInput`] naming `what`, with the two sizes.
pub fn check_fits(what: &str, bytes: u128) -> Result<()> {
    let available = u128::from(available_bytes().unwrap_or(1 << 41));
    if bytes <= available / 2 {
        return Ok(());
    }
    let why = format!(
        "would need about {} of memory, more than half of the {} available",
        human(bytes),
        human(available)
    );
    Err(Error::input(what, why))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn this_machine_has_some_memory_available() {
        // On Linux (where the suite runs) the figure is there and plausible.
        if std::path::Path::new("/proc/meminfo").exists() {
            let b = available_bytes().expect("MemAvailable");
            assert!(b > 1 << 20 && b < 1 << 50, "{b}");
        }
        assert_eq!(human(1_500_000_000), "1.500 GB");
    }
}
