"""The state of a run: plans, goals, presence, blocked cells, distances, windows.

Everything here is plain Python over the instance graph; nothing talks to
clingo.  A *window* says where a replanned agent may be when (README
"Windows"): reachability from where it stands and to its goal, a detour
bound on its arrival, and a corridor around one shortest route.  The
:class:`Bound` of an event grows whenever a set of agents cannot be
planned within it, up to no bound at all.
"""
from __future__ import annotations

import itertools
from collections import OrderedDict
from dataclasses import dataclass
from typing import Any, Dict, Iterable, List, Optional, Set, Tuple

from clingo.symbol import Symbol

from .instance import Graph, Instance, bfs

Agent = Symbol
Vertex = Symbol
Cells = Dict[int, Vertex]
Window = Dict[Vertex, Tuple[int, int]]

#: BFS distance lists kept (each one int per vertex)
CACHE = 512
#: the corridor applies only to windows with more positions than this (on
#: the paper's grids, up to 70x70, windows stay exact within the slack)
CORRIDOR_FROM = 4000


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
    #: the last rung before ``full``: the window keeps the straight lane
    #: beside the way around parked agents, so it holds every narrower window
    both: bool = False

    def grow(self) -> "Bound":
        """The next bound: the slack doubled and the corridor one wider, then none (``full``).

        The slack grows faster: in narrow aisles an agent mostly needs time
        to wait in a side gap, which a corridor of 1-2 cells already holds
        (measured on the warehouse map: doubling both made slots 2x larger).
        After a slack of 128 (and a corridor of 7 from 2) comes one more
        rung, ``both lanes``, and then ``full``: on a large map that is the
        whole map at every time (a slot of 336,000 positions on the 161x63
        warehouse, 37 s to ground, and the next agent's, linked to it,
        minutes), so the rungs before it are worth trying.  Where others park
        for good, a corridor follows the way around them; the straight lane
        is in it only while that way is longer than the slack, so a wider
        rung can lose a narrower one's plans.  The ``both lanes`` rung holds
        every narrower window (measured on the warehouse with 200 agents and
        20 joining: agent 36's final plan lay inside its windows at 4 and 8,
        but not at 16 or 32, where it passes a cell before its owner parks).
        """
        if self.slack is None or self.both:
            return Bound(None, None)
        slack = self.slack * 2 if 0 < self.slack * 2 <= 128 else (8 if self.slack == 0 else None)
        if slack is None:
            return Bound(None, None) if self.corridor is None else Bound(self.slack, self.corridor, True)
        return Bound(slack, None if self.corridor is None else self.corridor + 1)

    def grow_to(self, slack: int) -> "Bound":
        """The next bound, or a later one below ``both lanes`` whose slack reaches ``slack``."""
        bound = self.grow()
        while bound.slack is not None and not bound.both and bound.slack < slack:
            wider = bound.grow()
            if wider.full or wider.both:
                break
            bound = wider
        return bound

    def covers(self, other: "Bound") -> bool:
        """Whether this bound is at least as wide as ``other`` (bounds grow along one chain)."""
        return self.slack is None or (other.slack is not None and (self.slack, self.both) >= (other.slack, other.both))

    @property
    def full(self) -> bool:
        """No bound at all: the windows are exact."""
        return self.slack is None

    def __str__(self) -> str:
        if self.slack is None:
            return "full"
        return (f"{self.slack}" + ("" if self.corridor is None else f"/corridor {self.corridor}")
                + (", both lanes" if self.both else ""))


def shortest_route(g: Graph, v0: int, to_goal: List[int]) -> List[int]:
    """One shortest route from vertex ``v0`` down ``to_goal`` distances, going
    straight where it can (on grids: along aisles, fewest turns); elsewhere
    the first neighbour in adjacency order.  Deterministic."""
    out = [v0]
    heading: Optional[Tuple[int, int]] = None
    while to_goal[out[-1]] > 0:
        u = out[-1]
        want = to_goal[u] - 1
        steps = [w for w in g.succ[u] if to_goal[w] == want]
        pick = steps[0]
        pu = g.coords[u]
        if heading is not None and pu is not None:
            for w in steps:
                pw = g.coords[w]
                if pw is not None and (pw[0] - pu[0], pw[1] - pu[1]) == heading:
                    pick = w
                    break
        pw = g.coords[pick]
        heading = (pw[0] - pu[0], pw[1] - pu[1]) if pu is not None and pw is not None else None
        out.append(pick)
    return out


def near(g: Graph, route: List[int], radius: int) -> List[int]:
    """The lane of a route: vertices within ``radius`` of it.

    On grids the distance is geometric (``|dx| + |dy|``), so that a lane
    around an aisle also holds the next aisle behind a row of shelves (a
    detour around a parked robot); elsewhere it is the number of steps in
    either direction.
    """
    if g.where is not None:
        where = g.where
        seen: Dict[int, None] = {}
        ball = [(dx, dy) for dx in range(-radius, radius + 1)
                for dy in range(-(radius - abs(dx)), radius - abs(dx) + 1)]
        for v in route:
            x, y = g.coords[v]  # type: ignore[misc]
            for dx, dy in ball:
                w = where.get((x + dx, y + dy))
                if w is not None:
                    seen[w] = None
        return list(seen)
    steps = {v: 0 for v in route}
    frontier = list(steps)
    for d in range(1, radius + 1):
        nxt = []
        for u in frontier:
            for w in itertools.chain(g.succ[u], g.pred[u]):
                if w not in steps:
                    steps[w] = d
                    nxt.append(w)
        frontier = nxt
    return list(steps)


class State:
    """Plans, goals, presence ends and blocked cells of a run, with windows."""

    def __init__(self, inst: Instance, horizon: str, vanish: bool = False) -> None:
        self.inst = inst
        self.horizon = horizon
        #: agents leave the map at their goals (nobody parks)
        self.vanish = vanish
        self.plan: Dict[Agent, Cells] = {}
        #: plans a new window must hold besides the current one (min-change: the
        #: plans before the event, so that keeping them stays possible)
        self.also: Dict[Agent, Cells] = {}
        self.goal: Dict[Agent, Vertex] = dict(inst.goal)
        self.end: Dict[Agent, int] = {a: self.end_of(a) for a in inst.agents}
        #: when each agent was last (re)planned, for ``soc_lb``
        self.planned_at: Dict[Agent, int] = {}
        self.blocked: List[Tuple[Vertex, int]] = []
        #: joiners that wait at the entrance: the time they enter (README "Events")
        self.entry: Dict[Agent, int] = {}
        #: agents held where they stand by a delay: the last time of the hold
        self.held: Dict[Agent, int] = {}
        self.graph = inst.graph()
        #: BFS distances by (source, backward, blocked count), or by (goal, avoided cells)
        self._cache: "OrderedDict[Any, List[int]]" = OrderedDict()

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
        """Agents with a plan that covers time ``t``, or that have yet to enter (their
        plan starts after ``t``: a joiner waiting at the entrance)."""
        return [a for a in self.inst.agents if a in self.plan and self.plan[a]
                and (t in self.plan[a] or min(self.plan[a]) > t)]

    def on_map(self, agent: Agent, t: int) -> bool:
        """Whether the agent's plan has it on the map at ``t``."""
        return t in self.plan.get(agent, {})

    def occupant(self, v: Vertex, t: int, but: Optional[Agent] = None) -> Optional[Agent]:
        """The agent whose plan is at ``v`` at ``t`` (other than ``but``), if any."""
        for a, cells in self.plan.items():
            if a != but and cells.get(t) == v:
                return a
        return None

    def first_free(self, v: Vertex, since: int, until: int, taken: Set[Tuple[Vertex, int]]) -> Optional[int]:
        """The first time in ``since..until`` at which no plan (nor ``taken``) is at ``v``."""
        busy = {t for cells in self.plan.values() for t, w in cells.items() if w == v and since <= t <= until}
        busy |= {t for w, t in taken if w == v}
        return next((t for t in range(since, until + 1) if t not in busy), None)

    def truncate(self, agent: Agent, t: int) -> None:
        """The agent's plan ends at ``t`` (it left, or stops where it stands)."""
        self.plan[agent] = {tt: v for tt, v in self.plan[agent].items() if tt <= t}

    def blocked_at(self, t: int) -> Set[Vertex]:
        """Vertices that no plan may use after time ``t``."""
        return {v for v, tb in self.blocked if tb <= t}

    def _dist(self, source: Vertex, backward: bool, t: int) -> List[int]:
        """BFS distances (by vertex index, -1 unreachable) from (or, ``backward``,
        to) ``source``, avoiding the cells blocked at ``t`` (LRU-cached)."""
        blocked = self.blocked_at(t)
        key = (source, backward, len(blocked))
        cached = self._cached(key)
        if cached is not None:
            return cached
        g = self.graph
        stop = {g.index[v] for v in blocked if v in g.index}
        i = g.index[source]
        if backward and i in stop:
            return self._keep(key, [-1] * len(g.verts))
        return self._keep(key, bfs(g.pred if backward else g.succ, i, stop - {i}))

    def _cached(self, key: Any) -> Optional[List[int]]:
        """The distances cached under ``key`` (now the most recently used), or ``None``."""
        dist = self._cache.get(key)
        if dist is not None:
            self._cache.move_to_end(key)
        return dist

    def _keep(self, key: Any, dist: List[int]) -> List[int]:
        """Cache ``dist`` under ``key`` (least recently used first out)."""
        self._cache[key] = dist
        if len(self._cache) > CACHE:
            self._cache.popitem(last=False)
        return dist

    def distance(self, u: Vertex, v: Vertex, t: int) -> Optional[int]:
        """The BFS distance from ``u`` to ``v`` avoiding the cells blocked at ``t``."""
        d = self._dist(v, True, t)[self.graph.index[u]]
        return None if d < 0 else d

    def origin(self, agent: Agent, t0: int) -> Vertex:
        """Where the agent stands at ``t0``: its plan, else its start."""
        cells = self.plan.get(agent)
        return cells[t0] if cells is not None and t0 in cells else self.inst.start[agent]

    def earliest_arrival(self, agent: Agent, t0: int) -> Optional[int]:
        """The earliest time the agent can be at its goal, planned from ``t0`` (or
        from its entry if it is yet to enter); ``None`` without a goal or a way there."""
        t0 = max(t0, self.entry.get(agent, t0))
        goal = self.goal.get(agent)
        d = None if goal is None else self.distance(self.origin(agent, t0), goal, t0)
        return None if d is None else t0 + d

    def reachable(self, agent: Agent, t0: int) -> bool:
        """Whether the agent can still reach its goal (if any) by the end of its presence
        (from ``t0``, or from its entry if it is yet to enter)."""
        if agent not in self.goal:
            return True
        arrival = self.earliest_arrival(agent, t0)
        return arrival is not None and arrival <= self.end[agent]

    def goal_wait(self, agent: Agent, t0: int) -> int:
        """The steps beyond its shortest arrival from ``t0`` before the agent can
        stay at its goal: another plan passes the goal until then (0 if none)."""
        goal = self.goal.get(agent)
        if goal is None or self.vanish:
            return 0
        last = max((t for b, cells in self.plan.items() if b != agent
                    for t, v in cells.items() if v == goal and t >= t0), default=None)
        arrival = None if last is None else self.earliest_arrival(agent, t0)
        return 0 if arrival is None else max(0, last + 1 - arrival)

    def window(self, agent: Agent, t0: int, bound: Bound) -> Optional[Window]:
        """Where the agent may be when from ``t0``: ``None`` if its goal is unreachable."""
        g, te, goal = self.graph, self.end[agent], self.goal.get(agent)
        v0 = g.index[self.origin(agent, t0)]
        d1 = self._dist(g.verts[v0], False, t0)
        cells: Window = {}
        if goal is None:
            for i, a in enumerate(d1):
                if 0 <= a and t0 + a <= te:
                    cells[g.verts[i]] = (t0 + a, te)
            return self._with_current(agent, t0, te, cells)
        d2 = self._dist(goal, True, t0)
        if d2[v0] < 0 or t0 + d2[v0] > te:
            return None
        # the detour bound: arrive for good within `slack` steps of the
        # shortest arrival; only the goal may be occupied after that
        deadline = te if bound.slack is None else min(te, t0 + d2[v0] + bound.slack)
        cells = self._cells(range(len(g.verts)), d1, d2, t0, te, deadline, goal)
        if bound.corridor is not None and sum(hi - lo + 1 for lo, hi in cells.values()) > CORRIDOR_FROM:
            around, extra = self._around_parked(agent, t0, v0, d2, bound)
            lane = near(g, shortest_route(g, v0, around), bound.corridor)
            # both lanes, and the time for the way around: where that way is
            # longer than the slack, and always at the `both lanes` rung
            if extra or bound.both:
                lane = list(dict.fromkeys(lane + near(g, shortest_route(g, v0, d2), bound.corridor)))
                deadline = min(te, deadline + extra)
            cells = self._cells(lane, d1, d2, t0, te, deadline, goal)
        return self._with_current(agent, t0, te, cells)

    def _cells(self, lane: Iterable[int], d1: List[int], d2: List[int], t0: int, te: int,
               deadline: int, goal: Vertex) -> Window:
        """The window over the vertices of ``lane``: reachable in time, and back to the goal by the deadline."""
        g = self.graph
        gi = g.index[goal]
        cells: Window = {}
        for i in lane:
            a, b = d1[i], d2[i]
            if a < 0 or b < 0:
                continue
            # the goal is kept to the end, unless the agent vanishes on arrival
            hi = (deadline if self.vanish else te) if i == gi else deadline - b
            if t0 + a <= hi:
                cells[g.verts[i]] = (t0 + a, hi)
        return cells

    def _around_parked(self, agent: Agent, t0: int, v0: int, d2: List[int], bound: Bound) -> Tuple[List[int], int]:
        """Distances to the goal for the corridor's route: around the cells where
        other agents park for good, else ``d2``; and how many steps longer than
        the slack allows that way is (0 if it fits)."""
        g, goal = self.graph, self.goal[agent]
        if self.vanish:
            return d2, 0
        # where the others stay for good: the ends of their plans (also
        # avoiding the goals of agents not planned yet measured 2.3x slower)
        parked = {g.index[cells[max(cells)]] for b, cells in self.plan.items()
                  if b != agent and cells and max(cells) >= self.end[b]}
        parked.discard(g.index[goal])
        parked.discard(v0)
        if not parked:
            return d2, 0
        avoid = frozenset(parked | {g.index[v] for v in self.blocked_at(t0)})
        around = self._cached((goal, avoid))  # (the slots of one event share it)
        if around is None:
            around = self._keep((goal, avoid), bfs(g.pred, g.index[goal], set(avoid)))
        if around[v0] < 0:
            return d2, 0
        return around, max(0, around[v0] - d2[v0] - (bound.slack or 0))

    def _with_current(self, agent: Agent, t0: int, te: int, cells: Window) -> Window:
        """Widen a window so that the agent's current plan (and its plan in
        :attr:`also`) fits, if it avoids blocks."""
        for current in (self.plan.get(agent), self.also.get(agent)):
            if current is not None and not (self.blocked_at(t0) & set(current.values())):
                for t, v in current.items():
                    if t0 <= t <= te:
                        lo, hi = cells.get(v, (t, t))
                        cells[v] = (min(lo, t), max(hi, t))
        return cells
