//! `twip sweep`: its flags, turned into a library [`SweepJob`], and `twip sweep merge`.

use std::io::IsTerminal;

use clap::Subcommand;
use std::path::PathBuf;

use twip::ismc::ControllerKind;
use twip::scenario::Scenario;
use twip::sweep::{Shard, SweepFlags, SweepJob, SweepSpec, Verify, chernoff_samples, run_job};
use twip::{Error, Result};

use crate::shared::{Done, load_all};

/// Key paths, for `twip sweep --help`.
pub const KEY_PATHS: &str = "KEY PATHS (--set, --find-limit, --perturb):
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
pub struct SweepCmd {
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
    #[arg(
        long,
        value_name = "KEY",
        conflicts_with_all = ["axes", "monte_carlo", "certify", "shard", "perturb"]
    )]
    find_limit: Option<String>,
    /// Accept a limit whose checks found holding not monotone in the key (exit 0, not 4).
    #[arg(long, requires = "find_limit")]
    allow_non_monotone: bool,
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
    criterion: crate::choice::Criterion,
    /// Controllers to run, comma-separated (default: the scenario's).
    #[arg(long, value_delimiter = ',')]
    controllers: Option<Vec<crate::choice::Controller>>,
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
pub enum SweepSub {
    /// Merge the shards written by `twip sweep --shard` into one sweep.csv, recomputing the
    /// summary from the rows; the result is byte for byte the unsharded run's.
    Merge {
        /// Folders holding shards' files (each an <out>/<scenario>/ of a shard).
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
        /// Output folder (not one of the input folders).
        #[arg(long, default_value = "out")]
        out: PathBuf,
        /// Rerun K points drawn at random from the merged sweep; each row must equal the
        /// merged one bit for bit (catches shards whose files were all edited consistently).
        #[arg(long, value_name = "K")]
        verify: Option<usize>,
        /// The seed of the --verify draw (default: from the clock; printed either way).
        #[arg(long, value_name = "S", requires = "verify")]
        verify_seed: Option<u64>,
    },
}

impl SweepCmd {
    /// The flags turned into a library [`SweepJob`].
    fn job(&self, base: &Scenario) -> Result<SweepJob> {
        let controllers: Option<Vec<ControllerKind>> = self
            .controllers
            .as_ref()
            .map(|c| c.iter().map(|k| k.0).collect());
        if let Some(key) = &self.find_limit {
            return Ok(SweepJob::Limit {
                key: key.clone(),
                range: (self.from, self.to),
                tolerance: self.tolerance,
                controllers,
                criterion: self.criterion.0,
            });
        }
        let shard = match self.shard.as_deref() {
            None => Shard::all(),
            Some("auto") => {
                let (shard, source) =
                    Shard::from_env(&|name| std::env::var(name).ok(), self.shard_count)?;
                crate::shared::say(format_args!(
                    "twip: shard {} of {} from {source}",
                    shard.index, shard.count
                ));
                shard
            }
            Some(spec) => Shard::parse(spec)?,
        };
        let certify = self.certify.as_deref().map(parse_certify).transpose()?;
        let samples = match certify {
            Some((eps, delta)) => Some(chernoff_samples(eps, delta)?),
            None => self.monte_carlo,
        };
        let flags = SweepFlags {
            axes: self.axes.clone(),
            samples,
            spread: Some(self.spread.clone()),
            seed: self.seed,
            perturb: self.perturb.clone(),
            controllers,
            shard,
        };
        let spec = SweepSpec::from_flags(&flags, base.controllers.len())?;
        match certify {
            Some((eps, delta)) => SweepJob::certified(spec, eps, delta, self.confidence),
            None => Ok(SweepJob::Runs {
                spec,
                confidence: self.confidence,
                certify: None,
            }),
        }
    }
}

/// `EPS,DELTA` of `--certify`.
fn parse_certify(text: &str) -> Result<(f64, f64)> {
    let parts: Vec<&str> = text.split(',').collect();
    let nums: Vec<f64> = parts.iter().filter_map(|p| p.trim().parse().ok()).collect();
    match (parts.len(), &nums[..]) {
        (2, &[eps, delta]) => Ok((eps, delta)),
        _ => Err(Error::input(
            "--certify",
            format!("expected EPS,DELTA (e.g. 0.05,0.01), got {text:?}"),
        )),
    }
}

/// `twip sweep` and `twip sweep merge`.
pub fn run(cmd: &SweepCmd) -> Result<Done> {
    if let Some(SweepSub::Merge {
        dirs,
        out,
        verify,
        verify_seed,
    }) = &cmd.merge
    {
        if *verify == Some(0) {
            return Err(Error::input(
                "--verify",
                "0 points: give at least 1 point to rerun, or leave --verify out",
            ));
        }
        let inputs: Vec<&std::path::Path> = dirs.iter().map(PathBuf::as_path).collect();
        twip::io::atomic::check_output_dir(out, "--out", &inputs)?;
        let check = verify.map(|k| match *verify_seed {
            Some(seed) => Verify { points: k, seed },
            None => Verify::fresh(k),
        });
        let report = twip::sweep::merge_verified(dirs, out, check)?;
        return Ok(Done::from_report(&report, false));
    }
    let file = cmd
        .file
        .as_deref()
        .ok_or_else(|| Error::input("FILE", "a scenario file is needed"))?;
    twip::io::atomic::check_output_dir(&cmd.out, "--out", &[file])?;
    let base = load_all(&[file.to_path_buf()], cmd.max_steps)?.remove(0);
    let job = cmd.job(&base)?;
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
    Ok(Done::from_report(&report, cmd.allow_non_monotone))
}
