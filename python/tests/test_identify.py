"""`twip.identify` against the CLI's `twip identify --json`, on a log file and on columns."""

import json
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest

import twip

ROOT = Path(__file__).resolve().parents[2]
EXAMPLE = ROOT / "examples" / "identify"
TRUTH = {"plant.l": 0.16, "plant.i2": 2.5}


def cli(*args: str) -> subprocess.CompletedProcess:
    """Runs the CLI (`TWIP_BIN`, or `cargo run --release` from the repository)."""
    binary = os.environ.get("TWIP_BIN")
    cmd = [binary] if binary else ["cargo", "run", "--quiet", "--release", "--"]
    return subprocess.run(cmd + list(args), cwd=ROOT, capture_output=True, text=True)


@pytest.fixture(scope="module")
def experiment(tmp_path_factory):
    """A 20 s experiment of examples/identify/robot.toml: its scenario and its trace."""
    work = tmp_path_factory.mktemp("identify")
    robot = (EXAMPLE / "robot.toml").read_text().replace("t_end = 60.0", "t_end = 20.0")
    assert "t_end = 20.0" in robot
    (work / "robot.toml").write_text(robot)
    done = cli("run", str(work / "robot.toml"), "--out", str(work / "o"))
    assert done.returncode == 0, done.stderr
    return work, work / "o" / "robot" / "trace_ismc.csv"


def test_identify_on_a_path_and_on_columns_equals_the_cli(experiment, tmp_path):
    work, trace = experiment
    guess = str(EXAMPLE / "guess.toml")
    done = cli("identify", str(trace), "--scenario", guess, "--free", "l,i2",
               "--out", str(tmp_path / "robot.toml"), "--json")
    assert done.returncode == 0, done.stderr
    expected = json.loads(done.stdout)

    from_path = twip.identify(trace, guess, free=["l", "i2"])
    assert from_path["parameters"] == expected["parameters"]
    assert from_path["fit"] == expected["fit"]
    # The robot it returns is the file the CLI wrote, and a scenario twip runs.
    assert from_path["robot"] == (tmp_path / "robot.toml").read_text()
    runs = twip.run_scenario(twip.from_toml(from_path["robot"]))
    assert runs["ismc"].outcome == "completed"

    # The same log as numpy columns, ticks only (the trace has four rows a tick).
    columns = np.genfromtxt(trace, delimiter=",", names=True)
    log = {name: columns[name][::4] for name in ("t", "y1", "y2", "y3", "cmd_l", "cmd_r")}
    from_columns = twip.identify(log, guess, free="l,i2")
    assert from_columns["parameters"] == expected["parameters"]
    for key, truth in TRUTH.items():
        p = from_columns["parameters"][key]
        assert p["identifiable"] is True
        assert abs(p["value"] - truth) <= 0.03 * truth, (key, p)
        assert p["low"] < p["value"] < p["high"]


def test_bad_logs_and_keys_raise_typed_errors(experiment):
    _, trace = experiment
    guess = str(EXAMPLE / "guess.toml")
    columns = np.genfromtxt(trace, delimiter=",", names=True)
    log = {name: columns[name][::4] for name in ("t", "y1", "y2", "y3", "cmd_l")}
    with pytest.raises(twip.LogError, match="cmd_r"):
        twip.identify(log, guess, free=["l"])
    log["cmd_r"] = columns["cmd_r"][::4].copy()
    log["cmd_r"][7] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        twip.identify(log, guess, free=["l"])
    with pytest.raises(twip.ArgumentError, match="height"):
        twip.identify(trace, guess, free=["l", "height"])
    with pytest.raises(twip.ArgumentError, match="twice"):
        twip.identify(trace, guess, free="l,plant.l")
    with pytest.raises(twip.MissingFileError):
        twip.identify(trace.parent / "no_such_log.csv", guess, free=["l"])
    with pytest.raises(twip.ArgumentTypeError):
        twip.identify(3.5, guess, free=["l"])


def test_identify_reads_a_foreign_log_through_columns_as_the_cli_does(experiment, tmp_path):
    """The experiment rewritten as a lab logs it (blanks, `%` comments, no header, ms and
    degrees, a row every tick), fitted through `columns=` as `--columns` fits it, and the
    validation's shape."""
    _, trace = experiment
    guess = str(EXAMPLE / "guess.toml")
    c = np.genfromtxt(trace, delimiter=",", names=True)
    rows = np.column_stack([c["t"][::4] * 1e3, c["cmd_l"][::4], c["cmd_r"][::4],
                            c["y1"][::4], np.degrees(c["y2"][::4]), c["y3"][::4]])
    log = tmp_path / "lab.log"
    np.savetxt(log, rows, fmt="%.10g", header="a lab log", comments="% ")
    columns = "t=1:ms,cmd_l=2,cmd_r=3,position=4,pitch=5:deg,heading=6"
    done = cli("identify", str(log), "--columns", columns, "--scenario", guess,
               "--free", "l,i2", "--out", str(tmp_path / "robot.toml"), "--json")
    assert done.returncode == 0, done.stderr
    expected = json.loads(done.stdout)
    found = twip.identify(log, guess, free="l,i2", columns=columns, horizons=[0.3])
    assert found["parameters"] == expected["parameters"]
    assert "whitespace-separated" in found["logs"][0]["read"]
    assert set(found["validation"]) == {"position", "pitch", "heading"}
    assert set(found["validation"]["pitch"]) == {"0.3", "whiteness", "explained"}
    assert found["validation"]["pitch"]["0.3"]["nrmse"] < found["validation_prior"]["pitch"]["0.3"]["nrmse"]
    for key, truth in TRUTH.items():
        assert abs(found["parameters"][key]["value"] - truth) <= 0.03 * truth
    with pytest.raises(twip.ArgumentError, match="tilt"):
        twip.identify(log, guess, free="l", columns="t=1:ms,cmd_l=2,cmd_r=3,tilt=5")


def test_a_fit_out_of_budget_returns_stop_budget_with_its_best(experiment):
    _, trace = experiment
    guess = str(EXAMPLE / "guess.toml")
    found = twip.identify(trace, guess, free=["l", "i2"], max_evaluations=1)
    assert found["stop"] == "budget"
    l = found["parameters"]["plant.l"]
    assert np.isfinite(l["value"]) and l["value"] != l["initial"]
    assert any("stop: budget" in w for w in found["warnings"])
    assert twip.identify(trace, guess, free=["l", "i2"])["stop"] == "converged"


def test_bad_keywords_are_named_by_their_keyword_never_a_flag(experiment):
    _, trace = experiment
    guess = str(EXAMPLE / "guess.toml")
    bad = [
        {"hold_out": 1.5},
        {"horizons": [-0.1]},
        {"bounds": "plant.l=0.5:0.1"},
        {"columns": "t=1,cmd_l=2,cmd_r=3,tilt=4"},
        {"noise": {"pitch": -1.0}},
        {"process_noise": -1.0},
    ]
    for kwargs in bad:
        with pytest.raises(twip.Error) as caught:
            twip.identify(trace, guess, free=["l"], **kwargs)
        message = str(caught.value)
        keyword = next(iter(kwargs))
        assert "--" not in message, message
        assert keyword.split("_")[0] in message or "tilt" in message, (keyword, message)
