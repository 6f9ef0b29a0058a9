//! `twip export`: a sampled law's constants for firmware (the `twip-firmware` crate).

use std::path::PathBuf;

use twip::Result;
use twip::io::atomic::check_output;

use crate::choice::{Controller, Format};
use crate::shared::{Done, load_all};

/// `twip export FILE --controller C [--format F] --out FILE`.
#[derive(clap::Args)]
pub struct ExportCmd {
    /// The scenario file (its `[sampling]` period; without one, the law at dt).
    file: PathBuf,
    /// The controller.
    #[arg(long)]
    controller: Controller,
    /// The file format: a Rust `const`, a C header (the structs, the C API, the constants
    /// in f64 and f32), or JSON.
    #[arg(long, default_value = "rust")]
    format: Format,
    /// The file to write.
    #[arg(long)]
    out: PathBuf,
}

/// Runs `twip export`.
pub fn run(cmd: &ExportCmd) -> Result<Done> {
    let (file, out, kind, format) = (
        cmd.file.as_path(),
        cmd.out.as_path(),
        cmd.controller.0,
        cmd.format.0,
    );
    check_output(out, "--out", &[file])?;
    let scenario = load_all(&[file.to_path_buf()], None)?.remove(0);
    let lp = scenario.sampled_loop_of(kind)?;
    let c = lp.controller().constants();
    let about = format!(
        "{} from {}, Tc = {} s{}",
        kind.name(),
        file.display(),
        c.period,
        if scenario.hardware.is_none() {
            " (the scenario has no [sampling]: the law at simulation.dt)"
        } else {
            ""
        }
    );
    let text = twip::io::export::export_text(c, format, &about, scenario.command_unit_suffix());
    twip::io::atomic::write_text(out, &text)?;
    Ok(Done::text(format!("wrote {}\n", out.display())))
}
