//! `twip`: the command-line simulator, a thin layer over the `twip` library. Each verb is a
//! file of its own (its flags as a `clap::Args` struct and a `run`); this file dispatches and
//! turns the outcome into the exit status (`exit.rs`).

use std::io::Write as _;
use std::process::ExitCode;

use clap::{CommandFactory, Parser, Subcommand};

mod choice;
mod design;
mod exit;
mod export;
mod flags;
mod identify;
mod margins;
mod paper;
mod plot;
mod run;
mod shared;
mod sweep;
mod tune;
mod view;

/// `twip --version`'s line: the crate's version and the instruction set the lane engines run
/// with on this CPU ([`twip::lti::pack::lane_isa`]), which every speed figure depends on.
fn version() -> &'static str {
    static LINE: std::sync::OnceLock<String> = std::sync::OnceLock::new();
    LINE.get_or_init(|| {
        format!(
            "{} (lanes: {})",
            env!("CARGO_PKG_VERSION"),
            twip::lti::pack::lane_isa()
        )
    })
}

/// Simulate the observer-based ISMC of a two-wheeled inverted pendulum and reproduce the
/// paper's tables.
#[derive(Parser)]
#[command(name = "twip", version = version(), about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run scenario files; write traces and indices, print the indices.
    Run(run::RunCmd),

    /// Run the paper's four scenarios and print Tables 2–4 beside the paper's.
    Paper(paper::PaperCmd),

    /// Draw SVG figures from the traces under DIR (as written by `run` or `paper`).
    Plot(plot::PlotCmd),

    /// Write a page (HTML, self-contained) that animates each robot of DIR's runs beside its
    /// plots.
    View(view::ViewCmd),

    /// Run one scenario over a grid of values and/or Monte-Carlo samples, in parallel; or
    /// bisect for the value at which each controller stops holding; or merge shards.
    #[command(
        args_conflicts_with_subcommands = true,
        subcommand_negates_reqs = true,
        after_help = sweep::KEY_PATHS
    )]
    Sweep(Box<sweep::SweepCmd>),
    /// Write a sampled law's constants for firmware (the `twip-firmware` crate): a Rust
    /// `const`, a C header with the C API, or JSON, for the scenario's design and period.
    Export(export::ExportCmd),

    /// Stability margins of each linear loop at the plant input (one wheel broken, the other
    /// closed): gain (low and high), phase, crossover, delay and disk margins; continuous, or
    /// sampled as the scenario's [sampling] runs it (ZOH plant, the delay as whole periods).
    /// The ISMC family is linearised inside its boundary layer.
    Margins(margins::MarginsCmd),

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
    Design(design::DesignCmd),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    // On SIGINT/SIGTERM, remove the temporary files and folders not yet committed: the old
    // outputs stay as they were.
    let _ = ctrlc::set_handler(|| {
        twip::io::atomic::remove_pending();
        shared::say(format_args!(
            "\ntwip: interrupted; unfinished outputs removed"
        ));
        std::process::exit(i32::from(exit::INTERRUPTED));
    });
    // Every file the command reads is protected from its outputs for the whole process
    // (io::atomic::InputScope): no output replaces an input, through any link.
    let _inputs = twip::io::atomic::InputScope::open();
    let result = match &cli.command {
        Command::Run(cmd) => run::run(cmd),
        Command::Paper(cmd) => paper::run(cmd),
        Command::Plot(cmd) => plot::run(cmd),
        Command::View(cmd) => view::run(cmd),
        Command::Design(cmd) => design::run(cmd),
        Command::Margins(cmd) => margins::run(cmd),
        Command::Tune(cmd) => tune::run(cmd),
        Command::Export(cmd) => export::run(cmd),
        Command::Sweep(cmd) => sweep::run(cmd),
        Command::Identify(cmd) => identify::run(cmd),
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
                    shared::say(format_args!("twip: error: writing to standard output: {e}"));
                    ExitCode::from(exit::IO)
                }
                _ if done.status == exit::DIVERGED => {
                    shared::say(format_args!(
                        "twip: a run diverged (non-finite state); see its outcome above"
                    ));
                    ExitCode::from(exit::DIVERGED)
                }
                _ if done.status == exit::NON_MONOTONE => {
                    shared::say(format_args!(
                        "twip: holding is not monotone in the key (see NOT MONOTONE above): the \
                         limit is not an edge; --allow-non-monotone accepts it"
                    ));
                    ExitCode::from(exit::NON_MONOTONE)
                }
                _ if done.status == exit::BUDGET => {
                    shared::say(format_args!(
                        "twip: the search ran out of its budget before it converged (stop: \
                         budget); its best is reported above"
                    ));
                    ExitCode::from(exit::BUDGET)
                }
                _ if done.status == exit::INFEASIBLE => {
                    shared::say(format_args!(
                        "twip: no design meets the hard goals (stop: infeasible); the best found \
                         is reported above and nothing was written"
                    ));
                    ExitCode::from(exit::INFEASIBLE)
                }
                _ => ExitCode::from(exit::OK),
            }
        }
        Err(e) => {
            let e = e.with_field_names(|field| flags::flag_of(&Cli::command(), field));
            shared::say(format_args!("twip: error: {e}"));
            ExitCode::from(exit::status(&e))
        }
    }
}
