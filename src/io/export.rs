//! `twip export`: a sampled law's constants ([`twip_firmware::Constants`]) written for the
//! firmware that runs it, as a Rust `const`, a C header (the `#[repr(C)]` layout with the
//! values filled in and the C API's prototypes) or JSON. Numbers are written in shortest
//! round-trip form, so the firmware's f64 constants are the simulator's bit for bit.

use std::fmt::Write as _;

use twip_firmware::{Constants, Controller, Field, Invalid, Law, Switching};

use crate::error::{Error, Result};

/// The file format of an export.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ExportFormat {
    /// `pub const CONSTANTS: twip_firmware::Constants<f64> = …;`
    Rust,
    /// A C header: the structs, `static const twip_constants TWIP_CONSTANTS`, the C API.
    C,
    /// A JSON object with the same fields.
    Json,
}

impl ExportFormat {
    /// Every format.
    pub const ALL: [ExportFormat; 3] = [ExportFormat::Rust, ExportFormat::C, ExportFormat::Json];

    /// `rust`, `c` or `json`.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            ExportFormat::Rust => "rust",
            ExportFormat::C => "c",
            ExportFormat::Json => "json",
        }
    }

    /// The format called `name` (one of [`ExportFormat::ALL`]'s).
    ///
    /// # Errors
    /// [`Error::InvalidInput`] (`--format`) for another name.
    pub fn from_name(name: &str) -> Result<Self> {
        let name = name.trim();
        Self::ALL
            .into_iter()
            .find(|f| f.name() == name)
            .ok_or_else(|| {
                Error::input(
                    "--format",
                    format!(
                        "unknown format `{name}`; expected one of {}",
                        Self::ALL.map(ExportFormat::name).join(", ")
                    ),
                )
            })
    }
}

/// `snake_case` as `UPPER_SNAKE`.
fn upper(name: &str) -> String {
    name.to_ascii_uppercase()
}

/// A number as a literal of `format` (shortest round trip; infinity spelled out).
fn number(v: f64, format: ExportFormat) -> String {
    match (v.is_infinite(), format) {
        (true, ExportFormat::Rust) => "f64::INFINITY".into(),
        (true, ExportFormat::C) => "INFINITY".into(),
        (true, ExportFormat::Json) => "null".into(),
        _ if v.fract() == 0.0 && v.abs() < 1e15 => format!("{v:.1}"),
        _ => format!("{v:?}"),
    }
}

/// A single-precision C literal: the value rounded as [`Constants::to`] rounds it, in
/// shortest round-trip form with an `f` suffix.
fn number_f32(v: f32) -> String {
    if v.is_infinite() {
        "INFINITY".into()
    } else if v.fract() == 0.0 && v.abs() < 1e7 {
        format!("{v:.1}f")
    } else {
        format!("{v:?}f")
    }
}

/// The value of a field in `format`'s syntax: a scalar, or nested rows; `cell` writes a number.
fn value(field: &Field, values: &[String], format: ExportFormat) -> String {
    let (open, close) = match format {
        ExportFormat::C => ("{", "}"),
        _ => ("[", "]"),
    };
    if !field.matrix {
        return values[0].clone();
    }
    let inner: Vec<String> = values
        .chunks(field.cols)
        .map(|r| format!("{open}{}{close}", r.join(", ")))
        .collect();
    format!("{open}{}{close}", inner.join(", "))
}

/// Each field of `c` (after `law` and `switching`) and its value in `format`'s syntax, each
/// number written by `cell`.
fn field_values<T: Copy>(
    c: &Constants<T>,
    format: ExportFormat,
    cell: impl Fn(T) -> String,
) -> Vec<(&'static str, String)> {
    let mut out = Vec::new();
    c.for_each(|field, values| {
        let cells: Vec<String> = values.iter().map(|&v| cell(v)).collect();
        out.push((field.name, value(field, &cells, format)));
    });
    out
}

/// The C declaration of `twip_constants` (`scalar` = `double`) or `twip_constants_f32`,
/// from [`Constants::FIELDS`].
fn c_struct(scalar: &str, name: &str) -> String {
    let mut out = String::from(
        "typedef struct {\n    uint32_t law;       /* TWIP_LAW_* */\n    uint32_t switching; /* TWIP_SWITCHING_* */\n",
    );
    for f in Constants::<f64>::FIELDS {
        if f.matrix {
            let _ = writeln!(out, "    {scalar} {}[{}][{}];", f.name, f.rows, f.cols);
        } else {
            let _ = writeln!(out, "    {scalar} {};", f.name);
        }
    }
    let _ = writeln!(out, "}} {name};");
    out
}

/// The C declarations of the firmware crate's `#[repr(C)]` types and its C API, the codes
/// from [`Law::ALL`], [`Switching::ALL`] and [`Invalid::ALL`], the sizes from this build's
/// layout (the same on x86-64 and on a Cortex-M, where a double is 8-aligned).
fn c_types() -> String {
    let mut out = String::new();
    let codes = |items: Vec<(String, u32)>| {
        let lines: Vec<String> = items
            .iter()
            .map(|(n, v)| format!("    {n} = {v}"))
            .collect();
        lines.join(",\n")
    };
    let _ = writeln!(
        out,
        "/* twip_firmware::Law: the code in twip_constants.law. */\ntypedef enum {{\n{}\n}} twip_law;\n",
        codes(
            Law::ALL
                .map(|l| (format!("TWIP_LAW_{}", upper(l.name())), l as u32))
                .to_vec()
        )
    );
    let _ = writeln!(
        out,
        "/* twip_firmware::Switching: the code in twip_constants.switching. */\ntypedef enum {{\n{}\n}} twip_switching;\n",
        codes(
            Switching::ALL
                .map(|s| (format!("TWIP_SWITCHING_{}", upper(s.name())), s as u32))
                .to_vec()
        )
    );
    let mut status = vec![("TWIP_OK".to_string(), 0)];
    status.extend(Invalid::ALL.map(|e| (e.c_name().to_string(), e as u32)));
    let _ = writeln!(
        out,
        "/* What twip_controller_init and twip_controller_f32_init return. */\nenum {{\n{}\n}};\n",
        codes(status)
    );
    out.push_str("/* twip_firmware::Constants<f64>: matrices row-major. */\n");
    out.push_str(&c_struct("double", "twip_constants"));
    out.push_str("\n/* twip_firmware::Constants<f32>: the same in single precision. */\n");
    out.push_str(&c_struct("float", "twip_constants_f32"));
    out.push_str(C_CONTROLLERS);
    let sizes = [
        ("twip_constants", size_of::<Constants<f64>>()),
        ("twip_constants_f32", size_of::<Constants<f32>>()),
        ("twip_controller", size_of::<Controller<f64>>()),
        ("twip_controller_f32", size_of::<Controller<f32>>()),
    ];
    out.push_str("\n/* The layouts of twip-firmware's #[repr(C)] types. */\n");
    for (name, size) in sizes {
        let _ = writeln!(
            out,
            "_Static_assert(sizeof({name}) == {size}, \"{name} is not twip-firmware's layout\");"
        );
    }
    out.push_str(C_API);
    out
}

/// The controllers' C structs (opaque: their fields are the law's).
const C_CONTROLLERS: &str = "
/* twip_firmware::Controller<f64>: the constants, (q, z), super-twisting's w, started. */
typedef struct {
    twip_constants c;
    double state[5];
    double twist[2];
    bool started;
} twip_controller;

/* twip_firmware::Controller<f32>. */
typedef struct {
    twip_constants_f32 c;
    float state[5];
    float twist[2];
    bool started;
} twip_controller_f32;
";

/// The C API's prototypes and the excitation's types.
const C_API: &str = "
/* The C API of twip-firmware (feature `capi`; link its static library). init checks the
   constants and returns TWIP_OK, or a TWIP_ERROR_* code and writes nothing. The first update
   starts the law on its reading (start is only needed to start it on another). Null
   pointers are refused (init) or ignored (start, update). */
int twip_controller_init(twip_controller *ctl, const twip_constants *constants);
void twip_controller_start(twip_controller *ctl, const double y0[3]);
void twip_controller_update(twip_controller *ctl, const double y[3], const double seen[2],
                            double u[2]);
int twip_controller_f32_init(twip_controller_f32 *ctl, const twip_constants_f32 *constants);
void twip_controller_f32_start(twip_controller_f32 *ctl, const float y0[3]);
void twip_controller_f32_update(twip_controller_f32 *ctl, const float y[3], const float seen[2],
                                float u[2]);

/* twip_firmware::ExcitationSpec: an identification experiment's PRBS, [excitation] of the
   scenario (hold_ticks = hold / period). Add each tick's torques to the law's command
   before the torque limit. */
typedef struct {
    double sum, difference;
    uint32_t hold_ticks;
    uint64_t seed;
} twip_excitation_spec;

typedef struct {
    float sum, difference;
    uint32_t hold_ticks;
    uint64_t seed;
} twip_excitation_spec_f32;

/* twip_firmware::Excitation: the generator's state (opaque). */
typedef struct {
    twip_excitation_spec spec;
    uint64_t state;
    uint32_t left;
    double value[2];
} twip_excitation;

typedef struct {
    twip_excitation_spec_f32 spec;
    uint64_t state;
    uint32_t left;
    float value[2];
} twip_excitation_f32;

void twip_excitation_init(twip_excitation *ex, const twip_excitation_spec *spec);
void twip_excitation_tick(twip_excitation *ex, double u[2]);
void twip_excitation_f32_init(twip_excitation_f32 *ex, const twip_excitation_spec_f32 *spec);
void twip_excitation_f32_tick(twip_excitation_f32 *ex, float u[2]);
";

/// The constants `c` as a file of `format`; `about` is a line saying where they come from
/// (scenario, controller, period), written as a comment (a `"source"` key in JSON).
#[must_use]
pub fn export_text(c: &Constants<f64>, format: ExportFormat, about: &str) -> String {
    let mut out = String::new();
    let fields = field_values(c, format, |v| number(v, format));
    match format {
        ExportFormat::Rust => {
            let _ = writeln!(out, "// Written by `twip export`: {about}.");
            let _ = writeln!(
                out,
                "pub const CONSTANTS: twip_firmware::Constants<f64> = twip_firmware::Constants {{"
            );
            let _ = writeln!(out, "    law: twip_firmware::Law::{:?},", c.law);
            let _ = writeln!(
                out,
                "    switching: twip_firmware::Switching::{:?},",
                c.switching
            );
            for (name, v) in &fields {
                let _ = writeln!(out, "    {name}: {v},");
            }
            let _ = writeln!(out, "}};");
        }
        ExportFormat::C => {
            let _ = writeln!(out, "/* Written by `twip export`: {about}. */");
            let _ = writeln!(out, "#ifndef TWIP_CONSTANTS_H\n#define TWIP_CONSTANTS_H\n");
            let _ = writeln!(
                out,
                "#include <math.h>\n#include <stdbool.h>\n#include <stdint.h>\n"
            );
            out.push_str(&c_types());
            let head = format!(
                "    TWIP_LAW_{},\n    TWIP_SWITCHING_{},\n",
                upper(c.law.name()),
                upper(c.switching.name())
            );
            let cells: Vec<String> = fields
                .iter()
                .map(|(name, v)| format!("    /* {name} */ {v}"))
                .collect();
            let _ = writeln!(
                out,
                "\nstatic const twip_constants TWIP_CONSTANTS = {{\n{head}{}\n}};",
                cells.join(",\n")
            );
            let cells: Vec<String> = field_values(&c.to::<f32>(), format, number_f32)
                .iter()
                .map(|(name, v)| format!("    /* {name} */ {v}"))
                .collect();
            let _ = writeln!(
                out,
                "\n/* The same rounded to single precision (Constants::to::<f32>()). */\nstatic const twip_constants_f32 TWIP_CONSTANTS_F32 = {{\n{head}{}\n}};\n\n#endif",
                cells.join(",\n")
            );
        }
        ExportFormat::Json => {
            let mut items = vec![
                format!("  \"source\": {}", serde_json::Value::from(about)),
                format!("  \"law\": \"{:?}\"", c.law),
                format!("  \"switching\": \"{:?}\"", c.switching),
            ];
            for (name, v) in &fields {
                items.push(format!("  \"{name}\": {v}"));
            }
            let _ = writeln!(out, "{{\n{}\n}}", items.join(",\n"));
        }
    }
    out
}
