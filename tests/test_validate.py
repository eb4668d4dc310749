"""Tests of the independent plan checker :mod:`dmapf.validate`."""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path
from typing import Dict, Sequence, Tuple

import pytest
from clingo.symbol import Number, Symbol

from dmapf.instance import EXIT_INVALID, Instance, load, xy
from dmapf.result import Result, write
from dmapf.validate import check_frozen, frozen_until, validate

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

def run_cli(*args: str) -> subprocess.CompletedProcess:
    """Run ``python -m dmapf.validate`` from the repository root."""
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    return subprocess.run([sys.executable, "-m", "dmapf.validate", *args], cwd=ROOT, env=env,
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
