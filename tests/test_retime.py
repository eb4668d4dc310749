"""The retime tier (``--strategy retime``): delay before reroute.

Every plan goes through :func:`dmapf.validate.validate` (via
:func:`conftest.solve_and_validate`), which checks vertex and swap
conflicts, presence, goals and the frozen prefixes of existing paths.
The first tests run the whole method; the last ones run
``encodings/retime.lp`` alone on hand-written facts, to pin down the
difference-logic rules that random instances rarely reach (swaps between
two retimed agents, swaps with fixed plans).
"""
from __future__ import annotations

import random
import subprocess
from typing import Dict, List, Optional, Tuple

import clingo
import pytest
from clingo.symbol import Function, Number, Symbol

from conftest import BIN, ROOT, grid_text, solve_and_validate
from dmapf.instance import InputError, xy
from dmapf.grounding import load_dl_theory
from dmapf.report import EventLog
from dmapf.result import Result
from dmapf.retime import Timing
from dmapf.state import route as plan_route

FIGURE1 = ROOT / "instances" / "figure1.lp"
class Tier:
    """What the retime tier did in a run, read from the run's event log."""

    def __init__(self, log: EventLog) -> None:
        self.steps = log.of_kind("retime")
        self.event_times = [s.time for s in log.of_kind("event")]

    @property
    def resolved(self) -> bool:
        return any(s.sat is True for s in self.steps)

    @property
    def fell_back(self) -> bool:
        return any(s.sat is False for s in self.steps)

    def hit(self, new: List[int], retimed: List[int]) -> bool:
        """Some tentative plans of ``new`` hit exactly ``retimed``."""
        return any(s.sat is None and [a.number for a in s.conflict] == new
                   and [a.number for a in s.subset] == retimed for s in self.steps)


def V(x: int, y: int) -> Symbol:
    return xy(x, y)


def route(plan: Dict[int, Symbol], since: int = 0) -> List[Symbol]:
    return plan_route(plan, since)


def retime(text: str, capsys, **opts) -> Tuple[Result, Tier]:
    """Solve with ``--strategy retime``; the result (validated) and what the tier did."""
    log = EventLog()
    res, _code = solve_and_validate(text, strategy="retime", log=log, **opts)
    return res, Tier(log)


# -- the tier resolves the event by delaying -------------------------------------------

def test_figure1_delays_agent_1(capsys) -> None:
    text = FIGURE1.read_text()
    res, trace = retime(text, capsys, expect="solved")
    assert trace.resolved and not trace.fell_back
    assert res.metrics["delayed"] == 1 and res.metrics["rerouted"] == 0
    assert res.metrics["delay_total"] == 1 and res.metrics["retimed"] == 1
    assert res.changed == {Number(1)}
    plan1 = res.plans[Number(1)]
    assert route(plan1) == [V(2, 1), V(2, 0)]  # the route is kept, only later
    assert plan1 == {0: V(2, 1), 1: V(2, 1), 2: V(2, 1), 3: V(2, 0)}
    assert res.plans[Number(3)] == {0: V(0, 0), 1: V(1, 0), 2: V(2, 0), 3: V(3, 0)}
    # the conflict strategy replans agent 1 instead (the same plan here)
    conflict, _code = solve_and_validate(text, strategy="conflict", expect="solved")
    assert conflict.metrics["expansions"] == 1 and "retimed" not in conflict.metrics


@pytest.mark.parametrize("quality", ["soc", "any"])
def test_figure1_delay_is_minimal_with_any_quality(capsys, quality: str) -> None:
    # with a longer horizon the first clingo-dl assignment may delay more;
    # the tier still prefers the least delay
    text = FIGURE1.read_text().replace("makespan(3).", "makespan(9).")
    res, trace = retime(text, capsys, quality=quality, slack=0, expect="solved")
    if trace.resolved:
        assert res.metrics["rerouted"] == 0
        assert res.metrics["delay_total"] <= 1


def test_figure1_vanish(capsys) -> None:
    """Under --on-goal vanish agent 1 leaves the map on arrival at (2,0): it may
    arrive one step earlier (t=1) and be gone before agent 3 passes."""
    res, trace = retime(FIGURE1.read_text(), capsys, on_goal="vanish", expect="solved")
    assert trace.resolved
    assert res.metrics["delayed"] == 1 and res.metrics["rerouted"] == 0
    plan1 = res.plans[Number(1)]
    assert route(plan1) == [V(2, 1), V(2, 0)] and plan1[max(plan1)] == V(2, 0)
    assert max(plan1) != 2  # not on (2,0) when agent 3 is


def test_cli_figure1_trace() -> None:
    proc = subprocess.run([str(BIN / "dmapf"), str(FIGURE1), "--strategy", "retime", "--trace"],
                          capture_output=True, text=True, cwd=ROOT, timeout=60)
    assert proc.returncode in (10, 30), proc.stderr
    # --trace prints the event log: the tier's resolution is in it
    assert "the retime tier resolved the event" in proc.stderr and "info:" not in proc.stderr
    assert "agent 1 (changed)  0-2:(2,1) 3:(2,0)" in proc.stdout  # the table: waits as one entry


# A cross: row y=2 and column x=3 of a 7x7 grid.  Agent 1 walks down the
# column from (3,6) to (3,0) (planned at t=0, at (3,2) at t=4).  Agent 2
# joins at t=3 at (2,2) and must walk the row to (6,2) by M=7 without a
# pause, through (3,2) at t=4: agent 1 must wait one step at (3,3).
CROSS_CELLS = {(x, 2) for x in range(7)} | {(3, y) for y in range(7)}
CROSS = grid_text(7, 7, {1: ((3, 6), (3, 0)), 2: ((2, 2), (6, 2))}, 7,
                  obstacles=[(x, y) for y in range(7) for x in range(7) if (x, y) not in CROSS_CELLS],
                  extra="join(2,3).")


def test_join_after_time_zero_is_retimed(capsys) -> None:
    res, trace = retime(CROSS, capsys, expect="solved")
    assert 3 in trace.event_times and trace.resolved and not trace.fell_back
    assert res.metrics["delayed"] == 1 and res.metrics["rerouted"] == 0
    plan1 = res.plans[Number(1)]
    # the executed prefix (t <= 3) is frozen; then one wait at (3,3)
    assert [plan1[t] for t in range(4)] == [V(3, 6), V(3, 5), V(3, 4), V(3, 3)]
    assert plan1[4] == V(3, 3) and plan1[5] == V(3, 2) and plan1[7] == V(3, 0)
    assert route(plan1, 3) == [V(3, y) for y in (3, 2, 1, 0)]
    assert res.plans[Number(2)] == {3: V(2, 2), 4: V(3, 2), 5: V(4, 2), 6: V(5, 2), 7: V(6, 2)}


# The cross again, with given paths (column x=3 down to (3,1)) and a fixed
# agent 3 walking the row one step behind the joining agent 2: agent 1 can
# enter (3,2) neither at t=4 (agent 2) nor at t=5 (agent 3), so it waits two
# steps at (3,3).
CROSS_PATHS = grid_text(7, 7, {1: ((3, 6), (3, 1)), 2: ((2, 2), (6, 2)), 3: ((0, 2), (5, 2))}, 7,
                        obstacles=[(x, y) for y in range(7) for x in range(7) if (x, y) not in CROSS_CELLS],
                        paths={1: {t: f"(3,{max(1, 6 - t)})" for t in range(8)},
                               3: {0: "(0,2)", 1: "(0,2)", 2: "(0,2)", 3: "(1,2)", 4: "(2,2)", 5: "(3,2)",
                                   6: "(4,2)", 7: "(5,2)"}},
                        extra="join(2,3).")


def test_retimed_agent_avoids_a_fixed_plan(capsys) -> None:
    res, trace = retime(CROSS_PATHS, capsys, expect="solved")
    assert trace.hit([2], [1]) and trace.resolved
    assert res.changed == {Number(1)}  # agent 3 keeps its path
    assert res.metrics["delayed"] == 1 and res.metrics["rerouted"] == 0 and res.metrics["delay_total"] == 2
    plan1 = res.plans[Number(1)]
    assert [plan1[t] for t in range(8)] == [V(3, 6), V(3, 5), V(3, 4), V(3, 3), V(3, 3), V(3, 3),
                                            V(3, 2), V(3, 1)]


# -- the tier cannot help: the conflict resolution reroutes ---------------------------------

# A corridor y=0 with a pocket (2,1).  Agent 1 is parked on (2,0), its goal,
# for good: no timing of it lets agent 2 pass from (0,0) to (4,0); it must
# step into the pocket and back (a new route).
POCKET = grid_text(5, 2, {1: ((2, 0), (2, 0)), 2: ((0, 0), (4, 0))}, 8,
                   obstacles=[(0, 1), (1, 1), (3, 1), (4, 1)], paths={1: {0: "(2,0)"}})


def test_parked_agent_falls_back_to_rerouting(capsys) -> None:
    res, trace = retime(POCKET, capsys, expect="solved")
    assert trace.hit([2], [1])
    assert trace.fell_back and not trace.resolved
    assert res.metrics["rerouted"] >= 1 and res.metrics["delayed"] == 0
    assert V(2, 1) in res.plans[Number(1)].values()  # agent 1 steps aside


def test_parked_agent_falls_back_after_time_zero(capsys) -> None:
    text = grid_text(5, 2, {1: ((2, 0), (2, 0)), 2: ((0, 0), (4, 0))}, 10,
                     obstacles=[(0, 1), (1, 1), (3, 1), (4, 1)], extra="join(2,2).")
    res, trace = retime(text, capsys, expect="solved")
    assert trace.fell_back and res.metrics["rerouted"] >= 1
    assert all(res.plans[Number(1)][t] == V(2, 0) for t in range(3))


# -- random event streams: every result valid --------------------------------------------------

def joins(seed: int) -> Tuple[str, str, str]:
    """A small plain team plus 1-3 agents joining at t=1..3, tight makespan."""
    rng = random.Random(seed)
    w, h = rng.randint(4, 6), rng.randint(3, 6)
    cells = [(x, y) for y in range(h) for x in range(w)]
    obstacles = [c for c in cells if rng.random() < 0.12]
    free = [c for c in cells if c not in obstacles]
    n, k = rng.randint(3, min(7, len(free) - 3)), rng.randint(1, 3)
    starts, goals = rng.sample(free, n + k), rng.sample(free, n + k)
    tasks = {i + 1: (starts[i], goals[i]) for i in range(n + k)}
    events = " ".join(f"join({n + i + 1},{rng.randint(1, 3)})." for i in range(k))
    text = grid_text(w, h, tasks, max(w, h) + rng.randint(1, 4), obstacles, extra=events)
    return text, rng.choice(["stay", "stay", "vanish"]), rng.choice(["absolute", "relative"])


@pytest.mark.parametrize("seed", [1, 2, 3, 4, 5, 13, 38, 395])
def test_random_joins(capsys, seed: int) -> None:
    text, on_goal, horizon = joins(seed)
    try:
        res, trace = retime(text, capsys, on_goal=on_goal, horizon=horizon)
    except InputError:
        return
    for step in trace.steps:
        if step.sat:  # resolved: the delay is recorded
            assert step.k is not None and step.k >= 0


def test_the_tier_resolves_some_random_joins(capsys) -> None:
    """Over many random join streams the tier resolves some events by waiting
    alone (which ones depends on the first plans the solver finds)."""
    resolved = 0
    for seed in range(400):
        text, on_goal, horizon = joins(seed)
        try:
            _res, trace = retime(text, capsys, on_goal=on_goal, horizon=horizon)
        except InputError:
            continue
        resolved += trace.resolved
        if resolved >= 2:
            break
    assert resolved >= 2


# -- encodings/retime.lp alone ------------------------------------------------------------------

def dl_solve(facts: str, e: int = 1) -> Optional[Dict[str, int]]:
    """Ground ``retime(e)`` over ``facts`` and solve: the DL assignment or ``None``."""
    ctl = clingo.Control(["--warn=none"])
    theory = load_dl_theory(ctl)
    ctl.add("facts", [], facts)
    ctl.ground([("facts", []), ("retime", [Number(e)])])
    theory.prepare(ctl)
    ctl.assign_external(Function("retiming", [Number(e)]), True)
    ctl.configuration.solve.opt_mode = "opt"
    found: Dict[str, int] = {}

    def on_model(model: clingo.Model) -> None:
        theory.on_model(model)
        found.clear()
        found.update({str(k): v for k, v in theory.assignment(model.thread_id)})

    res = ctl.solve(on_model=on_model)
    return found if res.satisfiable else None


def agent_facts(a: int, route_: List[str], end: int, t0: int = 0) -> str:
    lines = [f"route_end(1,{a},{len(route_) - 1},{end})."]
    lines += [f"visit(1,{a},{i},{v}). was(1,{a},{i},{t0 + i})." for i, v in enumerate(route_)]
    return " ".join(lines)


def test_encoding_two_retimed_agents_never_swap() -> None:
    # agent 1 goes a -> b, agent 2 goes b -> a, both stay: only a swap would do
    facts = "event_time(1,0). " + agent_facts(1, ["a", "b"], 4) + " " + agent_facts(2, ["b", "a"], 4)
    assert dl_solve(facts) is None
    # two agents following each other (a -> b -> c and b -> c -> d) are fine
    facts = "event_time(1,0). " + agent_facts(1, ["a", "b", "c"], 6) + " " + agent_facts(2, ["b", "c", "d"], 6)
    dl = dl_solve(facts)
    assert dl is not None
    # agent 2 leaves b before agent 1 enters it, leaves c before agent 1 enters c
    assert dl["arr(1,2,1)"] <= dl["arr(1,1,1)"] and dl["arr(1,2,2)"] <= dl["arr(1,1,2)"]


def test_encoding_retimed_agents_pass_in_turn() -> None:
    # agents 1 (a -> m -> b) and 2 (c -> m -> d) share m: one passes first
    facts = ("event_time(1,0). " + agent_facts(1, ["a", "m", "b"], 5) + " " +
             agent_facts(2, ["c", "m", "d"], 5))
    dl = dl_solve(facts)
    assert dl is not None
    one = (dl["arr(1,1,1)"], dl["arr(1,1,2)"] - 1)
    two = (dl["arr(1,2,1)"], dl["arr(1,2,2)"] - 1)
    assert one[1] < two[0] or two[1] < one[0], (one, two)
    assert max(dl["arr(1,1,2)"], dl["arr(1,2,2)"]) == 3  # one of them waits one step


def test_encoding_no_swap_with_a_fixed_plan() -> None:
    # the fixed plan is on b at 0 and on a from 1 on: agent 1 (a -> b) could
    # only leave a at step 1, which is a swap
    facts = "event_time(1,0). " + agent_facts(1, ["a", "b"], 4) + \
        " stay(1,b,0,0). stay(1,a,1,4). fixed_move(1,b,a,1)."
    assert dl_solve(facts) is None
    assert dl_solve(facts.replace("fixed_move(1,b,a,1).", "")) is not None  # the rule is what forbids it


def test_encoding_no_swap_with_a_new_agent() -> None:
    # a new agent's slot 7 moves b -> a at step 1 (at/3 at 0 and 1) and stays on a
    facts = "event_time(1,0). " + agent_facts(1, ["a", "b"], 4) + \
        " new_slot(1,7). at(7,b,0). at(7,a,1..4)."
    assert dl_solve(facts) is None
    assert dl_solve(facts.replace("at(7,b,0). ", "")) is not None  # on a from 1 on, not from b


def test_encoding_avoids_fixed_stays_and_keeps_the_prefix() -> None:
    # agent 1 walks a -> b -> c from t0=2; a fixed plan holds b during 3..5
    facts = "event_time(1,2). " + agent_facts(1, ["a", "b", "c"], 9, t0=2) + " stay(1,b,3,5)."
    dl = dl_solve(facts)
    assert dl is not None
    assert dl["arr(1,1,0)"] == 2 and dl["arr(1,1,1)"] == 6 and dl["arr(1,1,2)"] == 7
    # the last vertex is held to the end: arr(L+1) = end + 1
    assert dl["arr(1,1,3)"] == 10
    timing = Timing(Number(1), {2: "a", 3: "b", 4: "c", 5: "c", 6: "c", 7: "c", 8: "c", 9: "c"}, 2, 9)
    cells = timing.cells([dl[f"arr(1,1,{i})"] for i in range(4)])
    assert cells == {2: "a", 3: "a", 4: "a", 5: "a", 6: "b", 7: "c", 8: "c", 9: "c"}


def test_encoding_switched_off_after_the_event() -> None:
    """Released, ``retiming(e)`` switches every rule of the part off."""
    facts = "event_time(1,0). " + agent_facts(1, ["a", "b"], 4) + " " + agent_facts(2, ["b", "a"], 4)
    ctl = clingo.Control(["--warn=none"])
    theory = load_dl_theory(ctl)
    ctl.add("facts", [], facts)
    ctl.ground([("facts", []), ("retime", [Number(1)])])
    theory.prepare(ctl)
    ctl.assign_external(Function("retiming", [Number(1)]), True)
    assert ctl.solve().unsatisfiable
    ctl.release_external(Function("retiming", [Number(1)]))
    assert ctl.solve().satisfiable
