"""An independent plan checker in plain Python (no ASP).

:func:`validate` checks a :class:`~dmapf.result.Result` against an
:class:`~dmapf.instance.Instance` and returns human-readable violations,
e.g. ``agent 1: jump from (0,0) to (2,0) at t=3``.  A step "at t" is the
move from ``t-1`` to ``t``.  The order of the violations is deterministic:
problems of the result as a whole (its facts, status, events and metrics),
then each agent's own problems (agents in order), then conflicts by time.

The validator is the project's arbiter, so it reads the README's *Result
contract* strictly:

- a result read from a file holds only the contract's facts, each well
  formed, one vertex per agent and time, one status, one value per metric
  and meta key (repeating the very same fact is harmless: facts are a set);
- ``status/1`` is ``solved``, ``unsolved`` or ``interrupted``; a solved
  result names no agent ``unplaced``/``unreachable`` and reports no event
  that was not solved; an unsolved one names at least one such agent;
- a joiner's plan starts at its ``entered/2`` time (its join time if none), never
  before its join time; before it the agent is off the map;
- every agent of the instance is exactly one of: planned (its plan covers its
  presence interval and reaches its goal, whatever the status), ``unplaced``
  (no plan) or ``unreachable`` (a plan from its join time up to an event
  time, where it stood when its goal became unreachable; never complete);
- ``changed/1``, ``event_result/4`` and the countable metrics (``agents``,
  ``changed``, ``unplaced``, ``moves``, ``soc``, ``makespan``, ``changed =
  rerouted + delayed``) agree with the plans; min-change's ``changed_lb`` is
  at most ``changed``, and equal to it when ``changed_proven`` is 1.  (``soc_lb`` is not checked: as
  the README defines it, it may exceed ``soc`` for an agent replanned while
  it already stood at its goal.)
"""
from __future__ import annotations

import argparse
import os
import sys
import tempfile
from collections import Counter
from dataclasses import dataclass
from typing import Callable, Dict, Iterable, List, Optional, Sequence, Set, Tuple

from clingo.symbol import Function, Number, Symbol, SymbolType

from .checks import (HORIZONS, ON_GOAL, Conflict, GoalTimeline, Plan, check, check_options, conflicts, path_conflicts,
                     current_goal, extend, goal_timeline, horizon_end)
from .instance import EXIT_INVALID, Agent, InputError, Instance, Vertex, load
from .result import Result, ResultSyntaxError, decode, read, read_bytes

SOLVED = "solved"
#: the values of ``status/1`` (and of an ``event_result/4`` status)
STATUSES = ("solved", "unsolved", "interrupted")
#: the predicates of the result contract, with their arities
SIGNATURES: Dict[str, int] = {"plan": 3, "status": 1, "changed": 1, "unplaced": 1, "unreachable": 1, "stopped": 1,
                              "entered": 2, "event_result": 4, "metric": 2, "meta": 2}
NO_STATUS = "the result has no status/1 fact"
#: the first word of every invalid-input line on stderr
PROG = "dmapf-validate"


@dataclass(frozen=True)
class _Rules:
    """The semantics a result is checked under."""

    on_goal: str
    horizon: str
    check_prefix: bool


@dataclass(frozen=True)
class _Span:
    """When an agent is present: ``join..end``, never after ``limit``."""

    join: int
    end: int
    limit: int


def validate(inst: Instance, res: Result, *, on_goal: str = "stay", horizon: str = "absolute",
             check_prefix: bool = True) -> List[str]:
    """The violations of ``res`` as a solution of ``inst`` (empty: valid).

    ``inst`` is assumed to pass :func:`dmapf.checks.check`.  With
    ``check_prefix``, plans must keep the executed prefix of existing paths
    (see :func:`frozen_until`) and ``res.changed`` must list exactly the
    agents whose plan differs from their existing path.  The facts of a
    result read from a file (``res.facts``) are checked one by one too.
    """
    check_options(on_goal, horizon)
    if inst.makespan is None:
        raise InputError("no makespan/1 fact")
    rules = _Rules(on_goal, horizon, check_prefix)
    problems = _result_problems(inst, res, rules)
    frozen = frozen_until(inst)
    for agent in inst.agents:
        problems.extend(f"agent {agent}: {p}" for p in _agent_problems(inst, res, agent, rules, frozen))
    problems.extend(_deviation_problems(inst, res))
    problems.extend(_describe(c) for c in conflicts(res.plans))
    return problems


def _deviation_problems(inst: Instance, res: Result) -> List[str]:
    """What ``delay/3`` and ``position/3`` say holds: the delayed agent stays where it
    is at T through T+D (as far as its plan goes: an unreachable one may stop at
    T), the displaced agent is at V at T; both are on the map then."""
    problems: List[str] = []
    for agent, time, steps in inst.delays:
        fact = f"delay({agent},{time},{steps})"
        plan = _on_map(res, agent, time, fact, problems)
        for t in range(time + 1, time + steps + 1) if plan else ():
            if t in plan and plan[t] != plan[time]:
                problems.append(f"{fact}: agent {agent} is at {plan[t]} at t={t}, not held at {plan[time]}")
                break
    for agent, vertex, time in inst.positions:
        fact = f"position({agent},{vertex},{time})"
        plan = _on_map(res, agent, time, fact, problems)
        if plan and plan[time] != vertex:
            problems.append(f"{fact}: agent {agent} is at {plan[time]} at t={time}")
    return problems


def _on_map(res: Result, agent: Agent, time: int, fact: str, problems: List[str]) -> Plan:
    """The plan an execution event at ``time`` is checked against: empty when the run
    stopped before the event (``stopped/1``) or the agent is ``unplaced``; an agent
    that is not on the map at ``time`` otherwise is a problem."""
    plan = res.plans.get(agent, {})
    if agent in res.stopped and plan and time >= max(plan):
        return {}  # the run stopped before this event
    if time not in plan:
        if agent not in res.unplaced:
            problems.append(f"{fact}: agent {agent} is not on the map at t={time}")
        return {}
    return plan


def event_times(inst: Instance) -> Set[int]:
    """The times an ``event_result/4`` may report: 0 and every event fact's time."""
    times = {0}
    times.update(inst.joins.values())
    times.update(inst.leaves.values())
    times.update(t for _v, t in inst.blocks)
    times.update(t for _a, _v, t in inst.retargets)
    times.update(t for _a, t, _d in inst.delays)
    times.update(t for _a, _v, t in inst.positions)
    return times


def frozen_until(inst: Instance) -> Dict[Agent, int]:
    """For each agent with an existing path, the last time its plan must keep it.

    That is the first event time (joins after 0, leaves, blocks, retargets),
    or 0 if there are no events.
    """
    events = [t for t in inst.joins.values() if t > 0]
    if inst.paths and any(a not in inst.paths and inst.joins.get(a, 0) == 0 for a in inst.agents):
        events.append(0)  # agents new at time 0 make t=0 an event
    if any(steps[max(steps)] != inst.goal.get(a) for a, steps in inst.paths.items() if steps):
        events.append(0)  # a path that stops short of its goal is completed at t=0
    elif inst.paths and path_conflicts(inst):
        events.append(0)  # conflicting paths (--repair) are resolved at t=0
    events += list(inst.leaves.values())
    events += [t for _v, t in inst.blocks]
    events += [t for _a, _v, t in inst.retargets]
    events += [t for _a, t, _d in inst.delays] + [t for _a, _v, t in inst.positions]
    first = min(events, default=0)
    frozen = {agent: first for agent in inst.paths}
    for agent, _v, t in inst.positions:  # at T it is where the event says, not on its path
        if agent in frozen:
            frozen[agent] = min(frozen[agent], t - 1)
    return frozen


def check_frozen(before: Plan, after: Plan, upto: int) -> List[str]:
    """Where ``after`` departs from ``before`` (extended by waiting) on times ``..upto``."""
    problems = []
    for time, vertex in sorted(extend(before, upto).items()):
        now = after.get(time)
        if now != vertex:
            shown = "no step" if now is None else str(now)
            problems.append(f"executed prefix changed at t={time}: {shown} instead of {vertex}")
    return problems


# -- the result as a whole ----------------------------------------------------

def _result_problems(inst: Instance, res: Result, rules: _Rules) -> List[str]:
    """The facts one by one, the status, agents the instance does not know, events, metrics."""
    problems = _fact_problems(res.facts) + _status_problems(res)
    known = set(inst.agents)
    named = (set(res.plans) | set(res.changed) | set(res.unplaced) | set(res.unreachable) | set(res.stopped)
             | set(res.entered))
    problems.extend(f"agent {agent}: not an agent of the instance" for agent in sorted(named - known))
    return problems + _event_problems(inst, res) + _metric_problems(inst, res, rules)


def _is_int(sym: Symbol) -> bool:
    """Whether ``sym`` is an integer."""
    return sym.type == SymbolType.Number


def _is_name(sym: Symbol) -> bool:
    """Whether ``sym`` is a constant such as ``solved``."""
    return sym.type == SymbolType.Function and sym.positive and bool(sym.name) and not sym.arguments


def _is_meta_key(sym: Symbol) -> bool:
    """``option(NAME)`` (a dmapf option) or ``clingo("NAME")`` (a clingo setting)."""
    return sym.type == SymbolType.Function and len(sym.arguments) == 1 and (
        (sym.name == "option" and _is_name(sym.arguments[0]))
        or (sym.name == "clingo" and sym.arguments[0].type == SymbolType.String))


def _shape_problem(fact: Symbol) -> Optional[str]:
    """Why a contract fact is malformed (an argument of the wrong type), or ``None``."""
    args = fact.arguments
    if fact.name in ("plan", "entered") and not _is_int(args[1]):
        return f"the time {args[1]} is not an integer"
    if fact.name == "status" and not _is_name(args[0]):
        return f"the status {args[0]} is not one of {', '.join(STATUSES)}"
    if fact.name == "metric" and not _is_name(args[0]):
        return f"the name {args[0]} is not a constant"
    if fact.name == "meta" and not (_is_name(args[0]) or _is_meta_key(args[0])):
        return f"the key {args[0]} is not a constant, option(NAME) or clingo(\"NAME\")"
    if fact.name == "metric" and not _is_int(args[1]):
        return f"the value {args[1]} is not an integer"
    if fact.name == "meta" and args[1].type != SymbolType.String:
        return f"the value {args[1]} is not a string"
    if fact.name == "event_result":
        for index, what in ((0, "time"), (2, "number of changed agents"), (3, "time in ms")):
            if not _is_int(args[index]):
                return f"the {what} {args[index]} is not an integer"
        if not _is_name(args[1]):
            return f"the status {args[1]} is not one of {', '.join(STATUSES)}"
    return None


#: for facts that must be unique per key: the key, and what a second one is
_UNIQUE: Dict[str, Tuple[Callable[[Sequence[Symbol]], object], Callable[[Sequence[Symbol]], str]]] = {
    "plan": (lambda a: (a[0], a[1]), lambda a: f"agent {a[0]} is on two vertices at t={a[1]}"),
    "status": (lambda a: (), lambda a: "a second status/1 fact"),
    "entered": (lambda a: a[0], lambda a: f"a second entry time of agent {a[0]}"),
    "metric": (lambda a: a[0], lambda a: f"a second value of metric {a[0]}"),
    "meta": (lambda a: a[0], lambda a: f"a second value of meta {a[0]}"),
}


def _fact_problems(facts: Sequence[Symbol]) -> List[str]:
    """Facts outside the contract, malformed facts, and two values for one key.

    ``facts`` are a result file's facts, each once (empty for a result built in code).
    """
    problems: List[str] = []
    first: Dict[Tuple[str, object], Symbol] = {}
    contract = ", ".join(f"{name}/{arity}" for name, arity in SIGNATURES.items())
    for fact in facts:
        if fact.type != SymbolType.Function or not fact.positive or SIGNATURES.get(fact.name) != len(fact.arguments):
            problems.append(f"{fact}: not a fact of the result contract ({contract})")
            continue
        shape = _shape_problem(fact)
        if shape:
            problems.append(f"{fact}: {shape}")
            continue
        if fact.name in _UNIQUE:
            key_of, second = _UNIQUE[fact.name]
            key = (fact.name, key_of(fact.arguments))
            if key in first:
                problems.append(f"{fact}: {second(fact.arguments)} ({first[key]} too)")
            else:
                first[key] = fact
    return problems


def _status_problems(res: Result) -> List[str]:
    """A missing or unknown status; a solved result naming failures, an unsolved one naming none."""
    if res.facts and not any(f.match("status", 1) for f in res.facts):
        return [NO_STATUS]
    if not res.status:
        return [] if res.facts else [NO_STATUS]  # a malformed status fact is named already
    if res.status not in STATUSES:
        return [f"status({res.status}): the status {res.status} is not one of {', '.join(STATUSES)}"]
    if res.status == "unsolved" and not res.unplaced and not res.unreachable:
        return ["status(unsolved), but no agent is named unplaced/1 or unreachable/1"]
    return []


def _event_problems(inst: Instance, res: Result) -> List[str]:
    """``event_result/4``: at event times, once each, with sound values and statuses."""
    problems = []
    times = event_times(inst)
    counts = Counter(t for t, _st, _ch, _ms in res.events)
    for t, status, changed, ms in res.events:
        fact = Function("event_result", [Number(t), Function(status), Number(changed), Number(ms)])
        if t not in times:
            problems.append(f"{fact}: t={t} is not an event time of the instance")
        if status not in STATUSES:
            problems.append(f"{fact}: the status {status} is not one of {', '.join(STATUSES)}")
        elif status != SOLVED and res.status == SOLVED:
            problems.append(f"{fact}: the event was {status}, but the result has status(solved)")
        if changed < 0 or ms < 0:
            problems.append(f"{fact}: a negative count")
        if counts[t] > 1:
            problems.append(f"{fact}: {counts[t]} event_result/4 facts for t={t}")
    return problems


def _metric_problems(inst: Instance, res: Result, rules: _Rules) -> List[str]:
    """Negative metrics, and the countable ones that disagree with the facts."""
    metrics = res.metrics
    problems = [f"metric({name},{value}): a negative value" for name, value in sorted(metrics.items()) if value < 0]
    counted = _counted_metrics(inst, res, rules)
    for name in ("agents", "changed", "unplaced", "moves", "soc", "makespan", "entry_wait"):
        if name in metrics and metrics[name] != counted[name]:
            problems.append(f"metric({name},{metrics[name]}): the result has {counted[name]}")
    if all(name in metrics for name in ("changed", "rerouted", "delayed")) \
            and metrics["changed"] != metrics["rerouted"] + metrics["delayed"]:
        problems.append(f"metric(changed,{metrics['changed']}): not metric(rerouted,{metrics['rerouted']}) "
                        f"+ metric(delayed,{metrics['delayed']})")
    return problems + _bound_problems(metrics)


def _bound_problems(metrics: Dict[str, int]) -> List[str]:
    """min-change's bound: ``changed_lb`` at most ``changed``, equal to it when
    ``changed_proven`` is 1; ``changed_proven`` is 0 or 1."""
    problems: List[str] = []
    proven, lower, changed = metrics.get("changed_proven"), metrics.get("changed_lb"), metrics.get("changed")
    if proven not in (None, 0, 1):
        problems.append(f"metric(changed_proven,{proven}): not 0 or 1")
    if lower is not None and changed is not None and lower > changed:
        problems.append(f"metric(changed_lb,{lower}): above metric(changed,{changed})")
    if proven == 1 and lower is not None and lower != changed:
        problems.append(f"metric(changed_lb,{lower}): the optimum is proven, but metric(changed,{changed}) differs")
    return problems


def _counted_metrics(inst: Instance, res: Result, rules: _Rules) -> Dict[str, int]:
    """``agents changed unplaced moves soc makespan`` as the README defines them, from the facts.

    The cost of an agent is its last arrival at its goal (the goal in force at
    its last step) minus its join time, for every agent that neither leaves
    nor is unreachable and whose plan ends at its goal.
    """
    soc = span = moves = 0
    for agent in inst.agents:
        plan = res.plans.get(agent, {})
        times = sorted(plan)
        moves += sum(1 for t in times[1:] if plan.get(t - 1, plan[t]) != plan[t])
        if not times or agent in inst.leaves or agent in res.unreachable or agent in res.stopped:
            continue
        arrival = _last_arrival(plan, times, goal_timeline(inst, agent), rules.on_goal)
        if arrival is not None:
            soc += arrival - inst.join_time(agent)
            span = max(span, arrival)
    wait = sum(t - inst.join_time(a) for a, t in res.entered.items() if a in inst.start)
    return {"agents": len(inst.agents), "changed": len(res.changed), "unplaced": len(set(res.unplaced)),
            "moves": moves, "soc": soc, "makespan": span, "entry_wait": wait}


def _last_arrival(plan: Plan, times: List[int], goals: GoalTimeline, on_goal: str) -> Optional[int]:
    """The first time from which ``plan`` stays at its final goal; under vanish its last time."""
    fact = current_goal(goals, times[-1])
    if fact is None or plan[times[-1]] != fact.arguments[1]:
        return None
    if on_goal == "vanish":
        return times[-1]
    arrival = times[-1]
    for t in reversed(times):
        if plan[t] != fact.arguments[1]:
            break
        arrival = t
    return arrival


def _describe(conflict: Conflict) -> str:
    """A conflict from the first agent's point of view."""
    who = f"agent {conflict.first}"
    if conflict.other is None:
        return f"{who}: vertex conflict with agent {conflict.second} at {conflict.vertex} at t={conflict.time}"
    return (f"{who}: swap conflict with agent {conflict.second} between {conflict.vertex} and "
            f"{conflict.other} at t={conflict.time}")


# -- one agent ------------------------------------------------------------------

def _agent_problems(inst: Instance, res: Result, agent: Agent, rules: _Rules,
                    frozen: Dict[Agent, int]) -> List[str]:
    """The violations of one agent's plan (without the agent prefix)."""
    plan = res.plans.get(agent, {})
    problems = _naming_problems(inst, res, agent, plan)
    if agent in res.unplaced:
        return problems
    complete = agent not in res.unreachable and agent not in res.stopped
    if not plan:
        return problems + (["no plan, and not named unplaced/1 or unreachable/1"] if complete else [])
    goals = goal_timeline(inst, agent)
    span = _span(inst, agent, plan, goals, rules, res.entered.get(agent))
    problems += (_vertex_problems(inst, plan) + _step_problems(inst, plan) + _block_problems(inst, plan)
                 + _makespan_problems(plan, span) + _start_problems(inst, agent, plan, span))
    if complete:
        problems += _coverage_problems(plan, span) + _goal_problems(inst, agent, plan, goals, span)
    else:
        problems += _unreachable_problems(inst, agent, plan, goals, span,
                                          "stopped" if agent in res.stopped else "unreachable")
    if rules.check_prefix and agent in inst.paths:
        upto = min(frozen[agent], max(plan), span.limit)
        problems += check_frozen(inst.paths[agent], plan, upto)
        if complete:
            problems += _changed_problems(inst.paths[agent], plan, span, agent in res.changed)
    return problems


def _naming_problems(inst: Instance, res: Result, agent: Agent, plan: Plan) -> List[str]:
    """``unplaced/1``, ``unreachable/1`` and ``changed/1`` against the status and the plan."""
    problems = []
    unplaced, unreachable = agent in res.unplaced, agent in res.unreachable
    for named, what in ((unplaced, "unplaced"), (unreachable, "unreachable")):
        if named and res.status == SOLVED:
            problems.append(f"{what}/1 is given, but the result has status(solved)")
    if unplaced and unreachable:
        problems.append("both unplaced/1 and unreachable/1 are given")
    if agent in res.stopped:
        if res.status != "interrupted":
            problems.append(f"stopped/1 is given, but the result has status({res.status}), not status(interrupted)")
        if unplaced or unreachable:
            problems.append("stopped/1 with unplaced/1 or unreachable/1")
        if not plan:
            problems.append("stopped/1 is given, but it has no plan (it is unplaced)")
    if unplaced and plan:
        problems.append("unplaced but has a plan")
    if agent in res.changed and not plan and agent not in inst.paths:
        problems.append("changed/1 is given, but it has neither a plan nor an existing path")
    return problems + _entry_problems(inst, res, agent, plan)


def _entry_problems(inst: Instance, res: Result, agent: Agent, plan: Plan) -> List[str]:
    """``entered(A,T)``: a joiner that waited at the entrance enters at T, no earlier than
    its join time; before T it is not on the map (its plan starts at T)."""
    if agent not in res.entered:
        return []
    entry, join = res.entered[agent], inst.join_time(agent)
    if agent in inst.paths:
        return [f"entered({agent},{entry}) is given, but it has an existing path from t=0"]
    if entry < join:
        return [f"entered({agent},{entry}) is before its join time t={join}"]
    if not plan:
        return [f"entered({agent},{entry}) is given, but it has no plan"]
    return []


def _unreachable_problems(inst: Instance, agent: Agent, plan: Plan, goals: GoalTimeline, span: _Span,
                          what: str = "unreachable") -> List[str]:
    """An unreachable (or stopped) agent's plan: from its join time, without gaps,
    up to an event time.

    It stops where it stood when its goal became unreachable (``stopped``:
    where the run stopped before an event that would change it), so it need
    not reach its goal; an unreachable plan that covers the presence interval
    and meets the goal is complete, so the agent is not unreachable (a stopped
    one may be: the event it was cut for says something else holds there).
    """
    last = max(plan)
    extra = [t for t in plan if t < span.join or t > span.end]
    missing = [t for t in range(span.join, min(last, span.end) + 1) if t not in plan]
    problems = ([f"extra {steps} outside its interval t={span.join}..{span.end}" for steps in _steps(extra)]
                + [f"missing {steps} ({'an' if what[0] in 'aeiou' else 'a'} {what} agent's plan has no gaps)" for steps in _steps(missing)])
    if problems:
        return problems
    if last not in event_times(inst):
        problems.append(f"{what}, but its plan ends at t={last}, which is no event time "
                        f"(it stops where it stood at an event)")
    if what == "unreachable" and last == span.end and not _goal_problems(inst, agent, plan, goals, span):
        problems.append(f"{what}, but its plan covers t={span.join}..{span.end} and meets its goal")
    return problems


def _span(inst: Instance, agent: Agent, plan: Plan, goals: GoalTimeline, rules: _Rules,
          entry: Optional[int] = None) -> _Span:
    """The agent's presence interval, from its entry (``entered/2``, else its join
    time); under ``vanish`` it ends at the first arrival."""
    join = inst.join_time(agent) if entry is None else max(entry, inst.join_time(agent))
    limit = horizon_end(inst, agent, rules.horizon)
    end = inst.leaves.get(agent, limit)
    if rules.on_goal == "vanish":
        end = next((t for t in range(join, end + 1) if _at_goal(plan, goals, t)), end)
    return _Span(join, end, limit)


def _at_goal(plan: Plan, goals: GoalTimeline, time: int) -> bool:
    """Whether the plan is at the goal in force at ``time``."""
    fact = current_goal(goals, time)
    return fact is not None and plan.get(time) == fact.arguments[1]


def _ranges(times: Iterable[int]) -> List[Tuple[int, int]]:
    """Sorted times grouped into runs of consecutive times."""
    runs: List[Tuple[int, int]] = []
    for time in sorted(times):
        if runs and runs[-1][1] == time - 1:
            runs[-1] = (runs[-1][0], time)
        else:
            runs.append((time, time))
    return runs


def _when(lo: int, hi: int) -> str:
    """``step at t=3`` or ``steps at t=3..5``."""
    return f"step at t={lo}" if lo == hi else f"steps at t={lo}..{hi}"


def _steps(times: Iterable[int]) -> List[str]:
    """:func:`_when` for each run of consecutive times."""
    return [_when(lo, hi) for lo, hi in _ranges(times)]


def _vertex_problems(inst: Instance, plan: Plan) -> List[str]:
    """Steps on terms that are not vertices."""
    return [f"at {plan[t]} at t={t}, which is not a vertex" for t in sorted(plan) if plan[t] not in inst.adj]


def _step_problems(inst: Instance, plan: Plan) -> List[str]:
    """Moves between vertices that are not edges (waiting is always allowed)."""
    problems = []
    for time in sorted(plan):
        u, v = plan.get(time - 1), plan[time]
        if u is not None and u != v and u in inst.adj and v in inst.adj and not inst.has_edge(u, v):
            problems.append(f"jump from {u} to {v} at t={time}")
    return problems


def _block_problems(inst: Instance, plan: Plan) -> List[str]:
    """Steps on a vertex after it was blocked, one message per stay there."""
    blocked: Dict[Vertex, int] = {}
    for vertex, time in inst.blocks:
        blocked.setdefault(vertex, time)
    stays: List[Tuple[Vertex, int, int]] = []
    for time in sorted(plan):
        vertex = plan[time]
        if vertex in blocked and time > blocked[vertex]:
            if stays and stays[-1][0] == vertex and stays[-1][2] == time - 1:
                stays[-1] = (vertex, stays[-1][1], time)
            else:
                stays.append((vertex, time, time))
    return [f"{_when(lo, hi)} on blocked vertex {vertex}, blocked after t={blocked[vertex]}"
            for vertex, lo, hi in stays]


def _makespan_problems(plan: Plan, span: _Span) -> List[str]:
    """Steps after the makespan (or, if relative, after join + makespan)."""
    return [f"{steps} beyond the makespan (t={span.limit})" for steps in _steps(t for t in plan if t > span.limit)]


def _start_problems(inst: Instance, agent: Agent, plan: Plan, span: _Span) -> List[str]:
    """At its join time an agent is at its start."""
    vertex = plan.get(span.join)
    if vertex is not None and vertex != inst.start.get(agent):
        return [f"at {vertex} at t={span.join}, not at its start {inst.start.get(agent)}"]
    return []


def _coverage_problems(plan: Plan, span: _Span) -> List[str]:
    """Exactly one step per time of the presence interval, none outside."""
    missing = [t for t in range(span.join, span.end + 1) if t not in plan]
    extra = [t for t in plan if (t < span.join or t > span.end) and t <= span.limit]
    return ([f"missing {steps}" for steps in _steps(missing)]
            + [f"extra {steps} outside its interval t={span.join}..{span.end}" for steps in _steps(extra)])


def _goal_problems(inst: Instance, agent: Agent, plan: Plan, goals: GoalTimeline, span: _Span) -> List[str]:
    """An agent that does not leave ends at the goal in force at its end."""
    if agent in inst.leaves or span.end not in plan or _at_goal(plan, goals, span.end):
        return []
    fact = current_goal(goals, span.end)
    return [] if fact is None else [f"not at goal {fact.arguments[1]} at t={span.end}"]


def _changed_problems(path: Plan, plan: Plan, span: _Span, listed: bool) -> List[str]:
    """``changed/1`` lists an agent exactly if its plan differs from its path."""
    existing = extend(path, span.end)
    differs = any(plan.get(t) != existing.get(t) for t in range(span.join, span.end + 1))
    if differs and not listed:
        return ["plan differs from its existing path, but changed/1 is missing"]
    if listed and not differs:
        return ["changed/1 is given, but the plan equals its existing path"]
    return []


# -- command line ------------------------------------------------------------------

def _parser() -> argparse.ArgumentParser:
    """The command line of ``dmapf-validate``."""
    parser = argparse.ArgumentParser(
        prog="dmapf-validate",
        usage="%(prog)s INSTANCE... RESULT [--on-goal {stay,vanish}] [--horizon {absolute,relative}]",
        description="Check a dmapf result file against its instance, independently of the encodings. "
                    "Exit 0 if valid, 1 with one violation per line if not, 65 for invalid input.")
    parser.add_argument("files", nargs="+", metavar="FILE", help="the instance files, then the result file")
    parser.add_argument("--on-goal", choices=ON_GOAL, default="stay",
                        help="what an agent does at its goal (default: %(default)s)")
    parser.add_argument("--horizon", choices=HORIZONS, default="absolute",
                        help="whether the makespan counts from 0 or from each join (default: %(default)s)")
    return parser


def _read_result(path: str) -> Result:
    """Read a result file, as :class:`InputError` if it cannot be read or is no facts file."""
    try:
        return read(path)
    except OSError as err:
        raise InputError(f"cannot read result file {path}: {err.strerror or err}") from None
    except ResultSyntaxError as err:
        raise InputError(str(err)) from None


def _read_bytes(path: str) -> bytes:
    """The bytes of an instance file, read once: at most :data:`dmapf.result.MAX_BYTES`, strict UTF-8
    without a BOM."""
    try:
        data = read_bytes(path)
        decode(data, path)
    except OSError as err:
        raise InputError(f"cannot read instance file {path}: {err.strerror or err}") from None
    except ResultSyntaxError as err:
        raise InputError(str(err)) from None
    return data


def load_instance(paths: Sequence[str], on_goal: str, horizon: str) -> Instance:
    """Load and check the instance files (see :func:`main`).

    Each file is read once and must be UTF-8 without a byte order mark.  A
    file that is not a regular file (a pipe, ``/dev/stdin``) is loaded from a
    temporary copy of those bytes, so that the loader's several passes see the
    same input; messages name the file as given.
    """
    with tempfile.TemporaryDirectory(prefix="dmapf-validate-") as tmp:
        names: List[str] = []
        copies: Dict[str, str] = {}
        for index, path in enumerate(paths):
            data = _read_bytes(path)
            if os.path.isfile(path):
                names.append(path)
                continue
            copy = os.path.join(tmp, f"{index}-{os.path.basename(path) or 'input'}")
            with open(copy, "wb") as out:
                out.write(data)
            names.append(copy)
            copies[copy] = path
        try:
            inst = load(names)
            check(inst, on_goal=on_goal, horizon=horizon, repair=True, on_occupied="wait")
        except InputError as err:
            text = str(err)
            for copy, path in copies.items():
                text = text.replace(copy, path)
            raise InputError(text) from None
    return inst


def _summary(res: Result) -> str:
    """``valid: N agents, M steps`` (planned agents, last time step)."""
    steps = max((t for plan in res.plans.values() for t in plan), default=0)
    status = "" if res.status == SOLVED else f" (status {res.status})"
    return f"valid: {len(res.plans)} agents, {steps} steps{status}"


def main(argv: Optional[Sequence[str]] = None) -> None:
    """Entry point of ``dmapf-validate``.

    The instance must pass :func:`dmapf.checks.check` (with ``repair``, as
    the solver may have repaired conflicting paths); a file that cannot be
    read, is not UTF-8 (or starts with a byte order mark), or a result file
    that is not ground facts, is invalid input: one line on stderr, exit 65.
    """
    parser = _parser()
    args = parser.parse_args(argv)
    if len(args.files) < 2:
        parser.error("need at least one instance file and a result file")
    try:
        inst = load_instance(args.files[:-1], args.on_goal, args.horizon)
        res = _read_result(args.files[-1])
    except InputError as err:
        print(f"{PROG}: invalid input: {_one_line(str(err))}", file=sys.stderr)
        sys.exit(EXIT_INVALID)
    problems = validate(inst, res, on_goal=args.on_goal, horizon=args.horizon)
    try:
        print("\n".join(problems) if problems else _summary(res), flush=True)
    except BrokenPipeError:  # e.g. piped into head: the verdict is the exit code
        sys.stdout = None  # type: ignore[assignment]
    sys.exit(1 if problems else 0)


def _one_line(text: str) -> str:
    """``text`` with line breaks shown as spaces (an error is one line)."""
    return " ".join(text.split("\n"))


if __name__ == "__main__":
    main()
