"""Property tests (hypothesis) on random small instances and event streams.

Every run ends in one of the documented outcomes:

* a result :func:`dmapf.validate.validate` accepts, with status ``solved``
  and exit code 10 or 30;
* status ``unsolved`` with exit code 20, plans that are valid as far as they
  go, and every agent without a plan listed as ``unplaced``/``unreachable``;
* :class:`dmapf.instance.InputError` for invalid input.

Anything else (another exception, an invalid plan) fails.  The examples are
derandomised, so a run is reproducible.  Shrinking is off to keep the run
short; set DMAPF_FUZZ_SHRINK=1 to get minimal failing examples.  The minimal
examples found so far are kept as regression cases in :data:`REPROS`.
"""
from __future__ import annotations

import os
import tempfile
from typing import Dict, List, Tuple

import pytest
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st

from conftest import OPTIMAL, SOLVED, UNSAT, app, check_code, STRATEGIES, load_text, solve_and_validate, validate
from dmapf.grounding import Stopper
from dmapf.instance import InputError
from dmapf.options import Options

PHASES = [Phase.explicit, Phase.generate] + ([Phase.shrink] if os.environ.get("DMAPF_FUZZ_SHRINK") else [])
SETTINGS = settings(max_examples=30, deadline=None, derandomize=True, database=None, phases=PHASES,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])

Cell = Tuple[int, int]


def shortest_route(free: List[Cell], start: Cell, goal: Cell) -> List[Cell]:
    """A shortest route on the free cells (BFS), or [] if there is none."""
    parent = {start: None}
    queue = [start]
    for cell in queue:
        if cell == goal:
            break
        x, y = cell
        for nxt in ((x + 1, y), (x - 1, y), (x, y + 1), (x, y - 1)):
            if nxt in free and nxt not in parent:
                parent[nxt] = cell
                queue.append(nxt)
    if goal not in parent:
        return []
    route = [goal]
    while route[-1] != start:
        route.append(parent[route[-1]])
    return route[::-1]


@st.composite
def path_to_goal(draw, free: List[Cell], start: Cell, goal: Cell, makespan: int) -> List[Cell]:
    """An existing path: a shortest route with random waits, mostly ending at the goal.

    Sometimes it is cut short (the agent is still under way: its path ends
    before the goal and waits there).
    """
    route = shortest_route(free, start, goal) or [start]
    walk = [route[0]]
    spare = max(0, makespan - (len(route) - 1))
    for cell in route[1:]:
        for _ in range(draw(st.integers(0, min(1, spare)))):
            walk.append(walk[-1])
            spare -= 1
        walk.append(cell)
    if draw(st.integers(0, 9)) == 0:  # cut short
        walk = walk[:draw(st.integers(1, len(walk)))]
    return walk[:makespan + 1]


@st.composite
def instances(draw, events: bool = True, paths: bool = True) -> str:
    """Instance text: a small grid, 1-4 agents, optional paths and events.

    Most draws are valid; some are not (two agents on one start, an
    unreachable goal, conflicting paths, an event after the makespan, a
    delay beyond the horizon, a position that is not one step from where the
    agent was or where another agent is), and those must be refused with
    :class:`InputError`.
    """
    w, h = draw(st.integers(2, 5)), draw(st.integers(1, 4))
    cells = [(x, y) for y in range(h) for x in range(w)]
    obstacles = draw(st.lists(st.sampled_from(cells), max_size=max(0, len(cells) // 4), unique=True))
    free = [c for c in cells if c not in obstacles] or cells[:1]
    obstacles = [c for c in obstacles if c not in free]
    n = draw(st.integers(1, min(4, len(free))))
    starts = draw(st.lists(st.sampled_from(free), min_size=n, max_size=n, unique=True))
    goals = draw(st.lists(st.sampled_from(free), min_size=n, max_size=n, unique=True))
    makespan = draw(st.integers(w + h - 2, w + h + 4))
    lines = [f"grid({w},{h}).", f"makespan({makespan})."]
    lines += [f"obstacle(({x},{y}))." for x, y in obstacles]
    for a in range(1, n + 1):
        (sx, sy), (gx, gy) = starts[a - 1], goals[a - 1]
        lines.append(f"agent({a}). start({a},({sx},{sy})). goal({a},({gx},{gy})).")
    with_path = draw(st.lists(st.integers(1, n), max_size=n, unique=True)) if paths else []
    for a in with_path:
        walk = draw(path_to_goal(free, starts[a - 1], goals[a - 1], makespan))
        lines += [f"path({a},{t},({x},{y}))." for t, (x, y) in enumerate(walk)]
    if events:
        joiners = [a for a in range(1, n + 1) if a not in with_path]
        for a in draw(st.lists(st.sampled_from(joiners), max_size=2, unique=True)) if joiners else []:
            lines.append(f"join({a},{draw(st.integers(1, 4))}).")
        for _ in range(draw(st.integers(0, 3))):
            kind = draw(st.sampled_from(["leave", "block", "retarget", "delay", "position"]))
            t = draw(st.integers(0, makespan))
            if kind == "delay":
                lines.append(f"delay({draw(st.integers(1, n))},{min(t, 4)},{draw(st.integers(1, 3))}).")
            elif kind == "position":
                # a step beside the agent's start at t=1 (often possible), or anywhere later
                a = draw(st.integers(1, n))
                (sx, sy), early = starts[a - 1], draw(st.booleans())
                near = [c for c in free if abs(c[0] - sx) + abs(c[1] - sy) <= 1] if early else free
                x, y = draw(st.sampled_from(near))
                lines.append(f"position({a},({x},{y}),{1 if early else max(1, min(t, 5))}).")
            elif kind == "leave":
                lines.append(f"leave({draw(st.integers(1, n))},{t}).")
            elif kind == "block":
                x, y = draw(st.sampled_from(free))
                lines.append(f"block(({x},{y}),{t}).")
            else:
                x, y = draw(st.sampled_from(free))
                lines.append(f"retarget({draw(st.integers(1, n))},({x},{y}),{t}).")
    return "\n".join(lines) + "\n"


options = st.fixed_dictionaries({
    "strategy": st.sampled_from(STRATEGIES),
    "on_goal": st.sampled_from(["stay", "vanish"]),
    "horizon": st.sampled_from(["absolute", "relative"]),
    "quality": st.sampled_from(["soc", "any"]),
    "slack": st.sampled_from([None, 0, 1, 4]),
})


def check_outcome(text: str, opts: Dict) -> str:
    """Run one instance; return 'solved', 'unsolved' or 'refused'."""
    try:
        res, code = solve_and_validate(text, **opts)  # validates every plan
    except InputError:
        return "refused"
    if res.status == "solved":
        assert code in (SOLVED, OPTIMAL)
        return "solved"
    assert res.status == "unsolved" and code == UNSAT, (res.status, code)
    inst = load_text(text)
    missing = [a for a in inst.agents if a not in res.plans]
    assert set(missing) <= set(res.unplaced) | set(res.unreachable), (missing, res.unplaced, res.unreachable)
    return "unsolved"


@SETTINGS
@given(text=instances(events=False, paths=False), opts=options)
def test_plain_instances(text: str, opts: Dict) -> None:
    check_outcome(text, opts)


@SETTINGS
@given(text=instances(), opts=options)
def test_instances_with_paths_and_events(text: str, opts: Dict) -> None:
    check_outcome(text, opts)


@SETTINGS
@given(text=instances(), strategy=st.sampled_from(STRATEGIES))
def test_repair_accepts_conflicting_paths(text: str, strategy: str) -> None:
    """With ``repair``, conflicting existing paths are resolved, never a crash."""
    check_outcome(text, {"strategy": strategy, "repair": True})


#: minimal failing examples found by the properties above (instance, options)
REPROS = {
    "plain-unsolvable-lists-unplaced": (
        "grid(2,1). makespan(1). agent(1). start(1,(0,0)). goal(1,(1,0)).\n"
        "agent(2). start(2,(1,0)). goal(2,(0,0)).\n", {}),
    "leave-before-goal-distance": (
        "grid(5,1). makespan(6). agent(1). start(1,(0,0)). goal(1,(4,0)). leave(1,2).\n", {}),
    "path-not-at-goal": (
        "grid(2,1). makespan(1). agent(1). start(1,(0,0)). goal(1,(1,0)). path(1,0,(0,0)).\n", {}),
    "block-at-0-after-plain": (
        "grid(3,3). makespan(6). agent(1). start(1,(0,1)). goal(1,(2,1)). block((1,1),0).\n", {}),
    "retarget-after-unreachable": (
        "grid(2,2). makespan(6). agent(1). start(1,(1,0)). goal(1,(0,1)).\n"
        "path(1,0,(1,0)). path(1,1,(1,0)). path(1,2,(1,0)). path(1,3,(1,0)). path(1,4,(1,0)).\n"
        "path(1,5,(0,0)). path(1,6,(0,1)). block((0,1),0). retarget(1,(0,0),2).\n", {}),
    "new-at-0-and-later-event": (
        "grid(4,2). agent(1..3). makespan(3).\n"
        "start(1,(2,1)). goal(1,(2,0)). path(1,0,(2,1)). path(1,1,(2,1)). path(1,2,(2,0)). path(1,3,(2,0)).\n"
        "start(2,(3,1)). goal(2,(3,1)). path(2,0,(3,1)).\n"
        "start(3,(0,0)). goal(3,(3,0)). leave(2,3).\n", {}),
    "repair-conflicting-paths": (
        "grid(3,2). makespan(4). agent(1). start(1,(0,0)). goal(1,(2,0)).\n"
        "agent(2). start(2,(1,1)). goal(2,(1,0)).\n"
        "path(1,0,(0,0)). path(1,1,(1,0)). path(1,2,(2,0)). path(2,0,(1,1)). path(2,1,(1,0)).\n",
        {"repair": True}),
    "vanish-and-leave": (
        "grid(3,1). makespan(4). agent(1). start(1,(0,0)). goal(1,(0,0)). leave(1,2).\n", {"on_goal": "vanish"}),
    "vanish-retarget-at-0": (
        "grid(4,1). makespan(4). agent(1). start(1,(1,0)). goal(1,(1,0)). retarget(1,(3,0),0).\n",
        {"on_goal": "vanish"}),
}


@pytest.mark.parametrize("name", sorted(REPROS))
def test_known_repros(name: str) -> None:
    text, opts = REPROS[name]
    check_outcome(text, opts)


class Tripping(Stopper):
    """A stop after the ``trip``-th question "should the run stop?": every phase
    (grounding, each solve call, each event) asks, so the draws reach them all."""

    def __init__(self, trip: int) -> None:
        super().__init__()
        self.trip = trip

    def requested(self) -> bool:
        self.trip -= 1
        return self.flag or self.trip < 0


@SETTINGS
@given(text=instances(), opts=options, trip=st.integers(0, 60))
def test_a_stop_at_any_moment_leaves_a_valid_partial_result(text: str, opts: Dict, trip: int) -> None:
    """issue 19, class 1: a stopped run's plans are kept as far as the events it
    never processed allow; the agents those events cut are named stopped/1."""
    try:
        inst = app.check(load_text(text), Options(**opts))
    except InputError:
        return
    try:
        res, code = app.run(inst, Options(**opts), Tripping(trip))
    except InputError:  # a delay or position that cannot happen where the plans are (exit 65)
        return
    problems = validate(load_text(text), res, on_goal=opts["on_goal"], horizon=opts["horizon"])
    assert problems == [], "\n".join(problems) + "\n" + text
    if code == 1:
        assert res.status == "interrupted"
    else:
        assert not res.stopped
        check_code(res, code)


# -- online batches (issue 19, classes 6 and 11) ------------------------------------------------------

BATCH_BASE = "grid(4,3). makespan(14). agent(1..2). start(1,(0,0)). goal(1,(3,2)). start(2,(3,0)). goal(2,(0,2)).\n"


@st.composite
def batches(draw) -> List[str]:
    """1-4 online batches of event facts, valid or not: new agents (fresh or
    existing names), leaves, blocks, retargets, delays, positions, at times
    that may be before the last event or after the makespan, on cells that
    may not be vertices, and now and then a rule or a syntax error."""
    out = []
    for _ in range(draw(st.integers(1, 4))):
        facts = []
        for _ in range(draw(st.integers(1, 3))):
            kind = draw(st.sampled_from(["join", "leave", "block", "retarget", "delay", "position", "junk"]))
            a, t = draw(st.integers(1, 6)), draw(st.integers(0, 16))
            x, y = draw(st.integers(0, 4)), draw(st.integers(0, 3))
            gx, gy = draw(st.integers(0, 3)), draw(st.integers(0, 2))
            facts.append({
                "join": f"agent({a}). start({a},({x},{y})). goal({a},({gx},{gy})). join({a},{t}).",
                "leave": f"leave({a},{t}).", "block": f"block(({x},{y}),{t}).",
                "retarget": f"retarget({a},({gx},{gy}),{t}).", "delay": f"delay({a},{t},{draw(st.integers(1, 2))}).",
                "position": f"position({a},({x},{y}),{t}).",
                "junk": draw(st.sampled_from(["p :- q.", "#const k=1.", "agent(9", "join(3,a)."])),
            }[kind])
        out.append(" ".join(facts))
    return out


@SETTINGS
@given(lines=batches())
def test_online_batches_are_refused_cleanly_or_applied_validly(lines: List[str]) -> None:
    """Every answer is either an error with the state unchanged, or an update;
    the final result, against the instance plus the accepted batches, is valid."""
    import io
    from dmapf.online import ONLINE_MARKER, online_session
    stdin = [f"{line}\n{ONLINE_MARKER}\n" for line in lines]
    out = io.StringIO()
    with tempfile.TemporaryDirectory() as tmp:
        result = os.path.join(tmp, "r.lp")
        code = online_session(load_text(BATCH_BASE), Options(online=True, out=result), Stopper(), None,
                              "".join(stdin).splitlines(keepends=True), out)
        assert code in (10, 20), code
        answers = out.getvalue().split(ONLINE_MARKER + "\n")[1:-1]
        assert len(answers) == len(lines)
        accepted = "".join(line + "\n" for line, answer in zip(lines, answers) if "error(" not in answer)
        for answer in answers:
            if "error(" in answer:
                assert "state(unchanged)." in answer or "state(changed)." in answer, answer
        from dmapf.result import read
        res = read(result)
        problems = validate(load_text(BATCH_BASE + accepted), res)
        assert problems == [], "\n".join(problems) + "\n" + "\n".join(lines)
