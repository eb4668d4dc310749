"""An interactive viewer of a result: one self-contained HTML file.

``dmapf-render INSTANCE... RESULT --html out.html`` writes a page with
inline CSS and JavaScript and the plans embedded as JSON; it needs no
server, no network and no matplotlib.  It draws on a ``<canvas>`` (the
map once, into an offscreen canvas; the agents per frame), so it stays
responsive on a 161x63 warehouse map with hundreds of agents.

The page has play/pause, step back/forward, a time slider, a speed
selector, and under the slider a timeline of the events (joins, leaves,
blocks, retargets, delays, the event results of the run, unplaced agents;
click one to jump there).  New agents have a yellow ring, changed
(replanned) agents a magenta ring; hovering an agent shows its path, a
click pins it.  A path is drawn in two styles: the *frozen prefix* (grey,
dashed) is the part before the event that replanned the agent, kept as it
was executed; the part from there on is solid in the agent's colour.  The
legend and the details sit beside the map (below it on narrow windows),
never on it.

What the frozen prefix is: for an agent with an existing plan
(``path/3``) that changed, the plan up to the last event time before the
first step where the new plan departs from the old one; for a changed
agent without ``path/3``, up to the last event time (after it joined) at
which the run changed plans (the result does not say which event changed
which agent); otherwise there is none.  A *delay* is a changed agent with
``path/3`` whose route (its vertices without repeats) stayed the same.

Embedded data (see :func:`viewer_data`): the map as run lengths of
blocked/free cells (row-major), and per agent its cells per time as
run-length pairs ``cell, count`` of cell indices ``y * width + x``
(``-1`` = not on the map), so long waits cost two numbers.

For tests and measurements the page exposes ``window.dmapfViewer``
(``positions()``, ``setTime(t)``, ``step(d)``, ``time()``) and mirrors the
drawn positions as JSON in ``<pre id="dmapf-state">`` whenever it is not
playing.  The URL fragment ``#t=5`` opens at time 5, ``&step=N`` then
presses the step button N times (negative: back), ``&paths=changed`` (or
``new``, ``all``) shows those paths, ``&pin=ID`` pins an agent, and ``#bench=N``
times N steps and reports ``loadMs``/``stepMs`` in the state.
"""
from __future__ import annotations

import json
import os
from typing import Dict, Iterable, List, Optional, Sequence, Set, Tuple

from clingo.symbol import Symbol

from dmapf import render, visualizer
from dmapf.instance import Instance
from dmapf.result import Result

Cell = Tuple[int, int]


# -- data -----------------------------------------------------------------------

def write_html(inst: Instance, res: Result, path: str, title: str = "") -> None:
    """Write the viewer page of a result to ``path``."""
    text = page(inst, res, title)
    with open(path, "w", encoding="utf-8") as out:
        out.write(text)


def page(inst: Instance, res: Result, title: str = "") -> str:
    """The viewer page as text."""
    data = json.dumps(viewer_data(inst, res, title), separators=(",", ":"))
    # inside <script>, "</" and "<!--" must not appear; escape HTML specials
    data = data.replace("<", "\\u003c").replace(">", "\\u003e").replace("&", "\\u0026")
    name = title or "dmapf result"
    return TEMPLATE.replace("{{TITLE}}", _html_escape(name)).replace("{{DATA}}", data)


def viewer_data(inst: Instance, res: Result, title: str = "") -> Dict:
    """Everything the page draws, as JSON-ready data."""
    lay = render.layout(inst)
    render._check_cells(res, lay)
    agents = visualizer.agent_order(inst, res)
    colors = render.agent_colors(agents)
    new = render.new_agents(inst)
    horizon = max(render._horizon(res), max(inst.joins.values(), default=0))
    vanish = res.meta.get("option(on_goal)") == "vanish"
    times = event_times(inst, res)
    out_agents = []
    for a in agents:
        track = render.positions(inst, res, lay, a, horizon)
        if vanish and res.plans.get(a):
            last = max(res.plans[a])
            track = [p if t <= last else None for t, p in enumerate(track)]
        start = inst.start.get(a)
        goal = visualizer.final_goal(inst, a, res.plans.get(a, {}))
        out_agents.append({
            "id": str(a), "c": colors[a],
            "k": "new" if a in new else "changed" if a in res.changed else "",
            "x": 1 if a in res.changed else 0,
            "f": frozen_until(inst, res, a, times),
            "s": _index(lay, lay.pos.get(start)) if start is not None else -1,
            "g": _index(lay, lay.pos.get(goal)) if goal is not None else -1,
            "p": run_lengths([_index(lay, p) for p in track]),
        })
    return {
        "title": title, "summary": render._title(inst, res, new), "status": res.status,
        "w": lay.width, "h": lay.height, "free": free_runs(lay), "T": horizon,
        "agents": out_agents,
        "blocks": [[_index(lay, lay.pos[v]), t] for v, t in inst.blocks if v in lay.pos],
        "events": timeline(inst, res, lay),
    }


def _index(lay: render.Layout, cell: Optional[Cell]) -> int:
    """The cell index ``y * width + x`` (``-1`` for none)."""
    return -1 if cell is None else cell[1] * lay.width + cell[0]


def run_lengths(values: Sequence[int]) -> List[int]:
    """``[v0, n0, v1, n1, ...]``: each value with the number of times it repeats."""
    out: List[int] = []
    for v in values:
        if out and out[-2] == v:
            out[-1] += 1
        else:
            out += [v, 1]
    return out


def free_runs(lay: render.Layout) -> List[int]:
    """Alternating run lengths of blocked and free cells, row-major, blocked first."""
    free = lay.free()
    runs = [0]
    state = False  # the current run is of blocked cells
    for y in range(lay.height):
        for x in range(lay.width):
            here = (x, y) in free
            if here != state:
                runs.append(0)
                state = here
            runs[-1] += 1
    return runs


def _html_escape(text: str) -> str:
    """``text`` safe inside HTML text and attributes."""
    return text.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;").replace('"', "&quot;")


# -- events and the frozen prefix ---------------------------------------------------

def event_times(inst: Instance, res: Result) -> List[int]:
    """Every time at which plans may have been changed, ascending."""
    times: Set[int] = {t for t in inst.joins.values()}
    times |= set(inst.leaves.values()) | {t for _v, t in inst.blocks} | {t for _a, _v, t in inst.retargets}
    times |= {t for t, _s, _c, _ms in res.events}
    if inst.paths and any(a not in inst.paths and a not in inst.joins for a in inst.agents):
        times.add(0)
    return sorted(times)


def departure(path: Dict[int, Symbol], plan: Dict[int, Symbol]) -> Optional[int]:
    """The first time the plan is not where the path (waiting at its end) is."""
    if not path:
        return None
    last = path[max(path)]
    for t in sorted(plan):
        if plan[t] != path.get(t, last if t > max(path) else None):
            return t
    return None


def frozen_until(inst: Instance, res: Result, agent: Symbol, times: Sequence[int]) -> int:
    """The last time of the agent's frozen prefix, ``-1`` if it has none (module docstring)."""
    plan = res.plans.get(agent)
    if not plan or agent not in res.changed:
        return -1
    join = inst.joins.get(agent, min(plan))
    if agent in inst.paths:
        d = departure(inst.paths[agent], plan)
        if d is None:
            return -1
        before = [t for t in times if join <= t < d]
        return before[-1] if before else max(join, d - 1)
    changing = [t for t, _s, changed, _ms in res.events if changed > 0 and t > join]
    return max(changing) if changing else -1


def route(plan: Dict[int, Symbol], since: int) -> List[Symbol]:
    """The vertices of a plan from ``since`` on, without repeats."""
    out: List[Symbol] = []
    for t in sorted(plan):
        if t >= since and (not out or out[-1] != plan[t]):
            out.append(plan[t])
    return out


def timeline(inst: Instance, res: Result, lay: render.Layout) -> List[Dict]:
    """The events under the slider: ``{t, kind, text, agents?, cell?}``, by time."""
    agents = visualizer.agent_order(inst, res)
    order = {a: i for i, a in enumerate(agents)}
    out: List[Dict] = []
    for a in sorted(render.new_agents(inst), key=lambda a: order.get(a, 0)):
        t = inst.joins.get(a, 0)
        out.append({"t": t, "kind": "join", "text": f"agent {a} joins at {inst.start.get(a)}", "agents": [order[a]]})
    for a, t in inst.leaves.items():
        out.append({"t": t, "kind": "leave", "text": f"agent {a} leaves", "agents": [order[a]]})
    for v, t in inst.blocks:
        out.append({"t": t, "kind": "block", "text": f"{v} blocked (unusable from t={t + 1})",
                    "cell": _index(lay, lay.pos.get(v))})
    for a, v, t in inst.retargets:
        out.append({"t": t, "kind": "retarget", "text": f"agent {a}: new goal {v}", "agents": [order[a]]})
    out.extend(_delays(inst, res, order))
    for a in res.unplaced:
        out.append({"t": inst.joins.get(a, 0), "kind": "unplaced", "text": f"agent {a} could not be placed",
                    "agents": [order[a]] if a in order else []})
    for t, status, changed, ms in res.events:
        out.append({"t": t, "kind": "result", "text": f"event t={t}: {status}, {changed} changed ({ms} ms)"})
    kinds = ["join", "leave", "block", "retarget", "delay", "unplaced", "result"]
    out.sort(key=lambda e: (e["t"], kinds.index(e["kind"])))
    return out


def _delays(inst: Instance, res: Result, order: Dict[Symbol, int]) -> Iterable[Dict]:
    """Changed agents with ``path/3`` that keep their route: only their timing changed."""
    times = event_times(inst, res)
    for a in sorted(res.changed, key=lambda a: order.get(a, 0)):
        path, plan = inst.paths.get(a), res.plans.get(a)
        if not path or not plan or a not in order:
            continue
        t = frozen_until(inst, res, a, times)
        if t >= 0 and route(path, t) == route(plan, t):
            yield {"t": t, "kind": "delay", "text": f"agent {a} delayed (same route)", "agents": [order[a]]}


def file_size(path: str) -> int:
    """The size of a written page in bytes (for reports)."""
    return os.path.getsize(path)


# -- the page ----------------------------------------------------------------------

TEMPLATE = r"""<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<title>{{TITLE}} - dmapf viewer</title>
<style>
  :root { --fg: #222; --muted: #666; --line: #ccc; --bg: #fafaf7; }
  * { box-sizing: border-box; }
  body { margin: 0; font: 13px/1.4 system-ui, -apple-system, "Segoe UI", sans-serif; color: var(--fg); background: var(--bg); }
  header { padding: 6px 12px; border-bottom: 1px solid var(--line); display: flex; gap: 16px; align-items: baseline; flex-wrap: wrap; }
  header h1 { font-size: 15px; margin: 0; }
  header .summary { color: var(--muted); }
  main { display: flex; flex-wrap: wrap; gap: 12px; padding: 10px 12px; align-items: flex-start; }
  #stage { flex: 1 1 480px; min-width: 280px; }
  #mapbox { position: relative; }
  #map { display: block; background: #3b3b3b; cursor: crosshair; max-width: 100%; }
  #controls { display: flex; gap: 6px; align-items: center; margin-top: 8px; flex-wrap: wrap; }
  #controls button { font: inherit; min-width: 34px; padding: 3px 8px; border: 1px solid #999; background: #fff; border-radius: 4px; cursor: pointer; }
  #controls button:hover { background: #eef; }
  #slider { flex: 1 1 200px; }
  #clock { font-variant-numeric: tabular-nums; min-width: 92px; font-weight: 600; }
  #timeline { display: block; width: 100%; height: 64px; margin-top: 4px; background: #fff; border: 1px solid var(--line); cursor: pointer; }
  #side { flex: 0 1 270px; min-width: 230px; }
  #side section { background: #fff; border: 1px solid var(--line); border-radius: 6px; padding: 8px 10px; margin-bottom: 10px; }
  #side h2 { font-size: 13px; margin: 0 0 6px; }
  .row { display: flex; align-items: center; gap: 8px; margin: 3px 0; }
  .sw { width: 26px; height: 14px; flex: none; }
  #details { min-height: 3.5em; white-space: pre-line; }
  #changed-list span { display: inline-block; margin: 1px 3px 1px 0; padding: 0 5px; border-radius: 8px; border: 2px solid #e000e0; cursor: pointer; }
  #tip { position: fixed; pointer-events: none; background: rgba(20,20,20,.9); color: #fff; padding: 4px 7px; border-radius: 4px; font-size: 12px; display: none; white-space: pre-line; z-index: 10; max-width: 360px; }
  label { user-select: none; }
  select { font: inherit; }
</style>
</head>
<body>
<header><h1 id="title"></h1><span class="summary" id="summary"></span></header>
<main>
  <div id="stage">
    <div id="mapbox"><canvas id="map" width="10" height="10" aria-label="map with agents"></canvas></div>
    <div id="controls">
      <button id="first" title="first step (Home)">|&#x25C0;</button>
      <button id="prev" title="step back (&#8592;)">&#x25C0; step</button>
      <button id="play" title="play / pause (space)">&#x25B6; play</button>
      <button id="next" title="step forward (&#8594;)">step &#x25B6;</button>
      <button id="last" title="last step (End)">&#x25B6;|</button>
      <span id="clock">t = 0</span>
      <input id="slider" type="range" min="0" max="0" step="1" value="0" aria-label="time">
      <label>speed <select id="speed">
        <option value="0.5">0.5</option><option value="1">1</option><option value="2" selected>2</option>
        <option value="4">4</option><option value="8">8</option><option value="16">16</option>
      </select> steps/s</label>
    </div>
    <canvas id="timeline" height="64" aria-label="timeline of events"></canvas>
  </div>
  <aside id="side">
    <section><h2>Agent</h2><div id="details">Hover over an agent to see its path; click to pin it.</div></section>
    <section><h2>Show</h2>
      <div class="row"><label>paths <select id="paths">
        <option value="hover">hovered / pinned</option><option value="changed">changed agents</option>
        <option value="new">new and changed agents</option><option value="all">all agents</option>
      </select></label></div>
      <div class="row"><label><input type="checkbox" id="dim"> dim unchanged agents</label></div>
      <div class="row"><label><input type="checkbox" id="goals"> goals</label></div>
    </section>
    <section id="legend"><h2>Legend</h2></section>
    <section><h2>Changed agents</h2><div id="changed-list"></div></section>
  </aside>
</main>
<div id="tip"></div>
<pre id="dmapf-state" hidden></pre>
<script type="application/json" id="dmapf-data">{{DATA}}</script>
<script>
"use strict";
(function () {
  const T0 = performance.now();
  const D = JSON.parse(document.getElementById("dmapf-data").textContent);
  const W = D.w, H = D.h, T = D.T;
  const RING_NEW = "#ffd000", RING_CHANGED = "#e000e0", BLOCK = "#d62728";
  const FREE = "#f3f3f0", OBSTACLE = "#3b3b3b", FROZEN = "#777";
  const KINDS = {join: ["#2ca02c", "join"], leave: ["#7f7f7f", "leave"], block: [BLOCK, "block"],
                 retarget: ["#1f77b4", "retarget"], delay: ["#ff7f0e", "delay"],
                 unplaced: ["#000", "unplaced"], result: [RING_CHANGED, "event result"]};
  const $ = (id) => document.getElementById(id);

  // -- decode -------------------------------------------------------------------
  const free = new Uint8Array(W * H);
  (function () { let i = 0, f = 0; for (const n of D.free) { free.fill(f, i, i + n); i += n; f = 1 - f; } })();
  const agents = D.agents.map(function (a, index) {
    const pos = new Int32Array(T + 1).fill(-1);
    let t = 0;
    for (let i = 0; i < a.p.length; i += 2) { pos.fill(a.p[i], t, Math.min(T + 1, t + a.p[i + 1])); t += a.p[i + 1]; }
    const angle = index * 2.399963;  // golden angle: neighbouring agents' paths apart
    return {index: index, id: a.id, color: a.c, kind: a.k, changed: a.x === 1, frozen: a.f, start: a.s, goal: a.g,
            pos: pos, dx: 0.12 * Math.cos(angle), dy: 0.12 * Math.sin(angle)};
  });

  // -- state --------------------------------------------------------------------
  let time = 0, playing = false, speed = 2, lastTick = 0, hover = -1, pinned = -1, cell = 10, drawn = {};
  let bench = null, paths = [];
  const mapCanvas = $("map"), ctx = mapCanvas.getContext("2d");
  const base = document.createElement("canvas");

  function layout() {
    const side = window.innerWidth > 760 ? 300 : 0;
    const availW = Math.max(200, window.innerWidth - side - 48);
    const availH = Math.max(160, window.innerHeight - 200);
    cell = Math.max(2, Math.min(56, Math.floor(Math.min(availW / W, availH / H))));
    const dpr = window.devicePixelRatio || 1;
    for (const c of [mapCanvas, base]) { c.width = W * cell * dpr; c.height = H * cell * dpr; }
    mapCanvas.style.width = (W * cell) + "px"; mapCanvas.style.height = (H * cell) + "px";
    const b = base.getContext("2d");
    b.setTransform(dpr, 0, 0, dpr, 0, 0);
    b.fillStyle = OBSTACLE; b.fillRect(0, 0, W * cell, H * cell);
    b.fillStyle = FREE;
    const gap = cell >= 8 ? 1 : 0;
    for (let y = 0; y < H; y++) for (let x = 0; x < W; x++)
      if (free[y * W + x]) b.fillRect(x * cell, y * cell, cell - gap, cell - gap);
    ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
    paths = [];
    const tl = $("timeline");
    tl.width = tl.clientWidth * dpr; tl.height = 64 * dpr;
    tl.getContext("2d").setTransform(dpr, 0, 0, dpr, 0, 0);
  }

  // position of agent a at (fractional) time tf, in cell units, or null
  function where(a, tf) {
    const t = Math.max(0, Math.min(T, Math.floor(tf))), f = tf - t;
    const here = a.pos[t];
    if (here < 0) return null;
    let there = t < T ? a.pos[t + 1] : here;
    if (there < 0) there = here;
    const x0 = here % W, y0 = (here - x0) / W, x1 = there % W, y1 = (there - x1) / W;
    return [x0 + (x1 - x0) * f, y0 + (y1 - y0) * f];
  }

  function center(c, a) { const x = c % W, dx = a ? a.dx : 0, dy = a ? a.dy : 0;
    return [(x + 0.5 + dx) * cell, ((c - x) / W + 0.5 + dy) * cell]; }

  // each agent's path as two Path2D objects (frozen prefix, the rest), built once per layout
  function pathOf(a) {
    if (paths[a.index]) return paths[a.index];
    const pts = [];  // [x, y, t] where the agent enters a new cell
    for (let t = 0, prev = -1; t <= T; t++) {
      const c = a.pos[t];
      if (c >= 0 && c !== prev) { const [x, y] = center(c, a); pts.push([x, y, t]); }
      if (c >= 0) prev = c;
    }
    const frozen = new Path2D(), rest = new Path2D();
    const cut = pts.filter((p) => p[2] <= a.frozen).length;  // pts[cut - 1]: where it stood at the freeze
    pts.slice(0, cut).forEach((p, i) => (i ? frozen.lineTo(p[0], p[1]) : frozen.moveTo(p[0], p[1])));
    pts.slice(Math.max(0, cut - 1)).forEach((p, i) => (i ? rest.lineTo(p[0], p[1]) : rest.moveTo(p[0], p[1])));
    return (paths[a.index] = {frozen: frozen, rest: rest});
  }

  function drawPath(a, bold) {
    const lw = Math.max(1.5, cell * (bold ? 0.22 : 0.14)), p = pathOf(a);
    ctx.lineJoin = "round"; ctx.lineCap = "round"; ctx.lineWidth = lw;
    if (a.frozen >= 0) { ctx.strokeStyle = FROZEN; ctx.setLineDash([lw * 1.6, lw * 1.4]); ctx.stroke(p.frozen); ctx.setLineDash([]); }
    ctx.strokeStyle = a.color; ctx.stroke(p.rest);
    if (a.start >= 0) { const [x, y] = center(a.start, a); const s = cell * 0.32;
      ctx.strokeStyle = a.color; ctx.lineWidth = Math.max(1, cell * 0.1); ctx.strokeRect(x - s, y - s, 2 * s, 2 * s); }
    if (a.goal >= 0) drawGoal(a, 1);
  }

  function drawGoal(a, alpha) {
    const [x, y] = center(a.goal), s = cell * 0.36;
    ctx.globalAlpha = alpha; ctx.fillStyle = a.color; ctx.strokeStyle = "#000"; ctx.lineWidth = 0.8;
    ctx.beginPath(); ctx.moveTo(x, y - s); ctx.lineTo(x + s, y); ctx.lineTo(x, y + s); ctx.lineTo(x - s, y); ctx.closePath();
    ctx.fill(); if (cell >= 6) ctx.stroke(); ctx.globalAlpha = 1;
  }

  function draw() {
    const dpr = window.devicePixelRatio || 1;
    ctx.setTransform(1, 0, 0, 1, 0, 0); ctx.drawImage(base, 0, 0); ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
    const t = Math.floor(time);
    ctx.strokeStyle = BLOCK; ctx.lineWidth = Math.max(1.5, cell * 0.14);
    for (const [c, bt] of D.blocks) if (t >= bt) { const [x, y] = center(c), s = cell * 0.38;
      ctx.beginPath(); ctx.moveTo(x - s, y - s); ctx.lineTo(x + s, y + s); ctx.moveTo(x + s, y - s); ctx.lineTo(x - s, y + s); ctx.stroke(); }
    if ($("goals").checked) for (const a of agents) if (a.goal >= 0) drawGoal(a, 0.45);
    const mode = $("paths").value;
    for (const a of agents)
      if (mode === "all" || (mode === "changed" && a.changed) || (mode === "new" && (a.changed || a.kind))) drawPath(a, false);
    for (const i of [pinned, hover]) if (i >= 0) drawPath(agents[i], true);
    drawAgents();
    $("clock").textContent = "t = " + (Number.isInteger(time) ? time : time.toFixed(1)) + " / " + T;
    $("slider").value = String(Math.round(time));
    drawTimeline();
    if (!playing) publish();
  }

  function drawAgents() {
    const dim = $("dim").checked, r = cell * 0.36, label = cell >= 16;
    drawn = {};
    for (const a of agents) {
      const p = where(a, time);
      drawn[a.id] = p;
      if (!p) continue;
      const x = (p[0] + 0.5) * cell, y = (p[1] + 0.5) * cell;
      ctx.globalAlpha = dim && !a.kind && !a.changed ? 0.25 : 1;
      if (a.kind) { ctx.beginPath(); ctx.arc(x, y, cell * 0.5, 0, 2 * Math.PI);
        ctx.fillStyle = a.kind === "new" ? RING_NEW : RING_CHANGED; ctx.fill(); }
      ctx.beginPath(); ctx.arc(x, y, a.kind ? r * 0.85 : r, 0, 2 * Math.PI);
      ctx.fillStyle = a.color; ctx.fill();
      if (cell >= 5) { ctx.lineWidth = (a.index === hover || a.index === pinned) ? 2.5 : 0.8; ctx.strokeStyle = "#000"; ctx.stroke(); }
      if (label) { ctx.fillStyle = "#fff"; ctx.strokeStyle = "#000"; ctx.lineWidth = 2; ctx.font = "bold " + Math.round(cell * 0.38) + "px sans-serif";
        ctx.textAlign = "center"; ctx.textBaseline = "middle"; ctx.strokeText(a.id, x, y); ctx.fillText(a.id, x, y); }
    }
    ctx.globalAlpha = 1;
  }

  // -- timeline -----------------------------------------------------------------
  const rows = Object.keys(KINDS).filter((k) => D.events.some((e) => e.kind === k));
  function tx(t, width) { return 8 + (width - 16) * (T ? t / T : 0); }
  function drawTimeline() {
    const c = $("timeline"), g = c.getContext("2d"), w = c.clientWidth, h = 64;
    g.clearRect(0, 0, w, h);
    g.strokeStyle = "#ddd"; g.lineWidth = 1; g.fillStyle = "#888"; g.font = "10px sans-serif"; g.textAlign = "center";
    const every = Math.max(1, Math.ceil(T / Math.max(1, Math.floor(w / 40))));
    for (let t = 0; t <= T; t++) { const x = tx(t, w); g.beginPath(); g.moveTo(x, h - 14); g.lineTo(x, h - 10); g.stroke();
      if (t % every === 0) g.fillText(String(t), x, h - 1); }
    const rh = (h - 18) / Math.max(1, rows.length);
    for (const e of D.events) {
      const r = rows.indexOf(e.kind), x = tx(e.t, w), y = 3 + r * rh;
      g.fillStyle = KINDS[e.kind][0]; g.fillRect(x - 3, y, 6, Math.max(3, rh - 2));
    }
    const x = tx(time, w);
    g.strokeStyle = "#000"; g.lineWidth = 2; g.beginPath(); g.moveTo(x, 0); g.lineTo(x, h); g.stroke();
  }
  function eventsAt(t) { return D.events.filter((e) => e.t === t); }

  // -- interaction ----------------------------------------------------------------
  function setTime(t) { time = Math.max(0, Math.min(T, t)); draw(); }
  function step(d) { pause(); setTime(Math.round(time) + d); }
  function play() { if (time >= T) time = 0; playing = true; $("play").innerHTML = "&#x275A;&#x275A; pause"; lastTick = performance.now(); requestAnimationFrame(tick); }
  function pause() { if (!playing) return; playing = false; $("play").innerHTML = "&#x25B6; play"; time = Math.round(time); draw(); }
  function tick(now) {
    if (!playing) return;
    time = Math.min(T, time + (now - lastTick) / 1000 * speed); lastTick = now;
    draw();
    if (time >= T) pause(); else requestAnimationFrame(tick);
  }
  function publish() {
    $("dmapf-state").textContent = JSON.stringify({t: time, positions: drawn, bench: bench});
  }
  function agentAt(px, py) {
    let best = -1, dist = 0.6;
    for (const a of agents) { const p = drawn[a.id]; if (!p) continue;
      const d = Math.hypot(p[0] + 0.5 - px / cell, p[1] + 0.5 - py / cell);
      if (d < dist) { dist = d; best = a.index; } }
    return best;
  }
  function describe(i) {
    if (i < 0) return "Hover over an agent to see its path; click to pin it.";
    const a = agents[i], cellName = (c) => c < 0 ? "-" : "(" + (c % W) + "," + Math.floor(c / W) + ")";
    let s = "agent " + a.id + (a.kind === "new" ? " (new)" : a.kind === "changed" ? " (changed)" : "");
    s += "\nstart " + cellName(a.start) + " \u2192 goal " + cellName(a.goal);
    s += "\nnow " + (drawn[a.id] ? cellName(a.pos[Math.floor(time)]) : "not on the map");
    if (a.frozen >= 0) s += "\nfrozen prefix up to t=" + a.frozen + ", replanned from there";
    return s;
  }
  function showTip(ev, text) { const tip = $("tip"); if (!text) { tip.style.display = "none"; return; }
    tip.textContent = text; tip.style.display = "block"; tip.style.left = (ev.clientX + 14) + "px"; tip.style.top = (ev.clientY + 14) + "px"; }

  $("first").onclick = () => step(-T - 1);
  $("prev").onclick = () => step(-1);
  $("next").onclick = () => step(1);
  $("last").onclick = () => step(T + 1);
  $("play").onclick = () => (playing ? pause() : play());
  $("slider").oninput = (e) => { pause(); setTime(Number(e.target.value)); };
  $("speed").onchange = (e) => { speed = Number(e.target.value); };
  for (const id of ["paths", "dim", "goals"]) $(id).onchange = draw;
  mapCanvas.onmousemove = (e) => { const r = mapCanvas.getBoundingClientRect(); const i = agentAt(e.clientX - r.left, e.clientY - r.top);
    if (i !== hover) { hover = i; draw(); $("details").textContent = describe(i >= 0 ? i : pinned); }
    showTip(e, i >= 0 ? describe(i) : ""); };
  mapCanvas.onmouseleave = () => { hover = -1; showTip(null, ""); draw(); };
  mapCanvas.onclick = () => { pinned = hover === pinned ? -1 : hover; $("details").textContent = describe(pinned); draw(); };
  const tl = $("timeline");
  function tlTime(e) { const r = tl.getBoundingClientRect(); return Math.round((e.clientX - r.left - 8) / Math.max(1, r.width - 16) * T); }
  tl.onmousemove = (e) => { const t = Math.max(0, Math.min(T, tlTime(e))); const es = eventsAt(t);
    showTip(e, "t = " + t + (es.length ? "\n" + es.map((x) => x.text).join("\n") : "")); };
  tl.onmouseleave = () => showTip(null, "");
  tl.onclick = (e) => { pause(); setTime(tlTime(e)); };
  document.addEventListener("keydown", (e) => {
    if (e.target.tagName === "SELECT" || e.target.tagName === "INPUT" && e.target.type !== "range") return;
    if (e.key === " ") { e.preventDefault(); playing ? pause() : play(); }
    else if (e.key === "ArrowRight") { e.preventDefault(); step(1); }
    else if (e.key === "ArrowLeft") { e.preventDefault(); step(-1); }
    else if (e.key === "Home") step(-T - 1); else if (e.key === "End") step(T + 1);
  });
  window.addEventListener("resize", () => { layout(); draw(); });

  // -- legend and lists -----------------------------------------------------------
  function swatch(paint) { const c = document.createElement("canvas"); c.width = 26; c.height = 14; c.className = "sw"; paint(c.getContext("2d")); return c; }
  function legendRow(paint, text) { const d = document.createElement("div"); d.className = "row"; d.appendChild(swatch(paint));
    d.appendChild(document.createTextNode(text)); $("legend").appendChild(d); }
  function disc(g, ring) { if (ring) { g.fillStyle = ring; g.beginPath(); g.arc(13, 7, 7, 0, 7); g.fill(); }
    g.fillStyle = "#4a7fd0"; g.beginPath(); g.arc(13, 7, ring ? 4.5 : 5.5, 0, 7); g.fill(); g.strokeStyle = "#000"; g.lineWidth = 0.8; g.stroke(); }
  function line(g, color, dash) { g.strokeStyle = color; g.lineWidth = 3; g.setLineDash(dash); g.beginPath(); g.moveTo(1, 7); g.lineTo(25, 7); g.stroke(); }
  legendRow((g) => disc(g, RING_NEW), "new agent (joins)");
  legendRow((g) => disc(g, RING_CHANGED), "changed agent (replanned)");
  legendRow((g) => disc(g, null), "other agent");
  legendRow((g) => line(g, FROZEN, [5, 4]), "frozen prefix (executed, kept)");
  legendRow((g) => line(g, "#4a7fd0", []), "planned / replanned part");
  legendRow((g) => { g.strokeStyle = "#4a7fd0"; g.lineWidth = 2; g.strokeRect(8, 2, 10, 10); }, "start");
  legendRow((g) => { g.fillStyle = "#4a7fd0"; g.beginPath(); g.moveTo(13, 1); g.lineTo(19, 7); g.lineTo(13, 13); g.lineTo(7, 7); g.fill(); }, "goal");
  legendRow((g) => { g.strokeStyle = BLOCK; g.lineWidth = 2.5; g.beginPath(); g.moveTo(8, 2); g.lineTo(18, 12); g.moveTo(18, 2); g.lineTo(8, 12); g.stroke(); }, "blocked cell (from its event on)");
  for (const k of rows) legendRow((g) => { g.fillStyle = KINDS[k][0]; g.fillRect(10, 1, 6, 12); }, "timeline: " + KINDS[k][1]);
  for (const a of agents) if (a.changed) { const s = document.createElement("span"); s.textContent = a.id;
    s.style.background = a.color; s.style.color = "#fff"; s.onclick = () => { pinned = a.index; $("details").textContent = describe(pinned); draw(); };
    $("changed-list").appendChild(s); }
  if (!$("changed-list").childNodes.length) $("changed-list").textContent = "none";
  $("title").textContent = D.title || "dmapf result";
  $("summary").textContent = D.summary;
  $("goals").checked = agents.length <= 60;
  $("slider").max = String(T);

  // -- start: URL fragment #t=5&step=2, #bench=N ------------------------------------
  layout();
  const args = new URLSearchParams(location.hash.slice(1));
  if (args.get("paths")) $("paths").value = args.get("paths");
  const pin = agents.find((a) => a.id === args.get("pin"));
  if (pin) pinned = pin.index;
  setTime(Number(args.get("t") || 0));
  if (pinned >= 0) $("details").textContent = describe(pinned);
  const loadMs = performance.now();  // since navigation start: parsing, decoding, first frame
  const n = Number(args.get("step") || 0);
  for (let i = 0; i < Math.abs(n); i++) $(n > 0 ? "next" : "prev").click();
  if (args.get("bench")) {
    const steps = Number(args.get("bench")), t1 = performance.now();
    for (let i = 0; i < steps; i++) setTime((Math.round(time) + 1) % (T + 1));
    bench = {loadMs: loadMs, scriptMs: loadMs - T0, stepMs: (performance.now() - t1) / steps, steps: steps,
             agents: agents.length};
    publish();
  }
  window.dmapfViewer = {positions: () => Object.assign({}, drawn), setTime: setTime, step: step,
                        time: () => time, play: play, pause: pause, data: D};
})();
</script>
</body>
</html>
"""
