"""Pictures of a result: a static PNG, an animation, a mapf-visualizer export.

Drawn with matplotlib (Agg backend, no display needed), the library the
benchmark plots use too; it is imported only when a PNG or GIF is drawn,
so the SVG, the mapf-visualizer export and the interactive HTML viewer
(:mod:`dmapf.viewer`, ``--html``) work without it.  The animated GIF is
drawn from frames blitted onto a map drawn once (``PillowWriter`` redraws
the whole figure per frame, which took most of a minute for 40 agents on
20x20) and written frame by frame: only the previous frame is kept, so the
memory stays bounded whatever the number of frames (pillow's own
``save_all`` keeps every frame).  The animated SVG is written by hand with
SMIL ``<animate>`` elements.

What the pictures show:

* the map: obstacles dark, free cells light (for graph instances without
  ``grid/2``: cells that are not vertices dark);
* each agent in its own colour: its path as a polyline from its start
  (circle) to its goal (star), slightly offset per agent so that shared
  corridors stay readable; in the animation a disc per agent per step;
* **new** agents -- agents with ``join/2``, and, when the instance has
  existing plans (``path/3``), the agents without one -- drawn with a thick
  dashed line and a yellow halo; **changed** agents (``changed/1`` of the
  result, i.e. replanned) with a thick outlined line and a magenta halo (a
  new agent that is also changed counts as new);
* ``block(V,T)`` vertices as red crosses (in the animation from T on).

An agent is drawn from the first time of its plan (so it appears when it
joins) to its last; afterwards it stays at its last vertex unless it has a
``leave/2`` event, then it disappears.

Layout: ``grid/2`` instances and vertices ``(X,Y)`` use X as column, Y as
row.  Integer vertices (e.g. KRR-SU) are assumed to be numbered row-major
from 1 on a square grid ``ceil(sqrt(max vertex))`` wide; every edge must
join neighbouring cells of that layout, otherwise (and for other vertex
names) there is no layout and an :class:`InputError` is raised.
"""
from __future__ import annotations

import argparse
import colorsys
import math
import os
import sys
from dataclasses import dataclass, field
from typing import Any, BinaryIO, Dict, Iterable, List, Optional, Sequence, Set, Tuple
from xml.sax.saxutils import escape

import clingo
from clingo.symbol import Symbol

from dmapf import extras
from dmapf import result as result_mod
from dmapf import visualizer
from dmapf.instance import EXIT_INVALID, InputError, Instance, load
from dmapf.importers import HelpFormatter  # one help style for the commands
from dmapf.result import Result

FREE = "#f3f3f0"
OBSTACLE = "#3b3b3b"
#: halo colours behind the agent (with a black border, so they never look
#: like an agent's own colour)
NEW_RING = "#ffd000"
CHANGED_RING = "#e000e0"
BLOCK = "#d62728"

#: matplotlib's tab10 and tab20 colour cycles (as hex, so that no import is needed)
TAB10 = ["#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd",
         "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22", "#17becf"]
TAB20 = ["#1f77b4", "#aec7e8", "#ff7f0e", "#ffbb78", "#2ca02c", "#98df8a", "#d62728", "#ff9896",
         "#9467bd", "#c5b0d5", "#8c564b", "#c49c94", "#e377c2", "#f7b6d2", "#7f7f7f", "#c7c7c7",
         "#bcbd22", "#dbdb8d", "#17becf", "#9edae5"]

Point = Tuple[float, float]

#: the palette index of "unchanged" pixels in GIF delta frames (palettes have 255 colours)
TRANSPARENT = 255


def _pyplot() -> Any:
    """matplotlib's pyplot with the Agg backend, imported on first use.

    Raises :class:`dmapf.extras.MissingExtra` without the ``viz`` extra
    (matplotlib, and pillow for the GIF writer).
    """
    extras.require("dmapf-render --png/--gif", "viz", "matplotlib", "PIL", note="--html and --svg need neither")
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


# -- layout ------------------------------------------------------------------

@dataclass
class Layout:
    """Where each vertex is drawn: a ``width`` x ``height`` grid of cells."""

    width: int
    height: int
    pos: Dict[Symbol, Tuple[int, int]]

    def free(self) -> Set[Tuple[int, int]]:
        """The cells that are vertices."""
        return set(self.pos.values())


def layout(inst: Instance) -> Layout:
    """Cell coordinates for the vertices of ``inst`` (see the module docstring)."""
    if not inst.vertices:
        raise InputError("the instance has no vertices to draw")
    cells = {v: visualizer.cell(v) for v in inst.vertices}
    if all(c is not None for c in cells.values()):
        if inst.grid is not None:
            width, height = inst.grid
        else:
            width = max(c[0] for c in cells.values()) + 1
            height = max(c[1] for c in cells.values()) + 1
        if any(min(c) < 0 for c in cells.values()):
            raise InputError("cannot draw vertices (X,Y) with negative coordinates")
        return Layout(width, height, dict(cells))  # type: ignore[arg-type]
    if all(v.type == clingo.SymbolType.Number for v in inst.vertices):
        numbers = [v.number for v in inst.vertices]
        if min(numbers) < 1:
            raise InputError(f"integer vertices must be numbered from 1 for the row-major layout, found {min(numbers)}")
        n = max(numbers)
        width = math.isqrt(n)
        if width * width < n:
            width += 1
        height = -(-n // width)
        pos = {v: ((v.number - 1) % width, (v.number - 1) // width) for v in inst.vertices}
        for u, succ in inst.adj.items():
            for v in succ:
                (ux, uy), (vx, vy) = pos[u], pos[v]
                if abs(ux - vx) + abs(uy - vy) != 1:
                    raise InputError(f"edge({u},{v}) does not join neighbouring cells of the assumed row-major"
                                     f" {width}-wide layout of vertices 1..{n}; cannot draw this graph")
        return Layout(width, height, pos)
    bad = next(v for v in inst.vertices if cells[v] is None and v.type != clingo.SymbolType.Number)
    raise InputError(f"cannot lay out vertex {bad}: drawing needs grid/2, vertices (X,Y)"
                     " or integer vertices 1..n numbered row-major on a square grid")


# -- agents ------------------------------------------------------------------

def new_agents(inst: Instance) -> Set[Symbol]:
    """Agents with ``join/2``, plus agents without ``path/3`` if others have one."""
    out = set(inst.joins)
    if inst.paths:
        out |= {a for a in inst.agents if a not in inst.paths}
    return out


def agent_colors(agents: Sequence[Symbol]) -> Dict[Symbol, str]:
    """A distinct colour per agent (tab10/tab20, a hue wheel beyond 20)."""
    n = len(agents)
    if n <= 10:
        return {a: TAB10[i] for i, a in enumerate(agents)}
    if n <= 20:
        return {a: TAB20[i] for i, a in enumerate(agents)}
    # stride through the wheel so that neighbours in agent order differ
    stride = 7 if n % 7 else 11
    out = {}
    for i, a in enumerate(agents):
        r, g, b = colorsys.hsv_to_rgb(((i * stride) % n) / n * 0.92, 1.0, 1.0)
        out[a] = "#%02x%02x%02x" % (round(r * 255), round(g * 255), round(b * 255))
    return out


def _ink(color: str) -> str:
    """Black or white, whichever reads better on ``color``."""
    r, g, b = (int(color[i:i + 2], 16) / 255 for i in (1, 3, 5))
    return "black" if 0.299 * r + 0.587 * g + 0.114 * b > 0.55 else "white"


def positions(inst: Instance, res: Result, lay: Layout, agent: Symbol, horizon: int) -> List[Optional[Tuple[int, int]]]:
    """The agent's cell per time ``0..horizon``, ``None`` when it is not there."""
    plan = res.plans.get(agent, {})
    if not plan:
        return [None] * (horizon + 1)
    first, last = min(plan), max(plan)
    leave = inst.leaves.get(agent)
    out: List[Optional[Tuple[int, int]]] = []
    current = plan[first]
    for t in range(horizon + 1):
        if t in plan:
            current = plan[t]
        if t < first or (t > last and leave is not None and t >= leave):
            out.append(None)
        else:
            out.append(lay.pos.get(current))
    return out


def _offset(i: int, radius: float = 0.17) -> Point:
    """A small per-agent offset, so that shared corridors stay readable."""
    angle = i * 2.399963  # golden angle: neighbouring agents get far-apart offsets
    return radius * math.cos(angle), radius * math.sin(angle)


def _horizon(res: Result) -> int:
    """The last time of any plan."""
    return max((t for plan in res.plans.values() for t in plan), default=0)


def _check_cells(res: Result, lay: Layout) -> None:
    """Every planned vertex can be drawn."""
    for a, plan in res.plans.items():
        for t, v in plan.items():
            if v not in lay.pos:
                raise InputError(f"plan({a},{t},{v}): {v} is not a vertex of the instance")


def _figure(lay: Layout, extra_width: float = 0.0) -> Tuple[Any, Any, float]:
    """A figure and axes sized for the map, and the inches per cell."""
    scale = min(0.6, 11.0 / max(lay.width, lay.height))  # inches per cell
    fig_w = max(3.0, lay.width * scale) + extra_width
    fig_h = max(2.0, lay.height * scale) + 1.0
    fig, ax = _pyplot().subplots(figsize=(fig_w, fig_h))
    return fig, ax, scale


def _draw_map(ax: Any, lay: Layout) -> None:
    """The cells (free light, obstacles dark), grid lines on small maps, ticks."""
    from matplotlib.colors import ListedColormap
    free = lay.free()
    grid = [[0 if (x, y) in free else 1 for x in range(lay.width)] for y in range(lay.height)]
    ax.imshow(grid, cmap=ListedColormap([FREE, OBSTACLE]), vmin=0, vmax=1, interpolation="nearest",
              extent=(-0.5, lay.width - 0.5, lay.height - 0.5, -0.5), zorder=0)
    if max(lay.width, lay.height) <= 64:
        for x in range(lay.width + 1):
            ax.axvline(x - 0.5, color="#d0d0cc", linewidth=0.4, zorder=0.5)
        for y in range(lay.height + 1):
            ax.axhline(y - 0.5, color="#d0d0cc", linewidth=0.4, zorder=0.5)
    ax.set_xlim(-0.5, lay.width - 0.5)
    ax.set_ylim(lay.height - 0.5, -0.5)
    ax.set_aspect("equal")
    ticks = max(1, round(max(lay.width, lay.height) / 8))
    ax.set_xticks(range(0, lay.width, ticks))
    ax.set_yticks(range(0, lay.height, ticks))
    ax.tick_params(labelsize=7, length=2)
    ax.xaxis.tick_top()


def _title(inst: Instance, res: Result, new: Set[Symbol]) -> str:
    """One line: status, agents, last step, new and changed agents."""
    agents = visualizer.agent_order(inst, res)
    changed = [a for a in agents if a in res.changed]
    return (f"{res.status or 'no status'}: {len(agents)} agents, last step {_horizon(res)},"
            f" {len([a for a in agents if a in new])} new, {len(changed)} changed")


# -- static picture -----------------------------------------------------------

def render_static(inst: Instance, res: Result, path_png: str) -> None:
    """Write a PNG of the map with every agent's path (see the module docstring)."""
    _pyplot()  # a clear error if matplotlib is missing
    from matplotlib import patheffects
    lay = layout(inst)
    _check_cells(res, lay)
    agents = visualizer.agent_order(inst, res)
    new = new_agents(inst)
    fig, ax, scale = _figure(lay, extra_width=2.6)
    _draw_map(ax, lay)
    cell_pt = scale * 72  # points per cell
    style = _StaticStyle(label=len(agents) <= 60 and cell_pt >= 14, marker=max(4.0, min(14.0, cell_pt * 0.55)),
                         outline=[patheffects.Stroke(linewidth=5.2, foreground="black"), patheffects.Normal()])
    colors = agent_colors(agents)
    horizon = _horizon(res)
    for i, a in enumerate(agents):
        kind = "new" if a in new else "changed" if a in res.changed else "plain"
        _static_agent(ax, inst, res, lay, a, colors[a], _offset(i), kind, horizon, style)
    for v, t in inst.blocks:
        c = lay.pos.get(v)
        if c is not None:
            ax.plot(c[0], c[1], "x", color=BLOCK, markersize=style.marker, markeredgewidth=2.2, zorder=8)
            if style.label:
                ax.annotate(f"t\u2265{t}", (c[0], c[1] + 0.28), ha="center", va="top", fontsize=7,
                            color=BLOCK, zorder=8)
    ax.legend(handles=_static_legend(style, bool(inst.blocks)), loc="upper left", bbox_to_anchor=(1.02, 1.0),
              fontsize=8, frameon=False)
    ax.set_title(_title(inst, res, new), fontsize=9, pad=18)
    fig.tight_layout()
    fig.savefig(path_png, dpi=130, bbox_inches="tight")
    _pyplot().close(fig)


@dataclass
class _StaticStyle:
    """Sizes shared by the parts of the static picture."""

    label: bool
    marker: float
    outline: List[Any] = field(default_factory=list)


def _static_agent(ax: Any, inst: Instance, res: Result, lay: Layout, a: Symbol, color: str, offset: Point,
                  kind: str, horizon: int, style: _StaticStyle) -> None:
    """One agent of the static picture: path, start (with halo), goal."""
    from matplotlib import patheffects
    dx, dy = offset
    cells = [c for c in positions(inst, res, lay, a, horizon) if c is not None]
    points: List[Point] = []
    for c in cells:
        p = (c[0] + dx, c[1] + dy)
        if not points or points[-1] != p:
            points.append(p)
    line = {"new": dict(linewidth=2.8, linestyle=(0, (4, 1.5)), alpha=0.95, zorder=3),
            "changed": dict(linewidth=3.0, alpha=1.0, zorder=4, path_effects=style.outline),
            "plain": dict(linewidth=1.6, alpha=0.8, zorder=2)}[kind]
    if len(points) > 1:
        ax.plot([p[0] for p in points], [p[1] for p in points], color=color, solid_capstyle="round", **line)
    start = inst.start.get(a)
    goal = visualizer.final_goal(inst, a, res.plans.get(a, {}))
    s = lay.pos.get(start) if start is not None else (cells[0] if cells else None)
    g = lay.pos.get(goal) if goal is not None else None
    halo = {"new": NEW_RING, "changed": CHANGED_RING}.get(kind)
    marker = style.marker
    if s is not None:
        if halo is not None:
            ax.plot(s[0] + dx, s[1] + dy, "o", markersize=marker * 1.55, color=halo,
                    markeredgecolor="black", markeredgewidth=0.9, zorder=5.5)
        ax.plot(s[0] + dx, s[1] + dy, "o", markersize=marker, color=color, markeredgecolor="black",
                markeredgewidth=0.8, zorder=6)
        if style.label:
            ax.annotate(str(a), (s[0] + dx, s[1] + dy), ha="center", va="center", zorder=7,
                        fontsize=max(5.0, min(8.0, marker * 0.55)), color="white", fontweight="bold",
                        path_effects=[patheffects.withStroke(linewidth=1.5, foreground="black")])
    if g is not None:
        ax.plot(g[0] + dx, g[1] + dy, "*", markersize=marker * 1.35, color=color,
                markeredgecolor="black", markeredgewidth=0.7, zorder=6)


def _static_legend(style: _StaticStyle, blocks: bool) -> List[Any]:
    """The legend entries of the static picture."""
    from matplotlib.lines import Line2D
    handles = [
        Line2D([], [], color="#555", linewidth=1.6, label="unchanged plan"),
        Line2D([], [], color="#555", linewidth=3.0, label="changed (replanned)", path_effects=style.outline),
        Line2D([], [], color=CHANGED_RING, marker="o", linestyle="", markeredgecolor="black", markersize=10,
               label="start of a changed agent"),
        Line2D([], [], color="#555", linewidth=2.8, linestyle=(0, (4, 1.5)), label="new agent (joins)"),
        Line2D([], [], color=NEW_RING, marker="o", linestyle="", markeredgecolor="black", markersize=10,
               label="start of a new agent"),
        Line2D([], [], color="#999", marker="o", linestyle="", markeredgecolor="black", markersize=7, label="start"),
        Line2D([], [], color="#999", marker="*", linestyle="", markeredgecolor="black", markersize=10, label="goal"),
    ]
    if blocks:
        handles.append(Line2D([], [], color=BLOCK, marker="x", linestyle="", markersize=7,
                              markeredgewidth=2, label="blocked vertex"))
    return handles


# -- animation ----------------------------------------------------------------

def render_animation(inst: Instance, res: Result, path: str, fps: int = 8, frames_per_step: int = 4) -> None:
    """Write an animation: ``.gif`` (frame by frame) or ``.svg`` (SMIL)."""
    if path.lower().endswith(".svg"):
        with open(path, "w") as out:
            out.write(animation_svg(inst, res))
        return
    if not path.lower().endswith(".gif"):
        raise InputError(f"animation file {path}: use the extension .gif or .svg")
    _render_gif(inst, res, path, fps, frames_per_step)


def _render_gif(inst: Instance, res: Result, path: str, fps: int, frames_per_step: int) -> None:
    """The GIF: one palette from a few frames, then every frame drawn and
    written in turn (see :class:`_GifScene` and :func:`write_gif`)."""
    _pyplot()  # a clear error if matplotlib is missing
    scene = _gif_scene(inst, res, frames_per_step)
    try:
        palette = scene.palette()
        duration = max(20, round(1000 / fps))
        count = scene.count()
        frames = ((scene.frame(i).quantize(palette=palette, dither=_no_dither()),
                   max(duration, 1000) if i == count - 1 else duration)  # rest on the final state
                  for i in range(count))
        write_gif(path, palette, frames)
    finally:
        _pyplot().close(scene.fig)


def _no_dither() -> Any:
    """pillow's "no dithering" (flat colours stay flat)."""
    from PIL import Image
    return Image.Dither.NONE


@dataclass
class _GifScene:
    """A figure with the map drawn once and the moving artists (blitted per frame)."""

    fig: Any
    ax: Any
    background: Any
    #: (agent, artist) in drawing order; artists are circles or texts
    dynamic: List[Tuple[Symbol, Any]]
    tracks: Dict[Symbol, List[Optional[Tuple[int, int]]]]
    blocks: List[Tuple[Any, int]]
    clock: Any
    horizon: int
    frames_per_step: int

    def count(self) -> int:
        """The number of frames."""
        return self.horizon * self.frames_per_step + 1

    def frame(self, index: int) -> Any:
        """Frame ``index`` as an RGB pillow image (agents interpolated between steps)."""
        import numpy as np
        from matplotlib.patches import Circle
        from PIL import Image
        t, sub = divmod(index, self.frames_per_step)
        alpha = sub / self.frames_per_step
        canvas = self.fig.canvas
        canvas.restore_region(self.background)
        for mark, bt in self.blocks:
            if t >= bt:
                self.ax.draw_artist(mark)
        for a, artist in self.dynamic:
            here = self.tracks[a][t]
            if here is None:
                continue
            there = self.tracks[a][t + 1] if t + 1 <= self.horizon else here
            there = there if there is not None else here
            xy = (here[0] + (there[0] - here[0]) * alpha, here[1] + (there[1] - here[1]) * alpha)
            if isinstance(artist, Circle):
                artist.center = xy
            else:
                artist.set_position(xy)
            self.ax.draw_artist(artist)
        self.clock.set_text(f"t = {t} / {self.horizon}")
        self.fig.draw_artist(self.clock)
        return Image.fromarray(np.asarray(canvas.buffer_rgba())[..., :3].copy())

    def palette(self) -> Any:
        """One 255-colour palette for all frames, from seven frames spread over
        the animation (per-frame quantizing was the slowest step)."""
        from PIL import Image
        picks = sorted(set(list(range(0, self.count(), max(1, self.count() // 6))) + [self.count() - 1]))
        sample = [self.frame(i) for i in picks]
        width, height = sample[0].size
        strip = Image.new("RGB", (width, height * len(sample)))
        for i, im in enumerate(sample):
            strip.paste(im, (0, i * height))
        return strip.quantize(colors=255, method=Image.Quantize.MEDIANCUT)


def _gif_scene(inst: Instance, res: Result, frames_per_step: int) -> _GifScene:
    """Draw the map, the faded goals and the captions once; create the moving artists."""
    from matplotlib.patches import Circle
    lay = layout(inst)
    _check_cells(res, lay)
    agents = visualizer.agent_order(inst, res)
    colors = agent_colors(agents)
    new = new_agents(inst)
    horizon = _horizon(res)
    fig, ax, scale = _figure(lay)
    _draw_map(ax, lay)
    label = len(agents) <= 60 and scale * 72 >= 14
    for a in agents:  # goals, faded
        goal = visualizer.final_goal(inst, a, res.plans.get(a, {}))
        g = lay.pos.get(goal) if goal is not None else None
        if g is not None:
            ax.plot(g[0], g[1], "*", markersize=max(5.0, scale * 72 * 0.6), color=colors[a], alpha=0.45,
                    markeredgecolor="none", zorder=1)
    dynamic: List[Tuple[Symbol, Any]] = []
    for a in agents:
        halo = NEW_RING if a in new else CHANGED_RING if a in res.changed else None
        if halo is not None:
            dynamic.append((a, Circle((0, 0), 0.48, facecolor=halo, edgecolor="black", linewidth=0.8,
                                      zorder=4.5, animated=True)))
        dynamic.append((a, Circle((0, 0), 0.33 if halo else 0.38, facecolor=colors[a], edgecolor="black",
                                  linewidth=0.8, zorder=5, animated=True)))
    for _a, artist in dynamic:
        ax.add_patch(artist)
    if label:
        for a in agents:
            dynamic.append((a, ax.text(0, 0, str(a), ha="center", va="center", fontsize=7,
                                       color=_ink(colors[a]), fontweight="bold", zorder=6, animated=True)))
    blocks = [(ax.plot(lay.pos[v][0], lay.pos[v][1], "x", color=BLOCK, markersize=10, markeredgewidth=2.5,
                       zorder=7, animated=True)[0], t) for v, t in inst.blocks if v in lay.pos]
    clock = fig.text(0.99, 0.01, "", ha="right", va="bottom", fontsize=10, fontweight="bold", animated=True)
    ax.set_title(_title(inst, res, new), fontsize=8, pad=20)
    fig.text(0.01, 0.01, "halo: yellow = new agent, magenta = changed plan; star = goal", fontsize=7, color="#444")
    fig.tight_layout(rect=(0, 0.04, 1, 1))
    fig.set_dpi(min(90.0, 1000.0 / max(fig.get_size_inches())))  # at most ~1000 pixels
    fig.canvas.draw()
    tracks = {a: positions(inst, res, lay, a, horizon) for a in agents}
    return _GifScene(fig, ax, fig.canvas.copy_from_bbox(fig.bbox), dynamic, tracks, blocks, clock,
                     horizon, frames_per_step)


def write_gif(path: str, palette: Any, frames: Iterable[Tuple[Any, int]]) -> None:
    """Write an animated GIF frame by frame, holding at most two frames.

    ``palette`` is a pillow "P" image with at most 255 colours, which every
    frame uses; ``frames`` yields ``(image, duration_ms)`` with "P" images
    quantized to it.  The global colour table is written once; each later
    frame is cropped to the box where it differs from the previous one,
    with the unchanged pixels in the box transparent (index 255, disposal
    "keep"), and a frame equal to the previous one only lengthens its
    duration.  pillow LZW-encodes the frames (``GifImagePlugin.getdata``).
    """
    import numpy as np
    from PIL import Image
    with open(path, "wb") as out:
        pending: Optional[List[Any]] = None  # [image, offset, duration, delta]
        previous = None
        for image, duration in frames:
            current = np.asarray(image)
            if previous is None:
                _gif_header(out, image.size, palette)
                pending = [image, (0, 0), duration, False]
            else:
                box = _changed_box(previous, current)
                if box is None:
                    pending[2] += duration
                    continue
                _gif_frame(out, *pending)
                left, top, right, bottom = box
                part = np.where(previous[top:bottom, left:right] == current[top:bottom, left:right],
                                TRANSPARENT, current[top:bottom, left:right]).astype(np.uint8)
                delta = Image.fromarray(part, mode="P")
                delta.putpalette(palette.getpalette("RGB"))
                pending = [delta, (left, top), duration, True]
            previous = current
        if pending is not None:
            _gif_frame(out, *pending)
        out.write(b";")


def _changed_box(previous: Any, current: Any) -> Optional[Tuple[int, int, int, int]]:
    """The bounding box ``(left, top, right, bottom)`` of the differing pixels."""
    import numpy as np
    diff = previous != current
    rows, cols = np.flatnonzero(diff.any(axis=1)), np.flatnonzero(diff.any(axis=0))
    if rows.size == 0:
        return None
    return int(cols[0]), int(rows[0]), int(cols[-1]) + 1, int(rows[-1]) + 1


def _gif_header(out: BinaryIO, size: Tuple[int, int], palette: Any) -> None:
    """GIF89a header, a 256-entry global colour table, and "loop forever"."""
    colors = bytes(palette.getpalette("RGB")[:768])
    colors += b"\0" * (768 - len(colors))
    width, height = size
    out.write(b"GIF89a" + width.to_bytes(2, "little") + height.to_bytes(2, "little") + bytes([0xF7, 0, 0]))
    out.write(colors)
    out.write(b"!\xff\x0bNETSCAPE2.0\x03\x01\x00\x00\x00")


def _gif_frame(out: BinaryIO, image: Any, offset: Tuple[int, int], duration: int, delta: bool) -> None:
    """One image block (graphic control extension, descriptor, LZW data);
    in a ``delta`` frame the index :data:`TRANSPARENT` keeps the pixel below."""
    from PIL import GifImagePlugin
    params: Dict[str, int] = {"duration": duration, "disposal": 1}
    if delta:
        params["transparency"] = TRANSPARENT
    for chunk in GifImagePlugin.getdata(image, offset, **params):
        out.write(chunk)


def animation_svg(inst: Instance, res: Result, cell_px: int = 24, step_s: float = 0.6) -> str:
    """An animated SVG (SMIL ``<animate>``) of the agents moving step by step.

    Below the map, the clock and the legend have a row each, so they never
    overlap, however narrow the map.
    """
    lay = layout(inst)
    _check_cells(res, lay)
    agents = visualizer.agent_order(inst, res)
    colors = agent_colors(agents)
    new = new_agents(inst)
    horizon = _horizon(res)
    c = cell_px
    width, top = max(lay.width * c, 200), lay.height * c
    height = top + 44
    anim = _SvgAnimation(f"{(horizon + 1) * step_s:.2f}s")
    out = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height}"'
           f' viewBox="0 0 {width} {height}" font-family="sans-serif">',
           f"<title>{escape(_title(inst, res, new))}</title>",
           f'<rect x="0" y="0" width="{lay.width * c}" height="{top}" fill="{OBSTACLE}"/>']
    for (x, y) in sorted(lay.free()):
        out.append(f'<rect x="{x * c + 0.5}" y="{y * c + 0.5}" width="{c - 1}" height="{c - 1}" fill="{FREE}"/>')
    for a in agents:
        goal = visualizer.final_goal(inst, a, res.plans.get(a, {}))
        g = lay.pos.get(goal) if goal is not None else None
        if g is not None:
            out.append(f'<text x="{(g[0] + 0.5) * c}" y="{(g[1] + 0.5) * c}" text-anchor="middle"'
                       f' dominant-baseline="central" font-size="{c * 0.8:.1f}" fill="{colors[a]}"'
                       f' opacity="0.5">&#9733;</text>')
    for v, t in inst.blocks:
        if v in lay.pos:
            x, y = lay.pos[v]
            ops = ["1" if s >= t else "0" for s in range(horizon + 1)]
            out.append(f'<g stroke="{BLOCK}" stroke-width="3" opacity="0"><line x1="{x * c + 4}" y1="{y * c + 4}"'
                       f' x2="{x * c + c - 4}" y2="{y * c + c - 4}"/><line x1="{x * c + c - 4}" y1="{y * c + 4}"'
                       f' x2="{x * c + 4}" y2="{y * c + c - 4}"/>{anim("opacity", ops, "discrete")}</g>')
    for a in agents:
        halo = NEW_RING if a in new else CHANGED_RING if a in res.changed else None
        out.extend(_svg_agent(str(a), positions(inst, res, lay, a, horizon), colors[a], halo, c, anim))
    for t in range(horizon + 1):
        ops = ["1" if s == t else "0" for s in range(horizon + 1)]
        out.append(f'<text x="6" y="{top + 17}" font-size="13" opacity="0">t = {t} / {horizon}'
                   f'{anim("opacity", ops, "discrete")}</text>')
    out.append(f'<text x="6" y="{top + 36}" font-size="10" fill="#444">'
               "halo: yellow = new, magenta = changed; star = goal</text>")
    out.append("</svg>")
    return "\n".join(out) + "\n"


@dataclass
class _SvgAnimation:
    """Writes ``<animate>`` elements of one duration, repeated forever."""

    dur: str

    def __call__(self, attr: str, values: List[str], mode: str) -> str:
        """An ``<animate>`` of ``attr`` through ``values`` (``discrete`` or ``linear``)."""
        return (f'<animate attributeName="{attr}" values="{";".join(values)}" dur="{self.dur}"'
                f' calcMode="{mode}" repeatCount="indefinite"/>')


def _svg_agent(name: str, track: List[Optional[Tuple[int, int]]], color: str, halo: Optional[str],
               c: int, anim: _SvgAnimation) -> List[str]:
    """The SVG group of one moving agent (empty if it is never there)."""
    if all(p is None for p in track):
        return []
    first = next(p for p in track if p is not None)
    filled, last = [], first
    for p in track:
        last = p if p is not None else last
        filled.append(last)
    xs = [f"{(p[0] + 0.5) * c:.1f}" for p in filled] + [f"{(filled[-1][0] + 0.5) * c:.1f}"]
    ys = [f"{(p[1] + 0.5) * c:.1f}" for p in filled] + [f"{(filled[-1][1] + 0.5) * c:.1f}"]
    ops = ["0" if p is None else "1" for p in track]
    out = [f'<g><title>agent {escape(name)}</title>{anim("opacity", ops, "discrete")}']
    if halo is not None:
        out.append(f'<circle r="{c * 0.47:.1f}" fill="{halo}" stroke="black" stroke-width="1">'
                   f'{anim("cx", xs, "linear")}{anim("cy", ys, "linear")}</circle>')
    out.append(f'<circle r="{c * (0.33 if halo else 0.38):.1f}" fill="{color}" stroke="black"'
               f' stroke-width="1">{anim("cx", xs, "linear")}{anim("cy", ys, "linear")}</circle>')
    out.append(f'<text text-anchor="middle" dominant-baseline="central" font-size="{c * 0.42:.1f}"'
               f' font-weight="bold" fill="white" stroke="black" stroke-width="0.6">{escape(name)}'
               f'{anim("x", xs, "linear")}{anim("y", ys, "linear")}</text></g>')
    return out


# -- command line -------------------------------------------------------------

def build_parser() -> argparse.ArgumentParser:
    """The ``dmapf-render`` argument parser."""
    parser = argparse.ArgumentParser(
        prog="dmapf-render", formatter_class=HelpFormatter,
        usage="%(prog)s [-h] INSTANCE... RESULT [--html FILE] [--png FILE] [--gif FILE | --svg FILE]\n"
              "       [--mapf-visualizer FILE --map-out FILE] [--solver NAME] [--fps N] [--frames-per-step N]",
        description="Draw a dmapf result: an interactive HTML viewer, a PNG of the paths, an animated"
                    " GIF/SVG, a mapf-visualizer export.")
    parser.add_argument("files", nargs="+", metavar="FILE", help="INSTANCE... RESULT: instance files, then the result file")
    parser.add_argument("--html", metavar="FILE", help="interactive viewer: one self-contained HTML file"
                        " (play, step, slider, event timeline; no server, no network; needs no matplotlib)")
    parser.add_argument("--png", metavar="FILE", help="static picture of the paths")
    group = parser.add_mutually_exclusive_group()
    group.add_argument("--gif", metavar="FILE", help="animated GIF (matplotlib + pillow), written frame by frame")
    group.add_argument("--svg", metavar="FILE", help="animated SVG (SMIL)")
    parser.add_argument("--fps", type=int, default=8, metavar="N", help="GIF frames per second")
    parser.add_argument("--frames-per-step", type=int, default=4, metavar="N", help="GIF frames per time step (interpolated)")
    parser.add_argument("--mapf-visualizer", metavar="FILE", help="Kei18/mapf-visualizer result file (needs --map-out)")
    parser.add_argument("--map-out", metavar="FILE", help="MovingAI .map file for the visualizer")
    parser.add_argument("--solver", default="dmapf", metavar="NAME", help="solver name in the mapf-visualizer file")
    return parser


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Console entry point ``dmapf-render``."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if len(args.files) < 2:
        parser.error("give at least one instance file and the result file (INSTANCE... RESULT)")
    if not (args.html or args.png or args.gif or args.svg or args.mapf_visualizer):
        parser.error("nothing to do: give --html, --png, --gif, --svg or --mapf-visualizer")
    if bool(args.mapf_visualizer) != bool(args.map_out):
        parser.error("--mapf-visualizer FILE and --map-out FILE go together")
    if args.fps < 1 or args.frames_per_step < 1:
        parser.error("--fps and --frames-per-step must be positive")
    *instance_files, result_file = args.files
    try:
        written = _outputs(args, load(instance_files), _read_result(result_file), result_file)
    except InputError as err:
        print(f"dmapf: invalid input: {err}", file=sys.stderr)
        return EXIT_INVALID
    except OSError as err:
        print(f"dmapf: cannot write {err.filename}: {err.strerror}", file=sys.stderr)
        return 73
    except extras.MissingExtra as err:
        print(err, file=sys.stderr)
        return extras.EXIT_MISSING
    for name in written:
        print(os.path.abspath(name))
    return 0


def _read_result(path: str) -> Result:
    """The result file, or an :class:`InputError` naming it."""
    try:
        return result_mod.read(path)
    except OSError as err:
        raise InputError(f"cannot read result file {path}: {err.strerror}") from None
    except (RuntimeError, ValueError) as err:
        raise InputError(f"cannot parse result file {path}: {err}") from None


def _outputs(args: argparse.Namespace, inst: Instance, res: Result, result_file: str) -> List[str]:
    """Write what the options ask for; the files written, in order."""
    written = []
    if args.html:
        from dmapf import viewer
        viewer.write_html(inst, res, args.html, title=os.path.basename(result_file))
        written.append(args.html)
    if args.png:
        render_static(inst, res, args.png)
        written.append(args.png)
    if args.gif or args.svg:
        target = args.gif or args.svg
        if args.gif and not target.lower().endswith(".gif"):
            raise InputError(f"--gif {target}: the file name must end in .gif")
        if args.svg and not target.lower().endswith(".svg"):
            raise InputError(f"--svg {target}: the file name must end in .svg")
        render_animation(inst, res, target, fps=args.fps, frames_per_step=args.frames_per_step)
        written.append(target)
    if args.mapf_visualizer:
        text = visualizer.export(inst, res, args.map_out, solver=args.solver)
        map_text = visualizer.write_map(inst)
        with open(args.map_out, "w") as out:
            out.write(map_text)
        with open(args.mapf_visualizer, "w") as out:
            out.write(text)
        written += [args.map_out, args.mapf_visualizer]
    return written


if __name__ == "__main__":
    sys.exit(main())
