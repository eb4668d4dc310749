"""One run of the method: the event loop.

:class:`Method` processes the events of an instance in time order: it
applies each (joins, leaves, blocked cells, new goals, deviations), runs the
chosen strategy on it (:meth:`Method.event`), undoes a failed attempt, and
rebuilds the Control between events when dead parts pile up.  :func:`solve`
runs it and maps the outcome to clingo's exit codes.  The paper's steps are
in :mod:`dmapf.control`.
"""
from __future__ import annotations

import time
from typing import Any, Dict, List, Optional, Sequence, Tuple

import clingo

from dmapf.conflicts import collisions
from dmapf.events import Event, cuts, of_instance
from dmapf.fleet import Entries
from dmapf.grounding import OutOfMemory, Stopped, Stopper, add_up
from dmapf.instance import Instance
from dmapf.options import EXIT_INTERRUPTED, EXIT_MEMORY, EXIT_OPTIMAL, EXIT_SOLVED, EXIT_UNSAT, Options
from dmapf.report import EventLog, result
from dmapf.result import Result
from dmapf.session import Agent, Unsolvable
from dmapf.state import Cells


#: how often an event retries with its joiners entering later (``--on-occupied wait``)
ENTRY_RETRIES = 4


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
        crowded = self.opening_note("the initial team found the map crowded")
        self.log.add("event", t, f"event t={t}: {ev.describe()}{crowded}", conflict=tuple(new))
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
