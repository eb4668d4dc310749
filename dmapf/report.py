"""Reporting: the event log, the outcome of a run, its metrics, result and summary.

:class:`EventLog` is the public record of what the method did, step by
step: each :class:`Step` names its kind (``step1``, ``expand``, ``subset``,
``size``, ...), the event time, the conflict set C, the subset size k, the
chosen subset S and the solve result.  ``--trace`` prints it as it grows;
tests read it.  :class:`Record` collects the outcome (changed agents,
failures, per-event results) and :func:`result` turns a run into the result
contract of the README.
"""
from __future__ import annotations

import sys
import time
from dataclasses import dataclass, field
from typing import Callable, Dict, Iterable, List, Optional, Set, Tuple

import clingo
from clingo.symbol import String, Symbol

from . import __version__
from .instance import Instance
from .options import Options
from .result import Result
from .state import Cells, State, arrival, route

Agent = Symbol


def names(agents: Iterable[Agent]) -> str:
    """``{1,2,3}``."""
    return "{" + ",".join(str(a) for a in sorted(agents)) + "}"


@dataclass
class Step:
    """One entry of the event log."""

    kind: str
    time: int
    text: str
    seconds: float = 0.0
    conflict: Tuple[Agent, ...] = ()
    nc: int = 0
    k: Optional[int] = None
    subset: Optional[Tuple[Agent, ...]] = None
    sat: Optional[bool] = None
    #: every plan at this moment (only with ``Options.snapshots``)
    plans: Optional[Dict[Agent, Cells]] = None


class EventLog:
    """The steps of a run, in order; ``echo`` prints each as it is added."""

    def __init__(self, echo: Optional[Callable[[str], None]] = None) -> None:
        self.steps: List[Step] = []
        self.echo = echo
        self.started = time.monotonic()

    def add(self, kind: str, t: int, text: str, **fields: object) -> Step:
        """Record one step (and print it for ``--trace``)."""
        step = Step(kind, t, text, time.monotonic() - self.started, **fields)  # type: ignore[arg-type]
        self.steps.append(step)
        if self.echo is not None:
            self.echo(f"[trace {step.seconds:7.3f}s] {text}")
        return step

    def of_kind(self, kind: str) -> List[Step]:
        """The steps of one kind."""
        return [s for s in self.steps if s.kind == kind]


@dataclass
class Record:
    """The outcome of a run so far."""

    changed: Set[Agent] = field(default_factory=set)
    rerouted: Set[Agent] = field(default_factory=set)
    delayed: Set[Agent] = field(default_factory=set)
    delay_total: int = 0
    unplaced: List[Agent] = field(default_factory=list)
    unreachable: List[Agent] = field(default_factory=list)
    #: a stopped run: agents whose plans end where an unprocessed event cut them
    stopped: List[Agent] = field(default_factory=list)
    #: ``(time, status, changed, time_ms)`` per event time
    events: List[Tuple[int, str, int, int]] = field(default_factory=list)
    metrics: Dict[str, int] = field(default_factory=lambda: {
        "expansions": 0, "conflict_set": 0, "subset": 0, "subsets_tried": 0, "rebuilds": 0})
    all_proven: bool = True
    status: str = "solved"
    #: a stop ended an anytime optimisation (min-change), whose best plan was kept
    cut: bool = False

    def bump(self, name: str, value: int) -> None:
        """``metrics[name] = max(metrics[name], value)``."""
        self.metrics[name] = max(self.metrics.get(name, 0), value)

    def note_changes(self, t: int, before: Dict[Agent, Cells], after: Dict[Agent, Cells],
                     goals: Dict[Agent, Symbol]) -> int:
        """Record which existing agents an event changed (rerouted or delayed)."""
        changed = {a for a in before if after.get(a) != before[a]}
        self.changed |= changed
        for a in changed:
            old, now = before[a], after[a]
            if route(old, t) == route(now, t):
                self.delayed.add(a)
                goal = goals.get(a)
                self.delay_total += max(0, (arrival(now, goal) or max(now)) - (arrival(old, goal) or max(old)))
            else:
                self.rerouted.add(a)
        return len(changed)

    def event_done(self, t: int, status: str, changed: int, ms: int) -> None:
        """Report an event time (t=0 after plain MAPF: one report for both)."""
        if self.events and self.events[-1][0] == t:
            _, status0, changed0, ms0 = self.events.pop()
            status = "unsolved" if "unsolved" in (status, status0) else "solved"
            changed, ms = changed + changed0, ms + ms0
        self.events.append((t, status, changed, ms))


def _costs(inst: Instance, state: State, rec: Record, vanish: bool) -> Dict[str, int]:
    """soc, soc_lb, makespan and wander of the final plans."""
    soc = lb = wander = span = 0
    for a in inst.agents:
        cells = {t: v for t, v in state.plan.get(a, {}).items() if t >= inst.join_time(a)}
        goal = state.goal.get(a)
        if not cells or a in inst.leaves or a in rec.unreachable or a in rec.stopped:
            continue
        times = sorted(cells)
        arr = times[-1] if vanish and cells[times[-1]] == goal else arrival(cells, goal)
        if arr is None:
            continue
        soc += arr - inst.join_time(a)
        span = max(span, arr)
        since = state.planned_at.get(a, 0)
        if a in inst.paths and a not in rec.changed:
            lb += arr - inst.join_time(a)
        else:
            d = state.distance(cells.get(since, inst.start[a]), goal, since) or 0
            # at its goal when replanned: the frozen prefix fixed when it got there
            first = since
            while d == 0 and first - 1 in cells and cells[first - 1] == goal and first > inst.join_time(a):
                first -= 1
            lb += first - inst.join_time(a) + d
        if a in state.planned_at and _wanders(cells, goal, since):
            wander += 1  # an input plan dmapf never changed is not its wandering
    return {"soc": soc, "soc_lb": lb, "makespan": span, "wander": wander}


def _wanders(cells: Cells, goal: Optional[Symbol], since: int) -> bool:
    """Whether a plan leaves its goal after reaching it (from ``since``)."""
    reached = False
    for t in sorted(cells):
        if t < since:
            continue
        if cells[t] == goal:
            reached = True
        elif reached:
            return True
    return False


def result(inst: Instance, state: State, rec: Record, vanish: bool, timing: Dict[str, int]) -> Result:
    """The result contract: plans over each presence interval, status, changes, metrics."""
    plans: Dict[Agent, Cells] = {}
    moves = 0
    for a in inst.agents:
        if a in state.plan:
            cells = {t: v for t, v in state.plan[a].items() if t >= inst.join_time(a)}
            plans[a] = cells
            moves += sum(1 for t in sorted(cells)[1:] if cells.get(t - 1, cells[t]) != cells[t])
    entered = {a: min(cells) for a, cells in plans.items()
               if cells and (a in inst.joins or min(cells) > inst.join_time(a))}
    metrics = dict(rec.metrics)
    metrics.update(timing)
    metrics["entry_wait"] = sum(t - inst.join_time(a) for a, t in entered.items())
    metrics.update(_costs(inst, state, rec, vanish))
    metrics.update(agents=len(inst.agents), changed=len(rec.changed), moves=moves,
                   unplaced=len(rec.unplaced), rerouted=len(rec.rerouted),
                   delayed=len(rec.delayed - rec.rerouted), delay_total=rec.delay_total)
    metrics.setdefault("horizon", metrics["makespan"])
    if "changed_gap" in metrics:  # min-change: its changes beyond the proven lower bounds
        metrics["changed_lb"] = max(0, metrics["changed"] - metrics.pop("changed_gap"))
    return Result(plans=plans, status=rec.status, changed=set(rec.changed), metrics=metrics,
                  unplaced=list(rec.unplaced), unreachable=list(rec.unreachable), stopped=list(rec.stopped),
                  events=list(rec.events),
                  entered=entered)


def entries(cells: Cells) -> List[str]:
    """A plan as ``t:cell`` entries; a run of waits becomes ``t1-t2:cell``."""
    out: List[str] = []
    times = sorted(cells)
    i = 0
    while i < len(times):
        j = i
        while j + 1 < len(times) and times[j + 1] == times[j] + 1 and cells[times[j + 1]] == cells[times[i]]:
            j += 1
        span = f"{times[i]}" if i == j else f"{times[i]}-{times[j]}"
        out.append(f"{span}:{cells[times[i]]}")
        i = j + 1
    return out


def table(res: Result) -> List[str]:
    """The time-indexed plan table: a row per agent, labels padded to one width."""
    rows = [(f"agent {a}{' (changed)' if a in res.changed else ''}{' (stopped)' if a in res.stopped else ''}",
             " ".join(entries(res.plans[a]))) for a in sorted(res.plans)]
    rows += [(f"agent {a}", "unplaced") for a in res.unplaced]
    rows += [(f"agent {a}", "goal unreachable") for a in res.unreachable]
    width = max((len(label) for label, _ in rows), default=0)
    return [f"{label.ljust(width)}  {text}" for label, text in rows]


def summary(res: Result) -> str:
    """The one-line summary: status and the main metrics."""
    m = res.metrics
    return (f"status: {res.status}; agents {m.get('agents')}, changed {m.get('changed')}, "
            f"makespan {m.get('makespan')}, soc {m.get('soc')} (lower bound {m.get('soc_lb')}), "
            f"|C| {m.get('conflict_set')}, |S| {m.get('subset')}, solve calls {m.get('solve_calls')}, "
            f"time {m.get('time_ms')} ms (ground {m.get('ground_ms')}, solve {m.get('solve_ms')})")


def stderr(text: str) -> None:
    """Progress and the trace go to stderr."""
    print(text, file=sys.stderr, flush=True)


#: clingo settings the method itself changes for its solve calls
METHOD_SETS = ("solve.solve_limit", "solve.opt_mode")
#: options that are not part of a run's provenance
NOT_META = ("out", "trace", "snapshots")


def add_meta(res: Result, inst: Instance, opts: Options,
             provenance: Optional[Tuple[str, Dict[str, str]]] = None) -> None:
    """Provenance as clean terms: versions, every option (dmapf's and clingo's
    changed ones: the Control's ``provenance()``), the seed and the instance hash."""
    res.meta.update(version=__version__, clingo_version=clingo.__version__, strategy=opts.strategy,
                    instance_sha256=inst.sha256)
    for key, value in sorted(vars(opts).items()):
        if key not in NOT_META:
            res.meta[f"option({key})"] = "none" if value is None else str(value).lower() \
                if isinstance(value, bool) else str(value)
    if provenance is not None:
        res.meta["seed"], changed = provenance
        for key, value in changed.items():
            if key in METHOD_SETS:
                continue
            res.meta[f"clingo({String(key)})"] = value
