"""`twip.tune` against the CLI's `twip tune`: the same file, held-out table and front."""

import csv
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest

import twip

ROOT = Path(__file__).resolve().parents[2]
OPTIONS = {"samples": 4, "budget": 40, "particles": 8, "held_out": 6, "seed": 3}


def cli(*args: str) -> subprocess.CompletedProcess:
    """Runs the CLI (`TWIP_BIN`, or `cargo run --release` from the repository)."""
    binary = os.environ.get("TWIP_BIN")
    cmd = [binary] if binary else ["cargo", "run", "--quiet", "--release", "--"]
    return subprocess.run(cmd + list(args), cwd=ROOT, capture_output=True, text=True)


@pytest.fixture(scope="module")
def short(tmp_path_factory):
    """configs/hardware.toml at 5 N·m over 3 s: a cheap search."""
    text = (ROOT / "configs" / "hardware.toml").read_text()
    edited = text.replace("torque_limit = 10.0", "torque_limit = 5.0").replace(
        "t_end = 50.0", "t_end = 3.0")
    assert edited.count("5.0") > text.count("5.0") and "t_end = 3.0" in edited
    path = tmp_path_factory.mktemp("tune") / "h5.toml"
    path.write_text(edited)
    return path


def test_tune_returns_what_the_cli_writes(short, tmp_path):
    out, front = tmp_path / "tuned.toml", tmp_path / "front.csv"
    flags = [f"--{k.replace('_', '-')}={v}" for k, v in OPTIONS.items()]
    done = cli("tune", str(short), "--controller", "state_feedback", "--out", str(out),
               "--front", str(front), *flags)
    assert done.returncode == 0, done.stderr

    got = twip.tune(short, controller="state_feedback", **OPTIONS)
    assert got["scenario"] == out.read_text()
    assert got["controller"] == "state_feedback"
    assert got["evaluations"] == 40

    # The front: every numeric column of the CSV, row for row.
    with front.open() as f:
        rows = list(csv.DictReader(f))
    assert len(rows) >= 1
    assert set(got["front"]) == set(rows[0]) - {"controller"}
    for name, column in got["front"].items():
        assert isinstance(column, np.ndarray) and column.shape == (len(rows),)
        cells = np.array([float(r[name]) if r[name] else np.nan for r in rows])
        np.testing.assert_array_equal(column, cells, err_msg=name)
    # Exactly one row is the written design, unless the untuned one was kept.
    assert got["front"]["written"].sum() == (0 if got["kept"] else 1)

    # The design is the written scenario's: its closed-loop poles' real parts.
    if not got["kept"]:
        assert set(got["design"]) >= {"pole1_re", "observer1", "observer3"}
        assert repr(got["design"]["observer2"]) in got["scenario"]

    # The held-out table is the comment block's two lines.
    held = got["held_out"]
    assert list(held["design"]) == ["tuned", "untuned"]
    assert held["samples"].tolist() == [6.0, 6.0]
    for i, name in enumerate(["tuned", "untuned"]):
        line = next(x for x in got["scenario"].splitlines() if x.startswith(f"# {name} "))
        assert f"upright {int(held['upright'][i]):>3} of 6" in line, line
        assert f"pitch ITSE {held['pitch_itse'][i]:.5f}" in line, line


def test_tune_refuses_bad_options_by_name(short):
    with pytest.raises(twip.ArgumentError, match="budgett"):
        twip.tune(short, budgett=10)
    with pytest.raises(twip.ArgumentTypeError, match="samples"):
        twip.tune(short, samples=2.5)
    with pytest.raises(twip.ArgumentError, match="samples"):
        twip.tune(short, samples=-1)
    with pytest.raises(twip.ArgumentTypeError, match="controller"):
        twip.tune(short, controller=3)
    with pytest.raises(twip.ArgumentError, match="super_twisting|tunes"):
        twip.tune(short, controller="super_twisting", **OPTIONS)
    # The library names the keyword, never the CLI's flag.
    with pytest.raises(twip.ArgumentError, match="max_hf: 1.5 must lie in") as caught:
        twip.tune(short, max_hf=1.5, **OPTIONS)
    assert "--" not in str(caught.value)


def test_a_goal_no_design_meets_returns_stop_infeasible_with_the_best(short):
    small = {"samples": 4, "particles": 8, "held_out": 4, "budget": 16}
    found = twip.tune(short, "state_feedback", min_disk=1.99, **small)
    assert found["stop"] == "infeasible"
    assert found["scenario"] is None
    assert "`min_disk`" in found["infeasible"] and "--" not in found["infeasible"]
    assert found["evaluations"] >= 16
    # The smallest budget the swarm takes, two rounds: too few to call it converged.
    done = twip.tune(short, "state_feedback", **small)
    assert done["stop"] == "budget" and done["scenario"].startswith("# Tuned by")
