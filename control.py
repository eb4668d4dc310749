"""control.py -- the conflict-resolution method of dmapf, step by step.

Atiq, Patoglu and Erdem, "Dynamic Multi-Agent Path Finding based on Conflict
Resolution using Answer Set Programming" (ICLP 2020).  When new agents
arrive (or a change invalidates plans), at event time t:

1. :meth:`Method.step1`: plan the new agents with every other plan fixed;
   if that works, nothing else changes.
2. Otherwise the new agents form the conflict set C; everyone else is NC.
3. a. :meth:`Method.subset`: find a minimum subset S of C whose replanning
      resolves all conflicts (the size k grows through solve assumptions);
   b. stop if found;
   c. else :meth:`Method.expand`: replan all of C with collisions against
      NC as weak constraints; the NC agents hit join C, the collision-free
      C agents move to NC with their new plans.

:meth:`Method.resolve` is that loop; :meth:`Method.replan_all`,
:meth:`Method.min_change` and :meth:`Method.retime` are the other
strategies, :meth:`Method.plan_team` plans the initial team (batch by batch
with the method itself, or jointly), and :meth:`Method.process` is one
event.  The solving is in ``encodings/``; the grounding bookkeeping in
:mod:`dmapf.parts`, the state in :mod:`dmapf.state`, the events in
:mod:`dmapf.events`, the reporting in :mod:`dmapf.report`; the command
line and the library API in :mod:`dmapf.app`.
"""
from __future__ import annotations

import ctypes
import itertools
import time
from typing import Any, Dict, Iterable, List, Optional, Sequence, Set, Tuple

import clingo
from clingo.symbol import Number, Symbol

from dmapf import retime as retiming
from dmapf.conflicts import collisions
from dmapf.events import Event, cuts, of_instance
from dmapf.grounding import Grounder, OutOfMemory, Outcome, Settings, Stopped, Stopper, add_up, settings
from dmapf.instance import InputError, Instance
from dmapf.options import EXIT_INTERRUPTED, EXIT_MEMORY, EXIT_OPTIMAL, EXIT_SOLVED, EXIT_UNSAT, STRATEGIES, Options  # noqa: F401
from dmapf.parts import Parts, ext
from dmapf.report import EventLog, Record, names, result
from dmapf.result import Result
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
#: how often an event retries with its joiners entering later (``--on-occupied wait``)
ENTRY_RETRIES = 4


def release_memory() -> None:
    """Return freed heap pages to the OS (glibc), so a rebuild lowers the RSS."""
    try:
        ctypes.CDLL("libc.so.6").malloc_trim(0)
    except (OSError, AttributeError):  # not glibc: nothing to do
        pass


class Unsolvable(Exception):
    """No plan exists even when the whole conflict set is replanned."""


class Base:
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
        self.bound = self.first_bound()
        #: agents whose windows grew beyond the event's bound (an unsatisfiable core)
        self.wider: Dict[Agent, Bound] = {}
        #: each agent's plan before the current event changed it
        self.journal: Dict[Agent, Optional[Cells]] = {}
        #: the plans of the event's delayed or displaced agents before it
        self.deviated: Dict[Agent, Cells] = {}
        #: inserting the initial team batch by batch (nothing has executed yet)
        self.building = False

    # -- plumbing ---------------------------------------------------------------
    def fresh_parts(self, epoch: int = 0) -> Parts:
        """A new Control with the graph grounded, and no parts yet; its times count
        from ``epoch`` (the retime tier's facts and difference variables use
        absolute times: always 0 there)."""
        retime = self.opts.strategy == "retime"
        grounder = Grounder(self.inst, self.stopper, retime=retime, args=self.args, ctl=self._ctl,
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
        self.settings = settings(g.ctl)
        del g
        self.parts = self.fresh_parts(t)  # the old Control is freed here
        release_memory()
        for a in sorted(self.state.plan):
            future = {tt: v for tt, v in self.state.plan[a].items() if tt >= t}
            if future:
                self.parts.commit(a, t, future)
        self.record.metrics["rebuilds"] += 1
        self.log.add("rebuild", t, f"t={t}: rebuilt the Control from the frozen state "
                                   f"({len(self.parts.holds)} plans)")

    def first_bound(self) -> Bound:
        """The detour bound every event starts with."""
        slack = self.opts.slack
        return Bound(slack, None if slack is None else self.opts.corridor)

    def start_bound(self) -> None:
        """Every window of a new event (or phase) starts at the first bound."""
        self.bound = self.first_bound()
        self.wider = {}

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
        expansion cycling through more rounds.
        """
        grown = [a for a in agents if not self.bound_of(a).full]
        if grown:
            for a in grown:
                self.wider[a] = self.bound_of(a).grow()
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

    def quality(self, t: int, assumptions: Assumptions, first: Outcome) -> Outcome:
        """The bounded sum-of-costs phase (``--quality soc``), replanned set fixed."""
        if self.opts.quality != "soc":
            self.record.all_proven = False
            return first
        best = self.solve(assumptions, optimize=True, budget=self.opts.soc_budget)
        if not best.sat:
            return first
        self.record.all_proven = self.record.all_proven and best.proven
        self.log.add("soc", t, f"  sum-of-costs phase: cost {best.cost}, "
                               f"{'optimal' if best.proven else 'budget reached'}")
        return best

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
            if best.sat is False:  # which agents' windows are too tight: the slots of a core
                best.core = self.parts.g.core(assume, [ext("candidate", p) for p in slots.values()]).core
            return best
        finally:
            for sym in switches:
                self.parts.g.set(sym, False)



class Steps(Base):
    """The paper's steps: step 1, expansion (3c), subset search (3a), and their loop."""

    def step1(self, t: int, initial: List[Agent], nc: List[Agent], kept: Sequence[Agent] = ()) -> bool:
        """Step 1: plan ``initial`` with every other plan fixed (``kept``: the
        forced plans of delayed or displaced agents, checked as they are)."""
        slots = self.slots_for(list(initial) + list(kept), t)
        self.parts.activate(slots, nc)
        assume = self.replanning(slots, initial, kept)
        # with --quality soc, one optimising call both decides step 1 and
        # runs the soc phase (a second call cost about 20 ms per event)
        soc = self.opts.quality == "soc"
        first = self.solve(assume, optimize=soc, budget=self.opts.soc_budget if soc else None)
        if soc and first.sat is None:  # the budget ran out before any plan: decide without it
            first, soc = self.solve(assume), False
        forced = f", the forced plans of {names(kept)} kept" if kept else ""
        self.log.add("step1", t, f"step 1: plan {names(initial)} with all other plans fixed{forced}: "
                                 f"{'SAT' if first.sat else 'UNSAT'}", conflict=tuple(initial),
                     nc=len(nc), sat=first.sat)
        if not first.sat:
            return False
        if soc:
            self.record.all_proven = self.record.all_proven and first.proven
            self.log.add("soc", t, f"  sum-of-costs phase: cost {first.cost}, "
                                   f"{'optimal' if first.proven else 'budget reached'}")
            best = first
        else:
            best = self.quality(t, assume, first)
        plans = self.parts.extract(best, slots)
        for a in initial:
            self.commit(a, t, plans[a])
        return True

    def expand(self, t: int, conflict: List[Agent], nc: List[Agent],
               kept: Sequence[Agent] = ()) -> Tuple[List[Agent], bool]:
        """Step 3c: replan all of C, collisions with NC as weak constraints.

        The model's own ``hit``/``hit_h`` atoms say who collided: the NC
        agents hit join C, the collision-free C agents move to NC.  Returns
        the new C and whether no collision was left (the event is solved).
        ``kept`` agents of C (delayed or displaced) keep their forced plans:
        these are their tentative plans, as the others' are this optimum.
        """
        while True:
            slots = self.slots_for(conflict, t)
            best = self.solve_soft(slots, [a for a in conflict if a not in kept], nc, kept,
                                   self.preferred(conflict, kept))
            if best.sat:
                break
            if kept:  # a forced plan that cannot be kept at all (it misses its goal): replan it
                kept = ()
                continue
            failed = {sym.arguments[0].number for sym in best.core}  # candidate(P) or replan(P)
            self.widen(f"step 3c: C={names(conflict)} cannot be planned together", t,
                       [a for a in conflict if slots[a] in failed])
        self.record.all_proven = self.record.all_proven and best.proven
        self.record.metrics["expansions"] += 1
        plans = self.parts.extract(best, slots)
        replanned = {sym.arguments[0].number for sym in best.atoms if sym.name == "replan"}
        collided, hit = self.parts.hits(best, slots)
        free = [a for a in conflict if a not in collided]
        self.log.add("expand", t, f"step 3c: replan C={names(conflict)} against NC: "
                                  f"{best.cost[0] if best.cost else 0} collisions; NC agents hit {names(hit)} "
                                  f"join C; collision-free {names(free)} move to NC",
                     conflict=tuple(conflict), nc=len(nc), sat=True, subset=tuple(sorted(hit)))
        for a in conflict:
            self.commit(a, t, plans[a], fixed=a not in collided, replanned=slots[a] in replanned)
        if not hit:
            return [], True
        conflict = sorted(collided) + sorted(a for a in hit if a not in collided)
        self.record.bump("conflict_set", len(conflict))
        return conflict, False

    def preferred(self, conflict: List[Agent], kept: Sequence[Agent]) -> List[Agent]:
        """The agents of C whose plan before the event step 3c prefers (``--keep
        current``): every existing one, except those with forced plans (``kept``)."""
        if self.opts.keep != "current":
            return []
        return [a for a in conflict if a not in kept and a in self.parts.version
                and self.journal.get(a, self.state.plan.get(a)) is not None]

    def settle(self, t: int, initial: List[Agent]) -> None:
        """``--keep current``, once the event is solved: the fewest of its changed
        existing agents that need their new plans; the others get back the plan
        they had when the event began.

        One core-guided call over ``initial`` and the changed agents, every
        other plan fixed and collisions hard: a changed agent that is not
        replanned follows its version from before the event, and replanning
        it costs 1 (``penalize``).  The current plans are a model, so this
        only ever returns agents to their plans; a budget that runs out keeps them.

        The batches of the initial team skip it: nothing has executed yet, so no
        plan there is worth keeping for its own sake (measured on the warehouse
        with 100 agents: 2-3 s of every batch that needed the conflict resolution).
        """
        if self.building:
            return
        moved = [a for a in self.preferred(list(self.journal), list(self.deviated))
                 if a not in initial and self.journal[a] != self.state.plan.get(a)]
        if not moved:
            return
        agents = list(initial) + moved
        # every slot of the first bound (a window always holds its agent's current
        # plan): mostly those of step 1 and 3c again, where the event's bound
        # would ground them anew (measured: 20 joiners into 100 on
        # random-32-32-10, the settle step took 6.0 s with them, 0.9 s without)
        wide, self.bound, wider, self.wider = self.bound, self.first_bound(), self.wider, {}
        try:
            slots = self.slots_for(agents, t)
        finally:
            self.bound, self.wider = wide, wider
        self.parts.activate(slots, [a for a in self.state.present(t) if a not in agents], origin=True)
        # with --quality soc the same call minimises the sum of costs below the changes
        switches = [ext("changes_only")] if self.opts.quality != "soc" else []
        switches += [ext("penalize", slots[a]) for a in moved]
        for sym in switches:
            self.parts.g.set(sym, True)
        try:
            best = self.solve(self.replanning(slots, initial), optimize=True, budget=self.opts.expand_budget, core=True)
        finally:
            for sym in switches:
                self.parts.g.set(sym, False)
        self.record.all_proven = self.record.all_proven and best.proven
        replanned = {sym.arguments[0].number for sym in best.atoms if sym.name == "replan"}
        back = [a for a in moved if slots[a] not in replanned] if best.sat else []
        self.log.add("settle", t, f"  settle: of the changed {names(moved)}, {names(back)} get back their plans "
                                  f"before the event{'' if best.sat else ' (no answer within the budget)'}",
                     conflict=tuple(moved), subset=tuple(back), sat=best.sat)
        if not best.sat or not back:
            return
        chosen = [a for a in agents if a not in back]
        plans = self.parts.extract(best, slots)
        for a in agents:
            self.commit(a, t, plans[a], replanned=a in chosen)

    def subset(self, t: int, conflict: List[Agent], nc: List[Agent]) -> bool:
        """Step 3a: a minimum subset S of C whose replanning resolves all conflicts."""
        slots = self.slots_for(conflict, t)
        self.parts.activate(slots, nc)
        full = self.solve([])
        self.log.add("subset", t, f"step 3a: C={names(conflict)} NC has {len(nc)} agents; "
                                  f"replanning all of C: {'SAT' if full.sat else 'UNSAT'}",
                     conflict=tuple(conflict), nc=len(nc), sat=full.sat,
                     plans=self.snapshot())
        if not full.sat:
            if full.sat is None:
                raise Stopped()
            return False
        r = self.parts.budget(slots.values())
        chosen: Optional[List[Agent]] = None
        try:
            for k in range(1, len(conflict) + 1):
                chosen = self.subsets_of_size(t, slots, conflict, k, r)
                if chosen is not None:
                    break
        finally:
            self.parts.release_round(r)
        assert chosen is not None  # k = |C| was satisfiable
        keep = [a for a in conflict if a not in chosen]
        assume = self.replanning(slots, chosen, keep)
        plans = self.parts.extract(self.quality(t, assume, self.solve(assume)), slots)
        for a in conflict:
            self.commit(a, t, plans[a], replanned=a in chosen)
        self.record.bump("subset", len(chosen))
        self.record.bump("conflict_set", len(conflict))
        self.log.add("chosen", t, f"  S={names(chosen)} (|S|={len(chosen)}) resolves all conflicts",
                     conflict=tuple(conflict), subset=tuple(chosen), k=len(chosen), sat=True)
        return True

    def subsets_of_size(self, t: int, slots: Dict[Agent, int], conflict: List[Agent], k: int,
                        r: int) -> Optional[List[Agent]]:
        """Replan k agents of C: one call with ``limit(r,k)`` (the solver picks
        which), or, for ``enumerate``, one call per subset as in the paper."""
        if self.opts.strategy != "enumerate":
            out = self.solve([(self.parts.limit(r, k), True)])
            self.log.add("size", t, f"  k={k}: {'SAT' if out.sat else 'UNSAT'}", k=k, sat=out.sat)
            if out.sat is None:
                raise Stopped()
            replanned = {sym.arguments[0].number for sym in out.atoms if sym.name == "replan"}
            return [a for a in conflict if slots[a] in replanned] if out.sat else None
        for chosen in itertools.combinations(conflict, k):
            self.record.metrics["subsets_tried"] += 1
            out = self.solve(self.replanning(slots, chosen, [a for a in conflict if a not in chosen]))
            self.log.add("size", t, f"  k={k}: S={names(chosen)}: {'SAT' if out.sat else 'UNSAT'}",
                         k=k, subset=tuple(chosen), sat=out.sat)
            if out.sat is None:
                raise Stopped()
            if out.sat:
                return list(chosen)
        return None

    def snapshot(self) -> Optional[Dict[Agent, Cells]]:
        """Every plan now, for the event log (only with ``Options.snapshots``)."""
        return {a: dict(c) for a, c in self.state.plan.items()} if self.opts.snapshots else None

    def resolve(self, t: int, initial: List[Agent], kept: Sequence[Agent] = ()) -> None:
        """Steps 1-3 of the method (strategies ``conflict`` and ``enumerate``).

        ``kept``: delayed or displaced agents; their forced plans are tentative
        (kept in step 1 and in the first expansion), and they are in C.
        """
        everyone = [a for a in self.state.present(t) if a not in initial] + initial
        if self.step1(t, initial, [a for a in everyone if a not in initial and a not in kept], kept):
            return
        conflict = list(initial) + [a for a in kept if a not in initial]
        seen: Set[frozenset] = set()
        while True:
            conflict, done = self.expand(t, conflict, [a for a in everyone if a not in conflict], kept)
            kept = ()
            if done or self.subset(t, conflict, [a for a in everyone if a not in conflict]):
                self.settle(t, initial)
                return
            state = frozenset((a, self.bound_of(a)) for a in conflict)
            if state in seen:  # the expansion cycles: the windows are too tight for C
                if all(self.bound_of(a).full for a in conflict):
                    self.log.add("cycle", t, "the expansion cycles: replanning everyone")
                    self.replan_all(t, everyone)
                    return
                self.widen("the expansion cycles", t, conflict)
            seen.add(state)



class Strategies(Steps):
    """The other strategies (baseline, global optimum, retime tier) and the initial team."""

    def replan_all(self, t: int, initial: List[Agent]) -> None:
        """The baseline: replan every agent present at ``t``."""
        everyone = [a for a in self.state.present(t) if a not in initial] + initial
        while True:
            slots = self.slots_for(everyone, t)
            self.parts.activate(slots, [])
            assume = self.replanning(slots, everyone)
            first = self.solve(assume)
            self.log.add("replan_all", t, f"replan-all of {len(everyone)} agents (detour bound {self.bound}): "
                                          f"{'SAT' if first.sat else 'UNSAT'}", sat=first.sat)
            if first.sat:
                break
            if first.sat is None:
                raise Stopped()
            self.widen("replan-all: no plan", t)
        plans = self.parts.extract(self.quality(t, assume, first), slots)
        for a in everyone:
            self.commit(a, t, plans[a])
        self.record.bump("conflict_set", len(everyone))
        self.record.bump("subset", len(everyone))

    def min_change(self, t: int, initial: List[Agent]) -> None:
        """One optimisation: the fewest existing agents whose plans change.

        It starts from the conflict method's plans (:meth:`resolve`): an
        upper bound, and a model inside windows of the first bound that also
        hold every agent's plan before the event, so no window has to grow.
        Not replanned means keeping the plan before the event.  The call is
        core-guided, so it proves lower bounds; the sum of costs follows in
        the bounded soc phase, the replanned set fixed.  Anytime: when the
        time limit or a signal stops it, the best plans so far are kept (the
        conflict method's if it found none better), with the bound
        (``changed_lb``, ``changed_proven`` 0), and the run stops.
        """
        self.resolve(t, initial)
        everyone = [a for a in self.state.present(t) if a not in initial] + initial
        existing = [a for a in everyone if a not in initial]
        self.start_bound()
        self.state.also = {a: self.journal[a] for a in existing if self.journal.get(a) is not None}
        try:
            slots = self.slots_for(everyone, t)
        finally:
            self.state.also = {}
        self.parts.activate(slots, [], origin=True)
        switches = [ext("changes_only")] + [ext("penalize", slots[a]) for a in existing]
        for sym in switches:
            self.parts.g.set(sym, True)
        try:
            best = self.solve(self.replanning(slots, initial), optimize=True, core=True, anytime=True)
        finally:
            for sym in switches:
                self.parts.g.set(sym, False)
        if best.sat:
            replanned = {sym.arguments[0].number for sym in best.atoms if sym.name == "replan"}
            chosen = [a for a in everyone if slots[a] in replanned]
            final = best
            if not best.stopped:
                final = self.quality(t, self.replanning(slots, chosen, [a for a in everyone if a not in chosen]),
                                     best)
            plans = self.parts.extract(final, slots)
            for a in everyone:
                self.commit(a, t, plans[a], replanned=a in chosen, ground=not best.stopped)
            self.record.bump("subset", sum(1 for a in existing if a in chosen))
        self.bound_changes(t, existing, best)

    def bound_changes(self, t: int, existing: List[Agent], best: Outcome) -> None:
        """Record min-change's bound: the changes beyond its proven lower bound
        (``changed_lb``), whether the optimum was proven (``changed_proven``)."""
        changes = sum(1 for a in existing if self.journal.get(a, self.state.plan[a]) != self.state.plan[a])
        lower = best.lower[0] if best.lower else 0
        proven = best.proven and not best.stopped
        if proven:
            lower = changes
        metrics = self.record.metrics
        metrics["changed_gap"] = metrics.get("changed_gap", 0) + max(0, changes - lower)
        metrics["changed_proven"] = min(metrics.get("changed_proven", 1), int(proven))
        self.record.all_proven = self.record.all_proven and proven
        self.record.cut = self.record.cut or best.stopped
        self.log.add("min_change", t, f"min-change: {changes} existing agents changed, lower bound {lower}"
                                      f"{' (optimal)' if proven else '; stopped, not proven' if best.stopped else ''}",
                     sat=True, k=changes)

    def retime(self, t: int, new: List[Agent], forced: List[Agent], kept: Sequence[Agent] = ()) -> bool:
        """The retime tier: step 1, else delay the existing agents that the new
        agents' tentative plans hit, along their own routes (clingo-dl).

        Delayed or displaced agents (``kept``) are retimed too: their forced
        plans are their tentative plans.  Returns whether it resolved the
        event; otherwise the conflict resolution runs, from the plans as
        they are now.
        """
        self.record.metrics.setdefault("retimed", 0)
        initial = new + [a for a in forced if a not in new]
        nc = [a for a in self.state.present(t) if a not in initial and a not in kept]
        if self.step1(t, initial, nc, kept):
            return True
        slots = self.slots_for(initial + list(kept), t)
        tentative = self.solve_soft(slots, initial, nc, kept)
        if not tentative.sat:
            self.log.add("retime", t, f"retime tier: {names(initial)} cannot be planned even with soft "
                                      f"collisions; falling back to conflict resolution", sat=False)
            return False
        _collided, hit = self.parts.hits(tentative, slots)
        retimed = sorted(set(hit) | set(kept))
        if not hit or any(min(self.state.plan[a]) > t for a in retimed):
            why = "hit no existing agent" if not hit else "hit a joiner that is yet to enter"
            self.log.add("retime", t, f"retime tier: the tentative plans {why}; "
                                      "falling back to conflict resolution", sat=False)
            return False
        return self.retime_solve(t, initial, {a: slots[a] for a in initial}, retimed,
                                 [a for a in nc if a not in hit])

    def retime_solve(self, t: int, initial: List[Agent], slots: Dict[Agent, int], retimed: List[Agent],
                     fixed: List[Agent]) -> bool:
        """One solve over the new slots and the timing of ``retimed``; commit if SAT."""
        timings = {a: retiming.Timing(a, self.state.plan[a], t, self.state.end[a]) for a in retimed}
        self.log.add("retime", t, f"retime tier: tentative plans of {names(initial)} hit {names(retimed)}; "
                                  f"retiming them along their routes, {len(fixed)} plans fixed",
                     conflict=tuple(initial), subset=tuple(retimed))
        g = self.parts.g
        e = g.nparts  # the number of the facts part grounded next: unique per Control
        g.ground(retiming.facts(self.parts, self.state, e, t, timings, fixed, slots),
                 [("retime", [Number(e)])])
        switch = ext("retiming", e)
        g.declare(switch)
        g.set(switch, True)
        assume = self.replanning(slots, initial)
        try:
            self.parts.activate(slots, fixed)
            best = self.retime_quality(t, assume, self.solve(assume))
        finally:
            g.release(switch)
        if not best.sat:
            self.log.add("retime", t, f"retime tier: retiming {names(retimed)}: "
                                      f"{'UNSAT' if best.sat is False else 'no answer'}; "
                                      f"falling back to conflict resolution", sat=False)
            return False
        planned = self.parts.extract(best, slots)
        cells, delay = retiming.read(best, e, t, timings)
        retiming.check(t, planned, cells, {b: self.state.plan[b] for b in fixed})
        for a in initial:
            self.commit(a, t, planned[a])
        for a in retimed:
            same = cells[a] == {tt: v for tt, v in self.state.plan[a].items() if tt >= t}
            self.commit(a, t, cells[a], replanned=not same)
        self.record.metrics["retimed"] += 1
        self.log.add("retime", t, f"retime tier: SAT: the retime tier resolved the event; planned "
                                  f"{names(initial)}, retimed {names(retimed)} (delay {delay})",
                     conflict=tuple(initial), subset=tuple(retimed), sat=True, k=delay)
        return True

    def retime_quality(self, t: int, assume: Assumptions, first: Outcome) -> Outcome:
        """The retime solve's preferences: soc, or at least less delay (in the budget)."""
        if not first.sat or self.opts.quality == "soc":
            return self.quality(t, assume, first) if first.sat else first
        # the first clingo-dl assignment may delay by far more than needed:
        # less delay is the tier's own preference, so it is optimised (in
        # the budget) even when --quality any takes the first plan
        self.record.all_proven = False
        better = self.solve(assume, optimize=True, budget=self.opts.soc_budget)
        return better if better.sat else first

    # -- the initial team ---------------------------------------------------------------
    def plan_team(self, team: List[Agent]) -> None:
        """Plain MAPF at t=0: batch by batch with the method, or jointly."""
        if self.opts.initial == "joint":
            self.plain(team)
            return
        self.record.all_proven = False  # neither the horizon nor the soc is proven
        size = max(1, self.opts.batch)
        self.building = True
        try:
            for i in range(0, len(team), size):
                if i and self.worth_rebuilding(0):
                    self.rebuild(0)
                if not self.insert(team[i:i + size], i):
                    break
            else:
                return
        finally:
            self.building = False
        self.log.add("batch", 0, "initial team: a batch cannot be inserted; planning everyone jointly")
        self.plain(team)

    def insert(self, batch: List[Agent], planned: int) -> bool:
        """Insert one batch of the initial team by the method (an event at t=0)."""
        self.start_bound()
        self.journal = {}
        self.log.add("batch", 0, f"initial team: insert {names(batch)} with {planned} agents planned",
                     conflict=tuple(batch), nc=planned)
        try:
            self.resolve(0, batch)
            return True
        except Stopped:  # tentative plans may collide: undo the batch
            self.undo(0, batch, [], final=True)
            raise
        except Unsolvable:
            return False
        finally:
            self.journal = {}
            self.parts.release_event(0)

    def plain(self, agents: List[Agent]) -> None:
        """Plain MAPF of everyone together: the smallest horizon, grown like incmode.

        One call first asks for any plan within the makespan, so that a
        time limit during the (possibly long) proofs that smaller horizons
        are impossible still leaves valid plans; then the horizon grows from
        the largest shortest distance until a plan exists.
        """
        lb = max(self.state.distance(self.inst.start[a], self.state.goal[a], 0) or 0 for a in agents)
        self.log.add("plain", 0, f"plain MAPF of {len(agents)} agents, horizon from {lb}")
        self.start_bound()
        while True:
            slots = self.slots_for(agents, 0)
            self.parts.activate(slots, [])
            replan = self.replanning(slots, agents)
            top = max(self.state.end[a] for a in agents)
            fallback = self.solve(replan + [(self.parts.query(top), True)])
            self.log.add("horizon", 0, f"  any plan within the makespan {top}: {'SAT' if fallback.sat else 'UNSAT'}",
                         sat=fallback.sat)
            if fallback.sat:
                break
            if fallback.sat is None:
                raise Stopped()
            self.widen("plain MAPF: no plan within the windows", 0)
        try:
            h, best = self.smallest_horizon(replan, lb, top)
        except Stopped:
            self.keep_plain(agents, slots, fallback, None)
            raise
        self.keep_plain(agents, slots, best, h)
        self.parts.release_queries()

    def smallest_horizon(self, replan: Assumptions, lb: int, top: int) -> Tuple[int, Outcome]:
        """The smallest horizon with a plan, and that plan after the soc phase."""
        for h in range(lb if self.opts.smallest_horizon else top, top + 1):
            assume = replan + [(self.parts.query(h), True)]
            first = self.solve(assume)
            self.log.add("horizon", 0, f"  horizon {h}: {'SAT' if first.sat else 'UNSAT'}", sat=first.sat)
            if first.sat:
                return h, self.quality(0, assume, first)
        raise Unsolvable(None)  # pragma: no cover - the makespan itself had a plan

    def keep_plain(self, agents: List[Agent], slots: Dict[Agent, int], outcome: Outcome,
                   horizon: Optional[int]) -> None:
        """Commit the joint plans (``horizon`` None: the run stops, not proven smallest)."""
        plans = self.parts.extract(outcome, slots)
        for a in agents:
            if horizon is None:  # the run stops: nothing is grounded any more
                self.state.plan[a] = plans[a]
                self.state.planned_at[a] = 0
            else:
                self.commit(a, 0, plans[a])
        if horizon is None:
            self.record.all_proven = False
            self.log.add("stop", 0, "  stopped: keeping the first plan found (horizon not proven smallest)")
        else:
            self.record.metrics["horizon"] = horizon
        self.journal.clear()



class Deviations(Strategies):
    """Execution that deviates from the plans: ``delay(A,T,D)`` and ``position(A,V,T)``.

    The event's forced plan of the agent (held, or back from where it really
    is onto its route) is tentative: the method keeps it in step 1 and in
    the first expansion, and collisions with it start the conflict resolution.
    """

    def deviations(self, ev: Event) -> None:
        """Refuse (:class:`InputError`, before anything changes) a delay or position
        that cannot happen: the agent is not on the map, or the position is not
        one step from where it was, or another agent is there."""
        t, state = ev.time, self.state
        where: Dict[Agent, Symbol] = {}
        for a, v in ev.positions:
            fact = f"position({a},{v},{t})"
            if not (state.on_map(a, t - 1) and state.on_map(a, t)):
                raise InputError(f"{fact}: agent {a} is not on the map at t={t - 1} and t={t}")
            was = state.plan[a][t - 1]
            if v != was and not self.inst.has_edge(was, v):
                raise InputError(f"{fact}: {v} is not one step from {was}, where agent {a} was at t={t - 1}")
            if state.held.get(a, t - 1) >= t and v != was:
                raise InputError(f"{fact}: agent {a} is held at {was} by a delay")
            where[a] = v
        for a, v in where.items():
            now = {b: where.get(b, cells.get(t)) for b, cells in state.plan.items() if b != a}
            other = next((b for b, w in now.items() if w == v), None)
            if other is not None:
                raise InputError(f"position({a},{v},{t}): agent {other} is at {v} at t={t}")
            was = state.plan[a][t - 1]
            swap = next((b for b, w in now.items() if w == was != v and state.plan[b].get(t - 1) == v), None)
            if swap is not None:
                raise InputError(f"position({a},{v},{t}): agent {a} would swap with agent {swap}")
        for a, d in ev.delays:
            if not state.on_map(a, t):
                raise InputError(f"delay({a},{t},{d}): agent {a} is not on the map at t={t}")

    def deviate(self, ev: Event) -> List[Agent]:
        """Apply an event's delays and positions; the agents whose forced plans are tentative."""
        t, state = ev.time, self.state
        kept: List[Agent] = []
        for a, v in ev.positions:
            old = state.plan[a]
            if old[t] == v:
                continue  # where it was planned to be: no deviation
            back = [] if v == old[t - 1] or self.inst.has_edge(v, old[t]) else [old[t - 1]]
            tail = back + [old[tt] for tt in sorted(old) if tt >= t]
            self.force(a, t, {t: v, **{t + 1 + i: w for i, w in enumerate(tail)}}, t)
            kept.append(a)
        for a, d in ev.delays:
            old = state.plan[a]
            held = max(t, state.held.get(a, t)) + d
            cells = {tt: old[t] for tt in range(t, held + 1)}
            cells.update({tt + d: old[tt] for tt in sorted(old) if tt > t and tt + d > held})
            state.held[a] = held
            self.force(a, t, cells, held)
            if a not in kept:
                kept.append(a)
        for a in [a for a in kept if not state.reachable(a, state.held.get(a, t))]:
            kept.remove(a)  # it stops where it stands; the rest of the event goes on
            state.truncate(a, t)
            self.parts.drop_version(a)
            self.fail(a, t, f"t={t}: agent {a} cannot reach its goal {state.goal.get(a)} after "
                            f"deviating from its plan", unreachable=True)
        return kept

    def force(self, agent: Agent, t: int, cells: Cells, since: int) -> None:
        """Make ``cells`` (from ``t``, cut at the end of the agent's presence) its plan;
        its lower bound counts from ``since``."""
        self.deviated.setdefault(agent, self.state.plan[agent])
        end = self.state.end[agent]
        self.parts.commit(agent, t, {tt: v for tt, v in cells.items() if tt <= end})
        self.state.planned_at[agent] = since
        self.log.add("deviate", t, f"t={t}: agent {agent} deviates from its plan; its forced plan "
                                   f"(held through t={since}) is tentative")


class Entries(Deviations):
    """Presence: when joiners whose start is occupied enter (``--on-occupied``),
    and leaves an online batch announces for a later time."""

    def announce(self, ev: Event, now: int) -> bool:
        """An online batch's event that only says agents will leave at a later time:
        their plans end there at once (a new fixed version from ``now``), and no
        event is processed at that time, so nothing else is frozen through it."""
        plans = self.state.plan
        if ev.time <= now or ev.joins or ev.blocks or ev.retargets or ev.delays or ev.positions or ev.replan \
                or any(a in plans and min(plans[a]) > ev.time for a in ev.leaves):
            return False
        for a in ev.leaves:
            self.state.end[a] = min(self.state.end[a], ev.time)
            if a in plans and max(plans[a]) > ev.time:
                self.parts.commit(a, now, {tt: v for tt, v in plans[a].items() if now <= tt <= ev.time})
        self.pending.pop(ev.time, None)
        self.log.add("event", ev.time, f"leave announced for t={ev.time}: {names(ev.leaves)}; "
                                       f"their plans end there, nothing else changes")
        return True

    def postpone(self, t: int, new: List[Agent]) -> List[Agent]:
        """Move each joiner's entry to the next time its start is free; those that can
        still enter (the others are ``unplaced``)."""
        later: List[Agent] = []
        taken: Set[Tuple[Symbol, int]] = set()
        for a in new:
            entry = self.entry_after(a, self.state.entry.get(a, t), taken)
            if entry is None:
                self.state.entry.pop(a, None)
                self.fail(a, t, f"t={t}: agent {a} cannot enter before its horizon ends")
                continue
            self.state.entry[a] = entry
            taken.add((self.inst.start[a], entry))
            later.append(a)
        if later:
            self.log.add("wait", t, f"t={t}: no plan; joiners {names(later)} enter later: "
                                    + ", ".join(f"{a} at t={self.state.entry[a]}" for a in later))
        return later

    def entry_after(self, agent: Agent, after: int, taken: Set[Tuple[Symbol, int]]) -> Optional[int]:
        """The first time after ``after`` at which the agent's start is free and its goal
        still reachable in time, or ``None``."""
        state, start = self.state, self.inst.start[agent]
        entry = state.first_free(start, after + 1, state.end[agent], taken)
        if entry is None or not state.reachable(agent, entry):
            return None
        return entry

    def admit(self, t: int, joins: Iterable[Agent]) -> List[Agent]:
        """The joiners of an event that can enter: at ``t``, or (``--on-occupied wait``)
        at the first time their start is free; the others are ``unplaced``."""
        state, new = self.state, []
        taken: Set[Tuple[Symbol, int]] = set()
        for a in sorted(joins):
            start = self.inst.start[a]
            entry: Optional[int] = t
            if state.occupant(start, t) is not None or (start, t) in taken:
                entry = self.entry_after(a, t, taken) if self.opts.on_occupied == "wait" else None
            if entry is None:
                why = "" if self.opts.on_occupied == "refuse" else " until its horizon ends"
                self.fail(a, t, f"t={t}: agent {a} cannot join: its start {start} is occupied{why}")
                continue
            if entry > t:
                state.entry[a] = entry
                self.log.add("wait", t, f"t={t}: agent {a} waits at the entrance: its start {start} "
                                        f"is occupied; it enters at t={entry}")
            taken.add((start, entry))
            new.append(a)
        return new


class Method(Entries):
    """One run of the method: the event loop over the strategies."""

    def event(self, t: int, new: List[Agent], forced: List[Agent], kept: Sequence[Agent] = ()) -> Tuple[str, int]:
        """Resolve the conflicts of one event time with the chosen strategy; (status, changed).

        Under ``--on-occupied wait``, when no plan exists the joiners try to
        enter later (each at the next time its start is free), at most
        :data:`ENTRY_RETRIES` times.
        """
        retries = 0
        while True:
            try:
                return self.attempt(t, new, forced, kept)
            except Unsolvable:
                if new and self.opts.on_occupied == "wait" and retries < ENTRY_RETRIES:
                    retries += 1
                    self.restore(t, new)
                    new = self.postpone(t, new)  # the joiners that cannot enter are unplaced
                    if new:
                        continue
                self.undo(t, new, forced + [a for a in kept if a not in forced])
                self.record.status = "unsolved"
                self.log.add("unsolvable", t, f"t={t}: no plan even with everyone replanned; "
                                              f"{len(new)} new agents unplaced")
                return "unsolved", 0
            except Stopped:
                # a time limit or a signal mid-event: tentative plans may collide,
                # so the event is undone and its agents are named
                self.undo(t, new, forced + [a for a in kept if a not in forced], final=True)
                raise

    def attempt(self, t: int, new: List[Agent], forced: List[Agent], kept: Sequence[Agent] = ()) -> Tuple[str, int]:
        """One try at an event time (raises :class:`Unsolvable`); (status, changed)."""
        self.start_bound()
        self.journal = {}
        initial = new + [a for a in forced if a not in new]
        kept = [a for a in kept if a not in initial]
        strategy = self.opts.strategy
        if not initial and not kept:
            pass
        elif strategy == "retime" and self.retime(t, new, forced, kept):
            pass
        elif strategy == "replan-all":
            self.replan_all(t, initial + kept)
        elif strategy == "min-change":
            self.min_change(t, initial)
        else:
            self.resolve(t, initial, kept)
        before = {a: c for a, c in self.journal.items() if a not in new and c is not None}
        before.update(self.deviated)  # a deviated agent's plan changed at the event, forced or not
        return "solved", self.record.note_changes(t, before, self.state.plan, self.state.goal)

    def undo(self, t: int, new: List[Agent], forced: List[Agent], final: bool = False) -> None:
        """Undo an event that found no plan: the plans before it are kept.

        New agents are ``unplaced``; agents whose old plan is invalid
        (blocked, retargeted, incomplete, conflicting) stop where they stand
        at ``t`` and are ``unreachable`` (or ``unplaced`` at t=0).  With
        ``final`` (the run stops) nothing is grounded any more.
        """
        self.restore(t, new, final)
        self.record.unplaced.extend(new)
        for a in forced:
            if not final:
                self.parts.drop_version(a)
            if t == 0 and a in self.inst.paths:
                self.state.plan.pop(a, None)
                self.record.unplaced.append(a)
            elif a in self.state.plan:
                self.state.truncate(a, t)
                self.record.unreachable.append(a)

    def restore(self, t: int, new: List[Agent], final: bool = False) -> None:
        """The plans as they were before this event's attempt; the new agents have none."""
        for a, old in self.journal.items():
            if a in new or old is None or self.state.plan.get(a) == old:
                continue
            if final:
                self.state.plan[a] = old
            else:
                self.parts.commit(a, t, {tt: v for tt, v in old.items() if tt >= t})
        for a in new:
            self.state.plan.pop(a, None)
            if not final:
                self.parts.drop_version(a)
        self.journal = {}

    def apply(self, ev: Event) -> Tuple[List[Agent], List[Agent], List[Agent]]:
        """Apply an event's changes at its time; the new agents, the forced ones and
        the deviated ones (raises :class:`InputError` before any change for a
        delay or position that cannot happen)."""
        t, state = ev.time, self.state
        self.deviations(ev)
        self.deviated = {}
        forced: List[Agent] = list(ev.replan)
        for a in ev.leaves:
            state.end[a] = min(state.end[a], t)
            if a in state.plan:
                state.truncate(a, t)
                self.parts.drop_version(a)
                if not state.plan[a]:  # it waited at the entrance and left before it entered
                    del state.plan[a]
                    self.fail(a, t, f"t={t}: agent {a} leaves before it entered")
        state.blocked.extend((v, t) for v in ev.blocks)
        if ev.blocks:
            cells = set(ev.blocks)
            forced += [a for a, plan in state.plan.items() if any(tt > t and v in cells for tt, v in plan.items())]
        for a, v in ev.retargets:
            if a in ev.joins:  # a new goal from the start
                state.goal[a] = v
            elif a in state.plan and a not in self.record.unreachable and max(state.plan[a]) >= t:
                state.goal[a] = v
                forced.append(a)
        new = self.admit(t, ev.joins)
        for a in [a for a in new if state.end[a] <= t]:  # it joins and leaves at once:
            new.remove(a)                                 # it stands on its start for that step
            self.commit(a, t, {t: self.inst.start[a]})
        for a in [a for a in forced if not state.reachable(a, t)]:
            forced.remove(a)
            state.truncate(a, t)
            self.parts.drop_version(a)
            self.fail(a, t, f"t={t}: agent {a} cannot reach its goal {state.goal.get(a)}", unreachable=True)
        for a in [a for a in new if not state.reachable(a, t)]:
            new.remove(a)
            self.fail(a, t, f"t={t}: agent {a} cannot reach its goal {state.goal.get(a)}", unreachable=True)
        kept = self.deviate(ev)
        return new, forced, kept

    def fail(self, agent: Agent, t: int, text: str, unreachable: bool = False) -> None:
        """An agent the event cannot place (or that cannot reach its goal)."""
        (self.record.unreachable if unreachable else self.record.unplaced).append(agent)
        self.record.status = "unsolved"
        self.log.add("failed", t, text)

    def process(self, ev: Event) -> None:
        """One event time: freeze through ``t``, apply the changes, resolve, report."""
        t = ev.time
        started = time.monotonic()
        if self.worth_rebuilding(t):
            self.rebuild(t)
        failures = len(self.record.unplaced) + len(self.record.unreachable)
        self.parts.now = t
        new, forced, kept = self.apply(ev)
        self.log.add("event", t, f"event t={t}: {ev.describe()}", conflict=tuple(new))
        status, changed = self.event(t, new, forced, kept)
        self.parts.release_event(t)
        if len(self.record.unplaced) + len(self.record.unreachable) > failures:
            status = "unsolved"
        if status == "unsolved":
            self.record.status = "unsolved"
        self.record.event_done(t, status, changed, int((time.monotonic() - started) * 1000))
        self.pending.pop(t, None)
        g = self.parts.g
        self.log.add("done", t, f"event t={t} done: {status}, {changed} changed; {len(self.parts.slots)} slots "
                                f"and {len(self.parts.holds)} plan versions grounded so far, ground "
                                f"{self.spent['ground_ms'] + g.ground_ms} ms, solve "
                                f"{self.spent['solve_ms'] + g.solve_ms} ms")

    # -- the whole run ---------------------------------------------------------------------
    def run(self) -> None:
        """Plan the instance: the initial team, then every event in time order."""
        inst, state = self.inst, self.state
        before, events = of_instance(inst, planned_first=not inst.paths)
        self.pending = dict(events)
        if inst.paths:
            self.accept_paths(events[0])
        else:
            for a, v in before.retargets:
                state.goal[a] = v
            state.blocked.extend((v, 0) for v in before.blocks)
            for a in before.leaves:
                if a not in inst.joins:  # present at t=0 only
                    state.end[a] = 0
                    self.parts.commit(a, 0, {0: inst.start[a]})
            team = [a for a in inst.agents if a not in inst.joins and a not in state.plan]
            if team:
                self.initial_team(team)
        for t in sorted(events):
            self.process(events[t])

    def batch(self, fresh: Instance, events: Dict[int, Event]) -> List[int]:
        """Online mode: add a checked batch's new agents, process its events; their times."""
        inst = self.inst
        for a in fresh.agents:
            inst.agents.append(a)
            inst.start[a], inst.goal[a] = fresh.start[a], fresh.goal[a]
            inst.joins[a] = fresh.joins[a]
            self.state.add_agent(a)
        inst.agents.sort()
        self.pending.update(events)
        for t in sorted(events):
            inst.leaves.update((a, t) for a in events[t].leaves)  # the cost ends there (report._costs)
            if not self.announce(events[t], self.last_event()):  # a later leave freezes nothing
                self.process(events[t])
        return sorted(events)

    def last_event(self) -> int:
        """The time of the last event processed (0 before any)."""
        return self.record.events[-1][0] if self.record.events else 0

    def initial_team(self, team: List[Agent]) -> None:
        """Plan the team of a plain instance and report it as the event at t=0."""
        started = time.monotonic()
        try:
            self.plan_team(team)
            status = "solved"
        except Unsolvable:
            self.record.status = status = "unsolved"
            self.record.unplaced.extend(a for a in team if a not in self.state.plan)
        self.record.event_done(0, status, 0, int((time.monotonic() - started) * 1000))

    def accept_paths(self, first: Event) -> None:
        """Commit the input paths; a path that stops short of its goal, or
        (``--repair``) collides with an earlier one, is replanned at t=0."""
        accepted: Dict[Agent, Cells] = {}
        for a in sorted(self.inst.paths):
            steps, cells, last = self.inst.paths[a], {}, None
            for tt in range(0, self.state.end[a] + 1):
                last = steps.get(tt, last)
                cells[tt] = last
                if self.opts.on_goal == "vanish" and last == self.state.goal.get(a):
                    break
            if cells[max(cells)] != self.state.goal.get(a) or \
                    (self.opts.repair and collisions({a: cells}, accepted, 0)[0]):
                self.state.plan[a] = cells
                first.replan.append(a)
                continue
            accepted[a] = cells
            self.parts.commit(a, 0, cells)

    def timing(self) -> Dict[str, int]:
        """Time spent, over every Control of the run."""
        g = self.parts.g
        return {"time_ms": int((time.monotonic() - self.stopper.started) * 1000),
                "ground_ms": self.spent["ground_ms"] + g.ground_ms,
                "solve_ms": self.spent["solve_ms"] + g.solve_ms,
                "solve_calls": self.spent["solve_calls"] + g.solve_calls}

    def stopped(self) -> None:
        """A stop: keep every committed plan as far as the events not yet
        processed allow (:func:`dmapf.events.cuts`: those agents are named
        ``stopped``), and name the agents left unplaced."""
        rec, plans = self.record, self.state.plan
        rec.status = "interrupted"
        self.log.add("stop", -1, "stopped by the time limit or a signal")
        for t in sorted(self.pending):
            for a, (end, named) in cuts(self.pending[t], plans).items():
                if a in rec.unreachable:  # its plan ends at an earlier event already
                    continue
                plans[a] = {tt: v for tt, v in plans[a].items() if tt <= end}
                if not plans[a]:
                    del plans[a]
                elif named and a not in rec.stopped:
                    rec.stopped.append(a)
        rec.unplaced.extend(a for a in self.inst.agents
                            if a not in self.state.plan and a not in rec.unplaced and a not in rec.unreachable)

    def statistics(self) -> Dict[str, Any]:
        """clasp's statistics summed over every solve call of the run (``--stats``)."""
        return add_up(self.spent_stats, self.parts.g.statistics())

    def result(self) -> Result:
        """The result contract of the run so far."""
        return result(self.inst, self.state, self.record, self.opts.on_goal == "vanish", self.timing())


def solve(inst: Instance, opts: Options, stopper: Stopper, log: EventLog,
          args: Sequence[str] = (), ctl: Optional[clingo.Control] = None) -> Tuple[Result, int, Method]:
    """Run the method on a checked instance; the result, the exit code and the run."""
    method = Method(inst, opts, stopper, log, args, ctl)
    code = EXIT_SOLVED
    try:
        method.run()
        if method.record.cut:  # min-change kept its best plan so far: the run was stopped
            raise Stopped()
    except Stopped as stop:  # a signal, the time limit, or clingo out of memory
        method.stopped()
        code = EXIT_MEMORY if isinstance(stop, OutOfMemory) else EXIT_INTERRUPTED
    except Unsolvable:
        method.record.status = "unsolved"
    res = method.result()
    if code not in (EXIT_INTERRUPTED, EXIT_MEMORY):
        if res.status == "solved":
            code = EXIT_OPTIMAL if method.record.all_proven else EXIT_SOLVED
        else:
            code = EXIT_UNSAT
    return res, code, method
