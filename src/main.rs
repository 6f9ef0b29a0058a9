//! `twip`: the command-line simulator. A thin layer over the `twip` library.

use std::fmt::Write as _;
use std::io::{IsTerminal, Write as _};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::{Parser, Subcommand, ValueEnum};

use twip::batch::{OutputOptions, RunResult, run_all_with_progress};
use twip::io::csv::index_rows;
use twip::ismc::ControllerKind;
use twip::paper::load_dir;
use twip::params::ParamMask;
use twip::scenario::Scenario;
use twip::study::figures::plot_dir;
use twip::sweep::{Axis, MonteCarlo, Shard, Spread, SweepJob, SweepSpec, run_job};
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
    /// The decoupled gain derived from the paper's poles (docs/reproduction.md §2).
    Decoupled,
    /// The paper's own gain K_paper, recovered from its published numbers (docs/reproduction.md §2b).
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
    /// bisect for the value at which each controller stops holding.
    Sweep {
        /// The scenario file.
        file: PathBuf,
        /// A swept key: KEY=START:STOP:N or KEY=V1,V2,… (e.g. variation.scale=1.0:1.8:17,
        /// design.delta=0.05,0.1,0.2). Repeat for a grid.
        #[arg(long = "set", value_name = "KEY=VALUES")]
        axes: Vec<String>,
        /// Draw N Monte-Carlo samples of the plant parameters at each grid point.
        #[arg(long, value_name = "N")]
        monte_carlo: Option<usize>,
        /// The factor distribution: uniform:W (1 + W·U(−1, 1)) or normal:SIGMA.
        #[arg(long, default_value = "uniform:0.1")]
        spread: String,
        /// The base seed; sample i uses a generator seeded from (seed, i).
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// The parameters perturbed, comma-separated (default: all but g).
        #[arg(long, value_delimiter = ',')]
        perturb: Option<Vec<String>>,
        /// Bisect this key for the value at which each controller stops holding.
        #[arg(long, value_name = "KEY", conflicts_with_all = ["axes", "monte_carlo"])]
        find_limit: Option<String>,
        /// Start of the bisection range (expected to hold).
        #[arg(long, default_value_t = 1.0, requires = "find_limit")]
        from: f64,
        /// End of the bisection range (expected to fail).
        #[arg(long, default_value_t = 2.0, requires = "find_limit")]
        to: f64,
        /// Bisection tolerance on the key.
        #[arg(long, default_value_t = 1e-3, requires = "find_limit")]
        tolerance: f64,
        /// Controllers to run, comma-separated (default: the scenario's).
        #[arg(long, value_delimiter = ',')]
        controllers: Option<Vec<String>>,
        /// Run only every N-th point from K (K/N), for batch systems.
        #[arg(long, value_name = "K/N")]
        shard: Option<String>,
        /// Output folder.
        #[arg(long, default_value = "out")]
        out: PathBuf,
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
    plots: bool,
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
    let mut written = report.write(out)?;
    if plots {
        let drawn = plot_dir(out)?;
        written.extend(drawn.into_iter().map(|d| d.path));
        written.push(report.write_report(out)?);
    }
    let mut text = report.to_markdown();
    text.push('\n');
    for p in written {
        let _ = writeln!(text, "wrote {}", p.display());
    }
    Ok(text)
}

fn cmd_plot(dir: &Path) -> Result<String> {
    let drawn = plot_dir(dir)?;
    let mut text = String::new();
    for d in drawn {
        let _ = writeln!(text, "wrote {}", d.path.display());
    }
    Ok(text)
}

/// The flags of `twip sweep`, turned into a library [`SweepJob`] by [`SweepArgs::job`].
struct SweepArgs<'a> {
    axes: &'a [String],
    monte_carlo: Option<usize>,
    spread: &'a str,
    seed: u64,
    perturb: Option<&'a [String]>,
    find_limit: Option<&'a str>,
    range: (f64, f64),
    tolerance: f64,
    controllers: Option<&'a [String]>,
    shard: Option<&'a str>,
}

impl SweepArgs<'_> {
    fn job(&self) -> Result<SweepJob> {
        let controllers = self
            .controllers
            .map(|names| {
                names
                    .iter()
                    .map(|n| ControllerKind::from_name(n))
                    .collect::<Result<Vec<_>>>()
            })
            .transpose()
            .map_err(|e| match e {
                Error::InvalidInput { why, .. } => Error::input_flag("--controllers", why),
                other => other,
            })?;
        if let Some(key) = self.find_limit {
            return Ok(SweepJob::Limit {
                key: key.to_string(),
                range: self.range,
                tolerance: self.tolerance,
                controllers,
            });
        }
        let parameters = match self.perturb {
            None => ParamMask::all_but_g(),
            Some(names) => ParamMask::from_names(names).map_err(|e| match e {
                Error::InvalidInput { why, .. } => Error::input_flag("--perturb", why),
                other => other,
            })?,
        };
        Ok(SweepJob::Runs(SweepSpec {
            axes: self
                .axes
                .iter()
                .map(|a| Axis::parse(a))
                .collect::<Result<_>>()?,
            monte_carlo: self
                .monte_carlo
                .map(|samples| -> Result<MonteCarlo> {
                    Ok(MonteCarlo {
                        samples,
                        spread: Spread::parse(self.spread)?,
                        seed: self.seed,
                        parameters,
                    })
                })
                .transpose()?,
            shard: self
                .shard
                .map(Shard::parse)
                .transpose()?
                .unwrap_or(Shard::all()),
            controllers,
        }))
    }
}

fn cmd_sweep(file: &Path, args: &SweepArgs<'_>, out: &Path) -> Result<String> {
    let base = Scenario::load(file)?;
    let job = args.job()?;
    let bar = if std::io::stderr().is_terminal() {
        indicatif::ProgressBar::new(0)
    } else {
        indicatif::ProgressBar::hidden()
    };
    let report = run_job(&base, &job, out, &|done, total| {
        bar.set_length(total as u64);
        bar.set_position(done as u64);
    })?;
    bar.finish_and_clear();
    Ok(report.to_text())
}

fn cmd_design(file: Option<&Path>, json: bool) -> Result<String> {
    let design = match file {
        Some(f) => Scenario::load(f)?.design,
        None => twip::design::Design::new(twip::design::DesignSpec::default())?,
    };
    let summary = design.summary()?;
    if json {
        let text = serde_json::to_string_pretty(&summary)?;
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
            plots,
        } => cmd_paper(out, *design, configs.as_deref(), *every, *plots),
        Command::Plot { dir } => cmd_plot(dir),
        Command::Design { file, json } => cmd_design(file.as_deref(), *json),
        Command::Sweep {
            file,
            axes,
            monte_carlo,
            spread,
            seed,
            perturb,
            find_limit,
            from,
            to,
            tolerance,
            controllers,
            shard,
            out,
        } => cmd_sweep(
            file,
            &SweepArgs {
                axes,
                monte_carlo: *monte_carlo,
                spread,
                seed: *seed,
                perturb: perturb.as_deref(),
                find_limit: find_limit.as_deref(),
                range: (*from, *to),
                tolerance: *tolerance,
                controllers: controllers.as_deref(),
                shard: shard.as_deref(),
            },
            out,
        ),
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
