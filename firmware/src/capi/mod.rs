//! The C API, described once: each entry point is written in [`c_api!`]'s one list, which
//! defines the `extern "C"` function (feature `capi`) and its entry of [`FUNCTIONS`]; each
//! `#[repr(C)]` type has its table of fields with their offsets ([`STRUCTS`], from
//! `offset_of!`). The simulator's `twip export --format c` and the committed
//! `firmware/include/twip_firmware.h` are generated from these tables (a test keeps the two
//! equal), with a `_Static_assert` of every size and offset.
//!
//! ```c
//! static twip_controller ctl;
//! if (twip_controller_init(&ctl, &TWIP_CONSTANTS, TWIP_ABI) != TWIP_OK) { /* refuse to run */ }
//! /* every period (the first update starts the law on its reading): */
//! if (twip_controller_update(&ctl, y, seen_disturbance, u) != TWIP_OK) { /* keep the last u */ }
//! ```
//!
//! **Every entry point returns a status** ([`TWIP_OK`] or an [`Invalid`] code) and checks
//! everything it reads before it changes anything: a null pointer, a header of another build
//! (`abi` ≠ [`ABI`]), a controller or excitation used before its init (its first word is not
//! [`READY`]), a law or switching code out of range (read as `uint32_t`), a NaN or infinite
//! constant or reading, an amplitude below 0, a hold of 0 ticks. A refused call leaves the
//! controller's state and the outputs as they were.

mod table;
pub use table::{CArg, CField, CFunction, CStruct, CType, ABI, STRUCTS};

use crate::{Constants, Controller, Excitation, ExcitationSpec, Law, Switching};
#[cfg(feature = "capi")]
use crate::{Float, Invalid, READY};

/// Success.
pub const TWIP_OK: i32 = 0;

// The C header reads `law` and `switching` as the two leading `uint32_t`s of the constants,
// and `ready` as a controller's first word.
const _: () = assert!(core::mem::offset_of!(Constants<f64>, law) == 0);
const _: () = assert!(core::mem::offset_of!(Constants<f64>, switching) == 4);
const _: () = assert!(core::mem::offset_of!(Constants<f32>, law) == 0);
const _: () = assert!(core::mem::offset_of!(Constants<f32>, switching) == 4);
const _: () = assert!(core::mem::size_of::<Law>() == 4 && core::mem::size_of::<Switching>() == 4);
const _: () = assert!(core::mem::offset_of!(Controller<f64>, ready) == 0);
const _: () = assert!(core::mem::offset_of!(Controller<f32>, ready) == 0);

/// Defines each entry point (with feature `capi`) and its entry of [`FUNCTIONS`], from one
/// text. The doc's first line is the header's comment; every function returns a status.
macro_rules! c_api {
    ($(
        #[doc = $summary:literal]
        $(#[doc = $doc:literal])*
        fn $name:ident($($p:ident: $t:ty),* $(,)?) $body:block
    )*) => {
        $(
            #[doc = $summary]
            $(#[doc = $doc])*
            #[cfg(feature = "capi")]
            #[no_mangle]
            pub unsafe extern "C" fn $name($($p: $t),*) -> i32 $body
        )*

        /// Every entry point of the C API, in the header's order.
        pub const FUNCTIONS: &[CFunction] = &[$(
            CFunction {
                name: stringify!($name),
                doc: $summary,
                params: &[$((stringify!($p), <$t as CArg>::C)),*],
            },
        )*];
    };
}

/// The status of a refusal.
#[cfg(feature = "capi")]
const fn code(e: Invalid) -> i32 {
    e as i32
}

/// Refuses `abi` when it is not this build's.
#[cfg(feature = "capi")]
fn check_abi(abi: u32) -> Result<(), i32> {
    if abi == ABI {
        Ok(())
    } else {
        Err(code(Invalid::Abi))
    }
}

/// The object behind `p` if `p` is not null and its first word is [`READY`] (made by init).
///
/// # Safety
/// `p` is null or points to storage of a `T` whose first field is a `u32` (a controller or an
/// excitation): initialised by init, or holding any bytes at all (then refused here, before a
/// reference to it is made).
#[cfg(feature = "capi")]
unsafe fn ready<'a, T>(p: *mut T) -> Result<&'a mut T, i32> {
    if p.is_null() {
        return Err(code(Invalid::Null));
    }
    // SAFETY: `p` points to storage whose first 4 bytes can be read as a u32 (any bits).
    if unsafe { p.cast::<u32>().read_unaligned() } != READY {
        return Err(code(Invalid::NotReady));
    }
    // SAFETY: made by init (its first word says so), so a valid T.
    Ok(unsafe { &mut *p })
}

/// The values behind `p`, all finite.
///
/// # Safety
/// `p` is null or points to `N` readable values.
#[cfg(feature = "capi")]
unsafe fn finite<T: Float, const N: usize>(p: *const [T; N]) -> Result<[T; N], i32> {
    // SAFETY: null or valid, as documented.
    let v = unsafe { p.as_ref() }.ok_or(code(Invalid::Null))?;
    if v.iter().all(|x| x.to_f64().is_finite()) {
        Ok(*v)
    } else {
        Err(code(Invalid::Value))
    }
}

/// Checks `*constants` and writes a controller with them to `*ctl`; writes nothing on error.
///
/// # Safety
/// Each pointer is null or valid: `ctl` for a write of a `Controller<T>`, `constants` for a
/// read of a `Constants<T>`'s bytes.
#[cfg(feature = "capi")]
unsafe fn init<T: Float>(
    ctl: *mut Controller<T>,
    constants: *const Constants<T>,
    abi: u32,
) -> Result<(), i32> {
    check_abi(abi)?;
    if ctl.is_null() || constants.is_null() {
        return Err(code(Invalid::Null));
    }
    // SAFETY: `constants` points to a `Constants<T>`'s bytes, whose first two words are the
    // law's and the switching function's codes (checked in `const` asserts above).
    let codes = unsafe {
        let words = constants.cast::<u32>();
        (words.read_unaligned(), words.add(1).read_unaligned())
    };
    if Law::from_code(codes.0).is_none() {
        return Err(code(Invalid::Law));
    }
    if Switching::from_code(codes.1).is_none() {
        return Err(code(Invalid::Switching));
    }
    // SAFETY: both codes are valid discriminants, so the bytes are a valid `Constants<T>`.
    let c = unsafe { constants.read_unaligned() };
    c.validate().map_err(code)?;
    // SAFETY: `ctl` is valid for a write, as documented.
    unsafe { ctl.write_unaligned(Controller::new(c)) };
    Ok(())
}

/// One update, with the excitation `e` (null: none); every input checked before the state
/// changes.
///
/// # Safety
/// As the entry points that call it.
#[cfg(feature = "capi")]
unsafe fn update<T: Float>(
    ctl: *mut Controller<T>,
    y: *const [T; 3],
    seen: *const [T; 2],
    e: Option<*const [T; 2]>,
    u: *mut [T; 2],
) -> Result<(), i32> {
    // SAFETY: as documented.
    let ctl = unsafe { ready(ctl) }?;
    let (y, seen) = unsafe { (finite(y)?, finite(seen)?) };
    let e = match e {
        Some(e) => Some(unsafe { finite(e) }?),
        None => None,
    };
    let u = unsafe { u.as_mut() }.ok_or(code(Invalid::Null))?;
    if !ctl.is_started() {
        ctl.start(y);
    }
    *u = ctl.tick_with(y, seen, e).u;
    Ok(())
}

/// Checks `*spec` and writes its generator to `*ex`.
///
/// # Safety
/// Each pointer is null or valid.
#[cfg(feature = "capi")]
unsafe fn excitation_init<T: Float>(
    ex: *mut Excitation<T>,
    spec: *const ExcitationSpec<T>,
    abi: u32,
) -> Result<(), i32> {
    check_abi(abi)?;
    // SAFETY: null or valid, as documented.
    let spec = unsafe { spec.as_ref() }.ok_or(code(Invalid::Null))?;
    if ex.is_null() {
        return Err(code(Invalid::Null));
    }
    if !spec.is_valid() {
        return Err(code(Invalid::Value));
    }
    // SAFETY: valid for a write.
    unsafe { ex.write_unaligned(Excitation::new(*spec)) };
    Ok(())
}

/// The status of a result.
#[cfg(feature = "capi")]
fn status(r: Result<(), i32>) -> i32 {
    r.map_or_else(|e| e, |()| TWIP_OK)
}

c_api! {
    /// Sets *ctl to a controller with *constants, its states zero (abi: TWIP_ABI).
    ///
    /// Returns `TWIP_OK`, or writes nothing and returns `TWIP_ERROR_ABI` for a header of
    /// another build, `TWIP_ERROR_NULL`, `TWIP_ERROR_LAW` / `TWIP_ERROR_SWITCHING` for a code
    /// out of range, `TWIP_ERROR_VALUE` for a NaN or an infinity (but a `torque_limit` of
    /// `INFINITY`), a period that is not > 0, a negative limit, or δ ≤ 0 where φ divides by it.
    ///
    /// # Safety
    /// `ctl` is null or points to writable storage of a `twip_controller`; `constants` is null
    /// or points to a `twip_constants`.
    fn twip_controller_init(
        ctl: *mut Controller<f64>,
        constants: *const Constants<f64>,
        abi: u32,
    ) {
        status(unsafe { init(ctl, constants, abi) })
    }

    /// Starts the law on the reading y0 (x1, x3, x5) instead of the first update's.
    ///
    /// # Safety
    /// `ctl` is null or points to storage of a `twip_controller`; `y0` null or 3 doubles.
    fn twip_controller_start(ctl: *mut Controller<f64>, y0: *const [f64; 3]) {
        status((|| {
            let ctl = unsafe { ready(ctl) }?;
            ctl.start(unsafe { finite(y0) }?);
            Ok(())
        })())
    }

    /// Forgets the law's states: the next update starts it again on its reading.
    ///
    /// # Safety
    /// `ctl` is null or points to storage of a `twip_controller`.
    fn twip_controller_reset(ctl: *mut Controller<f64>) {
        status(unsafe { ready(ctl) }.map(|c| *c = Controller::new(*c.constants())))
    }

    /// Writes the torques [T_L, T_R] for reading y to u; the first update starts the law.
    ///
    /// A reading or `seen` that is not finite is refused (`TWIP_ERROR_VALUE`), the state and
    /// `u` as they were.
    ///
    /// # Safety
    /// `ctl` is null or points to storage of a `twip_controller`; `y` null or 3 doubles,
    /// `seen` null or 2, `u` null or 2 writable doubles.
    fn twip_controller_update(
        ctl: *mut Controller<f64>,
        y: *const [f64; 3],
        seen: *const [f64; 2],
        u: *mut [f64; 2],
    ) {
        status(unsafe { update(ctl, y, seen, None, u) })
    }

    /// As twip_controller_update, with this tick's excitation added before the limit.
    ///
    /// The law is told of the excitation (`twip_excitation_next`'s torques): the observer sees
    /// the command sent and the integral's nominal torque includes it, as in the simulated
    /// experiment.
    ///
    /// # Safety
    /// As `twip_controller_update`; `excitation` null or 2 doubles.
    fn twip_controller_update_with(
        ctl: *mut Controller<f64>,
        y: *const [f64; 3],
        seen: *const [f64; 2],
        excitation: *const [f64; 2],
        u: *mut [f64; 2],
    ) {
        status(unsafe { update(ctl, y, seen, Some(excitation), u) })
    }

    /// twip_controller_init in single precision (a Cortex-M4F's FPU).
    ///
    /// # Safety
    /// As `twip_controller_init`, for a `twip_controller_f32` and a `twip_constants_f32`.
    fn twip_controller_f32_init(
        ctl: *mut Controller<f32>,
        constants: *const Constants<f32>,
        abi: u32,
    ) {
        status(unsafe { init(ctl, constants, abi) })
    }

    /// twip_controller_start in single precision.
    ///
    /// # Safety
    /// As `twip_controller_start`, for a `twip_controller_f32` and 3 floats.
    fn twip_controller_f32_start(ctl: *mut Controller<f32>, y0: *const [f32; 3]) {
        status((|| {
            let ctl = unsafe { ready(ctl) }?;
            ctl.start(unsafe { finite(y0) }?);
            Ok(())
        })())
    }

    /// twip_controller_reset in single precision.
    ///
    /// # Safety
    /// As `twip_controller_reset`, for a `twip_controller_f32`.
    fn twip_controller_f32_reset(ctl: *mut Controller<f32>) {
        status(unsafe { ready(ctl) }.map(|c| *c = Controller::new(*c.constants())))
    }

    /// twip_controller_update in single precision.
    ///
    /// # Safety
    /// As `twip_controller_update`, for a `twip_controller_f32` and floats.
    fn twip_controller_f32_update(
        ctl: *mut Controller<f32>,
        y: *const [f32; 3],
        seen: *const [f32; 2],
        u: *mut [f32; 2],
    ) {
        status(unsafe { update(ctl, y, seen, None, u) })
    }

    /// twip_controller_update_with in single precision.
    ///
    /// # Safety
    /// As `twip_controller_update_with`, for a `twip_controller_f32` and floats.
    fn twip_controller_f32_update_with(
        ctl: *mut Controller<f32>,
        y: *const [f32; 3],
        seen: *const [f32; 2],
        excitation: *const [f32; 2],
        u: *mut [f32; 2],
    ) {
        status(unsafe { update(ctl, y, seen, Some(excitation), u) })
    }

    /// Sets *ex to the excitation of *spec, before its first tick (abi: TWIP_ABI).
    ///
    /// An amplitude that is negative or not finite, or a hold of 0 ticks, is refused
    /// (`TWIP_ERROR_VALUE`), nothing written.
    ///
    /// # Safety
    /// `ex` is null or points to writable storage of a `twip_excitation`; `spec` null or a
    /// `twip_excitation_spec`.
    fn twip_excitation_init(
        ex: *mut Excitation<f64>,
        spec: *const ExcitationSpec<f64>,
        abi: u32,
    ) {
        status(unsafe { excitation_init(ex, spec, abi) })
    }

    /// Writes this tick's excitation torques [T_L, T_R] to u (for update_with).
    ///
    /// # Safety
    /// `ex` is null or points to storage of a `twip_excitation`; `u` null or 2 writable
    /// doubles.
    fn twip_excitation_next(ex: *mut Excitation<f64>, u: *mut [f64; 2]) {
        status((|| {
            let ex = unsafe { ready(ex) }?;
            let u = unsafe { u.as_mut() }.ok_or(code(Invalid::Null))?;
            *u = ex.tick();
            Ok(())
        })())
    }

    /// Restarts the excitation's sequence from its seed.
    ///
    /// # Safety
    /// `ex` is null or points to storage of a `twip_excitation`.
    fn twip_excitation_reset(ex: *mut Excitation<f64>) {
        status(unsafe { ready(ex) }.map(|e| e.reset()))
    }

    /// twip_excitation_init in single precision.
    ///
    /// # Safety
    /// As `twip_excitation_init`, for a `twip_excitation_f32`.
    fn twip_excitation_f32_init(
        ex: *mut Excitation<f32>,
        spec: *const ExcitationSpec<f32>,
        abi: u32,
    ) {
        status(unsafe { excitation_init(ex, spec, abi) })
    }

    /// twip_excitation_next in single precision.
    ///
    /// # Safety
    /// As `twip_excitation_next`, for a `twip_excitation_f32` and 2 floats.
    fn twip_excitation_f32_next(ex: *mut Excitation<f32>, u: *mut [f32; 2]) {
        status((|| {
            let ex = unsafe { ready(ex) }?;
            let u = unsafe { u.as_mut() }.ok_or(code(Invalid::Null))?;
            *u = ex.tick();
            Ok(())
        })())
    }

    /// twip_excitation_reset in single precision.
    ///
    /// # Safety
    /// As `twip_excitation_reset`, for a `twip_excitation_f32`.
    fn twip_excitation_f32_reset(ex: *mut Excitation<f32>) {
        status(unsafe { ready(ex) }.map(|e| e.reset()))
    }
}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::*;
    use std::vec::Vec;

    /// The size of one element of C type `ty` (the types the tables use).
    fn c_size(ty: &str) -> usize {
        match ty {
            "double" | "uint64_t" => 8,
            "float" | "uint32_t" => 4,
            "bool" => 1,
            "twip_constants" => core::mem::size_of::<Constants<f64>>(),
            "twip_constants_f32" => core::mem::size_of::<Constants<f32>>(),
            "twip_excitation_spec" => core::mem::size_of::<ExcitationSpec<f64>>(),
            "twip_excitation_spec_f32" => core::mem::size_of::<ExcitationSpec<f32>>(),
            other => panic!("no size for {other}"),
        }
    }

    #[test]
    fn each_struct_table_covers_its_struct_in_order_without_overlap() {
        let mut checked = 0;
        for s in STRUCTS {
            let mut end = 0;
            for f in s.fields {
                assert!(
                    f.offset >= end,
                    "{}.{} overlaps the field before",
                    s.name,
                    f.name
                );
                // Padding before a field is less than its alignment (at most 8 here).
                assert!(
                    f.offset - end < 8,
                    "{}.{}: a gap of {}",
                    s.name,
                    f.name,
                    f.offset - end
                );
                end = f.offset + c_size(f.ty) * f.len.max(1);
                checked += 1;
            }
            assert!(
                end <= s.size && s.size - end < 8,
                "{}: {end} of {}",
                s.name,
                s.size
            );
        }
        assert_eq!(checked, 2 * 5 + 2 * 4 + 2 * 5);
    }

    #[test]
    fn every_entry_point_is_in_the_table_once() {
        let names: [&str; 16] = [
            "twip_controller_init",
            "twip_controller_start",
            "twip_controller_reset",
            "twip_controller_update",
            "twip_controller_update_with",
            "twip_controller_f32_init",
            "twip_controller_f32_start",
            "twip_controller_f32_reset",
            "twip_controller_f32_update",
            "twip_controller_f32_update_with",
            "twip_excitation_init",
            "twip_excitation_next",
            "twip_excitation_reset",
            "twip_excitation_f32_init",
            "twip_excitation_f32_next",
            "twip_excitation_f32_reset",
        ];
        let table: Vec<&str> = FUNCTIONS.iter().map(|f| f.name).collect();
        assert_eq!(table, names);
        // ABI moves with any layout: a different constant's offset is a different hash.
        assert_ne!(ABI, 0);
    }
}
