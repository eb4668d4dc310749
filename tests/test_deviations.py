"""Execution that deviates from the plans (issue 17, part 2): ``delay/3`` and ``position/3``.

``delay(A,T,D)``: A stays where it is at T for D more steps, and its plan from
T on is shifted; ``position(A,V,T)``: A is really at V at T.  The forced plan
is tentative: collisions with it start the conflict resolution.  Every plan
goes through the validator; the validator's rules for both events are tested
on hand-made results (valid and invalid), and the checks and the command
line refuse events that cannot happen (exit 65).
"""
from __future__ import annotations

import subprocess
from pathlib import Path
from typing import Dict, List, Tuple

import pytest
from clingo.symbol import Number, Symbol

from conftest import BIN, INVALID, STRATEGIES, grid_text, solve_and_validate
from dmapf.instance import InputError, load, xy
from dmapf.report import EventLog
from dmapf.result import Result
from dmapf.validate import validate

#: a corridor: agent 2 follows agent 1 one cell behind
FOLLOW = grid_text(6, 1, {1: ((1, 0), (4, 0)), 2: ((0, 0), (3, 0))}, 9)
#: two rows: agents 1 and 2 pass each other on their own rows
ROWS = grid_text(5, 2, {1: ((0, 0), (4, 0)), 2: ((4, 1), (0, 1))}, 10)


def cells(res: Result, a: int) -> List[Symbol]:
    plan = res.plans[Number(a)]
    return [plan[t] for t in sorted(plan)]


def row(*xs: int, y: int = 0) -> List[Symbol]:
    return [xy(x, y) for x in xs]


@pytest.mark.parametrize("strategy", STRATEGIES)
def test_a_delay_that_hits_nobody_keeps_the_shifted_plan(strategy: str) -> None:
    res, _code = solve_and_validate(ROWS + "delay(1,1,2).\n", strategy=strategy, expect="solved")
    assert cells(res, 1) == row(0, 1, 1, 1, 2, 3, 4, 4, 4, 4, 4)
    assert res.changed == {Number(1)} and res.metrics["delayed"] == 1 and res.metrics["delay_total"] == 2


@pytest.mark.parametrize("strategy", STRATEGIES)
def test_a_delay_that_blocks_the_follower_resolves_the_collision(strategy: str) -> None:
    log = EventLog()
    res, _code = solve_and_validate(FOLLOW + "delay(1,1,2).\n", strategy=strategy, expect="solved", log=log)
    assert cells(res, 1)[:4] == row(1, 2, 2, 2)  # held at (2,0) through t=3
    assert res.changed == {Number(1), Number(2)}  # the follower must wait too
    if strategy in ("conflict", "enumerate"):
        first = log.of_kind("step1")[-1]
        assert first.time == 1 and first.sat is False  # the forced plan collides: 3c/3a run
    if strategy == "retime":
        assert res.metrics["retimed"] == 1


def test_a_position_beside_the_plan_returns_to_the_route() -> None:
    res, _code = solve_and_validate(ROWS + "position(1,(0,1),1).\n", expect="solved")
    plan1 = res.plans[Number(1)]
    assert plan1[0] == xy(0, 0) and plan1[1] == xy(0, 1) and plan1[10] == xy(4, 0)
    assert res.changed == {Number(1)}


def test_a_position_where_it_was_is_a_missed_move() -> None:
    res, _code = solve_and_validate(ROWS + "position(2,(4,1),1).\n", expect="solved")
    assert cells(res, 2)[:3] == row(4, 4, 3, y=1)


def test_a_position_that_collides_with_a_plan_starts_the_resolution() -> None:
    # agent 2 moves up into agent 1's row at t=2, right in front of it
    text = grid_text(5, 2, {1: ((0, 0), (4, 0)), 2: ((3, 1), (0, 1))}, 10, extra="position(2,(3,0),1).")
    res, _code = solve_and_validate(text, expect="solved")
    assert res.plans[Number(2)][1] == xy(3, 0)


@pytest.mark.parametrize("extra, message", [
    ("position(1,(1,0),1).", "position(1,(1,0),1): agent 2 is at (1,0) at t=1"),
    ("position(1,(3,0),1).", "position(1,(3,0),1): (3,0) is not one step from (1,0), where agent 1 was at t=0"),
])
def test_a_position_that_cannot_happen_is_refused(extra: str, message: str) -> None:
    with pytest.raises(InputError, match=message.replace("(", r"\(").replace(")", r"\)")):
        solve_and_validate(FOLLOW + extra)


@pytest.mark.parametrize("extra, message", [
    ("delay(3,1,1).", "delay(3,1,1): unknown agent 3 (no agent/1 fact)"),
    ("delay(1,1,0).", "delay(1,1,0): the delay 0 is not a positive number of steps"),
    ("delay(1,8,3).", "delay(1,8,3): the delay holds agent 1 to t=11, after its presence ends at t=9"),
    ("position(1,(9,9),2).", "position(1,(9,9),2): (9,9) is not a vertex"),
    ("position(1,(1,0),0).", "position(1,(1,0),0): agent 1 has no step before t=0 to deviate from"),
    ("delay(1,2,1). delay(1,2,2).", "a second delay of agent 1 at t=2"),
])
def test_the_checks_name_bad_deviations(tmp_path: Path, extra: str, message: str) -> None:
    path = tmp_path / "inst.lp"
    path.write_text(FOLLOW + extra + "\n")
    proc = subprocess.run([str(BIN / "dmapf"), str(path)], capture_output=True, text=True)
    assert proc.returncode == INVALID
    first = proc.stderr.splitlines()[0]
    assert first.startswith("dmapf: invalid input: ") and message in first, proc.stderr


def test_the_command_line_refuses_an_impossible_position(tmp_path: Path) -> None:
    path = tmp_path / "inst.lp"
    path.write_text(FOLLOW + "position(1,(1,0),1).\n")
    proc = subprocess.run([str(BIN / "dmapf"), str(path)], capture_output=True, text=True)
    assert proc.returncode == INVALID and "Traceback" not in proc.stderr
    assert proc.stderr.splitlines()[0] == "dmapf: invalid input: position(1,(1,0),1): agent 2 is at (1,0) at t=1"


def test_a_delay_of_a_waiting_joiner_is_refused() -> None:
    # agent 2 waits at the entrance (its start (1,0) is agent 1's cell at t=1)
    text = grid_text(4, 2, {1: ((0, 0), (3, 0)), 2: ((1, 0), (1, 1))}, 8, obstacles=[(0, 1), (2, 1), (3, 1)],
                     extra="join(2,1). delay(2,1,1).")
    with pytest.raises(InputError, match=r"delay\(2,1,1\): agent 2 is not on the map at t=1"):
        solve_and_validate(text)


# -- the validator's rules, on hand-made results ---------------------------------------

def hand(tmp_path: Path, extra: str, plans: Dict[int, List[Tuple[int, int]]]) -> List[str]:
    path = tmp_path / "inst.lp"
    path.write_text(ROWS + extra + "\n")
    res = Result(plans={Number(a): {t: xy(*c) for t, c in enumerate(p)} for a, p in plans.items()})
    return validate(load([str(path)]), res)


GOOD2 = [(4, 1), (3, 1), (2, 1), (1, 1), (0, 1)] + [(0, 1)] * 6


def test_validator_accepts_a_held_plan(tmp_path: Path) -> None:
    held = [(0, 0), (1, 0), (1, 0), (1, 0), (2, 0), (3, 0), (4, 0)] + [(4, 0)] * 4
    assert hand(tmp_path, "delay(1,1,2).", {1: held, 2: GOOD2}) == []


def test_validator_refuses_a_plan_that_ignores_the_delay(tmp_path: Path) -> None:
    early = [(0, 0), (1, 0), (1, 0), (2, 0), (3, 0), (4, 0)] + [(4, 0)] * 5
    assert hand(tmp_path, "delay(1,1,2).", {1: early, 2: GOOD2}) == [
        "delay(1,1,2): agent 1 is at (2,0) at t=3, not held at (1,0)"]


def test_validator_accepts_the_reported_position(tmp_path: Path) -> None:
    moved = [(0, 0), (0, 1), (0, 0), (1, 0), (2, 0), (3, 0), (4, 0)] + [(4, 0)] * 4
    assert hand(tmp_path, "position(1,(0,1),1).", {1: moved, 2: GOOD2}) == []


def test_validator_refuses_a_plan_elsewhere_than_the_position(tmp_path: Path) -> None:
    planned = [(0, 0), (1, 0), (2, 0), (3, 0), (4, 0)] + [(4, 0)] * 6
    assert hand(tmp_path, "position(1,(0,1),1).", {1: planned, 2: GOOD2}) == [
        "position(1,(0,1),1): agent 1 is at (1,0) at t=1"]


def test_validator_refuses_a_deviation_of_an_agent_off_the_map(tmp_path: Path) -> None:
    path = tmp_path / "inst.lp"
    path.write_text(ROWS + "join(2,3). delay(2,3,1).\n")
    plan1 = {t: xy(min(t, 4), 0) for t in range(11)}
    plan2 = {t: xy(max(0, 4 - (t - 4)), 1) for t in range(4, 11)}  # it entered at t=4
    res = Result(plans={Number(1): plan1, Number(2): plan2}, entered={Number(2): 4})
    assert validate(load([str(path)]), res) == ["delay(2,3,1): agent 2 is not on the map at t=3"]
