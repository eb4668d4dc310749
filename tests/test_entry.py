"""Joiners whose start is occupied (issue 17, part 1): ``--on-occupied wait|refuse``.

Under ``wait`` (the default) a joiner waits at the entrance: it is not on
the map, and enters at the first time its start is free and its entry can be
planned; ``entered(A,T)`` and ``metric(entry_wait,...)`` report it.  Every
plan goes through the validator (:func:`conftest.solve_and_validate`); the
validator's own rules for ``entered/2`` are tested on hand-made results.
"""
from __future__ import annotations

from pathlib import Path

import pytest
from clingo.symbol import Number

from conftest import ROOT, UNSAT, grid_text, solve_and_validate
from dmapf.instance import InputError, load, xy
from dmapf.result import Result
from dmapf.validate import validate

#: agent 1 passes (1,0) at t=1..2 (it must: the corridor is one cell wide) and
#: parks at (3,0); agent 2 joins at t=1 on (1,0), occupied then
PASSING = grid_text(4, 2, {1: ((0, 0), (3, 0)), 2: ((1, 0), (1, 1))}, 8, obstacles=[(0, 1), (2, 1), (3, 1)],
                    extra="join(2,1).")


def test_a_joiner_waits_until_its_start_is_free() -> None:
    res, _code = solve_and_validate(PASSING, expect="solved")
    plan1, plan2 = res.plans[Number(1)], res.plans[Number(2)]
    entry = res.entered[Number(2)]
    assert entry > 1 and min(plan2) == entry and plan2[entry] == xy(1, 0)
    assert all(plan1[t] != xy(1, 0) for t in range(entry, 9))
    assert res.metrics["entry_wait"] == entry - 1
    # the cost counts from the join time: waiting at the entrance costs
    assert res.metrics["soc"] >= (entry - 1) + 1


def test_refuse_keeps_the_joiner_unplaced() -> None:
    res, code = solve_and_validate(PASSING, expect="unsolved", on_occupied="refuse")
    assert code == UNSAT and res.unplaced == [Number(2)] and Number(2) not in res.entered


def test_a_start_occupied_up_to_the_horizon_is_unplaced() -> None:
    # agent 1 parks on (1,0) for good: agent 2 could never enter
    text = grid_text(3, 1, {1: ((0, 0), (1, 0)), 2: ((1, 0), (2, 0))}, 5, extra="join(2,2).")
    res, code = solve_and_validate(text, expect="unsolved")
    assert code == UNSAT and res.unplaced == [Number(2)]


def test_a_joiner_that_leaves_before_it_enters_is_unplaced() -> None:
    text = PASSING + "leave(2,1).\n"
    res, _code = solve_and_validate(text, expect="unsolved")
    assert res.unplaced == [Number(2)] and Number(2) not in res.plans


@pytest.mark.parametrize("strategy", ["conflict", "replan-all", "min-change", "retime", "enumerate"])
def test_every_strategy_lets_the_joiner_wait(strategy: str) -> None:
    res, _code = solve_and_validate(PASSING, strategy=strategy, expect="solved")
    assert res.entered[Number(2)] > 1


def test_a_waiting_joiner_is_kept_by_a_later_event() -> None:
    # agent 3 joins at t=2 while agent 2 still waits to enter: agent 2's entry
    # is a fixed plan for the later event (nobody may stand on its start then)
    text = PASSING.replace("join(2,1).", "join(2,1). join(3,2).").replace(
        "makespan(8).", "makespan(10). agent(3). start(3,(0,0)). goal(3,(2,0)).")
    res, _code = solve_and_validate(text, expect="solved")
    assert res.entered[Number(2)] > 1 and res.entered[Number(3)] >= 2


def test_a_relative_horizon_counts_from_the_join_time() -> None:
    res, _code = solve_and_validate(PASSING, horizon="relative", expect="solved")
    assert max(res.plans[Number(2)]) == 1 + 8


# -- the validator's rules for entered/2 ------------------------------------------------

def load_passing(tmp_path: Path):
    path = tmp_path / "inst.lp"
    path.write_text(PASSING)
    return load([str(path)])


def hand_result(entry: int, start2: int) -> Result:
    """Agent 1 through (1,0) to (3,0); agent 2 on (1,0) from ``start2`` on, then down."""
    cells1 = [(0, 0), (1, 0), (2, 0), (3, 0)] + [(3, 0)] * 5
    plan1 = {t: xy(*c) for t, c in enumerate(cells1)}
    plan2 = {t: xy(1, 0) for t in range(start2, start2 + 1)}
    plan2.update({t: xy(1, 1) for t in range(start2 + 1, 9)})
    return Result(plans={Number(1): plan1, Number(2): plan2}, entered={Number(2): entry})


def test_validator_accepts_an_entry_after_the_join(tmp_path: Path) -> None:
    assert validate(load_passing(tmp_path), hand_result(2, 2)) == []


def test_validator_needs_the_entry_of_a_late_plan(tmp_path: Path) -> None:
    res = hand_result(2, 2)
    res.entered = {}
    assert validate(load_passing(tmp_path), res) == ["agent 2: missing step at t=1"]


def test_validator_refuses_a_plan_before_its_entry(tmp_path: Path) -> None:
    res = hand_result(3, 2)
    assert validate(load_passing(tmp_path), res) == [
        "agent 2: at (1,1) at t=3, not at its start (1,0)",
        "agent 2: extra step at t=2 outside its interval t=3..8"]


def test_validator_refuses_an_entry_before_the_join(tmp_path: Path) -> None:
    problems = validate(load_passing(tmp_path), hand_result(0, 2))
    assert "agent 2: entered(2,0) is before its join time t=1" in problems


def test_validator_refuses_entered_without_a_plan(tmp_path: Path) -> None:
    res = hand_result(2, 2)
    del res.plans[Number(2)]
    res.unplaced = [Number(2)]
    res.status = "unsolved"
    assert validate(load_passing(tmp_path), res) == ["agent 2: entered(2,2) is given, but it has no plan"]


def test_validator_checks_the_entry_wait_metric(tmp_path: Path) -> None:
    res = hand_result(2, 2)
    res.metrics = {"entry_wait": 3}
    assert validate(load_passing(tmp_path), res) == ["metric(entry_wait,3): the result has 1"]


def test_validator_sees_no_conflict_before_the_entry(tmp_path: Path) -> None:
    # agent 1 is on (1,0) at t=1 (agent 2's start, its join time): agent 2 is not on the map yet
    assert validate(load_passing(tmp_path), hand_result(2, 2)) == []
    res = hand_result(1, 1)
    assert "agent 1: vertex conflict with agent 2 at (1,0) at t=1" in validate(load_passing(tmp_path), res)


# -- the MovingAI rows of issue 17 ---------------------------------------------------------

BENCH = ROOT.parent / "shared" / "benchmarks" / "movingai"


@pytest.mark.skipif(not (BENCH / "room-32-32-4.map").exists(), reason="needs ../shared/benchmarks (MovingAI)")
def test_room_32_32_4_every_joiner_enters(tmp_path: Path) -> None:
    """room-32-32-4, 30 agents and 5 joining at t=10: solved, every joiner entered."""
    from dmapf.importers import main as import_main
    out = tmp_path / "room.lp"
    import_main(["movingai", str(BENCH / "room-32-32-4.map"), str(BENCH / "room-32-32-4-random-1.scen"),
                 "--agents", "30", "--new", "5", "--join-time", "10", "--output", str(out)])
    res, _code = solve_and_validate(out.read_text(), expect="solved")
    joiners = [Number(a) for a in range(31, 36)]
    assert all(a in res.entered and res.entered[a] >= 10 for a in joiners)
    assert res.metrics["entry_wait"] == sum(res.entered[a] - 10 for a in joiners)


QUEUE = ("grid(4,4). makespan(16). agent(1..3). start(1,(0,0)). goal(1,(3,3)). start(2,(3,0)). goal(2,(0,3)). "
         "start(3,(3,0)). goal(3,(0,0)). join(2,2). join(3,2).\n")


def test_joiners_sharing_a_start_and_time_queue_in_a_file_too() -> None:
    """The online streams let two agents arrive on one cell at once: under
    --on-occupied wait an instance file may say so too (the second waits)."""
    res, _code = solve_and_validate(QUEUE, expect="solved")
    entries = sorted(t for a, t in res.entered.items())
    assert entries[0] == 2 and entries[1] > 2
    with pytest.raises(InputError, match="both start at"):
        solve_and_validate(QUEUE, on_occupied="refuse")
