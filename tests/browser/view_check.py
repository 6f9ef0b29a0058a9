"""The page `twip view` writes, checked in headless Chromium over the DevTools protocol.

    python3 tests/browser/view_check.py PAGE.html SCENARIO_DIR [--screenshot FILE.png]

SCENARIO_DIR holds the traces the page was written from. The check fails (exit 1, the reason
printed) when the page throws or logs an error, names a network address or passes 5 MB, leaves
a controller unnamed, does not advance its time while playing, draws a pitch more than 1e-3 rad
from the trace's at the time it shows, does not seek to where a plot is clicked or the scrubber
is set, or shows a blank screenshot. Only Python's standard library is used."""

import argparse
import base64
import csv
import os
import re
import shutil
import sys
import time
import zlib
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from cdp import FLAGS, Browser  # noqa: E402

TOLERANCE = 1e-3  # rad


def fail(why):
    print(f"view_check: FAIL: {why}")
    sys.exit(1)


def read_trace(path):
    """The trace's t and x3 columns, up to the first non-finite state."""
    t, x3 = [], []
    with open(path, newline="") as f:
        for row in csv.DictReader(f):
            a, b = float(row["t"]), float(row["x3"])
            if not (abs(a) < float("inf") and abs(b) < float("inf")):
                break
            t.append(a)
            x3.append(b)
    return t, x3


def interpolate(t, v, x):
    """v at x, linear between samples, held at the ends."""
    if x <= t[0]:
        return v[0]
    if x >= t[-1]:
        return v[-1]
    lo, hi = 0, len(t) - 1
    while hi - lo > 1:
        m = (lo + hi) // 2
        if t[m] <= x:
            lo = m
        else:
            hi = m
    f = (x - t[lo]) / (t[hi] - t[lo])
    return v[lo] + f * (v[hi] - v[lo])


def png_colours(data):
    """The number of distinct colours of an 8-bit RGB or RGBA PNG (zlib and the five row
    filters, as the PNG specification defines them)."""
    assert data[:8] == b"\x89PNG\r\n\x1a\n", "not a PNG"
    pos, idat, width, height, channels = 8, b"", 0, 0, 0
    while pos < len(data):
        n = int.from_bytes(data[pos:pos + 4], "big")
        kind, body = data[pos + 4:pos + 8], data[pos + 8:pos + 8 + n]
        if kind == b"IHDR":
            width, height = int.from_bytes(body[:4], "big"), int.from_bytes(body[4:8], "big")
            assert body[8] == 8 and body[9] in (2, 6), "only 8-bit RGB(A) is read"
            channels = 3 if body[9] == 2 else 4
        elif kind == b"IDAT":
            idat += body
        pos += 12 + n
    raw = zlib.decompress(idat)
    stride = width * channels
    prev = bytearray(stride)
    colours = set()
    for y in range(height):
        row = raw[y * (stride + 1):(y + 1) * (stride + 1)]
        kind, line = row[0], bytearray(row[1:])
        for i in range(stride):
            a = line[i - channels] if i >= channels else 0
            b = prev[i]
            c = prev[i - channels] if i >= channels else 0
            if kind == 1:
                line[i] = (line[i] + a) & 255
            elif kind == 2:
                line[i] = (line[i] + b) & 255
            elif kind == 3:
                line[i] = (line[i] + (a + b) // 2) & 255
            elif kind == 4:
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                pred = a if pa <= pb and pa <= pc else (b if pb <= pc else c)
                line[i] = (line[i] + pred) & 255
        if y % 4 == 0:
            for i in range(0, stride, channels * 3):
                colours.add(bytes(line[i:i + 3]))
        prev = line
    return len(colours)


def errors_of(browser):
    browser.drain()
    out = []
    for e in browser.events:
        p = e.get("params", {})
        if e["method"] == "Runtime.exceptionThrown":
            out.append(p["exceptionDetails"].get("exception", {}).get("description")
                       or p["exceptionDetails"].get("text"))
        elif e["method"] == "Runtime.consoleAPICalled" and p.get("type") in ("error", "assert"):
            out.append(" ".join(str(a.get("value", a.get("description"))) for a in p["args"]))
        elif e["method"] == "Log.entryAdded" and p["entry"]["level"] == "error":
            out.append(p["entry"]["text"])
    return out


def robots(browser):
    return browser.evaluate(
        "[...document.querySelectorAll('.robot')].map(d => ({c: d.dataset.controller, "
        "t: Number(d.dataset.t), pitch: Number(d.dataset.pitch), text: d.textContent}))"
    )


def check_pitch(browser, traces, what):
    rs = robots(browser)
    if len(rs) != len(traces):
        fail(f"{what}: {len(rs)} robots drawn for {len(traces)} traces")
    for r in rs:
        t, x3 = traces[r["c"]]
        want = interpolate(t, x3, r["t"])
        if not abs(r["pitch"] - want) <= TOLERANCE:
            fail(f"{what}: {r['c']} drawn at pitch {r['pitch']} at t = {r['t']}, "
                 f"the trace has {want}")
    print(f"view_check: {what}: {len(rs)} robots, each drawn pitch within {TOLERANCE} rad "
          f"of the trace's at t = {rs[0]['t']:.4f} s")
    return rs


def open_page(b, page, folder):
    """Loads `page` on the scenario of `folder` (its name in the address), with the domains
    whose events report errors enabled first, and waits for its first frame."""
    for domain in ("Runtime", "Log", "Page"):
        b.call(f"{domain}.enable")
    b.call("Page.navigate", url=page.as_uri() + "#scenario=" + folder.resolve().name)
    b.wait_event("Page.loadEventFired")
    deadline = time.monotonic() + 30
    while b.evaluate("document.documentElement.dataset.ready") != "1":
        if time.monotonic() > deadline:
            fail("the page never drew its first frame")
        time.sleep(0.05)


def check_virtual_time(binary, page, traces, scenario):
    """The page under virtual time (`--virtual-time-budget`, `--dump-dom`): after 2 s of it
    the animation shows about 2 s, and each robot's drawn pitch is the trace's there."""
    import subprocess
    import tempfile
    with tempfile.TemporaryDirectory(prefix="twip-chromium-") as profile:
        out = subprocess.run(
            [binary, *[f for f in FLAGS if f != "--remote-debugging-pipe"],
             f"--user-data-dir={profile}", "--virtual-time-budget=2000", "--dump-dom",
             page.as_uri() + "#scenario=" + scenario],
            capture_output=True, text=True, timeout=120, check=False)
    dom = out.stdout
    m = re.search(r'<html[^>]*data-time="([0-9.]+)"', dom)
    if not m:
        fail(f"--dump-dom: no data-time on the page (exit {out.returncode})")
    t = float(m.group(1))
    if not 1.0 <= t <= 3.0:
        fail(f"after 2 s of virtual time the page shows t = {t}")
    robots_seen = re.findall(
        r'class="robot" data-controller="([^"]+)" data-t="([0-9.e-]+)" data-pitch="([0-9.e-]+)"',
        dom)
    if len(robots_seen) != len(traces):
        fail(f"--dump-dom: {len(robots_seen)} robots drawn for {len(traces)} traces")
    for c, rt, pitch in robots_seen:
        tt, x3 = traces[c.replace("&lt;", "<").replace("&gt;", ">").replace("&amp;", "&")]
        want = interpolate(tt, x3, float(rt))
        if not abs(float(pitch) - want) <= TOLERANCE:
            fail(f"--dump-dom: {c} drawn at pitch {pitch} at t = {rt}, the trace has {want}")
    print(f"view_check: 2 s of virtual time (--dump-dom): t = {t:.3f} s, "
          f"{len(robots_seen)} pitches within {TOLERANCE} rad of the trace's")


def check_sweep(b, page, folder):
    """A sweep's folder: its plot drawn, every controller named, a click on a point reading
    out that point's counts, no script error."""
    with open(folder / "sweep.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    controllers = sorted({r["controller"] for r in rows})
    open_page(b, page, folder)
    entries = b.evaluate("document.querySelectorAll('#sweep .legend span').length")
    if entries != len(controllers):
        fail(f"the sweep's legend has {entries} entries for {len(controllers)} controllers")
    inked = b.evaluate(
        "(() => { const c = document.querySelector('#sweep canvas'); if (!c) return 0;"
        "const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data; let n = 0;"
        "for (let i = 3; i < d.length; i += 4) if (d[i] > 0) n++; return n; })()"
    )
    if inked < 500:
        fail(f"the sweep's plot is blank ({inked} pixels drawn)")
    rect = b.evaluate(
        "(() => { const r = document.querySelector('#sweep canvas').getBoundingClientRect();"
        "return [r.left, r.top, r.width, r.height]; })()"
    )
    # The first key value's points sit 5 % in from the left; a click there names its counts.
    x, y = rect[0] + 58 + 0.05 * (rect[2] - 68) / 1.1, rect[1] + rect[3] - 40
    for kind in ("mousePressed", "mouseReleased"):
        b.call("Input.dispatchMouseEvent", type=kind, x=x, y=y, button="left", clickCount=1)
    readout = b.evaluate("document.querySelector('#sweep .readout').textContent")
    if "runs held" not in readout:
        fail(f"a click on the sweep's plot read out {readout!r}")
    errs = errors_of(b)
    if errs:
        fail("script errors: " + "; ".join(map(str, errs)))
    print(f"view_check: sweep of {len(rows)} rows, {len(controllers)} controllers; {inked} "
          f"pixels drawn; a click read out: {readout}")
    print(f"view_check: ok ({page.name}, {page.stat().st_size} bytes, a sweep)")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("page")
    ap.add_argument("scenario_dir")
    ap.add_argument("--screenshot", default=None)
    ap.add_argument("--browser", default=os.environ.get("CHROMIUM", "chromium-headless-shell"))
    a = ap.parse_args()
    page = Path(a.page).resolve()
    text = page.read_text(encoding="utf-8")
    size = page.stat().st_size
    if size > 5 * 1024 * 1024:
        fail(f"{page} is {size} bytes, over 5 MB")
    for pattern in (r"https?:", r"\bwss?:", r"//[a-z0-9.-]+\.[a-z]{2,}/", r"\bsrc\s*="):
        if re.search(pattern, text, re.I):
            fail(f"{page} names a network address ({pattern})")
    traces = {}
    for f in sorted(Path(a.scenario_dir).glob("trace_*.csv")):
        traces[f.stem[len("trace_"):]] = read_trace(f)
    sweep = (Path(a.scenario_dir) / "sweep.csv").is_file()
    if not traces and not sweep:
        fail(f"no trace and no sweep in {a.scenario_dir}")
    binary = shutil.which(a.browser) or a.browser
    b = Browser(binary)
    try:
        if not traces:
            check_sweep(b, page, Path(a.scenario_dir))
            return
        open_page(b, page, Path(a.scenario_dir))
        body = b.evaluate("document.body.innerText")
        for c in traces:
            if c not in body:
                fail(f"controller {c} is not named on the page")
        t0 = float(b.evaluate("document.documentElement.dataset.time"))
        time.sleep(1.5)
        t1 = float(b.evaluate("document.documentElement.dataset.time"))
        if not t1 > t0 + 0.3:
            fail(f"the animation did not advance while playing: t = {t0} then {t1}")
        print(f"view_check: playing, the time went from {t0:.3f} to {t1:.3f} s in 1.5 s")
        b.evaluate("document.getElementById('play').click()")
        if b.evaluate("document.documentElement.dataset.state") != "paused":
            fail("the play button did not pause")
        check_pitch(b, traces, "paused")
        # Seek by a real click at 70 % across the pitch plot.
        rect = b.evaluate(
            "(() => { const c = document.querySelector('canvas[aria-label^=\"x3\"]');"
            "c.scrollIntoView(); const r = c.getBoundingClientRect();"
            "return [r.left, r.top, r.width, r.height]; })()"
        )
        end = max(t[-1] for t, _ in traces.values())
        start = min(t[0] for t, _ in traces.values())
        left, width = rect[0] + 58, rect[2] - 58 - 10
        x, y = left + 0.7 * width, rect[1] + rect[3] / 2
        for kind in ("mousePressed", "mouseReleased"):
            b.call("Input.dispatchMouseEvent", type=kind, x=x, y=y, button="left", clickCount=1)
        want = start + 0.7 * (end - start)
        got = float(b.evaluate("document.documentElement.dataset.time"))
        if not abs(got - want) <= (end - start) / width * 1.5:
            fail(f"a click at 70 % of the pitch plot sought t = {got}, not {want}")
        print(f"view_check: a click on the pitch plot sought t = {got:.3f} s (70 % of the run)")
        check_pitch(b, traces, "after the click")
        # Seek with the scrubber.
        b.evaluate(
            "(() => { const s = document.getElementById('scrub'); s.value = '2500';"
            "s.dispatchEvent(new Event('input')); })()"
        )
        want = start + 0.25 * (end - start)
        got = float(b.evaluate("document.documentElement.dataset.time"))
        if not abs(got - want) <= 1e-6 + (end - start) * 1e-4:
            fail(f"the scrubber at 25 % sought t = {got}, not {want}")
        check_pitch(b, traces, "after the scrubber")
        # The plots' moving windows, playing: 2 s, then 0.2 s (the ticks' scale).
        for window in ("2", "0.2"):
            b.evaluate(
                "(() => { const s = document.getElementById('window'); s.value = '%s';"
                "s.dispatchEvent(new Event('change'));"
                "document.getElementById('play').click(); })()" % window
            )
            time.sleep(0.5)
            b.evaluate("document.getElementById('play').click()")
            errs = errors_of(b)
            if errs:
                fail(f"script errors in the {window} s window: " + "; ".join(map(str, errs)))
            check_pitch(b, traces, f"in the {window} s window")
        b.evaluate(
            "(() => { const s = document.getElementById('window'); s.value = 'all';"
            "s.dispatchEvent(new Event('change')); })()"
        )
        b.evaluate("window.scrollTo(0, 0)")
        shot = base64.b64decode(b.call("Page.captureScreenshot", format="png")["data"])
        colours = png_colours(shot)
        if colours < 8:
            fail(f"the screenshot has {colours} colours: blank")
        if a.screenshot:
            Path(a.screenshot).parent.mkdir(parents=True, exist_ok=True)
            Path(a.screenshot).write_bytes(shot)
        print(f"view_check: screenshot {len(shot)} bytes, {colours} colours"
              + (f", kept as {a.screenshot}" if a.screenshot else ""))
        errs = errors_of(b)
        if errs:
            fail("script errors: " + "; ".join(map(str, errs)))
        if b.evaluate("document.documentElement.dataset.errors || '0'") != "0":
            fail("the page counted an uncaught error")
    finally:
        b.close()
    check_virtual_time(binary, page, traces, Path(a.scenario_dir).resolve().name)
    print(f"view_check: ok ({page.name}, {size} bytes, {len(traces)} controllers)")


if __name__ == "__main__":
    main()
