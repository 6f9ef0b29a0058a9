//! `twip`: the command-line simulator. A thin layer over the `twip` library.

use std::fmt::Write as _;
use std::io::{IsTerminal, Write as _};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::{Parser, Subcommand, ValueEnum};

use twip::batch::{OutputOptions, RunResult, run_all_with_progress};
use twip::output::index_rows;
use twip::paper::load_dir;
use twip::scenario::Scenario;
use twip::{Error, Result};

/// Simulate the observer-based ISMC of a two-wheeled inverted pendulum and reproduce the
/// paper's tables.
#[derive(Parser)]
#[command(name = "twip", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Clone, Copy, ValueEnum)]
enum PaperDesign {
    /// The decoupled gain derived from the paper's poles (REPRODUCTION.md §2).
    Decoupled,
    /// The paper's own gain K_paper, recovered from its published numbers (REPRODUCTION.md §2b).
    Recovered,
}

#[derive(Subcommand)]
enum Command {
    /// Run scenario files; write traces and indices, print the indices.
    Run {
        /// Scenario files (TOML); see configs/README.md.
        #[arg(required = true)]
        files: Vec<PathBuf>,
        /// Output folder.
        #[arg(long, default_value = "out")]
        out: PathBuf,
        /// Keep every N-th sample in the traces.
        #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u64).range(1..))]
        every: u64,
    },
    /// Run the paper's four scenarios and print Tables 2–4 beside the paper's.
    Paper {
        /// Output folder.
        #[arg(long, default_value = "out")]
        out: PathBuf,
        /// Which gain the embedded scenarios use.
        #[arg(
            long,
            value_enum,
            default_value = "decoupled",
            conflicts_with = "configs"
        )]
        design: PaperDesign,
        /// Run the tables over DIR/{regulation,continuous,constant,parameter}.toml instead.
        #[arg(long, value_name = "DIR")]
        configs: Option<PathBuf>,
        /// Keep every N-th sample in the traces.
        #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u64).range(1..))]
        every: u64,
    },
    /// Print the linear model and the design (A, B, eigenvalues, ranks, K, L1, Aq, G).
    Design {
        /// A scenario file (default: the paper's design).
        file: Option<PathBuf>,
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
    },
}

fn progress_printer() -> impl Fn(usize, usize, &RunResult) + Sync {
    let show = std::io::stderr().is_terminal();
    move |done, total, r| {
        if show {
            eprint!(
                "\r\x1b[2K[{done}/{total}] {}/{}: {}",
                r.scenario,
                r.controller.name(),
                r.summary.outcome
            );
            if done == total {
                eprintln!();
            }
        }
    }
}

fn options(out: &Path, every: u64) -> OutputOptions {
    OutputOptions {
        dir: Some(out.to_path_buf()),
        every: usize::try_from(every).unwrap_or(usize::MAX),
    }
}

fn cmd_run(files: &[PathBuf], out: &Path, every: u64) -> Result<String> {
    // Every file is read and validated before anything runs or is written.
    let scenarios: Vec<Scenario> = files
        .iter()
        .map(|f| Scenario::load(f))
        .collect::<Result<_>>()?;
    let results =
        run_all_with_progress(&scenarios, &options(out, every), &[], &progress_printer())?;
    let mut text = String::new();
    let _ = writeln!(
        text,
        "{:<14} {:<15} {:<6} {:>11} {:>11} {:>11} {:>11} {:>9} {:>9}  outcome",
        "scenario", "controller", "output", "ITSE", "ITAE", "ISE", "IAE", "t_s [s]", "|u|max"
    );
    for r in &results {
        for row in index_rows(&r.scenario, r.controller, &r.summary) {
            let _ = writeln!(
                text,
                "{:<14} {:<15} {:<6} {:>11.5} {:>11.5} {:>11.5} {:>11.5} {:>9} {:>9.3}  {}",
                row.scenario,
                row.controller,
                row.output,
                row.itse,
                row.itae,
                row.ise,
                row.iae,
                row.settling_time.map_or("-".into(), |t| format!("{t:.3}")),
                row.peak_torque,
                row.outcome
            );
        }
    }
    let _ = writeln!(
        text,
        "\nwrote {}/<scenario>/trace_<controller>.csv and indices.csv",
        out.display()
    );
    Ok(text)
}

fn cmd_paper(
    out: &Path,
    design: PaperDesign,
    configs: Option<&Path>,
    every: u64,
) -> Result<String> {
    let (scenarios, label) = match (configs, design) {
        (Some(dir), _) => (
            load_dir(dir)?,
            format!("scenario files in {}", dir.display()),
        ),
        (None, PaperDesign::Decoupled) => {
            let d = twip::paper::PaperDesign::Decoupled;
            (d.scenarios()?, d.label().to_string())
        }
        (None, PaperDesign::Recovered) => {
            let d = twip::paper::PaperDesign::Recovered;
            (d.scenarios()?, d.label().to_string())
        }
    };
    let opts = options(out, every);
    std::fs::create_dir_all(out).map_err(|source| Error::Io {
        path: out.to_path_buf(),
        source,
    })?;
    let report =
        twip::paper::run_paper_with_progress(&scenarios, &opts, &label, &progress_printer())?;
    let written = report.write(out)?;
    let mut text = report.to_markdown();
    text.push('\n');
    for p in written {
        let _ = writeln!(text, "wrote {}", p.display());
    }
    Ok(text)
}

fn cmd_design(file: Option<&Path>, json: bool) -> Result<String> {
    let design = match file {
        Some(f) => Scenario::load(f)?.design,
        None => twip::design::Design::new(twip::design::DesignSpec::default())?,
    };
    let summary = design.summary()?;
    if json {
        let text = serde_json::to_string_pretty(&summary)
            .map_err(|e| Error::Numerical(format!("JSON encoding: {e}")))?;
        Ok(text + "\n")
    } else {
        Ok(summary.to_text())
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match &cli.command {
        Command::Run { files, out, every } => cmd_run(files, out, *every),
        Command::Paper {
            out,
            design,
            configs,
            every,
        } => cmd_paper(out, *design, configs.as_deref(), *every),
        Command::Design { file, json } => cmd_design(file.as_deref(), *json),
    };
    match result {
        Ok(text) => {
            let mut stdout = std::io::stdout().lock();
            match stdout
                .write_all(text.as_bytes())
                .and_then(|()| stdout.flush())
            {
                // A closed pipe (`twip paper | head`) is the reader's choice, not a failure.
                Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => {
                    eprintln!("twip: error: writing to standard output: {e}");
                    ExitCode::FAILURE
                }
                _ => ExitCode::SUCCESS,
            }
        }
        Err(e) => {
            eprintln!("twip: error: {e}");
            ExitCode::FAILURE
        }
    }
}
