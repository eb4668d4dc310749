"""Events: join, leave, block, retarget, vanish, and random event streams.

Each result goes through :func:`dmapf.validate.validate`, which checks among
other things the frozen prefixes of existing paths, that blocked vertices
are not used after their block time, and presence intervals.
"""
from __future__ import annotations

import random
import subprocess
from typing import List, Tuple

import pytest
from clingo.symbol import Number, Symbol

from conftest import (BIN, ROOT, OPTIMAL, SOLVED, UNSAT, STRATEGIES, grid_text, load_text, path_facts,
                      solve_and_validate)
from dmapf import app, session
from dmapf.instance import InputError
from dmapf.result import read
from dmapf.validate import validate


def V(x: int, y: int) -> Symbol:
    from dmapf.instance import xy
    return xy(x, y)


def route(res, a: int) -> List[Symbol]:
    plan = res.plans[Number(a)]
    return [plan[t] for t in sorted(plan)]


def event_times(text: str, plain: bool) -> List[int]:
    """The event times of an instance (0 for the initial plain MAPF, if any)."""
    inst = load_text(text)
    times = {t for t in inst.joins.values()} | set(inst.leaves.values())
    times |= {t for _v, t in inst.blocks} | {t for _a, _v, t in inst.retargets}
    if plain or inst.paths or any(a not in inst.joins for a in inst.agents):
        times.add(0)  # the initial plans (or the check of the existing paths)
    return sorted(times)


def check_event_results(res, text: str, plain: bool = True) -> None:
    """One event_result per event time, in order, with consistent values."""
    times = [e[0] for e in res.events]
    assert times == event_times(text, plain), res.events
    for t, status, changed, ms in res.events:
        assert status in ("solved", "unsolved") and changed >= 0 and ms >= 0
    if res.status == "solved":
        assert all(status == "solved" for _t, status, _c, _ms in res.events)
    facts = [line for line in res.text().splitlines() if line.startswith("event_result(")]
    assert len(facts) == len(times)


# -- join ---------------------------------------------------------------------------

#: agent 3 joins at t=2 on a cell no plan can reach by then (agent 1 needs 3
#: steps, agent 2 six), so the test holds whichever first plans the solver finds
JOIN3 = grid_text(4, 4, {1: ((0, 0), (3, 3)), 2: ((3, 0), (0, 3)), 3: ((0, 3), (3, 0))}, 10,
                  extra="join(3,2).")


def test_join_after_time_zero() -> None:
    res, code = solve_and_validate(JOIN3, expect="solved")
    plan3 = res.plans[Number(3)]
    assert min(plan3) == 2 and plan3[2] == V(0, 3) and plan3[10] == V(3, 0)
    # agents 1 and 2 were planned at t=0; their executed prefix through t=2 stays
    check_event_results(res, JOIN3)


def test_join_after_time_zero_relative_horizon() -> None:
    # relative: agent 3 has until 3 + 4 = 7, agents 1 and 2 until 4
    text = grid_text(4, 4, {1: ((0, 0), (3, 0)), 2: ((0, 3), (3, 3)), 3: ((1, 1), (2, 2))}, 4,
                     extra="join(3,3).")
    res, _code = solve_and_validate(text, horizon="relative", expect="solved")
    assert max(res.plans[Number(3)]) == 7 and max(res.plans[Number(1)]) == 4
    assert res.plans[Number(3)][7] == V(2, 2)


def test_join_with_existing_paths_keeps_the_prefix() -> None:
    # agents 1 and 2 follow given paths; agent 3 joins at t=2 on agent 1's route
    text = grid_text(4, 2, {1: ((0, 0), (3, 0)), 2: ((3, 1), (3, 1)), 3: ((2, 1), (1, 0))}, 6, paths={
        1: {0: "(0,0)", 1: "(1,0)", 2: "(2,0)", 3: "(3,0)"}, 2: {0: "(3,1)"}}, extra="join(3,2).")
    res, _code = solve_and_validate(text, expect="solved")
    assert route(res, 1)[:3] == [V(0, 0), V(1, 0), V(2, 0)]
    check_event_results(res, text, plain=False)


def test_several_joins_at_different_times() -> None:
    tasks = {1: ((0, 0), (4, 4)), 2: ((4, 0), (0, 4)), 3: ((0, 4), (4, 0)), 4: ((4, 4), (0, 0)),
             5: ((2, 0), (2, 4))}
    text = grid_text(5, 5, tasks, 14, extra="join(3,1). join(4,2). join(5,4).")
    res, _code = solve_and_validate(text, expect="solved")
    for a, t in ((3, 1), (4, 2), (5, 4)):
        assert min(res.plans[Number(a)]) == t
    check_event_results(res, text)


def test_join_on_an_occupied_start_is_unplaced() -> None:
    # agent 1 waits on its goal (1,0) for good; agent 2 wants to appear there at t=2
    text = grid_text(3, 1, {1: ((0, 0), (1, 0)), 2: ((1, 0), (2, 0))}, 5, extra="join(2,2).")
    res, code = solve_and_validate(text, expect="unsolved")
    assert code == UNSAT and res.unplaced == [Number(2)]
    assert res.plans[Number(1)][5] == V(1, 0)
    check_event_results(res, text)


# -- leave ----------------------------------------------------------------------------

# A corridor: agent 1 parks in the middle, agent 2 at the far end.  Agent 3
# joins at t=4 at the near end and must pass the middle cell to reach (3,0).
# A leave is an event (not known before its time), so only a leave of agent 1
# by t=4 lets agent 3 through.
CORRIDOR = grid_text(5, 1, {1: ((2, 0), (2, 0)), 2: ((4, 0), (4, 0)), 3: ((0, 0), (3, 0))}, 9,
                     extra="join(3,4).")


def test_corridor_without_leave_leaves_the_joiner_unplaced() -> None:
    res, code = solve_and_validate(CORRIDOR, expect="unsolved")
    assert code == UNSAT and res.unplaced == [Number(3)]
    assert res.plans[Number(1)] == {t: V(2, 0) for t in range(10)}


@pytest.mark.parametrize("strategy", STRATEGIES)
def test_leave_frees_the_corridor(strategy: str) -> None:
    text = CORRIDOR + "leave(1,3).\n"
    res, _code = solve_and_validate(text, strategy=strategy, expect="solved")
    assert res.plans[Number(1)] == {t: V(2, 0) for t in range(4)}  # present through t=3
    plan3 = res.plans[Number(3)]
    assert min(plan3) == 4 and plan3[9] == V(3, 0)
    check_event_results(res, text)


def test_leave_of_an_existing_agent_lets_a_new_one_through() -> None:
    # the same with agent 1 following a given path
    text = CORRIDOR.replace("join(3,4).", "join(3,4). leave(1,3).") + path_facts({1: {0: "(2,0)"}}) + "\n"
    res, _code = solve_and_validate(text, expect="solved")
    assert res.plans[Number(1)] == {t: V(2, 0) for t in range(4)}
    assert res.plans[Number(3)][9] == V(3, 0)
    check_event_results(res, text, plain=False)


#: two agents that must swap in a corridor: no plan at all
SWAP = grid_text(3, 1, {1: ((0, 0), (2, 0)), 2: ((2, 0), (0, 0))}, 6)


def test_unsolvable_plain_mapf() -> None:
    res, code = solve_and_validate(SWAP, expect="unsolved")
    assert code == UNSAT


def test_unsolvable_plain_mapf_names_the_agents() -> None:
    """An unsolvable plain MAPF lists its agents as unplaced and reports event 0."""
    res, _code = solve_and_validate(SWAP, expect="unsolved")
    assert sorted(res.unplaced) == [Number(1), Number(2)], res.unplaced
    assert [e[:2] for e in res.events] == [(0, "unsolved")], res.events


# -- block -----------------------------------------------------------------------------

def test_block_on_a_cell_of_a_path() -> None:
    # agent 1's path crosses (1,0) at t=1; (1,0) is unusable from t=1
    text = grid_text(3, 3, {1: ((0, 0), (2, 0))}, 6, paths={1: {0: "(0,0)", 1: "(1,0)", 2: "(2,0)"}},
                     extra="block((1,0),0).")
    res, _code = solve_and_validate(text, expect="solved")
    assert V(1, 0) not in route(res, 1)
    assert res.changed == {Number(1)}


def test_block_later_on_a_planned_route() -> None:
    text = grid_text(4, 3, {1: ((0, 0), (3, 0)), 2: ((0, 2), (3, 2))}, 8, extra="block((2,0),1).")
    res, _code = solve_and_validate(text, expect="solved")
    plan1 = res.plans[Number(1)]
    assert all(plan1[t] != V(2, 0) for t in plan1 if t > 1)
    check_event_results(res, text)


def test_block_under_a_standing_agent() -> None:
    # agent 1 stands on (1,1) at t=2 when it is blocked: it must step off at t=3
    text = grid_text(3, 3, {1: ((0, 1), (2, 1))}, 6, paths={1: {0: "(0,1)", 1: "(1,1)", 2: "(1,1)",
                                                               3: "(2,1)"}},
                     extra="block((1,1),2).")
    res, _code = solve_and_validate(text, expect="solved")
    plan1 = res.plans[Number(1)]
    assert plan1[2] == V(1, 1) and plan1[3] != V(1, 1)


def test_block_on_a_goal_makes_the_agent_unreachable() -> None:
    text = grid_text(4, 3, {1: ((0, 0), (3, 0)), 2: ((0, 2), (3, 2))}, 8, extra="block((3,0),2).")
    res, code = solve_and_validate(text, expect="unsolved")
    assert code == UNSAT
    assert res.unreachable == [Number(1)]
    assert res.plans[Number(2)][8] == V(3, 2)  # the other agent keeps a complete plan
    assert max(res.plans[Number(1)]) <= 2
    check_event_results(res, text)


@pytest.mark.parametrize("text", [
    grid_text(4, 3, {1: ((0, 0), (3, 0)), 2: ((0, 2), (3, 2))}, 8, extra="block((3,0),2)."),
    grid_text(3, 1, {1: ((0, 0), (1, 0)), 2: ((1, 0), (2, 0))}, 5, extra="join(2,2)."),
], ids=["goal-blocked", "start-occupied"])
def test_event_status_of_a_failed_event(text: str) -> None:
    """The event at which an agent becomes unreachable or cannot join is not 'solved'."""
    res, _code = solve_and_validate(text, expect="unsolved")
    assert dict((t, s) for t, s, _c, _ms in res.events)[2] == "unsolved", res.events


# -- retarget ----------------------------------------------------------------------------

def test_retarget() -> None:
    text = grid_text(4, 3, {1: ((0, 0), (3, 0)), 2: ((0, 2), (3, 2))}, 8, extra="retarget(1,(0,1),2).")
    res, _code = solve_and_validate(text, expect="solved")
    plan1 = res.plans[Number(1)]
    assert plan1[8] == V(0, 1)
    assert res.changed == set() or res.changed == {Number(1)}
    check_event_results(res, text)


def test_retarget_of_an_existing_path() -> None:
    text = grid_text(4, 2, {1: ((0, 0), (3, 0))}, 7, paths={1: {t: f"({t},0)" for t in range(4)}},
                     extra="retarget(1,(0,1),3).")
    res, _code = solve_and_validate(text, expect="solved")
    plan1 = res.plans[Number(1)]
    assert [plan1[t] for t in range(4)] == [V(t, 0) for t in range(4)]  # prefix through t=3
    assert plan1[7] == V(0, 1) and res.changed == {Number(1)}


# -- vanish --------------------------------------------------------------------------------

def test_vanish_with_repeated_start_goal_pairs() -> None:
    # three agents with the same task join at t=0, 2 and 5 and leave the map at (3,0)
    text = grid_text(4, 3, {1: ((0, 0), (3, 0)), 2: ((0, 0), (3, 0)), 3: ((0, 0), (3, 0))}, 12,
                     extra="join(2,2). join(3,5).")
    res, _code = solve_and_validate(text, on_goal="vanish", expect="solved")
    for a, t in ((1, 0), (2, 2), (3, 5)):
        plan = res.plans[Number(a)]
        assert min(plan) == t and plan[max(plan)] == V(3, 0)
        assert max(plan) < 12  # gone on arrival, long before the makespan
    check_event_results(res, text)


def test_vanish_repeated_pairs_are_refused_under_stay() -> None:
    text = grid_text(4, 3, {1: ((0, 0), (3, 0)), 2: ((0, 0), (3, 0))}, 12, extra="join(2,2).")
    with pytest.raises(InputError):
        solve_and_validate(text)


# -- random event streams ---------------------------------------------------------------------

def random_stream(seed: int) -> Tuple[str, str]:
    """A small plain instance plus random joins, leaves, blocks and retargets."""
    rng = random.Random(seed)
    w, h = rng.randint(3, 5), rng.randint(3, 5)
    cells = [(x, y) for y in range(h) for x in range(w)]
    n = rng.randint(2, 4)
    starts = rng.sample(cells, n)
    goals = rng.sample(cells, n)
    makespan = w + h + rng.randint(2, 5)
    events = []
    tasks = {i + 1: (starts[i], goals[i]) for i in range(n)}
    for i in range(rng.randint(0, 2)):  # joining agents
        a = n + i + 1
        tasks[a] = (rng.choice(cells), rng.choice(cells))
        events.append(f"join({a},{rng.randint(1, 4)}).")
    for _ in range(rng.randint(1, 3)):
        kind = rng.choice(["leave", "block", "retarget"])
        t = rng.randint(1, 5)
        if kind == "leave":
            a = rng.randint(1, n)
            if all(not e.startswith(f"leave({a},") for e in events):
                events.append(f"leave({a},{t}).")
        elif kind == "block":
            x, y = rng.choice(cells)
            events.append(f"block(({x},{y}),{t}).")
        else:
            x, y = rng.choice(cells)
            events.append(f"retarget({rng.randint(1, n)},({x},{y}),{t}).")
    on_goal = rng.choice(["stay", "vanish"])
    return grid_text(w, h, tasks, makespan, extra=" ".join(events)), on_goal


@pytest.mark.parametrize("seed", range(10))
def test_random_event_stream(seed: int) -> None:
    text, on_goal = random_stream(seed)
    try:
        res, code = solve_and_validate(text, on_goal=on_goal)
    except InputError:
        return  # refused cleanly (e.g. two agents that must end on one goal)
    if res.status == "unsolved":
        assert code == UNSAT
        # the clean failure names who is missing
        inst = load_text(text)
        missing = [a for a in inst.agents if a not in res.plans]
        assert set(missing) <= set(res.unplaced) | set(res.unreachable), (missing, res.unplaced)
    assert [e[0] for e in res.events] == event_times(text, plain=True)


def test_random_streams_mostly_solve() -> None:
    solved = 0
    for seed in range(10):
        text, on_goal = random_stream(seed)
        try:
            res, _code = solve_and_validate(text, on_goal=on_goal)
        except InputError:
            continue
        solved += res.status == "solved"
    assert solved >= 3


# -- event results ----------------------------------------------------------------------------

def test_one_event_result_per_event_time() -> None:
    text = grid_text(5, 3, {1: ((0, 0), (4, 0)), 2: ((0, 2), (4, 2)), 3: ((2, 1), (0, 1))}, 12,
                     extra="join(3,2). block((2,2),4). retarget(1,(4,1),4). leave(2,9).")
    res, _code = solve_and_validate(text, expect="solved")
    assert [e[0] for e in res.events] == [0, 2, 4, 9]
    check_event_results(res, text)


@pytest.mark.parametrize("event", ["leave(2,0).", "block((2,2),0).", "retarget(1,(4,1),0)."])
def test_events_at_time_zero_report_once(event: str) -> None:
    """An event at t=0 and the initial plain MAPF share one event_result(0,...)."""
    text = grid_text(5, 3, {1: ((0, 0), (4, 0)), 2: ((0, 2), (4, 2))}, 8, extra=event)
    res, _code = solve_and_validate(text, expect="solved")
    assert [e[0] for e in res.events] == [0], res.events


# -- online mode ---------------------------------------------------------------------------------

def test_online_mode(tmp_path) -> None:
    inst = tmp_path / "inst.lp"
    inst.write_text(JOIN3)
    out = tmp_path / "res.lp"
    proc = subprocess.run([str(BIN / "dmapf"), str(inst), "--online", "--out", str(out)],
                          cwd=ROOT, capture_output=True, text=True, stdin=subprocess.DEVNULL)
    assert proc.returncode in (SOLVED, OPTIMAL), proc.stderr
    res = read(str(out))
    assert validate(load_text(JOIN3), res) == []


# -- rebuilding the Control -------------------------------------------------------------------

@pytest.mark.parametrize("seed", range(6))
def test_rebuilding_before_every_batch_and_event_changes_no_plan(seed: int, monkeypatch: pytest.MonkeyPatch) -> None:
    """A rebuild (a fresh Control from the frozen plans) loses nothing: with the
    thresholds below zero it happens before every batch of the initial team
    and before every event, every result stays valid, and the status is the
    default run's (plans may differ where costs tie: a fresh solver searches
    afresh)."""
    text, on_goal = random_stream(seed)
    try:
        plain, _ = solve_and_validate(text, on_goal=on_goal, batch=1)
    except InputError:
        return
    monkeypatch.setattr(session, "REBUILD_DEAD_WEIGHT", -1)
    monkeypatch.setattr(session, "REBUILD_DEAD", -10 ** 6)
    rebuilt, _ = solve_and_validate(text, on_goal=on_goal, batch=1)
    assert rebuilt.metrics["rebuilds"] >= len(rebuilt.events) - 1 + (len(load_text(text).agents) > 1)
    assert rebuilt.status == plain.status


def test_a_rebuild_grounds_its_plan_versions_in_one_call(monkeypatch: pytest.MonkeyPatch) -> None:
    """``Parts.restore``: the plan versions of a rebuilt Control come in one
    ground call (one call each cost about twice as much), and the plans stay valid."""
    from dmapf import grounding
    sizes: List[int] = []
    ground = grounding.Grounder.ground

    def counting(self, facts, parts, check=True):  # type: ignore[no-untyped-def]
        sizes.append(sum(1 for name, _ in parts if name == "hold"))
        return ground(self, facts, parts, check)
    monkeypatch.setattr(grounding.Grounder, "ground", counting)
    monkeypatch.setattr(session, "REBUILD_DEAD_WEIGHT", -1)
    monkeypatch.setattr(session, "REBUILD_DEAD", -10 ** 6)
    res, _ = solve_and_validate(grid_text(5, 5, {1: ((0, 0), (4, 0)), 2: ((0, 2), (4, 2)), 3: ((0, 4), (4, 4))}, 12),
                                batch=1, control_process="no")
    assert res.metrics["rebuilds"] >= 2
    assert max(sizes) >= 2  # a rebuild's versions, together


def test_expansion_on_a_graph_with_integer_vertices() -> None:
    """Step 3c reads collision places from the model; on a graph instance they
    are integers (the KRR-SU instances crashed here, exit 65 instead of a plan)."""
    text = ("#program base.\nvertex(1..6).\n"
            + " ".join(f"edge({u},{v}). edge({v},{u})." for u, v in ((1, 2), (2, 3), (3, 4), (2, 5), (4, 6)))
            + "\nagent(1). start(1,1). goal(1,4).\nagent(2). start(2,4). goal(2,1). join(2,1).\n"
            + path_facts({1: {0: 1, 1: 2, 2: 3, 3: 4, **{t: 4 for t in range(4, 11)}}}) + "\nmakespan(10).\n")
    res, _code = solve_and_validate(text, expect="solved")
    assert res.metrics["expansions"] >= 1 and res.changed == {Number(1)}


def test_batches_start_wider_for_good_once_two_in_a_row_widened() -> None:
    """The initial team (8x8, 15 % obstacles, 30 agents, batches of 4 in the
    instance's order; seed 7): two batches in a row widen windows, so the
    later ones start one bound wider (their log lines say so) and the plans
    stay valid; a batch before two widening ones in a row starts at the first
    bound.  A joiner's event after the team starts at that bound too, and its
    log line says so.  (Which batches widen depends on the plans the solver
    finds: a change of the encodings may need another seed.)"""
    from dmapf import generate
    from dmapf.report import EventLog
    text = generate.plain(8, 30, seed=7, density=0.15)
    log = EventLog()
    solve_and_validate(text, batch=4, order="given", log=log)
    batches = log.of_kind("batch")
    wider = [i for i, s in enumerate(batches) if "windows from detour bound 8/corridor 3" in s.text]
    assert wider and wider == list(range(wider[0], len(batches)))  # from there on, for good
    bounds = [s for s in log.of_kind("bound") if s.time == 0]
    assert len(bounds) >= 2
    # each batch before the first wider one started at the first bound
    assert all("windows from" not in s.text for s in batches[:wider[0]])
    # an event after the crowded team starts there too (Session.opening)
    log = EventLog()
    solve_and_validate(text + "agent(31). start(31,(0,0)). goal(31,(0,3)). join(31,3).\n",
                       batch=4, order="given", log=log, expect="solved")
    events = [s.text for s in log.of_kind("event")]
    assert len(events) == 1 and "windows from detour bound 8/corridor 3: the initial team" in events[0], events


@pytest.mark.parametrize("order", ["near", "given"])
def test_the_batches_insert_the_nearest_goals_first(order: str) -> None:
    """``--order near`` (the default) inserts the agents by the distance to
    their goals, ties in the instance's order; ``--order given`` keeps that order."""
    from dmapf.report import EventLog
    text = ("grid(12,3). makespan(20). agent(1..4).\n"
            "start(1,(0,0)). goal(1,(11,0)). start(2,(0,1)). goal(2,(3,1)).\n"
            "start(3,(0,2)). goal(3,(8,2)). start(4,(11,1)). goal(4,(8,1)).\n")
    log = EventLog()
    solve_and_validate(text, batch=1, order=order, log=log)
    inserted = [s.conflict for s in log.of_kind("batch")]
    names = [tuple(a.number for a in c) for c in inserted]
    assert names == ([(2,), (4,), (3,), (1,)] if order == "near" else [(1,), (2,), (3,), (4,)])


def test_the_widening_history_of_the_batches(monkeypatch: pytest.MonkeyPatch) -> None:
    """The rule itself: batches that widened (True) or not, in order, and the
    first bound each batch got; ``--slack full`` has nothing to grow."""
    from dmapf import generate
    from dmapf.state import Bound
    from dmapf.strategies import Strategies
    pattern = [True, False, True, True, False, False]
    seen: List[object] = []

    def insert(self: Strategies, batch: list, planned: int) -> bool:
        seen.append(self.opening)
        self.widened = pattern[len(seen) - 1]
        for a in batch:
            self.state.plan[a] = {0: self.inst.start[a]}
        return True

    monkeypatch.setattr(Strategies, "insert", insert)
    text = generate.plain(8, 12, seed=1)
    from dmapf.options import Options
    app.solve_text(text, Options(batch=2))
    wide = Bound(4, 2).grow()
    assert seen == [None, None, None, None, wide, wide]
    seen.clear()
    app.solve_text(text, Options(batch=2, slack=None))
    assert seen == [None] * 6


def test_events_after_a_crowded_team_start_at_its_opening_bound() -> None:
    """Once the batches found the map crowded, every later batch and event
    starts one rung wider (``opening``); the settle step grounds its slots there too."""
    from types import SimpleNamespace
    from dmapf import session
    from dmapf.options import Options
    from dmapf.state import Bound
    fake = SimpleNamespace(opts=Options(), opening=None, wider={"x": Bound(16, 4)}, widened=True)
    for name in ("first_bound", "opening_bound"):
        setattr(fake, name, getattr(session.Session, name).__get__(fake))
    session.Session.start_bound(fake)  # type: ignore[arg-type]
    assert fake.bound == Bound(4, 2) and not fake.wider and not fake.widened
    fake.opening = Bound(4, 2).grow()
    session.Session.start_bound(fake)  # type: ignore[arg-type]
    assert fake.bound == Bound(8, 3) == fake.opening_bound()


POCKET = ("grid(11,4). agent(1..3). makespan(24).\n"
          "start(1,(0,0)). goal(1,(10,0)). start(2,(10,0)). goal(2,(0,0)). start(3,(0,3)). goal(3,(6,3)).\n"
          + " ".join(f"obstacle(({x},{y}))." for x in range(11) for y in (1, 2) if (x, y) != (9, 1)) + "\n")


def test_only_the_agents_of_a_smallest_core_widen(monkeypatch: pytest.MonkeyPatch) -> None:
    """Agents 1 and 2 swap the ends of a one-cell corridor with one side pocket
    (agent 2 waits in it 9 steps), agent 3 is elsewhere: step 3c has no plan
    until both windows grow to slack 16.  clasp's core is made to name all
    three; deleting agent 3 keeps it unsatisfiable, so only 1 and 2 widen."""
    from dmapf.grounding import Grounder
    from dmapf.report import EventLog
    real = Grounder.core

    def wide_core(self: Grounder, assumptions, assumed):  # type: ignore[no-untyped-def]
        out = real(self, assumptions, assumed)
        if out.sat is False and len(assumed) == 3:  # clasp's core, not minimal: every candidate
            out.core = list(assumed)
        return out

    monkeypatch.setattr(Grounder, "core", wide_core)
    log = EventLog()
    res, _code = solve_and_validate(POCKET, log=log, expect="solved")
    widened = [s.text for s in log.of_kind("bound")]
    assert len(widened) == 2 and all("detour bound of {1,2} now" in text for text in widened), widened
    assert res.metrics["soc"] == 35  # agent 2 waits 9 steps in the pocket


def test_no_window_grows_to_full_while_another_of_the_core_can_grow() -> None:
    """``full`` is the last resort: of a core, an agent at the last bounded
    rung waits while another still grows within a bound; alone, it grows."""
    from types import SimpleNamespace
    from dmapf.report import EventLog
    from dmapf.state import Bound
    last = Bound(128, 7, True)
    a, b = Number(1), Number(2)
    fake = SimpleNamespace(bound=Bound(4, 2), wider={a: last, b: Bound(16, 4)}, widened=False, log=EventLog(),
                           state=SimpleNamespace(goal_wait=lambda agent, t: 0))
    fake.bound_of = lambda agent: session.Session.bound_of(fake, agent)  # type: ignore[arg-type]
    session.Session.widen(fake, "core", 0, [a, b])  # type: ignore[arg-type]
    assert fake.wider == {a: last, b: Bound(32, 5)}
    session.Session.widen(fake, "core", 0, [a])  # type: ignore[arg-type]
    assert fake.wider[a].full and fake.widened


def test_agents_that_take_turns_in_c_again_after_a_widening_stay_in_c_together() -> None:
    """The expansion cycles between C={32,35} and C={21,32}: the windows grow
    first; when the same agents cycle again, they form C together and stay in
    it (the expansion does not move the collision-free ones of them to NC)."""
    from types import SimpleNamespace
    from dmapf.control import Steps
    from dmapf.report import EventLog
    from dmapf.state import Bound
    n = {i: Number(i) for i in (21, 32, 35, 40)}
    turns = [[n[32], n[35]], [n[21], n[32]]]
    calls: List[tuple] = []
    steps = object.__new__(Steps)
    steps.log = EventLog()
    steps.bound, steps.wider, steps.widened = Bound(4, 2), {}, False
    steps.state = SimpleNamespace(present=lambda t: list(n.values()), goal_wait=lambda agent, t: 0)
    steps.step1 = lambda t, initial, nc, kept: False
    steps.settle = lambda t, initial: calls.append(("settle",))

    def expand(t, conflict, nc, kept=(), together=frozenset(), ahead=None):
        calls.append(("expand", tuple(sorted(a.number for a in conflict)), tuple(sorted(a.number for a in together)),
                      ahead))
        return turns[sum(1 for c in calls if c[0] == "expand") % 2], False

    def subset(t, conflict, nc):  # no S but for the three together; else step 3c's optimum for this C
        calls.append(("subset", tuple(sorted(a.number for a in conflict))))
        return None if len(conflict) == 3 else ("optimum of", calls[-1][1])

    steps.expand, steps.subset = expand, subset
    steps.resolve(0, [n[35]])
    assert ("subset", (21, 32, 35)) in calls and calls[-1] == ("settle",)
    # each expansion takes the optimum that step 3a computed for its C, except
    # the first one and the one right after the windows grew (the fourth)
    aheads = [c[3] for c in calls if c[0] == "expand"]
    assert aheads == [None, ("optimum of", (21, 32)), ("optimum of", (32, 35)), None,
                      ("optimum of", (32, 35)), ("optimum of", (21, 32))], calls
    widened = [s.text for s in steps.log.of_kind("bound")]
    assert len(widened) == 1 and "the expansion cycles" in widened[0]
    assert any("together" in s.text for s in steps.log.of_kind("cycle"))


#: eight agents planned at t=0 on a 6x6 grid, four more join at t=3; of the
#: agents the event changes, the settle step gives agent 4 its plan back
#: (found by a search over random tasks, seed 26: which agent gets back
#: depends on the plans the solver finds, so a change of the encodings may
#: need another instance)
SETTLE_BACK_TEAM = """grid(6,6). makespan(11).
agent(1). start(1,(2,0)). goal(1,(5,2)).   agent(2). start(2,(2,1)). goal(2,(1,4)).
agent(3). start(3,(4,3)). goal(3,(4,3)).   agent(4). start(4,(0,3)). goal(4,(2,3)).
agent(5). start(5,(1,2)). goal(5,(4,2)).   agent(6). start(6,(4,0)). goal(6,(3,4)).
agent(7). start(7,(5,0)). goal(7,(5,3)).   agent(8). start(8,(2,3)). goal(8,(1,0)).
"""
SETTLE_BACK = SETTLE_BACK_TEAM + """
agent(9). start(9,(0,1)). goal(9,(4,1)).    agent(10). start(10,(3,5)). goal(10,(5,0)).
agent(11). start(11,(3,3)). goal(11,(0,0)). agent(12). start(12,(3,1)). goal(12,(3,3)).
join(9,3). join(10,3). join(11,3). join(12,3).
"""


def test_settle_gives_plans_back_then_minimises_the_sum_of_costs() -> None:
    """The settle step decides who gets back its plan from before the event
    (changes only); then the soc phase plans the others with those fixed."""
    from dmapf.report import EventLog
    log = EventLog()
    res, _code = solve_and_validate(SETTLE_BACK, log=log)
    back = [s for s in log.of_kind("settle") if s.time == 3 and s.subset]
    assert [s.subset for s in back] == [(Number(4),)]
    team, _code = solve_and_validate(SETTLE_BACK_TEAM)  # the plans before the event
    assert {t: v for t, v in res.plans[Number(4)].items() if t >= 3} == \
        {t: v for t, v in team.plans[Number(4)].items() if t >= 3}
    after = log.steps[log.steps.index(back[0]) + 1]
    assert after.kind == "soc" and after.time == 3 and "optimal" in after.text


def test_the_settle_step_keeps_the_wider_slot_of_an_agent_whose_window_grew(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """Agent 1 (an executed plan) parks at the mouth of a one-cell corridor
    with one side pocket; agent 2 joins behind it and must pass: agent 1
    steps into the pocket, and both windows grow to slack 16.  The settle
    step reuses those slots (they hold the new plans): it grounds none anew
    at the opening bound."""
    from dmapf import control
    from dmapf.report import EventLog
    from dmapf.state import Bound
    text = (POCKET.replace("goal(1,(10,0))", "goal(1,(9,0))")
            + " ".join(f"path(1,{t},({t},0))." for t in range(10))
            + " ".join(f"path(3,{t},({min(t, 6)},3))." for t in range(7)) + "\n")
    grounded = []
    real = control.Steps.settle

    def settle(self, t, initial):  # type: ignore[no-untyped-def]
        before = len(self.parts.slots)
        real(self, t, initial)
        grounded.append((len(self.parts.slots) - before, dict(self.wider)))

    monkeypatch.setattr(control.Steps, "settle", settle)
    log = EventLog()
    solve_and_validate(text, log=log)
    assert [s.conflict for s in log.of_kind("settle")] == [(Number(1),)]
    assert grounded == [(0, {Number(1): Bound(16, 4), Number(2): Bound(16, 4)})]


def test_the_initial_team_has_no_settle_step_and_an_event_has() -> None:
    """Nothing has executed while the team is built batch by batch, so its
    batches skip settle; an event on existing plans with changed agents settles."""
    from dmapf.report import EventLog
    import random as _random
    from conftest import random_grid_instance
    expanded = 0
    for seed in range(8):
        text = random_grid_instance(_random.Random(seed), 10, (5, 5), slack=3)
        log = EventLog()
        solve_and_validate(text, batch=2, log=log)
        expanded += any(s.time == 0 for s in log.of_kind("expand"))
        assert not log.of_kind("settle")
    assert expanded >= 2  # the batches did need the conflict resolution
    log = EventLog()
    solve_and_validate((ROOT / "instances" / "figure2.lp").read_text(), log=log)
    assert log.of_kind("settle")  # (figure 2: existing plans, an event at t=0)
