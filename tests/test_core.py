"""End-to-end tests of the two front ends: ``clingo main.lp`` and ``dmapf``.

Plain MAPF on instances/random20x20.lp through both (run concurrently, once
per session), and the Figure 1 situation of instances/figure1.lp.  Every
plan is checked by :func:`dmapf.validate.validate`.
"""
from __future__ import annotations

import os
import subprocess
from pathlib import Path
from typing import Dict, List, Tuple

import clingo
import pytest

from conftest import BIN, ROOT, OPTIMAL, SOLVED, STRATEGIES, shortest, solve_and_validate
from dmapf.instance import load
from dmapf.result import Result, from_symbols, read
from dmapf.validate import validate

RANDOM = ROOT / "instances" / "random20x20.lp"
FIGURE1 = ROOT / "instances" / "figure1.lp"


def last_answer(stdout: str) -> List[clingo.Symbol]:
    """The atoms of the last ``Answer:`` of clingo's output."""
    lines = stdout.splitlines()
    index = max(i for i, line in enumerate(lines) if line.startswith("Answer:"))
    return [clingo.parse_term(tok) for tok in lines[index + 1].split()]


@pytest.fixture(scope="module")
def random_runs(tmp_path_factory) -> Dict[str, Tuple[subprocess.CompletedProcess, Path]]:
    """``clingo main.lp`` and ``dmapf`` on random20x20.lp, run side by side."""
    tmp = tmp_path_factory.mktemp("random20")
    out_clingo, out_dmapf = tmp / "clingo" / "result.lp", tmp / "dmapf" / "result.lp"
    out_clingo.parent.mkdir()
    out_dmapf.parent.mkdir()
    commands = {
        "clingo": [str(BIN / "clingo"), "main.lp", str(RANDOM), "-c", "strategy=replan_all",
                   "-c", f'out="{out_clingo}"'],
        "dmapf": [str(BIN / "dmapf"), str(RANDOM), "--strategy", "conflict", "--out", str(out_dmapf)],
    }
    procs = {name: subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
             for name, cmd in commands.items()}
    runs = {}
    for name, proc in procs.items():
        stdout, stderr = proc.communicate()
        runs[name] = (subprocess.CompletedProcess(commands[name], proc.returncode, stdout, stderr),
                      out_clingo if name == "clingo" else out_dmapf)
    return runs


@pytest.fixture(scope="module")
def random_inst():
    return load([str(RANDOM)])


def check_plain(inst, res: Result) -> None:
    assert validate(inst, res) == []
    assert res.status == "solved"
    assert set(res.plans) == set(inst.agents)
    lower = max(shortest(inst, a) for a in inst.agents)
    assert res.metrics["makespan"] >= lower
    assert res.metrics["makespan"] <= inst.makespan
    # plain MAPF grows the horizon from the lower bound: the makespan is the
    # smallest horizon tried with a plan, so the metric horizon equals it
    assert res.metrics["horizon"] == res.metrics["makespan"]
    # everybody is at its goal for good from the makespan on
    for a, plan in res.plans.items():
        assert all(plan[t] == inst.goal[a] for t in range(res.metrics["makespan"], inst.makespan + 1))
    assert res.changed == set() and res.unplaced == []


def test_clingo_main_lp_plain_mapf(random_runs, random_inst) -> None:
    proc, out = random_runs["clingo"]
    assert proc.returncode in (SOLVED, OPTIMAL), proc.stderr
    printed = from_symbols(last_answer(proc.stdout))
    check_plain(random_inst, printed)
    assert printed.metrics["agents"] == 28
    # the result file holds the same plans, and the meta facts
    written = read(str(out))
    assert validate(random_inst, written) == []
    assert written.plans == printed.plans
    assert written.meta["strategy"] == "replan-all"
    assert "status: solved" in proc.stderr  # the summary goes to stderr: stdout is clingo's


def test_dmapf_cli_plain_mapf(random_runs, random_inst) -> None:
    proc, out = random_runs["dmapf"]
    assert proc.returncode in (SOLVED, OPTIMAL), proc.stderr
    res = read(str(out))
    check_plain(random_inst, res)
    assert res.meta["strategy"] == "conflict"
    assert res.events and res.events[0][:3] == (0, "solved", 0)


def test_both_front_ends_agree_on_the_makespan(random_runs) -> None:
    spans = [read(str(out)).metrics["makespan"] for _proc, out in random_runs.values()]
    assert spans[0] == spans[1]


def test_result_file_is_written_atomically(random_runs) -> None:
    for _proc, out in random_runs.values():
        assert os.listdir(out.parent) == ["result.lp"]  # no temporary file left behind
        assert out.read_text().endswith(".\n")


# -- Figure 1 ---------------------------------------------------------------------------

def test_figure1_library() -> None:
    text = FIGURE1.read_text()
    res, code = solve_and_validate(text, expect="solved")
    assert code in (SOLVED, OPTIMAL)
    m = res.metrics
    assert m["expansions"] >= 1          # step 1 fails
    assert m["changed"] == 1 and res.changed == {clingo.Number(1)}
    assert m["subset"] == 1
    # agent 2 is untouched, agent 3 reaches its goal at the makespan
    assert res.plans[clingo.Number(2)] == {t: clingo.parse_term("(3,1)") for t in range(4)}
    assert res.plans[clingo.Number(3)][3] == clingo.parse_term("(3,0)")


@pytest.mark.parametrize("strategy", STRATEGIES)
def test_figure1_every_strategy(strategy: str) -> None:
    res, _code = solve_and_validate(FIGURE1.read_text(), strategy=strategy, expect="solved")
    assert res.metrics["changed"] == 1


def test_figure1_cli_meta_and_trace(tmp_path: Path) -> None:
    out = tmp_path / "res.lp"
    proc = subprocess.run([str(BIN / "dmapf"), str(FIGURE1), "--out", str(out), "--trace"],
                          cwd=ROOT, capture_output=True, text=True)
    assert proc.returncode in (SOLVED, OPTIMAL), proc.stderr
    assert "step 1" in proc.stderr and "UNSAT" in proc.stderr
    res = read(str(out))
    inst = load([str(FIGURE1)])
    assert validate(inst, res) == []
    assert res.status == "solved" and res.metrics["changed"] == 1
    import hashlib
    assert res.meta["instance_sha256"] == hashlib.sha256(FIGURE1.read_bytes()).hexdigest()
    assert res.meta["strategy"] == "conflict"
    assert res.meta["version"]
    assert res.meta["option(slack)"] == "4" and res.meta["option(on_goal)"] == "stay"
    assert res.meta["clingo_version"] == clingo.__version__ and res.meta["seed"]
    assert sorted(os.listdir(tmp_path)) == ["res.lp"]
    # agent 1 reaches its goal one step later (waiting, or around: the two
    # plans cost the same, and which one clasp finds is its own choice)
    one = res.plans[clingo.Number(1)]
    assert str(one[0]) == "(2,1)" and str(one[2]) != "(2,0)" and str(one[3]) == "(2,0)"


def test_figure1_clingo_main_lp(tmp_path: Path) -> None:
    out = tmp_path / "res.lp"
    proc = subprocess.run([str(BIN / "clingo"), "main.lp", str(FIGURE1), "-c", f'out="{out}"'],
                          cwd=ROOT, capture_output=True, text=True)
    assert proc.returncode in (SOLVED, OPTIMAL), proc.stderr
    printed = from_symbols(last_answer(proc.stdout))
    inst = load([str(FIGURE1)])
    assert validate(inst, printed) == []
    assert printed.status == "solved" and printed.changed == {clingo.Number(1)}
    written = read(str(out))
    assert written.plans == printed.plans and validate(inst, written) == []
    assert set(written.meta) >= {"version", "clingo_version", "strategy", "option(slack)", "instance_sha256"}
    assert sorted(os.listdir(tmp_path)) == ["res.lp"]


def test_existing_plans_are_kept_when_step1_succeeds() -> None:
    # Figure 1 with agent 3 bound for (1,0): it never meets agent 1, nobody changes
    text = FIGURE1.read_text().replace("goal(3,(3,0)).", "goal(3,(1,0)).").replace(
        "makespan(3).", "makespan(4).")
    res, _code = solve_and_validate(text, expect="solved")
    assert res.changed == set() and res.metrics["expansions"] == 0
    inst_paths = {1: ["(2,1)", "(2,1)", "(2,0)", "(2,0)", "(2,0)"], 2: ["(3,1)"] * 5}
    for a, cells in inst_paths.items():
        assert [str(res.plans[clingo.Number(a)][t]) for t in range(5)] == cells


def test_invalid_input_exit_code(tmp_path: Path) -> None:
    bad = tmp_path / "bad.lp"
    bad.write_text("grid(2,2). agent(1). start(1,(5,5)). goal(1,(0,0)). makespan(2).\n")
    proc = subprocess.run([str(BIN / "dmapf"), str(bad), "--out", str(tmp_path / "r.lp")],
                          cwd=ROOT, capture_output=True, text=True)
    assert proc.returncode == 65
    assert "invalid input" in proc.stderr
    assert not (tmp_path / "r.lp").exists()
