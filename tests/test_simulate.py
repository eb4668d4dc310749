"""The fleet simulator (issue 17, part 4): ``examples/simulate.py`` / :mod:`dmapf.simulate`.

A small online stream is played through ``dmapf --online --format json``
with random delays; every executed step is checked and the whole run is
validated.  The checker itself is tested on corrupted steps, so that a
collision cannot go unnoticed.  One test runs a short stream of the MovingAI
data in ``../shared/benchmarks`` (it skips where the folder is absent).
"""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path
from typing import Dict, List, Tuple

import pytest
from clingo.symbol import Number, Symbol

from conftest import ROOT, load_text
from dmapf.instance import xy
from dmapf.simulate import Config, World, base_instance, check_step, read_tasks, shifted, simulate
from dmapf.validate import validate

SHARED = ROOT.parent / "shared" / "benchmarks" / "online"
R20_MAP = SHARED / "random-32-32-20.map"
R20_SCEN = SHARED / "random-32-32-20-even-1-d1-poisson-1.scen"

MAP = ["........", "........", "..@@....", "........", "....@@..", "........", "........", "........"]
#: start, goal, arrival; agents 9 and 10 appear on one cell at one time (one of them waits)
TASKS = [((0, 0), (7, 7), 0), ((7, 7), (0, 0), 0), ((0, 7), (7, 0), 1), ((7, 0), (0, 7), 2),
         ((3, 3), (3, 6), 3), ((0, 0), (7, 7), 4), ((1, 1), (6, 6), 5), ((6, 1), (1, 6), 6),
         ((0, 0), (5, 5), 6), ((0, 0), (7, 3), 6)]


def small_stream(tmp: Path) -> Tuple[str, str]:
    """An 8x8 MovingAI map and an online scenario (10th column: arrival) for it."""
    map_path, scen_path = tmp / "small.map", tmp / "small.scen"
    map_path.write_text("type octile\nheight 8\nwidth 8\nmap\n" + "\n".join(MAP) + "\n")
    rows = [f"0\tsmall.map\t8\t8\t{sx}\t{sy}\t{gx}\t{gy}\t0\t{t}" for (sx, sy), (gx, gy), t in TASKS]
    scen_path.write_text("version 1\n" + "\n".join(rows) + "\n")
    return str(map_path), str(scen_path)


def test_a_simulated_run_on_a_small_map_is_valid(tmp_path: Path) -> None:
    map_path, scen_path = small_stream(tmp_path)
    proc = subprocess.run([sys.executable, str(ROOT / "examples" / "simulate.py"), map_path, scen_path,
                           "--steps", "30", "--delay-prob", "0.1", "--seed", "3", "--drain", "--json"],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    summary = json.loads(proc.stdout)
    assert summary["valid"] and summary["step_problems"] == [] and summary["violations"] == []
    assert summary["joined"] == len(TASKS) and summary["delays"] > 0 and summary["exit_code"] == 10
    # drained: every agent reached its goal, and the throughput counts them per 100 steps
    assert summary["arrived"] == len(TASKS) and summary["not_arrived"] == {}
    assert summary["throughput"] == pytest.approx(100 * summary["arrived_in_steps"] / 30)
    assert summary["entry_waits"] >= 1 and summary["entry_wait"] >= 1  # agents 9 and 10 share (0,0) at t=6
    assert summary["requests"] >= 7 and len(summary["latency_ms"]) == summary["requests"]


def test_the_same_seed_gives_the_same_run(tmp_path: Path) -> None:
    map_path, scen_path = small_stream(tmp_path)
    config = Config(map_path, scen_path, steps=12, delay_prob=0.2, seed=7, progress=0)
    first, second = simulate(config), simulate(config)
    assert first.valid and second.valid
    assert (first.delays, first.arrived, first.not_arrived, len(first.replan_ms)) == \
        (second.delays, second.arrived, second.not_arrived, len(second.replan_ms))
    assert sum(len(v) for v in first.not_arrived.values()) + first.arrived == first.joined


def test_the_step_check_finds_collisions_swaps_and_jumps() -> None:
    a, b = Number(1), Number(2)
    inst = load_text("grid(3,1). makespan(5).\n")
    assert check_step(0, {a: xy(0, 0), b: xy(2, 0)}, {a: xy(1, 0), b: xy(1, 0)}) == [
        "t=1: agents 1 and 2 collide at (1,0)"]
    assert check_step(4, {a: xy(0, 0), b: xy(1, 0)}, {a: xy(1, 0), b: xy(0, 0)}) == [
        "t=5: agents 1 and 2 swap between (0,0) and (1,0)"]
    assert check_step(0, {a: xy(0, 0), b: xy(1, 0)}, {a: xy(1, 0), b: xy(2, 0)}) == []  # following
    assert check_step(0, {a: xy(0, 0)}, {a: xy(2, 0)}, inst) == ["t=1: agent 1 jumps from (0,0) to (2,0)"]
    assert check_step(0, {a: xy(0, 0)}, {a: xy(1, 0), b: xy(1, 0)}) == [  # b enters onto a
        "t=1: agents 1 and 2 collide at (1,0)"]


def world_of(plans: Dict[int, List[Tuple[int, int]]]) -> World:
    """A world in which agents 1.. are on the map at t=0 with these plans (as if dmapf had sent them)."""
    world = World(goal={Number(a): xy(*cells[-1]) for a, cells in plans.items()})
    for a, cells in plans.items():
        world.plans[Number(a)] = {t: xy(*c) for t, c in enumerate(cells)}
        world.executed[Number(a)] = {0: xy(*cells[0])}
        world.active.add(Number(a))
    return world


def test_the_world_holds_a_delayed_agent_and_reports_what_follows() -> None:
    # agent 2 follows agent 1; a plan that ignores agent 1's delay runs agent 2 into it
    text = ("grid(4,1). makespan(6). agent(1..2). start(1,(1,0)). goal(1,(3,0)). start(2,(0,0)). "
            "goal(2,(2,0)).\n")
    inst = load_text(text)
    world = world_of({1: [(1, 0), (2, 0), (3, 0)], 2: [(0, 0), (1, 0), (2, 0)]})
    world.advance(0, {Number(1)}, inst)
    assert world.problems == ["t=1: the plan of agent 1 ignores its delay at t=0",
                              "t=1: agents 1 and 2 collide at (1,0)"]
    assert world.executed[Number(1)] == {0: xy(1, 0), 1: xy(1, 0)}
    # the executed history, validated as a result, shows the collision too
    problems = validate(load_text(text + "delay(1,0,1).\n"), world.result(1), on_goal="vanish",
                        horizon="relative")
    assert "agent 1: vertex conflict with agent 2 at (1,0) at t=1" in problems


def test_the_world_executes_a_shifted_plan_and_counts_arrivals() -> None:
    inst = load_text("grid(3,1). makespan(6). agent(1). start(1,(0,0)). goal(1,(2,0)).\n")
    world = world_of({1: [(0, 0), (1, 0), (2, 0)]})
    world.plans[Number(1)] = shifted(world.plans[Number(1)], 0)  # the answer to delay(1,0,1)
    for t in range(3):
        world.advance(t, {Number(1)} if t == 0 else set(), inst)
    assert world.problems == [] and world.arrived == {Number(1): 3} and not world.active


def test_the_base_instance_has_the_map_and_a_relative_makespan(tmp_path: Path) -> None:
    map_path, scen_path = small_stream(tmp_path)
    grid, tasks = read_tasks(Config(map_path, scen_path, steps=5))
    assert [t.agent for t in tasks] == [1, 2, 3, 4, 5, 6]  # arrivals before t=5
    text = base_instance(grid, tasks, 10)
    assert "grid(8,8)." in text and "obstacle((2,2);(3,2))." in text and "makespan(24)." in text


@pytest.mark.skipif(not R20_SCEN.is_file(), reason=f"the Online-MAPF data is not there ({SHARED})")
def test_a_short_movingai_stream_with_delays_is_valid() -> None:
    config = Config(str(R20_MAP), str(R20_SCEN), steps=25, delay_prob=0.05, seed=1, agents=10, progress=0)
    summary = simulate(config)
    assert summary.valid, summary.step_problems + summary.violations
    assert summary.joined == 10 and summary.delays > 0 and summary.exit_code == 10
    assert summary.arrived + sum(len(v) for v in summary.not_arrived.values()) == summary.joined


def test_an_answer_whose_plans_collide_is_reported() -> None:
    world = world_of({1: [(0, 0), (1, 0), (2, 0)]})
    world.apply({"time": 0, "plans": {"2": {"from": 0, "path": ["(2,0)", "(1,0)", "(0,0)"]}},
                 "entered": {}, "unplaced": [], "unreachable": []})
    assert world.problems == ["the plans of the answer at t=0 collide: t=1: agents 1 and 2 collide at (1,0)"]
