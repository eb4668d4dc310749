"""Semantic checks of an instance, before anything is grounded.

:func:`check` raises :class:`~dmapf.instance.InputError` naming the offending
fact and, when known, its ``file:line``, e.g.
``start(2,(9,9)): (9,9) is not a vertex (inst.lp:7)``.  The checks run in
stages (facts, placement, reachability, existing paths, path conflicts); the
first stage with problems raises, reporting its first problem and how many
more there are.

The module also holds the time-line rules shared with :mod:`dmapf.validate`:
when an agent is present, which goal is current, how a path is extended, and
which pairs of plans conflict (:mod:`dmapf.conflicts`).
"""
from __future__ import annotations

from collections import defaultdict
from typing import Callable, Dict, Iterable, List, Optional, Sequence, Tuple

from clingo.symbol import Function, Number, Symbol

from .conflicts import Conflict, conflicts
from .instance import Agent, InputError, Instance, Vertex, bfs

#: values of the ``on_goal`` option
ON_GOAL = ("stay", "vanish")
#: values of the ``horizon`` option
HORIZONS = ("absolute", "relative")

Plan = Dict[int, Vertex]
#: ``(time from which it holds, goal/2 or retarget/3 fact)``, by time
GoalTimeline = List[Tuple[int, Symbol]]


# -- time-line rules shared with the validator ------------------------------

def check_options(on_goal: str, horizon: str) -> None:
    """Refuse unknown option values (:class:`ValueError`)."""
    if on_goal not in ON_GOAL:
        raise ValueError(f"on_goal must be one of {', '.join(ON_GOAL)}, not {on_goal!r}")
    if horizon not in HORIZONS:
        raise ValueError(f"horizon must be one of {', '.join(HORIZONS)}, not {horizon!r}")


def horizon_end(inst: Instance, agent: Agent, horizon: str) -> int:
    """The last time step an agent may use: ``M``, or ``join + M`` if relative."""
    assert inst.makespan is not None
    if horizon == "relative":
        return inst.join_time(agent) + inst.makespan
    return inst.makespan


def presence_end(inst: Instance, agent: Agent, horizon: str) -> int:
    """The agent's leave time, else the end of its horizon."""
    return inst.leaves.get(agent, horizon_end(inst, agent, horizon))


def goal_timeline(inst: Instance, agent: Agent) -> GoalTimeline:
    """The facts that set an agent's goal, each with the time it holds from."""
    timeline: GoalTimeline = []
    if agent in inst.goal:
        timeline.append((0, Function("goal", [agent, inst.goal[agent]])))
    for who, vertex, time in inst.retargets:
        if who == agent:
            timeline.append((time, Function("retarget", [agent, vertex, Number(time)])))
    return timeline


def current_goal(timeline: GoalTimeline, time: int) -> Optional[Symbol]:
    """The goal/2 or retarget/3 fact in force at ``time`` (its vertex is argument 1)."""
    fact = None
    for since, candidate in timeline:
        if since <= time:
            fact = candidate
    return fact


def extend(path: Plan, until: int) -> Plan:
    """``path`` on its first time up to ``until``, waiting through gaps and after its end."""
    out: Plan = {}
    if not path:
        return out
    vertex = None
    for time in range(min(path), until + 1):
        vertex = path.get(time, vertex)
        out[time] = vertex
    return out


# -- the checks -------------------------------------------------------------

def check(inst: Instance, *, on_goal: str = "stay", horizon: str = "absolute", repair: bool = False,
          on_occupied: str = "refuse") -> None:
    """Raise :class:`InputError` for the first stage of checks that fails.

    With ``repair``, existing paths that are valid on their own but conflict
    with each other are accepted (the solver may change them).
    """
    check_options(on_goal, horizon)
    stages: Sequence[Callable[[], List[str]]] = (
        lambda: _fact_problems(inst, horizon),
        lambda: _placement_problems(inst, on_goal, horizon, on_occupied),
        lambda: _reachability_problems(inst, on_goal, horizon),
        lambda: _path_problems(inst),
    )
    for stage in stages:
        _raise(stage())
    if not repair:
        found = path_conflicts(inst, on_goal=on_goal)
        if found:
            raise InputError("path conflicts: " + "; ".join(found))


def path_conflicts(inst: Instance, *, on_goal: str = "stay") -> List[str]:
    """Conflicts between the existing paths, each extended by waiting up to
    the agent's leave time or ``M`` (under ``vanish``: up to its first arrival
    at its current goal)."""
    timelines = {agent: _path_presence(inst, agent, on_goal) for agent in inst.paths}
    return [_describe(c) for c in conflicts(timelines)]


def _describe(conflict: Conflict) -> str:
    """One conflict as ``agents 1 and 2 at (3,3) at t=5``."""
    who = f"agents {conflict.first} and {conflict.second}"
    if conflict.other is None:
        return f"{who} at {conflict.vertex} at t={conflict.time}"
    return f"{who} swap between {conflict.vertex} and {conflict.other} at t={conflict.time}"


def _path_presence(inst: Instance, agent: Agent, on_goal: str) -> Plan:
    """An existing path as the agent would follow it without replanning."""
    timeline = extend(inst.paths[agent], presence_end(inst, agent, "absolute"))
    if on_goal == "vanish":
        goals = goal_timeline(inst, agent)
        for time in sorted(timeline):
            fact = current_goal(goals, time)
            if fact is not None and timeline[time] == fact.arguments[1]:
                return {t: v for t, v in timeline.items() if t <= time}
    return timeline


def _raise(problems: List[str]) -> None:
    """Raise the first problem, mentioning how many more there are."""
    if problems:
        more = f" (and {len(problems) - 1} more problems)" if len(problems) > 1 else ""
        raise InputError(problems[0] + more)


def _problem(inst: Instance, fact: Symbol, text: str) -> str:
    """``fact: text (file:line)``."""
    where = inst.where(fact)
    return f"{fact}: {text}" + (f" ({where})" if where else "")


def _vertex_problem(inst: Instance, vertex: Vertex) -> Optional[str]:
    """Why ``vertex`` cannot be used, or ``None``."""
    if vertex in inst.obstacles:
        return f"{vertex} is an obstacle"
    if vertex not in inst.adj:
        return f"{vertex} is not a vertex"
    return None


# -- stage 1: the facts on their own ----------------------------------------

def _fact_problems(inst: Instance, horizon: str) -> List[str]:
    """Makespan, graph, agents, start/goal vertices, duplicates and events."""
    return (_makespan_problems(inst) + _graph_problems(inst) + _agent_problems(inst)
            + _endpoint_problems(inst) + _duplicate_problems(inst) + _event_problems(inst, horizon))


def _makespan_problems(inst: Instance) -> List[str]:
    """A makespan/1 fact must exist and be non-negative."""
    if inst.makespan is None:
        return ["no makespan/1 fact"]
    if inst.makespan < 0:
        return [_problem(inst, Function("makespan", [Number(inst.makespan)]), "the makespan is negative")]
    return []


def _graph_problems(inst: Instance) -> List[str]:
    """Grid sizes must be positive; a grid has no vertex/1 or edge/2 facts;
    edges must connect vertices."""
    problems = []
    if inst.grid is not None:
        grid = Function("grid", [Number(inst.grid[0]), Number(inst.grid[1])])
        if min(inst.grid) <= 0:
            problems.append(_problem(inst, grid, "the grid sizes must be positive"))
        if inst.graph_fact is not None:
            # the encodings would move on the grid's four neighbours alone, while
            # windows and bounds followed the extra edges: one or the other
            problems.append(_problem(inst, inst.graph_fact, f"a graph fact beside {grid}: a grid takes its "
                                                            "vertices and edges from grid/2 and obstacle/1; give "
                                                            "either a grid or vertex/1 and edge/2"))
    for fact in inst.origin:
        if fact.match("edge", 2):
            for end in fact.arguments:
                why = _vertex_problem(inst, end)
                if why:
                    problems.append(_problem(inst, fact, why))
    return problems


def _agent_facts(inst: Instance) -> Iterable[Tuple[Agent, Symbol]]:
    """Every start/goal/path/join/leave/retarget fact with its agent."""
    for agent, vertex in inst.start.items():
        yield agent, Function("start", [agent, vertex])
    for agent, vertex in inst.goal.items():
        yield agent, Function("goal", [agent, vertex])
    for agent, steps in inst.paths.items():
        first = min(steps)
        yield agent, Function("path", [agent, Number(first), steps[first]])
    for agent, time in inst.joins.items():
        yield agent, Function("join", [agent, Number(time)])
    for agent, time in inst.leaves.items():
        yield agent, Function("leave", [agent, Number(time)])
    for agent, vertex, time in inst.retargets:
        yield agent, Function("retarget", [agent, vertex, Number(time)])
    for agent, time, steps in inst.delays:
        yield agent, Function("delay", [agent, Number(time), Number(steps)])
    for agent, vertex, time in inst.positions:
        yield agent, Function("position", [agent, vertex, Number(time)])


def _agent_problems(inst: Instance) -> List[str]:
    """Every agent has a start and a goal; every agent named is an agent."""
    problems = []
    for agent in inst.agents:
        for kind, table in (("start", inst.start), ("goal", inst.goal)):
            if agent not in table:
                problems.append(_problem(inst, Function("agent", [agent]), f"agent {agent} has no {kind}/2 fact"))
    known = set(inst.agents)
    for agent, fact in _agent_facts(inst):
        if agent not in known:
            problems.append(_problem(inst, fact, f"unknown agent {agent} (no agent/1 fact)"))
    return problems


def _endpoint_problems(inst: Instance) -> List[str]:
    """Starts and goals must be vertices, not obstacles."""
    problems = []
    for kind, table in (("start", inst.start), ("goal", inst.goal)):
        for agent in sorted(table):
            why = _vertex_problem(inst, table[agent])
            if why:
                problems.append(_problem(inst, Function(kind, [agent, table[agent]]), why))
    return problems


def _duplicate_problems(inst: Instance) -> List[str]:
    """A second start or goal for one agent, or a second vertex at one time."""
    problems = []
    for fact in inst.duplicates:
        agent = fact.arguments[0]
        if fact.name == "path":
            time = fact.arguments[1]
            first = Function("path", [agent, time, inst.paths[agent][time.number]])
            problems.append(_problem(inst, fact, f"a second vertex for agent {agent} at t={time} ({first} too)"))
        else:
            table = inst.start if fact.name == "start" else inst.goal
            first = Function(fact.name, [agent, table[agent]])
            problems.append(_problem(inst, fact, f"a second {fact.name} for agent {agent} ({first} too)"))
    return problems


def _event_facts(inst: Instance) -> Iterable[Tuple[Symbol, int]]:
    """Every join/leave/block/retarget fact with its time."""
    for agent, time in sorted(inst.joins.items()):
        yield Function("join", [agent, Number(time)]), time
    for agent, time in sorted(inst.leaves.items()):
        yield Function("leave", [agent, Number(time)]), time
    for vertex, time in inst.blocks:
        yield Function("block", [vertex, Number(time)]), time
    for agent, vertex, time in inst.retargets:
        yield Function("retarget", [agent, vertex, Number(time)]), time
    for agent, time, steps in inst.delays:
        yield Function("delay", [agent, Number(time), Number(steps)]), time
    for agent, vertex, time in inst.positions:
        yield Function("position", [agent, vertex, Number(time)]), time


def _event_problems(inst: Instance, horizon: str) -> List[str]:
    """Event times, event vertices, and joins and leaves that cannot happen."""
    problems = []
    for fact, time in _event_facts(inst):
        if time < 0:
            problems.append(_problem(inst, fact, f"the time {time} is negative"))
        elif horizon == "absolute" and inst.makespan is not None and time > inst.makespan:
            problems.append(_problem(inst, fact, f"the time {time} is after the makespan {inst.makespan}"))
        if fact.name in ("block", "retarget"):
            why = _vertex_problem(inst, fact.arguments[0 if fact.name == "block" else 1])
            if why:
                problems.append(_problem(inst, fact, why))
    for agent, time in sorted(inst.joins.items()):
        if agent in inst.paths:
            fact = Function("join", [agent, Number(time)])
            problems.append(_problem(inst, fact, f"agent {agent} has path/3 facts, so it cannot join"))
    for agent, time in sorted(inst.leaves.items()):
        problems.extend(_leave_problems(inst, agent, time, horizon))
    return problems + _deviation_problems(inst, horizon)


def _deviation_problems(inst: Instance, horizon: str) -> List[str]:
    """``delay/3`` and ``position/3``: while the agent is present, one per agent and time.

    A delay of D >= 1 steps at T >= join holds the agent through T+D, which
    must lie within its presence; a position at T needs the step T-1 >= join
    it deviates from, and a vertex.  Whether the agent is on the map then
    (it may wait at the entrance, or have vanished) is known only when the
    event happens (:meth:`dmapf.fleet.Deviations.deviations`).
    """
    problems, seen = [], set()
    known = set(inst.agents)
    for agent, time, steps in inst.delays:
        fact = Function("delay", [agent, Number(time), Number(steps)])
        if agent not in known:
            continue  # named by the agent checks
        end = presence_end(inst, agent, horizon)
        if steps < 1:
            problems.append(_problem(inst, fact, f"the delay {steps} is not a positive number of steps"))
        elif time < inst.join_time(agent):
            problems.append(_problem(inst, fact, f"agent {agent} is delayed at t={time}, before it joins "
                                                 f"at t={inst.join_time(agent)}"))
        elif time + steps > end:
            problems.append(_problem(inst, fact, f"the delay holds agent {agent} to t={time + steps}, after "
                                                 f"its presence ends at t={end}"))
        if ("delay", agent, time) in seen:
            problems.append(_problem(inst, fact, f"a second delay of agent {agent} at t={time}"))
        seen.add(("delay", agent, time))
    for agent, vertex, time in inst.positions:
        fact = Function("position", [agent, vertex, Number(time)])
        if agent not in known:
            continue
        why = _vertex_problem(inst, vertex)
        if why:
            problems.append(_problem(inst, fact, why))
        elif time <= inst.join_time(agent):
            problems.append(_problem(inst, fact, f"agent {agent} has no step before t={time} to deviate from "
                                                 f"(it joins at t={inst.join_time(agent)})"))
        elif time > presence_end(inst, agent, horizon):
            problems.append(_problem(inst, fact, f"agent {agent} is no longer present at t={time}"))
        if ("position", agent, time) in seen:
            problems.append(_problem(inst, fact, f"a second position of agent {agent} at t={time}"))
        seen.add(("position", agent, time))
    return problems


def _leave_problems(inst: Instance, agent: Agent, time: int, horizon: str) -> List[str]:
    """An agent cannot leave before it joins, nor after its relative horizon."""
    fact = Function("leave", [agent, Number(time)])
    join = inst.join_time(agent)
    if time < join:
        return [_problem(inst, fact, f"agent {agent} leaves at t={time}, before it joins at t={join}")]
    if horizon == "relative" and inst.makespan is not None and time > join + inst.makespan:
        return [_problem(inst, fact, f"agent {agent} leaves at t={time}, after its horizon ends at "
                                     f"t={join + inst.makespan}")]
    return []


# -- stage 2: agents among each other ---------------------------------------

def _placement_problems(inst: Instance, on_goal: str, horizon: str, on_occupied: str = "refuse") -> List[str]:
    """Two agents may not start, nor (under ``stay``) finish, on one vertex;
    under ``--on-occupied wait`` joiners may share a start and time (they queue
    at the entrance, as the online streams' simultaneous arrivals do)."""
    problems = []
    starts: Dict[Tuple[Vertex, int], List[Agent]] = defaultdict(list)
    for agent in inst.agents:
        starts[(inst.start[agent], inst.join_time(agent))].append(agent)
    for (vertex, time), agents in starts.items():
        if on_occupied == "wait" and sum(1 for a in agents if a not in inst.joins) <= 1:
            continue
        for agent in agents[1:]:
            problems.append(_problem(inst, Function("start", [agent, vertex]),
                                     f"agents {agents[0]} and {agent} both start at {vertex} at t={time}"))
    if on_goal == "stay":
        problems.extend(_final_goal_problems(inst, horizon))
    return problems


def _final_goal_problems(inst: Instance, horizon: str) -> List[str]:
    """Agents that must stand on one goal vertex at one final time."""
    problems = []
    finals: Dict[Tuple[Vertex, int], List[Agent]] = defaultdict(list)
    facts: Dict[Agent, Symbol] = {}
    for agent in inst.agents:
        if agent not in inst.leaves:
            end = presence_end(inst, agent, horizon)
            facts[agent] = _goal_at(inst, agent, end)
            finals[(facts[agent].arguments[1], end)].append(agent)
    for (vertex, time), agents in finals.items():
        for agent in agents[1:]:
            problems.append(_problem(inst, facts[agent],
                                     f"agents {agents[0]} and {agent} must both be at {vertex} at t={time}"))
    return problems


def _goal_at(inst: Instance, agent: Agent, time: int) -> Symbol:
    """The goal/2 or retarget/3 fact of an agent in force at ``time``."""
    fact = current_goal(goal_timeline(inst, agent), time)
    assert fact is not None
    return fact


# -- stage 3: reachability within the makespan -------------------------------

def _reachability_problems(inst: Instance, on_goal: str, horizon: str) -> List[str]:
    """Every agent that does not leave can reach its goal in time."""
    problems = []
    for agent in inst.agents:
        if agent not in inst.leaves:
            problem = _reach_problem(inst, agent, on_goal, horizon)
            if problem:
                problems.append(problem)
    return problems


def _goal_windows(inst: Instance, agent: Agent, end: int) -> List[Tuple[Symbol, int]]:
    """Each goal fact in force during ``join..end``, with its last time in force."""
    join = inst.join_time(agent)
    timeline = [(since, fact) for since, fact in goal_timeline(inst, agent) if since <= end]
    windows = []
    for i, (_since, fact) in enumerate(timeline):
        until = timeline[i + 1][0] - 1 if i + 1 < len(timeline) else end
        if until >= join:
            windows.append((fact, until))
    return windows


def _reach_problem(inst: Instance, agent: Agent, on_goal: str, horizon: str) -> Optional[str]:
    """Why an agent cannot reach its goal in time, or ``None``.

    Under ``stay`` the goal in force at the end counts; under ``vanish`` it
    suffices to reach any goal while it is in force.
    """
    join, end = inst.join_time(agent), presence_end(inst, agent, horizon)
    windows = _goal_windows(inst, agent, end)
    if on_goal == "stay":
        windows = windows[-1:]
    steps = _steps_from(inst, inst.start[agent])
    if any(steps(fact.arguments[1]) is not None and join + steps(fact.arguments[1]) <= until
           for fact, until in windows):
        return None
    fact, _until = windows[-1]
    goal = fact.arguments[1]
    if steps(goal) is None:
        return _problem(inst, fact, f"agent {agent} cannot reach {goal} from its start {inst.start[agent]}")
    joined = f" from its join at t={join}" if join and horizon == "absolute" else ""
    return _problem(inst, fact, f"agent {agent} needs {steps(goal)} steps{joined}, makespan is {inst.makespan}")


def _steps_from(inst: Instance, source: Vertex) -> Callable[[Vertex], Optional[int]]:
    """The BFS distance from ``source`` to a vertex (``None``: unreachable).

    By vertex index: a distance per vertex by name hashes every vertex
    Symbol through a foreign call (0.34 s of the 0.8 s this check took on
    warehouse 100, measured)."""
    g = inst.graph()
    if source not in g.index:
        return lambda _v: None
    dist = bfs(g.succ, g.index[source])

    def steps(v: Vertex) -> Optional[int]:
        i = g.index.get(v)
        return dist[i] if i is not None and dist[i] >= 0 else None
    return steps


# -- stage 4: existing paths on their own -------------------------------------

def _path_problems(inst: Instance) -> List[str]:
    """Every existing path starts at the agent's start and moves along edges."""
    problems = []
    for agent in sorted(inst.paths):
        problems.extend(_one_path_problems(inst, agent))
    return problems


def _one_path_problems(inst: Instance, agent: Agent) -> List[str]:
    """The problems of one agent's path/3 facts."""
    steps = inst.paths[agent]
    times = sorted(steps)

    def fact(time: int) -> Symbol:
        return Function("path", [agent, Number(time), steps[time]])

    problems = []
    first, join = times[0], inst.join_time(agent)
    if first != join:
        problems.append(_problem(inst, fact(first),
                                 f"the path of agent {agent} starts at t={first}, not at t={join}"))
    elif steps[first] != inst.start[agent]:
        problems.append(_problem(inst, fact(first), f"the path of agent {agent} starts at {steps[first]}, "
                                                    f"not at its start {inst.start[agent]}"))
    for time in times:
        why = _vertex_problem(inst, steps[time])
        if why:
            problems.append(_problem(inst, fact(time), why))
    for before, time in zip(times, times[1:]):
        u, v = steps[before], steps[time]
        if time > before + 1:
            gap = f"t={before + 1}" if time == before + 2 else f"t={before + 1}..{time - 1}"
            problems.append(_problem(inst, fact(time), f"the path of agent {agent} has no step at {gap}"))
        elif u != v and u in inst.adj and v in inst.adj and not inst.has_edge(u, v):
            problems.append(_problem(inst, fact(time), f"jump from {u} to {v}"))
    return problems
