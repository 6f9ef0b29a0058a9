//! The C API's tables: each parameter type's C spelling ([`CArg`]), the entry points'
//! descriptions ([`CFunction`], filled by `c_api!` in the parent module), the `#[repr(C)]`
//! structs' fields with their offsets ([`STRUCTS`]), and the build's [`ABI`] hashed from all
//! of them.

use super::FUNCTIONS;
use crate::{Constants, Controller, Excitation, ExcitationSpec};

/// A parameter's C type.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CType {
    /// A value of the named C type.
    Value(&'static str),
    /// A pointer to the named C type: `const` or not, to one value (`len` 0: `T *p`) or to an
    /// array of `len` (`T p[len]`).
    Pointer {
        /// The C type pointed to.
        to: &'static str,
        /// Whether it is `const`.
        constant: bool,
        /// The array's length; 0 for a pointer to one value.
        len: usize,
    },
}

/// The C type of a Rust parameter type of the C API. Each type an entry point takes has its
/// impl here: a parameter of another type does not compile.
pub trait CArg {
    /// Its C type.
    const C: CType;
}

macro_rules! c_args {
    ($( $t:ty => $c:expr, )*) => { $( impl CArg for $t { const C: CType = $c; } )* };
}

const fn to(to: &'static str, len: usize) -> CType {
    CType::Pointer {
        to,
        constant: true,
        len,
    }
}

const fn out(to: &'static str, len: usize) -> CType {
    CType::Pointer {
        to,
        constant: false,
        len,
    }
}

c_args! {
    u32 => CType::Value("uint32_t"),
    *mut Controller<f64> => out("twip_controller", 0),
    *mut Controller<f32> => out("twip_controller_f32", 0),
    *const Constants<f64> => to("twip_constants", 0),
    *const Constants<f32> => to("twip_constants_f32", 0),
    *mut Excitation<f64> => out("twip_excitation", 0),
    *mut Excitation<f32> => out("twip_excitation_f32", 0),
    *const ExcitationSpec<f64> => to("twip_excitation_spec", 0),
    *const ExcitationSpec<f32> => to("twip_excitation_spec_f32", 0),
    *const [f64; 3] => to("double", 3),
    *const [f32; 3] => to("float", 3),
    *const [f64; 2] => to("double", 2),
    *const [f32; 2] => to("float", 2),
    *mut [f64; 2] => out("double", 2),
    *mut [f32; 2] => out("float", 2),
}

/// One entry point: its name, its doc (the header's comment) and its parameters. Every entry
/// point returns an `int32_t` status.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CFunction {
    /// The C name.
    pub name: &'static str,
    /// What it does (the doc comment's first paragraph).
    pub doc: &'static str,
    /// Each parameter's name and C type.
    pub params: &'static [(&'static str, CType)],
}

/// One field of a C struct: its name, C type, array length (0 for one value) and offset.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CField {
    /// The name.
    pub name: &'static str,
    /// The C type of one element.
    pub ty: &'static str,
    /// The array's length, 0 for a single value.
    pub len: usize,
    /// The offset in the struct \[bytes\] (from `offset_of!`).
    pub offset: usize,
}

impl CField {
    /// A field.
    #[must_use]
    pub const fn new(name: &'static str, ty: &'static str, len: usize, offset: usize) -> Self {
        CField {
            name,
            ty,
            len,
            offset,
        }
    }
}

/// A `#[repr(C)]` struct as C declares it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CStruct {
    /// The C name.
    pub name: &'static str,
    /// What it is.
    pub doc: &'static str,
    /// `sizeof` \[bytes\].
    pub size: usize,
    /// Its fields in memory order.
    pub fields: &'static [CField],
}

macro_rules! controller_table {
    ($t:ty, $name:literal, $constants:literal, $float:literal) => {
        CStruct {
            name: $name,
            doc: "twip_firmware::Controller: the constants, (q, z), super-twisting's w, \
                  started (opaque; made by init).",
            size: core::mem::size_of::<Controller<$t>>(),
            fields: &[
                CField::new(
                    "ready",
                    "uint32_t",
                    0,
                    core::mem::offset_of!(Controller<$t>, ready),
                ),
                CField::new("c", $constants, 0, core::mem::offset_of!(Controller<$t>, c)),
                CField::new(
                    "state",
                    $float,
                    5,
                    core::mem::offset_of!(Controller<$t>, state),
                ),
                CField::new(
                    "twist",
                    $float,
                    2,
                    core::mem::offset_of!(Controller<$t>, twist),
                ),
                CField::new(
                    "started",
                    "bool",
                    0,
                    core::mem::offset_of!(Controller<$t>, started),
                ),
            ],
        }
    };
}

/// The structs after the constants (whose fields are [`Constants::FIELDS`]), in the header's
/// order.
pub const STRUCTS: [CStruct; 6] = {
    let [spec, spec32, ex, ex32] = EXCITATION_STRUCTS;
    [
        controller_table!(f64, "twip_controller", "twip_constants", "double"),
        controller_table!(f32, "twip_controller_f32", "twip_constants_f32", "float"),
        spec,
        spec32,
        ex,
        ex32,
    ]
};

/// FNV-1a of `bytes`, continuing from `h`.
const fn fnv(mut h: u32, bytes: &[u8]) -> u32 {
    let mut i = 0;
    while i < bytes.len() {
        h ^= bytes[i] as u32;
        h = h.wrapping_mul(0x0100_0193);
        i += 1;
    }
    h
}

/// `n`'s bytes hashed on.
const fn fnv_n(h: u32, n: usize) -> u32 {
    fnv(h, &(n as u64).to_le_bytes())
}

/// The ABI of this build: a hash of the crate's version, every struct's name, size and
/// fields' names and offsets, the constants' fields, and every entry point's name and
/// parameters. The header defines `TWIP_ABI` as this number and every init takes it: a header
/// of another build (another version, another layout) gets `TWIP_ERROR_ABI`.
pub const ABI: u32 = {
    let mut h = fnv(0x811c_9dc5, env!("CARGO_PKG_VERSION").as_bytes());
    let mut i = 0;
    while i < STRUCTS.len() {
        let s = &STRUCTS[i];
        h = fnv_n(fnv(h, s.name.as_bytes()), s.size);
        let mut j = 0;
        while j < s.fields.len() {
            let f = &s.fields[j];
            h = fnv_n(fnv(fnv(h, f.name.as_bytes()), f.ty.as_bytes()), f.offset);
            j += 1;
        }
        i += 1;
    }
    let fields = Constants::<f64>::FIELDS;
    let mut k = 0;
    while k < fields.len() {
        let f = &fields[k];
        h = fnv_n(fnv_n(fnv(h, f.name.as_bytes()), f.offset_f64), f.offset_f32);
        k += 1;
    }
    let mut n = 0;
    while n < FUNCTIONS.len() {
        let f = &FUNCTIONS[n];
        h = fnv(h, f.name.as_bytes());
        let mut p = 0;
        while p < f.params.len() {
            h = fnv(h, f.params[p].0.as_bytes());
            h = match f.params[p].1 {
                CType::Value(t) => fnv(h, t.as_bytes()),
                CType::Pointer { to, constant, len } => {
                    fnv_n(fnv(fnv(h, to.as_bytes()), &[constant as u8]), len)
                }
            };
            p += 1;
        }
        n += 1;
    }
    h
};

/// The C layouts of the excitation's types (the generated header asserts every offset).
const EXCITATION_STRUCTS: [CStruct; 4] = {
    use core::mem::{offset_of, size_of};
    macro_rules! spec_table {
        ($t:ty, $name:literal, $float:literal) => {
            CStruct {
                name: $name,
                doc: "twip_firmware::ExcitationSpec: an identification experiment's PRBS, \
                      [excitation] of the scenario (hold_ticks = hold / period).",
                size: size_of::<ExcitationSpec<$t>>(),
                fields: &[
                    CField::new("sum", $float, 0, offset_of!(ExcitationSpec<$t>, sum)),
                    CField::new(
                        "difference",
                        $float,
                        0,
                        offset_of!(ExcitationSpec<$t>, difference),
                    ),
                    CField::new(
                        "hold_ticks",
                        "uint32_t",
                        0,
                        offset_of!(ExcitationSpec<$t>, hold_ticks),
                    ),
                    CField::new("seed", "uint64_t", 0, offset_of!(ExcitationSpec<$t>, seed)),
                ],
            }
        };
    }
    macro_rules! generator_table {
        ($t:ty, $name:literal, $spec:literal, $float:literal) => {
            CStruct {
                name: $name,
                doc: "twip_firmware::Excitation: the generator's state (opaque; made by init).",
                size: size_of::<Excitation<$t>>(),
                fields: &[
                    CField::new("ready", "uint32_t", 0, offset_of!(Excitation<$t>, ready)),
                    CField::new("spec", $spec, 0, offset_of!(Excitation<$t>, spec)),
                    CField::new("state", "uint64_t", 0, offset_of!(Excitation<$t>, state)),
                    CField::new("left", "uint32_t", 0, offset_of!(Excitation<$t>, left)),
                    CField::new("value", $float, 2, offset_of!(Excitation<$t>, value)),
                ],
            }
        };
    }
    [
        spec_table!(f64, "twip_excitation_spec", "double"),
        spec_table!(f32, "twip_excitation_spec_f32", "float"),
        generator_table!(f64, "twip_excitation", "twip_excitation_spec", "double"),
        generator_table!(
            f32,
            "twip_excitation_f32",
            "twip_excitation_spec_f32",
            "float"
        ),
    ]
};
