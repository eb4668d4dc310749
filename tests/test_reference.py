"""The reference encoding accepts exactly the plans the production encodings accept.

``encodings/reference/mapf.lp`` is the seed-style single-shot MAPF program
(``#count`` vertex and swap conflicts, existing plans ``path/3`` kept).  On
random tiny instances (3x3 grids, 2-3 agents, makespan 3-4, some agents
with an existing plan) this test enumerates *every* plan of the planned
agents with both and compares the two sets.

The production encodings (``encodings/input.lp``, ``agent.lp``,
``conflict.lp``, ``strategy.lp``) are driven by a small Control of our own
that grounds the parts the way control.py does: one ``slot(p)`` per planned
agent, one ``hold(j)`` per existing plan, in a random order, with the
externals ``candidate(p)`` and ``fixed(j)`` true and the assumption
``replan(p)``.  The facts control.py writes for the parts (``slot/4``,
``reach/4``, ``slot_goal/2`` and the chain links ``prev/5`` ...) are an
interface that may change: they are computed in one place,
:func:`part_facts`.  Windows are exact (no detour bound), so they exclude
no valid plan.  Every plan found is also checked by the validator.
"""
from __future__ import annotations

import random
from pathlib import Path
from typing import Dict, FrozenSet, List, Optional, Sequence, Set, Tuple

import clingo
import pytest
from clingo.symbol import Function, Number, Symbol

from conftest import ROOT, grid_text, load_text
from dmapf.instance import Instance
from dmapf.result import Result
from dmapf.validate import validate

REFERENCE = ROOT / "encodings" / "reference" / "mapf.lp"
PRODUCTION = [ROOT / "encodings" / name for name in ("input.lp", "agent.lp", "conflict.lp", "strategy.lp")]

#: a set of plans: each plan is the frozenset of (agent, time, vertex) of the planned agents
Plans = Set[FrozenSet[Tuple[Symbol, int, Symbol]]]
Interval = Tuple[int, int, int]  # (lo, hi, part id)
Chains = Dict[Tuple[str, Symbol], List[Interval]]

#: stop enumerating beyond this many plans (the instances stay far below it)
LIMIT = 20000


# -- the reference encoding ------------------------------------------------------

def reference_plans(text: str, planned: Set[Symbol]) -> Plans:
    """Every plan of the reference encoding, restricted to the ``planned`` agents."""
    ctl = clingo.Control(["0", "--warn=none"])
    ctl.load(str(REFERENCE))
    ctl.add("base", [], text)
    ctl.ground([("base", [])])
    out: Plans = set()
    with ctl.solve(yield_=True) as handle:
        for model in handle:
            out.add(frozenset((s.arguments[0], s.arguments[1].number, s.arguments[2])
                              for s in model.symbols(shown=True) if s.arguments[0] in planned))
            assert len(out) <= LIMIT
    return out


def one_reference_plan(text: str) -> Optional[Dict[Symbol, Dict[int, Symbol]]]:
    """The first plan of the reference encoding (every agent), or ``None``."""
    ctl = clingo.Control(["--warn=none"])
    ctl.load(str(REFERENCE))
    ctl.add("base", [], text)
    ctl.ground([("base", [])])
    found: Dict[Symbol, Dict[int, Symbol]] = {}

    def on_model(model: clingo.Model) -> None:
        """Keep the plan of the model."""
        for s in model.symbols(shown=True):
            found.setdefault(s.arguments[0], {})[s.arguments[1].number] = s.arguments[2]

    return found if ctl.solve(on_model=on_model).satisfiable else None


# -- the production encodings, driven part by part ------------------------------------

def _cover(chain: List[Interval], lo: int, hi: int) -> List[Interval]:
    """For each T in lo..hi the latest part on ``chain`` covering T, as intervals."""
    pieces: List[Interval] = []
    for t in range(lo, hi + 1):
        latest = max((q for a, b, q in chain if a <= t <= b), default=None)
        if latest is None:
            continue
        if pieces and pieces[-1][2] == latest and pieces[-1][1] == t - 1:
            pieces[-1] = (pieces[-1][0], t, latest)
        else:
            pieces.append((t, t, latest))
    return pieces


def part_facts(kind: str, ident: int, cells: Dict[Symbol, Tuple[int, int]], first: int, last: int,
               chains: Chains) -> List[str]:
    """The chain links of a new part (the control.py interface, in one place).

    ``kind`` is ``slot`` or ``hold``; ``cells`` maps each vertex the part may
    occupy to an interval (a slot's window; for a plan version, one stay).
    Each part joins its own kind's vertex and crossing chains and looks up
    the latest element of the other kind's chains; a crossing of an edge
    {v,w} at T needs v at T-1 or T, so crossings cover lo..hi+1.
    """
    other = "hold" if kind == "slot" else "slot"
    names = {"slot": ("prev", "xprev", "hprev", "hxprev"),
             "hold": ("hold_prev", "hold_xprev", "hold_sprev", "hold_sxprev")}[kind]
    lines: List[str] = []
    for v, (lo, hi) in cells.items():
        spans = [("v", lo, hi), ("x", max(lo, first + 1), min(hi + 1, last))]
        for (chain, a, b), own_name, other_name in zip(spans, names[:2], names[2:]):
            if a > b:
                continue
            own = chains.setdefault((kind + chain, v), [])
            for x, y, q in _cover(own, a, b):
                lines.append(f"{own_name}({ident},{v},{x},{y},{q}).")
            for x, y, q in _cover(chains.get((other + chain, v), []), a, b):
                lines.append(f"{other_name}({ident},{v},{x},{y},{q}).")
            own.append((a, b, ident))
    return lines


def window(inst: Instance, agent: Symbol) -> Dict[Symbol, Tuple[int, int]]:
    """The exact window: V at T only if dist(start,V) <= T and dist(V,goal) <= M-T."""
    d1 = inst.distances(inst.start[agent])
    d2 = inst.distances_to(inst.goal[agent])
    m = inst.makespan
    return {v: (d1[v], m - d2[v]) for v in d1 if v in d2 and d1[v] <= m - d2[v]}


def stays(plan: Dict[int, Symbol]) -> List[Tuple[Symbol, int, int]]:
    """The maximal intervals a plan spends on one vertex."""
    out: List[Tuple[Symbol, int, int]] = []
    for t in sorted(plan):
        if out and out[-1][0] == plan[t] and out[-1][2] == t - 1:
            out[-1] = (plan[t], out[-1][1], t)
        else:
            out.append((plan[t], t, t))
    return out


def production_plans(text: str, inst: Instance, planned: Sequence[Symbol],
                     kept: Dict[Symbol, Dict[int, Symbol]], rng: random.Random) -> Plans:
    """Every plan of the production encodings for ``planned`` with ``kept`` fixed."""
    ctl = clingo.Control(["0", "--warn=none", "--opt-mode=ignore"])
    for enc in PRODUCTION:
        ctl.load(str(enc))
    ctl.add("base", [], text)
    ctl.ground([("base", [])])
    parts = [("slot", a) for a in planned] + [("hold", a) for a in kept]
    rng.shuffle(parts)
    chains: Chains = {}
    slot_of: Dict[int, Symbol] = {}
    m = inst.makespan
    for ident, (kind, agent) in enumerate(parts):
        if kind == "slot":
            cells = window(inst, agent)
            lines = [f"slot({ident},{agent},0,{m}).", f"slot_goal({ident},{inst.goal[agent]})."]
            lines += [f"reach({ident},{v},{lo},{hi})." for v, (lo, hi) in cells.items()]
            lines += part_facts("slot", ident, cells, 0, m, chains)
            slot_of[ident] = agent
        else:
            plan = extend_plan(kept[agent], m)
            lines = [f"hold({ident},{v},{t})." for t, v in sorted(plan.items())]
            for v, lo, hi in stays(plan):
                lines += part_facts("hold", ident, {v: (lo, hi)}, 0, m, chains)
        ctl.add(f"data_{ident}", [], "\n".join(lines))
        ctl.ground([(f"data_{ident}", []), (kind, [Number(ident)])])
        external = "candidate" if kind == "slot" else "fixed"
        ctl.assign_external(Function(external, [Number(ident)]), True)
    assumptions = [(Function("replan", [Number(p)]), True) for p in slot_of]
    out: Plans = set()
    with ctl.solve(assumptions=assumptions, yield_=True) as handle:
        for model in handle:
            out.add(frozenset((slot_of[s.arguments[0].number], s.arguments[2].number, s.arguments[1])
                              for s in model.symbols(shown=True) if s.match("at", 3)))
            assert len(out) <= LIMIT
    return out


def extend_plan(plan: Dict[int, Symbol], until: int) -> Dict[int, Symbol]:
    """A plan from time 0, waiting at its last vertex up to ``until``."""
    out, last = {}, None
    for t in range(0, until + 1):
        last = plan.get(t, last)
        out[t] = last
    return out


# -- random tiny instances --------------------------------------------------------

def random_case(rng: random.Random) -> Tuple[str, List[Symbol], Dict[Symbol, Dict[int, Symbol]]]:
    """A random 3x3 instance, its planned agents, and the existing plans of the others."""
    while True:
        cells = [(x, y) for y in range(3) for x in range(3)]
        obstacles = rng.sample(cells, rng.choice((0, 0, 1)))
        free = [c for c in cells if c not in obstacles]
        n = rng.choice((2, 3))
        starts, goals = rng.sample(free, n), rng.sample(free, n)
        tasks = {a + 1: (starts[a], goals[a]) for a in range(n)}
        makespan = rng.choice((3, 4))
        text = grid_text(3, 3, tasks, makespan, obstacles)
        inst = load_text(text)
        if any(inst.goal[a] not in inst.distances(inst.start[a]) for a in inst.agents):
            continue
        kept_agents = rng.sample(inst.agents, rng.choice((0, 1, 1, n - 1)))
        if not kept_agents:
            return text, list(inst.agents), {}
        sub = grid_text(3, 3, {a.number: tasks[a.number] for a in kept_agents}, makespan, obstacles)
        found = one_reference_plan(sub)
        if found is None:
            continue
        kept = {a: trim(found[a]) for a in kept_agents}
        facts = "\n".join(f"path({a},{t},{v})." for a, plan in kept.items() for t, v in sorted(plan.items()))
        return text + facts + "\n", [a for a in inst.agents if a not in kept], kept


def trim(plan: Dict[int, Symbol]) -> Dict[int, Symbol]:
    """Drop the trailing waits at the last vertex (a path may end early)."""
    end = max(plan)
    while end > 0 and plan[end - 1] == plan[end]:
        end -= 1
    return {t: v for t, v in plan.items() if t <= end}


def check_valid(inst: Instance, plans: Plans, kept: Dict[Symbol, Dict[int, Symbol]]) -> None:
    """Every plan (with the kept plans) passes the validator."""
    for plan in plans:
        res = Result(status="solved")
        for a, t, v in plan:
            res.plans.setdefault(a, {})[t] = v
        for a, path in kept.items():
            res.plans[a] = extend_plan(path, inst.makespan)
        assert validate(inst, res) == [], sorted(map(str, plan))


@pytest.mark.parametrize("seed", range(12))
def test_same_plans(seed: int) -> None:
    """On a random tiny instance both encodings have exactly the same plans."""
    rng = random.Random(seed)
    text, planned, kept = random_case(rng)
    inst = load_text(text)
    ref = reference_plans(text, set(planned))
    prod = production_plans(text, inst, planned, kept, rng)
    assert ref == prod, (len(ref), len(prod), text)
    check_valid(inst, prod, kept)


def test_reference_finds_conflicts() -> None:
    """Sanity: swaps and vertex conflicts are excluded (a 1x2 corridor swap is UNSAT)."""
    text = "grid(2,1). makespan(3). agent(1;2). start(1,(0,0)). goal(1,(1,0)). start(2,(1,0)). goal(2,(0,0)).\n"
    assert reference_plans(text, {Number(1), Number(2)}) == set()
    inst = load_text(text)
    assert production_plans(text, inst, [Number(1), Number(2)], {}, random.Random(0)) == set()
