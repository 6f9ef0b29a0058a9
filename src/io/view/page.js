"use strict";
// twip view: the page's script. It reads the data embedded in #twip-data, animates each
// run's robot and draws the plots on canvases. The time shown and each robot's drawn state
// are written into attributes (html[data-time], .robot[data-pitch]) for tests to read.
(function () {
  const root = document.documentElement;
  let errors = 0;
  window.addEventListener("error", function () {
    errors += 1;
    root.dataset.errors = String(errors);
  });
  const DATA = JSON.parse(document.getElementById("twip-data").textContent);
  const $ = (id) => document.getElementById(id);
  const GRID = "#e4e4e4", AXIS = "#888", FELL = "#c0392b", TICK = "#999";
  const state = { sc: 0, t: 0, playing: true, speed: 1, win: "all", last: null };
  let cards = [], panels = [], cache = null, sweeps = [];

  // The largest i with a[i] <= x (0 below the first).
  function below(a, x) {
    let lo = 0, hi = a.length - 1;
    if (hi < 0 || x <= a[0]) return 0;
    if (x >= a[hi]) return hi;
    while (hi - lo > 1) {
      const m = (lo + hi) >> 1;
      if (a[m] <= x) lo = m; else hi = m;
    }
    return lo;
  }
  // v at x, linear between the samples at times t.
  function lerp(t, v, x) {
    const n = t.length;
    if (x <= t[0]) return v[0];
    if (x >= t[n - 1]) return v[n - 1];
    const i = below(t, x), f = (x - t[i]) / (t[i + 1] - t[i]);
    return v[i] + f * (v[i + 1] - v[i]);
  }
  // The torque slice that holds time x.
  function slice(sc, x) {
    const [t0, w] = sc.slices, n = sliceCount(sc);
    return Math.max(0, Math.min(n - 1, Math.floor((x - t0) / w)));
  }
  function sliceCount(sc) {
    for (const r of sc.runs) for (const k in r.torques) return r.torques[k].mean.length;
    return 1;
  }
  function fmt(v, d) {
    if (v === null || !isFinite(v)) return "—";
    const s = v.toFixed(d);
    return /^-?0\.?0*$/.test(s) ? "0" : s;
  }
  function scenario() { return DATA.scenarios[state.sc]; }
  // A run's state at the page's time (held at its last sample after a fall).
  function at(run, t) {
    const x = Math.min(t, run.end);
    return {
      t: x,
      x1: lerp(run.t, run.states.x1, x),
      x3: lerp(run.t, run.states.x3, x),
      x5: lerp(run.t, run.states.x5, x),
    };
  }

  // ---- canvases -------------------------------------------------------------------------
  function fit(canvas) {
    const r = canvas.getBoundingClientRect(), dpr = window.devicePixelRatio || 1;
    const w = Math.max(50, Math.round(r.width)), h = Math.max(50, Math.round(r.height));
    if (canvas.width !== Math.round(w * dpr) || canvas.height !== Math.round(h * dpr)) {
      canvas.width = Math.round(w * dpr);
      canvas.height = Math.round(h * dpr);
    }
    const ctx = canvas.getContext("2d");
    ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
    return { ctx, w, h };
  }

  // ---- robots -------------------------------------------------------------------------
  function buildRobots(sc) {
    const box = $("robots");
    box.textContent = "";
    cards = sc.runs.map(function (run) {
      const div = document.createElement("div");
      div.className = "robot";
      div.dataset.controller = run.controller;
      const h2 = document.createElement("h2");
      const sw = swatch(run, 30, 3);
      const name = document.createElement("span");
      name.className = "name";
      name.textContent = run.label + " (" + run.controller + ")";
      h2.append(sw, name);
      h2.title = run.label + " (" + run.controller + ")";
      const canvas = document.createElement("canvas");
      const outcome = document.createElement("div");
      outcome.className = "outcome" + (run.fell_at !== null ? " bad" : "");
      outcome.textContent = run.outcome;
      const readout = document.createElement("div");
      readout.className = "readout";
      div.append(h2, canvas, outcome, readout);
      box.append(div);
      return { run, div, canvas, readout };
    });
  }
  function drawRobot(sc, card, t) {
    const { run, canvas } = card;
    const { ctx, w, h } = fit(canvas);
    const s = at(run, t);
    const [r, l, d] = sc.robot;
    const fell = run.fell_at !== null && t >= run.fell_at;
    const body = fell ? FELL : run.color;
    ctx.clearRect(0, 0, w, h);
    // Side view, the left 62 %: the camera follows the robot along x1.
    const sw = Math.round(w * 0.62), ground = h - 22;
    const H = Math.max(4 * l, 3 * r);
    const k = (ground - 28) / (2 * r + H);
    const cx = sw / 2, cy = ground - r * k;
    ctx.fillStyle = "#666"; ctx.font = "11px system-ui, sans-serif";
    ctx.fillText("side", 4, 12);
    ctx.strokeStyle = AXIS; ctx.lineWidth = 1;
    ctx.beginPath(); ctx.moveTo(0, ground); ctx.lineTo(sw, ground); ctx.stroke();
    const step = 0.5, first = Math.floor((s.x1 - cx / k) / step) - 1;
    ctx.fillStyle = "#777";
    for (let i = first; i * step < s.x1 + cx / k + step; i++) {
      const gx = cx + (i * step - s.x1) * k;
      if (gx < 0 || gx > sw) continue;
      ctx.beginPath(); ctx.moveTo(gx, ground); ctx.lineTo(gx, ground + 5); ctx.stroke();
      if (i % 2 === 0) ctx.fillText(fmt(i * step, 1) + " m", gx + 2, ground + 16);
    }
    // The body, leaning by the pitch x3 (positive towards +x1), its centre of mass at l.
    const tip = [cx + H * k * Math.sin(s.x3), cy - H * k * Math.cos(s.x3)];
    ctx.strokeStyle = body; ctx.lineWidth = 12; ctx.lineCap = "round";
    ctx.beginPath(); ctx.moveTo(cx, cy); ctx.lineTo(tip[0], tip[1]); ctx.stroke();
    ctx.fillStyle = "#fff";
    ctx.beginPath();
    ctx.arc(cx + l * k * Math.sin(s.x3), cy - l * k * Math.cos(s.x3), 3, 0, 2 * Math.PI);
    ctx.fill();
    // The wheel, turned by x1 / r (rolling without slip).
    ctx.lineCap = "butt";
    ctx.strokeStyle = "#333"; ctx.lineWidth = 3;
    ctx.beginPath(); ctx.arc(cx, cy, r * k, 0, 2 * Math.PI); ctx.stroke();
    ctx.lineWidth = 1.5;
    const turn = s.x1 / r;
    for (let i = 0; i < 4; i++) {
      const a = turn + i * Math.PI / 2;
      ctx.beginPath(); ctx.moveTo(cx, cy);
      ctx.lineTo(cx + r * k * Math.cos(a), cy + r * k * Math.sin(a)); ctx.stroke();
    }
    // The torques: a bar per wheel, the mean over this moment's slice, its range lighter,
    // full scale the largest torque of any run.
    const i = slice(sc, s.t);
    const mid = (ground + 22) / 2, half = Math.min(52, mid - 22), scale = half / sc.torque_max;
    let bx = 10;
    for (const u of ["u_l", "u_r"]) {
      const q = run.torques[u];
      if (!q) continue;
      ctx.strokeStyle = GRID; ctx.lineWidth = 1;
      ctx.strokeRect(bx - 0.5, mid - half - 0.5, 15, 2 * half + 1);
      const lo = q.lo[i], hi = q.hi[i], m = q.mean[i];
      ctx.fillStyle = run.color + "55";
      ctx.fillRect(bx, mid - hi * scale, 14, Math.max(1, (hi - lo) * scale));
      ctx.fillStyle = run.color;
      ctx.fillRect(bx + 3, Math.min(mid, mid - m * scale), 8, Math.max(1, Math.abs(m * scale)));
      ctx.strokeStyle = AXIS;
      ctx.beginPath(); ctx.moveTo(bx - 3, mid); ctx.lineTo(bx + 17, mid); ctx.stroke();
      ctx.fillStyle = "#666";
      ctx.fillText(u === "u_l" ? "L" : "R", bx + 4, mid + half + 12);
      bx += 22;
    }
    if (bx > 10) {
      ctx.fillStyle = "#888";
      ctx.fillText("±" + fmt(sc.torque_max, 1) + " N·m", 6, mid - half - 4);
    }
    // Top view, the right 38 %: the heading x5 (counter-clockwise seen from above).
    const tx = sw + (w - sw) / 2, ty = h / 2, kt = (Math.min(w - sw, h) - 36) / (1.4 * d);
    ctx.fillStyle = "#666"; ctx.fillText("top", sw + 4, 12);
    ctx.strokeStyle = GRID; ctx.lineWidth = 1;
    ctx.beginPath(); ctx.moveTo(sw, 0); ctx.lineTo(sw, h); ctx.stroke();
    const f = [Math.cos(s.x5), -Math.sin(s.x5)], left = [-Math.sin(s.x5), -Math.cos(s.x5)];
    ctx.strokeStyle = body; ctx.lineWidth = 8;
    ctx.beginPath();
    ctx.moveTo(tx + left[0] * d * kt / 2, ty + left[1] * d * kt / 2);
    ctx.lineTo(tx - left[0] * d * kt / 2, ty - left[1] * d * kt / 2);
    ctx.stroke();
    ctx.strokeStyle = "#333"; ctx.lineWidth = 6;
    for (const side of [1, -1]) {
      const wx = tx + side * left[0] * d * kt / 2, wy = ty + side * left[1] * d * kt / 2;
      ctx.beginPath();
      ctx.moveTo(wx - f[0] * r * kt, wy - f[1] * r * kt);
      ctx.lineTo(wx + f[0] * r * kt, wy + f[1] * r * kt);
      ctx.stroke();
    }
    ctx.strokeStyle = body; ctx.lineWidth = 2;
    const ax = tx + f[0] * d * kt * 0.6, ay = ty + f[1] * d * kt * 0.6;
    ctx.beginPath(); ctx.moveTo(tx, ty); ctx.lineTo(ax, ay); ctx.stroke();
    ctx.beginPath();
    ctx.moveTo(ax, ay);
    ctx.lineTo(ax - 7 * f[0] + 4 * left[0], ay - 7 * f[1] + 4 * left[1]);
    ctx.lineTo(ax - 7 * f[0] - 4 * left[0], ay - 7 * f[1] - 4 * left[1]);
    ctx.closePath(); ctx.fillStyle = body; ctx.fill();
    if (fell) {
      ctx.fillStyle = FELL; ctx.font = "bold 13px system-ui, sans-serif";
      const what = run.outcome.startsWith("diverged") ? "diverged" : "fell";
      ctx.fillText(what + " at t = " + fmt(run.fell_at, 3) + " s", 8, 28);
    }
    card.div.dataset.t = s.t.toFixed(6);
    card.div.dataset.pitch = s.x3.toFixed(6);
    card.div.dataset.x1 = s.x1.toFixed(6);
    card.div.dataset.x5 = s.x5.toFixed(6);
    const tq = ["u_l", "u_r"].filter((u) => run.torques[u])
      .map((u) => u + " " + fmt(run.torques[u].mean[i], 2)).join(", ");
    card.readout.textContent = "x1 = " + fmt(s.x1, 4) + " m, x3 = " + fmt(s.x3, 4) +
      " rad, x5 = " + fmt(s.x5, 4) + " rad" + (tq ? "; " + tq + " N·m" : "");
  }

  // ---- plots --------------------------------------------------------------------------
  // A panel: its label, and per run the lines it draws ({t, v, hold}) and bands ({lo, hi}).
  function buildPlots(sc) {
    const box = $("plots");
    box.textContent = "";
    // A command that is not a torque (a voltage, a wheel speed) gets panels of its own, in
    // its unit; a torque command is drawn over the torque it asked for.
    const unit = (sc.runs.find((r) => r.command_unit) || {}).command_unit;
    const defs = [
      ["x1: position [m]", "x1", "y1", null],
      ["x3: pitch [rad]", "x3", "y2", null],
      ["x5: heading [rad]", "x5", "y3", null],
      ["u_l: left wheel torque [N·m]", null, null, ["u_l", unit ? null : "cmd_l"]],
      ["u_r: right wheel torque [N·m]", null, null, ["u_r", unit ? null : "cmd_r"]],
    ];
    if (unit) {
      defs.push(["cmd_l: left command [" + unit + "]", null, "cmd_l", null]);
      defs.push(["cmd_r: right command [" + unit + "]", null, "cmd_r", null]);
    }
    panels = [];
    for (const [label, x, y, u] of defs) {
      if (u && !sc.runs.some((r) => r.torques[u[0]])) continue;
      const canvas = document.createElement("canvas");
      canvas.setAttribute("aria-label", label);
      canvas.addEventListener("click", function (e) {
        const rect = canvas.getBoundingClientRect();
        const [t0, t1] = windowOf(sc);
        const f = (e.clientX - rect.left - LEFT) / (rect.width - LEFT - RIGHT);
        seek(t0 + Math.max(0, Math.min(1, f)) * (t1 - t0));
      });
      box.append(canvas);
      panels.push({ label, x, y, u, canvas });
    }
    const legend = document.createElement("div");
    legend.className = "legend";
    for (const run of sc.runs) {
      const item = document.createElement("span");
      item.append(swatch(run), document.createTextNode(" " + run.label));
      legend.append(item);
    }
    if (sc.runs.some((r) => r.ticks)) {
      const note = document.createElement("span");
      note.textContent = "thin steps: the readings y1..y3 and the commands at the ticks" +
        " (grey marks in the 0.2 s window)";
      legend.append(note);
    }
    box.append(legend);
    cache = null;
  }
  const LEFT = 58, RIGHT = 10, TOP = 18, BOTTOM = 20;
  function windowOf(sc) {
    if (state.win === "all") return [sc.slices[0], sc.t_end];
    const half = Number(state.win) / 2;
    let t0 = state.t - half, t1 = state.t + half;
    if (t0 < sc.slices[0]) { t1 += sc.slices[0] - t0; t0 = sc.slices[0]; }
    if (t1 > sc.t_end) { t0 = Math.max(sc.slices[0], t0 - (t1 - sc.t_end)); t1 = sc.t_end; }
    return [t0, t1 > t0 ? t1 : t0 + 1e-6];
  }
  function nice(lo, hi, n) {
    const span = hi - lo, raw = span / n, p = Math.pow(10, Math.floor(Math.log10(raw)));
    const m = raw / p, step = (m < 1.5 ? 1 : m < 3 ? 2 : m < 7 ? 5 : 10) * p;
    const out = [];
    for (let v = Math.ceil(lo / step) * step; v <= hi + step * 1e-9; v += step) {
      out.push(Math.abs(v) < step * 1e-9 ? 0 : v);
    }
    return { ticks: out, digits: Math.max(0, -Math.floor(Math.log10(step) + 1e-9)) };
  }
  // What a panel draws for a run in [t0, t1]: lines and bands.
  function series(sc, run, p, t0, t1) {
    const lines = [], bands = [];
    if (p.x) lines.push({ t: run.t, v: run.states[p.x], hold: false, main: true });
    if (p.y && run.ticks && run.at_ticks[p.y]) {
      lines.push({ t: run.ticks, v: run.at_ticks[p.y], hold: true, main: false });
    }
    if (p.u && run.torques[p.u[0]]) {
      const q = run.torques[p.u[0]], n = q.mean.length, [s0, w] = sc.slices;
      const ts = new Array(n);
      for (let i = 0; i < n; i++) ts[i] = s0 + (i + 0.5) * w;
      bands.push({ t: ts, lo: q.lo, hi: q.hi });
      lines.push({ t: ts, v: q.mean, hold: false, main: true });
      if (run.ticks && run.at_ticks[p.u[1]]) {
        lines.push({ t: run.ticks, v: run.at_ticks[p.u[1]], hold: true, main: false });
      }
    }
    return { lines, bands };
  }
  function visible(t, t0, t1) {
    return [Math.max(0, below(t, t0) - 1), Math.min(t.length - 1, below(t, t1) + 2)];
  }
  function drawPanel(sc, p, ctx, w, h, t0, t1, last) {
    const runs = sc.runs.map((run) => ({ run, s: series(sc, run, p, t0, t1) }));
    let lo = Infinity, hi = -Infinity;
    for (const { s } of runs) {
      for (const l of s.lines) {
        const [a, b] = visible(l.t, t0, t1);
        for (let i = a; i <= b; i++) { const v = l.v[i]; if (isFinite(v) && v !== null) { lo = Math.min(lo, v); hi = Math.max(hi, v); } }
      }
      for (const bd of s.bands) {
        const [a, b] = visible(bd.t, t0, t1);
        for (let i = a; i <= b; i++) { lo = Math.min(lo, bd.lo[i]); hi = Math.max(hi, bd.hi[i]); }
      }
    }
    if (!isFinite(lo)) { lo = -1; hi = 1; }
    const pad = Math.max((hi - lo) * 0.08, 1e-9 * Math.max(1, Math.abs(hi)), 1e-12);
    lo -= pad; hi += pad;
    const pw = w - LEFT - RIGHT, ph = h - TOP - BOTTOM;
    const X = (t) => LEFT + (t - t0) / (t1 - t0) * pw;
    const Y = (v) => TOP + (hi - v) / (hi - lo) * ph;
    ctx.clearRect(0, 0, w, h);
    ctx.font = "11px system-ui, sans-serif";
    ctx.fillStyle = "#333"; ctx.fillText(p.label, LEFT, 12);
    ctx.strokeStyle = GRID; ctx.lineWidth = 1; ctx.fillStyle = "#555";
    const yt = nice(lo, hi, 4), xt = nice(t0, t1, 8);
    for (const v of yt.ticks) {
      ctx.beginPath(); ctx.moveTo(LEFT, Y(v)); ctx.lineTo(LEFT + pw, Y(v)); ctx.stroke();
      const s = fmt(v, yt.digits);
      ctx.fillText(s, LEFT - 6 - ctx.measureText(s).width, Y(v) + 4);
    }
    for (const v of xt.ticks) {
      ctx.beginPath(); ctx.moveTo(X(v), TOP); ctx.lineTo(X(v), TOP + ph); ctx.stroke();
      const s = fmt(v, xt.digits);
      ctx.fillText(s, X(v) - ctx.measureText(s).width / 2, h - 6);
    }
    if (last) ctx.fillText("t [s]", 8, h - 6);
    ctx.save();
    ctx.beginPath(); ctx.rect(LEFT, TOP, pw, ph); ctx.clip();
    // The controller's ticks, where they can be told apart.
    const sampled = sc.runs.find((r) => r.ticks);
    if (sampled && (t1 - t0) <= 0.5) {
      const [a, b] = visible(sampled.ticks, t0, t1);
      ctx.strokeStyle = TICK; ctx.lineWidth = 1;
      for (let i = a; i <= b; i++) {
        const x = X(sampled.ticks[i]);
        ctx.beginPath(); ctx.moveTo(x, TOP + ph); ctx.lineTo(x, TOP + ph - 6); ctx.stroke();
      }
    }
    for (const { run, s } of runs) {
      for (const bd of s.bands) {
        const [a, b] = visible(bd.t, t0, t1);
        ctx.fillStyle = run.color + "33";
        ctx.beginPath();
        for (let i = a; i <= b; i++) ctx.lineTo(X(bd.t[i]), Y(bd.hi[i]));
        for (let i = b; i >= a; i--) ctx.lineTo(X(bd.t[i]), Y(bd.lo[i]));
        ctx.closePath(); ctx.fill();
      }
      for (const l of s.lines) {
        const [a, b] = visible(l.t, t0, t1);
        ctx.strokeStyle = run.color;
        ctx.globalAlpha = l.main ? 1 : 0.45;
        ctx.lineWidth = l.main ? 1.6 : 1;
        ctx.setLineDash(l.main ? run.dash : []);
        ctx.beginPath();
        let prev = null;
        for (let i = a; i <= b; i++) {
          const v = l.v[i];
          if (v === null || !isFinite(v)) { prev = null; continue; }
          const x = X(l.t[i]), y = Y(v);
          if (prev === null) ctx.moveTo(x, y);
          else if (l.hold) { ctx.lineTo(x, prev); ctx.lineTo(x, y); }
          else ctx.lineTo(x, y);
          prev = y;
        }
        ctx.stroke();
        ctx.globalAlpha = 1;
        ctx.setLineDash([]);
      }
      if (run.fell_at !== null && run.fell_at >= t0 && run.fell_at <= t1) {
        const x = X(run.fell_at);
        ctx.strokeStyle = FELL; ctx.setLineDash([4, 3]); ctx.lineWidth = 1.5;
        ctx.beginPath(); ctx.moveTo(x, TOP); ctx.lineTo(x, TOP + ph); ctx.stroke();
        ctx.setLineDash([]); ctx.fillStyle = FELL;
        ctx.fillText("✕ " + run.label, x + 3, TOP + 10);
      }
    }
    ctx.restore();
    ctx.strokeStyle = AXIS;
    ctx.strokeRect(LEFT, TOP, pw, ph);
    return X;
  }
  function drawPlots(sc) {
    const [t0, t1] = windowOf(sc);
    const still = state.win === "all";
    const key = still ? panels.map((p) => p.canvas.getBoundingClientRect().width).join() : null;
    if (!still || !cache || cache.key !== key) {
      cache = { key, images: [] };
      panels.forEach(function (p, i) {
        const { ctx, w, h } = fit(p.canvas);
        const X = drawPanel(sc, p, ctx, w, h, t0, t1, i === panels.length - 1);
        const img = still ? ctx.getImageData(0, 0, p.canvas.width, p.canvas.height) : null;
        cache.images.push({ img, X, w, h });
      });
    }
    panels.forEach(function (p, i) {
      const c = cache.images[i], ctx = p.canvas.getContext("2d");
      const dpr = window.devicePixelRatio || 1;
      if (c.img) ctx.putImageData(c.img, 0, 0);
      ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
      const x = c.X(state.t);
      ctx.strokeStyle = "#000"; ctx.lineWidth = 1;
      ctx.beginPath(); ctx.moveTo(x, TOP); ctx.lineTo(x, c.h - BOTTOM); ctx.stroke();
    });
    // A moving window is drawn afresh each frame.
    if (!still) cache = null;
  }

  // ---- a sweep ------------------------------------------------------------------------------
  // The share of runs that held per controller over the first key, its interval as a bar.
  function buildSweep(sc) {
    const box = $("sweep");
    box.textContent = "";
    const sw = sc.sweep;
    if (!sw) return;
    sw.panels.forEach(function (panel) {
      const h2 = document.createElement("h2");
      h2.textContent = "Share of runs that held" + (sw.key ? " over " + sw.key : "") +
        (panel.title ? " (" + panel.title + ")" : "") + ", with its " +
        fmt(sw.confidence * 100, 0) + " % Clopper–Pearson interval";
      const canvas = document.createElement("canvas");
      canvas.setAttribute("aria-label", "sweep " + panel.title);
      const readout = document.createElement("div");
      readout.className = "readout";
      readout.textContent = "Click a point for its counts.";
      box.append(h2, canvas, readout);
      const hits = [];
      const draw = function () {
        const { ctx, w, h } = fit(canvas);
        hits.length = 0;
        let x0 = Infinity, x1 = -Infinity;
        for (const c of panel.curves) for (const x of c.x) { x0 = Math.min(x0, x); x1 = Math.max(x1, x); }
        if (!(x1 > x0)) { x0 -= 1; x1 += 1; }
        const pad = (x1 - x0) * 0.05;
        x0 -= pad; x1 += pad;
        const pw = w - LEFT - RIGHT, ph = h - TOP - BOTTOM - 6;
        const X = (x) => LEFT + (x - x0) / (x1 - x0) * pw, Y = (v) => TOP + (1 - v) * ph;
        ctx.clearRect(0, 0, w, h);
        ctx.font = "11px system-ui, sans-serif";
        ctx.strokeStyle = GRID; ctx.fillStyle = "#555"; ctx.lineWidth = 1;
        for (const v of [0, 0.25, 0.5, 0.75, 1]) {
          ctx.beginPath(); ctx.moveTo(LEFT, Y(v)); ctx.lineTo(LEFT + pw, Y(v)); ctx.stroke();
          const s = fmt(v * 100, 0) + " %";
          ctx.fillText(s, LEFT - 6 - ctx.measureText(s).width, Y(v) + 4);
        }
        if (sw.key) {
          const xt = nice(x0, x1, 8);
          for (const v of xt.ticks) {
            const s = fmt(v, xt.digits);
            ctx.fillText(s, X(v) - ctx.measureText(s).width / 2, h - 8);
          }
        }
        ctx.strokeStyle = AXIS; ctx.strokeRect(LEFT, TOP, pw, ph);
        panel.curves.forEach(function (c, k) {
          const dodge = (k - (panel.curves.length - 1) / 2) * (sw.key ? 4 : 24);
          ctx.strokeStyle = c.color; ctx.fillStyle = c.color; ctx.lineWidth = 1.5;
          ctx.setLineDash(c.dash);
          ctx.beginPath();
          c.x.forEach(function (x, i) {
            const share = c.held[i] / c.runs[i];
            if (i === 0) ctx.moveTo(X(x) + dodge, Y(share)); else ctx.lineTo(X(x) + dodge, Y(share));
          });
          ctx.stroke();
          ctx.setLineDash([]);
          c.x.forEach(function (x, i) {
            const px = X(x) + dodge, share = c.held[i] / c.runs[i];
            ctx.beginPath();
            ctx.moveTo(px, Y(c.lo[i])); ctx.lineTo(px, Y(c.hi[i]));
            ctx.moveTo(px - 3, Y(c.lo[i])); ctx.lineTo(px + 3, Y(c.lo[i]));
            ctx.moveTo(px - 3, Y(c.hi[i])); ctx.lineTo(px + 3, Y(c.hi[i]));
            ctx.stroke();
            ctx.beginPath(); ctx.arc(px, Y(share), 3.5, 0, 2 * Math.PI); ctx.fill();
            hits.push({ px, py: Y(share), c, i });
          });
          if (!sw.key) ctx.fillText(c.label, X(0) + dodge - ctx.measureText(c.label).width / 2, h - 8);
        });
      };
      canvas.addEventListener("click", function (e) {
        const r = canvas.getBoundingClientRect(), x = e.clientX - r.left, y = e.clientY - r.top;
        let best = null, d = Infinity;
        for (const p of hits) {
          const q = Math.hypot(p.px - x, p.py - y);
          if (q < d) { d = q; best = p; }
        }
        if (!best) return;
        const { c, i } = best;
        readout.textContent = c.label + (sw.key ? " at " + sw.key + " = " + c.x[i] : "") + ": " +
          c.held[i] + " of " + c.runs[i] + " runs held (" + fmt(100 * c.held[i] / c.runs[i], 1) +
          " %, interval " + fmt(100 * c.lo[i], 1) + "–" + fmt(100 * c.hi[i], 1) + " %)." +
          " A sweep keeps no traces: rerun that point with twip run to watch it.";
      });
      sweeps.push(draw);
    });
    const legend = document.createElement("div");
    legend.className = "legend";
    const seen = new Set();
    for (const panel of sw.panels) {
      for (const c of panel.curves) {
        if (seen.has(c.controller)) continue;
        seen.add(c.controller);
        const item = document.createElement("span");
        item.append(swatch(c), document.createTextNode(" " + c.label));
        legend.append(item);
      }
    }
    box.append(legend);
  }
  // A legend's sample of a line in its colour and dashes.
  function swatch(run, width = 36, lineWidth = 2) {
    const sw = document.createElement("canvas");
    sw.width = width; sw.height = 8; sw.style.width = width + "px"; sw.style.height = "8px";
    const c = sw.getContext("2d");
    c.strokeStyle = run.color; c.lineWidth = lineWidth; c.setLineDash(run.dash);
    c.beginPath(); c.moveTo(0, 4); c.lineTo(width, 4); c.stroke();
    return sw;
  }

  // ---- the loop ---------------------------------------------------------------------------
  function render() {
    const sc = scenario();
    for (const card of cards) drawRobot(sc, card, state.t);
    if (panels.length) drawPlots(sc);
    $("time").textContent = "t = " + state.t.toFixed(3) + " s of " + fmt(sc.t_end, 3);
    $("scrub").value = String(Math.round((state.t - sc.slices[0]) / (sc.t_end - sc.slices[0] || 1) * 10000));
    $("play").textContent = state.playing ? "pause" : "play";
    root.dataset.time = state.t.toFixed(6);
    root.dataset.state = state.playing ? "playing" : "paused";
    root.dataset.ready = "1";
  }
  function seek(t) {
    const sc = scenario();
    state.t = Math.max(sc.slices[0], Math.min(sc.t_end, t));
    render();
  }
  // The clock: the time advances by the wall (or virtual) time since the last step, at the
  // chosen speed. Frames drive it; where the browser draws none for a while (a page in the
  // background, a headless browser's virtual time), a timer steps it every 100 ms.
  let lastFrame = -Infinity;
  function advance() {
    const now = performance.now();
    if (state.playing) {
      if (state.last !== null) state.t += (now - state.last) / 1000 * state.speed;
      const sc = scenario();
      if (state.t >= sc.t_end) { state.t = sc.t_end; state.playing = false; }
      render();
    }
    state.last = now;
  }
  function frame() {
    lastFrame = performance.now();
    advance();
    requestAnimationFrame(frame);
  }
  function watchdog() {
    if (performance.now() - lastFrame > 90) advance();
    setTimeout(watchdog, 100);
  }
  function choose(i) {
    state.sc = i;
    const sc = scenario();
    state.t = Math.max(sc.slices[0], Math.min(state.t, sc.t_end));
    const animated = sc.runs.length > 0;
    for (const id of ["robots", "plots"]) $(id).classList.toggle("hidden", !animated);
    for (const el of $("controls").children) {
      if (el.id !== "scenario-box") el.classList.toggle("hidden", !animated);
    }
    buildRobots(sc);
    if (animated) buildPlots(sc); else { $("plots").textContent = ""; panels = []; }
    sweeps = [];
    buildSweep(sc);
    for (const d of sweeps) d();
    if (!animated) state.playing = false;
    const notes = $("notes");
    notes.textContent = "";
    const lines = [];
    if (animated && !sc.robot_known) {
      lines.push("Drawn with the paper's wheel radius, body and track (Table 1): the folder " +
        "does not say the robot's (twip run --view draws the scenario's own).");
    }
    for (const r of sc.runs) for (const n of r.notes) lines.push(n);
    if (animated) {
      lines.push("States are drawn to within 1e-4 of the trace; torques as their range and " +
        "mean over 1,500 slices of the run.");
    }
    lines.push(DATA.generator + ".");
    for (const l of lines) { const p = document.createElement("p"); p.textContent = l; notes.append(p); }
    render();
  }
  function start() {
    const sel = $("scenario");
    DATA.scenarios.forEach(function (s, i) {
      const o = document.createElement("option");
      o.value = String(i); o.textContent = s.name; sel.append(o);
    });
    $("scenario-box").style.display = DATA.scenarios.length > 1 ? "" : "none";
    sel.addEventListener("change", () => choose(Number(sel.value)));
    $("play").addEventListener("click", function () {
      const sc = scenario();
      if (!state.playing && state.t >= sc.t_end) state.t = sc.slices[0];
      state.playing = !state.playing;
      render();
    });
    $("speed").addEventListener("change", () => { state.speed = Number($("speed").value); });
    $("window").addEventListener("change", () => { state.win = $("window").value; cache = null; render(); });
    $("scrub").addEventListener("input", function () {
      const sc = scenario();
      seek(sc.slices[0] + Number($("scrub").value) / 10000 * (sc.t_end - sc.slices[0]));
    });
    window.addEventListener("keydown", function (e) {
      if (e.code === "Space" && e.target === document.body) { e.preventDefault(); $("play").click(); }
    });
    window.addEventListener("resize", () => { cache = null; render(); for (const d of sweeps) d(); });
    // The address may ask for a moment: #t=2.5&pause&speed=2&window=2&scenario=NAME.
    const q = new URLSearchParams(location.hash.slice(1));
    let first = 0;
    if (q.has("scenario")) first = Math.max(0, DATA.scenarios.findIndex((s) => s.name === q.get("scenario")));
    if (q.has("speed")) { state.speed = Number(q.get("speed")) || 1; $("speed").value = String(state.speed); }
    if (q.has("window")) { state.win = q.get("window"); $("window").value = state.win; }
    if (q.has("pause")) state.playing = false;
    state.t = q.has("t") ? Number(q.get("t")) || 0 : DATA.scenarios[first].slices[0];
    sel.value = String(first);
    choose(first);
    requestAnimationFrame(frame);
    setTimeout(watchdog, 100);
  }
  start();
})();
