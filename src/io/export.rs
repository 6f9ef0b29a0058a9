//! `twip export`: a sampled law's constants ([`twip_firmware::Constants`]) written for the
//! firmware that runs it, as a Rust `const`, a C header (the `#[repr(C)]` layout with the
//! values filled in and the C API's prototypes) or JSON. Numbers are written in shortest
//! round-trip form, so the firmware's f64 constants are the simulator's bit for bit.

use std::fmt::Write as _;

use twip_firmware::{Constants, Field};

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

crate::names::closed_set!(ExportFormat, "format");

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

/// The constants `c` as a file of `format`; `about` is a line saying where they come from
/// (scenario, controller, period), written as a comment (a `"source"` key in JSON). A law
/// whose command is not a torque says its unit (`unit`: `V`, `rad/s`) in a comment after it
/// (a `"command_unit"` key in JSON); a torque law's file is as it always was.
#[must_use]
pub fn export_text(
    c: &Constants<f64>,
    format: ExportFormat,
    about: &str,
    unit: Option<&str>,
) -> String {
    let mut out = String::new();
    let unit_note = unit.map(|u| {
        let helper = if u == "V" {
            "; twip_firmware::duty_for_voltage turns volts into a PWM duty"
        } else {
            ""
        };
        format!(
            "The law's command u and torque_limit are in {u}, not N·m (docs/actuators.md){helper}."
        )
    });
    let fields = field_values(c, format, |v| number(v, format));
    match format {
        ExportFormat::Rust => {
            let _ = writeln!(out, "// Written by `twip export`: {about}.");
            if let Some(n) = &unit_note {
                let _ = writeln!(out, "// {n}");
            }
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
            if let Some(n) = &unit_note {
                let _ = writeln!(out, "/* {n} */");
            }
            let _ = writeln!(out, "#ifndef TWIP_CONSTANTS_H\n#define TWIP_CONSTANTS_H\n");
            let _ = writeln!(
                out,
                "#include <math.h>\n#include <stdbool.h>\n#include <stdint.h>\n"
            );
            out.push_str(&crate::io::c_header::api_header());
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
            let mut items = vec![format!("  \"source\": {}", serde_json::Value::from(about))];
            if let Some(u) = unit {
                items.push(format!(
                    "  \"command_unit\": {}",
                    serde_json::Value::from(u)
                ));
            }
            items.extend([
                format!("  \"law\": \"{:?}\"", c.law),
                format!("  \"switching\": \"{:?}\"", c.switching),
            ]);
            for (name, v) in &fields {
                items.push(format!("  \"{name}\": {v}"));
            }
            let _ = writeln!(out, "{{\n{}\n}}", items.join(",\n"));
        }
    }
    out
}
