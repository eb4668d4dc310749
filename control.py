"""control.py -- the conflict-resolution method of dmapf, step by step.

Atiq, Patoglu and Erdem, "Dynamic Multi-Agent Path Finding based on Conflict
Resolution using Answer Set Programming" (ICLP 2020).  When new agents
arrive (or a change invalidates plans), at event time t:

1. :meth:`Steps.step1`: plan the new agents with every other plan fixed;
   if that works, nothing else changes.
2. Otherwise the new agents form the conflict set C; everyone else is NC.
3. a. :meth:`Steps.subset`: find a minimum subset S of C whose replanning
      resolves all conflicts (the size k grows through solve assumptions);
   b. stop if found;
   c. else :meth:`Steps.expand`: replan all of C with collisions against
      NC as weak constraints; the NC agents hit join C, the collision-free
      C agents move to NC with their new plans.

:meth:`Steps.resolve` is that loop, and :meth:`Steps.replan_all` its last
resort when the expansion cycles with every window at its widest.  The
solving is in ``encodings/``.  Around this module, each in its own:

* :mod:`dmapf.session`: the one Control, windows, commits and solve calls;
* :mod:`dmapf.strategies`: the other strategies (``min_change``,
  ``retime``) and the initial team (batch by batch with these steps, or
  jointly);
* :mod:`dmapf.fleet`: deviations (``delay``, ``position``) and entries;
* :mod:`dmapf.method`: one run, event by event (:func:`dmapf.method.solve`);
* :mod:`dmapf.parts` (grounding bookkeeping), :mod:`dmapf.state`,
  :mod:`dmapf.events`, :mod:`dmapf.report`, and the command line and
  library API in :mod:`dmapf.app`.
"""
from __future__ import annotations

import itertools
from typing import Dict, List, Optional, Sequence, Set, Tuple


from dmapf.grounding import Outcome, Stopped
from dmapf.parts import ext
from dmapf.report import names
from dmapf.session import Agent, Session
from dmapf.state import Cells


class Steps(Session):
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

    def expand(self, t: int, conflict: List[Agent], nc: List[Agent], kept: Sequence[Agent] = (),
               together: Set[Agent] = frozenset(), ahead: Optional[Outcome] = None) -> Tuple[List[Agent], bool]:
        """Step 3c: replan all of C, collisions with NC as weak constraints.

        The model's own ``hit``/``hit_h`` atoms say who collided: the NC
        agents hit join C, the collision-free C agents move to NC.  Returns
        the new C and whether no collision was left (the event is solved).
        ``kept`` agents of C (delayed or displaced) keep their forced plans:
        these are their tentative plans, as the others' are this optimum.
        ``ahead``: this very optimum, where step 3a already solved it (:meth:`soft`).
        """
        while True:
            slots = self.slots_for(conflict, t)
            best = ahead if ahead is not None else self.soft(slots, conflict, nc, kept)
            ahead = None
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
        replanned = best.replanned()
        collided, hit = self.parts.hits(best, slots)
        if hit:  # the agents that cycled together stay in C together (resolve)
            collided = set(collided) | (together & set(conflict))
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

    def soft(self, slots: Dict[Agent, int], conflict: List[Agent], nc: List[Agent],
             kept: Sequence[Agent] = ()) -> Outcome:
        """The optimisation of step 3c: all of C replanned, collisions with NC weak."""
        return self.solve_soft(slots, [a for a in conflict if a not in kept], nc, kept,
                               self.preferred(conflict, kept))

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
        only ever returns agents to their plans; a budget that runs out keeps
        them.  Where some get back, a second core-guided call (``--quality
        soc``) minimises the others' sum of costs with those fixed.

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
        # the slots of step 1 and 3c again (a window always holds its agent's
        # current plan): the event's bound goes back to the opening bound, where
        # its wider slots would be grounded anew (measured: 20 joiners into 100
        # on random-32-32-10, the settle step took 6.0 s with them, 0.9 s
        # without); an agent whose own window grew keeps its slot, which holds
        # the plan it got there (at the opening bound it was grounded anew:
        # warehouse 200 + 20, the settle step 6.2 s against 3.1 s, side by side)
        wide, self.bound = self.bound, self.opening_bound()
        try:
            slots = self.slots_for(agents, t)
        finally:
            self.bound = wide
        self.parts.activate(slots, [a for a in self.state.present(t) if a not in agents], origin=True)
        # only the changes count here: who gets back is decided first, and the
        # sum of costs only where someone does (a soc level in this core-guided
        # call cost half of it: random-32-32-10 100 + 20, 0.87 s against 0.46 s, README "The method")
        switches = [ext("changes_only")] + [ext("penalize", slots[a]) for a in moved]
        for sym in switches:
            self.parts.g.set(sym, True)
        try:
            best = self.solve(self.replanning(slots, initial), optimize=True, budget=self.opts.expand_budget, core=True)
        finally:
            for sym in switches:
                self.parts.g.set(sym, False)
        self.record.all_proven = self.record.all_proven and best.proven
        replanned = best.replanned()
        back = [a for a in moved if slots[a] not in replanned] if best.sat else []
        self.log.add("settle", t, f"  settle: of the changed {names(moved)}, {names(back)} get back their plans "
                                  f"before the event{'' if best.sat else ' (no answer within the budget)'}",
                     conflict=tuple(moved), subset=tuple(back), sat=best.sat)
        if not best.sat or not back:
            return
        chosen = [a for a in agents if a not in back]
        # the sum of costs core-guided too: branch and bound took 61 s on warehouse 200 + 20, this 2.6 s
        plans = self.parts.extract(self.quality(t, self.replanning(slots, chosen, back), best, core=True), slots)
        for a in agents:
            self.commit(a, t, plans[a], replanned=a in chosen)

    def subset(self, t: int, conflict: List[Agent], nc: List[Agent]) -> Optional[Outcome]:
        """Step 3a: a minimum subset S of C whose replanning resolves all conflicts.

        First, whether replanning all of C does: that is the question the
        optimisation of step 3c (:meth:`soft`) asks first, core-guided, and
        its optimum has no collision exactly when the answer is yes.  So that
        one call answers it: where the answer is no, the optimum is returned
        for the expansion that follows (``None``: S was found).  A separate
        satisfiability call before it cost 0.1-0.3 s per round in large
        Controls (six events of 20 joiners into 100 agents: 43.7 s against
        37.4 s; README "The method", item 4).
        """
        slots = self.slots_for(conflict, t)
        full = self.soft(slots, conflict, nc)
        sat = full.sat and not any(self.parts.hits(full, slots))
        if full.sat and not sat and not full.proven:  # the --expand-budget ran out: no proof, so ask
            self.parts.activate(slots, nc)
            sat = self.solve([]).sat
            if sat is None:
                raise Stopped()
        self.log.add("subset", t, f"step 3a: C={names(conflict)} NC has {len(nc)} agents; "
                                  f"replanning all of C: {'SAT' if sat else 'UNSAT'}",
                     conflict=tuple(conflict), nc=len(nc), sat=sat,
                     plans=self.snapshot())
        if not sat:
            return full
        self.parts.activate(slots, nc)
        r = self.parts.free.budget(slots.values())
        chosen: Optional[List[Agent]] = None
        try:
            for k in range(1, len(conflict) + 1):
                chosen = self.subsets_of_size(t, slots, conflict, k, r)
                if chosen is not None:
                    break
        finally:
            self.parts.free.release_round(r)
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
        return None

    def subsets_of_size(self, t: int, slots: Dict[Agent, int], conflict: List[Agent], k: int,
                        r: int) -> Optional[List[Agent]]:
        """Replan k agents of C: one call with ``limit(r,k)`` (the solver picks
        which), or, for ``enumerate``, one call per subset as in the paper."""
        if self.opts.strategy != "enumerate":
            out = self.solve([(self.parts.free.limit(r, k), True)])
            self.log.add("size", t, f"  k={k}: {'SAT' if out.sat else 'UNSAT'}", k=k, sat=out.sat)
            if out.sat is None:
                raise Stopped()
            replanned = out.replanned()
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
        When the expansion cycles (a C with the same windows comes back), the
        windows of C grow; when the same agents then cycle again, they form C
        and stay in it together (README, "The method").
        """
        everyone = [a for a in self.state.present(t) if a not in initial] + initial
        if self.step1(t, initial, [a for a in everyone if a not in initial and a not in kept], kept):
            return
        conflict = list(initial) + [a for a in kept if a not in initial]
        history: List[frozenset] = []  # C after each failed step 3a, with its windows
        cycles: Set[frozenset] = set()  # the agents of each cycle so far
        together: Set[Agent] = set()  # the agents of a cycle that recurred: they stay in C
        ahead: Optional[Outcome] = None  # step 3a's answer that is the next step 3c's optimum
        while True:
            conflict, done = self.expand(t, conflict, [a for a in everyone if a not in conflict], kept,
                                         together, ahead)
            kept = ()
            if not done:
                ahead = self.subset(t, conflict, [a for a in everyone if a not in conflict])
            if done or ahead is None:
                self.settle(t, initial)
                return
            state = frozenset((a, self.bound_of(a)) for a in conflict)
            history.append(state)
            if state not in history[:-1]:
                continue
            # the expansion cycles: the windows are too tight for C, or C takes
            # turns among agents that only together can make room for each other
            cycle = frozenset(a for s in history[history.index(state):] for a, _ in s)
            if cycle in cycles and not cycle <= together:  # it cycled so before: widening did not help
                together |= cycle
                conflict = sorted(set(conflict) | together)
                self.log.add("cycle", t, f"the expansion cycles again: C={names(conflict)}, the agents "
                                         f"that took turns in C, together", conflict=tuple(conflict))
                history.append(frozenset((a, self.bound_of(a)) for a in conflict))
                ahead = self.subset(t, conflict, [a for a in everyone if a not in conflict])
                if ahead is None:
                    self.settle(t, initial)
                    return
                continue
            cycles.add(cycle)
            if all(self.bound_of(a).full for a in conflict):
                self.log.add("cycle", t, "the expansion cycles: replanning everyone")
                self.replan_all(t, everyone)
                return
            self.widen("the expansion cycles", t, conflict)
            ahead = None  # solved in the windows before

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
