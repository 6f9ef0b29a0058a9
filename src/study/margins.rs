//! `twip margins`: the stability margins of a scenario's linear loops at the plant input, one
//! wheel at a time.
//!
//! The loop is broken at one wheel's torque (the left, T_L, or the right, T_R) with the other
//! wheel's loop closed: L is the transfer from the torque injected at that wheel to the
//! command that arrives there, with a minus sign (negative feedback), and its margins are
//! those of [`crate::lti::margins`]. The plant is the scenario's own (its final parameters,
//! linearised upright, Eqs. 33–37); the controller is the design's, with its observer fed as
//! the scenario feeds it:
//!
//! - fed the **applied** torque, the observer sees the torque that reaches the wheels, so the
//!   break does not reach its error: the margins are those of full-state feedback
//!   u = −K·x (to rounding);
//! - fed the **commanded** torque, a change at the plant input is unseen by the observer,
//!   whose error then enters the loop: the margins are smaller.
//!
//! Without `[sampling]` the loop is continuous (x' = A·x + B·u, the observer of Eq. 65).
//! With it, the loop is the one the sampled controller runs: the plant by zero-order hold at
//! the period Tc, the observer (and the ISMC's integral) by the scenario's `[sampling]
//! discretization` (as the firmware's Φ, Γ), and the delay as whole periods of z⁻¹ on the
//! command; a delay that is not a whole number of periods is refused (no modified
//! z-transform). Fed the applied torque, the sampled observer sees the sent command plus what
//! differs at the wheels (the simulator's convention: sent command + disturbance), so with a
//! delay its error is reached too.
//!
//! `state_feedback` (also with `placement = "explicit"`, a user's gain) and `lqr` are linear.
//! `ismc` and `ismc_antiwindup` with the boundary layer or tanh switching are linearised
//! inside the boundary layer (|s| ≪ δ, below the torque limit): u = −K·x̂ − (GB)⁻¹·(μ/δ + k)·s
//! with s = G·x̂ + z. Sign switching, the super-twisting law and the SMC have no linearisation
//! at s = 0 that their margins could describe: they are reported as not applicable.

use std::fmt::Write as _;
use std::path::Path;

use nalgebra::{DMatrix, DVector, RowDVector, SMatrix};

use crate::control::ismc::{ControllerKind, Switching};
use crate::control::sampled::{continuous_dynamics, discretize};
use crate::error::{Error, Result};
use crate::io::bode::{BodeLoop, write_bode};
use crate::io::figure::controller_color;
use crate::lti::margins::{Domain, Loop, Margins, db};
use crate::plant::linearize::LinearTwip;
use crate::sim::closed_loop::ObserverInput;
use crate::study::scenario::Scenario;

/// A wheel: where the loop is broken.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Wheel {
    /// T_L.
    Left,
    /// T_R.
    Right,
}

impl Wheel {
    /// Both, left first.
    pub const BOTH: [Wheel; 2] = [Wheel::Left, Wheel::Right];

    /// `left` or `right`.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Wheel::Left => "left",
            Wheel::Right => "right",
        }
    }

    fn index(self) -> usize {
        match self {
            Wheel::Left => 0,
            Wheel::Right => 1,
        }
    }
}

/// What the margins of one controller are.
#[derive(Debug, Clone, PartialEq)]
pub enum ControllerMargins {
    /// A linear law (or one linearised inside its boundary layer: `linearised`), with the
    /// margins of the loop broken at each wheel and the loop itself.
    Loops {
        /// Linearised inside the boundary layer (an ISMC law).
        linearised: bool,
        /// (wheel, the loop, its margins), left then right.
        wheels: Vec<(Wheel, Loop, Margins)>,
    },
    /// The loop (linear, or linearised) is not stable closed as it is: it has no margins.
    Unstable {
        /// Linearised inside the boundary layer (an ISMC law).
        linearised: bool,
    },
    /// Margins do not describe this law; why.
    NotApplicable(String),
}

/// The margins of a scenario's controllers.
#[derive(Debug, Clone, PartialEq)]
pub struct MarginsReport {
    /// The scenario's name.
    pub scenario: String,
    /// Continuous, or sampled at the control period.
    pub domain: Domain,
    /// The delay in whole periods (0 for a continuous loop).
    pub delay_periods: usize,
    /// What the observer is fed.
    pub observer_input: ObserverInput,
    /// Each controller of the scenario, in its order.
    pub controllers: Vec<(ControllerKind, ControllerMargins)>,
}

/// The controller as a linear map, in the loop's coordinates: its states (q̂, or q̂ and z),
/// and the rows that give x̂ and the command from (x, states).
struct LinearLaw {
    /// Controller states: 3 (q̂) or 5 (q̂, z).
    nc: usize,
    /// The command: (2 × (6 + nc)) on (x, c).
    cmd: DMatrix<f64>,
    /// u_c = −K·x̂ on (x, c).
    u_c: DMatrix<f64>,
    /// c' = ac·c + b_y·y + b_obs·u_obs + b_c·u_c (continuous), or c⁺ = … (sampled).
    ac: DMatrix<f64>,
    b_y: DMatrix<f64>,
    b_obs: DMatrix<f64>,
    b_c: DMatrix<f64>,
}

/// Adds `block` to `m` at (row, column).
fn add_block(m: &mut DMatrix<f64>, (r, c): (usize, usize), block: &DMatrix<f64>) {
    let mut v = m.view_mut((r, c), block.shape());
    v += block;
}

fn dyn_of<const R: usize, const C: usize>(m: &SMatrix<f64, R, C>) -> DMatrix<f64> {
    DMatrix::from_fn(R, C, |i, j| m[(i, j)])
}

/// Whether margins apply to a law: `Ok(false)` for a linear law, `Ok(true)` for one
/// linearised inside its boundary layer, `Err(why)` when they do not apply.
fn applicability(s: &Scenario, kind: ControllerKind) -> Result<std::result::Result<bool, String>> {
    Ok(match kind {
        ControllerKind::StateFeedback | ControllerKind::Lqr => Ok(false),
        ControllerKind::Ismc | ControllerKind::IsmcAntiwindup => {
            match s.design.controller(kind)?.tuning().switching {
                Switching::BoundaryLayer | Switching::Tanh => Ok(true),
                Switching::Sign => Err(
                    "sign switching has no linearisation at s = 0 (its gain there is unbounded)"
                        .to_string(),
                ),
            }
        }
        ControllerKind::Smc => Err(
            "the SMC's switching on σ = S·x̂ is not linearised here; margins are given for the \
             linear laws and the ISMC family"
                .to_string(),
        ),
        ControllerKind::SuperTwisting => Err(
            "the super-twisting law is not linear near s = 0 (√|s|): margins do not apply"
                .to_string(),
        ),
        ControllerKind::Custom(name) => Err(format!("`{name}` is a law of your own code")),
    })
}

/// The law of `kind` in the loop's coordinates, continuous or over `period`.
fn linear_law(s: &Scenario, kind: ControllerKind, sampled: Option<f64>) -> Result<LinearLaw> {
    let law = s.design.controller(kind)?;
    let o = &s.design.observer;
    let ismc = matches!(kind, ControllerKind::Ismc | ControllerKind::IsmcAntiwindup);
    let nc = if ismc { 5 } else { 3 };
    let n = 6 + nc;
    let (ac5, bc5) = match (sampled, s.hardware) {
        (Some(period), Some(hw)) => discretize(&law, o, period, hw.sampling.discretization)?,
        _ => continuous_dynamics(&law, o),
    };
    let c_out = LinearTwip::at_upright(s.plant.final_plant()).c;
    // x̂ = Fy·C·x + F1·q̂.
    let mut xhat = DMatrix::zeros(6, n);
    xhat.view_mut((0, 0), (6, 6))
        .copy_from(&dyn_of(&(o.fy * c_out)));
    xhat.view_mut((0, 6), (6, 3)).copy_from(&dyn_of(&o.f1));
    let u_c = -dyn_of(law.k_gain()) * &xhat;
    let cmd = if ismc {
        let t = law.tuning();
        let slope = t.mu / t.delta + t.k;
        let mut sv = dyn_of(law.g()) * &xhat;
        sv[(0, 9)] += 1.0;
        sv[(1, 10)] += 1.0;
        &u_c - dyn_of(law.gb_inv()) * sv * slope
    } else {
        u_c.clone()
    };
    let ac = dyn_of(&ac5).view((0, 0), (nc, nc)).into_owned();
    let bc = dyn_of(&bc5);
    Ok(LinearLaw {
        nc,
        cmd,
        u_c,
        ac,
        b_y: bc.view((0, 0), (nc, 3)).into_owned(),
        b_obs: bc.view((0, 3), (nc, 2)).into_owned(),
        b_c: bc.view((0, 5), (nc, 2)).into_owned(),
    })
}

/// The control period and the delay in whole periods of a sampled scenario.
fn sampling(s: &Scenario) -> Result<Option<(f64, usize)>> {
    let Some(hw) = s.hardware else {
        return Ok(None);
    };
    let (period_steps, delay_steps) = hw.sampling.steps(s.sim.dt)?;
    if delay_steps % period_steps != 0 {
        return Err(Error::input(
            "sampling.delay",
            format!(
                "{} s is not a whole number of periods ({} s): margins take the delay as whole \
                 periods of z⁻¹ (the modified z-transform is not implemented); set the delay \
                 to 0 or to the period",
                hw.sampling.delay, hw.sampling.period
            ),
        ));
    }
    Ok(Some((
        period_steps as f64 * s.sim.dt,
        delay_steps / period_steps,
    )))
}

/// The loop of `kind` broken at `wheel` (see the module docs), as the scenario runs it.
///
/// # Errors
/// [`Error::InvalidInput`] for a law margins do not apply to, or a delay that is not a whole
/// number of periods; [`Error::Numerical`] from the discretisation.
pub fn broken_loop(s: &Scenario, kind: ControllerKind, wheel: Wheel) -> Result<Loop> {
    if let Err(why) = applicability(s, kind)? {
        return Err(Error::input(kind.name(), why));
    }
    // The plant at the motors' command, their drive included (the paper's at_upright for
    // plain motors, bit for bit).
    let lin = crate::plant::linearize::for_design(s.plant.final_plant())?;
    let (j, other) = (wheel.index(), 1 - wheel.index());
    let applied = s.observer_input == ObserverInput::Applied;
    let ej = DMatrix::from_fn(2, 1, |i, _| if i == j { 1.0 } else { 0.0 });
    let eo = DMatrix::from_fn(2, 1, |i, _| if i == other { 1.0 } else { 0.0 });
    let c_out = dyn_of(&lin.c);
    // The plant from tick to tick (continuous: x' = A·x + B·u; sampled: the zero-order hold
    // at the period), the controller as it runs, and the delay in whole periods.
    let (plant_a, plant_b, law, delay, domain) = match sampling(s)? {
        None => (
            dyn_of(&lin.a),
            dyn_of(&lin.b),
            linear_law(s, kind, None)?,
            0,
            Domain::Continuous,
        ),
        Some((period, delay)) => {
            let mut m = SMatrix::<f64, 8, 8>::zeros();
            m.fixed_view_mut::<6, 6>(0, 0).copy_from(&(lin.a * period));
            m.fixed_view_mut::<6, 2>(0, 6).copy_from(&(lin.b * period));
            let e = m.exp();
            (
                dyn_of(&e.fixed_view::<6, 6>(0, 0).into_owned()),
                dyn_of(&e.fixed_view::<6, 2>(0, 6).into_owned()),
                linear_law(s, kind, Some(period))?,
                delay,
                Domain::Sampled { period },
            )
        }
    };
    let (nx, nc) = (6, law.nc);
    let n = nx + nc + 2 * delay;
    let widen = |m: &DMatrix<f64>| {
        let mut w = DMatrix::zeros(m.nrows(), n);
        w.view_mut((0, 0), (m.nrows(), nx + nc)).copy_from(m);
        w
    };
    let cmd = widen(&law.cmd);
    let u_c = widen(&law.u_c);
    // The command arriving now: sent now, or `delay` periods ago (the line's last).
    let arrive = if delay == 0 {
        cmd.clone()
    } else {
        let mut r = DMatrix::zeros(2, n);
        let at = nx + nc + 2 * (delay - 1);
        r[(0, at)] = 1.0;
        r[(1, at + 1)] = 1.0;
        r
    };
    // u = e_j·v + e_o·arrive_o.
    let u_x = &eo * arrive.row(other);
    // Fed the applied torque: the sent command plus what differs at the wheel,
    // e_j·(v − arrive_j) (without a delay, the torque at the wheels itself).
    let obs_x = if applied {
        &cmd - &ej * arrive.row(j)
    } else {
        cmd.clone()
    };
    let mut a = DMatrix::zeros(n, n);
    add_block(&mut a, (0, 0), &(&plant_b * &u_x));
    add_block(&mut a, (0, 0), &plant_a);
    add_block(&mut a, (6, 0), &(&law.b_obs * &obs_x + &law.b_c * &u_c));
    add_block(&mut a, (6, 0), &(&law.b_y * &c_out));
    add_block(&mut a, (6, 6), &law.ac);
    // The delay line: its first slot takes the command sent now, each next the one before.
    for p in 0..delay {
        let at = nx + nc + 2 * p;
        if p == 0 {
            a.view_mut((at, 0), (2, n)).copy_from(&cmd);
        } else {
            a[(at, at - 2)] = 1.0;
            a[(at + 1, at - 1)] = 1.0;
        }
    }
    let mut bl = DVector::zeros(n);
    bl.rows_mut(0, 6).copy_from(&(&plant_b * &ej).column(0));
    if applied {
        bl.rows_mut(6, nc).copy_from(&(&law.b_obs * &ej).column(0));
    }
    Ok(Loop {
        a,
        b: bl,
        c: -RowDVector::from_iterator(n, arrive.row(j).iter().copied()),
        d: 0.0,
        domain,
    })
}

/// The margins of every controller of the scenario.
///
/// A loop that is unstable closed is reported as [`ControllerMargins::Unstable`].
///
/// # Errors
/// As [`broken_loop`] (a delay that is not a whole number of periods) and
/// [`Loop::margins`] (an eigenvalue problem that fails).
pub fn margins(s: &Scenario) -> Result<MarginsReport> {
    let sampled = sampling(s)?;
    let mut controllers = Vec::new();
    for &kind in &s.controllers {
        let entry = match applicability(s, kind)? {
            Err(why) => ControllerMargins::NotApplicable(why),
            Ok(linearised) => {
                let mut wheels = Vec::new();
                for wheel in Wheel::BOTH {
                    let l = broken_loop(s, kind, wheel)?;
                    if !l.closed_stable(1.0)? {
                        break;
                    }
                    let m = l.margins()?;
                    wheels.push((wheel, l, m));
                }
                if wheels.len() == Wheel::BOTH.len() {
                    ControllerMargins::Loops { linearised, wheels }
                } else {
                    ControllerMargins::Unstable { linearised }
                }
            }
        };
        controllers.push((kind, entry));
    }
    Ok(MarginsReport {
        scenario: s.name.clone(),
        domain: sampled.map_or(Domain::Continuous, |(period, _)| Domain::Sampled { period }),
        delay_periods: sampled.map_or(0, |(_, d)| d),
        observer_input: s.observer_input,
        controllers,
    })
}

/// A number for the text table: `∞` for none.
fn or_inf(v: Option<f64>, f: impl Fn(f64) -> String) -> String {
    v.map_or("∞".to_string(), f)
}

impl MarginsReport {
    /// The loop, in words.
    #[must_use]
    pub fn describe(&self) -> String {
        let timing = match self.domain {
            Domain::Continuous => "continuous".to_string(),
            Domain::Sampled { period } => format!(
                "sampled at Tc = {} ms with a delay of {} period(s)",
                period * 1e3,
                self.delay_periods
            ),
        };
        let fed = match self.observer_input {
            ObserverInput::Applied => "the applied torque",
            ObserverInput::Commanded => "the commanded torque",
        };
        format!("{timing}; the observer is fed {fed}")
    }

    /// The text table of `twip margins`.
    #[must_use]
    pub fn to_text(&self) -> String {
        let mut out = format!(
            "margins of `{}` at the plant input, the loop broken at one wheel with the other \
             closed ({})\n\n",
            self.scenario,
            self.describe()
        );
        let _ = writeln!(
            out,
            "{:<16} {:<6} {:>22} {:>9} {:>11} {:>12} {:>6}",
            "controller", "wheel", "gain margin (dB)", "phase", "crossover", "delay margin", "disk"
        );
        for (kind, entry) in &self.controllers {
            match entry {
                ControllerMargins::NotApplicable(why) => {
                    let _ = writeln!(out, "{:<16} {:<6} not applicable: {why}", kind.name(), "—");
                }
                ControllerMargins::Unstable { linearised } => {
                    let what = if *linearised {
                        "linearised inside the boundary layer, "
                    } else {
                        ""
                    };
                    let _ = writeln!(
                        out,
                        "{:<16} {:<6} the loop ({what}closed as it is) is unstable: no margins",
                        kind.name(),
                        "both"
                    );
                }
                ControllerMargins::Loops { linearised, wheels } => {
                    for (wheel, _, m) in wheels {
                        let gm = format!(
                            "{} .. {}",
                            if m.gain_low > 0.0 {
                                format!("{:+.1}", db(m.gain_low))
                            } else {
                                "−∞".into()
                            },
                            or_inf(m.gain_high, |g| format!("{:+.1}", db(g)))
                        );
                        let _ = writeln!(
                            out,
                            "{:<16} {:<6} {:>22} {:>9} {:>11} {:>12} {:>6.3}",
                            kind.name(),
                            wheel.name(),
                            gm,
                            or_inf(m.phase_deg, |p| format!("{p:.1}°")),
                            or_inf(m.crossover, |w| format!("{w:.2} rad/s")),
                            or_inf(m.delay, |d| format!("{:.1} ms", d * 1e3)),
                            m.disk,
                        );
                    }
                    if *linearised {
                        let _ = writeln!(
                            out,
                            "{:<16} {:<6} (linearised inside the boundary layer, below the torque limit)",
                            "", ""
                        );
                    }
                }
            }
        }
        out
    }

    /// The JSON of `twip margins --json`: `{"controllers": {name: {"left": {…}, "right":
    /// {…}}}}` with `gain_margin_low`, `gain_margin_high` (`null`: infinite),
    /// `phase_margin_deg`, `crossover_rad_s`, `delay_margin_s` and `disk_margin`; a law
    /// margins do not apply to has `{"not_applicable": why}`, an unstable loop
    /// `{"unstable": true}`.
    #[must_use]
    pub fn to_json(&self) -> serde_json::Value {
        use serde_json::{Map, Value, json};
        let mut controllers = Map::new();
        for (kind, entry) in &self.controllers {
            let v = match entry {
                ControllerMargins::NotApplicable(why) => json!({ "not_applicable": why }),
                ControllerMargins::Unstable { linearised } => {
                    json!({ "unstable": true, "linearised": linearised })
                }
                ControllerMargins::Loops { linearised, wheels } => {
                    let mut o = Map::new();
                    for (wheel, _, m) in wheels {
                        o.insert(
                            wheel.name().into(),
                            json!({
                                "gain_margin_low": m.gain_low,
                                "gain_margin_high": m.gain_high,
                                "phase_margin_deg": m.phase_deg,
                                "crossover_rad_s": m.crossover,
                                "delay_margin_s": m.delay,
                                "disk_margin": m.disk,
                            }),
                        );
                    }
                    o.insert("linearised".into(), Value::Bool(*linearised));
                    Value::Object(o)
                }
            };
            controllers.insert(kind.name().into(), v);
        }
        json!({
            "scenario": self.scenario,
            "loop": self.describe(),
            "controllers": controllers,
        })
    }

    /// Writes the Bode diagram of every loop, the margins marked, to `path` (SVG).
    ///
    /// # Errors
    /// [`Error::Io`] / [`Error::Figure`] from writing the figure.
    pub fn plot(&self, path: &Path) -> Result<()> {
        let mut loops = Vec::new();
        for (kind, entry) in &self.controllers {
            if let ControllerMargins::Loops { wheels, .. } = entry {
                // The right wheel's loop mirrors the left's (the robot is symmetric): one line.
                if let Some((wheel, l, m)) = wheels.first() {
                    // Three decades below the crossover to three above (or to the Nyquist
                    // frequency), at most 600 points.
                    let wc = m.crossover.unwrap_or(m.disk_frequency);
                    let (lo, hi) = (wc * 1e-3, wc * 1e3);
                    let all: Vec<_> = l
                        .frequency_response()?
                        .into_iter()
                        .filter(|(w, _)| *w >= lo && *w <= hi)
                        .collect();
                    let every = all.len().div_ceil(600).max(1);
                    loops.push(BodeLoop {
                        label: format!("{} ({} wheel)", kind.name(), wheel.name()),
                        color: controller_color(kind.name()),
                        response: all.into_iter().step_by(every).collect(),
                        margins: *m,
                    });
                }
            }
        }
        write_bode(
            path,
            &format!(
                "{}: L at the plant input ({})",
                self.scenario,
                self.describe()
            ),
            &loops,
        )
    }
}
