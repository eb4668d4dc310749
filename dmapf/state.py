"""The state of a run: plans, goals, presence, blocked cells, distances, windows.

Everything here is plain Python over the instance graph; nothing talks to
clingo.  A *window* says where a replanned agent may be when (README
"Windows"): reachability from where it stands and to its goal, a detour
bound on its arrival, and a corridor around one shortest route.  The
:class:`Bound` of an event grows whenever a set of agents cannot be
planned within it, up to no bound at all.
"""
from __future__ import annotations

from collections import deque
from dataclasses import dataclass
from typing import Dict, List, Optional, Set, Tuple

from clingo.symbol import Symbol, SymbolType

from .instance import Instance, bfs

Agent = Symbol
Vertex = Symbol
Cells = Dict[int, Vertex]
Window = Dict[Vertex, Tuple[int, int]]


# -- plan geometry -------------------------------------------------------------

def stays(cells: Cells) -> List[Tuple[Vertex, int, int]]:
    """The maximal intervals ``(v, lo, hi)`` a plan spends on one vertex."""
    out: List[Tuple[Vertex, int, int]] = []
    for t in sorted(cells):
        v = cells[t]
        if out and out[-1][0] == v and out[-1][2] == t - 1:
            out[-1] = (v, out[-1][1], t)
        else:
            out.append((v, t, t))
    return out


def arrival(cells: Cells, goal: Optional[Vertex]) -> Optional[int]:
    """The last arrival at ``goal``: the first time from which a plan stays there."""
    if goal is None or not cells:
        return None
    times = sorted(cells)
    if cells[times[-1]] != goal:
        return None
    first = times[-1]
    for t in reversed(times):
        if cells[t] != goal:
            break
        first = t
    return first


def route(cells: Cells, since: int) -> List[Vertex]:
    """The route of a plan from ``since`` on: its vertices without repeats."""
    out: List[Vertex] = []
    for t in sorted(cells):
        if t >= since and (not out or out[-1] != cells[t]):
            out.append(cells[t])
    return out


# -- the bound of a window -----------------------------------------------------

@dataclass(frozen=True)
class Bound:
    """How far a replanned agent may stray: ``None`` parts mean no bound."""

    slack: Optional[int]
    corridor: Optional[int]

    def grow(self) -> "Bound":
        """The next bound: both parts doubled, then none (``full``)."""
        if self.slack is None:
            return Bound(None, None)
        slack = self.slack * 2 if 0 < self.slack * 2 < 64 else (8 if self.slack == 0 else None)
        if slack is None:
            return Bound(None, None)
        corridor = None if self.corridor is None else max(1, self.corridor * 2)
        return Bound(slack, corridor)

    @property
    def full(self) -> bool:
        """No bound at all: the windows are exact."""
        return self.slack is None

    def __str__(self) -> str:
        if self.slack is None:
            return "full"
        return f"{self.slack}" + ("" if self.corridor is None else f"/corridor {self.corridor}")


def _xy(v: Vertex) -> Optional[Tuple[int, int]]:
    """The coordinates of a grid vertex ``(X,Y)``, else ``None``."""
    if v.type == SymbolType.Function and v.name == "" and len(v.arguments) == 2 \
            and all(a.type == SymbolType.Number for a in v.arguments):
        return v.arguments[0].number, v.arguments[1].number
    return None


def shortest_route(adj: Dict[Vertex, List[Vertex]], v0: Vertex, to_goal: Dict[Vertex, int]) -> List[Vertex]:
    """One shortest route from ``v0`` down ``to_goal`` distances, going straight where it can.

    On grids this keeps to aisles (fewest turns); elsewhere it takes the
    first neighbour in adjacency order.  Deterministic.
    """
    out = [v0]
    heading: Optional[Tuple[int, int]] = None
    while to_goal.get(out[-1], 0) > 0:
        u = out[-1]
        want = to_goal[u] - 1
        steps = [w for w in adj.get(u, ()) if to_goal.get(w) == want]
        pick = steps[0]
        pu = _xy(u)
        if heading is not None and pu is not None:
            for w in steps:
                pw = _xy(w)
                if pw is not None and (pw[0] - pu[0], pw[1] - pu[1]) == heading:
                    pick = w
                    break
        pw = _xy(pick)
        heading = (pw[0] - pu[0], pw[1] - pu[1]) if pu is not None and pw is not None else None
        out.append(pick)
    return out


def near(adj: Dict[Vertex, List[Vertex]], sources: List[Vertex], radius: int) -> Set[Vertex]:
    """The vertices within ``radius`` steps of any of ``sources``."""
    seen = {v: 0 for v in sources}
    queue = deque(sources)
    while queue:
        u = queue.popleft()
        if seen[u] == radius:
            continue
        for w in adj.get(u, ()):
            if w not in seen:
                seen[w] = seen[u] + 1
                queue.append(w)
    return set(seen)


class State:
    """Plans, goals, presence ends and blocked cells of a run, with windows."""

    def __init__(self, inst: Instance, horizon: str) -> None:
        self.inst = inst
        self.horizon = horizon
        self.plan: Dict[Agent, Cells] = {}
        self.goal: Dict[Agent, Vertex] = dict(inst.goal)
        self.end: Dict[Agent, int] = {a: self.end_of(a) for a in inst.agents}
        #: when each agent was last (re)planned, for ``soc_lb``
        self.planned_at: Dict[Agent, int] = {}
        self.blocked: List[Tuple[Vertex, int]] = []
        self._dist: Dict[Tuple[Vertex, bool, int], Dict[Vertex, int]] = {}

    def end_of(self, agent: Agent) -> int:
        """The last time step of an agent's presence, as far as it is known.

        A ``leave(A,T)`` is an event: it is not known before time T, so
        until then the agent plans to its goal like every other agent.
        """
        m = self.inst.makespan or 0
        return self.inst.join_time(agent) + m if self.horizon == "relative" else m

    def add_agent(self, agent: Agent) -> None:
        """Register an agent that arrived in an online batch."""
        self.goal[agent] = self.inst.goal[agent]
        self.end[agent] = self.end_of(agent)

    def present(self, t: int) -> List[Agent]:
        """Agents with a plan that covers time ``t``."""
        return [a for a in self.inst.agents if a in self.plan and t in self.plan[a]]

    def truncate(self, agent: Agent, t: int) -> None:
        """The agent's plan ends at ``t`` (it left, or stops where it stands)."""
        self.plan[agent] = {tt: v for tt, v in self.plan[agent].items() if tt <= t}

    def blocked_at(self, t: int) -> Set[Vertex]:
        """Vertices that no plan may use after time ``t``."""
        return {v for v, tb in self.blocked if tb <= t}

    def distances(self, source: Vertex, backward: bool, t: int) -> Dict[Vertex, int]:
        """BFS distances from (or, ``backward``, to) ``source`` avoiding blocks at ``t``."""
        blocked = self.blocked_at(t)
        key = (source, backward, len(blocked))
        cached = self._dist.get(key)
        if cached is None:
            graph = self.inst.radj() if backward else self.inst.adj
            cached = bfs(graph, source, blocked if backward else blocked - {source})
            if len(self._dist) > 4096:
                self._dist.clear()
            self._dist[key] = cached
        return cached

    def origin(self, agent: Agent, t0: int) -> Vertex:
        """Where the agent stands at ``t0``: its plan, else its start."""
        cells = self.plan.get(agent)
        return cells[t0] if cells is not None and t0 in cells else self.inst.start[agent]

    def reachable(self, agent: Agent, t0: int) -> bool:
        """Whether the agent can still reach its goal (if any) by the end of its presence."""
        goal = self.goal.get(agent)
        if goal is None:
            return True
        d = self.distances(goal, True, t0).get(self.origin(agent, t0))
        return d is not None and t0 + d <= self.end[agent]

    def window(self, agent: Agent, t0: int, bound: Bound) -> Optional[Window]:
        """Where the agent may be when from ``t0``: ``None`` if its goal is unreachable."""
        te, goal = self.end[agent], self.goal.get(agent)
        v0 = self.origin(agent, t0)
        d1 = self.distances(v0, False, t0)
        cells: Window = {}
        if goal is None:
            for v, a in d1.items():
                if t0 + a <= te:
                    cells[v] = (t0 + a, te)
            return self._with_current(agent, t0, te, cells)
        d2 = self.distances(goal, True, t0)
        if v0 not in d2 or t0 + d2[v0] > te:
            return None
        lane = None
        if bound.corridor is not None:
            lane = near(self.inst.adj, shortest_route(self.inst.adj, v0, d2), bound.corridor)
        # the detour bound: arrive for good within `slack` steps of the
        # shortest arrival; only the goal may be occupied after that
        deadline = te if bound.slack is None else min(te, t0 + d2[v0] + bound.slack)
        for v, a in d1.items():
            b = d2.get(v)
            if b is None or (lane is not None and v not in lane):
                continue
            hi = te if v == goal else deadline - b
            if t0 + a <= hi:
                cells[v] = (t0 + a, hi)
        return self._with_current(agent, t0, te, cells)

    def _with_current(self, agent: Agent, t0: int, te: int, cells: Window) -> Window:
        """Widen a window so that the agent's current plan fits (if it avoids blocks)."""
        current = self.plan.get(agent)
        if current is not None and not (self.blocked_at(t0) & set(current.values())):
            for t, v in current.items():
                if t0 <= t <= te:
                    lo, hi = cells.get(v, (t, t))
                    cells[v] = (min(lo, t), max(hi, t))
        return cells
