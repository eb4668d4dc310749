"""The one Python definition of a conflict between plans.

The solver's definition is ``encodings/conflict.lp``; this is its plain
Python twin for the places that must not depend on the solver: the instance
checks, the validator, and the guards of the retime tier.  Two agents
conflict at time T when they are on one vertex at T (*vertex conflict*), or
when they cross one edge in opposite directions between T-1 and T (*swap*).
Following (moving into a vertex that another agent leaves at the same step)
is allowed.
"""
from __future__ import annotations

from collections import defaultdict
from typing import Dict, List, NamedTuple, Optional, Set, Tuple

from clingo.symbol import Symbol

Agent = Symbol
Vertex = Symbol
Plan = Dict[int, Vertex]


class Conflict(NamedTuple):
    """Two agents at one vertex (``other is None``) or swapping over an edge.

    For a swap, ``first`` moves from ``vertex`` to ``other`` between
    ``time - 1`` and ``time`` while ``second`` moves the other way.
    """

    time: int
    first: Agent
    second: Agent
    vertex: Vertex
    other: Optional[Vertex] = None


def _index(plans: Dict[Agent, Plan], since: int) -> Tuple[Dict, Dict]:
    """Who is where (``(t, v)``) and who moves over which edge (``(t, u, v)``)."""
    occupants: Dict[Tuple[int, Vertex], List[Agent]] = defaultdict(list)
    movers: Dict[Tuple[int, Vertex, Vertex], List[Agent]] = defaultdict(list)
    for agent in sorted(plans):
        plan = plans[agent]
        for time in sorted(plan):
            if time < since:
                continue
            occupants[(time, plan[time])].append(agent)
            before = plan.get(time - 1)
            if before is not None and before != plan[time] and time > since:
                movers[(time, before, plan[time])].append(agent)
    return occupants, movers


def conflicts(plans: Dict[Agent, Plan], since: int = 0) -> List[Conflict]:
    """Vertex and swap conflicts between plans (from ``since``), by time and agents."""
    occupants, movers = _index(plans, since)
    found = [Conflict(time, a, b, vertex)
             for (time, vertex), agents in occupants.items()
             for i, a in enumerate(agents) for b in agents[i + 1:]]
    for (time, u, v), agents in movers.items():
        if u < v:
            for a in agents:
                for b in movers.get((time, v, u), ()):
                    found.append(Conflict(time, a, b, u, v) if a < b else Conflict(time, b, a, v, u))
    return sorted(found, key=lambda c: (c.time, c.first, c.second, c.other is not None, c.vertex))


def collisions(plans: Dict[Agent, Plan], others: Dict[Agent, Plan], since: int) -> Tuple[Set[Agent], Set[Agent]]:
    """The agents of ``plans`` that conflict with ``others`` from ``since``, and
    the agents of ``others`` they hit (conflicts within one side are ignored)."""
    mine = set(plans)
    joined = dict(others)
    joined.update(plans)
    collided: Set[Agent] = set()
    hit: Set[Agent] = set()
    for c in conflicts(joined, since):
        if (c.first in mine) != (c.second in mine):
            a, b = (c.first, c.second) if c.first in mine else (c.second, c.first)
            collided.add(a)
            hit.add(b)
    return collided, hit
