//! `twip`: the command-line simulator. A thin layer over the `twip` library.

use std::fmt::Write as _;
use std::io::{IsTerminal, Write as _};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::{Parser, Subcommand, ValueEnum};

use twip::batch::{OutputOptions, RunResult, run_all_with_progress, scenario_files};
use twip::io::atomic::{check_output, check_output_dir};
use twip::ismc::ControllerKind;
use twip::paper::load_dir;
use twip::scenario::Scenario;
use twip::study::compare::index_table;
use twip::study::figures::plot_dir;
use twip::sweep::SweepReport;
use twip::{Error, Result};

mod exit;
mod identify;
mod sweep;
mod tune;

use sweep::{KEY_PATHS, SweepCmd};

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
    /// The decoupled gain derived from the paper's poles (docs/reproduction.md §2).
    Decoupled,
    /// The paper's own gain K_paper, recovered from its published numbers (docs/reproduction.md §2b).
    Recovered,
}

#[derive(Subcommand)]
// One value per process: the size of the sweep variant does not matter.
#[allow(clippy::large_enum_variant)]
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
        /// Allow up to N steps per run (overrides simulation.max_steps; default 10^8; above
        /// 2^53, 2^53).
        #[arg(long, value_name = "N", value_parser = clap::value_parser!(u64).range(1..))]
        max_steps: Option<u64>,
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
        /// Also draw Fig. 5–9 and per-scenario figures (SVG) and write DIR/report.md.
        #[arg(long)]
        plots: bool,
    },
    /// Draw SVG figures from the traces under DIR (as written by `run` or `paper`).
    Plot {
        /// The output folder of an earlier run.
        #[arg(default_value = "out")]
        dir: PathBuf,
    },
    /// Run one scenario over a grid of values and/or Monte-Carlo samples, in parallel; or
    /// bisect for the value at which each controller stops holding; or merge shards.
    #[command(
        args_conflicts_with_subcommands = true,
        subcommand_negates_reqs = true,
        after_help = KEY_PATHS
    )]
    Sweep(SweepCmd),
    /// Write a sampled law's constants for firmware (the `twip-firmware` crate): a Rust
    /// `const`, a C header with the C API, or JSON, for the scenario's design and period.
    Export {
        /// The scenario file (its `[sampling]` period; without one, the law at dt).
        file: PathBuf,
        /// The controller: ismc, ismc_antiwindup, smc, super_twisting, state_feedback, lqr.
        #[arg(long)]
        controller: String,
        /// rust, c or json.
        #[arg(long, default_value = "rust")]
        format: String,
        /// The file to write.
        #[arg(long)]
        out: PathBuf,
    },
    /// Stability margins of each linear loop at the plant input (one wheel broken, the other
    /// closed): gain (low and high), phase, crossover, delay and disk margins; continuous, or
    /// sampled as the scenario's [sampling] runs it (ZOH plant, the delay as whole periods).
    /// The ISMC family is linearised inside its boundary layer.
    Margins {
        /// The scenario file.
        file: PathBuf,
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
        /// Also draw the Bode diagram, the margins marked, to FILE (SVG).
        #[arg(long, value_name = "FILE")]
        plot: Option<PathBuf>,
    },
    /// Search the design (poles, observer poles; μ, k, δ for the ISMC family; Q and R for the
    /// LQR) for the scenario's own hardware with a particle swarm, and write the scenario with
    /// the tuned [design]. Default objective (itse), hard goals first: upright in every one of
    /// M = 20 Monte-Carlo samples (±20 % on every parameter but g, 2 × the judged --spread),
    /// the torque's mean variation and power above 10 Hz at most 0.95 × the untuned design's,
    /// a disk margin ≥ 0.6 and a delay margin ≥ 20 ms, and each observer pole no faster than
    /// the sensor allows (the noise of reading i, √(noise² + quantum²/12), through velocity
    /// i's estimate and the untuned gain on it, at most 10 % of the torque limit: ω_i ≤
    /// 0.1·u_max/(|K_i|·σ_i), and 60 rad/s); then the least mean ITSE of the pitch plus 0.005
    /// × that of position and yaw. Never worse than the untuned design. Then both are judged
    /// on 50 held-out samples (±10 %, a seed the search never saw). --front writes the
    /// trade-off front; --from-front writes one of its rows. Reproducible for a --seed at any
    /// thread count.
    Tune(tune::TuneCmd),
    /// Fit the robot's own parameters to its log (a prediction-error method: an extended
    /// Kalman filter of the robot, Levenberg–Marquardt), with 95 % intervals, and write the
    /// robot's scenario. Keys the log cannot determine are reported `identifiable: no`, with
    /// the combination it does determine.
    Identify(identify::IdentifyCmd),
    /// Print the linear model and the design (A, B, eigenvalues, ranks, K, L1, Aq, G).
    Design {
        /// A scenario file (default: the paper's design).
        file: Option<PathBuf>,
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
    },
}

/// What a command printed, and its exit status.
pub struct Done {
    text: String,
    /// [`exit::OK`], [`exit::DIVERGED`] or [`exit::NON_MONOTONE`].
    status: u8,
}

impl Done {
    fn text(text: String) -> Self {
        Done {
            text,
            status: exit::OK,
        }
    }

    fn from_runs(text: String, runs: &[RunResult]) -> Self {
        let diverged = runs
            .iter()
            .any(|r| matches!(r.summary.outcome, twip::sim::Outcome::NonFinite { .. }));
        Done {
            text,
            status: if diverged { exit::DIVERGED } else { exit::OK },
        }
    }

    /// A sweep's report: status 3 when a run diverged, 4 when a limit's checks found holding
    /// not monotone (unless that is allowed).
    fn from_report(report: &SweepReport, allow_non_monotone: bool) -> Self {
        let status = if report.summaries.iter().any(|s| s.diverged > 0) {
            exit::DIVERGED
        } else if !allow_non_monotone && report.limits.iter().any(|l| !l.is_monotone()) {
            exit::NON_MONOTONE
        } else {
            exit::OK
        };
        Done {
            text: report.to_text(),
            status,
        }
    }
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

/// The scenario files, each read and validated before anything runs; a note on stderr for a
/// file whose `name` sends its outputs to a folder not named after it.
pub fn load_all(files: &[PathBuf], max_steps: Option<u64>) -> Result<Vec<Scenario>> {
    for f in files {
        twip::io::atomic::protect_input(f);
    }
    // A count above 2^53 is past what an f64 (and a TOML integer) holds exactly, and past
    // any run's length: it counts as 2^53.
    let overrides: Vec<(String, f64)> = max_steps
        .map(|n| ("simulation.max_steps".to_string(), n.min(1 << 53) as f64))
        .into_iter()
        .collect();
    let scenarios: Vec<Scenario> = files
        .iter()
        .map(|f| {
            Scenario::load_with(f, &overrides)
                .map_err(|e| e.with_flag(|_| Some("--max-steps".into())))
        })
        .collect::<Result<_>>()?;
    for (f, s) in files.iter().zip(&scenarios) {
        let stem = f.file_stem().and_then(|s| s.to_str()).unwrap_or("");
        if stem != s.name {
            eprintln!(
                "twip: note: {} has name = {:?}: its outputs go to <out>/{}/, not <out>/{stem}/",
                f.display(),
                s.name,
                s.name
            );
        }
    }
    Ok(scenarios)
}

fn cmd_run(files: &[PathBuf], out: &Path, every: u64, max_steps: Option<u64>) -> Result<Done> {
    let inputs: Vec<&Path> = files.iter().map(PathBuf::as_path).collect();
    check_output_dir(out, "--out", &inputs)?;
    let scenarios = load_all(files, max_steps)?;
    let results =
        run_all_with_progress(&scenarios, &options(out, every), &[], &progress_printer())?;
    let mut text = index_table(&results);
    text.push('\n');
    for s in &scenarios {
        for p in scenario_files(out, s) {
            let _ = writeln!(text, "wrote {}", p.display());
        }
    }
    Ok(Done::from_runs(text, &results))
}

fn cmd_paper(
    out: &Path,
    design: PaperDesign,
    configs: Option<&Path>,
    every: u64,
    plots: bool,
) -> Result<Done> {
    check_output_dir(out, "--out", &configs.into_iter().collect::<Vec<_>>())?;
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
    let mut written = report.write(out)?;
    if plots {
        let drawn = plot_dir(out)?;
        written.extend(drawn.into_iter().map(|d| d.path));
        written.push(report.write_report(out)?);
    }
    let mut text = report.to_markdown();
    text.push('\n');
    for s in &scenarios {
        written.extend(scenario_files(out, s));
    }
    for p in written {
        let _ = writeln!(text, "wrote {}", p.display());
    }
    Ok(Done::from_runs(text, &report.runs))
}

fn cmd_plot(dir: &Path) -> Result<Done> {
    let drawn = plot_dir(dir)?;
    let mut text = String::new();
    for d in drawn {
        let _ = writeln!(text, "wrote {}", d.path.display());
    }
    Ok(Done::text(text))
}

fn cmd_export(file: &Path, controller: &str, format: &str, out: &Path) -> Result<Done> {
    check_output(out, "--out", &[file])?;
    let format = twip::io::export::ExportFormat::from_name(format)?;
    let kind = ControllerKind::from_name(controller).map_err(|e| match e {
        Error::InvalidInput { why, .. } => Error::input("--controller", why),
        other => other,
    })?;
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
    twip::io::atomic::write_text(out, &twip::io::export::export_text(c, format, &about))?;
    Ok(Done::text(format!("wrote {}\n", out.display())))
}

fn cmd_margins(file: &Path, json: bool, plot: Option<&Path>) -> Result<Done> {
    if let Some(path) = plot {
        check_output(path, "--plot", &[file])?;
    }
    twip::io::atomic::protect_input(file);
    let report = twip::study::margins::margins(&Scenario::load(file)?)?;
    if let Some(path) = plot {
        report.plot(path)?;
    }
    if json {
        Ok(Done::text(
            serde_json::to_string_pretty(&report.to_json())? + "\n",
        ))
    } else {
        Ok(Done::text(report.to_text()))
    }
}

fn cmd_design(file: Option<&Path>, json: bool) -> Result<Done> {
    let design = match file {
        Some(f) => Scenario::load(f)?.design,
        None => twip::design::Design::new(twip::design::DesignSpec::default())?,
    };
    let summary = design.summary()?;
    if json {
        let text = serde_json::to_string_pretty(&summary)?;
        Ok(Done::text(text + "\n"))
    } else {
        Ok(Done::text(summary.to_text()))
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    // On SIGINT/SIGTERM, remove the temporary files and folders not yet committed: the old
    // outputs stay as they were.
    let _ = ctrlc::set_handler(|| {
        twip::io::atomic::remove_pending();
        eprintln!("\ntwip: interrupted; unfinished outputs removed");
        std::process::exit(i32::from(exit::INTERRUPTED));
    });
    let result = match &cli.command {
        Command::Run {
            files,
            out,
            every,
            max_steps,
        } => cmd_run(files, out, *every, *max_steps),
        Command::Paper {
            out,
            design,
            configs,
            every,
            plots,
        } => cmd_paper(out, *design, configs.as_deref(), *every, *plots),
        Command::Plot { dir } => cmd_plot(dir),
        Command::Design { file, json } => cmd_design(file.as_deref(), *json),
        Command::Margins { file, json, plot } => cmd_margins(file, *json, plot.as_deref()),
        Command::Tune(cmd) => tune::cmd_tune(cmd),
        Command::Export {
            file,
            controller,
            format,
            out,
        } => cmd_export(file, controller, format, out),
        Command::Sweep(cmd) => sweep::cmd_sweep(cmd),
        Command::Identify(cmd) => identify::cmd_identify(cmd),
    };
    match result {
        Ok(done) => {
            let mut stdout = std::io::stdout().lock();
            match stdout
                .write_all(done.text.as_bytes())
                .and_then(|()| stdout.flush())
            {
                // A closed pipe (`twip paper | head`) is the reader's choice, not a failure.
                Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => {
                    eprintln!("twip: error: writing to standard output: {e}");
                    ExitCode::from(exit::IO)
                }
                _ if done.status == exit::DIVERGED => {
                    eprintln!("twip: a run diverged (non-finite state); see its outcome above");
                    ExitCode::from(exit::DIVERGED)
                }
                _ if done.status == exit::NON_MONOTONE => {
                    eprintln!(
                        "twip: holding is not monotone in the key (see NOT MONOTONE above): the \
                         limit is not an edge; --allow-non-monotone accepts it"
                    );
                    ExitCode::from(exit::NON_MONOTONE)
                }
                _ => ExitCode::from(exit::OK),
            }
        }
        Err(e) => {
            eprintln!("twip: error: {e}");
            ExitCode::from(exit::status(&e))
        }
    }
}
