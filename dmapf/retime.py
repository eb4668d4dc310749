"""The retime tier of ``--strategy retime``: delay before reroute.

When step 1 of an event (plan the new agents with every other plan fixed)
fails, the conflicts are first repaired by changing only the *timing* of
existing agents along their own routes (``encodings/retime.lp``, solved
with clingo-dl); only if that fails does the conflict resolution of
``control.py`` reroute agents.

1. Step 1 as in :meth:`dmapf.control.Steps.step1`; if it succeeds, done.
2. Tentative plans: the new agents replanned with collisions against all
   fixed plans as weak constraints (as in step 3c, without committing);
   the existing agents they hit are the agents to retime, R.
3. One solve: the new agents in the Boolean encoding (their slots), R in
   difference logic (``arr(E,A,I)``: arrival at route position I), every
   other plan fixed.  Preferences: the sum of costs of the new agents plus
   the delay of R, then the fewest arrivals moved.
4. If satisfiable, R's retimed plans are read from the clingo-dl
   assignment and committed with the new agents' plans; otherwise the
   tier returns ``False`` with every plan unchanged.

The flow is :meth:`dmapf.strategies.Strategies.retime`; this module holds its clingo-dl
pieces: the route timings, the facts of ``retime(e)``, reading the
assignment, and a guard that the retimed plans collide with nothing.
"""
from __future__ import annotations

from typing import Dict, List, Sequence, Set, Tuple

from clingo.symbol import Function, Number, Symbol

from .conflicts import collisions
from .grounding import Outcome
from .parts import Parts
from .state import State, stays

Agent = Symbol
Vertex = Symbol
Cells = Dict[int, Vertex]


class Timing:
    """A retimed agent: its route from ``t0`` and the current arrivals."""

    def __init__(self, agent: Agent, cells: Cells, t0: int, end: int) -> None:
        self.agent = agent
        self.route: List[Vertex] = []
        #: arrival time of the current plan at each route position
        self.was: List[int] = []
        for t in sorted(cells):
            if t >= t0 and (not self.route or self.route[-1] != cells[t]):
                self.route.append(cells[t])
                self.was.append(t)
        self.end = end
        #: the plan stops before the end of presence: it vanishes on arrival
        self.vanishes = max(cells) < end

    def cells(self, arrivals: Sequence[int]) -> Cells:
        """The plan from ``arrivals[i]`` (route positions 0..L, then L+1)."""
        out: Cells = {}
        last = len(self.route) - 1
        for i, v in enumerate(self.route):
            hi = arrivals[i + 1] - 1 if i < last else (arrivals[i] if self.vanishes else self.end)
            for t in range(arrivals[i], hi + 1):
                out[t] = v
        return out


def facts(parts: Parts, state: State, e: int, t: int, timings: Dict[Agent, Timing],
          fixed: List[Agent], slots: Dict[Agent, int]) -> str:
    """The facts of ``retime(e)`` (see the header of encodings/retime.lp)."""
    s = parts.s
    lines = [f"event_time({e},{t})."]
    lines += [f"new_slot({e},{p})." for p in sorted(slots.values())]
    on_route: Set[Vertex] = set()
    reverse_moves: Set[Tuple[Vertex, Vertex]] = set()  # (U,V): a route moves V -> U
    for a, timing in timings.items():
        sa = s(a)
        last = len(timing.route) - 1
        lines.append(f"route_end({e},{sa},{last},{timing.end}).")
        if timing.vanishes:
            lines.append(f"vanishes({e},{sa}).")
        if state.held.get(a, t) > t:  # a delay holds it on route[0]
            lines.append(f"hold_until({e},{sa},{state.held[a]}).")
        for i, (v, w) in enumerate(zip(timing.route, timing.was)):
            lines.append(f"visit({e},{sa},{i},{s(v)}). was({e},{sa},{i},{w}).")
        on_route.update(timing.route)
        reverse_moves.update(zip(timing.route[1:], timing.route))
    for b in fixed:
        cells = state.plan[b]
        future = {tt: v for tt, v in cells.items() if tt >= t}
        for v, lo, hi in stays(future):
            if v in on_route:
                lines.append(f"stay({e},{s(v)},{lo},{hi}).")
        for tt in sorted(future):
            u, v = cells.get(tt - 1), cells[tt]
            if tt > t and u is not None and u != v and (u, v) in reverse_moves:
                lines.append(f"fixed_move({e},{s(u)},{s(v)},{tt}).")
    since: Dict[Vertex, int] = {}
    for v, tb in state.blocked:
        if v in on_route:
            since[v] = min(tb, since.get(v, tb))
    lines += [f"blocked_since({e},{s(v)},{tb})." for v, tb in since.items()]
    return "\n".join(lines)


def read(best: Outcome, e: int, t: int, timings: Dict[Agent, Timing]) -> Tuple[Dict[Agent, Cells], int]:
    """The retimed plans from the clingo-dl assignment, and their total delay."""
    zero = best.dl.get("0", 0)
    out: Dict[Agent, Cells] = {}
    delay = 0
    for a, timing in timings.items():
        arrivals = [best.dl[str(Function("arr", [Number(e), a, Number(i)]))] - zero
                    for i in range(len(timing.route) + 1)]
        assert arrivals[0] == t and all(x < y for x, y in zip(arrivals, arrivals[1:])) \
            and arrivals[-2] <= timing.end, (a, arrivals)
        out[a] = timing.cells(arrivals)
        delay += max(0, arrivals[-2] - timing.was[-1])
    return out, delay


def check(t: int, planned: Dict[Agent, Cells], retimed: Dict[Agent, Cells], others: Dict[Agent, Cells]) -> None:
    """The new and retimed plans collide with nothing (a guard on the encoding)."""
    ours = dict(planned)
    ours.update(retimed)
    agents = sorted(ours)
    for i, a in enumerate(agents):
        rest = {b: ours[b] for b in agents[i + 1:]}
        rest.update(others)
        collided, hit = collisions({a: ours[a]}, rest, t)
        if collided:
            raise RuntimeError(f"retime tier: the plan of {a} collides with "
                               f"{{{','.join(str(b) for b in sorted(hit))}}} from t={t} (an encoding bug)")
