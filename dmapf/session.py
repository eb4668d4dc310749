"""The run's plumbing, shared by every step of the method: the Control.

:class:`Session` owns the one multi-shot Control (and rebuilds it when dead
parts pile up), the state, the record and the event log; it grounds slots
on demand (:meth:`Session.slots_for`), widens windows when a core says they
are too tight (:meth:`Session.widen`), commits plans as new plan versions
(:meth:`Session.commit`) and makes the solve calls that every step shares:
a plain one, the bounded sum-of-costs phase (:meth:`Session.quality`) and
the soft one of step 3c (:meth:`Session.solve_soft`).  The paper's steps
are in :mod:`dmapf.control`.
"""
from __future__ import annotations

import ctypes
from typing import Any, Dict, Iterable, List, Optional, Sequence, Set, Tuple, Union

import clingo
from clingo.symbol import Symbol

from dmapf.events import Event
from dmapf import worker
from dmapf.grounding import Grounder, Outcome, Settings, Stopper, add_up, graph_facts
from dmapf.instance import Instance
from dmapf.options import Options
from dmapf.parts import Parts, ext
from dmapf.report import EventLog, Record, names
from dmapf.state import Bound, Cells, State

Agent = Symbol
Assumptions = List[Tuple[Symbol, bool]]

#: rebuild the Control when more slots and plan versions than this exist,
#: or when more than REBUILD_DEAD exist beyond four per agent still moving
REBUILD_PARTS = 300
REBUILD_DEAD = 12
#: ... or when the released slots and dropped plan versions hold more than this
#: many positions and three times the cells of the current plans: clasp keeps
#: their variables, and every solve call pays about 0.15 us for each of the
#: some six per position (measured: an empty solve call took 415 ms with the
#: dead weight of 48 warehouse agents, 0.4 ms after a rebuild)
REBUILD_DEAD_WEIGHT = 20000


def release_memory() -> None:
    """Return freed heap pages to the OS (glibc), so a rebuild lowers the RSS."""
    try:
        ctypes.CDLL("libc.so.6").malloc_trim(0)
    except (OSError, AttributeError):  # not glibc: nothing to do
        pass


class Unsolvable(Exception):
    """No plan exists even when the whole conflict set is replanned."""


class Session:
    """The plumbing of a run: its Control (rebuildable), state, record and log."""

    def __init__(self, inst: Instance, opts: Options, stopper: Stopper, log: EventLog,
                 args: Sequence[str] = (), ctl: Optional[clingo.Control] = None) -> None:
        self.inst, self.opts, self.stopper, self.log, self.args = inst, opts, stopper, log, list(args)
        self._ctl = ctl
        self.state = State(inst, opts.horizon, vanish=opts.on_goal == "vanish")
        self.record = Record()
        #: the events not yet processed, by time (a stopped run cuts the plans they invalidate)
        self.pending: Dict[int, Event] = {}
        self.spent = {"ground_ms": 0, "solve_ms": 0, "solve_calls": 0}
        #: clasp's statistics of the Controls a rebuild freed; their clingo settings
        self.spent_stats: Dict[str, Any] = {}
        self.settings: Settings = {}
        self.parts = self.fresh_parts()
        #: the bound every batch and event starts at once the batches of the
        #: initial team found the map crowded (:meth:`Strategies.plan_team`)
        self.opening: Optional[Bound] = None
        self.bound = self.first_bound()
        #: agents whose windows grew beyond the event's bound (an unsatisfiable core)
        self.wider: Dict[Agent, Bound] = {}
        #: each agent's plan before the current event changed it
        self.journal: Dict[Agent, Optional[Cells]] = {}
        #: the plans of the event's delayed or displaced agents before it
        self.deviated: Dict[Agent, Cells] = {}
        #: inserting the initial team batch by batch (nothing has executed yet)
        self.building = False
        #: whether a window grew since the event, batch or phase began
        #: (:meth:`widen`; :meth:`start_bound` resets it)
        self.widened = False

    # -- plumbing ---------------------------------------------------------------
    def fresh_parts(self, epoch: int = 0, rebuilt: bool = False) -> Parts:
        """A new Control with the graph grounded, and no parts yet; its times count
        from ``epoch`` (the retime tier's facts and difference variables use
        absolute times: always 0 there).  A rebuilt Control runs in a process
        of its own unless ``--control-process no`` (:mod:`dmapf.worker`)."""
        retime = self.opts.strategy == "retime"
        base = graph_facts(self.inst)
        grounder: Optional[Union[Grounder, worker.ControlProcess]] = None
        if rebuilt and self.opts.control_process == "yes" and worker.available():
            try:
                grounder = worker.ControlProcess(base, self.stopper, retime=retime, args=self.args,
                                                 like=self.settings)
            except OSError as err:  # no process to be had (a process limit, no file descriptors)
                self.log.add("rebuild", epoch, f"t={epoch}: no process for the Control ({err}): it stays in this one")
        if grounder is None:
            grounder = Grounder(base, self.stopper, retime=retime, args=self.args, ctl=self._ctl,
                                like=self.settings)
        self._ctl = None  # a rebuild makes a new Control with the same clingo settings
        return Parts(grounder, self.state, vanish=self.opts.on_goal == "vanish", epoch=0 if retime else epoch)

    def worth_rebuilding(self, t: int) -> bool:
        """Whether the Control carries so many parts nobody can use any more
        (agents that left, vanished or arrived; slots of finished events, also
        between the batches of the initial team) that a fresh one is cheaper."""
        size = self.parts.size
        if size > REBUILD_PARTS:
            return True
        if self.parts.dead > REBUILD_DEAD_WEIGHT and self.parts.dead > 3 * self.parts.live:
            return True
        moving = sum(1 for cells in self.state.plan.values() if cells and max(cells) > t)
        return size > 4 * moving + REBUILD_DEAD

    def rebuild(self, t: int) -> None:
        """Start a fresh Control from the frozen state at ``t``.

        clingo never frees ground atoms, so over a long stream every solve
        call would carry all earlier slots.  When too many slots and plan
        versions exist (:meth:`worth_rebuilding`), the Control is rebuilt from the graph
        and the current plans (as fixed plan versions); this counts as one
        Control for the contract.
        """
        g = self.parts.g
        for key, value in (("ground_ms", g.ground_ms), ("solve_ms", g.solve_ms), ("solve_calls", g.solve_calls)):
            self.spent[key] += value
        self.spent_stats = add_up(self.spent_stats, g.statistics())
        self.settings = g.settings()
        g.close()
        del g
        self.parts = self.fresh_parts(t, rebuilt=True)  # the old Control is freed here
        release_memory()
        self.parts.restore({a: {tt: v for tt, v in self.state.plan[a].items() if tt >= t}
                            for a in sorted(self.state.plan)})
        self.record.metrics["rebuilds"] += 1
        self.log.add("rebuild", t, f"t={t}: rebuilt the Control from the frozen state "
                                   f"({len(self.parts.holds)} plans)")

    def first_bound(self) -> Bound:
        """The detour bound of ``--slack`` and ``--corridor``, the first rung."""
        slack = self.opts.slack
        return Bound(slack, None if slack is None else self.opts.corridor)

    def opening_bound(self) -> Bound:
        """The bound every batch and event starts at: the first bound, or one rung
        wider once the batches of the initial team found the map crowded."""
        return self.first_bound() if self.opening is None else self.opening

    def opening_note(self, why: str) -> str:
        """What a batch's or event's log line adds when its windows start at a
        wider opening bound (``why``), else nothing."""
        return f" (windows from detour bound {self.opening}: {why})" if self.opening is not None else ""

    def start_bound(self) -> None:
        """Every window of a new event (or batch, or phase) starts at the opening bound."""
        self.bound = self.opening_bound()
        self.wider = {}
        self.widened = False

    def bound_of(self, agent: Agent) -> Bound:
        """The bound of ``agent``'s window: the event's, or its own if that grew further."""
        own = self.wider.get(agent)
        return self.bound if own is None or self.bound.covers(own) else own

    def widen(self, why: str, t: int, agents: Sequence[Agent] = ()) -> None:
        """Grow the bound of ``agents`` (an unsatisfiable core: the others'
        windows cannot help), or of the whole event if none of them can grow
        (raise if it is already full).

        All of them at once: growing only the tightest first took 84 s
        instead of 32 s on KRR-SU's room20x20 (Instance1, input1), the
        expansion cycling through more rounds.  But none to ``full`` while
        another can still grow within a bound (on the warehouse with 200
        agents and 20 joining, an agent of a core grew to ``full`` though the
        other's wider window was what the plan needed: the event took 194 s).
        """
        grown = [a for a in agents if not self.bound_of(a).full]
        # `full` is the last resort (on a large map one such slot takes a
        # minute to ground): while others of the core can still grow within
        # a bound, only they do
        grown = [a for a in grown if not self.bound_of(a).grow().full] or grown
        self.widened = True
        if grown:
            for a in grown:  # at once as wide as another plan passing its goal needs
                self.wider[a] = self.bound_of(a).grow_to(self.state.goal_wait(a, t))
            self.log.add("bound", t, f"{why}: detour bound of {names(grown)} now "
                                     f"{', '.join(sorted({str(self.wider[a]) for a in grown}))}")
            return
        if self.bound.full:
            raise Unsolvable(why)
        self.bound = self.bound.grow()
        self.log.add("bound", t, f"{why}: detour bound now {self.bound}")

    def slots_for(self, agents: Iterable[Agent], t: int) -> Dict[Agent, int]:
        """Slots (grounded on demand) of ``agents`` at event time ``t``."""
        out: Dict[Agent, int] = {}
        for a in agents:
            p = self.parts.slot(a, t, self.bound_of(a))
            if p is None:
                raise Unsolvable(a)
            out[a] = p
        return out

    def commit(self, agent: Agent, t: int, cells: Cells, fixed: bool = True, replanned: bool = True,
               ground: bool = True) -> None:
        """Make ``cells`` the agent's plan from ``t`` (journalled for undo; without
        ``ground``, when the run stops, only the state's plan)."""
        self.journal.setdefault(agent, self.state.plan.get(agent))
        if ground:
            self.parts.commit(agent, t, cells, fixed)
        else:
            self.state.plan[agent] = {**{tt: v for tt, v in self.state.plan.get(agent, {}).items() if tt < t},
                                      **cells}
        if replanned:  # (a joiner waiting at the entrance is planned from its entry)
            self.state.planned_at[agent] = max(t, self.state.entry.get(agent, t))

    def solve(self, assumptions: Assumptions, optimize: bool = False, budget: Optional[int] = None,
              core: bool = False, anytime: bool = False) -> Outcome:
        """One solve call of the Control (``core``: core-guided, ``anytime``: see
        :meth:`dmapf.grounding.Grounder.solve`)."""
        return self.parts.g.solve(assumptions, optimize, budget, core, anytime)

    @staticmethod
    def replanning(slots: Dict[Agent, int], replanned: Iterable[Agent], kept: Iterable[Agent] = ()) -> Assumptions:
        """Assume ``replan(P)`` for ``replanned`` and its negation for ``kept``."""
        return ([(ext("replan", slots[a]), True) for a in replanned] +
                [(ext("replan", slots[a]), False) for a in kept])

    def quality(self, t: int, assumptions: Assumptions, first: Outcome, core: bool = False) -> Outcome:
        """The bounded sum-of-costs phase (``--quality soc``), replanned set fixed
        (``core``: core-guided, within the ``--expand-budget``)."""
        if self.opts.quality != "soc":
            self.record.all_proven = False
            return first
        budget = self.opts.expand_budget if core else self.opts.soc_budget
        best = self.solve(assumptions, optimize=True, budget=budget, core=core)
        if not best.sat:
            return first
        self.record.all_proven = self.record.all_proven and best.proven
        self.log.add("soc", t, f"  sum-of-costs phase: cost {best.cost}, "
                               f"{'optimal' if best.proven else 'budget reached'}")
        return best

    def smaller_core(self, assume: Assumptions, slots: List[int]) -> List[Symbol]:
        """An unsatisfiable core over the ``candidate(P)`` of ``slots``, shrunk
        by deleting one slot at a time while the rest stays unsatisfiable.

        clasp's core is not minimal: on the warehouse with 200 agents, one
        batch's core named 9 agents while two of them blocked each other, and
        growing all 9 windows to the widest bound before the plan existed took
        100 s.  A slot left out of a check is no candidate there.
        """
        found = self.parts.g.core(assume, [ext("candidate", p) for p in slots]).core
        core = sorted({sym.arguments[0].number for sym in found} & set(slots))
        if len(core) <= 1:
            return found
        for p in list(core):
            if len(core) == 1:
                break
            if p not in core:  # an earlier check's core already left it out
                continue
            trial = [q for q in core if q != p]
            out = self.check_without(assume, slots, trial)
            if out is not None:
                core = [q for q in trial if q in out]
        return [ext("candidate", p) for p in core]

    def check_without(self, assume: Assumptions, slots: List[int], trial: List[int]) -> Optional[Set[int]]:
        """Whether only the slots of ``trial`` (of ``slots``) have no plan together:
        the slots of their core if so (all of them if the core names none), else ``None``."""
        others = [ext("candidate", q) for q in slots if q not in trial]
        for sym in others:
            self.parts.g.set(sym, False)
        try:
            mine = [(sym, value) for sym, value in assume if sym.arguments[0].number in trial]
            out = self.parts.g.core(mine, [ext("candidate", q) for q in trial])
        finally:
            for sym in others:
                self.parts.g.set(sym, True)
        if out.sat is not False:
            return None
        return ({sym.arguments[0].number for sym in out.core} & set(trial)) or set(trial)

    def solve_soft(self, slots: Dict[Agent, int], agents: List[Agent], nc: List[Agent],
                   kept: Sequence[Agent] = (), prefer: Sequence[Agent] = ()) -> Outcome:
        """Replan ``agents`` with collisions against ``nc`` as weak constraints
        (``kept`` slots follow their current plans: a delayed or displaced agent's
        forced plan, whose collisions count the same way).

        The agents of ``prefer`` (existing agents of C, ``--keep current``) may
        keep the plan they had when the event began: their ``replan`` is left
        to the solver and costs 1 at the level below the collisions (``penalize``).

        The optimisation of step 3c, also the retime tier's tentative plans;
        bounded by ``--expand-budget`` conflicts.  The optimisation is
        core-guided (measured on 16x16 grids with 70 + 8 agents: 4 s instead
        of 49 s of solving, every optimum proven); a core-guided search finds
        no plan before its optimum, so if the budget runs out first, branch
        and bound gives its best plan within the budget.  If that finds none
        either, one call without the bound decides: a budget never turns
        into a claim of unsolvability.
        """
        self.parts.activate(slots, nc, origin=bool(prefer))
        soft = ext("soft")
        switches = [soft] + [ext("penalize", slots[a]) for a in prefer]
        for sym in switches:
            self.parts.g.set(sym, True)
        assume = self.replanning(slots, [a for a in agents if a not in prefer], kept)
        try:
            best = self.solve(assume, optimize=True, budget=self.opts.expand_budget, core=True)
            if best.sat is None:
                self.record.all_proven = False
                best = self.solve(assume, optimize=True, budget=self.opts.expand_budget)
            if best.sat is None:
                best = self.solve(assume)
                # a plan, not an optimum: its collisions prove nothing (step 3a then asks directly)
                best.proven = best.proven and not best.sat
            if best.sat is False:  # which agents' windows are too tight: the slots of a core
                best.core = self.smaller_core(assume, list(slots.values()))
            return best
        finally:
            for sym in switches:
                self.parts.g.set(sym, False)
