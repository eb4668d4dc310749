"""The library API: solve an instance, or keep a plan up to date under events, in memory.

::

    import dmapf

    grid = dmapf.Grid(5, 5, agents={1: ((0, 0), (4, 4)), 2: ((4, 0), (0, 4))}, makespan=12)
    result = dmapf.solve(grid, strategy="conflict", time_limit=10)
    result.status, result.exit_code, result.plans[1][0]      # 'solved', 30, (0, 0)

    stream = dmapf.Stream(grid)
    update = stream.apply(["agent(3)", "start(3,(2,2))", "goal(3,(0,0))", "join(3,4)"])
    update.status, update.changed, update.plans[3]            # the new plans only

An *instance* is facts text (the README's instance contract), a path
(:class:`os.PathLike`, or a ``str`` with neither a newline nor a ``(``), or
a :class:`Grid` built in Python.  Options are the keyword names of
:class:`dmapf.options.Options` (``strategy``, ``slack``, ``time_limit``, ...;
``slack``/``corridor`` also take ``"full"``); an unknown name is a
:class:`TypeError`, a bad value a :class:`ValueError`.  Invalid input raises
:class:`dmapf.InputError`.  Results hold plain Python values: agents and
vertices as ``int``, ``str`` (a constant) or tuples (``(x, y)``).  Nothing
is written to disk unless ``out=FILE`` is given to :func:`solve`.
"""
from __future__ import annotations

import dataclasses
import os
import time
from dataclasses import dataclass, field
from typing import Dict, List, Mapping, Sequence, Tuple, Union

import clingo
from clingo.symbol import Symbol, SymbolType

from dmapf import app, report
from dmapf.method import solve as run_method
from dmapf.events import of_batch
from dmapf.grounding import Stopper
from dmapf.instance import InputError, Instance, load_text, read_texts
from dmapf.options import CHOICES, EXIT_INTERRUPTED, MAX_COUNT, EXIT_SOLVED, EXIT_UNSAT, Options
from dmapf.report import EventLog
from dmapf.result import Result as Facts
from dmapf.result import write as write_result

#: a plain value of a term: an agent or a vertex
Value = Union[int, str, Tuple["Value", ...]]
#: one agent's plan: time -> vertex
Plan = Dict[int, Value]
InstanceLike = Union[str, "os.PathLike[str]", "Grid"]


# -- building an instance in Python ----------------------------------------------------------

def term(value: object) -> str:
    """The clingo term of a plain value: ``int``, tuple, or ``str`` (checked with clingo's term parser)."""
    if isinstance(value, bool):
        raise TypeError(f"not a term: {value!r}")
    if isinstance(value, int):
        return str(value)
    if isinstance(value, tuple):
        return "(" + ",".join(term(v) for v in value) + ("," if len(value) == 1 else "") + ")"
    if isinstance(value, str):
        try:
            return str(clingo.parse_term(value))
        except RuntimeError:
            raise InputError(f"not a term: {value!r}") from None
    raise TypeError(f"not a term: {value!r} (use int, str or tuple)")


@dataclass
class Grid:
    """A grid instance: ``width`` x ``height`` cells ``(x, y)``, 4-connected.

    ``agents[a] = (start, goal)``; ``obstacles`` are blocked cells; ``paths``
    are existing (executed) plans, a list of cells from t=0 or a dict
    ``{t: cell}``; ``joins[a] = t`` makes ``a`` appear at ``t``; ``facts`` are
    further instance facts such as ``"block((2,3),4)"`` or ``"leave(1,6)"``.
    """

    width: int
    height: int
    agents: Mapping[Value, Tuple[Value, Value]]
    makespan: int
    obstacles: Sequence[Value] = ()
    paths: Mapping[Value, Union[Sequence[Value], Mapping[int, Value]]] = field(default_factory=dict)
    joins: Mapping[Value, int] = field(default_factory=dict)
    facts: Sequence[str] = ()

    def text(self) -> str:
        """The instance as facts text."""
        lines = [f"grid({term(self.width)},{term(self.height)}).", f"makespan({term(self.makespan)})."]
        lines += [f"obstacle({term(c)})." for c in self.obstacles]
        for a, (start, goal) in self.agents.items():
            lines.append(f"agent({term(a)}). start({term(a)},{term(start)}). goal({term(a)},{term(goal)}).")
        lines += [f"join({term(a)},{term(t)})." for a, t in self.joins.items()]
        for a, cells in self.paths.items():
            steps = cells.items() if isinstance(cells, Mapping) else enumerate(cells)
            lines += [f"path({term(a)},{term(t)},{term(c)})." for t, c in steps]
        return "\n".join(lines + fact_lines(self.facts)) + "\n"


def fact_lines(facts: Union[str, Sequence[str]]) -> List[str]:
    """Facts text, or a list of facts (the final ``.`` optional), as lines of text."""
    if isinstance(facts, str):
        return [facts]
    return [f if f.rstrip().endswith(".") else f.rstrip() + "." for f in facts]


# -- options and input --------------------------------------------------------------------------

def options(**given: object) -> Options:
    """:class:`Options` from keyword arguments: unknown names are a :class:`TypeError`,
    values outside the command line's choices or of the wrong type a :class:`ValueError`."""
    fields = {f.name: f for f in dataclasses.fields(Options)}
    unknown = sorted(set(given) - set(fields) | ({"online"} & set(given)))
    if unknown:
        raise TypeError(f"unknown dmapf option(s) {', '.join(unknown)} (known: "
                        f"{', '.join(n for n in fields if n != 'online')}; online use is dmapf.Stream)")
    choices = CHOICES
    values = dict(given)
    for name, value in given.items():
        if name in ("slack", "corridor") and value == "full":
            values[name] = value = None
        default = fields[name].default
        if name in choices and value not in choices[name]:
            raise ValueError(f"{name}={value!r}: choose one of {', '.join(choices[name])}")
        if not _fits(value, default, name):
            raise ValueError(f"{name}={value!r}: expected a value like {default!r}")
    return Options(**values)


def _fits(value: object, default: object, name: str) -> bool:
    """Whether an option value has the type of the field's default (None where it may be unset)."""
    if value is None:
        return name in ("slack", "corridor", "time_limit", "out")
    if name == "time_limit":
        return isinstance(value, (int, float)) and not isinstance(value, bool) and value > 0
    if name == "out":
        return isinstance(value, (str, os.PathLike))
    if isinstance(default, bool):
        return isinstance(value, bool)
    if isinstance(default, str):
        return isinstance(value, str)
    return isinstance(value, int) and not isinstance(value, bool) \
        and (1 if name == "batch" else 0) <= value <= MAX_COUNT


def is_path(instance: object) -> bool:
    """Whether an instance argument names a file: a path object, or a ``str``
    with neither a newline nor a ``(`` (every fact has one)."""
    if isinstance(instance, os.PathLike):
        return True
    return isinstance(instance, str) and "\n" not in instance and "(" not in instance


def read_instance(instance: InstanceLike, opts: Options) -> Instance:
    """The checked instance of a text, path or :class:`Grid` (raises :class:`InputError`)."""
    if is_path(instance):
        return app.load_checked([os.fspath(instance)], opts)  # type: ignore[arg-type]
    if isinstance(instance, Grid):
        text = instance.text()
    elif isinstance(instance, str):
        text = instance
    else:
        raise TypeError(f"an instance is facts text, a path or a dmapf.Grid, not {type(instance).__name__}")
    if opts.out:
        app.check_out(opts.out, [])
    return app.check(load_text(text), opts)


# -- results ----------------------------------------------------------------------------------

def plain(sym: Symbol) -> Value:
    """A term as a plain value: numbers ``int``, constants and strings ``str``, tuples ``tuple``."""
    if sym.type == SymbolType.Number:
        return sym.number
    if sym.type == SymbolType.String:
        return sym.string
    if sym.type == SymbolType.Function and sym.name == "":
        return tuple(plain(a) for a in sym.arguments)
    if sym.type == SymbolType.Function and not sym.arguments and sym.positive:
        return sym.name
    return str(sym)


def plans_of(plans: Mapping[Symbol, Mapping[int, Symbol]]) -> Dict[Value, Plan]:
    """Plans as plain values, agents in term order."""
    return {plain(a): {t: plain(plans[a][t]) for t in sorted(plans[a])} for a in sorted(plans)}


@dataclass(frozen=True)
class Result:
    """What a run reports (the README's result contract), as plain values.

    ``status`` is ``solved`` or ``unsolved``; ``exit_code`` is the command's
    (10 solved, 30 solved and proven optimal, 20 unsolvable, 1 stopped);
    ``plans[agent][t]`` the vertex at ``t``; ``events`` one
    ``(time, status, changed, time_ms)`` per event time; ``text`` the facts
    of the result file (``dmapf.result.parse`` reads it back).
    """

    status: str
    exit_code: int
    plans: Dict[Value, Plan]
    changed: List[Value]
    unplaced: List[Value]
    unreachable: List[Value]
    metrics: Dict[str, int]
    meta: Dict[str, str]
    events: List[Tuple[int, str, int, int]]
    text: str = field(repr=False)

    @property
    def solved(self) -> bool:
        """Whether every agent has a plan."""
        return self.status == "solved"

    @staticmethod
    def of(res: Facts, code: int) -> "Result":
        """The plain result of the contract's :class:`dmapf.result.Result`."""
        return Result(status=res.status, exit_code=code, plans=plans_of(res.plans),
                      changed=[plain(a) for a in sorted(res.changed)],
                      unplaced=[plain(a) for a in sorted(res.unplaced)],
                      unreachable=[plain(a) for a in sorted(res.unreachable)], metrics=dict(res.metrics),
                      meta=dict(res.meta), events=list(res.events), text=res.text())


def solve(instance: InstanceLike, *, clingo_args: Sequence[str] = (), **opts: object) -> Result:
    """Plan ``instance`` with the method: the :class:`Result` (raises :class:`InputError`).

    ``clingo_args`` are clingo options for the Control (e.g. ``["-t", "2"]``);
    ``out=FILE`` also writes the result file, as ``dmapf --out`` does.
    """
    options_ = options(**opts)
    inst = read_instance(instance, options_)
    res, code = app.run(inst, options_, args=clingo_args)
    if options_.out:
        write_result(os.fspath(options_.out), res)
    return Result.of(res, code)


# -- online use -----------------------------------------------------------------------------------

@dataclass(frozen=True)
class EventResult:
    """The answer to one batch of events.

    ``times`` are the event times the batch held; ``status`` is ``unsolved``
    if any of them was; ``plans`` are the whole plans of the agents whose
    plan the batch changed or added; ``changed`` the agents that had a plan
    before and got a different one; ``unplaced``/``unreachable`` the agents
    the batch could not place; ``events`` one ``(time, status, changed,
    time_ms)`` per event time; ``metrics`` their ``events``, ``changed`` and
    ``time_ms`` summed.
    """

    status: str
    times: List[int]
    plans: Dict[Value, Plan]
    changed: List[Value]
    unplaced: List[Value]
    unreachable: List[Value]
    events: List[Tuple[int, str, int, int]]
    metrics: Dict[str, int]


class Stream:
    """One instance, planned once, then kept up to date batch by batch (``dmapf --online`` in memory).

    One clingo Control lives for the whole stream.  ``time_limit`` applies to
    the first plan and to each :meth:`apply` on its own.  A batch with invalid
    input raises :class:`InputError` and changes nothing; a stop (time limit)
    or an internal error raises and closes the stream.
    """

    def __init__(self, instance: InstanceLike, *, clingo_args: Sequence[str] = (), **opts: object) -> None:
        if "out" in opts:
            raise TypeError("dmapf.Stream takes no out=...; write Stream.result().text yourself")
        self.opts = options(**opts)
        self.inst = read_instance(instance, self.opts)
        self.stopper = Stopper(self.opts.time_limit)
        log = EventLog(report.stderr if self.opts.trace else None)
        res, code, self.method = run_method(self.inst, self.opts, self.stopper, log, clingo_args)
        report.add_meta(res, self.inst, self.opts)
        #: the result of the first plan
        self.initial = Result.of(res, code)
        self.closed = code == EXIT_INTERRUPTED

    def apply(self, events: Union[str, Sequence[str]]) -> EventResult:
        """Process one batch: facts text or a list of facts (``agent/start/goal`` with ``join/2``
        for new agents, ``leave/2``, ``block/2``, ``retarget/3``; no time before the last event)."""
        if self.closed:
            raise RuntimeError("this dmapf.Stream was stopped or failed; start a new one")
        method = self.method
        symbols, _origin = read_texts([("batch", "\n".join(fact_lines(events)))])
        fresh, batch = of_batch(symbols, method.inst, method.last_event(), method.opts.horizon)  # both raise before any change
        before = {a: dict(cells) for a, cells in method.state.plan.items()}
        failed = (len(method.record.unplaced), len(method.record.unreachable))
        if self.opts.time_limit is not None:
            self.stopper.deadline = time.monotonic() + self.opts.time_limit
        try:
            times = method.batch(fresh, batch)
        except BaseException:
            self.closed = True
            raise
        return self._answer(times, before, failed)

    def _answer(self, times: List[int], before: Mapping[Symbol, Mapping[int, Symbol]],
                failed: Tuple[int, int]) -> EventResult:
        """The :class:`EventResult` of the batch just processed."""
        record, plan = self.method.record, self.method.state.plan
        moved = {a: plan[a] for a in plan if plan[a] != before.get(a)}
        rows = [e for e in record.events if e[0] in times]
        return EventResult(
            status="unsolved" if any(e[1] != "solved" for e in rows) else "solved", times=list(times),
            plans=plans_of(moved), changed=[plain(a) for a in sorted(moved) if a in before],
            unplaced=[plain(a) for a in record.unplaced[failed[0]:]],
            unreachable=[plain(a) for a in record.unreachable[failed[1]:]], events=list(rows),
            metrics={"events": len(rows), "changed": sum(e[2] for e in rows), "time_ms": sum(e[3] for e in rows)})

    def result(self) -> Result:
        """The result of the whole stream so far (every plan, all events); exit code 1 once closed."""
        res = self.method.result()
        report.add_meta(res, self.inst, self.opts)
        code = EXIT_INTERRUPTED if self.closed else EXIT_SOLVED if res.status == "solved" else EXIT_UNSAT
        return Result.of(res, code)
