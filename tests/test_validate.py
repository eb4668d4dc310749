"""Tests of the independent plan checker :mod:`dmapf.validate`."""
from __future__ import annotations

import functools
import os
import subprocess
import sys
from pathlib import Path
from typing import Callable, Dict, List, NamedTuple, Optional, Sequence, Tuple

import pytest
from clingo.symbol import Function, Number, String, Symbol
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from conftest import grid_text, load_text, solve_and_validate

from dmapf.instance import EXIT_INVALID, Instance, load, xy
from dmapf.result import Result, ResultSyntaxError, decode, from_symbols, parse, write
from dmapf import result as result_mod
from dmapf.validate import STATUSES, check_frozen, event_times, frozen_until, validate
from dmapf.validate import main as validate_main

ROOT = Path(__file__).resolve().parents[1]

#: a 3x3 grid; agent 1 goes along the bottom row, agent 2 along the top row
BASE = """\
grid(3,3).
agent(1). agent(2).
start(1,(0,0)). goal(1,(2,0)).
start(2,(0,2)). goal(2,(2,2)).
makespan(4).
"""
GOOD1 = [(0, 0), (1, 0), (2, 0), (2, 0), (2, 0)]
GOOD2 = [(0, 2), (1, 2), (2, 2), (2, 2), (2, 2)]

Cells = Sequence[Tuple[int, int]]


def instance(tmp_path: Path, text: str) -> Instance:
    """Write ``text`` as an instance file and load it."""
    path = tmp_path / "inst.lp"
    path.write_text(text)
    return load([str(path)])


def plan(cells: Cells, start: int = 0) -> Dict[int, Symbol]:
    """A plan visiting ``cells`` from time ``start`` on."""
    return {start + i: xy(*cell) for i, cell in enumerate(cells)}


def result(plans: Dict[int, Dict[int, Symbol]], changed: Sequence[int] = (), **kwargs) -> Result:
    """A result with the given plans (agents given as integers)."""
    return Result(plans={Number(a): p for a, p in plans.items()},
                  changed={Number(a) for a in changed}, **kwargs)


def check_base(tmp_path: Path, cells1: Cells, cells2: Cells = GOOD2, extra: str = "", **kwargs) -> list:
    """Validate plans for the two agents of :data:`BASE` (plus ``extra`` facts)."""
    inst = instance(tmp_path, BASE + extra)
    return validate(inst, result({1: plan(cells1), 2: plan(cells2)}), **kwargs)


# -- valid plans ------------------------------------------------------------------

def test_valid_plan(tmp_path: Path) -> None:
    assert check_base(tmp_path, GOOD1) == []


def test_waiting_is_allowed(tmp_path: Path) -> None:
    assert check_base(tmp_path, [(0, 0), (0, 0), (1, 0), (2, 0), (2, 0)]) == []


def test_leaving_the_goal_and_returning_is_allowed(tmp_path: Path) -> None:
    assert check_base(tmp_path, [(0, 0), (1, 0), (2, 0), (2, 1), (2, 0)]) == []


def test_following_is_allowed(tmp_path: Path) -> None:
    inst = instance(tmp_path, "grid(4,1). agent(1..2). start(1,(1,0)). goal(1,(3,0)).\n"
                              "start(2,(0,0)). goal(2,(2,0)). makespan(2).\n")
    res = result({1: plan([(1, 0), (2, 0), (3, 0)]), 2: plan([(0, 0), (1, 0), (2, 0)])})
    assert validate(inst, res) == []


def test_vanish_plan_ending_at_goal(tmp_path: Path) -> None:
    cells1, cells2 = [(0, 0), (1, 0), (2, 0)], [(0, 2), (1, 2), (2, 2)]
    assert check_base(tmp_path, cells1, cells2, on_goal="vanish") == []


def test_vanish_plan_at_goal_from_the_start(tmp_path: Path) -> None:
    inst = instance(tmp_path, "grid(2,1). agent(1). start(1,(0,0)). goal(1,(0,0)). makespan(3).\n")
    assert validate(inst, result({1: plan([(0, 0)])}), on_goal="vanish") == []


def test_vanish_at_retargeted_goal(tmp_path: Path) -> None:
    inst = instance(tmp_path, BASE + "retarget(1,(1,0),1).\n")
    res = result({1: plan([(0, 0), (1, 0)]), 2: plan([(0, 2), (1, 2), (2, 2)])})
    assert validate(inst, res, on_goal="vanish") == []


def test_stay_at_retargeted_goal(tmp_path: Path) -> None:
    assert check_base(tmp_path, [(0, 0), (1, 0), (1, 0), (1, 0), (1, 0)], extra="retarget(1,(1,0),2).\n") == []


def test_leaving_agent_need_not_reach_goal(tmp_path: Path) -> None:
    assert check_base(tmp_path, [(0, 0), (0, 1)], extra="leave(1,1).\n") == []


def test_joining_agent_under_relative_horizon(tmp_path: Path) -> None:
    inst = instance(tmp_path, BASE + "join(2,2).\n")
    res = result({1: plan(GOOD1), 2: plan(GOOD2, start=2)})
    assert validate(inst, res, horizon="relative") == []


def test_blocked_vertex_usable_up_to_block_time(tmp_path: Path) -> None:
    assert check_base(tmp_path, GOOD1, extra="block((1,0),1).\n") == []


def test_unplaced_agent_without_plan(tmp_path: Path) -> None:
    inst = instance(tmp_path, BASE)
    assert validate(inst, result({1: plan(GOOD1)}, unplaced=[Number(2)], status="unsolved")) == []


def test_unreachable_agent_may_have_a_partial_plan(tmp_path: Path) -> None:
    # its plan stops where it stood at an event time (here the block at t=1)
    inst = instance(tmp_path, BASE + "block((2,2),1).\n")
    res = result({1: plan(GOOD1), 2: plan([(0, 2), (1, 2)])}, unreachable=[Number(2)], status="unsolved")
    assert validate(inst, res) == []


def test_unsolved_result_without_plans(tmp_path: Path) -> None:
    inst = instance(tmp_path, BASE)
    assert validate(inst, result({}, status="unsolved", unplaced=[Number(1), Number(2)])) == []


# -- one violation per kind -------------------------------------------------------

def test_missing_step(tmp_path: Path) -> None:
    cells = dict(plan(GOOD1))
    del cells[2]
    inst = instance(tmp_path, BASE)
    assert validate(inst, result({1: cells, 2: plan(GOOD2)})) == ["agent 1: missing step at t=2"]


def test_missing_plan(tmp_path: Path) -> None:
    inst = instance(tmp_path, BASE)
    assert validate(inst, result({1: plan(GOOD1)})) == [
        "agent 2: no plan, and not named unplaced/1 or unreachable/1"]


def test_extra_step_after_leaving(tmp_path: Path) -> None:
    assert check_base(tmp_path, GOOD1, extra="leave(1,3).\n") == [
        "agent 1: extra step at t=4 outside its interval t=0..3"]


def test_extra_step_before_joining(tmp_path: Path) -> None:
    inst = instance(tmp_path, BASE + "join(2,1).\n")
    res = result({1: plan(GOOD1), 2: plan(GOOD2)})
    assert validate(inst, res) == ["agent 2: at (1,2) at t=1, not at its start (0,2)",
                                   "agent 2: extra step at t=0 outside its interval t=1..4"]


def test_vanish_plan_continuing_after_goal(tmp_path: Path) -> None:
    assert check_base(tmp_path, GOOD1, [(0, 2), (1, 2), (2, 2)], on_goal="vanish") == [
        "agent 1: extra steps at t=3..4 outside its interval t=0..2"]


def test_stay_plan_ending_at_goal_early(tmp_path: Path) -> None:
    assert check_base(tmp_path, [(0, 0), (1, 0), (2, 0)]) == ["agent 1: missing steps at t=3..4"]


def test_jump(tmp_path: Path) -> None:
    assert check_base(tmp_path, [(0, 0), (2, 0), (2, 0), (2, 0), (2, 0)]) == [
        "agent 1: jump from (0,0) to (2,0) at t=1"]


def test_diagonal_move_is_a_jump(tmp_path: Path) -> None:
    assert check_base(tmp_path, [(0, 0), (1, 1), (2, 1), (2, 0), (2, 0)]) == [
        "agent 1: jump from (0,0) to (1,1) at t=1"]


def test_not_a_vertex(tmp_path: Path) -> None:
    assert check_base(tmp_path, GOOD1, extra="obstacle((1,1)).\n",
                      cells2=[(0, 2), (1, 2), (1, 1), (1, 2), (2, 2)]) == [
        "agent 2: at (1,1) at t=2, which is not a vertex"]


def test_vertex_conflict(tmp_path: Path) -> None:
    inst = instance(tmp_path, "grid(3,2). agent(1..2). start(1,(0,0)). goal(1,(2,0)).\n"
                              "start(2,(1,1)). goal(2,(1,1)). makespan(2).\n")
    res = result({1: plan([(0, 0), (1, 0), (2, 0)]), 2: plan([(1, 1), (1, 0), (1, 1)])})
    assert validate(inst, res) == ["agent 1: vertex conflict with agent 2 at (1,0) at t=1"]


def test_swap_conflict(tmp_path: Path) -> None:
    inst = instance(tmp_path, "grid(2,1). agent(1..2). start(1,(0,0)). goal(1,(1,0)).\n"
                              "start(2,(1,0)). goal(2,(0,0)). makespan(1).\n")
    res = result({1: plan([(0, 0), (1, 0)]), 2: plan([(1, 0), (0, 0)])})
    assert validate(inst, res) == ["agent 1: swap conflict with agent 2 between (0,0) and (1,0) at t=1"]


def test_wrong_start(tmp_path: Path) -> None:
    assert check_base(tmp_path, [(1, 0), (2, 0), (2, 0), (2, 0), (2, 0)]) == [
        "agent 1: at (1,0) at t=0, not at its start (0,0)"]


def test_not_at_goal(tmp_path: Path) -> None:
    assert check_base(tmp_path, [(0, 0), (1, 0), (2, 0), (2, 0), (1, 0)]) == [
        "agent 1: not at goal (2,0) at t=4"]


def test_not_at_retargeted_goal(tmp_path: Path) -> None:
    assert check_base(tmp_path, GOOD1, extra="retarget(1,(1,0),3).\n") == ["agent 1: not at goal (1,0) at t=4"]


def test_vanish_never_reaching_goal(tmp_path: Path) -> None:
    assert check_base(tmp_path, [(0, 0)] * 5, [(0, 2), (1, 2), (2, 2)], on_goal="vanish") == [
        "agent 1: not at goal (2,0) at t=4"]


def test_past_makespan(tmp_path: Path) -> None:
    assert check_base(tmp_path, GOOD1 + [(2, 0)]) == ["agent 1: step at t=5 beyond the makespan (t=4)"]


def test_past_makespan_of_joining_agent(tmp_path: Path) -> None:
    inst = instance(tmp_path, BASE + "join(2,2).\n")
    res = result({1: plan(GOOD1), 2: plan(GOOD2, start=2)})
    assert validate(inst, res) == ["agent 2: steps at t=5..6 beyond the makespan (t=4)"]


def test_on_blocked_vertex(tmp_path: Path) -> None:
    assert check_base(tmp_path, GOOD1, extra="block((2,0),2).\n") == [
        "agent 1: steps at t=3..4 on blocked vertex (2,0), blocked after t=2"]


def test_unplaced_agent_with_plan(tmp_path: Path) -> None:
    inst = instance(tmp_path, BASE)
    res = result({1: plan(GOOD1), 2: plan(GOOD2)}, unplaced=[Number(2)], status="unsolved")
    assert validate(inst, res) == ["agent 2: unplaced but has a plan"]


def test_unreachable_agent_still_checked_for_jumps(tmp_path: Path) -> None:
    inst = instance(tmp_path, BASE + "block((2,2),1).\n")
    res = result({1: plan(GOOD1), 2: plan([(0, 2), (2, 2)])}, unreachable=[Number(2)], status="unsolved")
    assert validate(inst, res) == ["agent 2: jump from (0,2) to (2,2) at t=1"]


def test_unknown_agent(tmp_path: Path) -> None:
    inst = instance(tmp_path, BASE)
    res = result({1: plan(GOOD1), 2: plan(GOOD2), 9: plan([(1, 1)])})
    assert validate(inst, res) == ["agent 9: not an agent of the instance"]


def test_missing_status(tmp_path: Path) -> None:
    inst = instance(tmp_path, BASE)
    assert validate(inst, result({1: plan(GOOD1), 2: plan(GOOD2)}, status="")) == [
        "the result has no status/1 fact"]


# -- existing paths: executed prefix and changed/1 ----------------------------------

#: agent 1 has an existing path; the block at t=2 freezes t=0..2
PATHS = BASE + "path(1,0,(0,0)). path(1,1,(1,0)). path(1,2,(2,0)).\n"
DETOUR = [(0, 0), (0, 0), (1, 0), (2, 0), (2, 0)]


def test_frozen_until(tmp_path: Path) -> None:
    assert frozen_until(instance(tmp_path, PATHS)) == {Number(1): 0}
    assert frozen_until(instance(tmp_path, PATHS + "block((0,1),2). join(2,3).\n")) == {Number(1): 2}


def test_kept_path(tmp_path: Path) -> None:
    assert check_base(tmp_path, GOOD1, extra=PATHS[len(BASE):] + "block((0,1),2).\n") == []


def test_changed_prefix(tmp_path: Path) -> None:
    # agent 2 has a path too: without one it would be new at t=0, making
    # t=0 the first event, after which agent 1 may change its plan
    inst = instance(tmp_path, PATHS + "path(2,0,(0,2)). path(2,1,(1,2)). path(2,2,(2,2)).\n"
                                      "block((0,1),2).\n")
    res = result({1: plan(DETOUR), 2: plan(GOOD2)}, changed=[1])
    assert validate(inst, res) == ["agent 1: executed prefix changed at t=1: (0,0) instead of (1,0)",
                                   "agent 1: executed prefix changed at t=2: (1,0) instead of (2,0)"]


def test_change_after_time_zero_without_events(tmp_path: Path) -> None:
    inst = instance(tmp_path, PATHS)
    assert validate(inst, result({1: plan(DETOUR), 2: plan(GOOD2)}, changed=[1])) == []


def test_changed_prefix_not_checked_without_check_prefix(tmp_path: Path) -> None:
    inst = instance(tmp_path, PATHS + "block((0,1),2).\n")
    res = result({1: plan(DETOUR), 2: plan(GOOD2)})
    assert validate(inst, res, check_prefix=False) == []


def test_changed_but_not_listed(tmp_path: Path) -> None:
    inst = instance(tmp_path, PATHS)
    assert validate(inst, result({1: plan(DETOUR), 2: plan(GOOD2)})) == [
        "agent 1: plan differs from its existing path, but changed/1 is missing"]


def test_listed_but_unchanged(tmp_path: Path) -> None:
    inst = instance(tmp_path, PATHS)
    assert validate(inst, result({1: plan(GOOD1), 2: plan(GOOD2)}, changed=[1])) == [
        "agent 1: changed/1 is given, but the plan equals its existing path"]


def test_check_frozen() -> None:
    before = plan([(0, 0), (1, 0)])
    assert check_frozen(before, plan([(0, 0), (1, 0), (1, 0)]), 2) == []
    assert check_frozen(before, plan([(0, 0), (1, 0), (2, 0)]), 2) == [
        "executed prefix changed at t=2: (2,0) instead of (1,0)"]
    assert check_frozen(before, plan([(0, 0)]), 1) == ["executed prefix changed at t=1: no step instead of (1,0)"]
    assert check_frozen(before, plan([(0, 0), (0, 1)]), 0) == []


# -- determinism and options ----------------------------------------------------------

def test_output_is_deterministic(tmp_path: Path) -> None:
    inst = instance(tmp_path, BASE + "block((1,1),0).\n")
    res = result({2: plan([(0, 2), (1, 1), (1, 0), (1, 0), (0, 0)]), 1: plan([(0, 0), (1, 0), (1, 1), (2, 1)])})
    first = validate(inst, res)
    assert first == validate(inst, res)
    assert first == [
        "agent 1: step at t=2 on blocked vertex (1,1), blocked after t=0",
        "agent 1: missing step at t=4",
        "agent 2: jump from (0,2) to (1,1) at t=1",
        "agent 2: step at t=1 on blocked vertex (1,1), blocked after t=0",
        "agent 2: not at goal (2,2) at t=4",
        "agent 1: swap conflict with agent 2 between (1,0) and (1,1) at t=2",
    ]


def test_unknown_option(tmp_path: Path) -> None:
    with pytest.raises(ValueError):
        validate(instance(tmp_path, BASE), result({}), on_goal="fly")


# -- command line -------------------------------------------------------------------

def run_cli(*args: str, stdin: str = "") -> subprocess.CompletedProcess:
    """Run ``python -m dmapf.validate`` from the repository root (``stdin`` as its input)."""
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    return subprocess.run([sys.executable, "-m", "dmapf.validate", *args], cwd=ROOT, env=env, input=stdin,
                          capture_output=True, text=True, check=False)


def files(tmp_path: Path, text: str, res: Result) -> Tuple[str, str]:
    """Write an instance and a result file."""
    inst = tmp_path / "inst.lp"
    inst.write_text(text)
    out = tmp_path / "result.lp"
    write(str(out), res)
    return str(inst), str(out)


def test_cli_valid(tmp_path: Path) -> None:
    proc = run_cli(*files(tmp_path, BASE, result({1: plan(GOOD1), 2: plan(GOOD2)})))
    assert (proc.returncode, proc.stdout) == (0, "valid: 2 agents, 4 steps\n")


def test_cli_vanish(tmp_path: Path) -> None:
    res = result({1: plan(GOOD1[:3]), 2: plan(GOOD2[:3])})
    inst, out = files(tmp_path, BASE, res)
    assert run_cli(inst, out).returncode == 1
    proc = run_cli(inst, out, "--on-goal", "vanish")
    assert (proc.returncode, proc.stdout) == (0, "valid: 2 agents, 2 steps\n")


def test_cli_several_instance_files(tmp_path: Path) -> None:
    inst, out = files(tmp_path, BASE, result({1: plan(GOOD1), 2: plan(GOOD2, start=2)}))
    more = tmp_path / "events.lp"
    more.write_text("join(2,2).\n")
    proc = run_cli(inst, str(more), out, "--horizon", "relative")
    assert (proc.returncode, proc.stdout) == (0, "valid: 2 agents, 6 steps\n")


def test_cli_violations(tmp_path: Path) -> None:
    proc = run_cli(*files(tmp_path, BASE, result({1: plan(GOOD1)})))
    assert (proc.returncode, proc.stdout) == (1, "agent 2: no plan, and not named unplaced/1 or unreachable/1\n")


def test_cli_invalid_instance(tmp_path: Path) -> None:
    proc = run_cli(*files(tmp_path, BASE + "start(3,(9,9)).\n", result({})))
    assert proc.returncode == EXIT_INVALID
    assert proc.stderr.startswith("dmapf-validate: invalid input: start(3,(9,9)): unknown agent 3")
    assert proc.stdout == ""


def test_cli_missing_result(tmp_path: Path) -> None:
    inst, _out = files(tmp_path, BASE, result({}))
    proc = run_cli(inst, str(tmp_path / "nowhere.lp"))
    assert proc.returncode == EXIT_INVALID
    assert proc.stderr.startswith("dmapf-validate: invalid input: cannot read result file")


def test_cli_needs_instance_and_result(tmp_path: Path) -> None:
    assert run_cli(str(tmp_path / "only.lp")).returncode == 2
    proc = run_cli("--help")
    assert proc.returncode == 0 and "--on-goal" in proc.stdout and "RESULT" in proc.stdout


# -- the facts of a result file (issue 19, class 10) ------------------------------------

#: the valid result of :data:`BASE` as the text of a result file
VALID = result({1: plan(GOOD1), 2: plan(GOOD2)}).text()
#: metrics that agree with :data:`VALID` (2+2 moves, costs 2+2, last arrival at t=2)
METRICS = ("metric(agents,2). metric(changed,0). metric(unplaced,0). metric(moves,4). metric(soc,4). "
           "metric(soc_lb,4). metric(makespan,2). metric(rerouted,0). metric(delayed,0).\n")


def check_text(tmp_path: Path, text: str, extra: str = "", **kwargs) -> list:
    """Validate the result text ``text`` (read as a file is) against :data:`BASE` plus ``extra``."""
    return validate(instance(tmp_path, BASE + extra), parse(text), **kwargs)


def test_text_valid(tmp_path: Path) -> None:
    assert check_text(tmp_path, VALID) == []


def test_text_with_comments_and_metrics_is_valid(tmp_path: Path) -> None:
    text = "% a result\n" + VALID + "%* the metrics\n *%\n" + METRICS + 'meta(version,"0.1.0").\n'
    assert check_text(tmp_path, text) == []


def test_the_same_fact_twice_is_harmless(tmp_path: Path) -> None:
    assert check_text(tmp_path, VALID + "plan(1,4,(2,0)). status(solved).\n") == []


def test_two_vertices_at_one_time(tmp_path: Path) -> None:
    assert check_text(tmp_path, VALID + "plan(1,4,(1,0)).\n") == [
        "plan(1,4,(1,0)): agent 1 is on two vertices at t=4 (plan(1,4,(2,0)) too)"]


def test_two_vertices_at_one_time_read_first(tmp_path: Path) -> None:
    # the second vertex comes first in the file: the reader keeps the first, so
    # the plan also jumps; the duplicate is named either way
    assert check_text(tmp_path, "plan(1,2,(0,2)).\n" + VALID) == [
        "plan(1,2,(2,0)): agent 1 is on two vertices at t=2 (plan(1,2,(0,2)) too)",
        "agent 1: jump from (1,0) to (0,2) at t=2",
        "agent 1: jump from (0,2) to (2,0) at t=3",
    ]


def test_status_interrupted_is_legal(tmp_path: Path) -> None:
    assert check_text(tmp_path, VALID.replace("status(solved)", "status(interrupted)")) == []


@pytest.mark.parametrize("status", ["maybe", "unsat", "solved(1)", '"solved"', "1", "(solved,)"])
def test_status_values(tmp_path: Path, status: str) -> None:
    problems = check_text(tmp_path, VALID.replace("status(solved)", f"status({status})"))
    assert problems == [f"status({status}): the status {status} is not one of solved, unsolved, interrupted"]


def test_two_statuses(tmp_path: Path) -> None:
    assert check_text(tmp_path, VALID + "status(unsolved).\n") == [
        "status(unsolved): a second status/1 fact (status(solved) too)"]


def test_no_status_in_a_file(tmp_path: Path) -> None:
    assert check_text(tmp_path, VALID.replace("status(solved).\n", "")) == ["the result has no status/1 fact"]


def test_empty_file(tmp_path: Path) -> None:
    assert check_text(tmp_path, "") == ["the result has no status/1 fact",
                                        "agent 1: no plan, and not named unplaced/1 or unreachable/1",
                                        "agent 2: no plan, and not named unplaced/1 or unreachable/1"]


def test_unsolved_names_an_unplaced_agent(tmp_path: Path) -> None:
    text = result({1: plan(GOOD1)}, status="unsolved", unplaced=[Number(2)]).text()
    assert check_text(tmp_path, text) == []


def test_solved_with_an_unplaced_agent(tmp_path: Path) -> None:
    text = result({1: plan(GOOD1)}, unplaced=[Number(2)]).text()
    assert check_text(tmp_path, text) == ["agent 2: unplaced/1 is given, but the result has status(solved)"]


def test_solved_with_an_unreachable_agent(tmp_path: Path) -> None:
    text = result({1: plan(GOOD1), 2: plan(GOOD2[:2])}, unreachable=[Number(2)]).text()
    assert check_text(tmp_path, text, "block((2,2),1).\n") == [
        "agent 2: unreachable/1 is given, but the result has status(solved)"]


def test_unsolved_naming_nobody(tmp_path: Path) -> None:
    text = VALID.replace("status(solved)", "status(unsolved)")
    assert check_text(tmp_path, text) == ["status(unsolved), but no agent is named unplaced/1 or unreachable/1"]


def test_unsolved_with_an_agent_neither_planned_nor_named(tmp_path: Path) -> None:
    inst = instance(tmp_path, BASE)
    assert validate(inst, result({}, status="unsolved", unplaced=[Number(1)])) == [
        "agent 2: no plan, and not named unplaced/1 or unreachable/1"]


def test_unsolved_with_an_incomplete_plan_not_named(tmp_path: Path) -> None:
    # a kept plan must be complete under any status; only unreachable ones stop early
    inst = instance(tmp_path, BASE)
    res = result({1: plan(GOOD1[:3]), 2: plan(GOOD2)}, status="unsolved", unplaced=[Number(2)])
    assert validate(inst, res) == ["agent 1: missing steps at t=3..4", "agent 2: unplaced but has a plan"]


def test_interrupted_with_an_agent_neither_planned_nor_named(tmp_path: Path) -> None:
    inst = instance(tmp_path, BASE)
    assert validate(inst, result({1: plan(GOOD1)}, status="interrupted")) == [
        "agent 2: no plan, and not named unplaced/1 or unreachable/1"]


def test_interrupted_naming_the_unplanned(tmp_path: Path) -> None:
    inst = instance(tmp_path, BASE)
    assert validate(inst, result({1: plan(GOOD1)}, status="interrupted", unplaced=[Number(2)])) == []


def test_both_unplaced_and_unreachable(tmp_path: Path) -> None:
    inst = instance(tmp_path, BASE)
    res = result({1: plan(GOOD1)}, status="unsolved", unplaced=[Number(2)], unreachable=[Number(2)])
    assert validate(inst, res) == ["agent 2: both unplaced/1 and unreachable/1 are given"]


def test_unreachable_without_a_plan(tmp_path: Path) -> None:
    # a joining agent whose goal is unreachable never gets a plan
    inst = instance(tmp_path, BASE + "join(2,2).\n")
    assert validate(inst, result({1: plan(GOOD1)}, status="unsolved", unreachable=[Number(2)])) == []


def test_unreachable_with_a_complete_plan(tmp_path: Path) -> None:
    inst = instance(tmp_path, BASE + "block((2,2),4).\n")
    res = result({1: plan(GOOD1), 2: plan(GOOD2)}, status="unsolved", unreachable=[Number(2)])
    assert validate(inst, res) == ["agent 2: unreachable, but its plan covers t=0..4 and meets its goal"]


def test_unreachable_plan_ending_at_no_event_time(tmp_path: Path) -> None:
    inst = instance(tmp_path, BASE + "block((2,2),3).\n")
    res = result({1: plan(GOOD1), 2: plan(GOOD2[:3])}, status="unsolved", unreachable=[Number(2)])
    assert validate(inst, res) == [
        "agent 2: unreachable, but its plan ends at t=2, which is no event time "
        "(it stops where it stood at an event)"]


def test_unreachable_plan_with_a_gap(tmp_path: Path) -> None:
    inst = instance(tmp_path, BASE + "block((2,2),2).\n")
    res = result({1: plan(GOOD1), 2: {0: xy(0, 2), 2: xy(1, 2)}}, status="unsolved", unreachable=[Number(2)])
    assert validate(inst, res) == ["agent 2: missing step at t=1 (an unreachable agent's plan has no gaps)"]


def test_unreachable_plan_before_its_join(tmp_path: Path) -> None:
    inst = instance(tmp_path, BASE + "join(2,1). block((2,2),2).\n")
    res = result({1: plan(GOOD1), 2: plan([(0, 2), (0, 2), (1, 2)])}, status="unsolved", unreachable=[Number(2)])
    assert validate(inst, res) == ["agent 2: extra step at t=0 outside its interval t=1..4"]


def test_unplaced_agent_with_plan_facts_in_a_file(tmp_path: Path) -> None:
    text = VALID.replace("status(solved)", "status(unsolved)") + "unplaced(2).\n"
    assert check_text(tmp_path, text) == ["agent 2: unplaced but has a plan"]


def test_plan_of_an_unknown_agent_in_a_file(tmp_path: Path) -> None:
    assert check_text(tmp_path, VALID + "plan(5,4,(1,1)).\n") == ["agent 5: not an agent of the instance"]


@pytest.mark.parametrize("time", ["a", '"4"', "(4,)", "f(4)"])
def test_plan_time_not_an_integer(tmp_path: Path, time: str) -> None:
    assert check_text(tmp_path, VALID + f"plan(1,{time},(2,0)).\n") == [
        f"plan(1,{time},(2,0)): the time {time} is not an integer"]


def test_plan_time_negative(tmp_path: Path) -> None:
    assert check_text(tmp_path, VALID + "plan(1,-1,(0,0)).\n") == [
        "agent 1: extra step at t=-1 outside its interval t=0..4"]


def test_plan_time_beyond_the_horizon_in_a_file(tmp_path: Path) -> None:
    assert check_text(tmp_path, VALID + "plan(2,7,(2,2)).\n") == ["agent 2: step at t=7 beyond the makespan (t=4)"]


def test_changed_of_an_unknown_agent(tmp_path: Path) -> None:
    assert check_text(tmp_path, VALID + "changed(7).\n") == ["agent 7: not an agent of the instance"]


def test_changed_of_a_new_agent_with_a_plan(tmp_path: Path) -> None:
    # whether a new agent's plan changed at an event cannot be seen without the history
    assert check_text(tmp_path, VALID + "changed(1).\n") == []


def test_changed_of_an_agent_without_plan_or_path(tmp_path: Path) -> None:
    inst = instance(tmp_path, BASE)
    res = result({1: plan(GOOD1)}, changed=[2], status="unsolved", unplaced=[Number(2)])
    assert validate(inst, res) == ["agent 2: changed/1 is given, but it has neither a plan nor an existing path"]


def test_unknown_facts(tmp_path: Path) -> None:
    contract = ("plan/3, status/1, changed/1, unplaced/1, unreachable/1, stopped/1, entered/2, event_result/4, "
                "metric/2, meta/2")
    assert check_text(tmp_path, VALID + "foo(1). plan(1,2). status. metric(soc).\n") == [
        f"{fact}: not a fact of the result contract ({contract})"
        for fact in ("foo(1)", "plan(1,2)", "status", "metric(soc)")]


def test_event_result_valid(tmp_path: Path) -> None:
    text = VALID + "event_result(0,solved,0,3).\n"
    assert check_text(tmp_path, text) == []
    assert check_text(tmp_path, text + "event_result(2,solved,0,1).\n", "block((1,1),2).\n") == []


@pytest.mark.parametrize("fact, problem", [
    ("event_result(0,solved,a,3)", "the number of changed agents a is not an integer"),
    ("event_result(x,solved,0,3)", "the time x is not an integer"),
    ("event_result(0,solved,0,\"3\")", "the time in ms \"3\" is not an integer"),
    ("event_result(0,maybe,0,3)", "the status maybe is not one of solved, unsolved, interrupted"),
    ("event_result(0,\"solved\",0,3)", "the status \"solved\" is not one of solved, unsolved, interrupted"),
    ("event_result(0,solved,-1,3)", "a negative count"),
    ("event_result(3,solved,0,3)", "t=3 is not an event time of the instance"),
    ("event_result(0,unsolved,0,3)", "the event was unsolved, but the result has status(solved)"),
    ("event_result(0,interrupted,0,3)", "the event was interrupted, but the result has status(solved)"),
])
def test_event_result_invalid(tmp_path: Path, fact: str, problem: str) -> None:
    assert check_text(tmp_path, VALID + fact + ".\n") == [f"{fact}: {problem}"]


def test_two_event_results_at_one_time(tmp_path: Path) -> None:
    assert check_text(tmp_path, VALID + "event_result(0,solved,0,3). event_result(0,solved,0,4).\n") == [
        "event_result(0,solved,0,3): 2 event_result/4 facts for t=0",
        "event_result(0,solved,0,4): 2 event_result/4 facts for t=0"]


def test_unsolved_event_in_an_unsolved_result(tmp_path: Path) -> None:
    text = result({1: plan(GOOD1)}, status="unsolved", unplaced=[Number(2)]).text()
    assert check_text(tmp_path, text + "event_result(0,unsolved,0,3).\n") == []


@pytest.mark.parametrize("fact, problem", [
    ("metric(soc,a)", "the value a is not an integer"),
    ("metric(soc,\"4\")", "the value \"4\" is not an integer"),
    ("metric(1,4)", "the name 1 is not a constant"),
    ("metric(time_ms,-1)", "a negative value"),
    ("metric(agents,3)", "the result has 2"),
    ("metric(changed,1)", "the result has 0"),
    ("metric(unplaced,1)", "the result has 0"),
    ("metric(moves,5)", "the result has 4"),
    ("metric(soc,5)", "the result has 4"),
    ("metric(makespan,4)", "the result has 2"),
    ("metric(rerouted,1)", "not metric(rerouted,1) + metric(delayed,0)"),
    ("meta(version,1)", "the value 1 is not a string"),
    ("meta(\"version\",\"1\")", "the key \"version\" is not a constant, option(NAME) or clingo(\"NAME\")"),
    ("meta(option(1),\"1\")", "the key option(1) is not a constant, option(NAME) or clingo(\"NAME\")"),
])
def test_metric_and_meta_invalid(tmp_path: Path, fact: str, problem: str) -> None:
    name = fact.split("(")[1].split(",")[0]
    text = VALID + "\n".join(m for m in METRICS.split(" ") if not m.startswith(f"metric({name},")) + f"{fact}.\n"
    problems = check_text(tmp_path, text)
    if name == "rerouted":
        assert problems == [f"metric(changed,0): {problem}"]
    elif name == "changed":
        assert problems == [f"{fact}: {problem}", "metric(changed,1): not metric(rerouted,0) + metric(delayed,0)"]
    else:
        assert problems == [f"{fact}: {problem}"]


def test_soc_lb_is_not_bounded_by_soc(tmp_path: Path) -> None:
    # as defined, soc_lb counts the time until an agent is replanned even if it stood at its goal
    text = VALID + METRICS.replace("metric(soc_lb,4)", "metric(soc_lb,9)")
    assert check_text(tmp_path, text) == []


def test_two_values_of_a_metric_or_meta(tmp_path: Path) -> None:
    text = VALID + 'metric(solve_calls,4). metric(solve_calls,5). meta(strategy,"a"). meta(strategy,"b").\n'
    assert check_text(tmp_path, text) == [
        "metric(solve_calls,5): a second value of metric solve_calls (metric(solve_calls,4) too)",
        'meta(strategy,"b"): a second value of meta strategy (meta(strategy,"a") too)']


def test_metrics_of_an_unsolved_result(tmp_path: Path) -> None:
    text = result({1: plan(GOOD1)}, status="unsolved", unplaced=[Number(2)],
                  metrics={"agents": 2, "unplaced": 1, "moves": 2, "soc": 2, "makespan": 2}).text()
    assert check_text(tmp_path, text) == []


def test_metrics_of_leaving_and_vanishing_agents(tmp_path: Path) -> None:
    # a leaving agent has no cost; under vanish an agent arrives at its last step
    metrics = {"moves": 3, "soc": 2, "makespan": 2}
    text = result({1: plan([(0, 0), (0, 1)]), 2: plan(GOOD2[:3])}, metrics=metrics).text()
    assert check_text(tmp_path, text, "leave(1,1).\n", on_goal="vanish") == []


# -- the reader: only ground facts ------------------------------------------------------------

@pytest.mark.parametrize("text", [
    "plan(1,0..4,(0,0)).", "plan(1,T,(0,0)) :- T=0.", "p :- q.", ":- p.", "#include \"inst.lp\".",
    "#script (python)\nprint(1)\n#end.", "plan(1,(0;1),(0,0)).", "plan(1,1+1,(0,0)).", "plan(X,0,(0,0)).",
    "-status(solved).", "not status(solved).", "status(solved)", "status(solved", "status(solved)).",
    "p(99999999999).", "p(-2147483649).", "p(1,).", "\"a\".", "1.", "(1,2).", "p(\"a\nb\").", "%* open",
    "{ p }.", "p(" * 150 + ")" * 150 + ".", "status(solved). #show plan/3.", "p(007).", "p(1a).", "p(a-b).",
])
def test_reader_refuses_what_is_not_a_ground_fact(text: str) -> None:
    with pytest.raises(ResultSyntaxError):
        parse(text)


def test_reader_reads_what_symbols_print() -> None:
    res = Result(plans={Number(1): {0: xy(0, -1), 1: Function("v", [Function("", [Number(1)]), String("x")])}},
                 meta={"options": 'a "b" \\ c\nd %x é\t'}, events=[(0, "solved", 0, 5)], metrics={"soc": 3},
                 status="interrupted", unplaced=[Function("", [])], changed={Function("b'_")})
    again = parse(res.text())
    assert again == res and again.facts == res.symbols()


def test_reader_with_comments_spaces_and_parentheses() -> None:
    res = parse("% head\n plan( 1 , 0 , ( 0 , 0 ) ) . %* a\nblock *% plan(1,1,((1,0))).\r\nstatus(solved).\n")
    assert res.plans == {Number(1): {0: xy(0, 0), 1: xy(1, 0)}} and res.status == "solved"


def test_reader_names_the_line() -> None:
    with pytest.raises(ResultSyntaxError) as err:
        parse("status(solved).\n\nplan(1,0..4,(0,0)).\n", "r.lp")
    assert str(err.value) == "r.lp:3: expected ',' or ')', got '..4,(0,0)).'"


def test_reader_keeps_the_first_of_two_vertices() -> None:
    res = parse("plan(1,0,(0,0)). plan(1,0,(1,0)). status(solved). status(unsolved).")
    assert res.plans == {Number(1): {0: xy(0, 0)}} and res.status == "solved" and len(res.facts) == 4


@pytest.mark.parametrize("data, message", [
    (b"\xef\xbb\xbfstatus(solved).", "f.lp: starts with a UTF-8 byte order mark (BOM); save it without one"),
    (b"status(solved).\nmeta(a,\"\xff\").", "f.lp: invalid UTF-8 at line 2 (byte 24: b'\\xff', invalid start byte)"),
    (b"status(solved).\xc3", "f.lp: invalid UTF-8 at line 1 (byte 15: b'\\xc3', unexpected end of data)"),
])
def test_decode_refuses_bom_and_invalid_utf8(data: bytes, message: str) -> None:
    with pytest.raises(ResultSyntaxError) as err:
        decode(data, "f.lp")
    assert str(err.value) == message


# -- the command line on hostile files (issue 19, class 7) ------------------------------------

def write_bytes(tmp_path: Path, name: str, data: bytes) -> str:
    """Write ``data`` to ``tmp_path/name``; its path."""
    path = tmp_path / name
    path.write_bytes(data)
    return str(path)


def assert_invalid_input(proc: subprocess.CompletedProcess, message: str) -> None:
    """Exit 65, nothing on stdout, and exactly one line on stderr: the prefix and ``message``."""
    assert (proc.returncode, proc.stdout) == (EXIT_INVALID, "")
    assert proc.stderr == f"dmapf-validate: invalid input: {message}\n"


def test_cli_result_with_bom(tmp_path: Path) -> None:
    inst = write_bytes(tmp_path, "inst.lp", BASE.encode())
    out = write_bytes(tmp_path, "r.lp", b"\xef\xbb\xbf" + VALID.encode())
    assert_invalid_input(run_cli(inst, out), f"{out}: starts with a UTF-8 byte order mark (BOM); save it without one")


def test_cli_result_with_invalid_utf8(tmp_path: Path) -> None:
    inst = write_bytes(tmp_path, "inst.lp", BASE.encode())
    out = write_bytes(tmp_path, "r.lp", VALID.encode() + b'meta(version,"\xff\xfe").\n')
    line = VALID.count("\n") + 1
    assert_invalid_input(run_cli(inst, out), f"{out}: invalid UTF-8 at line {line} (byte {len(VALID) + 14}: "
                                             "b'\\xff', invalid start byte)")


@pytest.mark.parametrize("data, message", [
    (b"\xef\xbb\xbf" + BASE.encode(), "starts with a UTF-8 byte order mark (BOM); save it without one"),
    (BASE.encode() + b'vertex("\xff").\n',
     f"invalid UTF-8 at line 6 (byte {len(BASE) + 8}: b'\\xff', invalid start byte)"),
    (BASE.encode() + b"\xc3(\n", f"invalid UTF-8 at line 6 (byte {len(BASE)}: b'\\xc3', invalid continuation byte)"),
], ids=["bom", "in-a-string", "bare"])
def test_cli_instance_not_utf8(tmp_path: Path, data: bytes, message: str) -> None:
    inst = write_bytes(tmp_path, "inst.lp", data)
    out = write_bytes(tmp_path, "r.lp", VALID.encode())
    assert_invalid_input(run_cli(inst, out), f"{inst}: {message}")


def test_cli_result_not_ground_facts(tmp_path: Path) -> None:
    inst = write_bytes(tmp_path, "inst.lp", BASE.encode())
    out = write_bytes(tmp_path, "r.lp", (VALID + "plan(1,T,(0,0)) :- T=5.\n").encode())
    line = VALID.count("\n") + 1
    assert_invalid_input(run_cli(inst, out), f"{out}:{line}: unexpected character, got 'T,(0,0)) :- T=5.' "
                                             "(a result holds only ground facts)")


def test_cli_result_with_include_is_not_followed(tmp_path: Path) -> None:
    inst = write_bytes(tmp_path, "inst.lp", BASE.encode())
    out = write_bytes(tmp_path, "r.lp", b'meta(a,"%"). #include "inst.lp".\n')
    assert_invalid_input(run_cli(inst, out), f"{out}:1: unexpected character, got '#include \"inst.lp\".' "
                                             "(a result holds only ground facts)")


def test_cli_two_vertices_at_one_time(tmp_path: Path) -> None:
    inst = write_bytes(tmp_path, "inst.lp", BASE.encode())
    out = write_bytes(tmp_path, "r.lp", (VALID + "plan(2,4,(1,2)).\n").encode())
    proc = run_cli(inst, out)
    assert (proc.returncode, proc.stdout, proc.stderr) == (
        1, "plan(2,4,(1,2)): agent 2 is on two vertices at t=4 (plan(2,4,(2,2)) too)\n", "")


def test_cli_status_maybe(tmp_path: Path) -> None:
    inst = write_bytes(tmp_path, "inst.lp", BASE.encode())
    out = write_bytes(tmp_path, "r.lp", VALID.replace("solved", "maybe").encode())
    proc = run_cli(inst, out)
    assert (proc.returncode, proc.stdout) == (1, "status(maybe): the status maybe is not one of solved, unsolved, "
                                                 "interrupted\n")


def test_cli_instance_from_a_pipe(tmp_path: Path) -> None:
    out = write_bytes(tmp_path, "r.lp", VALID.encode())
    proc = run_cli("/dev/stdin", out, stdin=BASE)
    assert (proc.returncode, proc.stdout, proc.stderr) == (0, "valid: 2 agents, 4 steps\n", "")


def test_cli_instance_from_a_pipe_names_it(tmp_path: Path) -> None:
    out = write_bytes(tmp_path, "r.lp", VALID.encode())
    proc = run_cli("/dev/stdin", out, stdin=BASE + "start(3,(9,9)).\n")
    assert proc.returncode == EXIT_INVALID
    assert proc.stderr.startswith("dmapf-validate: invalid input: start(3,(9,9)): unknown agent 3")
    assert "/dev/stdin:6" in proc.stderr and "dmapf-validate-" not in proc.stderr


def test_cli_result_from_a_pipe(tmp_path: Path) -> None:
    inst = write_bytes(tmp_path, "inst.lp", BASE.encode())
    proc = run_cli(inst, "/dev/stdin", stdin=VALID)
    assert (proc.returncode, proc.stdout, proc.stderr) == (0, "valid: 2 agents, 4 steps\n", "")


@pytest.mark.parametrize("which", ["instance", "result"])
def test_cli_file_too_large(tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture,
                            which: str) -> None:
    small = "grid(1,1). agent(1). start(1,(0,0)). goal(1,(0,0)). makespan(0).\n"
    monkeypatch.setattr(result_mod, "MAX_BYTES", len(small))
    inst = write_bytes(tmp_path, "inst.lp", (BASE if which == "instance" else small).encode())
    out = write_bytes(tmp_path, "r.lp", VALID.encode())
    with pytest.raises(SystemExit) as code:
        validate_main([inst, out])
    big = inst if which == "instance" else out
    assert code.value.code == EXIT_INVALID
    assert capsys.readouterr().err == (f"dmapf-validate: invalid input: {big}: more than {len(small)} bytes, "
                                       "the most a facts file may hold\n")


def test_file_at_the_size_bound_is_read(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(result_mod, "MAX_BYTES", len(VALID))
    assert result_mod.read(write_bytes(tmp_path, "r.lp", VALID.encode())).status == "solved"


def test_cli_result_is_a_directory(tmp_path: Path) -> None:
    inst = write_bytes(tmp_path, "inst.lp", BASE.encode())
    assert_invalid_input(run_cli(inst, str(tmp_path)), f"cannot read result file {tmp_path}: Is a directory")


# -- mutations of valid results (hypothesis) -----------------------------------------------

#: small instances with the options dmapf solves them under: solved, with events, existing
#: paths, an unplaced and an unreachable agent, vanish, relative horizon
MUTATION_BASES: Dict[str, Tuple[str, Dict[str, str]]] = {
    "plain": (grid_text(3, 3, {1: ((0, 0), (2, 2)), 2: ((2, 0), (0, 2)), 3: ((0, 2), (2, 0))}, 6), {}),
    "join": (grid_text(4, 4, {1: ((0, 0), (3, 3)), 2: ((3, 0), (0, 3)), 3: ((0, 3), (3, 0))}, 10,
                       extra="join(3,2)."), {}),  # robust: nobody can be on (0,3) at t=2
    "paths": (grid_text(4, 2, {1: ((0, 0), (3, 0)), 2: ((3, 1), (0, 1))}, 7,
                        paths={1: {t: f"({t},0)" for t in range(4)}, 2: {t: f"({3 - t},1)" for t in range(4)}},
                        extra="retarget(1,(2,1),3). block((1,0),4)."), {}),
    "unplaced": (grid_text(3, 2, {1: ((0, 0), (1, 0)), 2: ((1, 0), (2, 0))}, 5, extra="join(2,2)."), {}),
    "unreachable": (grid_text(4, 3, {1: ((0, 0), (3, 0)), 2: ((0, 2), (3, 2))}, 8, extra="block((3,0),2)."), {}),
    "vanish": (grid_text(4, 3, {1: ((0, 0), (3, 0)), 2: ((0, 0), (3, 0)), 3: ((3, 2), (0, 2))}, 12,
                         extra="join(2,2). leave(3,4)."), {"on_goal": "vanish"}),
    "relative": (grid_text(4, 3, {1: ((0, 0), (3, 2)), 2: ((3, 2), (0, 0))}, 6, extra="join(2,4)."),
                 {"horizon": "relative"}),
}


class Base(NamedTuple):
    """A valid result of dmapf as a file would hold it."""

    inst: Instance
    opts: Dict[str, str]
    res: Result


@functools.lru_cache(maxsize=None)
def mutation_base(name: str) -> Base:
    """Solve a :data:`MUTATION_BASES` instance with dmapf and read its result back from text."""
    text, opts = MUTATION_BASES[name]
    res, _code = solve_and_validate(text, **opts)
    return Base(load_text(text), opts, parse(res.text()))


@pytest.mark.parametrize("name", sorted(MUTATION_BASES))
def test_mutation_bases_are_valid_files(name: str) -> None:
    base = mutation_base(name)
    expected = {"unplaced": "unsolved", "unreachable": "unsolved"}.get(name, "solved")
    assert base.res.status == expected
    assert validate(base.inst, base.res, **base.opts) == []


Facts = List[Symbol]
#: a mutation: from a base, its facts and a draw function, the mutated facts and a text every
#: rejection must contain; ``None`` if it does not apply to the base
Mutation = Callable[[Base, Facts, Callable], Optional[Tuple[Facts, str]]]


def fact(name: str, *args: object) -> Symbol:
    """A fact with integer, string-named-constant or symbol arguments."""
    def term(arg: object) -> Symbol:
        if isinstance(arg, int):
            return Number(arg)
        return Function(arg) if isinstance(arg, str) else arg  # type: ignore[return-value]
    return Function(name, [term(a) for a in args])


def steps(res: Result) -> List[Tuple[Symbol, int, Symbol]]:
    """Every ``(agent, time, vertex)`` of the plans, in order."""
    return [(a, t, v) for a in sorted(res.plans) for t, v in sorted(res.plans[a].items())]


def complete_agents(base: Base) -> List[Symbol]:
    """The agents with a plan that are named neither unplaced nor unreachable."""
    return [a for a in sorted(base.res.plans) if a not in base.res.unplaced and a not in base.res.unreachable]


def insert(facts: Facts, new: Symbol, draw: Callable) -> Facts:
    """``facts`` with ``new`` at a drawn position."""
    at = draw(st.integers(0, len(facts)))
    return facts[:at] + [new] + facts[at:]


def replace(facts: Facts, old: Symbol, new: Optional[Symbol]) -> Facts:
    """``facts`` with ``old`` replaced by ``new`` (or removed)."""
    return [new if f == old else f for f in facts if f != old or new is not None]


def m_second_vertex(base: Base, facts: Facts, draw: Callable) -> Optional[Tuple[Facts, str]]:
    """A second plan/3 fact for an agent and time, with another vertex (or a non-vertex)."""
    agent, time, vertex = draw(st.sampled_from(steps(base.res)))
    other = draw(st.sampled_from([v for v in base.inst.vertices if v != vertex] + [Function("nowhere")]))
    return insert(facts, fact("plan", agent, time, other), draw), "is on two vertices"


def m_drop_middle(base: Base, facts: Facts, draw: Callable) -> Optional[Tuple[Facts, str]]:
    """Drop a step strictly inside a plan."""
    inner = [(a, t, v) for a, t, v in steps(base.res) if min(base.res.plans[a]) < t < max(base.res.plans[a])]
    if not inner:
        return None
    agent, time, vertex = draw(st.sampled_from(inner))
    return replace(facts, fact("plan", agent, time, vertex), None), f"missing step at t={time}"


def m_drop_last(base: Base, facts: Facts, draw: Callable) -> Optional[Tuple[Facts, str]]:
    """Drop the last step of a complete plan (it must reach its goal at the end of its presence)."""
    agent = draw(st.sampled_from(complete_agents(base)))
    time = max(base.res.plans[agent])
    drop = fact("plan", agent, time, base.res.plans[agent][time])
    return replace(facts, drop, None), f"agent {agent}: "


def m_jump(base: Base, facts: Facts, draw: Callable) -> Optional[Tuple[Facts, str]]:
    """Move a step to a vertex that is neither the previous one nor adjacent to it."""
    inst, plans = base.inst, base.res.plans
    moves = [(a, t, v, w) for a, t, v in steps(base.res) if t - 1 in plans[a]
             for w in inst.vertices if w != plans[a][t - 1] and not inst.has_edge(plans[a][t - 1], w)]
    agent, time, vertex, other = draw(st.sampled_from(moves))
    return (replace(facts, fact("plan", agent, time, vertex), fact("plan", agent, time, other)),
            f"jump from {plans[agent][time - 1]} to {other} at t={time}")


def m_wrong_start(base: Base, facts: Facts, draw: Callable) -> Optional[Tuple[Facts, str]]:
    """Move an agent's first step off its start."""
    agent = draw(st.sampled_from(sorted(base.res.plans)))
    time = min(base.res.plans[agent])
    other = draw(st.sampled_from([v for v in base.inst.vertices if v != base.inst.start[agent]]))
    old = fact("plan", agent, time, base.res.plans[agent][time])
    return replace(facts, old, fact("plan", agent, time, other)), f"not at its start {base.inst.start[agent]}"


def m_vertex_conflict(base: Base, facts: Facts, draw: Callable) -> Optional[Tuple[Facts, str]]:
    """Put an agent on the vertex another agent occupies at that time."""
    plans = base.res.plans
    pairs = [(a, b, t) for a in plans for b in plans if a != b for t in plans[a] if t in plans[b]]
    if not pairs:
        return None
    a, b, time = draw(st.sampled_from(sorted(pairs)))
    old = fact("plan", b, time, plans[b][time])
    return replace(facts, old, fact("plan", b, time, plans[a][time])), f"vertex conflict"


def m_second_status(base: Base, facts: Facts, draw: Callable) -> Optional[Tuple[Facts, str]]:
    """Add a second, different status/1 fact."""
    status = draw(st.sampled_from([s for s in STATUSES if s != base.res.status]))
    return insert(facts, fact("status", status), draw), "a second status/1 fact"


def m_flip_status(base: Base, facts: Facts, draw: Callable) -> Optional[Tuple[Facts, str]]:
    """solved becomes unsolved (no agent is named) and unsolved becomes solved (some are)."""
    now = base.res.status
    new = "unsolved" if now == "solved" else "solved"
    return replace(facts, fact("status", now), fact("status", new)), "status"


def m_bad_status(base: Base, facts: Facts, draw: Callable) -> Optional[Tuple[Facts, str]]:
    """A status/1 value outside solved/unsolved/interrupted."""
    value = draw(st.sampled_from([Function("maybe"), Function("unsat"), String("solved"), Number(1),
                                  Function("solved", [Number(1)])]))
    return replace(facts, fact("status", base.res.status), Function("status", [value])), "is not one of"


def m_drop_status(base: Base, facts: Facts, draw: Callable) -> Optional[Tuple[Facts, str]]:
    """Remove the status/1 fact."""
    return replace(facts, fact("status", base.res.status), None), "no status/1 fact"


def m_name_planned(base: Base, facts: Facts, draw: Callable) -> Optional[Tuple[Facts, str]]:
    """Name an agent with a complete plan unplaced or unreachable."""
    agent = draw(st.sampled_from(complete_agents(base)))
    what = draw(st.sampled_from(["unplaced", "unreachable"]))
    return insert(facts, fact(what, agent), draw), f"agent {agent}: "


def m_unknown_agent(base: Base, facts: Facts, draw: Callable) -> Optional[Tuple[Facts, str]]:
    """A plan/changed/unplaced/unreachable fact of an agent the instance does not have."""
    what = draw(st.sampled_from(["plan", "changed", "unplaced", "unreachable"]))
    agent = draw(st.sampled_from([Number(99), Function("ghost"), Function("", [Number(1)])]))
    new = fact("plan", agent, 0, base.inst.vertices[0]) if what == "plan" else fact(what, agent)
    return insert(facts, new, draw), f"agent {agent}: not an agent of the instance"


def m_bad_time(base: Base, facts: Facts, draw: Callable) -> Optional[Tuple[Facts, str]]:
    """A plan/3 fact whose time is not an integer, negative, or beyond the horizon."""
    agent, time, vertex = draw(st.sampled_from(steps(base.res)))
    limit = base.inst.makespan + (base.inst.join_time(agent) if base.opts.get("horizon") == "relative" else 0)
    kind = draw(st.sampled_from(["name", "string", "tuple", "negative", "late"]))
    if kind in ("negative", "late"):
        new_time = -draw(st.integers(1, 5)) if kind == "negative" else limit + draw(st.integers(1, 5))
        return insert(facts, fact("plan", agent, new_time, vertex), draw), f"agent {agent}: "
    bad = {"name": Function("t"), "string": String(str(time)), "tuple": Function("", [Number(time)])}[kind]
    return insert(facts, Function("plan", [agent, bad, vertex]), draw), "is not an integer"


def m_bad_event(base: Base, facts: Facts, draw: Callable) -> Optional[Tuple[Facts, str]]:
    """A malformed event_result/4, one at a non-event time, or a second one for a time."""
    kind = draw(st.sampled_from(["type", "status", "time", "negative", "twice"]))
    t0 = base.res.events[0][0] if base.res.events else 0
    if kind == "type":
        index = draw(st.sampled_from([0, 2, 3]))
        args: List[object] = [t0, "solved", 0, 1]
        args[index] = draw(st.sampled_from([Function("x"), String("1"), Function("", [Number(1)])]))
        return insert(facts, fact("event_result", *args), draw), "is not an integer"
    if kind == "status":
        return insert(facts, fact("event_result", t0, "maybe", 0, 1), draw), "is not one of"
    if kind == "time":
        late = max(event_times(base.inst)) + draw(st.integers(1, 5))
        return insert(facts, fact("event_result", late, "solved", 0, 1), draw), "is not an event time"
    if kind == "negative":
        return insert(facts, fact("event_result", t0, "solved", -1, 1), draw), "a negative count"
    t, status, changed, ms = base.res.events[0]
    return insert(facts, fact("event_result", t, status, changed, ms + 1), draw), "event_result/4 facts for"


def m_bad_metric(base: Base, facts: Facts, draw: Callable) -> Optional[Tuple[Facts, str]]:
    """A countable metric off by some steps, not an integer, or given twice."""
    name = draw(st.sampled_from(["agents", "changed", "unplaced", "moves", "soc", "makespan"]))
    value = base.res.metrics[name]
    kind = draw(st.sampled_from(["off", "type", "twice"]))
    old = fact("metric", name, value)
    if kind == "off":
        return replace(facts, old, fact("metric", name, value + draw(st.sampled_from([-2, -1, 1, 3])))), name
    if kind == "type":
        return replace(facts, old, fact("metric", name, String(str(value)))), "is not an integer"
    return insert(facts, fact("metric", name, value + 1), draw), f"a second value of metric {name}"


def m_unknown_fact(base: Base, facts: Facts, draw: Callable) -> Optional[Tuple[Facts, str]]:
    """A fact outside the result contract (unknown predicate, wrong arity, negated)."""
    new = draw(st.sampled_from([fact("foo", 1), fact("plan", 1, 2), fact("status"), fact("at", 1, 0, 0),
                                fact("metric", "soc"), fact("event_result", 0, "solved", 0),
                                Function("status", [Function("solved")], False)]))
    return insert(facts, new, draw), "not a fact of the result contract"


def m_toggle_changed(base: Base, facts: Facts, draw: Callable) -> Optional[Tuple[Facts, str]]:
    """Drop or add changed/1 of an agent with an existing path."""
    agents = [a for a in complete_agents(base) if a in base.inst.paths]
    if not agents:
        return None
    agent = draw(st.sampled_from(agents))
    if agent in base.res.changed:
        return replace(facts, fact("changed", agent), None), "changed/1 is missing"
    return insert(facts, fact("changed", agent), draw), "changed/1 is given"


MUTATIONS: List[Mutation] = [
    m_second_vertex, m_drop_middle, m_drop_last, m_jump, m_wrong_start, m_vertex_conflict, m_second_status,
    m_flip_status, m_bad_status, m_drop_status, m_name_planned, m_unknown_agent, m_bad_time, m_bad_event,
    m_bad_metric, m_unknown_fact, m_toggle_changed,
]
MUTATION_SETTINGS = settings(max_examples=400, deadline=None, derandomize=True, database=None,
                             suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])


@MUTATION_SETTINGS
@given(data=st.data())
def test_every_mutation_that_breaks_the_contract_is_rejected(data: st.DataObject) -> None:
    base = mutation_base(data.draw(st.sampled_from(sorted(MUTATION_BASES)), label="base"))
    mutation = data.draw(st.sampled_from(MUTATIONS), label="mutation")
    mutated = mutation(base, list(base.res.facts), data.draw)
    assume(mutated is not None)
    facts, expected = mutated  # type: ignore[misc]
    # as a printed model's symbols, and as a file's text (which the reader may refuse outright)
    problems = validate(base.inst, from_symbols(facts), **base.opts)
    assert any(expected in p for p in problems), (mutation.__name__, expected, problems)
    text = "".join(f"{f}.\n" for f in facts)
    try:
        assert validate(base.inst, parse(text), **base.opts) == problems
    except ResultSyntaxError:
        assert not all(f.positive for f in facts)


#: characters a hostile edit may insert: the punctuation of ASP and of the result facts
EDIT_CHARS = st.sampled_from(list("(),.-;:%*#\"\\ \n\t0123456789aAzZ_'{}=+&|@~\x00\xff\u00e9\ufeff"))


@MUTATION_SETTINGS
@given(data=st.data())
def test_hostile_edits_give_a_verdict_or_a_syntax_error(data: st.DataObject) -> None:
    """Random character edits of a valid result: a clean syntax error, or a list of problems."""
    base = mutation_base(data.draw(st.sampled_from(sorted(MUTATION_BASES)), label="base"))
    text = base.res.text()
    for _ in range(data.draw(st.integers(1, 4), label="edits")):
        at = data.draw(st.integers(0, len(text)), label="at")
        cut = data.draw(st.integers(0, 3), label="cut")
        text = text[:at] + data.draw(st.text(EDIT_CHARS, max_size=3), label="insert") + text[at + cut:]
    try:
        res = parse(decode(text.encode("utf-8", errors="surrogatepass"), "r.lp"), "r.lp")
    except ResultSyntaxError as err:
        assert str(err).startswith("r.lp") and "\n" not in str(err)
        return
    assert isinstance(validate(base.inst, res, **base.opts), list)


# -- stopped/1: the partial form of a stopped run ----------------------------------------------------

STOP_INST = "grid(4,1). makespan(6). agent(1). start(1,(0,0)). goal(1,(3,0)). block((2,0),3).\n"


@pytest.mark.parametrize("facts, problems", [
    # cut at the block's time: valid under status(interrupted)
    ("plan(1,0,(0,0)). plan(1,1,(1,0)). plan(1,2,(2,0)). plan(1,3,(2,0)). stopped(1). status(interrupted).", []),
    ("plan(1,0,(0,0)). plan(1,1,(1,0)). plan(1,2,(2,0)). plan(1,3,(2,0)). stopped(1). status(solved).",
     ["agent 1: stopped/1 is given, but the result has status(solved), not status(interrupted)"]),
    ("plan(1,0,(0,0)). plan(1,1,(1,0)). plan(1,2,(2,0)). stopped(1). status(interrupted).",
     ["agent 1: stopped, but its plan ends at t=2, which is no event time (it stops where it stood at an event)"]),
    ("plan(1,0,(0,0)). plan(1,1,(1,0)). plan(1,3,(2,0)). stopped(1). status(interrupted).",
     ["agent 1: missing step at t=2 (a stopped agent's plan has no gaps)"]),
    ("stopped(1). unplaced(1). status(interrupted).",
     ["agent 1: stopped/1 with unplaced/1 or unreachable/1",
      "agent 1: stopped/1 is given, but it has no plan (it is unplaced)"]),
    ("plan(1,0,(0,0)). plan(1,1,(1,0)). plan(1,2,(2,0)). plan(1,3,(2,0)). plan(1,4,(2,0)). stopped(1). "
     "status(interrupted).", None),
])
def test_stopped_agents(tmp_path: Path, facts: str, problems) -> None:
    found = validate(instance(tmp_path, STOP_INST), parse(facts + "\n"))
    if problems is None:  # still on the blocked cell after the block: invalid
        assert any("blocked vertex (2,0)" in p for p in found), found
    else:
        assert found == problems
