"""Events: what changes at one time, made from instance facts and online batches alike.

An :class:`Event` gathers the changes of one time step: agents that join,
leave, or get a new goal, and vertices that get blocked.  The instance's
event facts (``join/2``, ``leave/2``, ``block/2``, ``retarget/3``) and the
facts of an online batch both become events through :func:`add_fact`, the
one place that knows the event predicates.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Dict, Iterable, List, Sequence, Tuple

from clingo.symbol import Symbol, SymbolType

from .instance import InputError, Instance, from_symbols

Agent = Symbol
Vertex = Symbol

#: the event predicates and their arities
EVENT_SIGNATURES = {"join": 2, "leave": 2, "block": 2, "retarget": 3, "delay": 3, "position": 3}
#: where an event fact holds its time (the last argument unless named here)
TIME_ARGUMENT = {"delay": 1}
#: the facts that introduce a new agent in an online batch
AGENT_SIGNATURES = {"agent": 1, "start": 2, "goal": 2}


@dataclass
class Event:
    """The changes at one time step."""

    time: int
    joins: List[Agent] = field(default_factory=list)
    leaves: List[Agent] = field(default_factory=list)
    blocks: List[Vertex] = field(default_factory=list)
    retargets: List[Tuple[Agent, Vertex]] = field(default_factory=list)
    #: ``(agent, steps)``: the agent stays where it is for that many more steps
    delays: List[Tuple[Agent, int]] = field(default_factory=list)
    #: ``(agent, vertex)``: the agent is really at that vertex (not where planned)
    positions: List[Tuple[Agent, Vertex]] = field(default_factory=list)
    #: agents whose input path must be replanned at t=0 (it stops short of
    #: its goal, or, under --repair, it collides with an earlier path)
    replan: List[Agent] = field(default_factory=list)

    def describe(self) -> str:
        """One line for the trace."""
        def names(agents: Iterable[Agent]) -> str:
            return "{" + ",".join(str(a) for a in sorted(agents)) + "}"
        text = (f"join {names(self.joins)}, leave {names(self.leaves)}, block {len(self.blocks)} cells, "
                f"retarget {names(a for a, _ in self.retargets)}")
        if self.delays or self.positions:
            text += f", delay {names(a for a, _ in self.delays)}, position {names(a for a, _ in self.positions)}"
        return text


def time_of(fact: Symbol) -> Symbol:
    """The time argument of an event fact."""
    return fact.arguments[TIME_ARGUMENT.get(fact.name, len(fact.arguments) - 1)]


def add_fact(events: Dict[int, Event], fact: Symbol) -> None:
    """Add one event fact to the events by time."""
    time = time_of(fact).number
    ev = events.setdefault(time, Event(time))
    first = fact.arguments[0]
    if fact.name == "delay":
        ev.delays.append((first, fact.arguments[2].number))
    elif fact.name == "position":
        ev.positions.append((first, fact.arguments[1]))
    elif fact.name == "join":
        ev.joins.append(first)
    elif fact.name == "leave":
        ev.leaves.append(first)
    elif fact.name == "block":
        ev.blocks.append(first)
    else:
        ev.retargets.append((first, fact.arguments[1]))


def instance_facts(inst: Instance) -> List[Symbol]:
    """The instance's event facts, as symbols, in a deterministic order."""
    from clingo.symbol import Function, Number
    out = [Function("join", [a, Number(t)]) for a, t in sorted(inst.joins.items())]
    out += [Function("leave", [a, Number(t)]) for a, t in sorted(inst.leaves.items())]
    out += [Function("block", [v, Number(t)]) for v, t in inst.blocks]
    out += [Function("retarget", [a, v, Number(t)]) for a, v, t in inst.retargets]
    out += [Function("delay", [a, Number(t), Number(d)]) for a, t, d in inst.delays]
    out += [Function("position", [a, v, Number(t)]) for a, v, t in inst.positions]
    return out


def of_instance(inst: Instance, planned_first: bool) -> Tuple[Event, Dict[int, Event]]:
    """The instance's events: the changes before the team is planned, and the rest.

    With existing plans (``planned_first`` False) the agents without a path
    or with ``join(A,0)`` join at t=0, and every event fact is an event.
    Without (plain MAPF first), changes at t=0 hold before the team is
    planned, and every ``join/2`` arrives as an event (README "Phases").
    """
    before = Event(0)
    events: Dict[int, Event] = {}
    if not planned_first:
        events[0] = Event(0, joins=[a for a in inst.agents if a not in inst.paths and inst.join_time(a) == 0])
    for fact in instance_facts(inst):
        time = time_of(fact).number
        if planned_first and time == 0 and fact.name not in ("join", "delay", "position"):
            add_fact({0: before}, fact)
        elif not planned_first and fact.name == "join" and time == 0:
            continue  # already among the t=0 joiners
        else:
            add_fact(events, fact)
    return before, events


def of_batch(symbols: Sequence[Symbol], inst: Instance, last: int,
             horizon: str = "absolute") -> Tuple[Instance, Dict[int, Event]]:
    """An online batch: its new agents (as an instance) and its events by time.

    A batch may introduce agents (``agent/start/goal`` with ``join/2``) and
    hold ``leave/2``, ``block/2``, ``retarget/3``, ``delay/3``,
    ``position/3`` facts, all at times no earlier than ``last``, the last
    event processed.  (Whether a delay or position can happen is checked
    when the event is applied: :meth:`dmapf.fleet.Deviations.deviations`.)
    """
    fresh = from_symbols([s for s in symbols if s.name in AGENT_SIGNATURES])
    for a in fresh.agents:
        if a in inst.start:
            raise InputError(f"agent({a}): agent {a} exists already")
        if a not in fresh.start or a not in fresh.goal:
            raise InputError(f"agent({a}): a new agent needs start/2 and goal/2")
        for v in (fresh.start[a], fresh.goal[a]):
            if v not in inst.adj:
                raise InputError(f"agent({a}): {v} is not a vertex")
    events: Dict[int, Event] = {}
    leaves = {s.arguments[0]: s for s in symbols if s.name == "leave" and len(s.arguments) == 2}
    for sym in symbols:
        if sym.name in AGENT_SIGNATURES:
            continue
        if EVENT_SIGNATURES.get(sym.name) != len(sym.arguments):
            raise InputError(f"{sym}: not an event fact (agent/1, start/2, goal/2, join/2, "
                             f"leave/2, block/2, retarget/3, delay/3, position/3)")
        when = time_of(sym)
        if when.type != SymbolType.Number:
            raise InputError(f"{sym}: the time {when} is not an integer")
        if when.number < last:
            raise InputError(f"{sym}: time {when.number} is before the last event time {last}")
        if horizon == "absolute" and inst.makespan is not None and when.number > inst.makespan:
            raise InputError(f"{sym}: the time {when.number} is after the makespan {inst.makespan}")
        if sym.name in ("block", "retarget") and sym.arguments[-2] not in inst.adj:
            raise InputError(f"{sym}: {sym.arguments[-2]} is not a vertex")
        agent = sym.arguments[0] if sym.name != "block" else None
        if agent is not None and agent not in inst.start and agent not in fresh.start:
            raise InputError(f"{sym}: unknown agent {agent}")
        if sym.name == "join":
            if agent in inst.start:
                raise InputError(f"{sym}: agent {agent} exists already (an agent joins once)")
            if agent in fresh.joins:
                raise InputError(f"{sym}: a second join/2 of agent {agent} (it joins once, "
                                 f"at t={fresh.joins[agent]})")
            fresh.joins[agent] = when.number
        problem = _deviation_problem(sym, inst) or _leave_problem(sym, inst, leaves)
        if problem:
            raise InputError(f"{sym}: {problem}")
        add_fact(events, sym)
    for a in fresh.agents:
        if a not in fresh.joins:
            raise InputError(f"agent({a}): a new agent needs join/2")
    return fresh, events


def _leave_problem(sym: Symbol, inst: Instance, leaves: Dict[Agent, Symbol]) -> str:
    """A second leave of an agent, or a delay or position at or after its leave ('' if none)."""
    agent = sym.arguments[0]
    if sym.name == "leave" and (agent in inst.leaves or leaves.get(agent) != sym):
        first = f"leave({agent},{inst.leaves[agent]})" if agent in inst.leaves else str(leaves[agent])
        return f"a second leave/2 of agent {agent} (it leaves once: {first})"
    left = inst.leaves.get(agent, leaves[agent].arguments[1].number if agent in leaves
                           and leaves[agent].arguments[1].type == SymbolType.Number else None)
    if sym.name in ("delay", "position") and left is not None and time_of(sym).number >= left:
        return f"agent {agent} leaves at t={left}, so nothing can happen to it from then on"
    return ""


def _deviation_problem(sym: Symbol, inst: Instance) -> str:
    """Why a ``delay/3`` or ``position/3`` fact of a batch is malformed ('' if it is not)."""
    if sym.name == "delay":
        steps = sym.arguments[2]
        if steps.type != SymbolType.Number or steps.number < 1:
            return f"the delay {steps} is not a positive integer"
    if sym.name == "position" and sym.arguments[1] not in inst.adj:
        return f"{sym.arguments[1]} is not a vertex"
    return ""


def cuts(ev: Event, plans: Dict[Agent, Dict[int, Vertex]]) -> Dict[Agent, Tuple[int, bool]]:
    """What an event that was never processed (the run stopped) does to the
    plans: the agents whose plans it would invalidate, the time their plans
    must end, and whether the agent is then ``stopped`` (a leave just ends it).

    A block of V at T cuts every plan on V after T; a leave, retarget, delay
    or position of A at T cuts A's plan at T.
    """
    t = ev.time
    out: Dict[Agent, Tuple[int, bool]] = {}
    for v in ev.blocks:
        out.update((a, (t, True)) for a, cells in plans.items()
                   if any(c == v for tt, c in cells.items() if tt > t))
    for a in [*(a for a, _ in ev.retargets), *(a for a, _ in ev.delays), *(a for a, _ in ev.positions)]:
        if a in plans and max(plans[a]) >= t:
            out[a] = (t, True)
    for a in ev.leaves:
        if a in plans and max(plans[a]) > t and a not in out:
            out[a] = (t, False)
    return out
