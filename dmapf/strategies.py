"""The other strategies, and the initial team.

:class:`Strategies` adds to the paper's steps (:mod:`dmapf.control`) the
strategies that ``--strategy`` selects besides ``conflict`` and
``enumerate``: ``min_change`` (one optimisation over everyone) and
``retime`` (delays first, through clingo-dl); and the initial team of a
plain MAPF instance (:meth:`Strategies.plan_team`): batch by batch with the
method itself, or jointly with the smallest horizon (:meth:`Strategies.plain`).
``replan_all``, the baseline, is the method's last resort and lives with it.
"""
from __future__ import annotations

from typing import Dict, List, Optional, Sequence, Tuple

from clingo.symbol import Number

from dmapf import retime as retiming
from dmapf.control import Steps
from dmapf.grounding import Outcome, Stopped
from dmapf.parts import ext
from dmapf.report import names
from dmapf.session import Agent, Assumptions, Unsolvable


class Strategies(Steps):
    """The other strategies (baseline, global optimum, retime tier) and the initial team."""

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
            replanned = best.replanned()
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
        team = self.insertion_order(team)
        self.building = True
        streak = 0  # batches in a row that needed wider windows
        try:
            for i in range(0, len(team), size):
                if i and self.worth_rebuilding(0):
                    self.rebuild(0)
                if self.opening is None and streak >= 2 and not self.first_bound().full:
                    self.opening = self.first_bound().grow()  # for good: the map is crowded
                if not self.insert(team[i:i + size], i):
                    break
                streak = streak + 1 if self.widened else 0
            else:
                return
        finally:
            self.building = False
        self.log.add("batch", 0, "initial team: a batch cannot be inserted; planning everyone jointly")
        self.plain(team)

    def insertion_order(self, team: List[Agent]) -> List[Agent]:
        """The order of ``--initial batches`` (``--order``): the nearest goals first, or as given.

        An agent that arrives early parks before the later ones pass its
        goal, and they go around it; inserted later, it would block plans
        already made, which the conflict resolution must then change
        (README, "Planning the initial team").
        """
        if self.opts.order == "given":
            return team
        state = self.state
        far = len(state.graph.verts)  # an unreachable goal: last (its agent is reported)

        def distance(a: Agent) -> int:
            if a not in state.goal:
                return 0
            arrival = state.earliest_arrival(a, 0)
            return far if arrival is None else arrival
        return sorted(team, key=distance)  # (a stable sort: ties keep the given order)

    def insert(self, batch: List[Agent], planned: int) -> bool:
        """Insert one batch of the initial team by the method (an event at t=0).

        Its windows start at the opening bound.  Once two batches in a row
        had to widen windows, all later ones start one bound wider
        (:meth:`plan_team`), and so does every event after them: on the
        warehouse map nearly every batch from the fifth on widened, and
        starting there saves the futile rounds at the first bound (measured:
        warehouse 100 12.8 s instead of 20.0 s; warehouse 200 solved in 168 s,
        where 184 agents were planned after 118 s without it), while on
        random-32-32-10, where two batches in thirteen widened, apart, every
        batch at the wider bound cost 13.5 s instead of 8.8 s (README,
        "Planning the initial team").
        """
        self.start_bound()
        self.journal = {}
        self.log.add("batch", 0, f"initial team: insert {names(batch)} with {planned} agents planned"
                                 + self.opening_note("two batches in a row widened"),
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
            fallback = self.solve(replan + [(self.parts.free.query(top), True)])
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
        self.parts.free.release_queries()

    def smallest_horizon(self, replan: Assumptions, lb: int, top: int) -> Tuple[int, Outcome]:
        """The smallest horizon with a plan, and that plan after the soc phase."""
        for h in range(lb if self.opts.smallest_horizon else top, top + 1):
            assume = replan + [(self.parts.free.query(h), True)]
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
