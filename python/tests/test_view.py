"""`twip.view` and `Run.view()`: the page `twip view` writes, from Python."""

import json
import pathlib
import re

import pytest

import twip

ROOT = pathlib.Path(__file__).resolve().parents[2]

SHORT = (ROOT / "configs" / "hardware.toml").read_text().replace("t_end = 50.0", "t_end = 2.0")


def page_data(html):
    m = re.search(r'id="twip-data">(.*?)</script>', html, re.S)
    assert m, "the page embeds its data"
    return json.loads(m.group(1))


def test_run_view_holds_the_run_and_shows_inline():
    runs = twip.run_scenario(twip.from_toml(SHORT, "short.toml"), controllers=["ismc", "lqr"])
    page = runs["lqr"].view()
    assert isinstance(page, twip.Page)
    assert "http" not in page.html
    data = page_data(page.html)
    (run,) = data["scenarios"][0]["runs"]
    assert run["controller"] == "lqr" and run["outcome"] == runs["lqr"].outcome
    # The states kept are the trace's own samples.
    t, x3 = runs["lqr"].trace["t"], runs["lqr"].trace["x3"]
    i = list(t).index(run["t"][3])
    assert abs(run["states"]["x3"][3] - x3[i]) <= 5e-7
    shown = page._repr_html_()
    assert shown.startswith("<iframe") and "srcdoc=" in shown and "<script" not in shown


def test_run_view_without_a_trace_says_so():
    runs = twip.run_scenario(twip.from_toml(SHORT, "short.toml"), controllers="ismc", trace=False)
    with pytest.raises(twip.ArgumentError, match="has no row with a finite state to draw"):
        runs["ismc"].view()


def test_view_writes_the_page_of_a_folder_and_refuses_bad_ones(tmp_path):
    folder = tmp_path / "hardware"
    folder.mkdir()
    (folder / "trace_ismc.csv").write_text("t,x1,x3,x5\n0,0,0.1,0\n1,0,0.05,0\n")
    written = twip.view(folder)
    assert pathlib.Path(written) == folder / "view.html"
    assert page_data((folder / "view.html").read_text())["scenarios"][0]["name"] == "hardware"
    out = tmp_path / "elsewhere.html"
    assert pathlib.Path(twip.view(str(folder), out=out)) == out
    with pytest.raises(twip.MissingFileError) as e:
        twip.view(tmp_path / "no-such-folder")
    assert isinstance(e.value, FileNotFoundError)
    (tmp_path / "empty").mkdir()
    with pytest.raises(twip.ArgumentError, match="holds no trace"):
        twip.view(tmp_path / "empty")
    before = (folder / "trace_ismc.csv").read_text()
    with pytest.raises(twip.OutputError):
        twip.view(folder, out=folder / "trace_ismc.csv")
    assert (folder / "trace_ismc.csv").read_text() == before
    with pytest.raises(twip.ArgumentTypeError):
        twip.view(3)
