//! `twip paper`: the paper's four scenarios, Tables 2–4 beside the paper's, and with
//! `--plots` Figs. 5–9 and the report.

use std::fmt::Write as _;
use std::path::PathBuf;

use clap::ValueEnum;

use twip::batch::scenario_files;
use twip::io::atomic::check_output_dir;
use twip::paper::load_dir;
use twip::study::figures::plot_dir;
use twip::study::view::write_scenario_page;
use twip::{Error, Result};

use crate::shared::{Done, options, progress_printer};

/// Which gain the embedded scenarios use.
#[derive(Clone, Copy, ValueEnum)]
enum PaperDesign {
    /// The decoupled gain derived from the paper's poles (docs/reproduction.md §2).
    Decoupled,
    /// The paper's own gain K_paper, recovered from its published numbers (docs/reproduction.md §2b).
    Recovered,
}

/// `twip paper [--out DIR] [--design D | --configs DIR] [--every N] [--plots]`.
#[derive(clap::Args)]
pub struct PaperCmd {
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
    /// Also draw Fig. 5–9 and per-scenario figures (SVG), write each scenario's animated page
    /// (DIR/<scenario>/view.html) and DIR/report.md, which links them.
    #[arg(long)]
    plots: bool,
}

/// Runs `twip paper`.
pub fn run(cmd: &PaperCmd) -> Result<Done> {
    let (out, design, configs, every, plots) = (
        cmd.out.as_path(),
        cmd.design,
        cmd.configs.as_deref(),
        cmd.every,
        cmd.plots,
    );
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
    // The folder the scenarios came from is an input as a whole, and no scenario's output
    // folder may be it or hold it (replaced, it would take the user's files with it).
    if let Some(dir) = configs {
        twip::io::atomic::protect_input(dir);
    }
    for s in &scenarios {
        twip::io::atomic::refuse_holding_input(&out.join(&s.name), "--out")?;
    }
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
        for s in &scenarios {
            let robot = s.plant.at(0.0);
            written.push(write_scenario_page(
                &out.join(&s.name),
                Some(robot.params()),
            )?);
        }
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
