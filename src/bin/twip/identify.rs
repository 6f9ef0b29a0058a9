//! `twip identify`: its flags, turned into a library [`identify`] call.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};

use twip::io::atomic::{check_output, protect_input, same_path, write_text};
use twip::scenario::Scenario;
use twip::study::identify::{ColumnMap, FreeKey, IdentifySpec, Log, LogOptions, identify};
use twip::{Error, Result};

use crate::exit;
use crate::shared::Done;

/// `twip identify`.
#[derive(clap::Args)]
pub struct IdentifyCmd {
    /// The robot's logs, fitted together: by default CSVs with t, y1, y2, y3, cmd_l, cmd_r (a
    /// sampled `twip run` trace is one); any text table with --columns. Rows at every tick,
    /// every few ticks or at irregular times. Record a minute with an excitation.
    #[arg(required = true, num_args = 1..)]
    logs: Vec<PathBuf>,
    /// Which column holds what: `NAME=COL[:UNIT][:ground],…` with NAME t, cmd_l, cmd_r,
    /// battery or a reading (position, wheel_angle_l/_r, wheel_speed_l/_r, pitch, pitch_rate,
    /// heading, yaw_rate), COL a header name or a 1-based number (docs/identify.md).
    #[arg(long)]
    columns: Option<String>,
    /// Encoder counts per wheel revolution, for wheel angles in counts.
    #[arg(long)]
    counts_per_rev: Option<f64>,
    /// The largest gap between two rows of one segment [s] (default: 10 × the median gap, at
    /// least 0.5 s); a longer one starts a new segment.
    #[arg(long)]
    max_gap: Option<f64>,
    /// Readings' noise σ in the model's units, `NAME=σ,…` (default: [sensor]'s, else
    /// estimated from the logs).
    #[arg(long)]
    noise: Option<String>,
    /// Bounds on free keys, `KEY=LOW:HIGH,…` in the keys' units.
    #[arg(long)]
    bounds: Option<String>,
    /// The validation's horizons [s], comma-separated.
    #[arg(long, value_delimiter = ',', default_values_t = twip::study::identify::HORIZONS)]
    horizons: Vec<f64>,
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
    /// Logs of the same robot the fit never sees, to validate it on (repeat the flag for
    /// several).
    #[arg(long, value_name = "LOG")]
    validate: Vec<PathBuf>,
    /// Hold out this fraction of each log's rows, its last, and validate on them (instead of
    /// --validate).
    #[arg(long, value_name = "FRACTION", conflicts_with = "validate")]
    hold_out: Option<f64>,
    /// Draw the measured and predicted readings as an SVG, and the residuals' whiteness
    /// beside it (FIT_whiteness.svg).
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

/// The whiteness figure's path beside the fit's: `fit.svg` → `fit_whiteness.svg`.
fn whiteness_path(plot: &Path) -> PathBuf {
    let stem = plot
        .file_stem()
        .map_or("fit".into(), |s| s.to_string_lossy());
    plot.with_file_name(format!("{stem}_whiteness.svg"))
}

/// `NAME=σ,…`.
fn noise_of(text: &str) -> Result<Vec<(String, f64)>> {
    text.split(',')
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .map(|item| {
            let (name, v) = item
                .split_once('=')
                .ok_or_else(|| Error::input("--noise", format!("`{item}` is not NAME=σ")))?;
            let v: f64 = v.trim().parse().map_err(|_| {
                Error::input(
                    "--noise",
                    format!("`{item}`: `{}` is not a number", v.trim()),
                )
            })?;
            Ok((name.trim().to_string(), v))
        })
        .collect()
}

/// Runs `twip identify`.
pub fn run(cmd: &IdentifyCmd) -> Result<Done> {
    let mut inputs: Vec<&Path> = cmd.logs.iter().map(PathBuf::as_path).collect();
    inputs.push(&cmd.scenario);
    inputs.extend(cmd.validate.iter().map(PathBuf::as_path));
    // Every output is checked before the fit, and the inputs are protected from them.
    check_output(&cmd.out, "--out", &inputs)?;
    let whiteness = cmd.plot.as_deref().map(whiteness_path);
    if let (Some(plot), Some(white)) = (&cmd.plot, &whiteness) {
        check_output(plot, "--plot", &inputs)?;
        check_output(white, "--plot", &inputs)?;
        if same_path(plot, &cmd.out) || same_path(white, &cmd.out) {
            return Err(Error::output("--plot", plot, "is the --out file"));
        }
    }
    for input in &inputs {
        protect_input(input);
    }
    let free = FreeKey::parse_all(&cmd.free)?;
    let options = LogOptions {
        columns: match &cmd.columns {
            Some(text) => ColumnMap::parse(text, cmd.counts_per_rev)?,
            None => ColumnMap::default(),
        },
        max_gap: cmd.max_gap,
    };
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
    let read = |p: &PathBuf| Log::read_with(p, period, &options);
    let logs = cmd.logs.iter().map(read).collect::<Result<Vec<_>>>()?;
    let mut spec = IdentifySpec::new(free.clone());
    spec.horizon = cmd.horizon;
    spec.horizons.clone_from(&cmd.horizons);
    spec.process_noise = cmd.process_noise;
    spec.max_evaluations = cmd.max_evaluations;
    spec.validate = cmd.validate.iter().map(read).collect::<Result<Vec<_>>>()?;
    spec.hold_out = cmd.hold_out;
    if let Some(text) = &cmd.noise {
        spec.noise = noise_of(text)?;
    }
    if let Some(text) = &cmd.bounds {
        spec.bounds = FreeKey::parse_bounds(text, &free)?;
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
    let found = identify(&base, &logs, &spec, &|n| bar.set_position(n as u64));
    bar.finish_and_clear();
    let found = found?;
    let robot = found.robot_toml(&base)?;
    // The written robot must run: a scenario twip refuses is never written.
    Scenario::from_toml(&robot, &cmd.out)?;
    if let (Some(plot), Some(white)) = (&cmd.plot, &whiteness) {
        twip::io::figure::write_figure(plot, &found.figure())?;
        twip::io::figure::write_figure(white, &found.whiteness_figure())?;
    }
    write_text(&cmd.out, &robot)?;
    let status = exit::of_stop(found.stop);
    if cmd.json {
        return Ok(Done {
            text: serde_json::to_string_pretty(&found.to_json())? + "\n",
            status,
        });
    }
    let mut text = found.table();
    text.push_str(&found.details());
    if let (Some(plot), Some(white)) = (&cmd.plot, &whiteness) {
        text.push_str(&format!(
            "wrote {} and {}\n",
            plot.display(),
            white.display()
        ));
    }
    text.push_str(&format!("wrote {}\n", cmd.out.display()));
    Ok(Done { text, status })
}
