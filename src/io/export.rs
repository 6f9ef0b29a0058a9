//! `twip export`: a sampled law's constants ([`twip_firmware::Constants`]) written for the
//! firmware that runs it, as a Rust `const`, a C header (the `#[repr(C)]` layout with the
//! values filled in and the C API's prototypes) or JSON. Numbers are written in shortest
//! round-trip form, so the firmware's f64 constants are the simulator's bit for bit.

use std::fmt::Write as _;

use twip_firmware::{Constants, Law, Switching};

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
    /// `rust`, `c` or `json`.
    ///
    /// # Errors
    /// [`Error::InvalidInput`] (`--format`) for another name.
    pub fn from_name(name: &str) -> Result<Self> {
        match name.trim() {
            "rust" => Ok(ExportFormat::Rust),
            "c" => Ok(ExportFormat::C),
            "json" => Ok(ExportFormat::Json),
            other => Err(Error::input(
                "--format",
                format!("unknown format `{other}`; expected rust, c or json"),
            )),
        }
    }
}

fn law_name(l: Law) -> &'static str {
    match l {
        Law::Ismc => "Ismc",
        Law::IsmcAntiwindup => "IsmcAntiwindup",
        Law::Smc => "Smc",
        Law::SuperTwisting => "SuperTwisting",
        Law::StateFeedback => "StateFeedback",
    }
}

fn switching_name(s: Switching) -> &'static str {
    match s {
        Switching::BoundaryLayer => "BoundaryLayer",
        Switching::Sign => "Sign",
        Switching::Tanh => "Tanh",
    }
}

/// `UpperCamel` as `UPPER_SNAKE`.
fn upper_snake(name: &str) -> String {
    let mut out = String::new();
    for (i, ch) in name.chars().enumerate() {
        if ch.is_uppercase() && i > 0 {
            out.push('_');
        }
        out.push(ch.to_ascii_uppercase());
    }
    out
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

/// The fields of the constants in order: name and its rows of numbers (scalars as one 1×1).
fn fields(c: &Constants<f64>) -> Vec<(&'static str, Vec<Vec<f64>>)> {
    fn m<const R: usize, const C: usize>(a: &[[f64; C]; R]) -> Vec<Vec<f64>> {
        a.iter().map(|r| r.to_vec()).collect()
    }
    vec![
        ("k", m(&c.k)),
        ("g", m(&c.g)),
        ("gb_inv", m(&c.gb_inv)),
        ("fy", m(&c.fy)),
        ("f1", m(&c.f1)),
        ("l1", m(&c.l1)),
        ("phi", m(&c.phi)),
        ("gamma", m(&c.gamma)),
        ("mu", vec![vec![c.mu]]),
        ("k_s", vec![vec![c.k_s]]),
        ("delta", vec![vec![c.delta]]),
        ("st_k1", vec![vec![c.st_k1]]),
        ("st_k2", vec![vec![c.st_k2]]),
        ("period", vec![vec![c.period]]),
        ("torque_limit", vec![vec![c.torque_limit]]),
        ("flush_below", vec![vec![c.flush_below]]),
    ]
}

/// The value of a field in `format`'s syntax: a scalar, or nested rows.
fn value(rows: &[Vec<f64>], format: ExportFormat, scalar: bool) -> String {
    let (open, close) = match format {
        ExportFormat::C => ("{", "}"),
        _ => ("[", "]"),
    };
    if scalar {
        return number(rows[0][0], format);
    }
    let inner: Vec<String> = rows
        .iter()
        .map(|r| {
            let cells: Vec<String> = r.iter().map(|&v| number(v, format)).collect();
            format!("{open}{}{close}", cells.join(", "))
        })
        .collect();
    format!("{open}{}{close}", inner.join(", "))
}

/// The C declarations of the firmware crate's `#[repr(C)]` types and its C API.
const C_TYPES: &str = "typedef enum {
    TWIP_LAW_ISMC = 0,
    TWIP_LAW_ISMC_ANTIWINDUP = 1,
    TWIP_LAW_SMC = 2,
    TWIP_LAW_SUPER_TWISTING = 3,
    TWIP_LAW_STATE_FEEDBACK = 4
} twip_law;

typedef enum {
    TWIP_SWITCHING_BOUNDARY_LAYER = 0,
    TWIP_SWITCHING_SIGN = 1,
    TWIP_SWITCHING_TANH = 2
} twip_switching;

/* twip_firmware::Constants<f64>: matrices row-major. */
typedef struct {
    twip_law law;
    twip_switching switching;
    double k[2][6];
    double g[2][6];
    double gb_inv[2][2];
    double fy[6][3];
    double f1[6][3];
    double l1[3][3];
    double phi[5][5];
    double gamma[5][7];
    double mu, k_s, delta, st_k1, st_k2, period, torque_limit, flush_below;
} twip_constants;

/* twip_firmware::Controller<f64>: the constants, (q, z) and super-twisting's w. */
typedef struct {
    twip_constants c;
    double state[5];
    double twist[2];
} twip_controller;

/* The C API of twip-firmware (feature `capi`; link its static library). */
void twip_controller_init(twip_controller *ctl, const twip_constants *constants);
void twip_controller_start(twip_controller *ctl, const double y0[3]);
void twip_controller_update(twip_controller *ctl, const double y[3], const double seen[2],
                            double u[2]);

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
    let fields = fields(c);
    match format {
        ExportFormat::Rust => {
            let _ = writeln!(out, "// Written by `twip export`: {about}.");
            let _ = writeln!(
                out,
                "pub const CONSTANTS: twip_firmware::Constants<f64> = twip_firmware::Constants {{"
            );
            let _ = writeln!(out, "    law: twip_firmware::Law::{},", law_name(c.law));
            let _ = writeln!(
                out,
                "    switching: twip_firmware::Switching::{},",
                switching_name(c.switching)
            );
            for (name, rows) in &fields {
                let scalar = rows.len() == 1 && rows[0].len() == 1;
                let _ = writeln!(out, "    {name}: {},", value(rows, format, scalar));
            }
            let _ = writeln!(out, "}};");
        }
        ExportFormat::C => {
            let _ = writeln!(out, "/* Written by `twip export`: {about}. */");
            let _ = writeln!(out, "#ifndef TWIP_CONSTANTS_H\n#define TWIP_CONSTANTS_H\n");
            let _ = writeln!(out, "#include <math.h>\n#include <stdint.h>\n");
            out.push_str(C_TYPES);
            let _ = writeln!(out, "\nstatic const twip_constants TWIP_CONSTANTS = {{");
            let _ = writeln!(out, "    TWIP_LAW_{},", upper_snake(law_name(c.law)));
            let _ = writeln!(
                out,
                "    TWIP_SWITCHING_{},",
                upper_snake(switching_name(c.switching))
            );
            let cells: Vec<String> = fields
                .iter()
                .map(|(name, rows)| {
                    let scalar = rows.len() == 1 && rows[0].len() == 1;
                    format!("    /* {name} */ {}", value(rows, format, scalar))
                })
                .collect();
            let _ = writeln!(out, "{}\n}};\n\n#endif", cells.join(",\n"));
        }
        ExportFormat::Json => {
            let mut items = vec![
                format!("  \"source\": {}", serde_json::Value::from(about)),
                format!("  \"law\": \"{}\"", law_name(c.law)),
                format!("  \"switching\": \"{}\"", switching_name(c.switching)),
            ];
            for (name, rows) in &fields {
                let scalar = rows.len() == 1 && rows[0].len() == 1;
                items.push(format!("  \"{name}\": {}", value(rows, format, scalar)));
            }
            let _ = writeln!(out, "{{\n{}\n}}", items.join(",\n"));
        }
    }
    out
}
