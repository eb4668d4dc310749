"""clingo's languages (issue 15): output formats, statistics, options, refusals, meta.

Every plan printed here is read back and goes through the validator.
"""
from __future__ import annotations

import json
import re
import subprocess
from pathlib import Path
from typing import List

import clingo
import pytest
from clingo.symbol import parse_term

from dmapf.instance import load
from dmapf.result import from_symbols, read
from dmapf.validate import validate

ROOT = Path(__file__).resolve().parents[1]
BIN = ROOT / ".venv" / "bin"
FIGURE2 = ROOT / "instances" / "figure2.lp"


def dmapf(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([str(BIN / "dmapf"), str(FIGURE2), *args], cwd=ROOT, capture_output=True,
                          text=True, timeout=120)


def valid_witness(values: List[str]) -> None:
    """A JSON witness is the whole result contract, and valid."""
    res = from_symbols([parse_term(v) for v in values])
    assert res.status == "solved"
    assert validate(load([str(FIGURE2)]), res) == []


def test_json_output_is_valid_and_its_witness_is_the_result(tmp_path: Path) -> None:
    out = tmp_path / "r.lp"
    proc = dmapf("--outf=2", "--out", str(out))
    assert proc.returncode in (10, 30), proc.stderr
    doc = json.loads(proc.stdout)  # nothing else on stdout
    assert doc["Result"] == ("OPTIMUM FOUND" if proc.returncode == 30 else "SATISFIABLE")
    assert doc["Models"]["Number"] == 1
    values = doc["Call"][-1]["Witnesses"][-1]["Value"]
    valid_witness(values)
    assert sorted(values) == sorted(str(s) for s in read(str(out)).symbols())
    assert "status: solved" in proc.stderr  # the human summary
    assert any(v.startswith("meta(option(strategy)") for v in values)


def test_clingo_main_lp_json_is_valid() -> None:
    proc = subprocess.run([str(BIN / "clingo"), "main.lp", str(FIGURE2), "--outf=2"], cwd=ROOT,
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode in (10, 30), proc.stderr
    doc = json.loads(proc.stdout)
    valid_witness(doc["Call"][-1]["Witnesses"][-1]["Value"])


def test_text_output_is_a_time_indexed_table_and_q_silences_it(tmp_path: Path) -> None:
    out = tmp_path / "r.lp"
    proc = dmapf("--out", str(out))
    res = read(str(out))
    assert res.status == "solved" and validate(load([str(FIGURE2)]), res) == []
    lines = proc.stdout.splitlines()
    assert lines[0].startswith("dmapf version") and "Answer: 1" in lines
    rows = [line for line in lines if line.startswith("agent ")]
    assert len(rows) == 7
    # the entries start in one column, and a run of waits is one entry t1-t2:cell
    assert len({re.search(r"\s(\d+(-\d+)?:\()", line).start(1) for line in rows}) == 1
    # every row runs from t=0 without gaps, and neighbouring entries differ in
    # their cell (which agents wait where depends on which optimum clasp finds),
    # and the table is the plan written to --out
    for line in rows:
        entries = re.findall(r"(\d+)(?:-(\d+))?:(\(\d+,\d+\))", line)
        assert entries and entries[0][0] == "0", line
        for (a, b, cell), (c, _d, nxt) in zip(entries, entries[1:]):
            assert int(c) == int(b or a) + 1 and cell != nxt, line
        table = {t: cell for a, b, cell in entries for t in range(int(a), int(b or a) + 1)}
        agent = clingo.Number(int(line.split()[1]))
        assert table == {t: str(v) for t, v in res.plans[agent].items()}, line
    assert any(re.search(r" \d+-\d+:\(", line) for line in rows)
    quiet = dmapf("-q")
    assert quiet.returncode == proc.returncode
    assert not [line for line in quiet.stdout.splitlines() if line.startswith("agent ")]
    assert "OPTIMUM FOUND" in quiet.stdout if quiet.returncode == 30 else "SATISFIABLE" in quiet.stdout
    none = dmapf("--outf=3")
    assert none.stdout == "" and "status: solved" in none.stderr


def test_stats_sum_clasp_statistics_over_the_run() -> None:
    proc = dmapf("--stats", "--outf=2")
    doc = json.loads(proc.stdout)
    solvers = doc["Stats"]["accu"]["solving"]["solvers"]
    assert solvers["choices"] > 0 and doc["Stats"]["problem"]["atoms"] > 0
    assert doc["Calls"] > 1 and doc["Stats"]["accu"]["models"]["enumerated"] >= 1
    text = dmapf("--stats").stdout
    assert "Choices" in text and "Conflicts" in text and "Atoms" in text


@pytest.mark.parametrize("args, named", [
    (["--models=0"], "--models/-n"),
    (["-n", "3"], "--models/-n"),
    (["--enum-mode=brave"], "--enum-mode"),
    (["--opt-mode=enum"], "--opt-mode"),
    (["--project"], "--project"),
    (["--mode=gringo"], "--mode"),
    (["--text"], "--text"),
    (["--strategy=foo"], "--strategy"),
    (["--slack=-1"], "--slack"),
    (["--soc-budget=0"], "--soc-budget"),
    (["--expand-budget=-1"], "--expand-budget"),
    (["--soc-budget=4294967296"], "--soc-budget"),
    (["--time-limit=nan"], "--time-limit"),
    (["--time-limit", "inf"], "--time-limit"),
    (["--outf=7"], "--outf"),
    (["--no-such-option"], "no-such-option"),
])
def test_options_that_make_no_sense_are_refused(args: List[str], named: str) -> None:
    proc = dmapf(*args)
    assert proc.returncode == 65, (args, proc.stderr)
    assert named in proc.stderr and "Traceback" not in proc.stderr
    assert "Answer" not in proc.stdout


def test_help_lists_dmapf_options_with_defaults() -> None:
    proc = subprocess.run([str(BIN / "dmapf"), "--help"], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0
    assert "dmapf Options:" in proc.stdout and "--strategy=<name>" in proc.stdout
    assert "[conflict]" in proc.stdout and "[200000]" in proc.stdout and "None" not in proc.stdout


def test_meta_records_versions_options_clingo_settings_and_seed(tmp_path: Path) -> None:
    out = tmp_path / "r.lp"
    proc = dmapf("--rand-freq=0.1", "--seed=7", "--slack=full", "--out", str(out))
    assert proc.returncode in (10, 30), proc.stderr
    res = read(str(out))
    assert validate(load([str(FIGURE2)]), res) == []
    meta = res.meta
    assert meta["clingo_version"] == clingo.__version__ and meta["version"]
    assert meta["option(slack)"] == "none" and meta["option(strategy)"] == "conflict"
    assert meta['clingo("solver.rand_freq")'] == "0.1" and meta["seed"] == "7"
    assert not [k for k in meta if "None" in meta[k] or "solve_limit" in k]
    facts = out.read_text()
    assert 'meta(option(slack),"none").' in facts


def test_clingo_main_lp_exit_20_means_proven(tmp_path: Path) -> None:
    """issue 19, class 5: an unsolvable instance under clingo main.lp exits 20,
    and its JSON still holds the result (status(unsolved), the agents named)."""
    inst = tmp_path / "swap.lp"
    inst.write_text("grid(3,1). makespan(6). agent(1..2). start(1,(0,0)). goal(1,(2,0)). "
                    "start(2,(2,0)). goal(2,(0,0)).\n")
    proc = subprocess.run([str(BIN / "clingo"), "main.lp", str(inst), "--outf=2"], cwd=ROOT,
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 20, proc.stderr
    doc = json.loads(proc.stdout)
    assert doc["Result"] == "UNSATISFIABLE"
    values = [w for call in doc["Call"] for w in call.get("Witnesses", [])][-1]["Value"]
    res = from_symbols([parse_term(v) for v in values])
    assert res.status == "unsolved" and validate(load([str(inst)]), res) == []


def test_clingo_main_lp_refuses_an_unknown_strategy() -> None:
    proc = subprocess.run([str(BIN / "clingo"), "main.lp", str(FIGURE2), "-c", "strategy=foo"], cwd=ROOT,
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 65 and "-c strategy=foo" in proc.stderr
