//! `twip`: the command-line simulator. A thin layer over the `twip` library.

use std::fmt::Write as _;
use std::io::{IsTerminal, Write as _};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::{Parser, Subcommand, ValueEnum};

use twip::batch::{OutputOptions, RunResult, run_all_with_progress, scenario_files};
use twip::ismc::ControllerKind;
use twip::paper::load_dir;
use twip::params::ParamMask;
use twip::scenario::Scenario;
use twip::study::compare::index_table;
use twip::study::figures::plot_dir;
use twip::sweep::{Axis, Criterion, MonteCarlo, Shard, Spread, SweepJob, SweepSpec, run_job};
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
        /// Allow up to N steps per run (overrides simulation.max_steps; default 10^8).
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
    /// Print the linear model and the design (A, B, eigenvalues, ranks, K, L1, Aq, G).
    Design {
        /// A scenario file (default: the paper's design).
        file: Option<PathBuf>,
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
    },
}

/// Key paths, for `twip sweep --help`.
const KEY_PATHS: &str = "KEY PATHS (--set, --find-limit, --perturb):
  dot-separated keys of the scenario file, each optionally followed by list indices:
    variation.scale   design.delta   plant.m_b   simulation.dt   sampling.period
    simulation.x0[2]               the third entry of x0
    design.poles[1]                a real pole;  design.poles[2][0]: the real part of [re, im]
    disturbance.left[0].amplitude  the first [[disturbance.left]] term
    sensor.noise[1]                the pitch sensor's noise
  A missing table is created; an indexed list must be written out in the file, and the index
  must exist. Keys on the dt grid (sampling.period, sampling.delay, simulation.t_end) are
  bisected on it.
  --perturb takes Table 1 names (m_b, l, ...) or key paths: a Monte-Carlo sample multiplies
  each by its own factor.";

/// `twip sweep`: a sweep, or `twip sweep merge`.
#[derive(clap::Args)]
struct SweepCmd {
    #[command(subcommand)]
    merge: Option<SweepSub>,
    /// The scenario file.
    #[arg(required = true)]
    file: Option<PathBuf>,
    /// A swept key: KEY=START:STOP:N or KEY=V1,V2,… (e.g. variation.scale=1.0:1.8:17,
    /// 'disturbance.left[0].amplitude=0.3,0.6,1.2'). Repeat for a grid.
    #[arg(long = "set", value_name = "KEY=VALUES")]
    axes: Vec<String>,
    /// Draw N Monte-Carlo samples of the plant parameters at each grid point.
    #[arg(long, value_name = "N", conflicts_with = "certify")]
    monte_carlo: Option<usize>,
    /// Draw as many samples as the Chernoff–Hoeffding bound needs for the probability of
    /// holding to be within EPS of the observed fraction with confidence 1 − DELTA:
    /// N ≥ ln(2/DELTA)/(2·EPS²).
    #[arg(long, value_name = "EPS,DELTA")]
    certify: Option<String>,
    /// The factor distribution: uniform:W (1 + W·U(−1, 1)) or normal:SIGMA.
    #[arg(long, default_value = "uniform:0.1")]
    spread: String,
    /// The base seed; sample i uses a generator seeded from (seed, i).
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// What is perturbed, comma-separated: Table 1 names (default: all but g).
    #[arg(long, value_delimiter = ',')]
    perturb: Option<Vec<String>>,
    /// The confidence of the summary's Clopper–Pearson intervals.
    #[arg(long, default_value_t = 0.95)]
    confidence: f64,
    /// Bisect this key for the value at which each controller stops holding.
    #[arg(long, value_name = "KEY", conflicts_with_all = ["axes", "monte_carlo", "certify"])]
    find_limit: Option<String>,
    /// Start of the bisection range (expected to hold).
    #[arg(long, default_value_t = 1.0, requires = "find_limit")]
    from: f64,
    /// End of the bisection range (expected to fail).
    #[arg(long, default_value_t = 2.0, requires = "find_limit")]
    to: f64,
    /// Bisection tolerance on the key (keys on the dt grid, such as sampling.period, are
    /// bisected to one dt at the finest).
    #[arg(long, default_value_t = 1e-3, requires = "find_limit")]
    tolerance: f64,
    /// What holds means: `settles` (completes with every output in the 2 % band) or
    /// `upright` (completes, settled or not).
    #[arg(long, default_value = "settles", requires = "find_limit")]
    criterion: String,
    /// Controllers to run, comma-separated (default: the scenario's).
    #[arg(long, value_delimiter = ',')]
    controllers: Option<Vec<String>>,
    /// Run only every N-th point from K (K/N); `auto` reads the array-job index of Slurm,
    /// Kubernetes or AWS Batch from the environment (docs/cluster.md).
    #[arg(long, value_name = "K/N|auto")]
    shard: Option<String>,
    /// The number of shards, for `--shard auto` under Kubernetes (or TWIP_SHARD_COUNT).
    #[arg(long, value_name = "N", requires = "shard")]
    shard_count: Option<usize>,
    /// Allow up to N steps per run (overrides simulation.max_steps; default 10^8).
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u64).range(1..))]
    max_steps: Option<u64>,
    /// Output folder.
    #[arg(long, default_value = "out")]
    out: PathBuf,
}

#[derive(Subcommand)]
enum SweepSub {
    /// Merge the shards written by `twip sweep --shard` into one sweep.csv, recomputing the
    /// summary from the rows; the result is byte for byte the unsharded run's.
    Merge {
        /// Folders holding shards' files (each an <out>/<scenario>/ of a shard).
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
        /// Output folder.
        #[arg(long, default_value = "out")]
        out: PathBuf,
    },
}

/// What a command printed, and whether one of its runs diverged (exit status 3).
struct Done {
    text: String,
    diverged: bool,
}

impl Done {
    fn text(text: String) -> Self {
        Done {
            text,
            diverged: false,
        }
    }

    fn from_runs(text: String, runs: &[RunResult]) -> Self {
        let diverged = runs
            .iter()
            .any(|r| matches!(r.summary.outcome, twip::sim::Outcome::NonFinite { .. }));
        Done { text, diverged }
    }
}

/// The exit statuses, in the sysexits tradition (README, "Exit status").
mod exit {
    /// Every run completed or fell; everything was written.
    pub const OK: u8 = 0;
    /// A bad command line (clap's own status).
    #[allow(dead_code)] // clap exits with it itself; listed here to document it
    pub const USAGE: u8 = 2;
    /// Everything was written, but at least one run diverged (a non-finite state).
    pub const DIVERGED: u8 = 3;
    /// EX_DATAERR: a scenario file or a flag's value that cannot be right.
    pub const DATA: u8 = 65;
    /// EX_NOINPUT: an input file that is missing or unreadable.
    pub const NO_INPUT: u8 = 66;
    /// EX_SOFTWARE: a failure inside twip (a figure that cannot be drawn, JSON output).
    pub const SOFTWARE: u8 = 70;
    /// EX_CANTCREAT: an output file or folder that cannot be created.
    pub const CANT_CREATE: u8 = 73;
    /// EX_IOERR: a failure while writing (a full disk, a broken rename).
    pub const IO: u8 = 74;
    /// Interrupted by SIGINT or SIGTERM (128 + SIGINT); temporary outputs removed.
    pub const INTERRUPTED: u8 = 130;
}

/// The exit status of an error.
fn status(e: &Error) -> u8 {
    match e {
        Error::Read { .. } => exit::NO_INPUT,
        Error::Create { .. } => exit::CANT_CREATE,
        Error::Io { .. } | Error::Csv { .. } => exit::IO,
        Error::Figure { .. } | Error::Json(_) => exit::SOFTWARE,
        _ => exit::DATA,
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
fn load_all(files: &[PathBuf], max_steps: Option<u64>) -> Result<Vec<Scenario>> {
    let overrides: Vec<(String, f64)> = max_steps
        .map(|n| ("simulation.max_steps".to_string(), n as f64))
        .into_iter()
        .collect();
    let scenarios: Vec<Scenario> = files
        .iter()
        .map(|f| Scenario::load_with(f, &overrides))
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

impl SweepCmd {
    /// The flags turned into a library [`SweepJob`].
    fn job(&self) -> Result<SweepJob> {
        let flag = |name: &'static str| {
            move |e: Error| match e {
                Error::InvalidInput { why, .. } => Error::input(name, why),
                other => other,
            }
        };
        let controllers = self
            .controllers
            .as_ref()
            .map(|names| {
                names
                    .iter()
                    .map(|n| ControllerKind::from_name(n))
                    .collect::<Result<Vec<_>>>()
            })
            .transpose()
            .map_err(flag("--controllers"))?;
        if let Some(key) = &self.find_limit {
            return Ok(SweepJob::Limit {
                key: key.clone(),
                range: (self.from, self.to),
                tolerance: self.tolerance,
                controllers,
                criterion: Criterion::from_name(&self.criterion)?,
            });
        }
        // Table 1 names select plant parameters; key paths are perturbed as scenario keys.
        let (keys, names): (Vec<String>, Vec<String>) = self
            .perturb
            .clone()
            .unwrap_or_default()
            .into_iter()
            .partition(|n| n.contains('.') || n.contains('['));
        let parameters = match (&self.perturb, names.is_empty()) {
            (None, _) => ParamMask::all_but_g(),
            (Some(_), true) => ParamMask::NONE,
            (Some(_), false) => ParamMask::from_names(&names).map_err(flag("--perturb"))?,
        };
        let shard = match self.shard.as_deref() {
            None => Shard::all(),
            Some("auto") => {
                let (shard, source) =
                    Shard::from_env(&|name| std::env::var(name).ok(), self.shard_count)?;
                eprintln!(
                    "twip: shard {} of {} from {source}",
                    shard.index, shard.count
                );
                shard
            }
            Some(spec) => Shard::parse(spec)?,
        };
        let samples = self.monte_carlo.or(self.certify.as_ref().map(|_| 1));
        let spec = SweepSpec {
            axes: self
                .axes
                .iter()
                .map(|a| Axis::parse(a))
                .collect::<Result<_>>()?,
            monte_carlo: samples
                .map(|samples| -> Result<MonteCarlo> {
                    Ok(MonteCarlo {
                        samples,
                        spread: Spread::parse(&self.spread)?,
                        seed: self.seed,
                        parameters,
                    })
                })
                .transpose()?,
            shard,
            controllers,
            perturb_keys: keys,
            custom: Vec::new(),
        };
        match &self.certify {
            Some(text) => {
                let parts: Vec<&str> = text.split(',').collect();
                let nums: Vec<f64> = parts.iter().filter_map(|p| p.trim().parse().ok()).collect();
                let [eps, delta] = nums[..] else {
                    return Err(Error::input(
                        "--certify",
                        format!("expected EPS,DELTA (e.g. 0.05,0.01), got {text:?}"),
                    ));
                };
                SweepJob::certified(spec, eps, delta, self.confidence)
            }
            None => Ok(SweepJob::Runs {
                spec,
                confidence: self.confidence,
                certify: None,
            }),
        }
    }
}

fn cmd_sweep(cmd: &SweepCmd) -> Result<Done> {
    if let Some(SweepSub::Merge { dirs, out }) = &cmd.merge {
        return Ok(Done::text(twip::sweep::merge(dirs, out)?.to_text()));
    }
    let file = cmd
        .file
        .as_deref()
        .ok_or_else(|| Error::input("FILE", "a scenario file is needed"))?;
    let base = load_all(&[file.to_path_buf()], cmd.max_steps)?.remove(0);
    let job = cmd.job()?;
    let bar = if std::io::stderr().is_terminal() {
        indicatif::ProgressBar::new(0)
    } else {
        indicatif::ProgressBar::hidden()
    };
    let report = run_job(&base, &job, &cmd.out, &|done, total| {
        bar.set_length(total as u64);
        bar.set_position(done as u64);
    })?;
    bar.finish_and_clear();
    Ok(Done::text(report.to_text()))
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
        Command::Sweep(cmd) => cmd_sweep(cmd),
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
                _ if done.diverged => {
                    eprintln!("twip: a run diverged (non-finite state); see its outcome above");
                    ExitCode::from(exit::DIVERGED)
                }
                _ => ExitCode::from(exit::OK),
            }
        }
        Err(e) => {
            eprintln!("twip: error: {e}");
            ExitCode::from(status(&e))
        }
    }
}
