"""The library API (dmapf/api.py): dmapf.solve and dmapf.Stream on in-memory data.

Every plan a test gets is read back from the result's facts
(:func:`dmapf.result.parse`) and goes through :func:`dmapf.validate.validate`
against the instance it solves, loaded independently.
"""
from __future__ import annotations

import builtins
import re
import subprocess
import sys
from pathlib import Path

import pytest

import dmapf
from conftest import OPTIMAL, ROOT, SOLVED
from dmapf.instance import load_text
from dmapf.result import parse
from dmapf.validate import validate

FIGURE2 = ROOT / "instances" / "figure2.lp"
#: figure 2's existing agents 1-4 with their paths; agents 5-7 come as one online batch
NEW = {5: ((3, 4), (3, 2)), 6: ((4, 0), (1, 1)), 7: ((2, 0), (4, 3))}
BATCH = [f"agent({a})" for a in NEW] + [f"start({a},{s})" for a, (s, _g) in NEW.items()] + \
        [f"goal({a},{g})" for a, (_s, g) in NEW.items()] + [f"join({a},0)" for a in NEW]


def valid(text: str, res: dmapf.Result) -> None:
    """``res`` (its facts, read back) is a valid solution of the instance ``text``; its plain plans are those facts."""
    facts = parse(res.text)
    assert validate(load_text(text), facts) == []
    assert res.plans == {a.number: {t: (v.arguments[0].number, v.arguments[1].number) for t, v in cells.items()}
                         for a, cells in facts.plans.items()}
    assert res.status == facts.status and res.changed == sorted(a.number for a in facts.changed)


def state(stream: dmapf.Stream) -> tuple:
    """What a stream holds: its result but the clock (``time_ms`` grows while it lives)."""
    res = stream.result()
    metrics = {k: v for k, v in res.metrics.items() if k != "time_ms"}
    return res.status, res.plans, res.changed, res.unplaced, res.unreachable, res.events, metrics, \
        stream.method.inst.agents[:], stream.method.last_event()


def existing_four() -> str:
    """Figure 2 without agents 5-7 (the lines of the file that mention them removed)."""
    lines = [ln for ln in FIGURE2.read_text().splitlines()
             if not ln.startswith("%") and not re.match(r"(start|goal)\((5|6|7),", ln)]
    return "\n".join(lines).replace("agent(1..7).", "agent(1..4).") + "\n"


def test_solve_text_path_and_path_object_agree() -> None:
    """Figure 2 as text, as a str path and as a pathlib.Path: the walk-through's S={1,2,4}, valid."""
    text = FIGURE2.read_text()
    results = [dmapf.solve(text), dmapf.solve(str(FIGURE2)), dmapf.solve(FIGURE2)]
    for res in results:
        valid(text, res)
        assert res.exit_code in (SOLVED, OPTIMAL) and res.solved
        assert res.changed == [1, 2, 4] and res.metrics["subset"] == 3
        assert res.meta["strategy"] == "conflict" and res.meta["version"] == dmapf.__version__
    assert results[0].plans == results[1].plans == results[2].plans
    assert results[0].meta["instance_sha256"] == results[1].meta["instance_sha256"]


def test_solve_a_grid_built_in_python() -> None:
    """A dmapf.Grid with obstacles, existing paths and a join: the same plans as its facts text, valid."""
    grid = dmapf.Grid(4, 4, agents={1: ((0, 0), (3, 3)), 2: ((3, 0), (0, 3)), 3: ((0, 3), (3, 0))},
                      makespan=10, obstacles=[(1, 1)], paths={1: [(0, 0), (1, 0), (2, 0)]}, joins={3: 2})
    text = grid.text()
    assert "obstacle((1,1))." in text and "path(1,2,(2,0))." in text and "join(3,2)." in text
    res = dmapf.solve(grid, strategy="replan-all", slack="full")
    valid(text, res)
    assert res.plans == dmapf.solve(text, strategy="replan-all", slack="full").plans
    assert min(res.plans[3]) == 2 and res.plans[3][2] == (0, 3) and res.plans[3][10] == (3, 0)
    assert res.plans[1][0] == (0, 0) and all(cell != (1, 1) for plan in res.plans.values() for cell in plan.values())


def test_names_values_and_errors() -> None:
    """Constant agent names stay strings; unknown options, bad values and bad input are refused."""
    grid = dmapf.Grid(3, 1, agents={"a": ((0, 0), (2, 0))}, makespan=4)
    res = dmapf.solve(grid, quality="any", time_limit=30)
    assert list(res.plans) == ["a"] and res.plans["a"][0] == (0, 0) and res.plans["a"][4] == (2, 0)
    with pytest.raises(TypeError, match="unknown dmapf option"):
        dmapf.solve(grid, stratgy="conflict")
    with pytest.raises(TypeError, match="dmapf.Stream"):
        dmapf.solve(grid, online=True)
    with pytest.raises(ValueError, match="choose one of"):
        dmapf.solve(grid, strategy="fastest")
    with pytest.raises(ValueError):
        dmapf.solve(grid, slack=-1)
    with pytest.raises(dmapf.InputError, match="not a term"):
        dmapf.Grid(3, 1, agents={"a). agent(b": ((0, 0), (2, 0))}, makespan=4).text()
    with pytest.raises(dmapf.InputError):
        dmapf.solve(dmapf.Grid(3, 1, agents={1: ((0, 0), (5, 0))}, makespan=4))  # goal off the grid
    with pytest.raises(dmapf.InputError, match="cannot read instance file"):
        dmapf.solve("no-such-file.lp")


def test_solve_writes_no_file(monkeypatch: pytest.MonkeyPatch) -> None:
    """Text in, plans out: nothing is opened for writing (no temporary file)."""
    real_open = builtins.open

    def guarded(file, mode="r", *args, **kwargs):  # type: ignore[no-untyped-def]
        assert not set(str(mode)) & set("wax+"), f"dmapf.solve opened {file} with mode {mode}"
        return real_open(file, mode, *args, **kwargs)

    monkeypatch.setattr(builtins, "open", guarded)
    monkeypatch.setattr("tempfile.mkstemp", lambda *a, **k: pytest.fail("a temporary file"))
    text = FIGURE2.read_text()
    res = dmapf.solve(text)
    monkeypatch.undo()
    valid(text, res)


def test_stream_join_event_replans_the_minimum_set() -> None:
    """Figure 2 online: agents 5-7 join as a batch; the answer names the changed agents and their new plans."""
    base = existing_four()
    stream = dmapf.Stream(base)
    valid(base, stream.initial)
    before = stream.initial.plans
    update = stream.apply(BATCH)
    assert update.status == "solved" and update.times == [0]
    assert update.changed == [1, 2, 4] and set(update.plans) == {1, 2, 4, 5, 6, 7}
    assert update.metrics["events"] == 1 and update.events[0][:2] == (0, "solved")
    whole = stream.result()
    valid(base + ".\n".join(BATCH) + ".\n", whole)
    assert {a: whole.plans[a] for a in update.plans} == update.plans
    assert all(whole.plans[a] == before[a] for a in whole.plans if a not in update.plans)


def test_stream_error_changes_nothing() -> None:
    """A bad batch raises InputError and leaves the stream as it was; the next batch works."""
    base = existing_four()
    stream = dmapf.Stream(base, quality="any")
    update = stream.apply("agent(5). start(5,(3,4)). goal(5,(3,2)). join(5,2).")
    after_first = state(stream)
    for bad in ["leave(9,3).", "agent(6). start(6,(4,0)). join(6,3).", "join(5,1).", "block((0,0),1).",
                "agent(1). start(1,(0,0)). goal(1,(0,1)). join(1,4).", "plan(", "retarget(5,(9,9),3)."]:
        with pytest.raises(dmapf.InputError):
            stream.apply(bad)
        assert state(stream) == after_first, bad
    later = stream.apply(["agent(7)", "start(7,(4,0))", "goal(7,(3,1))", "join(7,3)"])
    assert later.times == [3] and 7 in later.plans
    text = base + "agent(5). start(5,(3,4)). goal(5,(3,2)). join(5,2).\n" \
        "agent(7). start(7,(4,0)). goal(7,(3,1)). join(7,3).\n"
    valid(text, stream.result())
    assert update.times == [2] and 5 in update.plans


def test_stream_leave_of_an_existing_plan() -> None:
    """Stream on a Grid whose paths are given as dicts; a leave event ends the agent's plan there."""
    grid = dmapf.Grid(3, 3, agents={1: ((0, 0), (2, 2)), 2: ((2, 0), (0, 2))}, makespan=8,
                      paths={1: {0: (0, 0), 1: (1, 0), 2: (2, 0), 3: (2, 1), 4: (2, 2)}})
    stream = dmapf.Stream(grid)
    update = stream.apply(["leave(1,6)"])
    assert update.status == "solved" and update.times == [6]
    valid(grid.text() + "leave(1,6).\n", stream.result())
    assert max(stream.result().plans[1]) == 6


def test_import_dmapf_is_light_and_one_control_module() -> None:
    """``import dmapf`` loads no solver until an API name is used; control.py lives only as dmapf.control."""
    code = ("import sys, dmapf, dmapf.validate\n"
            "assert 'dmapf.control' not in sys.modules and 'dmapf.api' not in sys.modules\n"
            "dmapf.solve; assert 'dmapf.control' in sys.modules and 'control' not in sys.modules\n"
            "print(sorted(n for n in dmapf.__all__ if not hasattr(dmapf, n)))\n")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0 and proc.stdout.strip() == "[]", proc.stderr
    assert "control" not in sys.modules  # this test run too (conftest imports dmapf.control)
    assert Path(dmapf.control.__file__).name == "control.py"  # type: ignore[attr-defined]
