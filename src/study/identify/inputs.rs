//! What a fit's inputs must be and what they imply: the logs long enough for the keys, and
//! each reading's noise.

use super::log::Log;
use super::{BURN_IN, NoiseSource, TICKS_PER_UNKNOWN};
use crate::error::{Error, Result};

/// Each reading's noise variance and where it came from: `--noise`, else `[sensor]` (always
/// for a trace's columns, as before), else estimated from the logs' second differences
/// (var(Δ²y)/6: white noise's, the signal's curvature taken as noise too), refined after a
/// first fit.
pub(super) fn noise_of(
    logs: &[&Log],
    sensor: &crate::plant::sensor::SensorSpec,
    given: &[(String, f64)],
    trace: bool,
) -> Result<Vec<NoiseSource>> {
    let first = logs[0];
    for (name, _) in given {
        if !first.channels.iter().any(|c| c.quantity.name() == *name) {
            return Err(Error::input(
                "noise",
                format!(
                    "{name} is not a reading of the logs (they have {})",
                    names(first)
                ),
            ));
        }
    }
    Ok(first
        .channels
        .iter()
        .enumerate()
        .map(|(j, c)| {
            let name = c.quantity.name();
            if let Some((_, s)) = given.iter().find(|(n, _)| *n == name) {
                return NoiseSource {
                    name,
                    variance: s * s,
                    source: "noise",
                };
            }
            if let Some(i) = c.quantity.sensor_index()
                && (trace || sensor.noise[i] > 0.0 || sensor.quantum[i] > 0.0)
            {
                let v = sensor.noise[i].powi(2) + sensor.quantum[i].powi(2) / 12.0;
                // A perfect sensor is still read in floating point: a floor keeps S invertible.
                return NoiseSource {
                    name,
                    variance: v.max(1e-12),
                    source: "[sensor]",
                };
            }
            let (mut sum, mut n) = (0.0, 0usize);
            for log in logs {
                let v = &log.channels[j].values;
                for s in &log.segments {
                    for k in s.rows.start + 2..s.rows.end {
                        sum += (v[k] - 2.0 * v[k - 1] + v[k - 2]).powi(2);
                        n += 1;
                    }
                }
            }
            let variance = (sum / (6.0 * n.max(1) as f64)).max(1e-12);
            NoiseSource {
                name,
                variance,
                source: "estimated",
            }
        })
        .collect())
}

/// The readings of a log, by name.
pub(super) fn names(log: &Log) -> String {
    log.channels
        .iter()
        .map(|c| c.quantity.name())
        .collect::<Vec<_>>()
        .join(", ")
}

/// Refuses logs too short for the fit: a segment that cannot settle its filter and leave rows
/// to fit, or all of them fewer rows than [`TICKS_PER_UNKNOWN`] per unknown (each free key and
/// each segment's six initial states).
pub(super) fn check_lengths(logs: &[Log], burn: usize, free: usize, row_period: f64) -> Result<()> {
    let segments: usize = logs.iter().map(|l| l.segments.len()).sum();
    let needed = TICKS_PER_UNKNOWN * (free + 6);
    for log in logs {
        for (i, s) in log.segments.iter().enumerate() {
            if s.rows.len() < burn + TICKS_PER_UNKNOWN {
                // Why it is short: why it starts, or else why the next one does.
                let why = s
                    .why
                    .as_deref()
                    .map(|w| format!(" — it starts because {w}"))
                    .or_else(|| {
                        let next = log.segments.get(i + 1)?;
                        let w = next.why.as_deref()?;
                        Some(format!(" — it ends at line {} because {w}", next.line))
                    })
                    .unwrap_or_default();
                return Err(crate::study::identify::log::log_error(
                    &log.origin,
                    Some(s.line),
                    format!(
                        "the segment from here has {} rows ({:.2} s), shorter than the fit \
                         needs: {burn} to settle its filter and {TICKS_PER_UNKNOWN} to fit \
                         its own six initial states; drop it, or join it to its neighbour \
                         (`max_gap`){why}",
                        s.rows.len(),
                        s.rows.len() as f64 * row_period,
                    ),
                ));
            }
        }
    }
    let usable: usize = logs
        .iter()
        .flat_map(|l| l.segments.iter().map(|s| s.rows.len() - burn))
        .sum();
    let want = needed + TICKS_PER_UNKNOWN * 6 * (segments - 1);
    if usable < want {
        let log = &logs[0];
        let needed = burn + want;
        return Err(log.error(format!(
            "{} ticks ({:.2} s) is too short to fit {free} key(s): identify needs at least {needed} \
             ({:.1} s at this period: {} per unknown, the six initial states included, and \
             {BURN_IN} s to settle)",
            logs.iter().map(Log::len).sum::<usize>(),
            logs.iter().map(Log::len).sum::<usize>() as f64 * row_period,
            needed as f64 * row_period,
            TICKS_PER_UNKNOWN
        )));
    }
    Ok(())
}
