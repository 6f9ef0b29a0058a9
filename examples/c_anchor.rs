//! Writes the header of the project's C anchor (`benches/c-anchor/loop.c`): the constants of
//! the regulation loop (the paper's design, ISMC with its boundary layer, observer fed the
//! applied torque, dt = 1 ms, the paper's x0) as twip computes them, and twip's own loop state
//! at t = 10 s, against which `loop.c check` measures itself.
//!
//! Run with `cargo run --release --example c_anchor > twip_loop.h`; `benches/c-anchor/run.sh`
//! does it. The C file holds the equations; this header holds only numbers.

use std::fmt::Write as _;

use twip::design::{Design, DesignSpec};
use twip::disturbance::Disturbance;
use twip::ismc::ControllerKind;
use twip::model::{B4Sign, State};
use twip::sim::{ClosedLoop, ObserverInput, Run};
use twip::variation::PlantSchedule;

/// The step [s] and the steps to t = 10 s.
pub const DT: f64 = 1e-3;
/// Steps from t = 0 to the reference state.
pub const STEPS: usize = 10_000;

/// The paper's initial state.
pub fn x0() -> State {
    State::new(0.1, 0.0, 0.2, 0.0, 0.3, 0.0)
}

/// The regulation loop of `design` with the ISMC.
pub fn regulation_loop(design: &Design) -> twip::Result<ClosedLoop> {
    let plant = PlantSchedule::fixed(design.spec.params, design.spec.b4_sign)?;
    ClosedLoop::from_design(
        design,
        ControllerKind::Ismc,
        plant,
        Disturbance::none(),
        ObserverInput::Applied,
    )
}

/// `static const double NAME[] = { … };` with every value in shortest round-trip form.
fn array(out: &mut String, name: &str, values: impl IntoIterator<Item = f64>) {
    let cells: Vec<String> = values.into_iter().map(|v| format!("{v:e}")).collect();
    let _ = writeln!(
        out,
        "static const double {name}[] = {{ {} }};",
        cells.join(", ")
    );
}

/// The header's text. Matrices are row-major.
pub fn header() -> twip::Result<String> {
    let design = Design::new(DesignSpec::default())?;
    let cl = regulation_loop(&design)?;
    let c = cl.controller();
    let o = cl.observer();
    let t = c.tuning();
    let p = design.spec.params.derived().p;
    let rows = |m: &dyn Fn(usize, usize) -> f64, r: usize, k: usize| {
        (0..r)
            .flat_map(|i| (0..k).map(move |j| (i, j)))
            .map(|(i, j)| m(i, j))
            .collect::<Vec<f64>>()
    };
    let mut out = String::from(
        "/* Written by `cargo run --release --example c_anchor`: the regulation loop's constants\n   \
         as twip computes them, and twip's loop state at t = 10 s. Numbers only. */\n",
    );
    array(&mut out, "P", p);
    let b4 = match design.spec.b4_sign {
        B4Sign::Physical => -1.0,
        B4Sign::AsPrinted => 1.0,
    };
    let _ = writeln!(out, "static const double B4_FACTOR = {b4:e};");
    let _ = writeln!(
        out,
        "static const double MU = {:e}, KS = {:e}, DELTA = {:e}, DT = {DT:e};",
        t.mu, t.k, t.delta
    );
    let _ = writeln!(out, "enum {{ STEPS_TO_REF = {STEPS} }};");
    array(&mut out, "K", rows(&|i, j| c.k_gain()[(i, j)], 2, 6));
    array(&mut out, "G", rows(&|i, j| c.g()[(i, j)], 2, 6));
    array(&mut out, "GA", rows(&|i, j| c.ga()[(i, j)], 2, 6));
    array(&mut out, "GB", rows(&|i, j| c.gb()[(i, j)], 2, 2));
    array(&mut out, "GB_INV", rows(&|i, j| c.gb_inv()[(i, j)], 2, 2));
    array(&mut out, "L1", rows(&|i, j| o.l1[(i, j)], 3, 3));
    array(&mut out, "AQ", rows(&|i, j| o.aq[(i, j)], 3, 3));
    array(&mut out, "BQ", rows(&|i, j| o.bq[(i, j)], 3, 2));
    array(&mut out, "LQ", rows(&|i, j| o.lq[(i, j)], 3, 3));
    array(&mut out, "FY", rows(&|i, j| o.fy[(i, j)], 6, 3));
    array(&mut out, "F1", rows(&|i, j| o.f1[(i, j)], 6, 3));
    array(&mut out, "X0", x0().iter().copied());
    // twip's loop state (x, q̂, z) after STEPS steps.
    let mut run = Run::new(&cl, DT, &x0())?;
    for _ in 0..STEPS {
        run.step();
    }
    array(&mut out, "TWIP_REF", run.state().iter().copied());
    Ok(out)
}

#[allow(dead_code)] // the integration test includes this file for `header` alone
fn main() -> twip::Result<()> {
    print!("{}", header()?);
    Ok(())
}
