"""Execution that deviates from the plans, and agents that wait to enter.

:class:`Deviations` turns ``delay/3`` and ``position/3`` into the tentative
forced plans that the method starts from; :class:`Entries` decides when a
joiner whose start is occupied enters (``--on-occupied``) and ends the plans
of agents that an online batch says will leave later.
"""
from __future__ import annotations

from typing import Dict, Iterable, List, Optional, Set, Tuple

from clingo.symbol import Symbol

from dmapf.events import Event
from dmapf.instance import InputError
from dmapf.report import names
from dmapf.session import Agent
from dmapf.state import Cells
from dmapf.strategies import Strategies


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
