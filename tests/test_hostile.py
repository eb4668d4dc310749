"""Hostile but fair uses of the command line (issue 19, class 3: output paths).

Each bad ``--out`` is refused before anything is solved, with exit 65 and a
line naming the path; no input is overwritten and no device node replaced.
A good run's result goes through the validator.
"""
from __future__ import annotations

import os
import stat
import subprocess
from pathlib import Path

import pytest

from conftest import BIN, INVALID, OPTIMAL, ROOT, SOLVED, load_text
from dmapf.result import read
from dmapf.validate import validate

FIGURE1 = ROOT / "instances" / "figure1.lp"


def dmapf(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([str(BIN / "dmapf"), *args, "-q"], capture_output=True, text=True, cwd=ROOT, timeout=120)


@pytest.mark.parametrize("where", ["input", "directory", "missing-directory"])
def test_bad_out_paths_are_refused(tmp_path: Path, where: str) -> None:
    inst = tmp_path / "inst.lp"
    inst.write_text(FIGURE1.read_text())
    before = inst.read_bytes()
    out = {"input": inst, "directory": tmp_path, "missing-directory": tmp_path / "no" / "r.lp"}[where]
    proc = dmapf(str(inst), "--out", str(out))
    assert proc.returncode == INVALID, proc.stderr
    first = proc.stderr.splitlines()[0]
    assert first.startswith("dmapf: invalid input: --out ") and str(out) in first
    assert inst.read_bytes() == before
    assert not (tmp_path / "no").exists()


def test_out_to_a_device_keeps_the_device() -> None:
    proc = dmapf(str(FIGURE1), "--out", os.devnull)
    assert proc.returncode in (SOLVED, OPTIMAL), proc.stderr
    assert stat.S_ISCHR(os.stat(os.devnull).st_mode)


def test_good_out_is_a_valid_result(tmp_path: Path) -> None:
    out = tmp_path / "r.lp"
    proc = dmapf(str(FIGURE1), "--out", str(out))
    assert proc.returncode in (SOLVED, OPTIMAL), proc.stderr
    assert validate(load_text(FIGURE1.read_text()), read(str(out))) == []
    assert os.listdir(tmp_path) == ["r.lp"]


def test_clingo_main_lp_refuses_a_directory_as_out(tmp_path: Path) -> None:
    proc = subprocess.run([str(BIN / "clingo"), "main.lp", str(FIGURE1), "-c", f'out="{tmp_path}"'],
                          capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert proc.returncode == INVALID, (proc.returncode, proc.stderr)
    assert "dmapf: invalid input: --out" in proc.stderr and "Traceback" not in proc.stderr


def test_stdin_is_read_once(tmp_path: Path) -> None:
    """A pipe as the instance (issue 19, class 4): read once, solved, not 'unsolvable'."""
    out = tmp_path / "r.lp"
    proc = subprocess.run(f"cat {FIGURE1} | {BIN / 'dmapf'} /dev/stdin -q --out {out}", shell=True,
                          capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert proc.returncode in (SOLVED, OPTIMAL), proc.stderr
    assert validate(load_text(FIGURE1.read_text()), read(str(out))) == []


@pytest.mark.parametrize("data, says", [
    (b"\xef\xbb\xbfgrid(2,1). makespan(1).\n", "byte order mark"),
    (b"grid(2,1). makespan(1).\n% caf\xe9\nagent(1).\n", "invalid UTF-8 at line 2"),
], ids=["bom", "latin-1"])
def test_bytes_that_are_not_utf8_are_named(tmp_path: Path, data: bytes, says: str) -> None:
    """Issue 19, class 7: one clear line and exit 65, never a traceback or a PANIC."""
    inst = tmp_path / "inst.lp"
    inst.write_bytes(data)
    proc = dmapf(str(inst))
    assert proc.returncode == INVALID, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("dmapf: invalid input: ") and says in lines[0], lines


@pytest.mark.parametrize("text, says", [
    ("grid(4,4). makespan(99999999999999). agent(1). start(1,(0,0)). goal(1,(1,1)).", "99999999999999 does not fit"),
    ("grid(4294967300,4). makespan(5). agent(1). start(1,(0,0)). goal(1,(1,1)).", "4294967300 does not fit"),
    ("grid(3000,3000). makespan(5). agent(1). start(1,(0,0)). goal(1,(1,1)).", "grid(3000,3000): more than 1048576 cells"),
    ("grid(4,4). makespan(200000). agent(1). start(1,(0,0)). goal(1,(1,1)).", "makespan(200000): above 100000"),
], ids=["wrapping-makespan", "wrapping-grid", "huge-grid", "huge-makespan"])
def test_numbers_that_do_not_fit_are_refused(tmp_path: Path, text: str, says: str) -> None:
    """Issue 19, classes 8 and 9: refused, named, before anything is expanded."""
    inst = tmp_path / "inst.lp"
    inst.write_text(text + "\n")
    proc = dmapf(str(inst))
    assert proc.returncode == INVALID, proc.stderr
    assert proc.stderr.startswith("dmapf: invalid input: ") and says in proc.stderr, proc.stderr


def test_a_tiny_expansion_budget_is_not_a_proof(tmp_path: Path) -> None:
    """Issue 19, class 5: --expand-budget 1 ran out before any plan and exited 20
    ("proven unsolvable"); now one unbounded call decides, and figure 2 is solved."""
    out = tmp_path / "r.lp"
    figure2 = ROOT / "instances" / "figure2.lp"
    proc = dmapf(str(figure2), "--expand-budget", "1", "--out", str(out))
    assert proc.returncode == SOLVED, proc.stderr
    res = read(str(out))
    assert res.status == "solved" and validate(load_text(figure2.read_text()), res) == []


# -- class 1: a stopped run never leaves an invalid result -----------------------------------------

BLOCKED_AHEAD = ("grid(4,1). makespan(6). agent(1). start(1,(0,0)). goal(1,(3,0)). path(1,0,(0,0)). "
                 "path(1,1,(0,0)). path(1,2,(0,0)). path(1,3,(1,0)). path(1,4,(2,0)). path(1,5,(3,0)). "
                 "block((2,0),1).\n")


def test_a_stop_before_an_event_cuts_the_plans_it_invalidates() -> None:
    """The run stops before the block at t=1 is processed: the path through the
    blocked cell is kept only up to t=1, and the agent is named stopped/1."""
    from dmapf import app
    from dmapf.grounding import Stopper
    from dmapf.instance import load_text
    from dmapf.options import Options
    from dmapf.validate import validate
    stopper = Stopper()
    stopper.flag = True
    res, code = app.run(app.check(load_text(BLOCKED_AHEAD), Options()), Options(), stopper)
    assert code == 1 and res.status == "interrupted"
    assert [a.number for a in res.stopped] == [1] and max(res.plans[res.stopped[0]]) == 1
    assert validate(load_text(BLOCKED_AHEAD), res) == []
    text = res.text()
    assert "stopped(1)." in text and "status(interrupted)." in text


# -- classes 6 and 11: one check for files and batches; semantics and messages ----------------------

@pytest.mark.parametrize("text, named", [
    ('vertex("%"). #include "inc.lp".\n', "#include"),  # a % inside a string hides nothing
    ("grid(3,3). makespan(6). agent(1..2). start(1,(0,0)). goal(1,(2,2)). start(2,(2,0)). goal(2,(0,2)). "
     "join(2,1). join(2,2).\n", "join(2,2): a second join/2 of agent 2"),
    ("grid(3,3). makespan(6). agent(1..2). start(1,(0,0)). goal(1,(2,2)). start(2,(2,0)). goal(2,(0,2)). "
     "leave(2,3). leave(2,4).\n", "a second leave/2 of agent 2"),
    ("grid(3,3). makespan(6). agent(1). start(1,(0,0)). goal(1,(2,2)). retarget(1,(1,1),2). "
     "retarget(1,(2,1),2).\n", "a second retarget/3 of agent 1 at t=2"),
    ("grid(3,3). makespan(1/0). agent(1). start(1,(0,0)). goal(1,(2,2)).\n", "the arithmetic (1/0) is undefined"),
    ("grid(3,3). makespan(6). agent(1..2). start(1,(0,0)). goal(1,(2,2)). start(2,(2,0)). goal(2,(0,2)). "
     "join(2,a).\n", "join(2,a): expected an integer"),
])
def test_bad_instances_are_named(tmp_path: Path, text: str, named: str) -> None:
    (tmp_path / "inc.lp").write_text("grid(3,3). makespan(4). agent(9). start(9,(0,0)). goal(9,(2,2)).\n")
    inst = tmp_path / "bad.lp"
    inst.write_text(text)
    proc = subprocess.run([str(BIN / "dmapf"), str(inst)], cwd=tmp_path, capture_output=True, text=True, timeout=60)
    assert proc.returncode == INVALID and named in proc.stderr, proc.stderr
    assert "Traceback" not in proc.stderr


def test_joining_and_leaving_at_once_is_one_step_on_the_start(tmp_path: Path) -> None:
    text = ("grid(3,3). makespan(6). agent(1..3). start(1,(0,0)). goal(1,(2,2)). start(2,(2,0)). goal(2,(0,2)). "
            "start(3,(1,1)). goal(3,(1,2)). join(3,3). leave(3,3).\n")
    from conftest import solve_and_validate
    res, _code = solve_and_validate(text, expect="solved")
    from clingo import Number
    assert res.plans[Number(3)] == {3: load_text(text).start[Number(3)]}


ONLINE = "grid(4,4). makespan(12). agent(1..2). start(1,(0,0)). goal(1,(3,3)). start(2,(3,0)). goal(2,(0,3)).\n"


@pytest.mark.parametrize("batch, named", [
    ("join(1,2).", "agent 1 exists already"),
    ("agent(5). start(5,(1,1)). goal(5,(2,2)). join(5,2). join(5,3).", "a second join/2 of agent 5"),
    ("agent(6). start(6,(1,1)). goal(6,(2,2)). join(6,40).", "after the makespan 12"),
    ("block((9,9),3).", "is not a vertex"),
    ("a :- b.", "only facts"),
    ("#const x=1.", "only facts"),
])
def test_online_batches_get_the_instance_checks(tmp_path: Path, batch: str, named: str) -> None:
    inst = tmp_path / "o.lp"
    inst.write_text(ONLINE)
    out = tmp_path / "r.lp"
    stdin = batch + "\n---\nagent(7). start(7,(1,2)). goal(7,(2,1)). join(7,3).\n---\nleave(7,5).\n"
    proc = subprocess.run([str(BIN / "dmapf"), str(inst), "--online", "--out", str(out)], input=stdin,
                          capture_output=True, text=True, timeout=60)
    answers = proc.stdout.split("---\n")
    assert named in answers[1] and "state(unchanged)." in answers[1], answers[1]
    assert "entered(7," in answers[2] and "event_result(3,solved" in answers[2]  # nothing left behind
    assert "the input ended inside a batch" in answers[3] and "state(unchanged)." in answers[3]
    res = read(str(out))
    assert validate(load_text(ONLINE + "agent(7). start(7,(1,2)). goal(7,(2,1)). join(7,3).\n"), res) == []


def test_out_of_memory_stops_like_a_signal_with_exit_33(monkeypatch) -> None:
    """clingo's allocation failure (a RuntimeError) mid-event: the event is
    undone, the result is the partial form of a stop, and the code is clasp's 33."""
    import clingo
    from dmapf import app
    from dmapf.options import Options
    from dmapf.validate import validate
    calls = {"n": 0}
    real = clingo.Control.solve

    def failing(self, *args, **kwargs):
        calls["n"] += 1
        if calls["n"] == 3:
            raise RuntimeError("std::bad_alloc")
        return real(self, *args, **kwargs)

    monkeypatch.setattr(clingo.Control, "solve", failing)
    text = (ROOT / "instances" / "figure2.lp").read_text()
    res, code = app.solve_text(text, Options())
    assert code == 33 and res.status == "interrupted"
    assert validate(load_text(text), res) == []


def test_a_leave_announced_online_for_later_freezes_nothing(tmp_path: Path) -> None:
    """issue 19, class 11: leave(2,9) in a batch ends agent 2's plan at 9 at once,
    and a later batch may still hold an event at t=3."""
    inst = tmp_path / "o.lp"
    inst.write_text(ONLINE)
    out = tmp_path / "r.lp"
    stdin = "leave(2,9).\n---\nagent(7). start(7,(1,2)). goal(7,(2,1)). join(7,3).\n---\n"
    proc = subprocess.run([str(BIN / "dmapf"), str(inst), "--online", "--out", str(out)], input=stdin,
                          capture_output=True, text=True, timeout=60)
    answers = proc.stdout.split("---\n")
    assert "plan(2,9," in answers[1] and "plan(2,10," not in answers[1] and "error" not in answers[1]
    assert "event_result(3,solved" in answers[2], answers[2]
    res = read(str(out))
    two = next(a for a in res.plans if a.number == 2)
    assert max(res.plans[two]) == 9
    full = ONLINE + "leave(2,9). agent(7). start(7,(1,2)). goal(7,(2,1)). join(7,3).\n"
    assert validate(load_text(full), res) == []
