//! C-ABI entry points (feature `capi`), for C firmware that links this crate's static library:
//! the layout of [`Constants`], [`Controller`] and the enums is `#[repr(C)]`, and
//! `twip export --format c` writes the matching header with the constants filled in.
//!
//! ```c
//! twip_controller ctl;
//! twip_controller_init(&ctl, &TWIP_CONSTANTS);
//! twip_controller_start(&ctl, y0);
//! /* every period: */ twip_controller_update(&ctl, y, seen_disturbance, u);
//! ```

use crate::{Constants, Controller, Excitation, ExcitationSpec};

/// Sets `*ctl` to a controller with the constants `*constants`, its states zero.
///
/// # Safety
/// `ctl` must point to writable storage of a `twip_controller`, `constants` to a valid
/// `twip_constants`.
#[no_mangle]
pub unsafe extern "C" fn twip_controller_init(
    ctl: *mut Controller<f64>,
    constants: *const Constants<f64>,
) {
    // SAFETY: the caller gives valid, aligned pointers.
    unsafe { ctl.write(Controller::new(*constants)) }
}

/// [`Controller::start`] for the first reading `y0` (3 values: x1, x3, x5).
///
/// # Safety
/// `ctl` must point to an initialised controller, `y0` to 3 doubles.
#[no_mangle]
pub unsafe extern "C" fn twip_controller_start(ctl: *mut Controller<f64>, y0: *const [f64; 3]) {
    // SAFETY: as documented.
    unsafe { (*ctl).start(*y0) }
}

/// [`Controller::update`]: writes the torques [T_L, T_R] for reading `y` to `u`.
///
/// # Safety
/// `ctl` must point to an initialised controller, `y` to 3 doubles, `seen` to 2 and `u` to 2
/// writable doubles.
#[no_mangle]
pub unsafe extern "C" fn twip_controller_update(
    ctl: *mut Controller<f64>,
    y: *const [f64; 3],
    seen: *const [f64; 2],
    u: *mut [f64; 2],
) {
    // SAFETY: as documented.
    unsafe { u.write((*ctl).update(*y, *seen)) }
}

/// Sets `*ex` to the excitation generator of `*spec` (f64 torques), before its first tick.
///
/// # Safety
/// `ex` must point to writable storage of a `twip_excitation`, `spec` to a valid
/// `twip_excitation_spec`.
#[no_mangle]
pub unsafe extern "C" fn twip_excitation_init(
    ex: *mut Excitation<f64>,
    spec: *const ExcitationSpec<f64>,
) {
    // SAFETY: the caller gives valid, aligned pointers.
    unsafe { ex.write(Excitation::new(*spec)) }
}

/// [`Excitation::tick`]: writes this tick's torques [T_L, T_R] to `u`, to add to the law's
/// command before the torque limit.
///
/// # Safety
/// `ex` must point to an initialised generator and `u` to 2 writable doubles.
#[no_mangle]
pub unsafe extern "C" fn twip_excitation_tick(ex: *mut Excitation<f64>, u: *mut [f64; 2]) {
    // SAFETY: as documented.
    unsafe { u.write((*ex).tick()) }
}

/// [`twip_excitation_init`] in single precision.
///
/// # Safety
/// As [`twip_excitation_init`], for a `twip_excitation_f32`.
#[no_mangle]
pub unsafe extern "C" fn twip_excitation_f32_init(
    ex: *mut Excitation<f32>,
    spec: *const ExcitationSpec<f32>,
) {
    // SAFETY: the caller gives valid, aligned pointers.
    unsafe { ex.write(Excitation::new(*spec)) }
}

/// [`twip_excitation_tick`] in single precision.
///
/// # Safety
/// `ex` must point to an initialised generator and `u` to 2 writable floats.
#[no_mangle]
pub unsafe extern "C" fn twip_excitation_f32_tick(ex: *mut Excitation<f32>, u: *mut [f32; 2]) {
    // SAFETY: as documented.
    unsafe { u.write((*ex).tick()) }
}
