//! `twip identify`: its flags, turned into a library [`identify`] call.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};

use twip::io::atomic::{check_output, protect_input, same_path, write_text};
use twip::scenario::Scenario;
use twip::study::identify::{FreeKey, IdentifySpec, Log, identify};
use twip::{Error, Result};

use crate::shared::Done;

/// `twip identify`.
#[derive(clap::Args)]
pub struct IdentifyCmd {
    /// The robot's log: a CSV with t, y1, y2, y3, cmd_l, cmd_r, one row per tick at the
    /// scenario's period (within 5 % of it; a sampled `twip run` trace is one). Record a
    /// minute with [excitation].
    log: PathBuf,
    /// The robot's scenario: its [sampling], [actuator] and [sensor], and its [plant] as the
    /// known values and the initial guesses.
    #[arg(long)]
    scenario: PathBuf,
    /// The keys to fit, comma-separated: Table 1 names or plant.NAME, sensor.bias[I],
    /// sampling.delay (searched over whole steps of dt).
    #[arg(long, value_delimiter = ',', required = true)]
    free: Vec<String>,
    /// The file to write: the scenario with the fitted values, the fit in a comment block.
    #[arg(long)]
    out: PathBuf,
    /// Print the report as JSON.
    #[arg(long)]
    json: bool,
    /// A second log of the same robot to report the fit on.
    #[arg(long, value_name = "LOG2")]
    validate: Option<PathBuf>,
    /// Draw the measured and predicted readings as an SVG.
    #[arg(long, value_name = "FIT.svg")]
    plot: Option<PathBuf>,
    /// How far ahead the reported fit predicts [s], a whole number of periods.
    #[arg(long, default_value_t = 0.2)]
    horizon: f64,
    /// The standard deviation of an unknown torque on each wheel that the filter allows for
    /// [N·m].
    #[arg(long, default_value_t = 0.02)]
    process_noise: f64,
    /// The most evaluations of the fit's residuals per search (Levenberg–Marquardt's budget).
    #[arg(long, default_value_t = 200)]
    max_evaluations: usize,
}

/// Runs `twip identify`.
pub fn run(cmd: &IdentifyCmd) -> Result<Done> {
    let mut inputs: Vec<&Path> = vec![&cmd.log, &cmd.scenario];
    if let Some(v) = &cmd.validate {
        inputs.push(v);
    }
    // Every output is checked before the fit, and the inputs are protected from them.
    check_output(&cmd.out, "--out", &inputs)?;
    if let Some(plot) = &cmd.plot {
        check_output(plot, "--plot", &inputs)?;
        if same_path(plot, &cmd.out) {
            return Err(Error::output("--plot", plot, "is the --out file"));
        }
    }
    for input in &inputs {
        protect_input(input);
    }
    let free = FreeKey::parse_all(&cmd.free)?;
    let base = Scenario::load(&cmd.scenario)?;
    let period = base.hardware.map(|h| h.sampling.period).ok_or_else(|| {
        Error::input(
            "--scenario",
            format!(
                "{} has no [sampling]: identify needs the robot's period and delay",
                cmd.scenario.display()
            ),
        )
    })?;
    let log = Log::read(&cmd.log, period)?;
    let mut spec = IdentifySpec::new(free);
    spec.horizon = cmd.horizon;
    spec.process_torque = cmd.process_noise;
    spec.max_evaluations = cmd.max_evaluations;
    if let Some(v) = &cmd.validate {
        spec.validate = Some(Log::read(v, period)?);
    }
    let bar = if std::io::stderr().is_terminal() {
        indicatif::ProgressBar::new_spinner()
    } else {
        indicatif::ProgressBar::hidden()
    };
    bar.set_style(
        indicatif::ProgressStyle::with_template("identify {spinner} {pos} filter passes {elapsed}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_spinner()),
    );
    let found = identify(&base, &log, &spec, &|n| bar.set_position(n as u64));
    bar.finish_and_clear();
    let found = found?;
    let robot = found.robot_toml(&base)?;
    // The written robot must run: a scenario twip refuses is never written.
    Scenario::from_toml(&robot, &cmd.out)?;
    if let Some(plot) = &cmd.plot {
        twip::io::figure::write_figure(plot, &found.figure())?;
    }
    write_text(&cmd.out, &robot)?;
    if cmd.json {
        return Ok(Done::text(
            serde_json::to_string_pretty(&found.to_json())? + "\n",
        ));
    }
    let mut text = found.table();
    if let Some(plot) = &cmd.plot {
        text.push_str(&format!("wrote {}\n", plot.display()));
    }
    text.push_str(&format!("wrote {}\n", cmd.out.display()));
    Ok(Done::text(text))
}
