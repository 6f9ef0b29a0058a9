//! C-ABI entry points (feature `capi`), for C firmware that links this crate's static library.
//! The layouts of [`Constants`] and [`Controller`] are `#[repr(C)]`; `twip export --format c`
//! writes the matching header (`twip_constants`, `twip_controller` and their `_f32` twins,
//! with `_Static_assert`s on their sizes) with the constants filled in.
//!
//! ```c
//! static twip_controller ctl;
//! if (twip_controller_init(&ctl, &TWIP_CONSTANTS) != TWIP_OK) { /* refuse to run */ }
//! /* every period (the first call starts the law on its reading): */
//! twip_controller_update(&ctl, y, seen_disturbance, u);
//! ```
//!
//! `law` and `switching` are read from C memory as `uint32_t` and checked before the
//! constants are taken, so a value out of range is an error code, not undefined behaviour.

use crate::{Constants, Controller, Excitation, ExcitationSpec, Float, Invalid, Law, Switching};

// The C header reads `law` and `switching` as the two leading `uint32_t`s.
const _: () = assert!(core::mem::offset_of!(Constants<f64>, law) == 0);
const _: () = assert!(core::mem::offset_of!(Constants<f64>, switching) == 4);
const _: () = assert!(core::mem::offset_of!(Constants<f32>, law) == 0);
const _: () = assert!(core::mem::offset_of!(Constants<f32>, switching) == 4);
const _: () = assert!(core::mem::size_of::<Law>() == 4 && core::mem::size_of::<Switching>() == 4);

/// Success.
pub const TWIP_OK: i32 = 0;

/// Checks `*constants` and writes a controller with them to `*ctl`; writes nothing on error.
///
/// # Safety
/// Each pointer is null or valid: `ctl` for a write of a `Controller<T>`, `constants` for a
/// read of a `Constants<T>`'s bytes.
unsafe fn init<T: Float>(ctl: *mut Controller<T>, constants: *const Constants<T>) -> i32 {
    if ctl.is_null() || constants.is_null() {
        return Invalid::Null as i32;
    }
    // SAFETY: `constants` points to a `Constants<T>`'s bytes, whose first two words are the
    // law's and the switching function's codes (checked above in `const` asserts).
    let codes = unsafe {
        let words = constants.cast::<u32>();
        (words.read_unaligned(), words.add(1).read_unaligned())
    };
    if Law::from_code(codes.0).is_none() {
        return Invalid::Law as i32;
    }
    if Switching::from_code(codes.1).is_none() {
        return Invalid::Switching as i32;
    }
    // SAFETY: both codes are valid discriminants, so the bytes are a valid `Constants<T>`.
    let c = unsafe { constants.read_unaligned() };
    if let Err(e) = c.validate() {
        return e as i32;
    }
    // SAFETY: `ctl` is valid for a write, as documented.
    unsafe { ctl.write_unaligned(Controller::new(c)) };
    TWIP_OK
}

/// Sets `*ctl` to a controller with the constants `*constants`, its states zero. Returns
/// `TWIP_OK` (0), or on invalid input, writing nothing: `TWIP_ERROR_NULL` (1) for a null
/// pointer, `TWIP_ERROR_LAW` (2) or `TWIP_ERROR_SWITCHING` (3) for a code out of range,
/// `TWIP_ERROR_VALUE` (4) for a NaN or an infinity (but a `torque_limit` of `INFINITY`), a
/// period that is not > 0, or a negative limit.
///
/// # Safety
/// `ctl` is null or points to writable storage of a `twip_controller`; `constants` is null or
/// points to a `twip_constants`.
#[no_mangle]
pub unsafe extern "C" fn twip_controller_init(
    ctl: *mut Controller<f64>,
    constants: *const Constants<f64>,
) -> i32 {
    // SAFETY: as documented.
    unsafe { init(ctl, constants) }
}

/// [`Controller::start`] for the first reading `y0` (3 values: x1, x3, x5). Optional: the
/// first [`twip_controller_update`] starts the law on its own reading. Null pointers are
/// ignored.
///
/// # Safety
/// `ctl` is null or points to a controller `twip_controller_init` set; `y0` is null or points
/// to 3 doubles.
#[no_mangle]
pub unsafe extern "C" fn twip_controller_start(ctl: *mut Controller<f64>, y0: *const [f64; 3]) {
    // SAFETY: as documented.
    unsafe { start(ctl, y0) }
}

/// [`Controller::update`]: writes the torques [T_L, T_R] for reading `y` to `u`, starting the
/// law on `y` at the first call. Does nothing when a pointer is null.
///
/// # Safety
/// `ctl` is null or points to a controller `twip_controller_init` set; `y` null or 3 doubles,
/// `seen` null or 2, `u` null or 2 writable doubles.
#[no_mangle]
pub unsafe extern "C" fn twip_controller_update(
    ctl: *mut Controller<f64>,
    y: *const [f64; 3],
    seen: *const [f64; 2],
    u: *mut [f64; 2],
) {
    // SAFETY: as documented.
    unsafe { update(ctl, y, seen, u) }
}

/// [`twip_controller_init`] in single precision (a Cortex-M4F's FPU), for a
/// `twip_constants_f32`.
///
/// # Safety
/// As [`twip_controller_init`], for a `twip_controller_f32` and a `twip_constants_f32`.
#[no_mangle]
pub unsafe extern "C" fn twip_controller_f32_init(
    ctl: *mut Controller<f32>,
    constants: *const Constants<f32>,
) -> i32 {
    // SAFETY: as documented.
    unsafe { init(ctl, constants) }
}

/// [`twip_controller_start`] in single precision.
///
/// # Safety
/// As [`twip_controller_start`], for a `twip_controller_f32` and 3 floats.
#[no_mangle]
pub unsafe extern "C" fn twip_controller_f32_start(ctl: *mut Controller<f32>, y0: *const [f32; 3]) {
    // SAFETY: as documented.
    unsafe { start(ctl, y0) }
}

/// [`twip_controller_update`] in single precision.
///
/// # Safety
/// As [`twip_controller_update`], for a `twip_controller_f32` and floats.
#[no_mangle]
pub unsafe extern "C" fn twip_controller_f32_update(
    ctl: *mut Controller<f32>,
    y: *const [f32; 3],
    seen: *const [f32; 2],
    u: *mut [f32; 2],
) {
    // SAFETY: as documented.
    unsafe { update(ctl, y, seen, u) }
}

/// # Safety
/// As [`twip_controller_start`].
unsafe fn start<T: Float>(ctl: *mut Controller<T>, y0: *const [T; 3]) {
    // SAFETY: null or valid, as documented.
    if let (Some(ctl), Some(y0)) = unsafe { (ctl.as_mut(), y0.as_ref()) } {
        ctl.start(*y0);
    }
}

/// # Safety
/// As [`twip_controller_update`].
unsafe fn update<T: Float>(
    ctl: *mut Controller<T>,
    y: *const [T; 3],
    seen: *const [T; 2],
    u: *mut [T; 2],
) {
    // SAFETY: null or valid, as documented.
    if let (Some(ctl), Some(y), Some(seen), Some(u)) =
        unsafe { (ctl.as_mut(), y.as_ref(), seen.as_ref(), u.as_mut()) }
    {
        *u = ctl.update(*y, *seen);
    }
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
