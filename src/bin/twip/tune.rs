//! `twip tune`: its flags, turned into a library [`search`] (or [`from_front`]) call.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};

use twip::indices::output::{PITCH, POSITION, YAW};
use twip::io::atomic::{check_output, protect_input, same_path, write_text};
use twip::ismc::ControllerKind;
use twip::scenario::Scenario;
use twip::study::stop::Stop;
use twip::study::tune::front::read_row;
use twip::study::tune::{
    Evaluation, Goals, HELD_OUT_SAMPLES, TuneSpec, from_front, held_out_seed, search,
};
use twip::{Error, Result};

use crate::choice::{Controller, Objective};
use crate::exit;
use crate::shared::Done;

/// `twip tune`.
#[derive(clap::Args)]
pub struct TuneCmd {
    /// The scenario file.
    file: PathBuf,
    /// The controller: ismc_antiwindup, ismc, state_feedback or lqr (with --from-front: the
    /// front's, which is the default).
    #[arg(long)]
    controller: Option<Controller>,
    /// The file to write: the scenario with the tuned [design] (not written when no design
    /// meets the hard goals: exit 6, `stop: infeasible`).
    #[arg(long)]
    out: PathBuf,
    /// Print the result as JSON (`stop`, the design, the training and held-out figures).
    #[arg(long)]
    json: bool,
    /// itse (default), torque (the least torque limit), period (the longest sample
    /// period), disk (the largest disk margin); each upright in every sample.
    #[arg(long, default_value = "itse")]
    objective: Objective,
    /// Monte-Carlo samples per candidate (M; at most 100,000).
    #[arg(long, default_value_t = 20)]
    samples: usize,
    /// The spread the design is judged on (the held-out check): factors uniform 1 ± W on
    /// every Table 1 parameter but g.
    #[arg(long, default_value_t = 0.1)]
    spread: f64,
    /// The spread the search trains on (default 2 × --spread: wider than the judged one,
    /// so that staying upright holds out of sample).
    #[arg(long)]
    train_spread: Option<f64>,
    /// The seed of the samples and of the search.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Candidates evaluated at most (at most 10^7).
    #[arg(long, default_value_t = 2500)]
    budget: usize,
    /// The swarm's size (at most 10,000).
    #[arg(long, default_value_t = 25)]
    particles: usize,
    /// After the search, both designs are run on this many samples drawn with a seed the
    /// search never saw (the same spread), and judged on what a robot feels: upright count,
    /// pitch and position ITSE, torque variation, power above 10 Hz, disk and delay margin.
    #[arg(long, default_value_t = HELD_OUT_SAMPLES)]
    held_out: usize,
    /// Hard goal (objective itse): the most mean torque variation [N·m/s] in the samples
    /// (default: 0.95 × the untuned design's, over its upright samples).
    #[arg(long)]
    max_variation: Option<f64>,
    /// Hard goal (itse): the most mean share of the torque's power above 10 Hz, in (0, 1]
    /// (default: 0.95 × the untuned design's).
    #[arg(long)]
    max_hf: Option<f64>,
    /// Hard goal (itse): the least disk margin of the nominal loop, each wheel.
    #[arg(long, default_value_t = 0.6)]
    min_disk: f64,
    /// Hard goal (itse): the least delay margin of the nominal loop, each wheel [s].
    #[arg(long, default_value_t = 0.02)]
    min_delay: f64,
    /// Also write the trade-off front: the designs the search met that no other beats on
    /// pitch ITSE, torque variation, share fell and disk margin at once, one CSV row each
    /// with the design's values (written even when the result is refused).
    #[arg(long, value_name = "FILE.csv")]
    front: Option<PathBuf>,
    /// Also draw the front (pitch ITSE against torque variation), the written design and the
    /// untuned one marked, as an SVG.
    #[arg(long, value_name = "FILE.svg")]
    front_plot: Option<PathBuf>,
    /// Write one row of a front (with --row) as the scenario, judged on the held-out samples
    /// beside the untuned design, instead of searching.
    #[arg(long, value_name = "FILE.csv", requires = "row", conflicts_with_all = ["front", "front_plot"])]
    from_front: Option<PathBuf>,
    /// The row of --from-front (its `row` column, from 1).
    #[arg(long, value_name = "K", requires = "from_front")]
    row: Option<usize>,
}

impl TuneCmd {
    /// The library's spec of these flags, validated: each field's problem is reported under
    /// its flag (`max_hf` → `--max-hf`).
    fn spec(&self, controller: ControllerKind) -> Result<TuneSpec> {
        let spec = TuneSpec {
            controller,
            objective: self.objective.0,
            samples: self.samples,
            spread: self.spread,
            train_spread: self.train_spread,
            seed: self.seed,
            budget: self.budget,
            particles: self.particles,
            held_out: self.held_out,
            goals: Goals {
                max_variation: self.max_variation,
                max_hf: self.max_hf,
                min_disk: self.min_disk,
                min_delay: self.min_delay,
            },
        };
        spec.validate()?;
        Ok(spec)
    }
}

/// Checks every output before any work: none is an input, none is another output.
fn check_outputs(inputs: &[&Path], outputs: &[(&str, Option<&PathBuf>)]) -> Result<()> {
    let given: Vec<(&str, &PathBuf)> = outputs
        .iter()
        .filter_map(|(flag, p)| p.map(|p| (*flag, p)))
        .collect();
    for (i, (flag, path)) in given.iter().enumerate() {
        check_output(path, flag, inputs)?;
        if let Some((other, _)) = given[..i].iter().find(|(_, p)| same_path(p, path)) {
            return Err(Error::output(flag, path, format!("is the {other} file")));
        }
    }
    Ok(())
}

/// Runs `twip tune`.
pub fn run(cmd: &TuneCmd) -> Result<Done> {
    let mut inputs: Vec<&Path> = vec![&cmd.file];
    if let Some(f) = &cmd.from_front {
        inputs.push(f);
    }
    check_outputs(
        &inputs,
        &[
            ("--out", Some(&cmd.out)),
            ("--front", cmd.front.as_ref()),
            ("--front-plot", cmd.front_plot.as_ref()),
        ],
    )?;
    for input in &inputs {
        protect_input(input);
    }
    if let (Some(path), Some(k)) = (&cmd.from_front, cmd.row) {
        return write_row(cmd, path, k);
    }
    let controller = cmd.controller.ok_or_else(|| {
        Error::input("--controller", "is needed to search (or give --from-front)")
    })?;
    let spec = cmd.spec(controller.0)?;
    let base = Scenario::load(&cmd.file)?;
    let bar = if std::io::stderr().is_terminal() {
        indicatif::ProgressBar::new(spec.budget as u64)
    } else {
        indicatif::ProgressBar::hidden()
    };
    bar.set_style(
        indicatif::ProgressStyle::with_template("tune {bar:40} {pos}/{len} candidates {elapsed}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let found = search(&base, &spec, &|n| bar.set_position(n as u64));
    bar.finish_and_clear();
    let found = found?;
    // The front is written before the result is judged: a refused result still shows it.
    let mut wrote = String::new();
    let title = format!(
        "the trade-off front of `{}` tuned for {} ({})",
        spec.controller.name(),
        cmd.file.display(),
        twip::study::tune::precision_note(&base)
    );
    if let Some(path) = &cmd.front {
        found.front.write_csv(path)?;
        wrote.push_str(&format!(
            "wrote {} ({} designs)\n",
            path.display(),
            found.front.rows.len()
        ));
    }
    if let Some(path) = &cmd.front_plot {
        write_text(path, &found.front.render_svg(&title)?)?;
        wrote.push_str(&format!("wrote {}\n", path.display()));
    }
    let tuned = found.finish()?;
    // Budget: the design meets every goal and is written (a larger budget may find a better
    // one), exit 0; infeasible: nothing written, exit 6.
    let status = match tuned.stop {
        Stop::Infeasible => exit::INFEASIBLE,
        Stop::Converged | Stop::Budget => exit::OK,
    };
    if tuned.stop != Stop::Infeasible {
        write_text(&cmd.out, &tuned.text)?;
    }
    if cmd.json {
        return Ok(Done {
            text: serde_json::to_string_pretty(&tuned.to_json(spec.controller))? + "\n",
            status,
        });
    }
    if let Some(why) = &tuned.infeasible {
        let front = cmd.front.as_ref().map_or(String::new(), |p| {
            format!(" (the front is in {})", p.display())
        });
        return Ok(Done {
            text: format!(
                "tune `{}` for {}: {why}{front}\n{wrote}",
                spec.controller.name(),
                cmd.file.display()
            ),
            status,
        });
    }
    let line = |name: &str, e: &Evaluation| {
        format!(
            "{name:<8} upright in {:>3} of {:<3} samples, mean ITSE x1 {:.5}  x3 {:.5}  x5 {:.5}  \
             TV {:.0} N·m/s  HF>10 {:.0} %{}\n",
            e.upright,
            e.samples,
            e.itse[POSITION],
            e.itse[PITCH],
            e.itse[YAW],
            e.variation,
            100.0 * e.hf_share,
            e.measure
                .map_or(String::new(), |m| format!("  measure {m:.6}"))
        )
    };
    Ok(Done::text(format!(
        "tuned `{}` for {} ({} candidates, stop: {}; {}; objective: {})\n{}{}\
         held out: {} samples the search never saw (seed {}), nominal margins:\n{}\n{}\n\
         {wrote}wrote {}\n",
        spec.controller.name(),
        cmd.file.display(),
        tuned.evaluations,
        tuned.stop,
        twip::study::tune::precision_note(&base),
        spec.objective.describe(),
        line("untuned", &tuned.untuned),
        line("tuned", &tuned.best)
            + if tuned.kept {
                "kept the untuned design: no design the search met beats it\n"
            } else {
                ""
            },
        spec.held_out,
        held_out_seed(spec.seed),
        tuned.held_untuned.line("untuned"),
        tuned.held_tuned.line("tuned"),
        cmd.out.display()
    )))
}

/// `twip tune --from-front FILE --row K`.
fn write_row(cmd: &TuneCmd, path: &Path, k: usize) -> Result<Done> {
    let row = read_row(path, k)?;
    let spec = cmd.spec(cmd.controller.map_or(row.kind, |c| c.0))?;
    let base = Scenario::load(&cmd.file)?;
    let written = from_front(&base, &row, path, k, &spec)?;
    write_text(&cmd.out, &written.text)?;
    Ok(Done::text(format!(
        "row {k} of {} (`{}`) on {} held-out samples (seed {}), nominal margins:\n{}\n{}\nwrote {}\n",
        path.display(),
        row.kind.name(),
        spec.held_out,
        held_out_seed(spec.seed),
        written.held_untuned.line("untuned"),
        written.held.line("row"),
        cmd.out.display()
    )))
}
