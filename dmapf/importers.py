"""Importers: third-party MAPF benchmarks to dmapf instance facts.

``dmapf-import`` writes an instance file (facts only, see the README's
*Instance contract*) on stdout or to ``-o FILE``.  Every file starts with a
comment header naming the source files and the options used, so an imported
instance can be regenerated.  Invalid input is reported on stderr as
``dmapf: invalid input: <message>`` with exit code 65; the Python functions
raise :class:`dmapf.instance.InputError` instead.

MovingAI (``dmapf-import movingai MAP SCEN --agents N``)
=========================================================

* ``.map``: header lines ``type T``, ``height H``, ``width W`` (any order),
  then ``map`` and H rows of W characters.  ``.``, ``G`` and ``S`` are
  passable; ``@``, ``O``, ``T`` and ``W`` are blocked; any other character
  is an error naming ``file:line:column``.  The output is ``grid(W,H).`` and
  one pooled ``obstacle((X1,Y);(X2,Y);...).`` line per row that has blocked
  cells (X is the column, Y the row, both 0-based from the top left).
* ``.scen``: first line ``version 1`` (``version 1.0`` is tolerated), then
  tab-separated rows ``bucket map width height sx sy gx gy optimal_length
  [arrival]``.  After skipping ``--offset`` rows, the first N rows are the
  team: agents ``1..N``, present from time 0; the next K (``--new``) rows are
  agents ``N+1..N+K``, each with ``join(A,T)`` where T is ``--join-time``.
  A 10th column (online MAPF, arrival time step) overrides that time: a team
  row gets ``join(A,arrival)`` when ``arrival > 0`` (no fact for 0); a new
  row always gets ``join(A,arrival)``.  Width/height columns must match the
  map; starts and goals must be passable cells inside it and goals must be
  reachable (4-connected) from starts, else the error names the scen line.
  The map-name column is not checked (benchmark files get renamed).
* ``makespan(M)``: ``--makespan`` if given, otherwise
  ``max(join time + BFS distance start->goal) + --slack``.  If any selected
  row has the arrival column the stream is *online* and meant for
  ``--horizon relative`` (each agent's horizon counts from its arrival): the
  default is then ``max(distance) + slack`` and the header says
  ``% use --horizon relative``.
* Two agents that appear on the same cell at the same time (the online
  streams repeat start cells) cannot both be placed; this is reported as a
  ``% warning:`` header line and on stderr, not as an error, since the
  validator/solver are the ones to judge it.

KRR-SU D-MAPF (``dmapf-import krrsu INSTANCE_DIR INPUT_TXT --grid GRID_LP``)
=============================================================================

The instances of Bogatarkan and Erdem (TPLP 2025), folder ``Instances/``:
families ``20x20``, ``20x20_v2`` .. ``20x20_v5`` (one ``input.txt`` per
``InstanceK``) and ``MAPF_benchmarks`` (``input1..10.txt`` per instance).

* Graph: ``--grid`` is required, because the grid files share vertex numbers
  (1..400, row-major on a 20x20 grid) and nothing in an instance folder says
  which grid it belongs to.  The grid file may hold only ``vertex/1`` and
  ``edge/2`` facts (and ``#program base.``); it is grounded with clingo
  (the published files use intervals and pooling) and written back as plain
  ``vertex(V).`` / ``edge(U,V).`` facts with the integer vertex names kept.
  All published grids list every edge in both directions; if a grid lists
  an edge in one direction only, the reverse edge is added (the header
  counts them), since agents move on an undirected graph.  The
  ``20x20*`` families use the plain 20x20 grid, of which the only file is
  ``20x20_v2/grid.lp``; the ``MAPF_benchmarks`` start/goal vertices are
  vertices of all three of its grids (``room20x20``, ``random20x20_10``,
  ``random20x20_20``), so each stream can be combined with each grid.
* Team: ``INSTANCE_DIR/agents.lp`` with ``agent(A)``, ``init(A,V)`` and
  ``goal(A,V)`` facts -> ``agent(A). start(A,V). goal(A,V).``.
* Team without ``agents.lp``: the family description ``<family>.txt`` (in
  the family folder, e.g. ``Instances/20x20_v5/20x20_v5.txt``) has an ASCII
  picture followed by ``init/2`` and ``goal/2`` facts of *40* agents: the
  team of the 20-agent instances (1..20), the extra team agents of the
  30-agent instances (21..30) and the joining agents of the 30-agent
  streams (31..40).  Subtracting only the stream's own agents by number is
  not enough: the 20-agent streams number their joining agents 21..25 but
  give them the tasks of description agents 31..35 (two agents would start
  on one vertex), and the 5-agent 30-team streams (31..35) would keep
  36..40, the joiners of the other streams.  So the team is the
  description's agents numbered *below the smallest agent number of the
  stream* (all of them for a stream without agents).  This reproduces the
  published ``agents.lp`` files of 7 of the 8 instance folders that have
  both (the exception, ``20x20_v5/Instance1``, has ``agents.lp``: 20
  agents with a 31..35 stream).  The stream wins for the joining agents
  (``20x20_v2.txt`` gives agent 37 ``init(37,337)``, its streams say 21).
* A description with anything but ``init/2``/``goal/2`` facts is invalid
  input: the published ``20x20_v5.txt`` has ``ggoal(1,380)``, reported as
  "agent 1 has no goal" with the line (exit 65); so ``20x20_v5/Instance2``
  and ``Instance5`` do not convert.  No file is corrected.
* The ``20x20`` family has no description, so its ``Instance3`` and
  ``Instance4`` (no ``agents.lp``) are *not convertible* (exit 65).
* Stream ``input*.txt``: ``k T`` starts the changes at time T; ``a ID INIT
  GOAL`` adds agent ID -> ``agent/start/goal`` and ``join(ID,T)`` (also for
  T = 0, which the ``MAPF_benchmarks`` streams use: the fact marks the agent
  as a newcomer and means the same as being there from the start); ``s``
  (solve now) is implied by our event times and ignored; ``end`` ends the
  stream.  An ``a`` before any ``k``, a repeated or team agent number, a
  vertex not in the grid or any other line is invalid input naming
  ``file:line``.
* ``makespan(60)`` (their solvers' limit) unless ``--makespan`` is given.

Of the 74 published streams, 70 convert (and pass :func:`dmapf.checks.check`):
all 50 ``MAPF_benchmarks`` streams (with each of the 3 grids) and 20 of the
24 ``20x20*`` streams; ``20x20/Instance3`` and ``Instance4`` are not
convertible, ``20x20_v5/Instance2`` and ``Instance5`` are invalid input.
"""
from __future__ import annotations

import argparse
import functools
import os
import re
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Dict, List, Optional, Sequence, Set, Tuple

import clingo

from dmapf.instance import EXIT_INVALID, InputError, bfs

PASSABLE = frozenset(".GS")
BLOCKED = frozenset("@OTW")


# ---------------------------------------------------------------------------
# MovingAI
# ---------------------------------------------------------------------------

@dataclass
class GridMap:
    """A MovingAI grid map: ``blocked[y][x]`` is True for an obstacle."""

    width: int
    height: int
    blocked: List[List[bool]]
    path: str = ""

    def passable(self, x: int, y: int) -> bool:
        """Whether ``(x,y)`` is inside the map and not blocked."""
        return 0 <= x < self.width and 0 <= y < self.height and not self.blocked[y][x]

    def distances(self, x: int, y: int) -> List[int]:
        """4-connected BFS distances from ``(x,y)``, row-major, -1 = unreachable."""
        w, h = self.width, self.height
        if not self.passable(x, y):
            return [-1] * (w * h)
        return bfs(self.successors(), y * w + x)

    def successors(self) -> List[List[int]]:
        """The 4-connected moves between passable cells, row-major (cached)."""
        cached = getattr(self, "_succ", None)
        if cached is None:
            w, h = self.width, self.height
            cached = [[ny * w + nx for nx, ny in ((x + 1, y), (x - 1, y), (x, y + 1), (x, y - 1))
                       if self.passable(x, y) and self.passable(nx, ny)]
                      for y in range(h) for x in range(w)]
            object.__setattr__(self, "_succ", cached)
        return cached


def _read_text(path: str, what: str) -> str:
    try:
        with open(path, encoding="utf-8", errors="replace") as handle:
            return handle.read()
    except OSError as err:
        raise InputError(f"cannot read {what} {path}: {err.strerror}") from None


def read_map(path: str) -> GridMap:
    """Read a MovingAI ``.map`` file (raises :class:`InputError`)."""
    lines = _read_text(path, "map file").splitlines()
    header: Dict[str, str] = {}
    row0 = None
    for number, raw in enumerate(lines, 1):
        line = raw.strip()
        if not line:
            continue
        if line == "map":
            row0 = number  # rows start on the next line
            break
        key, _, value = line.partition(" ")
        if key not in ("type", "height", "width"):
            raise InputError(f"{path}:{number}: unexpected map header line '{line[:40]}'"
                             " (expected 'type', 'height', 'width', then 'map')")
        header[key] = value.strip()
    if row0 is None:
        raise InputError(f"{path}: no 'map' line (expected the header 'type', 'height', 'width', 'map')")
    dims = {}
    for key in ("height", "width"):
        if key not in header:
            raise InputError(f"{path}: the header has no '{key}' line")
        try:
            dims[key] = int(header[key])
        except ValueError:
            raise InputError(f"{path}: '{key} {header[key]}' is not a number") from None
        if dims[key] <= 0:
            raise InputError(f"{path}: {key} must be positive, got {dims[key]}")
    width, height = dims["width"], dims["height"]
    rows = lines[row0:]
    while rows and not rows[-1].strip():
        rows.pop()
    if len(rows) != height:
        raise InputError(f"{path}: 'height {height}' but {len(rows)} map rows follow the 'map' line")
    blocked: List[List[bool]] = []
    for y, row in enumerate(rows):
        number = row0 + 1 + y
        row = row.rstrip("\r\n")
        if len(row) != width:
            raise InputError(f"{path}:{number}: map row {y} has {len(row)} characters, 'width {width}' expects {width}")
        cells = []
        for x, char in enumerate(row):
            if char in PASSABLE:
                cells.append(False)
            elif char in BLOCKED:
                cells.append(True)
            else:
                raise InputError(f"{path}:{number}:{x + 1}: invalid map character {char!r}"
                                 " (passable: . G S, blocked: @ O T W)")
        blocked.append(cells)
    return GridMap(width, height, blocked, path)


@dataclass
class ScenRow:
    """One task of a ``.scen`` file."""

    line: int
    start: Tuple[int, int]
    goal: Tuple[int, int]
    arrival: Optional[int] = None


def read_scen(path: str, grid: Optional[GridMap] = None) -> List[ScenRow]:
    """Read a MovingAI ``.scen`` file (with the optional online arrival column)."""
    lines = _read_text(path, "scenario file").splitlines()
    if not lines or lines[0].split() not in (["version", "1"], ["version", "1.0"]):
        first = lines[0].strip()[:40] if lines else ""
        raise InputError(f"{path}:1: expected 'version 1' as the first line, got '{first}'")
    rows: List[ScenRow] = []
    for number, raw in enumerate(lines[1:], 2):
        if not raw.strip():
            continue
        fields = raw.rstrip("\r\n").split("\t")
        if len(fields) < 9:
            fields = raw.split()
        if len(fields) not in (9, 10):
            raise InputError(f"{path}:{number}: expected 9 tab-separated columns (bucket map width height"
                             f" sx sy gx gy length) or 10 (plus arrival), got {len(fields)}")
        try:
            width, height, sx, sy, gx, gy = (int(f) for f in fields[2:8])
            float(fields[8])
            arrival = int(fields[9]) if len(fields) == 10 else None
        except ValueError:
            raise InputError(f"{path}:{number}: non-numeric column in '{raw.strip()[:60]}'") from None
        if arrival is not None and arrival < 0:
            raise InputError(f"{path}:{number}: negative arrival time {arrival}")
        if grid is not None:
            if (width, height) != (grid.width, grid.height):
                raise InputError(f"{path}:{number}: the row is for a {width}x{height} map,"
                                 f" but {grid.path} is {grid.width}x{grid.height}")
            for what, (x, y) in (("start", (sx, sy)), ("goal", (gx, gy))):
                if not (0 <= x < grid.width and 0 <= y < grid.height):
                    raise InputError(f"{path}:{number}: {what} ({x},{y}) is outside the {grid.width}x{grid.height} map")
                if grid.blocked[y][x]:
                    raise InputError(f"{path}:{number}: {what} ({x},{y}) is a blocked cell of {grid.path}")
        rows.append(ScenRow(number, (sx, sy), (gx, gy), arrival))
    return rows


def _obstacle_lines(grid: GridMap) -> List[str]:
    out = []
    for y, row in enumerate(grid.blocked):
        cells = [f"({x},{y})" for x, b in enumerate(row) if b]
        if cells:
            out.append(f"obstacle({';'.join(cells)}).")
    return out


def _agent_range(first: int, last: int) -> str:
    if last < first:
        return ""
    return f"agent({first})." if first == last else f"agent({first}..{last})."


def movingai_instance(map_path: str, scen_path: str, agents: int, new: int = 0, join_time: int = 0,
                      makespan: Optional[int] = None, slack: int = 10, offset: int = 0) -> str:
    """Instance facts from a MovingAI map and scenario.

    ``agents`` team rows (after ``offset`` skipped rows) are planned at time
    0; the next ``new`` rows join at ``join_time`` (or at their arrival
    column).  See the module docstring for the rules.  Raises
    :class:`InputError`.
    """
    if agents < 0 or new < 0 or offset < 0 or join_time < 0 or slack < 0:
        raise InputError("--agents, --new, --offset, --join-time and --slack must not be negative")
    if agents + new == 0:
        raise InputError("no agents requested (--agents N and/or --new K)")
    if makespan is not None and makespan < 0:
        raise InputError(f"--makespan must not be negative, got {makespan}")
    grid = read_map(map_path)
    rows = read_scen(scen_path, grid)
    need = offset + agents + new
    if len(rows) < need:
        raise InputError(f"{scen_path}: {len(rows)} task rows, but --offset {offset} --agents {agents}"
                         f" --new {new} needs {need}")
    chosen = rows[offset:need]
    online = any(r.arrival is not None for r in chosen)
    tasks = _movingai_tasks(grid, scen_path, chosen, agents, join_time)
    default = (tasks.bound_rel if online else tasks.bound_abs) + slack
    horizon = makespan if makespan is not None else default
    head = [
        "% dmapf instance imported by dmapf-import movingai",
        f"% map:  {map_path} ({grid.width}x{grid.height}, {sum(map(sum, grid.blocked))} blocked cells)",
        f"% scen: {scen_path}, rows {offset + 1}..{need} of {len(rows)}"
        + (" (online: 10th column = arrival time)" if online else ""),
        f"% options: --agents {agents} --new {new} --join-time {join_time} --slack {slack}"
        f" --offset {offset}" + (f" --makespan {makespan}" if makespan is not None else ""),
        f"% team: agents 1..{agents}" if agents else "% team: none",
    ]
    if new:
        head.append(f"% joining: agents {agents + 1}..{agents + new}")
    given = "given" if makespan is not None else "default"
    if online:
        head.append("% use --horizon relative")
        head.append(f"% makespan: {given} {horizon}; default = max BFS distance {tasks.bound_rel} + slack {slack}")
    else:
        head.append(f"% makespan: {given} {horizon};"
                    f" default = max(join time + BFS distance) {tasks.bound_abs} + slack {slack}")
    head.extend(f"% warning: {w}" for w in tasks.warnings)
    for w in tasks.warnings:
        print(f"dmapf-import: warning: {w}", file=sys.stderr)
    out = head + ["#program base.", f"grid({grid.width},{grid.height})."]
    out += _obstacle_lines(grid)
    out.append(_agent_range(1, agents + new))
    out += tasks.facts
    out += [f"join({a},{t})." for a, t in sorted(tasks.joins.items())]
    out.append(f"makespan({horizon}).")
    return "\n".join(line for line in out if line) + "\n"


@dataclass
class _Tasks:
    """The chosen scenario rows as facts, with what the header and makespan need."""

    facts: List[str] = field(default_factory=list)
    joins: Dict[int, int] = field(default_factory=dict)
    #: the largest join time + BFS distance, and the largest BFS distance
    bound_abs: int = 0
    bound_rel: int = 0
    warnings: List[str] = field(default_factory=list)


def _movingai_tasks(grid: GridMap, scen_path: str, chosen: List[ScenRow], agents: int,
                    join_time: int) -> _Tasks:
    """start/goal facts and join times of the chosen rows (agents 1, 2, ...):
    the first ``agents`` are the team, the rest join at ``join_time`` (or their
    arrival column); an unreachable goal raises :class:`InputError`."""
    tasks = _Tasks()
    appear: Dict[Tuple[Tuple[int, int], int], int] = {}
    dist_cache: Dict[Tuple[int, int], List[int]] = {}
    for index, row in enumerate(chosen):
        agent = index + 1
        if index < agents:
            t = row.arrival if row.arrival else 0
        else:
            t = row.arrival if row.arrival is not None else join_time
        if t > 0 or index >= agents:
            tasks.joins[agent] = t
        (sx, sy), (gx, gy) = row.start, row.goal
        if (gx, gy) not in dist_cache:
            dist_cache[(gx, gy)] = grid.distances(gx, gy)  # symmetric grid: distance to goal
        d = dist_cache[(gx, gy)][sy * grid.width + sx]
        if d < 0:
            raise InputError(f"{scen_path}:{row.line}: goal ({gx},{gy}) is not reachable from start ({sx},{sy})")
        tasks.bound_abs = max(tasks.bound_abs, t + d)
        tasks.bound_rel = max(tasks.bound_rel, d)
        other = appear.setdefault((row.start, t), agent)
        if other != agent:
            tasks.warnings.append(f"agents {other} and {agent} both appear on ({sx},{sy}) at time {t}"
                                  f" ({scen_path}:{row.line})")
        tasks.facts.append(f"start({agent},({sx},{sy})). goal({agent},({gx},{gy})).")
    return tasks


# ---------------------------------------------------------------------------
# KRR-SU
# ---------------------------------------------------------------------------

def _ground(path: str, what: str) -> List[clingo.Symbol]:
    """Ground a facts file with clingo; refuse rules (anything with a body)."""
    text = _read_text(path, what)
    messages: List[str] = []
    ctl = clingo.Control(["--warn=none"], logger=lambda _c, m: messages.append(m))
    try:
        ctl.add("base", [], text)
        ctl.ground([("base", [])])
    except RuntimeError:
        detail = " ".join(m.strip() for m in messages)[:200] or "syntax error"
        raise InputError(f"{what} {path}: cannot parse: {detail}") from None
    symbols = []
    for atom in ctl.symbolic_atoms:
        if not atom.is_fact:
            raise InputError(f"{what} {path}: '{atom.symbol}' is not a fact (only facts are allowed)")
        symbols.append(atom.symbol)
    return symbols


def _num(sym: clingo.Symbol, fact: clingo.Symbol, path: str) -> int:
    if sym.type != clingo.SymbolType.Number:
        raise InputError(f"{path}: '{fact}': expected an integer, got {sym}")
    return sym.number


def read_krrsu_grid(path: str) -> Tuple[List[int], List[Tuple[int, int]], int]:
    """Vertices, edges (both directions) and the number of reverse edges added."""
    try:
        info = os.stat(path)
    except OSError as err:
        raise InputError(f"cannot read grid file {path}: {err.strerror}") from None
    return _read_krrsu_grid(os.path.abspath(path), info.st_mtime_ns, info.st_size, path)


@functools.lru_cache(maxsize=8)
def _read_krrsu_grid(_key: str, _mtime: int, _size: int, path: str) -> Tuple[List[int], List[Tuple[int, int]], int]:
    # cached by file and modification time: converting many streams of one
    # family reads the same grid again and again
    vertices: Set[int] = set()
    edges: Set[Tuple[int, int]] = set()
    for sym in _ground(path, "grid file"):
        if sym.match("vertex", 1):
            vertices.add(_num(sym.arguments[0], sym, path))
        elif sym.match("edge", 2):
            edges.add((_num(sym.arguments[0], sym, path), _num(sym.arguments[1], sym, path)))
        else:
            raise InputError(f"grid file {path}: unexpected fact '{sym}' (only vertex/1 and edge/2)")
    if not vertices:
        raise InputError(f"grid file {path}: no vertex/1 facts")
    for u, v in sorted(edges):
        if u not in vertices or v not in vertices:
            raise InputError(f"grid file {path}: edge({u},{v}) has an end that is not a vertex")
    added = {(v, u) for u, v in edges if (v, u) not in edges}
    return sorted(vertices), sorted(edges | added), len(added)


@dataclass
class Team:
    """Agents with their start and goal vertices."""

    start: Dict[int, int] = field(default_factory=dict)
    goal: Dict[int, int] = field(default_factory=dict)
    source: str = ""


def read_agents_lp(path: str) -> Team:
    """The team of an ``agents.lp`` file: ``agent/1``, ``init/2``, ``goal/2``."""
    team = Team(source=path)
    declared: Set[int] = set()
    for sym in _ground(path, "agents file"):
        if sym.match("agent", 1):
            declared.add(_num(sym.arguments[0], sym, path))
        elif sym.match("init", 2) or sym.match("goal", 2):
            a, v = (_num(x, sym, path) for x in sym.arguments)
            table = team.start if sym.name == "init" else team.goal
            if a in table and table[a] != v:
                raise InputError(f"agents file {path}: agent {a} has two {sym.name}/2 facts ({table[a]} and {v})")
            table[a] = v
        else:
            raise InputError(f"agents file {path}: unexpected fact '{sym}' (only agent/1, init/2, goal/2)")
    _complete(team, declared, path)
    return team


def _complete(team: Team, declared: Set[int], where: str) -> None:
    for a in sorted(declared | set(team.start) | set(team.goal)):
        if a not in team.start:
            raise InputError(f"{where}: agent {a} has no init/2 fact")
        if a not in team.goal:
            raise InputError(f"{where}: agent {a} has no goal/2 fact")


_FACT = re.compile(r"([A-Za-z_]\w*)\s*\(\s*(-?\d+)\s*,\s*(-?\d+)\s*\)\s*\.")


def read_description(path: str) -> Team:
    """The ``init/2``/``goal/2`` facts after the picture in a family ``.txt``."""
    team = Team(source=path)
    bad: List[str] = []
    for number, line in enumerate(_read_text(path, "description file").splitlines(), 1):
        for m in _FACT.finditer(line):
            name, a, v = m.group(1), int(m.group(2)), int(m.group(3))
            if name == "init":
                table = team.start
            elif name == "goal":
                table = team.goal
            else:
                bad.append(f"{path}:{number}: '{m.group(0)}' is not an init/2 or goal/2 fact")
                continue
            if a in table and table[a] != v:
                raise InputError(f"{path}:{number}: agent {a} has two {name}/2 facts ({table[a]} and {v})")
            table[a] = v
    for a in sorted(set(team.start) | set(team.goal)):
        for table, what in ((team.start, "init"), (team.goal, "goal")):
            if a not in table:
                hint = next((b for b in bad if re.search(rf"\({a},", b)), None)
                raise InputError(f"{path}: agent {a} has no {what}/2 fact" + (f" ({hint})" if hint else ""))
    if bad:
        raise InputError(bad[0])
    if not team.start:
        raise InputError(f"{path}: no init/2 and goal/2 facts")
    return team


@dataclass
class Arrival:
    """A joining agent of a stream."""

    agent: int
    start: int
    goal: int
    time: int
    line: int


def read_stream(path: str) -> List[Arrival]:
    """The ``k``/``a``/``s``/``end`` lines of a KRR-SU ``input*.txt``."""
    arrivals: List[Arrival] = []
    seen: Dict[int, int] = {}
    time: Optional[int] = None
    for number, raw in enumerate(_read_text(path, "event stream").splitlines(), 1):
        parts = raw.split()
        if not parts:
            continue
        try:
            if parts[0] == "k" and len(parts) == 2:
                time = int(parts[1])
                if time < 0:
                    raise InputError(f"{path}:{number}: negative time in '{raw.strip()}'")
            elif parts[0] == "a" and len(parts) == 4:
                if time is None:
                    raise InputError(f"{path}:{number}: 'a' line before any 'k T' line")
                agent, start, goal = (int(p) for p in parts[1:])
                if agent in seen:
                    raise InputError(f"{path}:{number}: agent {agent} is added twice (also line {seen[agent]})")
                seen[agent] = number
                arrivals.append(Arrival(agent, start, goal, time, number))
            elif parts == ["s"]:
                pass
            elif parts == ["end"]:
                break
            else:
                raise InputError(f"{path}:{number}: unknown line '{raw.strip()[:40]}'"
                                 " (expected 'k T', 'a ID INIT GOAL', 's' or 'end')")
        except ValueError:
            raise InputError(f"{path}:{number}: non-numeric value in '{raw.strip()[:40]}'") from None
    return arrivals


def find_description(instance_dir: str) -> Optional[str]:
    """The family description ``<family>.txt`` next to an instance folder."""
    family = Path(instance_dir).resolve().parent
    for candidate in (family / f"{family.name}.txt", family.parent / f"{family.name}.txt"):
        if candidate.is_file():
            return str(candidate)
    return None


def _pool(values: Sequence[int], chunk: int = 20) -> List[str]:
    return [";".join(str(v) for v in values[i:i + chunk]) for i in range(0, len(values), chunk)]


def krrsu_instance(instance_dir: str, input_txt: str, grid: str, makespan: int = 60) -> str:
    """Instance facts from a KRR-SU instance folder, event stream and grid file.

    ``input_txt`` may be a path or a file name inside ``instance_dir``.  See
    the module docstring for the rules.  Raises :class:`InputError`.
    """
    if makespan < 0:
        raise InputError(f"--makespan must not be negative, got {makespan}")
    if not os.path.isdir(instance_dir):
        raise InputError(f"instance folder {instance_dir} does not exist")
    stream_path = input_txt
    if not os.path.exists(stream_path) and os.path.exists(os.path.join(instance_dir, input_txt)):
        stream_path = os.path.join(instance_dir, input_txt)
    vertices, edges, added = read_krrsu_grid(grid)
    arrivals = read_stream(stream_path)
    team, team_note = _krrsu_team(instance_dir, stream_path, arrivals)
    _check_krrsu_endpoints(team, arrivals, set(vertices), grid, stream_path)

    by_source: Dict[int, List[int]] = {}
    for u, v in edges:
        by_source.setdefault(u, []).append(v)
    times = sorted({a.time for a in arrivals})
    head = [
        "% dmapf instance imported by dmapf-import krrsu (KRR-SU/DMAPF-TPLP-2025)",
        f"% instance: {instance_dir}",
        f"% stream:   {stream_path}" + (f" ({len(arrivals)} joining agents at times "
                                        f"{', '.join(map(str, times))})" if arrivals else " (no joining agents)"),
        f"% grid:     {grid} ({len(vertices)} vertices, {len(edges)} directed edges"
        + (f", {added} reverse edges added" if added else "") + ")",
        f"% {team_note}: {len(team.start)} agents",
        f"% options: --makespan {makespan}",
        "#program base.",
    ]
    out = head
    out += [f"vertex({chunk})." for chunk in _pool(vertices)]
    out += [f"edge({u},({';'.join(map(str, vs))}))." if len(vs) > 1 else f"edge({u},{vs[0]})."
            for u, vs in sorted(by_source.items())]
    for a in sorted(team.start):
        out.append(f"agent({a}). start({a},{team.start[a]}). goal({a},{team.goal[a]}).")
    for arr in arrivals:
        out.append(f"agent({arr.agent}). start({arr.agent},{arr.start}). goal({arr.agent},{arr.goal})."
                   f" join({arr.agent},{arr.time}).")
    out.append(f"makespan({makespan}).")
    return "\n".join(out) + "\n"


def _krrsu_team(instance_dir: str, stream_path: str, arrivals: List[Arrival]) -> Tuple[Team, str]:
    """The team of a KRR-SU stream (its ``agents.lp``, else the agents of the
    family's description numbered below the stream's first agent), and a
    note for the header."""
    agents_lp = os.path.join(instance_dir, "agents.lp")
    if os.path.exists(agents_lp):
        team = read_agents_lp(agents_lp)
        team_note = f"team from {agents_lp}"
    else:
        description = find_description(instance_dir)
        if description is None:
            raise InputError(f"not convertible: {instance_dir} has no agents.lp and its family"
                             f" '{Path(instance_dir).resolve().parent.name}' has no .txt description,"
                             " so the team of the stream is unknown")
        full = read_description(description)
        below = min((a.agent for a in arrivals), default=None)
        team = Team(source=description)
        for a in sorted(full.start):
            if below is None or a < below:
                team.start[a], team.goal[a] = full.start[a], full.goal[a]
        if not team.start:
            raise InputError(f"not convertible: {description} lists no agent numbered below {below},"
                             f" the first agent of {stream_path}")
        team_note = (f"team from {description}: its agents numbered below {below}"
                     f" (the first agent of the stream)" if below is not None else
                     f"team from {description}: all its agents (the stream adds none)")
    return team, team_note


def _check_krrsu_endpoints(team: Team, arrivals: List[Arrival], vset: Set[int], grid: str,
                           stream_path: str) -> None:
    """Every start and goal a vertex of the grid, no joiner already in the
    team, and no two agents appearing on one vertex at one time."""
    for a in sorted(team.start):
        for what, v in (("init", team.start[a]), ("goal", team.goal[a])):
            if v not in vset:
                raise InputError(f"{team.source}: {what}({a},{v}): vertex {v} is not in the grid {grid}")
    for arr in arrivals:
        if arr.agent in team.start:
            raise InputError(f"{stream_path}:{arr.line}: agent {arr.agent} joins but is already in the team ({team.source})")
        for what, v in (("start", arr.start), ("goal", arr.goal)):
            if v not in vset:
                raise InputError(f"{stream_path}:{arr.line}: {what} vertex {v} of agent {arr.agent} is not in the grid {grid}")
    starts: Dict[Tuple[int, int], int] = {}
    for a in sorted(team.start):
        other = starts.setdefault((team.start[a], 0), a)
        if other != a:
            raise InputError(f"{team.source}: agents {other} and {a} both start on vertex {team.start[a]}")
    for arr in arrivals:
        other = starts.setdefault((arr.start, arr.time), arr.agent)
        if other != arr.agent:
            raise InputError(f"{stream_path}:{arr.line}: agents {other} and {arr.agent} both appear"
                             f" on vertex {arr.start} at time {arr.time}")


# ---------------------------------------------------------------------------
# command line
# ---------------------------------------------------------------------------

class HelpFormatter(argparse.ArgumentDefaultsHelpFormatter):
    """Show defaults in the help, except ``None`` ones."""

    def _get_help_string(self, action: argparse.Action) -> str:
        if action.default is None or action.default is argparse.SUPPRESS or action.required:
            return action.help or ""
        return super()._get_help_string(action) or ""


def build_parser() -> argparse.ArgumentParser:
    """The ``dmapf-import`` argument parser."""
    fmt = HelpFormatter
    parser = argparse.ArgumentParser(
        prog="dmapf-import", formatter_class=fmt,
        description="Convert third-party MAPF benchmarks into dmapf instance facts.")
    sub = parser.add_subparsers(dest="source", required=True, metavar="{movingai,krrsu}")

    mov = sub.add_parser("movingai", formatter_class=fmt,
                         help="MovingAI .map + .scen (also online .scen with an arrival column)",
                         description="MovingAI map and scenario to grid/obstacle/agent facts.")
    mov.add_argument("map", metavar="MAP", help="MovingAI .map file")
    mov.add_argument("scen", metavar="SCEN", help="MovingAI .scen file (9 or 10 columns)")
    mov.add_argument("--agents", type=int, required=True, metavar="N",
                     help="team size: the first N rows (after --offset), planned at time 0")
    mov.add_argument("--new", type=int, default=0, metavar="K",
                     help="joining agents: the K rows after the team, with join(A,T)")
    mov.add_argument("--join-time", type=int, default=0, metavar="T",
                     help="join time of the --new agents (a 10th arrival column overrides it)")
    mov.add_argument("--makespan", type=int, default=None, metavar="M",
                     help="makespan; default: max(join time + BFS distance) + slack"
                          " (online streams: max distance + slack)")
    mov.add_argument("--slack", type=int, default=10, metavar="S", help="added to the default makespan")
    mov.add_argument("--offset", type=int, default=0, metavar="O", help="scenario rows to skip")
    mov.add_argument("-o", "--output", metavar="FILE", help="write here instead of stdout")

    krr = sub.add_parser("krrsu", formatter_class=fmt,
                         help="KRR-SU D-MAPF instance folder + input*.txt event stream",
                         description="KRR-SU/DMAPF-TPLP-2025 instance (agents.lp or family .txt,"
                                     " input*.txt stream, grid .lp) to vertex/edge/agent/join facts.")
    krr.add_argument("instance_dir", metavar="INSTANCE_DIR", help="instance folder, e.g. Instances/20x20_v2/Instance1")
    krr.add_argument("input_txt", metavar="INPUT_TXT", help="event stream (a path, or a file name in INSTANCE_DIR)")
    krr.add_argument("--grid", required=True, metavar="GRID_LP",
                     help="grid file with vertex/1 and edge/2 (20x20 families: 20x20_v2/grid.lp)")
    krr.add_argument("--makespan", type=int, default=60, metavar="M", help="makespan")
    krr.add_argument("-o", "--output", metavar="FILE", help="write here instead of stdout")
    return parser


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Console entry point ``dmapf-import``."""
    args = build_parser().parse_args(argv)
    try:
        if args.source == "movingai":
            text = movingai_instance(args.map, args.scen, args.agents, new=args.new, join_time=args.join_time,
                                     makespan=args.makespan, slack=args.slack, offset=args.offset)
        else:
            text = krrsu_instance(args.instance_dir, args.input_txt, args.grid, makespan=args.makespan)
    except InputError as err:
        print(f"dmapf: invalid input: {err}", file=sys.stderr)
        return EXIT_INVALID
    if args.output:
        try:
            with open(args.output, "w") as out:
                out.write(text)
        except OSError as err:
            print(f"dmapf: cannot write {args.output}: {err.strerror}", file=sys.stderr)
            return 73  # EX_CANTCREAT
    else:
        sys.stdout.write(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
