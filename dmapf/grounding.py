"""The one clingo Control of a run: program parts, externals, solve calls.

:class:`Grounder` owns the :class:`clingo.Control`.  It adds every piece of
facts as a fresh, uniquely named part and grounds it together with the
encoding parts it instantiates (``slot(p)``, ``hold(j)``, ...); it keeps the
truth value of every external it assigned; and it runs solve calls
asynchronously, so that a :class:`Stopper` (time limit or signal) is
honoured while clasp searches.  A rebuild of the Control is simply a new
:class:`Grounder`.
"""
from __future__ import annotations

import contextlib
import os
import sys
import threading
import time
from dataclasses import dataclass, field
from typing import Any, Callable, Dict, Iterator, List, Optional, Sequence, Set, Tuple

import clingo
import clingo.ast
from clingo.symbol import Symbol

from .instance import Instance

HERE = os.path.dirname(os.path.abspath(__file__))
#: the encodings (in the order main.lp includes them): package data of a wheel, else the checkout's encodings/
ENCODING_DIR = next(d for d in (os.path.join(HERE, "encodings"), os.path.join(HERE, "..", "encodings")) if os.path.isdir(d))
ENCODINGS = [os.path.join(ENCODING_DIR, name)
             for name in ("input.lp", "agent.lp", "conflict.lp", "strategy.lp", "output.lp")]
RETIME_ENCODING = os.path.join(ENCODING_DIR, "retime.lp")


class Stopped(Exception):
    """The time limit or a signal stopped the run."""


class OutOfMemory(Stopped):
    """clingo (or Python) ran out of memory: the run stops as for a signal (exit 33)."""


#: clasp's core-guided optimisation with its disjoint-core preprocessing
#: (presumably because most collisions of step 3c are independent of each
#: other): it cut the crowded room20x20 streams by 27 % (eleven
#: KRR-SU MAPF_benchmarks streams, 293 s against 214 s side by side, soc
#: 8,734 against 8,625); elsewhere within 2 % (README "The method", item 3)
CORE_GUIDED = "usc,oll,disjoint"


def out_of_memory(err: BaseException) -> bool:
    """Whether an error is clingo (or Python) running out of memory."""
    return isinstance(err, MemoryError) or any(
        text in str(err) for text in ("bad_alloc", "Resource temporarily unavailable", "out of memory"))


@contextlib.contextmanager
def clingo_call(stopper: "Stopper") -> Iterator[None]:
    """Around a grounding or solve call: clingo out of memory is :class:`OutOfMemory`,
    and clingo's own signal handler interrupting the call is a stop."""
    try:
        yield
    except (MemoryError, RuntimeError) as err:
        if out_of_memory(err):
            raise OutOfMemory(str(err)) from None
        if "stopped by signal" not in str(err):
            raise
        stopper.flag = True
        raise Stopped() from None


class Stopper:
    """A time limit and a stop flag (set by a signal handler), checked everywhere."""

    def __init__(self, time_limit: Optional[float] = None) -> None:
        self.started = time.monotonic()
        self.deadline = None if time_limit is None else self.started + time_limit
        self.flag = False
        #: waiting for input (online mode): a signal then ends the wait at once
        self.idle = False

    def limit(self, time_limit: Optional[float]) -> None:
        """Set the time limit, counted from the start."""
        self.deadline = None if time_limit is None else self.started + time_limit

    def requested(self) -> bool:
        """Whether the run should stop now."""
        return self.flag or (self.deadline is not None and time.monotonic() > self.deadline)

    def check(self) -> None:
        """Raise :class:`Stopped` if the run should stop."""
        if self.requested():
            raise Stopped()


@dataclass
class Outcome:
    """What one solve call returned."""

    sat: Optional[bool]
    atoms: List[Symbol] = field(default_factory=list)
    proven: bool = False
    cost: List[int] = field(default_factory=list)
    #: the clingo-dl assignment of the model (retime tier): variable -> value
    dl: Dict[str, int] = field(default_factory=dict)
    #: the lower bound of each priority level proven in the call (clasp's ``summary.lower``)
    lower: List[int] = field(default_factory=list)
    #: a stop ended the (anytime) call: ``atoms`` are the best model so far
    stopped: bool = False
    #: an unsatisfiable :meth:`Grounder.core` call: the assumed atoms that together have no model
    core: List[Symbol] = field(default_factory=list)
    _texts: Tuple[Optional[List[Symbol]], List[str]] = field(default=(None, []), repr=False, compare=False)

    @property
    def texts(self) -> List[str]:
        """``str`` of each of ``atoms`` (computed once per model).

        A Symbol's name, arguments and numbers cost a foreign call each; one
        call for its text, read in Python, is cheaper (measured on warehouse
        100: 285,000 name and 135,000 argument calls, 1.6 s, reading models).
        """
        if self._texts[0] is not self.atoms:
            self._texts = (self.atoms, [str(sym) for sym in self.atoms])
        return self._texts[1]

    def set_texts(self, texts: List[str]) -> None:
        """Give the model as the text of its atoms only (a Control in another
        process: :mod:`dmapf.worker`); ``atoms`` stays empty."""
        self.atoms = []
        self._texts = (self.atoms, texts)

    def replanned(self) -> Set[int]:
        """The slots replanned in the model (``replan/1``)."""
        return {int(text[7:-1]) for text in self.texts if text.startswith("replan(")}


def graph_facts(inst: Instance) -> str:
    """The graph and makespan of an instance as facts (input.lp derives the rest).

    Written once per instance and kept on it: every rebuild grounds them
    again (measured: 80 ms to write for the warehouse, 74 rebuilds on the
    1000-arrival stream).
    """
    key = (inst.makespan, inst.grid, len(inst.obstacles), len(inst.vertices))
    kept = getattr(inst, "_graph_facts", None)
    if kept is not None and kept[0] == key:
        return kept[1]
    lines = [f"makespan({inst.makespan})."]
    if inst.grid is not None:
        lines.append(f"grid({inst.grid[0]},{inst.grid[1]}).")
        lines.extend(f"obstacle({v})." for v in sorted(inst.obstacles))
    else:
        lines.extend(f"vertex({v})." for v in inst.vertices)
        lines.extend(f"edge({u},{v})." for u in inst.vertices for v in inst.adj[u])
    text = "\n".join(lines)
    inst._graph_facts = (key, text)  # type: ignore[attr-defined]
    return text


def load_dl_theory(ctl: clingo.Control) -> Any:
    """Register clingo-dl with ``ctl`` and add encodings/retime.lp, rewritten."""
    from clingodl import ClingoDLTheory
    theory = ClingoDLTheory()
    theory.register(ctl)
    with clingo.ast.ProgramBuilder(ctl) as builder:
        clingo.ast.parse_files([RETIME_ENCODING], lambda stm: theory.rewrite_ast(stm, builder.add))
    return theory


#: Grounders whose Control a stop left grounding: kept alive, as freeing a
#: Control while gringo works in it would crash the process
_ABANDONED: List["Grounder"] = []


def exit_if_left_running(code: int) -> None:
    """End the process now (its result printed and written) if a stop left
    gringo grounding in some Control: freeing that Control, as clingo_main or
    the interpreter's exit would, crashes the process."""
    if any(g.abandoned for g in _ABANDONED):
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(code)


Leaf = Tuple[Tuple[Any, ...], str]
#: clasp's seed unless ``--seed`` changes it
DEFAULT_SEED = "1"


def _leaves(conf: clingo.Configuration, path: Tuple[Any, ...] = ()) -> Iterator[Leaf]:
    """Every (path, value) of a configuration; arrays (``solver``) by index."""
    for key in conf.keys or ():
        value = getattr(conf, key)
        if not isinstance(value, clingo.Configuration):
            yield path + (key,), value
        elif len(value) > 0:
            for i in range(len(value)):
                yield from _leaves(value[i], path + (key, i))
        else:
            yield from _leaves(value, path + (key,))


def _at(conf: Any, path: Sequence[Any]) -> Any:
    """The configuration node at ``path``."""
    for step in path:
        conf = conf[step] if isinstance(step, int) else getattr(conf, step)
    return conf


Settings = Dict[Tuple[Any, ...], str]


def settings(ctl: clingo.Control) -> Settings:
    """The configuration entries of ``ctl`` (first solver) that differ from
    clingo's defaults: what the user's clingo options changed."""
    plain = clingo.Control(["--warn=none"])  # kept alive while its configuration is read
    default = dict(_leaves(plain.configuration))
    return {path: value for path, value in _leaves(ctl.configuration)
            if all(p == 0 for p in path if isinstance(p, int))
            and value is not None and default.get(path) != value}


def provenance(changed: Settings) -> Tuple[str, Dict[str, str]]:
    """The solver's seed and the :func:`settings` ``changed`` by dotted name
    (``solver.rand_freq``), for ``meta/2``."""
    dotted = {".".join(str(p) for p in path if not isinstance(p, int)): value for path, value in changed.items()}
    return dotted.get("solver.seed", DEFAULT_SEED), dotted


def apply_settings(ctl: clingo.Control, changed: Settings) -> None:
    """Give a new Control the settings of an old one (a rebuild keeps the
    clingo options; threads beyond the first follow clingo's portfolio)."""
    for path, value in changed.items():
        owner = _at(ctl.configuration, [p for p in path[:-1] if not isinstance(p, int)])
        if getattr(owner, path[-1]) != value:
            setattr(owner, path[-1], value)


def add_up(total: Dict[str, Any], part: Dict[str, Any]) -> Dict[str, Any]:
    """Sum the numbers of two statistics trees (lists and strings are kept from ``part``)."""
    out = dict(total)
    for key, value in part.items():
        if isinstance(value, dict):
            out[key] = add_up(total.get(key, {}), value)
        elif isinstance(value, (int, float)):
            out[key] = total.get(key, 0) + value
        else:
            out[key] = value
    return out


class Externals:
    """The truth value of every external a Control's parts declared, as this
    process assigned it; a subclass passes each change on to its Control
    (:class:`Grounder` directly, :class:`dmapf.worker.ControlProcess` over a pipe)."""

    def __init__(self) -> None:
        self.externals: Dict[Symbol, bool] = {}

    def declare(self, sym: Symbol) -> None:
        """Record an external that a grounded part declared (false until assigned)."""
        self.externals[sym] = False
        self._declared(sym)

    def set(self, sym: Symbol, value: bool) -> None:
        """Assign an external, only if its value changes."""
        if self.externals.get(sym, False) != value:
            self._assign(sym, value)
            self.externals[sym] = value

    def release(self, sym: Symbol) -> None:
        """Release an external for good (it becomes false)."""
        if sym in self.externals:
            self._release(sym)
            del self.externals[sym]

    def _declared(self, sym: Symbol) -> None:
        """Tell the Control of a declared external (nothing to tell by default)."""

    def _assign(self, sym: Symbol, value: bool) -> None:
        raise NotImplementedError

    def _release(self, sym: Symbol) -> None:
        raise NotImplementedError


class Grounder(Externals):
    """One Control with the encodings and the graph grounded (``base``)."""

    def __init__(self, base: str, stopper: Stopper, retime: bool = False,
                 args: Sequence[str] = (), ctl: Optional[clingo.Control] = None,
                 like: Optional[Settings] = None) -> None:
        """``base``: the graph's facts (:func:`graph_facts`), grounded with the ``base`` part."""
        self.stopper = stopper
        #: a Control made by clingo's application (with its options), or a new
        #: one with ``args`` and the settings ``like`` of the Control it replaces
        self.ctl = ctl if ctl is not None else clingo.Control(["--warn=none", *args])
        if like:
            apply_settings(self.ctl, like)
        for path in ENCODINGS:
            self.ctl.load(path)
        self.theory = load_dl_theory(self.ctl) if retime else None
        self.nparts = 0
        Externals.__init__(self)
        #: a grounding a stop left running (gringo cannot be interrupted): the Control is not touched again
        self.busy: Optional[threading.Thread] = None
        self.ground_ms = 0
        self.solve_ms = 0
        self.solve_calls = 0
        self.ground(base, [("base", [])], check=False)  # a stop is seen by the run

    def settings(self) -> Settings:
        """This Control's clingo settings that differ from the defaults (a rebuild keeps them)."""
        return settings(self.ctl)

    def provenance(self) -> Tuple[str, Dict[str, str]]:
        """The solver's seed and the changed clingo options, for ``meta/2``."""
        return provenance(self.settings())

    def close(self) -> None:
        """Nothing to end: the Control is freed with this object (a rebuild)."""

    def statistics(self) -> Dict[str, Any]:
        """clasp's statistics of this Control summed over its solve calls, and
        the size of its program (empty unless ``--stats``)."""
        if self.abandoned or self.ctl.configuration.stats == "0" or not self.solve_calls:
            return {}
        stats = self.ctl.statistics
        return {"accu": stats["accu"], "problem": stats["problem"]["lp"]}

    @property
    def abandoned(self) -> bool:
        """Whether a stop left a grounding running in this Control."""
        return self.busy is not None and self.busy.is_alive()

    def ground(self, facts: str, parts: List[Tuple[str, Sequence[Symbol]]], check: bool = True) -> int:
        """Add ``facts`` as a fresh part and ground it with ``parts``; its number.

        gringo cannot be interrupted, so it grounds in a worker thread while
        this one watches the :class:`Stopper` (as :meth:`_solve` does): a
        stop during a long part raises :class:`Stopped` at once, and the
        part goes on in the background until the process exits (the run
        only writes its result after a stop; the Control is abandoned).
        """
        if check:
            self.stopper.check()
        self._usable()
        started = time.monotonic()
        number = self.nparts
        name = f"data_{number}"
        self.nparts += 1
        with clingo_call(self.stopper):
            self.ctl.add(name, [], facts)
            self._watched(lambda: self.ctl.ground([(name, [])] + list(parts)))
        if self.theory is not None:
            self.theory.prepare(self.ctl)
        self.ground_ms += int((time.monotonic() - started) * 1000)
        return number

    def _watched(self, call: Callable[[], None]) -> None:
        """Run ``call`` in a worker thread, polling the stopper every 50 ms."""
        failed: List[BaseException] = []

        def work() -> None:
            try:
                call()
            except BaseException as err:  # re-raised in the caller's thread
                failed.append(err)

        worker = threading.Thread(target=work, name="dmapf-ground", daemon=True)
        worker.start()
        worker.join(0.05)
        while worker.is_alive():
            if self.stopper.requested():
                self.busy = worker
                _ABANDONED.append(self)
                raise Stopped()
            worker.join(0.05)
        if failed:
            raise failed[0]

    def _named(self, literals: Sequence[int], assumptions: Sequence[Tuple[Symbol, bool]]) -> List[Symbol]:
        """The assumed atoms whose literals are in ``literals`` (a core)."""
        failed = set(literals)
        atoms = self.ctl.symbolic_atoms
        return [sym for sym, value in assumptions
                if value and sym in atoms and atoms[sym].literal in failed]

    def _usable(self) -> None:
        """Raise :class:`Stopped` if a stop left a grounding running in the Control."""
        if self.abandoned:
            raise Stopped()

    def _assign(self, sym: Symbol, value: bool) -> None:
        self._usable()
        self.ctl.assign_external(sym, value)

    def free(self, sym: Symbol) -> None:
        """Make an external free, so that solve assumptions can decide it.

        An external that is false (the default) is fixed: assuming it true
        would make every call unsatisfiable.  A free ``query(T)`` or
        ``limit(R,K)`` only adds constraints, so the solver leaves it
        false unless an assumption makes it true.
        """
        self._usable()
        self.ctl.assign_external(sym, None)

    def _release(self, sym: Symbol) -> None:
        self._usable()
        self.ctl.release_external(sym)

    def solve(self, assumptions: Sequence[Tuple[Symbol, bool]], optimize: bool,
              budget: Optional[int] = None, core: bool = False, anytime: bool = False) -> Outcome:
        """One solve call; ``budget`` bounds conflicts (deterministically).

        ``core``: optimise core-guided (clasp's ``usc``) in this call, which
        proves small optima (collision counts, changed agents) by lower bounds
        where branch and bound has to refute every better plan; with clasp's
        disjoint-core preprocessing (:data:`CORE_GUIDED`).  ``anytime``:
        a stop (time limit, signal) returns the best model found so far, with
        ``stopped`` set, instead of raising :class:`Stopped`.
        """
        self.stopper.check()
        self._usable()
        conf = self.ctl.configuration.solve
        conf.opt_mode = "opt" if optimize else "ignore"
        conf.solve_limit = str(budget) if budget else "umax,umax"
        strategy = self.ctl.configuration.solver.opt_strategy
        if core and optimize:
            self.ctl.configuration.solver.opt_strategy = CORE_GUIDED
        try:
            outcome = self._solve(assumptions, optimize, anytime)
            if core and optimize:
                outcome.lower = [int(x) for x in self.ctl.statistics["summary"].get("lower", [])]
            return outcome
        finally:
            if core and optimize:
                self.ctl.configuration.solver.opt_strategy = strategy

    def core(self, assumptions: Sequence[Tuple[Symbol, bool]], assumed: Sequence[Symbol]) -> Outcome:
        """A satisfiability call in which the true externals ``assumed`` are
        assumptions instead: if there is no model, ``core`` names those of
        ``assumptions`` and ``assumed`` that together have none (clasp's
        unsatisfiable core, not necessarily minimal)."""
        self.stopper.check()
        self._usable()
        self.ctl.configuration.solve.opt_mode = "ignore"
        self.ctl.configuration.solve.solve_limit = "umax,umax"
        for sym in assumed:
            self.ctl.assign_external(sym, None)
        try:
            return self._solve(list(assumptions) + [(sym, True) for sym in assumed], False, False, name_core=True)
        finally:
            for sym in assumed:
                self.ctl.assign_external(sym, self.externals.get(sym, False))

    def _solve(self, assumptions: Sequence[Tuple[Symbol, bool]], optimize: bool, anytime: bool,
               name_core: bool = False) -> Outcome:
        """The solve call of :meth:`solve` or :meth:`core`, with the configuration
        set (``name_core``: an unsatisfiable call names its failed assumptions)."""
        outcome = Outcome(sat=None)

        def on_model(model: clingo.Model) -> None:
            if self.theory is not None:
                self.theory.on_model(model)
                outcome.dl = {str(sym): value for sym, value in self.theory.assignment(model.thread_id)}
            outcome.atoms = model.symbols(shown=True)
            outcome.cost = list(model.cost)
            outcome.proven = model.optimality_proven

        started = time.monotonic()
        self.solve_calls += 1
        with clingo_call(self.stopper):
            with self.ctl.solve(assumptions=list(assumptions), on_model=on_model, async_=True) as handle:
                while not handle.wait(0.05):
                    if self.stopper.requested():
                        handle.cancel()
                        break
                res = handle.get()
                if name_core and res.unsatisfiable:
                    outcome.core = self._named(handle.core(), assumptions)
        self.solve_ms += int((time.monotonic() - started) * 1000)
        if res.interrupted and self.stopper.requested():
            if not anytime:
                raise Stopped()
            # the best model so far (sat None if there is none yet; the bound is read all the same)
            outcome.sat, outcome.proven, outcome.stopped = (True if outcome.atoms else None), False, True
            return outcome
        if res.satisfiable:
            outcome.sat = True
            outcome.proven = outcome.proven or res.exhausted or not optimize
        elif res.unsatisfiable:
            outcome.sat = False
        return outcome
