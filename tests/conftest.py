"""Shared helpers of the solver tests (test_core, test_encoding, test_conflict,
test_events, test_fuzz).

Every plan a test produces goes through :func:`dmapf.validate.validate`;
:func:`solve_and_validate` is the one way the tests run the solver as a
library.  Nothing here measures time.
"""
from __future__ import annotations

import itertools
import os
import random
import sys
import tempfile
from collections import deque
from pathlib import Path
from typing import Dict, Iterable, Optional, Sequence, Set, Tuple

import pytest
from clingo.symbol import Number, Symbol

ROOT = Path(__file__).resolve().parents[1]
BIN = ROOT / ".venv" / "bin"
if str(ROOT) not in sys.path:  # the checkout's dmapf, also without an install
    sys.path.insert(0, str(ROOT))

from dmapf import app, control  # noqa: E402  (control.py as dmapf.control: one module copy)
from dmapf.options import STRATEGIES, Options  # noqa: E402
from dmapf.instance import InputError, Instance, load  # noqa: E402
from dmapf.result import Result  # noqa: E402
from dmapf.validate import validate  # noqa: E402

Cell = Tuple[int, int]
Plan = Dict[int, Symbol]

#: exit codes of dmapf (control.py)
SOLVED, UNSAT, OPTIMAL, INTERRUPTED, INVALID = 10, 20, 30, 1, 65


# -- instances ------------------------------------------------------------------

def load_text(text: str) -> Instance:
    """Load instance text through a temporary file (as the CLI would)."""
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "inst.lp")
        with open(path, "w") as handle:
            handle.write(text)
        return load([path])


def cell(v: Symbol) -> Cell:
    """``(X,Y)`` of a grid vertex term."""
    return (v.arguments[0].number, v.arguments[1].number)


def agent_sym(a: int) -> Symbol:
    """The agent term of an integer agent name."""
    return Number(a)


def grid_text(w: int, h: int, tasks: Dict[int, Tuple[Cell, Cell]], makespan: int,
              obstacles: Iterable[Cell] = (), paths: Optional[Dict[int, Plan]] = None,
              extra: str = "") -> str:
    """Instance text of a grid: ``tasks[a] = (start, goal)``, optional paths and extra facts."""
    lines = [f"grid({w},{h}).", f"makespan({makespan})."]
    obstacles = list(obstacles)
    if obstacles:
        lines.append(" ".join(f"obstacle(({x},{y}))." for x, y in obstacles))
    for a in sorted(tasks):
        (sx, sy), (gx, gy) = tasks[a]
        lines.append(f"agent({a}). start({a},({sx},{sy})). goal({a},({gx},{gy})).")
    lines.append(path_facts(paths or {}))
    lines.append(extra)
    return "\n".join(line for line in lines if line) + "\n"


def path_facts(paths: Dict, upto: Optional[int] = None) -> str:
    """``path/3`` facts of plans (agents as ints or symbols), optionally cut at ``upto``."""
    out = []
    for a in sorted(paths, key=str):
        for t in sorted(paths[a]):
            if upto is None or t <= upto:
                out.append(f"path({a},{t},{paths[a][t]}).")
    return "\n".join(out)


def extend(plan: Plan, until: int) -> Plan:
    """A plan extended by waiting up to ``until`` (from its first time)."""
    out: Plan = {}
    last = None
    for t in range(min(plan), until + 1):
        last = plan.get(t, last)
        out[t] = last
    return out


def shortest(inst: Instance, a: Symbol) -> int:
    """BFS distance from an agent's start to its goal."""
    return inst.distances(inst.start[a])[inst.goal[a]]


# -- running ----------------------------------------------------------------------

def check_code(res: Result, code: int) -> None:
    """The exit code agrees with the status."""
    if res.status == "solved":
        assert code in (SOLVED, OPTIMAL), (code, res.status)
    else:
        assert code in (UNSAT, INTERRUPTED), (code, res.status)


def solve_and_validate(text: str, *, expect: Optional[str] = None, trace: bool = False,
                       args: Sequence[str] = (), log=None, **opts) -> Tuple[Result, int]:
    """Run :func:`dmapf.app.solve_text` on ``text`` and validate the result.

    ``opts`` are :class:`dmapf.options.Options` fields.  The instance is loaded
    independently with :func:`dmapf.instance.load` from a temporary file;
    the result must pass :func:`dmapf.validate.validate` under the same
    ``on_goal``/``horizon`` semantics, and its exit code must match its
    status.  ``expect`` optionally fixes the status.
    """
    inst = load_text(text)
    options = Options(trace=trace, **opts)
    res, code = app.solve_text(text, options, args, log=log)
    problems = validate(inst, res, on_goal=options.on_goal, horizon=options.horizon)
    assert problems == [], f"invalid result for options {opts}:\n" + "\n".join(problems) + "\n" + text
    check_code(res, code)
    if expect is not None:
        assert res.status == expect, (res.status, res.metrics, text)
    return res, code


def step1_feasible(text: str, **opts) -> bool:
    """Oracle: can the agents without ``path/3`` be planned with all paths kept?

    Runs the conflict strategy and asks whether step 1 succeeded: solved,
    no expansion, nothing changed.  Returns ``False`` for instances whose
    kept paths conflict among themselves (the checks refuse them).
    """
    opts.setdefault("slack", None)
    try:
        res, _code = solve_and_validate(text, strategy="conflict", **opts)
    except InputError:
        return False
    return (res.status == "solved" and res.metrics["expansions"] == 0
            and not res.changed and not res.unplaced)


# -- time-expanded brute force ----------------------------------------------------

def time_expanded(inst: Instance, start: Symbol, goal: Optional[Symbol], t0: int, te: int,
                  blocked: Set[Symbol] = frozenset()) -> Set[Tuple[Symbol, int]]:
    """All (V,T), t0<=T<=te, reachable from (start,t0) and (with a goal) from
    which (goal,te) is reachable; moves along edges or waits, never on ``blocked``."""
    fwd: Set[Tuple[Symbol, int]] = {(start, t0)}
    frontier = deque([(start, t0)])
    while frontier:
        v, t = frontier.popleft()
        if t == te:
            continue
        for w in [v] + list(inst.adj[v]):
            if w in blocked or (w, t + 1) in fwd:
                continue
            fwd.add((w, t + 1))
            frontier.append((w, t + 1))
    if goal is None:
        return fwd
    radj = inst.radj()
    bwd: Set[Tuple[Symbol, int]] = set()
    if (goal, te) in fwd:
        bwd.add((goal, te))
        frontier = deque([(goal, te)])
        while frontier:
            v, t = frontier.popleft()
            if t == t0:
                continue
            for u in [v] + list(radj[v]):
                if (u, t - 1) in fwd and (u, t - 1) not in bwd:
                    bwd.add((u, t - 1))
                    frontier.append((u, t - 1))
    return bwd


def random_grid_instance(rng: random.Random, n_agents: int, size: Tuple[int, int],
                         density: float = 0.0, slack: int = 2) -> str:
    """A random plain instance (distinct starts and goals, all goals reachable)."""
    w, h = size
    cells = [(x, y) for y in range(h) for x in range(w)]
    obstacles = [c for c in cells if rng.random() < density]
    free = [c for c in cells if c not in obstacles]
    for _ in range(100):
        starts = rng.sample(free, n_agents)
        goals = rng.sample(free, n_agents)
        text = grid_text(w, h, {i + 1: (starts[i], goals[i]) for i in range(n_agents)}, 0, obstacles)
        inst = load_text(text)
        dists = [inst.distances(inst.start[a]).get(inst.goal[a]) for a in inst.agents]
        if all(d is not None for d in dists):
            return text.replace("makespan(0).", f"makespan({max(dists) + slack}).")
    raise RuntimeError("no connected instance found")


def subsets(items: Sequence, below: int) -> Iterable[Tuple]:
    """All subsets of ``items`` with fewer than ``below`` elements."""
    for k in range(0, min(below, len(items) + 1)):
        yield from itertools.combinations(items, k)


@pytest.fixture(autouse=True, scope="session")
def one_control_module() -> Iterable[None]:
    """control.py is loaded once, as ``dmapf.control``: never also as a top-level ``control``."""
    yield
    assert "control" not in sys.modules, "control.py was imported as a top-level module too"


@pytest.fixture
def root() -> Path:
    """The project directory."""
    return ROOT
