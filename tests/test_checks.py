"""Tests of the semantic input checks :mod:`dmapf.checks`."""
from __future__ import annotations

from pathlib import Path
from typing import Tuple

import pytest

from dmapf.checks import check, path_conflicts
from dmapf.instance import InputError, Instance, load

#: a valid 3x3 instance, one fact per line
BASE = """\
grid(3,3).
agent(1).
agent(2).
start(1,(0,0)).
goal(1,(2,0)).
start(2,(0,2)).
goal(2,(2,2)).
makespan(4).
"""


def instance(tmp_path: Path, text: str) -> Tuple[Instance, Path]:
    """Write ``text`` as an instance file; the loaded instance and its path."""
    path = tmp_path / "inst.lp"
    path.write_text(text)
    return load([str(path)]), path


def location(path: Path, fact: str) -> str:
    """``file:line`` of the line of ``path`` that holds ``fact``."""
    for number, line in enumerate(path.read_text().splitlines(), 1):
        if fact in line:
            return f"{path}:{number}"
    raise AssertionError(f"{fact} not in {path}")


def refused(tmp_path: Path, text: str, **options: object) -> Tuple[str, Path]:
    """The message with which :func:`check` refuses ``text``, and the file."""
    inst, path = instance(tmp_path, text)
    with pytest.raises(InputError) as info:
        check(inst, **options)  # type: ignore[arg-type]
    return str(info.value), path


def assert_refused(tmp_path: Path, text: str, fact: str, words: str, **options: object) -> None:
    """``check`` refuses ``text``, naming ``fact``, its line and ``words``."""
    message, path = refused(tmp_path, text, **options)
    assert message.startswith(f"{fact}: ")
    assert words in message
    assert location(path, fact) in message


def accepted(tmp_path: Path, text: str, **options: object) -> None:
    """``check`` accepts ``text``."""
    inst, _path = instance(tmp_path, text)
    check(inst, **options)  # type: ignore[arg-type]


def test_valid_instance(tmp_path: Path) -> None:
    accepted(tmp_path, BASE)


def test_unknown_option(tmp_path: Path) -> None:
    inst, _path = instance(tmp_path, BASE)
    with pytest.raises(ValueError):
        check(inst, horizon="sideways")


# -- makespan and graph -----------------------------------------------------------

def test_missing_makespan(tmp_path: Path) -> None:
    message, _path = refused(tmp_path, BASE.replace("makespan(4).", ""))
    assert message == "no makespan/1 fact"


def test_negative_makespan(tmp_path: Path) -> None:
    assert_refused(tmp_path, BASE.replace("makespan(4).", "makespan(-1)."), "makespan(-1)", "negative")


def test_grid_with_non_positive_size(tmp_path: Path) -> None:
    assert_refused(tmp_path, "grid(0,3).\nmakespan(1).\n", "grid(0,3)", "must be positive")


def test_edge_naming_a_non_vertex(tmp_path: Path) -> None:
    text = "vertex(a).\nvertex(b).\nedge(a,b).\nedge(a,c).\nmakespan(1).\n"
    assert_refused(tmp_path, text, "edge(a,c)", "c is not a vertex")


@pytest.mark.parametrize("fact", ["edge((0,0),(2,0))", "vertex((5,5))"])
def test_graph_fact_beside_a_grid(tmp_path: Path, fact: str) -> None:
    assert_refused(tmp_path, BASE + fact + ".\n", fact, "a graph fact beside grid(3,3)")


def test_obstacle_outside_the_grid_is_ignored(tmp_path: Path) -> None:
    accepted(tmp_path, BASE + "obstacle((7,7)).\n")


def test_problem_count(tmp_path: Path) -> None:
    message, _path = refused(tmp_path, BASE + "start(8,(0,1)).\nstart(9,(1,1)).\n")
    assert message.endswith("(and 1 more problems)")


# -- agents, starts and goals --------------------------------------------------------

def test_agent_without_start(tmp_path: Path) -> None:
    assert_refused(tmp_path, BASE.replace("start(2,(0,2)).\n", ""), "agent(2)", "agent 2 has no start/2 fact")


def test_agent_without_goal(tmp_path: Path) -> None:
    assert_refused(tmp_path, BASE.replace("goal(1,(2,0)).\n", ""), "agent(1)", "agent 1 has no goal/2 fact")


@pytest.mark.parametrize("fact", ["start(9,(1,1))", "goal(9,(1,1))", "path(9,0,(1,1))", "join(9,1)",
                                  "leave(9,1)", "retarget(9,(1,1),1)"])
def test_unknown_agent(tmp_path: Path, fact: str) -> None:
    assert_refused(tmp_path, BASE + fact + ".\n", fact, "unknown agent 9")


@pytest.mark.parametrize("given", ["start(2,(0,2))", "goal(2,(2,2))"])
def test_endpoint_not_a_vertex(tmp_path: Path, given: str) -> None:
    fact = given.split(",")[0] + ",(9,9))"
    assert_refused(tmp_path, BASE.replace(given, fact), fact, "(9,9) is not a vertex")


def test_start_on_obstacle(tmp_path: Path) -> None:
    text = BASE.replace("start(2,(0,2)).", "start(2,(1,1)).") + "obstacle((1,1)).\n"
    assert_refused(tmp_path, text, "start(2,(1,1))", "(1,1) is an obstacle")


def test_two_starts(tmp_path: Path) -> None:
    assert_refused(tmp_path, BASE + "start(1,(1,1)).\n", "start(1,(1,1))", "a second start for agent 1")


def test_two_goals(tmp_path: Path) -> None:
    assert_refused(tmp_path, BASE + "goal(1,(1,1)).\n", "goal(1,(1,1))", "a second goal for agent 1")


def test_two_vertices_at_one_time(tmp_path: Path) -> None:
    text = BASE + "path(1,0,(0,0)).\npath(1,1,(1,0)).\npath(1,1,(0,1)).\n"
    message, path = refused(tmp_path, text)
    assert "a second vertex for agent 1 at t=1" in message
    second = "path(1,1,(0,1))" if message.startswith("path(1,1,(0,1))") else "path(1,1,(1,0))"
    assert location(path, second) in message


def test_same_start_at_same_time(tmp_path: Path) -> None:
    text = BASE.replace("start(2,(0,2)).", "start(2,(0,0)).")
    assert_refused(tmp_path, text, "start(2,(0,0))", "agents 1 and 2 both start at (0,0) at t=0")


def test_same_start_at_different_times(tmp_path: Path) -> None:
    text = BASE.replace("start(2,(0,2)).", "start(2,(0,0)).").replace("makespan(4).", "makespan(6).")
    accepted(tmp_path, text + "join(2,2).\n")


def test_same_goal_under_stay(tmp_path: Path) -> None:
    text = BASE.replace("goal(2,(2,2)).", "goal(2,(2,0)).")
    assert_refused(tmp_path, text, "goal(2,(2,0))", "agents 1 and 2 must both be at (2,0) at t=4")


def test_same_goal_by_retarget(tmp_path: Path) -> None:
    assert_refused(tmp_path, BASE + "retarget(2,(2,0),1).\n", "retarget(2,(2,0),1)", "must both be at (2,0)")


def test_same_goal_allowed_under_vanish_or_when_leaving(tmp_path: Path) -> None:
    text = BASE.replace("goal(2,(2,2)).", "goal(2,(2,0)).")
    accepted(tmp_path, text, on_goal="vanish")
    accepted(tmp_path, text + "leave(2,3).\n")


def test_same_goal_at_different_relative_ends(tmp_path: Path) -> None:
    accepted(tmp_path, BASE.replace("goal(2,(2,2)).", "goal(2,(2,0)).") + "join(2,1).\n", horizon="relative")


# -- reachability ------------------------------------------------------------------

def test_goal_unreachable(tmp_path: Path) -> None:
    text = BASE + "obstacle((1,0)).\nobstacle((1,1)).\nobstacle((1,2)).\n"
    assert_refused(tmp_path, text, "goal(1,(2,0))", "agent 1 cannot reach (2,0) from its start (0,0)")


def test_makespan_too_short(tmp_path: Path) -> None:
    text = BASE.replace("makespan(4).", "makespan(1).")
    assert_refused(tmp_path, text, "goal(1,(2,0))", "agent 1 needs 2 steps, makespan is 1")


def test_makespan_too_short_after_join(tmp_path: Path) -> None:
    text = BASE + "join(2,3).\n"
    assert_refused(tmp_path, text, "goal(2,(2,2))", "agent 2 needs 2 steps from its join at t=3, makespan is 4")
    accepted(tmp_path, text, horizon="relative")


def test_leaving_agent_need_not_reach_goal(tmp_path: Path) -> None:
    accepted(tmp_path, BASE.replace("makespan(4).", "makespan(1).").replace("goal(2,(2,2))", "goal(2,(1,2))")
             + "leave(1,1).\n")


def test_retarget_decides_the_final_goal(tmp_path: Path) -> None:
    text = BASE.replace("makespan(4).", "makespan(1).").replace("goal(2,(2,2))", "goal(2,(1,2))")
    accepted(tmp_path, text + "retarget(1,(1,0),1).\n")
    assert_refused(tmp_path, text + "retarget(1,(0,0),0).\nretarget(1,(2,1),1).\n", "retarget(1,(2,1),1)",
                   "agent 1 needs 3 steps, makespan is 1")


def test_vanish_may_reach_an_earlier_goal(tmp_path: Path) -> None:
    text = BASE.replace("goal(1,(2,0))", "goal(1,(1,0))").replace("makespan(4).", "makespan(2).")
    text += "retarget(1,(2,1),2).\n"
    assert_refused(tmp_path, text, "retarget(1,(2,1),2)", "agent 1 needs 3 steps, makespan is 2")
    accepted(tmp_path, text, on_goal="vanish")


# -- existing paths ---------------------------------------------------------------

def test_valid_paths(tmp_path: Path) -> None:
    accepted(tmp_path, BASE + "path(1,0,(0,0)).\npath(1,1,(1,0)).\npath(2,0,(0,2)).\n")


def test_path_not_a_vertex(tmp_path: Path) -> None:
    text = BASE + "obstacle((1,1)).\npath(1,0,(0,0)).\npath(1,1,(0,1)).\npath(1,2,(1,1)).\n"
    assert_refused(tmp_path, text, "path(1,2,(1,1))", "(1,1) is an obstacle")


def test_path_jump(tmp_path: Path) -> None:
    assert_refused(tmp_path, BASE + "path(1,0,(0,0)).\npath(1,1,(2,0)).\n", "path(1,1,(2,0))",
                   "jump from (0,0) to (2,0)")


def test_path_gap(tmp_path: Path) -> None:
    text = BASE + "path(1,0,(0,0)).\npath(1,1,(1,0)).\npath(1,4,(1,0)).\n"
    assert_refused(tmp_path, text, "path(1,4,(1,0))", "the path of agent 1 has no step at t=2..3")


def test_path_not_starting_at_zero(tmp_path: Path) -> None:
    assert_refused(tmp_path, BASE + "path(1,1,(0,0)).\n", "path(1,1,(0,0))",
                   "the path of agent 1 starts at t=1, not at t=0")


def test_path_not_starting_at_start(tmp_path: Path) -> None:
    assert_refused(tmp_path, BASE + "path(1,0,(1,0)).\n", "path(1,0,(1,0))",
                   "the path of agent 1 starts at (1,0), not at its start (0,0)")


def test_path_vertex_conflict(tmp_path: Path) -> None:
    text = BASE + "path(1,0,(0,0)).\npath(1,1,(0,1)).\npath(2,0,(0,2)).\npath(2,1,(0,1)).\npath(2,2,(1,1)).\n"
    message, _path = refused(tmp_path, text)
    assert message == "path conflicts: agents 1 and 2 at (0,1) at t=1"
    accepted(tmp_path, text, repair=True)


def test_path_conflict_after_the_path_ends(tmp_path: Path) -> None:
    text = BASE + "path(1,0,(0,0)).\npath(1,1,(0,1)).\npath(2,0,(0,2)).\npath(2,1,(1,2)).\n" \
                  "path(2,2,(1,1)).\npath(2,3,(0,1)).\n"
    message, _path = refused(tmp_path, text)
    assert message == "path conflicts: agents 1 and 2 at (0,1) at t=3; agents 1 and 2 at (0,1) at t=4"


def test_path_swap_conflict(tmp_path: Path) -> None:
    text = ("grid(3,1).\nagent(1..2).\nstart(1,(0,0)).\ngoal(1,(1,0)).\nstart(2,(1,0)).\ngoal(2,(0,0)).\n"
            "makespan(3).\npath(1,0,(0,0)).\npath(1,1,(1,0)).\npath(2,0,(1,0)).\npath(2,1,(0,0)).\n")
    inst, _path = instance(tmp_path, text)
    assert path_conflicts(inst) == ["agents 1 and 2 swap between (0,0) and (1,0) at t=1"]
    check(inst, repair=True)


def test_path_conflicts_end_when_leaving_or_vanishing(tmp_path: Path) -> None:
    text = BASE + "path(1,0,(0,0)).\npath(1,1,(0,1)).\npath(2,0,(0,2)).\npath(2,1,(1,2)).\n" \
                  "path(2,2,(1,1)).\npath(2,3,(0,1)).\n"
    inst, _path = instance(tmp_path, text + "leave(1,2).\n")
    assert path_conflicts(inst) == []
    inst, _path = instance(tmp_path, text.replace("goal(1,(2,0))", "goal(1,(0,1))"))
    assert path_conflicts(inst, on_goal="vanish") == []
    assert path_conflicts(inst) != []


# -- events ----------------------------------------------------------------------

@pytest.mark.parametrize("fact", ["join(2,5)", "leave(1,5)", "block((1,1),5)", "retarget(1,(1,0),5)"])
def test_event_after_makespan(tmp_path: Path, fact: str) -> None:
    assert_refused(tmp_path, BASE + fact + ".\n", fact, "the time 5 is after the makespan 4")


def test_event_after_makespan_allowed_when_relative(tmp_path: Path) -> None:
    accepted(tmp_path, BASE + "block((1,1),5).\njoin(2,5).\n", horizon="relative")


@pytest.mark.parametrize("fact", ["join(2,-1)", "block((1,1),-1)", "retarget(1,(1,0),-1)"])
def test_negative_event_time(tmp_path: Path, fact: str) -> None:
    assert_refused(tmp_path, BASE + fact + ".\n", fact, "the time -1 is negative")


@pytest.mark.parametrize("fact", ["block((5,5),1)", "retarget(1,(5,5),1)"])
def test_event_vertex_not_a_vertex(tmp_path: Path, fact: str) -> None:
    assert_refused(tmp_path, BASE + fact + ".\n", fact, "(5,5) is not a vertex")


def test_join_of_agent_with_path(tmp_path: Path) -> None:
    text = BASE + "path(1,0,(0,0)).\njoin(1,2).\n"
    assert_refused(tmp_path, text, "join(1,2)", "agent 1 has path/3 facts, so it cannot join")


def test_leave_before_join(tmp_path: Path) -> None:
    assert_refused(tmp_path, BASE + "join(2,2).\nleave(2,1).\n", "leave(2,1)",
                   "agent 2 leaves at t=1, before it joins at t=2")


def test_leave_after_relative_horizon(tmp_path: Path) -> None:
    assert_refused(tmp_path, BASE + "join(2,2).\nleave(2,7).\n", "leave(2,7)",
                   "agent 2 leaves at t=7, after its horizon ends at t=6", horizon="relative")
