//! The sampled loop (`sim::sampled`) for many runs at once: [`simulate_sampled_lanes`] steps
//! up to [`LANE_WIDTH`] robots with their hardware together, one per SIMD lane.
//!
//! What runs at every step of dt is done in lanes: the plant's RK4 with the torque held over
//! the step ([`HeldPlant`], the plant stage of the continuous lanes), the motors' torque–speed
//! envelope, the indices and the fall check. What runs at a tick, every period, is done lane
//! by lane, each lane's own: the sensors' reading from its noise stream, the firmware law,
//! the command queued for its delay (`Station`). Each operation is the scalar loop's
//! ([`crate::sim::simulate_sampled`]) in the same order, so every lane's [`RunSummary`] is the
//! scalar one bit for bit (a test checks it); the instruction set changes the speed only.
//!
//! Lanes refill from the list as runs end, as in the continuous engine; a run's ticks follow
//! its own step count, so lanes loaded at different times tick at different steps.

use std::f64::consts::FRAC_PI_2;

use multiversion::multiversion;

use crate::error::Result;
use crate::lti::pack::{Mask, PACK, Pack};
use nalgebra::Vector2;

use crate::plant::actuator::within_envelope;
use crate::plant::drive::wheel_speeds;
use crate::plant::model::{Input, Output, STATE_NAMES, State};
use crate::sim::indices::LaneIndices;
use crate::sim::outcome::Outcome;
use crate::sim::run::{REACHING_FRACTION, Reaching, RunSummary, SimConfig, lane_summary};
use crate::sim::sampled::{SampledLoop, Station, non_finite_command};

#[cfg(doc)]
use super::LANE_WIDTH;
use super::law::LawLanes;
use super::plant::HeldPlant;

/// One run of [`simulate_sampled_lanes`]: the loop, the run's step, length and x(0), and the
/// sensors' noise stream.
pub type SampledRun<'a> = (&'a SampledLoop, &'a SimConfig, u64);

/// Runs every `(loop, config, stream)` as [`crate::sim::simulate_sampled`]`(loop, config,
/// &mut (), stream)` would, up to [`LANE_WIDTH`] at a time, and returns the summaries in the
/// order of `runs`.
///
/// Each summary equals the scalar one bit for bit. Allocates the result and, per run, its
/// law's state (no allocation per step).
///
/// # Errors
/// [`crate::Error::InvalidInput`] (`dt`) when a run's step is not the one its loop was built
/// for; nothing is run then.
pub fn simulate_sampled_lanes(runs: &[SampledRun<'_>]) -> Result<Vec<RunSummary>> {
    for (sl, config, _) in runs {
        sl.check_dt(config.dt)?;
    }
    let mut out: Vec<Option<RunSummary>> = vec![None; runs.len()];
    if !runs.is_empty() {
        let mut batch = Batch::new();
        drive(&mut batch, runs, &mut out);
    }
    Ok(out
        .into_iter()
        .map(|s| s.expect("every run is driven to its end"))
        .collect())
}

/// Steps the batch until every run has ended, loading runs into lanes as lanes free up.
// (`--cfg twip_no_avx512` leaves the AVX-512 version out, to time the AVX2 one on a machine
// that has both.)
#[cfg_attr(
    not(twip_no_avx512),
    multiversion(targets("x86_64+avx512f+avx512dq+avx512vl+avx2+fma", "x86_64+avx2+fma"))
)]
#[cfg_attr(twip_no_avx512, multiversion(targets("x86_64+avx2+fma")))]
fn drive<'a>(batch: &mut Batch<'a>, runs: &[SampledRun<'a>], out: &mut [Option<RunSummary>]) {
    let mut next = 0;
    for l in 0..PACK {
        if next < runs.len() {
            batch.load(l, next, &runs[next]);
            next += 1;
        }
    }
    // The ticks, with the laws that tick in lanes, kept out of line: they run every period,
    // the plant every step. Compiled for AVX2 + FMA even in the AVX-512 version: there, the
    // lane-by-lane moves between each lane's station and the packs become gathers and
    // scatters, and the ticks took 2.8 times as long on a Zen 5 EPYC (a profile of
    // `twip sweep configs/hardware.toml`), more than the plant's stages gained.
    #[multiversion::multiversion(targets("x86_64+avx2+fma"))]
    #[inline(never)]
    fn events(b: &mut Batch, due: Mask, t: Pack) {
        b.events(due, t);
    }
    while batch.slot.iter().any(Option::is_some) {
        // (A closure: a function with target features does not implement `Fn`.)
        #[allow(clippy::redundant_closure)]
        if !batch.step(|b, due, t| events(b, due, t)) {
            continue;
        }
        for l in 0..PACK {
            let (Some(outcome), Some(run)) = (batch.ended[l], batch.slot[l]) else {
                continue;
            };
            out[run] = Some(batch.summary(l, outcome));
            if next < runs.len() {
                batch.load(l, next, &runs[next]);
                next += 1;
            } else {
                batch.park(l);
            }
        }
    }
}

/// The lanes' plants, hardware and runs.
struct Batch<'a> {
    /// The run each lane holds (an index into the list), `None` for an idle lane.
    slot: [Option<usize>; PACK],
    /// Each lane's loop and its law, sensors and commands in flight.
    loops: [Option<&'a SampledLoop>; PACK],
    stations: [Option<Station>; PACK],
    /// The plants, their states x and the disturbances.
    plant: HeldPlant,
    /// The laws that tick in lanes (the others tick in their station).
    law: LawLanes,
    /// The lanes whose motors have a torque–speed envelope, its stall torque and free speed,
    /// and the wheels' geometry (half the track d, the radius r) it needs.
    envelope: Mask,
    stall: Pack,
    free: Pack,
    track: Pack,
    radius: Pack,
    dt: Pack,
    /// The number of steps of each lane's run and the index of its current step, as doubles
    /// (t_k = k·dt is the scalar loop's `j as f64 * dt`), and the step of its next event (a
    /// tick or a command's arrival).
    steps: Pack,
    k: Pack,
    next_event: Pack,
    /// The lanes that hold a run.
    active: Mask,
    /// The command at the motors, and x̂ and s of the latest tick, lane by lane.
    command: [Pack; 2],
    xhat: [Pack; 6],
    s: [Pack; 2],
    outputs: LaneIndices,
    estimation: LaneIndices,
    estimating: Mask,
    /// The reaching search (`Reaching`): its band and the time s entered it.
    band: Pack,
    reached: Mask,
    reached_at: Pack,
    /// How each lane's run ended at the last step, if it did, and its t then.
    ended: [Option<Outcome>; PACK],
    /// The command entry a lane's law computed as NaN or ∞ at this step's tick, if one did:
    /// the run ends there, as the scalar loop ends it (`command_fault`).
    fault: [Option<&'static str>; PACK],
    t_ended: [f64; PACK],
}

impl<'a> Batch<'a> {
    /// A batch with every lane idle.
    fn new() -> Self {
        let zero = Pack::default();
        let mut b = Batch {
            slot: [None; PACK],
            loops: [None; PACK],
            stations: Default::default(),
            plant: HeldPlant::new(),
            law: LawLanes::default(),
            envelope: Mask::default(),
            stall: zero,
            free: Pack::splat(1.0),
            track: zero,
            radius: Pack::splat(1.0),
            dt: Pack::splat(1e-3),
            steps: Pack::splat(f64::INFINITY),
            k: zero,
            next_event: Pack::splat(f64::INFINITY),
            active: Mask::default(),
            command: [zero; 2],
            xhat: [zero; 6],
            s: [zero; 2],
            outputs: LaneIndices::default(),
            estimation: LaneIndices::default(),
            estimating: Mask::default(),
            band: zero,
            reached: Mask::default(),
            reached_at: zero,
            ended: [None; PACK],
            fault: [None; PACK],
            t_ended: [0.0; PACK],
        };
        for l in 0..PACK {
            b.park(l);
        }
        b
    }

    /// Starts run `run`, `(sl, config, stream)`, in lane `l`.
    fn load(&mut self, l: usize, run: usize, &(sl, config, stream): &SampledRun<'a>) {
        self.slot[l] = Some(run);
        self.loops[l] = Some(sl);
        let station = Station::new(sl, stream);
        self.law.load(l, &sl.controller, station.exact_estimate());
        self.stations[l] = Some(station);
        self.plant.load(l, &sl.plant, &sl.disturbance, &config.x0);
        let geometry = sl.plant.final_plant().params();
        self.track[l] = geometry.d;
        self.radius[l] = geometry.r;
        let a = sl.actuator;
        match (a.stall_torque, a.free_speed) {
            (Some(stall), Some(free)) => {
                self.envelope.set(l, true);
                self.stall[l] = stall;
                self.free[l] = free;
            }
            _ => self.envelope.set(l, false),
        }
        self.dt[l] = config.dt;
        self.steps[l] = config.steps as f64;
        self.k[l] = 0.0;
        self.next_event[l] = 0.0;
        self.active.set(l, true);
        self.set_lane(l, Input::zeros(), &State::zeros(), [0.0; 2]);
        self.outputs.reset(l);
        self.estimation.reset(l);
        self.estimating.set(l, config.estimation_indices);
        self.band[l] = 0.0;
        self.reached.set(l, false);
        self.reached_at[l] = 0.0;
    }

    /// Idles lane `l`: at rest at the origin, undisturbed, settled, never ending.
    fn park(&mut self, l: usize) {
        self.slot[l] = None;
        self.loops[l] = None;
        self.stations[l] = None;
        self.law.park(l);
        self.plant.park(l);
        self.envelope.set(l, false);
        self.steps[l] = f64::INFINITY;
        self.next_event[l] = f64::INFINITY;
        self.active.set(l, false);
        self.estimating.set(l, false);
        self.set_lane(l, Input::zeros(), &State::zeros(), [0.0; 2]);
    }

    /// Lane l's command, x̂ and s.
    fn set_lane(&mut self, l: usize, command: Input, xhat: &State, s: [f64; 2]) {
        self.command[0][l] = command[0];
        self.command[1][l] = command[1];
        for (p, v) in self.xhat.iter_mut().zip(xhat.iter()) {
            p[l] = *v;
        }
        self.s[0][l] = s[0];
        self.s[1][l] = s[1];
    }

    /// The ticks and arrivals due at this step (in the lanes of `due`). The sensors are read
    /// and the commands queued lane by lane; the laws that tick in lanes do so together.
    // (Lane indices run over packs of different kinds: a range loop reads best.)
    #[allow(clippy::needless_range_loop)]
    #[inline(always)]
    fn events(&mut self, due: Mask, t: Pack) {
        let mut ticking = Mask::default();
        let (mut y, mut seen) = ([Pack::default(); 3], [Pack::default(); 2]);
        for l in 0..PACK {
            let (true, Some(sl), Some(station)) =
                (due.get(l), self.loops[l], &mut self.stations[l])
            else {
                continue;
            };
            let j = self.k[l] as usize;
            if !j.is_multiple_of(sl.period_steps) {
                continue;
            }
            if self.law.here.get(l) {
                let (yl, seen_l) = station.read(sl, j, t[l], &self.plant.state(l));
                if j == 0 {
                    self.law.set_state(l, &station.law_state());
                }
                for (p, v) in y.iter_mut().zip(yl.iter()) {
                    p[l] = *v;
                }
                (seen[0][l], seen[1][l]) = (seen_l[0], seen_l[1]);
                ticking.set(l, true);
            } else {
                station.step(sl, j, t[l], &self.plant.state(l));
                self.fault[l] = non_finite_command(&station.tick.cmd);
            }
        }
        if ticking.any() {
            let out = self.law.tick(ticking, &y, &seen);
            for l in 0..PACK {
                if let (true, Some(sl), Some(station)) =
                    (ticking.get(l), self.loops[l], &mut self.stations[l])
                {
                    let u = sl
                        .actuator
                        .clip_command(&Input::new(out.u[0][l], out.u[1][l]));
                    self.fault[l] = non_finite_command(&u);
                    station.send(
                        sl,
                        self.k[l] as usize,
                        Output::new(y[0][l], y[1][l], y[2][l]),
                        u,
                        State::from_fn(|i, _| out.xhat[i][l]),
                        Vector2::new(out.s[0][l], out.s[1][l]),
                    );
                }
            }
        }
        for l in 0..PACK {
            let (true, Some(sl), Some(station)) =
                (due.get(l), self.loops[l], &mut self.stations[l])
            else {
                continue;
            };
            let j = self.k[l] as usize;
            // (A station stepped above has taken its arrival already; taking it again finds
            // nothing.)
            station.arrive(j);
            self.next_event[l] = station.next_event(sl, j) as f64;
            let (command, xhat, s) = (station.command, station.xhat, [station.s[0], station.s[1]]);
            self.set_lane(l, command, &xhat, s);
        }
    }

    /// One step of every lane: events, the delivered torque, the sample at t_k into the
    /// indices, the plant's RK4. Returns whether a run ended at this step (`ended` says which
    /// and how).
    #[inline(always)]
    fn step(&mut self, events: impl Fn(&mut Batch, Mask, Pack)) -> bool {
        let t = self.k * self.dt;
        let due = self.k.ge(self.next_event) & self.active;
        if due.any() {
            events(self, due, t);
            if self.fault.iter().any(Option::is_some) {
                return self.end_faults(t);
            }
        }
        let torque = self.deliver();
        let x = *self.plant.x();
        self.tally(t, &x, &self.plant.motor_torques(&torque));
        let finite = self.plant.step(t, self.dt, &torque);
        let fell = x[2].abs().ge(Pack::splat(FRAC_PI_2));
        let done = self.k.ge(self.steps);
        let ending = (fell | done | !finite) & self.active;
        self.k = self.k + 1.0;
        if !ending.any() {
            return false;
        }
        let t_next = self.k * self.dt;
        for l in 0..PACK {
            self.ended[l] = if !ending.get(l) {
                None
            } else if fell.get(l) {
                Some(Outcome::Fell {
                    t: t[l],
                    pitch: x[2][l],
                })
            } else if done.get(l) {
                Some(Outcome::Completed)
            } else {
                let next = self.plant.state(l);
                let i = next.iter().position(|v| !v.is_finite()).unwrap_or(0);
                Some(Outcome::NonFinite {
                    t: t_next[l],
                    variable: STATE_NAMES[i],
                })
            };
            self.t_ended[l] = t[l];
        }
        true
    }

    /// Ends the runs whose law computed a non-finite command at this step's tick, before its
    /// sample is taken (as the scalar loop does); the other lanes take this step when `step`
    /// is called again (their events are done: their next event is later).
    #[cold]
    fn end_faults(&mut self, t: Pack) -> bool {
        for l in 0..PACK {
            self.ended[l] = self.fault[l].take().map(|variable| {
                // The last sample taken was the previous step's (none at the first).
                self.t_ended[l] = if self.k[l] == 0.0 {
                    0.0
                } else {
                    (self.k[l] - 1.0) * self.dt[l]
                };
                Outcome::NonFinite { t: t[l], variable }
            });
        }
        true
    }

    /// The torque the motors deliver for the command at the step's starting state:
    /// `ActuatorSpec::deliver` in the lanes with an envelope, the command in the others.
    #[inline(always)]
    fn deliver(&self) -> [Pack; 2] {
        if !self.envelope.any() {
            return self.command;
        }
        let x = self.plant.x();
        let speeds = wheel_speeds(self.track, self.radius, [x[1], x[3], x[5]]);
        let clamped = within_envelope(self.stall, self.free, self.command, speeds);
        [
            self.envelope.select(clamped[0], self.command[0]),
            self.envelope.select(clamped[1], self.command[1]),
        ]
    }

    /// `Tally::push` of the sample at (t, x) with the delivered torque u, in every lane.
    #[inline(always)]
    fn tally(&mut self, t: Pack, x: &[Pack; 6], u: &[Pack; 2]) {
        let amax = self.s[0].abs().max(self.s[1].abs());
        let first = !self.outputs.pushed();
        self.band = first.select(REACHING_FRACTION * amax, self.band);
        let now = !self.reached & amax.le(self.band);
        self.reached_at = now.select(t, self.reached_at);
        self.reached = self.reached | now;
        self.outputs.push(t, &[-x[0], -x[2], -x[4]], Some(u));
        if self.estimating.any() {
            let h = &self.xhat;
            let err = [x[1] - h[1], x[3] - h[3], x[5] - h[5]];
            self.estimation.push(t, &err, None);
        }
    }

    /// The summary of lane `l`'s run, ended with `outcome`.
    fn summary(&self, l: usize, outcome: Outcome) -> RunSummary {
        let reaching = Reaching::from_parts(
            Some(self.band[l]),
            self.reached.get(l).then_some(self.reached_at[l]),
        );
        let estimation = self.estimating.get(l).then(|| self.estimation.lane(l));
        lane_summary(
            self.outputs.lane(l),
            estimation,
            reaching,
            self.t_ended[l],
            outcome,
        )
    }
}
