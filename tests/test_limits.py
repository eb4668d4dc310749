"""Exit codes, time limits, signals, atomic results and the online protocol."""
from __future__ import annotations

import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from dmapf import generate
from dmapf.instance import load
from dmapf.result import read
from dmapf.validate import validate

ROOT = Path(__file__).resolve().parents[1]
DMAPF = [str(ROOT / ".venv" / "bin" / "dmapf")] if (ROOT / ".venv" / "bin" / "dmapf").exists() \
    else [sys.executable, "-c", "from dmapf import app; app.cli()"]


def run(args, **kw) -> subprocess.CompletedProcess:
    """Run the dmapf command."""
    return subprocess.run(DMAPF + [str(a) for a in args], cwd=ROOT, capture_output=True, text=True, **kw)


def check_valid(inst_path: Path, out: Path, **opts) -> None:
    """The result file exists, parses, and the validator accepts it."""
    inst = load([str(inst_path)])
    res = read(str(out))
    assert validate(inst, res, **opts) == []


@pytest.fixture()
def big(tmp_path: Path) -> Path:
    """A plain MAPF instance that takes well over a second to solve."""
    path = tmp_path / "big.lp"
    path.write_text(generate.plain(40, 40, seed=3, makespan=80))
    return path


def test_exit_code_solved(tmp_path: Path) -> None:
    out = tmp_path / "r.lp"
    proc = run([ROOT / "instances" / "figure1.lp", "--out", out])
    assert proc.returncode in (10, 30)
    check_valid(ROOT / "instances" / "figure1.lp", out)
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".dmapf-")]


def test_exit_code_unsolvable(tmp_path: Path) -> None:
    inst = tmp_path / "swap.lp"
    inst.write_text("grid(3,1). makespan(6). agent(1..2). start(1,(0,0)). goal(1,(2,0)). "
                    "start(2,(2,0)). goal(2,(0,0)).\n")
    out = tmp_path / "r.lp"
    proc = run([inst, "--out", out])
    assert proc.returncode == 20
    res = read(str(out))
    assert res.status == "unsolved" and sorted(a.number for a in res.unplaced) == [1, 2]


def test_exit_code_invalid(tmp_path: Path) -> None:
    inst = tmp_path / "bad.lp"
    inst.write_text("grid(3,3). makespan(4). agent(1). strat(1,(0,0)). goal(1,(2,2)).\n")
    out = tmp_path / "r.lp"
    proc = run([inst, "--out", out])
    assert proc.returncode == 65
    assert proc.stderr.startswith("dmapf: invalid input:") and "strat(1,(0,0))" in proc.stderr
    assert "Traceback" not in proc.stderr and not out.exists()


def test_script_in_instance_is_refused(tmp_path: Path) -> None:
    inst = tmp_path / "evil.lp"
    inst.write_text('#script (python)\nimport os\nos.system("touch /tmp/dmapf-pwned")\n#end.\n'
                    "grid(2,1). makespan(1). agent(1). start(1,(0,0)). goal(1,(1,0)).\n")
    proc = run([inst])
    assert proc.returncode == 65 and "#script" in proc.stderr.splitlines()[0]


def test_time_limit_writes_a_clean_result(big: Path, tmp_path: Path) -> None:
    out = tmp_path / "r.lp"
    proc = run([big, "--time-limit", "0.3", "--out", out])
    assert proc.returncode == 1, proc.stderr
    res = read(str(out))
    assert res.status == "interrupted"  # not "unsolved", which is a proof
    assert res.unplaced  # the agents left unplaced are named
    check_valid(big, out)


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_signals_write_a_clean_result(big: Path, tmp_path: Path, sig: int) -> None:
    out = tmp_path / "r.lp"
    proc = subprocess.Popen(DMAPF + [str(big), "--out", str(out)], cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    time.sleep(1.0)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode in (1, 10, 30), err  # 10/30 only if it finished before the signal
    assert "Traceback" not in err
    check_valid(big, out)


def test_online_session(tmp_path: Path) -> None:
    inst = tmp_path / "online.lp"
    inst.write_text("grid(5,5). makespan(30). agent(1). start(1,(0,0)). goal(1,(4,4)).\n")
    session = ("agent(2). start(2,(4,4)). goal(2,(0,0)). join(2,3).\n---\n"
               "block((2,2),5).\n---\n"
               "leave(7,9).\n---\n")
    proc = run([inst, "--online"], input=session, timeout=60)
    answers = proc.stdout.split("---\n")
    assert len(answers) == 5  # initial plans, three answers, and the empty tail
    assert "plan(1,0,(0,0))." in answers[0]
    assert "event_result(3,solved," in answers[1] and "plan(2,3,(4,4))." in answers[1]
    assert "event_result(5," in answers[2]
    assert answers[3].startswith('error("leave(7,9): unknown agent 7")')


def test_same_input_same_plans(tmp_path: Path) -> None:
    """Determinism: two runs of one instance give byte-identical plans."""
    outs = []
    for i in range(2):
        out = tmp_path / f"r{i}.lp"
        proc = run([ROOT / "instances" / "figure2.lp", "--out", out])
        assert proc.returncode in (10, 30)
        check_valid(ROOT / "instances" / "figure2.lp", out)
        outs.append([line for line in out.read_text().splitlines() if line.startswith(("plan(", "changed("))])
    assert outs[0] == outs[1]


def test_an_internal_error_exits_70_not_65(tmp_path: Path) -> None:
    """A bug is not invalid input: exit 70 (EX_SOFTWARE) with the traceback, and no result file."""
    out = tmp_path / "r.lp"
    code = ("from dmapf import app, method\n"
            "def boom(self):\n    raise KeyError('simulated bug')\n"
            "method.Method.run = boom\n"
            f"app.cli([{str(ROOT / 'instances' / 'figure1.lp')!r}, '--out', {str(out)!r}])\n")
    proc = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 70, (proc.returncode, proc.stderr)
    assert "internal error" in proc.stderr and "simulated bug" in proc.stderr and not out.exists()
