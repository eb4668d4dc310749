"""Deterministic instance generators (by seed).

* :func:`plain` -- random plain MAPF on an n x n grid.
* :func:`table1` -- the seed paper's Table 1 families: an empty n x n grid,
  E existing agents with random distinct starts and goals off the corners,
  planned once and written as ``path/3``; 1-4 new agents from different
  corners to the opposite corners with zero slack, M = 2(n-1).  An
  instance is emitted only if step 1 fails on it (checked by solving).

* :func:`dense` -- the crowded regime (issue 16): like :func:`table1`, but
  the existing plans are optimised (sum of costs, so they wait at their
  goals instead of wandering) and the K new agents have random tasks.
* :func:`warehouse` -- a MovingAI warehouse map with E existing agents whose
  plans execute and K agents joining at time T (scenario rows).
* :func:`aisles` -- robots parked in narrow aisles with side pockets, and one
  new robot per aisle that has to pass them all: every parked robot of an
  aisle must step aside, so the minimum subset is large (the subset search
  of step 3a is what the instance exercises).

Command line: ``python -m dmapf.generate table1 N E K --seed S``,
``python -m dmapf.generate dense N E K --seed S``,
``python -m dmapf.generate warehouse MAP SCEN E K --seed S``,
``python -m dmapf.generate aisles AISLES PARKED LENGTH --seed S`` or
``python -m dmapf.generate plain N A --makespan M --seed S``.
"""
from __future__ import annotations

import argparse
import functools
import random
import sys
from typing import List, Optional, Sequence, Tuple

from dmapf.report import EventLog, Step

#: the paper's Table 1 families: grid size -> number of existing agents
TABLE1_EXISTING = {20: 28, 30: 28, 40: 42, 50: 38, 70: 46}

Cell = Tuple[int, int]


def corners(n: int) -> List[Tuple[Cell, Cell]]:
    """Corner-to-opposite-corner tasks, in the order new agents use them."""
    m = n - 1
    return [((0, 0), (m, m)), ((m, m), (0, 0)), ((0, m), (m, 0)), ((m, 0), (0, m)),
            ((0, m // 2), (m, m // 2)), ((m // 2, 0), (m // 2, m)),
            ((m, m // 2), (0, m // 2)), ((m // 2, m), (m // 2, 0))]


def facts(n: int, tasks: Sequence[Tuple[Cell, Cell]], makespan: int,
          obstacles: Sequence[Cell] = (), header: str = "") -> str:
    """Instance text for a grid with the given start/goal tasks (agents 1..)."""
    lines = [f"% {header}"] if header else []
    lines.append(f"grid({n},{n}).")
    if obstacles:
        lines.append("obstacle(" + ";".join(f"({x},{y})" for x, y in obstacles) + ").")
    lines.append(f"agent(1..{len(tasks)}).")
    for i, ((sx, sy), (gx, gy)) in enumerate(tasks, start=1):
        lines.append(f"start({i},({sx},{sy})). goal({i},({gx},{gy})).")
    lines.append(f"makespan({makespan}).")
    return "\n".join(lines) + "\n"


def random_tasks(n: int, count: int, rng: random.Random, avoid: Sequence[Cell] = (),
                 blocked: Sequence[Cell] = ()) -> List[Tuple[Cell, Cell]]:
    """Distinct random starts and distinct random goals, avoiding ``avoid``."""
    cells = [(x, y) for y in range(n) for x in range(n) if (x, y) not in set(avoid) | set(blocked)]
    starts = rng.sample(cells, count)
    goals = rng.sample(cells, count)
    return list(zip(starts, goals))


def plain(n: int, agents: int, seed: int, makespan: Optional[int] = None,
          density: float = 0.0) -> str:
    """Random plain MAPF on an n x n grid (optionally with obstacles)."""
    rng = random.Random(seed)
    cells = [(x, y) for y in range(n) for x in range(n)]
    obstacles = sorted(rng.sample(cells, int(density * n * n))) if density else []
    tasks = random_tasks(n, agents, rng, blocked=obstacles)
    m = makespan if makespan is not None else 2 * (n - 1)
    return facts(n, tasks, m, obstacles, f"plain MAPF {n}x{n}, {agents} agents, seed {seed}")


def table1(n: int, existing: int, new: int, seed: int, tries: int = 20,
           slack: str = "8", check_limit: Optional[float] = 60.0,
           fallback: bool = False) -> str:
    """A Table-1 instance on which step 1 fails (redrawn until it does).

    With ``fallback``, after ``tries`` draws in which step 1 always succeeds
    the first draw is returned, marked so in its header: on grids from 30x30
    on, with existing plans that wait at their goals, zero-slack corner
    agents almost always find a way (measured: 0 failing draws in 10 for
    30x30), unlike the seed's unoptimised plans.

    The check runs the conflict strategy until step 1 fails
    (:func:`step1_fails`); ``check_limit`` seconds bound a run where it does not.
    """

    m = 2 * (n - 1)
    first: Optional[str] = None
    for attempt in range(tries):
        drawn = _existing(n, existing, seed, attempt, slack, max(4, new))
        if drawn is None:
            continue
        tasks, paths = drawn
        new_tasks = corners(n)[:new]
        lines = [f"% Table-1 family {n}x{n}: {existing} existing agents (planned once), "
                 f"{new} new corner agents, makespan {m}, seed {seed} (draw {attempt})",
                 f"grid({n},{n}).", f"agent(1..{existing + new}).", f"makespan({m})."]
        for i, ((sx, sy), (gx, gy)) in enumerate(tasks + new_tasks, start=1):
            lines.append(f"start({i},({sx},{sy})). goal({i},({gx},{gy})).")
        lines.append(paths)
        text = "\n".join(lines) + "\n"
        if step1_fails(text, check_limit):
            return text
        first = first or text
    if fallback and first is not None:
        return f"% NOTE: step 1 succeeds on this draw (no failing draw in {tries})\n" + first
    raise RuntimeError(f"no {n}x{n} instance with a failing step 1 in {tries} draws")


class _StepOneFailed(Exception):
    """Raised by :class:`_Watch` at the first failing step 1."""


class _Watch(EventLog):
    """An event log that ends the run at the first failing step 1."""

    def add(self, kind: str, t: int, text: str, **fields: object) -> Step:
        if kind == "step1" and fields.get("sat") is False:
            raise _StepOneFailed()
        return super().add(kind, t, text, **fields)


def step1_fails(text: str, check_limit: Optional[float] = 60.0) -> bool:
    """Whether step 1 fails on an instance: the conflict strategy is run and
    stopped at the first failing step 1 (the rest of a hard draw's solve
    could take minutes; ``check_limit`` bounds a run in which it succeeds)."""
    from dmapf.app import solve_text as run_text  # the generator plans with dmapf itself
    from dmapf.options import Options

    try:
        run_text(text, Options(strategy="conflict", quality="any", time_limit=check_limit), log=_Watch())
    except _StepOneFailed:
        return True
    return False


def dense(n: int, existing: int, new: int, seed: int, tries: int = 20) -> str:
    """A crowded n x n instance on which step 1 fails: E existing agents with
    sum-of-costs plans (planned once, jointly, to the makespan 2(n-1)) and K new
    agents with random distinct starts and goals, new at t=0."""
    m = 2 * (n - 1)
    for attempt in range(tries):
        rng = random.Random(seed * 7919 + attempt)
        tasks = random_tasks(n, existing + new, rng)
        starts = {s for s, _ in tasks}
        if len(starts) < existing + new:
            continue
        drawn = _existing_plans(facts(n, tasks[:existing], m), "soc")
        if drawn is None:
            continue
        text = facts(n, tasks, m, header=f"dense {n}x{n}: {existing} existing agents with sum-of-costs "
                                         f"plans, {new} new random agents, makespan {m}, seed {seed} "
                                         f"(draw {attempt})") + drawn
        if step1_fails(text):
            return text
    raise RuntimeError(f"no dense {n}x{n} instance with a failing step 1 in {tries} draws")


@functools.lru_cache(maxsize=64)
def _existing_plans(text: str, quality: str) -> Optional[str]:
    """The ``path/3`` facts of the agents of a plain instance, planned jointly by
    dmapf to the makespan (``None`` if unplannable)."""
    from dmapf.app import solve_text as run_text
    from dmapf.options import Options

    res, _ = run_text(text, Options(strategy="replan-all", quality=quality, initial="joint",
                                    smallest_horizon=False, soc_budget=5000))
    if res.status != "solved":
        return None
    return "".join(f"path({a},{t},{v}). " for a in sorted(res.plans)
                   for t, v in sorted(res.plans[a].items())) + "\n"


@functools.lru_cache(maxsize=512)
def _existing(n: int, existing: int, seed: int, attempt: int, slack: str,
              reserved: int = 4) -> Optional[Tuple[List[Tuple[Cell, Cell]], str]]:
    """Draw ``attempt`` of the existing agents of a Table-1 family and plan them.

    Returns the tasks and their ``path/3`` facts (``None`` if unplannable).
    Cached, so the families with 1, 2, 3... new agents of one seed share the
    (slow) planning of the existing agents.  The existing agents keep off the
    cells of the first ``reserved`` corner/edge tasks (4 unless more new agents).
    """
    from dmapf.app import solve_text as run_text  # the generator plans with dmapf itself
    from dmapf.options import Options

    m = 2 * (n - 1)
    corner_cells = {c for task in corners(n)[:reserved] for c in task}
    rng = random.Random(seed * 1000 + attempt)
    tasks = random_tasks(n, existing, rng, avoid=sorted(corner_cells))
    base = facts(n, tasks, m)
    # like the seed, the existing plans are the solver's first plans
    # within the makespan (no optimisation), so they take detours
    res, _ = run_text(base, Options(strategy="replan-all", quality="any", initial="joint", smallest_horizon=False,
                                    slack=None if slack == "full" else int(slack)))
    if res.status != "solved":
        return None
    paths = "".join(f"path({a},{t},{v}). " for a in sorted(res.plans)
                    for t, v in sorted(res.plans[a].items()))
    return tasks, paths


def warehouse(map_path: str, scen_path: str, existing: int, new: int, seed: int,
              join_time: int = 10, tries: int = 10) -> str:
    """E existing agents on a MovingAI map (scenario rows from an offset drawn
    by seed) with executing plans, and K more rows joining at ``join_time``.

    The existing plans come from prioritised planning (:func:`prioritised`):
    dmapf's own initial planning of 100 agents on the 161x63 warehouse did
    not finish within 200 s.  The instance checks refuse plans that collide.
    """
    from dmapf.importers import movingai_instance
    from dmapf.instance import load_text

    rng = random.Random(seed)
    for attempt in range(tries):
        offset = rng.randrange(0, 1000 - existing - new)
        text = movingai_instance(map_path, scen_path, existing, new=new, join_time=join_time, offset=offset)
        inst = load_text(text)
        agents = sorted(inst.agents, key=lambda a: a.number)[:existing]
        plans = prioritised(inst, agents)
        if plans is None:
            continue
        paths = "".join(f"path({a},{t},{v}). " for a in agents for t, v in sorted(plans[a].items()))
        return (f"% warehouse family: {existing} existing agents (prioritised plans), {new} joining at "
                f"t={join_time}, seed {seed}, scenario offset {offset}\n" + text + paths + "\n")
    raise RuntimeError(f"no prioritised plans for {existing} agents in {tries} draws")


def prioritised(inst, agents: Sequence) -> Optional[dict]:
    """Plans for ``agents`` in order, each by A* in space-time around the earlier
    ones (vertex and swap conflicts; every agent stays at its goal to the
    makespan, and its start is taken at t=0); ``None`` if one has no plan."""
    import heapq

    m = inst.makespan
    taken = {(inst.start[a], 0) for a in agents}
    crossed: set = set()
    last: dict = {}  # vertex -> the last time any plan is there
    plans: dict = {}
    for a in agents:
        start, goal = inst.start[a], inst.goal[a]
        h = inst.distances_to(goal)
        seen = {(start, 0): None}
        heap = [(h[start], 0, start)]
        end = None
        while heap:
            _f, t, v = heapq.heappop(heap)
            if v == goal and last.get(goal, -1) < t:
                end = (v, t)
                break
            if t == m:
                continue
            for w in [v] + list(inst.adj[v]):
                if (w, t + 1) in seen or (w, t + 1) in taken or (v, w, t + 1) in crossed or w not in h:
                    continue
                if t + 1 + h[w] > m:
                    continue
                seen[(w, t + 1)] = (v, t)
                heapq.heappush(heap, (t + 1 + h[w], t + 1, w))
        if end is None:
            return None
        cells, node = {}, end
        while node is not None:
            cells[node[1]] = node[0]
            node = seen[node]
        for t in range(end[1] + 1, m + 1):
            cells[t] = goal
        for t, v in cells.items():
            taken.add((v, t))
            last[v] = max(last.get(v, -1), t)
            if t > 0 and cells[t - 1] != v:
                crossed.add((v, cells[t - 1], t))
        plans[a] = cells
    return plans


def aisles(count: int, parked: int, length: int, seed: int) -> str:
    """``count`` aisles of ``length`` cells, each with ``parked`` robots parked
    in it for good and one new robot (at t=0) going from one end to the other.

    Aisle i is row 3i+1 of a ``length`` x 3·count grid; below it, row 3i has
    a pocket at every odd x (walls at even x), above it row 3i+2 is a wall.
    The parked robots stand at random odd x (seeded), so each has a pocket to
    step into; the new robots of even aisles go left to right, the others
    right to left.  The makespan is 3·length.  Step 1 fails, step 3c hits
    every parked robot, and the only subset that resolves the conflicts is
    all of them with the new robots.  The windows must let a parked robot
    wait in its pocket until the new one has passed (``--slack 16`` for
    length 16; the first bound of 4 makes step 3c widen them instead).
    """
    if count < 1 or length < 4 or not 0 <= parked <= (length - 2) // 2:
        raise ValueError(f"aisles: need count >= 1, length >= 4 and 0 <= parked <= {(length - 2) // 2}")
    rng = random.Random(seed)
    walls = [(x, 3 * i) for i in range(count) for x in range(0, length, 2)]
    walls += [(x, 3 * i + 2) for i in range(count) for x in range(length)]
    makespan = 3 * length
    lines = [f"% aisles: {count} aisles of {length} cells, {parked} robots parked in each, one new robot "
             f"per aisle, makespan {makespan}, seed {seed}",
             f"grid({length},{3 * count}).",
             "obstacle(" + ";".join(f"({x},{y})" for x, y in sorted(walls)) + ").",
             f"agent(1..{count * (parked + 1)}).", f"makespan({makespan})."]
    agent = 0
    for i in range(count):
        for x in sorted(rng.sample(range(1, length - 1, 2), parked)):
            agent += 1
            cell = f"({x},{3 * i + 1})"
            lines.append(f"start({agent},{cell}). goal({agent},{cell}).")
            lines.append("".join(f"path({agent},{t},{cell}). " for t in range(makespan + 1)))
    for i in range(count):
        agent += 1
        a, b = (0, length - 1) if i % 2 == 0 else (length - 1, 0)
        lines.append(f"start({agent},({a},{3 * i + 1})). goal({agent},({b},{3 * i + 1})).")
    return "\n".join(lines) + "\n"


def main(argv: Optional[Sequence[str]] = None) -> None:
    """``python -m dmapf.generate``: write an instance on stdout."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    sub = ap.add_subparsers(dest="kind", required=True)
    t1 = sub.add_parser("table1", help="a Table-1 family instance")
    t1.add_argument("n", type=int, help="grid size")
    t1.add_argument("existing", type=int, help="existing agents")
    t1.add_argument("new", type=int, help="new corner agents (1-8)")
    t1.add_argument("--seed", type=int, default=1)
    de = sub.add_parser("dense", help="a crowded instance: optimised existing plans, random new agents")
    de.add_argument("n", type=int, help="grid size")
    de.add_argument("existing", type=int, help="existing agents")
    de.add_argument("new", type=int, help="new agents")
    de.add_argument("--seed", type=int, default=1)
    wh = sub.add_parser("warehouse", help="a MovingAI map: existing agents with plans, agents joining")
    wh.add_argument("map")
    wh.add_argument("scen")
    wh.add_argument("existing", type=int)
    wh.add_argument("new", type=int)
    wh.add_argument("--join-time", type=int, default=10)
    wh.add_argument("--seed", type=int, default=1)
    ai = sub.add_parser("aisles", help="robots parked in narrow aisles, one new robot per aisle passing them")
    ai.add_argument("count", type=int, help="aisles")
    ai.add_argument("parked", type=int, help="robots parked in each aisle")
    ai.add_argument("length", type=int, help="cells per aisle")
    ai.add_argument("--seed", type=int, default=1)
    pl = sub.add_parser("plain", help="random plain MAPF")
    pl.add_argument("n", type=int, help="grid size")
    pl.add_argument("agents", type=int)
    pl.add_argument("--makespan", type=int, default=None, help="default 2(n-1)")
    pl.add_argument("--density", type=float, default=0.0, help="obstacle density")
    pl.add_argument("--seed", type=int, default=1)
    ns = ap.parse_args(argv)
    if ns.kind == "table1":
        sys.stdout.write(table1(ns.n, ns.existing, ns.new, ns.seed))
    elif ns.kind == "dense":
        sys.stdout.write(dense(ns.n, ns.existing, ns.new, ns.seed))
    elif ns.kind == "warehouse":
        sys.stdout.write(warehouse(ns.map, ns.scen, ns.existing, ns.new, ns.seed, ns.join_time))
    elif ns.kind == "aisles":
        sys.stdout.write(aisles(ns.count, ns.parked, ns.length, ns.seed))
    else:
        sys.stdout.write(plain(ns.n, ns.agents, ns.seed, ns.makespan, ns.density))


if __name__ == "__main__":
    main()


def stream(n: int, team: int, events: int, seed: int, makespan: int = 64,
           density: float = 0.0) -> str:
    """A random event stream on an n x n grid (``--horizon relative``).

    ``team`` agents start at time 0; then one event per time step 1..events,
    drawn from: a join (60%), a leave, a block of a free cell, a retarget.
    """
    rng = random.Random(seed)
    cells = [(x, y) for y in range(n) for x in range(n)]
    obstacles = sorted(rng.sample(cells, int(density * n * n))) if density else []
    free = [c for c in cells if c not in set(obstacles)]
    lines = [f"% random event stream {n}x{n}: team {team}, {events} events, seed {seed}; "
             f"use --horizon relative", f"grid({n},{n}).", f"makespan({makespan})."]
    if obstacles:
        lines.append("obstacle(" + ";".join(f"({x},{y})" for x, y in obstacles) + ").")
    agents: List[int] = []
    used_starts: dict = {}
    blocked: set = set()
    left: set = set()

    def add(agent: int, t: int) -> None:
        choices = [c for c in free if c not in blocked and used_starts.get(c, -1) != t]
        s, g = rng.sample(choices, 2)
        used_starts[s] = t
        lines.append(f"agent({agent}). start({agent},({s[0]},{s[1]})). goal({agent},({g[0]},{g[1]})).")
        if t:
            lines.append(f"join({agent},{t}).")
        agents.append(agent)

    for a in range(1, team + 1):
        add(a, 0)
    joined = {a: 0 for a in agents}
    next_id = team + 1
    for t in range(1, events + 1):
        kind = rng.random()
        alive = [a for a in agents if joined[a] + makespan > t + 1 and a not in left]
        if kind < 0.6 or not alive:
            add(next_id, t)
            joined[next_id] = t
            next_id += 1
        elif kind < 0.75:
            a = rng.choice(alive)
            left.add(a)
            lines.append(f"leave({a},{t}).")
        elif kind < 0.85:
            c = rng.choice(free)
            blocked.add(c)
            lines.append(f"block(({c[0]},{c[1]}),{t}).")
        else:
            a = rng.choice(alive)
            g = rng.choice([c for c in free if c not in blocked])
            lines.append(f"retarget({a},({g[0]},{g[1]}),{t}).")
    return "\n".join(lines) + "\n"
