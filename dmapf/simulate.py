"""A simulator that plays an online MovingAI stream through ``dmapf --online --format json``.

It is a client in its own process, as a robot fleet's controller would be:
it starts ``dmapf BASE --online --format json --on-goal vanish --horizon
relative`` and, for each simulated step t,

1. draws the delays of t (each agent on the map that is still moving is
   delayed, ``delay(A,t,1)``, with probability ``p``; a seeded
   :class:`random.Random`),
2. sends the arrivals due at t and those delays as one request (nothing if
   there are none: the plans stand) and applies the answer's plan deltas,
3. executes one step: every agent on the map moves to its planned cell of
   t+1, a delayed one stays where it is (the world decides, not the plan),
   and a joiner enters when its plan starts;
4. checks the executed step with the project's conflict definition
   (:func:`dmapf.conflicts.conflicts`) and that each agent moved along an
   edge and its plan agrees with where it really is; each answer's plans,
   as they then stand from its time on, are checked for conflicts too.

At the end the executed history (plus the plans of the agents still moving)
is checked as a result by :func:`dmapf.validate.validate` against the base
instance plus every accepted fact that was sent.  The summary gives the
throughput (arrivals at the goal per 100 steps), the delays, the replans
(answers that changed existing plans) and their latency measured in the
client around each request and answer, the entry waits, and every agent that
did not arrive, with the reason.

``python -m dmapf.simulate`` and ``examples/simulate.py`` are its command
line; the test suite uses :func:`simulate` and :func:`check_step`.
"""
from __future__ import annotations

import argparse
import json
import os
import random
import statistics
import subprocess
import sys
import tempfile
import time as clock
from dataclasses import dataclass, field
from typing import Dict, List, Optional, Sequence, Set, Tuple

from clingo.symbol import Number, Symbol, parse_term

from .checks import check
from .conflicts import Conflict, conflicts
from .importers import GridMap, read_map, read_scen
from .instance import EXIT_INVALID, InputError, Instance, from_symbols, read_texts, xy
from .result import Result
from .validate import validate

Agent = Symbol
Vertex = Symbol
Plan = Dict[int, Vertex]
#: what dmapf is told about the semantics of an online stream (README "Instance contract")
STREAM_OPTIONS = ("--on-goal", "vanish", "--horizon", "relative")


@dataclass(frozen=True)
class Task:
    """One row of an online scenario: agent ``agent`` appears at ``start`` at ``arrival``."""

    agent: int
    start: Tuple[int, int]
    goal: Tuple[int, int]
    arrival: int

    def facts(self) -> str:
        """The facts that introduce the agent in an online batch."""
        a, (sx, sy), (gx, gy) = self.agent, self.start, self.goal
        return f"agent({a}). start({a},({sx},{sy})). goal({a},({gx},{gy})). join({a},{self.arrival})."


@dataclass
class Config:
    """One simulated run."""

    map: str
    scen: str
    steps: int = 200
    delay_prob: float = 0.05
    seed: int = 1
    #: the relative horizon is the longest shortest path of the tasks plus this
    slack: int = 10
    #: at most this many arrivals (the first rows of the scenario); None: all due within ``steps``
    agents: Optional[int] = None
    #: after ``steps``, go on (no new arrivals) until no agent is on the map or waiting
    drain: bool = False
    dmapf: Sequence[str] = ()
    dmapf_args: Sequence[str] = ()
    progress: int = 20


# -- the stream and the base instance --------------------------------------------------

def read_tasks(config: Config) -> Tuple[GridMap, List[Task]]:
    """The map and the tasks that arrive before ``config.steps`` (agents numbered 1.. in row order)."""
    grid = read_map(config.map)
    rows = read_scen(config.scen, grid)
    tasks = [Task(i + 1, r.start, r.goal, r.arrival or 0) for i, r in enumerate(rows)]
    tasks = [t for t in tasks if t.arrival < config.steps]
    return grid, tasks[:config.agents] if config.agents is not None else tasks


def base_instance(grid: GridMap, tasks: Sequence[Task], slack: int) -> str:
    """The instance dmapf starts from: the grid, its obstacles and the relative makespan (no agents).

    The makespan is the longest shortest path of the tasks plus ``slack``
    (as ``dmapf-import movingai`` computes it for an online scenario).
    """
    longest = 0
    by_goal: Dict[Tuple[int, int], List[int]] = {}
    for task in tasks:
        gx, gy = task.goal
        dist = by_goal.setdefault(task.goal, grid.distances(gx, gy))
        sx, sy = task.start
        if dist[sy * grid.width + sx] < 0:
            raise InputError(f"task of agent {task.agent}: goal {task.goal} not reachable from {task.start}")
        longest = max(longest, dist[sy * grid.width + sx])
    lines = [f"% dmapf simulate: {grid.path}", f"grid({grid.width},{grid.height})."]
    for y, row in enumerate(grid.blocked):
        cells = [f"({x},{y})" for x, b in enumerate(row) if b]
        if cells:
            lines.append(f"obstacle({';'.join(cells)}).")
    lines.append(f"makespan({longest + slack}).")
    return "\n".join(lines) + "\n"


def load_instance(text: str, checked: bool = True) -> Instance:
    """An instance from facts text; ``checked``: as dmapf checks a stream (vanish, relative).

    The instance of a whole run (the base plus every accepted batch) is
    loaded unchecked: an online batch may let two agents join on one cell at
    one time (the second waits at the entrance, ``--on-occupied wait``),
    which the instance checks refuse in a file.
    """
    symbols, origin = read_texts([("simulation", text)])
    inst = from_symbols(symbols, origin=origin)
    if checked:
        check(inst, on_goal="vanish", horizon="relative")
    return inst


# -- the planner process ------------------------------------------------------------------

class Planner:
    """``dmapf BASE --online --format json``: one request line in, one answer line out."""

    def __init__(self, command: Sequence[str], base_path: str, args: Sequence[str]) -> None:
        argv = [*command, base_path, "--online", "--format", "json", *STREAM_OPTIONS, *args]
        self.proc = subprocess.Popen(argv, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, bufsize=1)
        self.first = self._read()

    def _read(self) -> Dict[str, object]:
        """The next answer; a planner that ended is an error."""
        assert self.proc.stdout is not None
        line = self.proc.stdout.readline()
        if not line:
            raise RuntimeError(f"dmapf ended (exit {self.proc.wait()}) without answering")
        return json.loads(line)

    def ask(self, t: int, facts: str) -> Tuple[Dict[str, object], float]:
        """Send a batch at time ``t``; the answer and the latency in ms around it."""
        assert self.proc.stdin is not None
        began = clock.perf_counter()
        self.proc.stdin.write(json.dumps({"time": t, "facts": facts}) + "\n")
        self.proc.stdin.flush()
        answer = self._read()
        return answer, (clock.perf_counter() - began) * 1000.0

    def close(self) -> int:
        """End the session (end of input); dmapf's exit code."""
        if self.proc.stdin:
            self.proc.stdin.close()
        try:
            return self.proc.wait(timeout=60)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            return self.proc.wait()


# -- checking one executed step --------------------------------------------------------------

def describe(conflict: Conflict) -> str:
    """A collision at an executed step, in words."""
    if conflict.other is None:
        return (f"t={conflict.time}: agents {conflict.first} and {conflict.second} collide at {conflict.vertex}")
    return (f"t={conflict.time}: agents {conflict.first} and {conflict.second} swap between "
            f"{conflict.vertex} and {conflict.other}")


def check_step(t: int, before: Dict[Agent, Vertex], after: Dict[Agent, Vertex],
               inst: Optional[Instance] = None) -> List[str]:
    """The collisions of the executed step from ``t`` to ``t+1`` (and, with ``inst``, its jumps).

    ``before`` and ``after`` are where the agents on the map are at ``t``
    and ``t+1`` (an agent that entered at ``t+1`` is only in ``after``, one
    that vanished only in ``before``).  Collisions are
    :func:`dmapf.conflicts.conflicts` of these two steps.
    """
    window: Dict[Agent, Plan] = {a: {t: v} for a, v in before.items()}
    for a, v in after.items():
        window.setdefault(a, {})[t + 1] = v
    problems = [describe(c) for c in conflicts(window, since=t) if c.time == t + 1]
    if inst is not None:
        for a, v in sorted(after.items()):
            u = before.get(a)
            if u is not None and u != v and not inst.has_edge(u, v):
                problems.append(f"t={t + 1}: agent {a} jumps from {u} to {v}")
    return problems


def check_place(t: int, here: Dict[Agent, Vertex]) -> List[str]:
    """The vertex collisions among the agents on the map at ``t`` (for agents that enter at ``t``)."""
    return [describe(c) for c in conflicts({a: {t: v} for a, v in here.items()}, since=t)]


# -- the world: what really happened --------------------------------------------------------

_TERMS: Dict[str, Symbol] = {}


def term(text: str) -> Symbol:
    """A vertex or agent of an answer as a symbol (parsed once per text)."""
    sym = _TERMS.get(text)
    if sym is None:
        sym = _TERMS[text] = parse_term(text)
    return sym


def shifted(plan: Plan, t: int) -> Plan:
    """``plan`` after ``delay(A,t,1)`` and nothing else: held at its ``t`` cell one more step."""
    out = {tt: v for tt, v in plan.items() if tt <= t}
    out[t + 1] = plan[t]
    out.update({tt + 1: v for tt, v in plan.items() if tt > t})
    return out


@dataclass
class World:
    """The executed positions, the plans as dmapf last sent them, and what became of each agent.

    An agent whose plan ends away from its goal (``unreachable``) is taken off
    the map there, as the result contract has it (its plan ends where it stood).
    """

    goal: Dict[Agent, Vertex]
    plans: Dict[Agent, Plan] = field(default_factory=dict)
    executed: Dict[Agent, Plan] = field(default_factory=dict)
    #: on the map now; joined but not yet entered (a plan that starts later)
    active: Set[Agent] = field(default_factory=set)
    waiting: Set[Agent] = field(default_factory=set)
    entered: Dict[Agent, int] = field(default_factory=dict)
    arrived: Dict[Agent, int] = field(default_factory=dict)
    #: plans that ended away from the goal (unreachable)
    stopped: Dict[Agent, int] = field(default_factory=dict)
    unplaced: List[Agent] = field(default_factory=list)
    unreachable: List[Agent] = field(default_factory=list)
    refused: List[Agent] = field(default_factory=list)
    #: collisions, jumps, plans that disagree with the world, answers whose plans collide, refused batches
    problems: List[str] = field(default_factory=list)

    def apply(self, answer: Dict) -> None:
        """An answer's plan deltas (each replaces the plan from the answer's time on), entries, failures."""
        t = answer["time"]
        for name, delta in answer["plans"].items():
            a = term(name)
            plan = {tt: v for tt, v in self.plans.get(a, {}).items() if tt < t}
            plan.update({delta["from"] + i: term(v) for i, v in enumerate(delta["path"])})
            self.plans[a] = plan
            if a not in self.executed and plan:
                self.waiting.add(a)
        self.entered.update({term(a): e for a, e in answer["entered"].items()})
        self.unplaced.extend(term(a) for a in answer["unplaced"])
        self.unreachable.extend(term(a) for a in answer["unreachable"])
        if answer["plans"]:  # the plans as they now stand, before any of it is executed
            ahead = {a: {tt: v for tt, v in plan.items() if tt >= t} for a, plan in self.plans.items()
                     if plan and max(plan) >= t}
            self.problems.extend(f"the plans of the answer at t={t} collide: {describe(c)}"
                                 for c in conflicts(ahead, since=t))

    def here(self, t: int) -> Dict[Agent, Vertex]:
        """Where the agents on the map are at ``t``."""
        return {a: self.executed[a][t] for a in self.active}

    def moving(self, t: int) -> List[Agent]:
        """The agents on the map at ``t`` whose plans go on after ``t`` (those a delay can hold)."""
        return sorted(a for a in self.active if t + 1 in self.plans[a])

    def busy(self) -> bool:
        """Whether some agent is on the map or waiting to enter."""
        return bool(self.active or self.waiting)

    def place(self, t: int) -> None:
        """Agents whose plans start at ``t`` enter the map now (a joiner that entered at once)."""
        entering = sorted(a for a in self.waiting if min(self.plans[a]) == t)
        if not entering:
            return
        for a in entering:
            self.executed[a] = {t: self.plans[a][t]}
            self.active.add(a)
            self.waiting.discard(a)
        self.problems.extend(check_place(t, self.here(t)))
        self.settle(t)

    def advance(self, t: int, delayed: Set[Agent], inst: Instance) -> None:
        """Execute the step from ``t`` to ``t+1``: plans are followed, delayed agents stay; check it."""
        self.settle(t)  # a plan the answer at t cut there (unreachable)
        before = self.here(t)
        after: Dict[Agent, Vertex] = {}
        for a in sorted(self.active):
            plan = self.plans[a]
            if plan.get(t) != before[a]:
                self.problems.append(f"t={t}: agent {a} is at {before[a]}, its plan says {plan.get(t)}")
            after[a] = before[a] if a in delayed else plan[t + 1]
            if a in delayed and plan.get(t + 1) != before[a]:
                self.problems.append(f"t={t + 1}: the plan of agent {a} ignores its delay at t={t}")
        for a in sorted(a for a in self.waiting if min(self.plans[a]) == t + 1):
            after[a] = self.plans[a][t + 1]
            self.waiting.discard(a)
            self.executed[a] = {}
        self.problems.extend(check_step(t, before, after, inst))
        for a, v in after.items():
            self.executed[a][t + 1] = v
        self.active = set(after)
        self.settle(t + 1)

    def settle(self, t: int) -> None:
        """Agents whose plans end at ``t`` leave the map: arrived (at the goal: vanish) or stopped."""
        for a in sorted(a for a in self.active if t + 1 not in self.plans[a]):
            self.active.discard(a)
            if self.executed[a][t] == self.goal[a]:
                self.arrived[a] = t
            else:
                self.stopped[a] = t

    def result(self, end: int) -> Result:
        """The run as a result: the executed history to ``end``, then the plans as they stand."""
        plans: Dict[Agent, Plan] = {}
        for a, plan in self.plans.items():
            merged = {tt: v for tt, v in plan.items() if tt > end}
            merged.update(self.executed.get(a, {}))
            if merged:
                plans[a] = merged
        failed = bool(self.unplaced or self.unreachable)
        return Result(plans=plans, status="unsolved" if failed else "solved", unplaced=list(self.unplaced),
                      unreachable=list(self.unreachable), entered=dict(self.entered))


# -- the run -----------------------------------------------------------------------------------

@dataclass
class Stats:
    """What the client counted while it talked to dmapf."""

    requests: int = 0
    latency_ms: List[float] = field(default_factory=list)
    #: answers that changed plans of agents already planned, and their latencies
    replan_ms: List[float] = field(default_factory=list)
    delays: int = 0
    #: delays of batches whose answer changed more than the delayed agents' shifted plans
    delays_forced: int = 0
    entry_wait: int = 0
    arrivals: int = 0
    sent: List[str] = field(default_factory=list)
    #: per request: time, latency, arrivals, delays, changed agents, status, dmapf's own event time
    log: List[Dict[str, object]] = field(default_factory=list)


def exchange(planner: Planner, world: World, stats: Stats, t: int, arrivals: Sequence[Task],
             delays: Sequence[Agent]) -> Set[Agent]:
    """Send the batch of ``t``, apply its answer; the delays that happened (none if it was refused)."""
    facts = " ".join([task.facts() for task in arrivals] + [f"delay({a},{t},1)." for a in delays])
    old = {a: world.plans[a] for a in delays}
    answer, ms = planner.ask(t, facts)
    stats.requests += 1
    stats.latency_ms.append(ms)
    if not answer.get("ok"):
        world.problems.append(f"t={t}: dmapf refused the batch {facts!r}: {answer.get('error')}")
        world.refused.extend(Number(task.agent) for task in arrivals)
        return set()
    stats.sent.append(facts)
    stats.arrivals += len(arrivals)
    stats.delays += len(delays)
    world.apply(answer)
    changed = {term(a) for a in answer["changed"]}
    if changed:
        stats.replan_ms.append(ms)
    if changed - {a for a in delays if world.plans[a] == shifted(old[a], t)}:
        stats.delays_forced += len(delays)
    stats.entry_wait += int(answer["metrics"].get("entry_wait", 0))
    stats.log.append({"time": t, "ms": round(ms, 1), "arrivals": len(arrivals), "delays": len(delays),
                      "changed": len(changed), "status": answer["status"],
                      "dmapf_ms": answer["metrics"].get("time_ms"), "solve_calls": answer["metrics"].get("solve_calls")})
    return set(delays)


def run_steps(config: Config, planner: Planner, world: World, inst: Instance, tasks: Sequence[Task],
              stats: Stats) -> int:
    """Simulate the steps (and, with ``drain``, on until everyone is done); the last executed time."""
    due: Dict[int, List[Task]] = {}
    for task in tasks:
        due.setdefault(task.arrival, []).append(task)
    rng = random.Random(config.seed)
    limit = config.steps + (inst.makespan or 0) + 1 if config.drain else config.steps
    t = 0
    while t < config.steps or (t < limit and world.busy()):
        delays = [a for a in world.moving(t) if rng.random() < config.delay_prob]
        arrivals = due.get(t, [])
        held = exchange(planner, world, stats, t, arrivals, delays) if delays or arrivals else set()
        world.place(t)
        world.advance(t, held, inst)
        t += 1
        if config.progress and t % config.progress == 0:
            print(f"simulate: t={t}: {len(world.active)} on the map, {len(world.waiting)} waiting, "
                  f"{len(world.arrived)} arrived, {len(stats.replan_ms)} replans, {len(world.problems)} problems",
                  file=sys.stderr, flush=True)
    return t


@dataclass
class Summary:
    """The outcome of a simulated run (see :func:`summary_lines`)."""

    steps: int
    end: int
    joined: int
    arrived: int
    arrived_in_steps: int
    delays: int
    delays_forced: int
    requests: int
    latency_ms: List[float]
    replan_ms: List[float]
    entry_waits: int
    entry_wait: int
    not_arrived: Dict[str, List[str]]
    step_problems: List[str]
    violations: List[str]
    exit_code: int
    wall_s: float
    #: per request (see :class:`Stats`)
    log: List[Dict[str, object]] = field(default_factory=list)

    @property
    def throughput(self) -> float:
        """Agents that reached their goals per 100 simulated steps (within ``steps``)."""
        return 100.0 * self.arrived_in_steps / self.steps if self.steps else 0.0

    @property
    def valid(self) -> bool:
        """No collision or disagreement at an executed step, and the validator finds nothing."""
        return not self.step_problems and not self.violations

    def as_dict(self) -> Dict[str, object]:
        """The summary as JSON-ready values."""
        out = dict(self.__dict__)
        out.update(throughput=self.throughput, valid=self.valid)
        return out


def not_arrived(world: World) -> Dict[str, List[str]]:
    """The agents that did not reach their goals, by reason."""
    reasons: Dict[str, List[Agent]] = {
        "unplaced": list(world.unplaced),
        "unreachable": sorted(set(world.unreachable) | set(world.stopped)),
        "refused": list(world.refused),
        "waiting at the entrance": sorted(world.waiting),
        "still moving at the end": sorted(world.active),
    }
    return {why: [str(a) for a in agents] for why, agents in reasons.items() if agents}


def simulate(config: Config) -> Summary:
    """Play the stream of ``config`` through a dmapf process; the summary of the run."""
    began = clock.perf_counter()
    grid, tasks = read_tasks(config)
    base = base_instance(grid, tasks, config.slack)
    inst = load_instance(base)
    world = World(goal={Number(task.agent): xy(*task.goal) for task in tasks})
    stats = Stats()
    with tempfile.TemporaryDirectory(prefix="dmapf-simulate-") as tmp:
        path = os.path.join(tmp, "base.lp")
        with open(path, "w") as out:
            out.write(base)
        planner = Planner(config.dmapf or dmapf_command(), path, config.dmapf_args)
        try:
            end = run_steps(config, planner, world, inst, tasks, stats)
        finally:
            code = planner.close()
    full = load_instance(base + "\n".join(stats.sent) + "\n", checked=False)
    violations = validate(full, world.result(end), on_goal="vanish", horizon="relative")
    return Summary(steps=config.steps, end=end, joined=stats.arrivals, arrived=len(world.arrived),
                   arrived_in_steps=sum(1 for t in world.arrived.values() if t <= config.steps),
                   delays=stats.delays, delays_forced=stats.delays_forced, requests=stats.requests,
                   latency_ms=stats.latency_ms, replan_ms=stats.replan_ms,
                   entry_waits=sum(1 for a, e in world.entered.items() if e > full.join_time(a)),
                   entry_wait=stats.entry_wait, not_arrived=not_arrived(world), step_problems=world.problems,
                   violations=violations, exit_code=code, wall_s=clock.perf_counter() - began, log=stats.log)


def _latency(values: Sequence[float]) -> str:
    """``median M ms, max X ms`` (or ``-``)."""
    if not values:
        return "-"
    return f"median {statistics.median(values):.0f} ms, max {max(values):.0f} ms"


def _slowest(log: Sequence[Dict[str, object]]) -> str:
    """The slowest request: its time, latency and what it held."""
    if not log:
        return "-"
    worst = max(log, key=lambda r: float(r["ms"]))  # type: ignore[arg-type]
    return (f"t={worst['time']}: {float(worst['ms']):.0f} ms ({worst['arrivals']} arrivals, {worst['delays']} "
            f"delays, {worst['changed']} changed, {worst['solve_calls']} solve calls)")


def summary_lines(s: Summary, config: Config) -> List[str]:
    """The summary as the command prints it."""
    missing = sum(len(v) for v in s.not_arrived.values())
    reasons = "; ".join(f"{why} {len(agents)} ({' '.join(agents[:10])}{' ...' if len(agents) > 10 else ''})"
                        for why, agents in s.not_arrived.items())
    verdict = "valid" if not s.violations else f"{len(s.violations)} violations, first: {s.violations[0]}"
    steps = f"{s.steps}" + (f" (+{s.end - s.steps} draining)" if s.end > s.steps else "")
    return [
        f"steps simulated   {steps}",
        f"agents arrived    {s.arrived} / {s.joined} joined; throughput {s.throughput:.1f} per 100 steps",
        f"delays injected   {s.delays} (1 step each: p={config.delay_prob}, seed {config.seed}); "
        f"{s.delays_forced} forced a replan",
        f"requests          {s.requests}, latency {_latency(s.latency_ms)}",
        f"replans           {len(s.replan_ms)} (answers that changed plans), latency {_latency(s.replan_ms)}",
        f"slowest request   {_slowest(s.log)}",
        f"entry waits       {s.entry_waits} agents waited, {s.entry_wait} steps in total",
        f"not arrived       {missing}" + (f": {reasons}" if reasons else ""),
        f"executed steps    {len(s.step_problems)} problems"
        + (f", first: {s.step_problems[0]}" if s.step_problems else " (no collision)"),
        f"validator         {verdict}",
        f"dmapf exit        {s.exit_code}",
        f"wall time         {s.wall_s:.1f} s",
        f"run               {'VALID' if s.valid else 'INVALID'}",
    ]


# -- command line ------------------------------------------------------------------------------

def dmapf_command() -> List[str]:
    """How to start dmapf: the one :func:`dmapf.bench_runner.dmapf_command` finds (the venv's script)."""
    from .bench_runner import dmapf_command as find

    return find()


def parser() -> argparse.ArgumentParser:
    """The command line of ``python -m dmapf.simulate`` (and ``examples/simulate.py``)."""
    p = argparse.ArgumentParser(
        prog="simulate", usage="%(prog)s MAP SCEN [options] [-- DMAPF OPTIONS]",
        description="Play an online MovingAI scenario (10th column: arrival time) through "
                    "'dmapf --online --format json', inject random delays, execute the plans step by step and "
                    "check every step. The summary goes to stdout, progress to stderr. Exit 0 if the run is "
                    "valid, 1 if not, 65 for invalid input. Options after '--' go to dmapf.")
    p.add_argument("map", help="the MovingAI .map file")
    p.add_argument("scen", help="the online .scen file (a 10th column with the arrival times)")
    p.add_argument("--steps", type=int, default=200, help="steps to simulate (default: %(default)s)")
    p.add_argument("--delay-prob", type=float, default=0.05,
                   help="per agent and step, the probability of a one-step delay (default: %(default)s)")
    p.add_argument("--seed", type=int, default=1, help="the seed of the delays (default: %(default)s)")
    p.add_argument("--slack", type=int, default=10,
                   help="the relative makespan is the longest shortest path plus this (default: %(default)s)")
    p.add_argument("--agents", type=int, help="at most this many arrivals (default: all within the steps)")
    p.add_argument("--drain", action="store_true",
                   help="after the steps, go on without arrivals until no agent is on the map")
    p.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    p.add_argument("--log", metavar="FILE", help="write one JSON line per request (time, latency, counts) to FILE")
    p.add_argument("--progress", type=int, default=20, help="a progress line every N steps (0: none)")
    return p


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Entry point: parse, simulate, print the summary; the exit code."""
    argv = list(sys.argv[1:] if argv is None else argv)
    extra = argv[argv.index("--") + 1:] if "--" in argv else []
    args = parser().parse_args(argv[:argv.index("--")] if "--" in argv else argv)
    if args.steps < 1 or not 0 <= args.delay_prob <= 1 or args.slack < 0:
        parser().error("--steps must be positive, --delay-prob in [0,1], --slack not negative")
    config = Config(args.map, args.scen, steps=args.steps, delay_prob=args.delay_prob, seed=args.seed,
                    slack=args.slack, agents=args.agents, drain=args.drain, dmapf_args=extra,
                    progress=args.progress)
    try:
        result = simulate(config)
    except InputError as err:
        print(f"simulate: invalid input: {err}", file=sys.stderr)
        return EXIT_INVALID
    if args.log:
        with open(args.log, "w") as out:
            out.writelines(json.dumps(record) + "\n" for record in result.log)
    if args.json:
        print(json.dumps(result.as_dict()))
    else:
        print("\n".join(summary_lines(result, config)))
    return 0 if result.valid else 1


if __name__ == "__main__":
    sys.exit(main())
