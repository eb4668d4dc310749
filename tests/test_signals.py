"""Stopping at any phase (issue 15): a signal or the time limit at a random
moment of a long run of each strategy ends it with exit 1 and a valid
``status(interrupted)`` result.

The bound on the time to stop is behaviour, not speed: the uninterrupted
runs take far longer than the moment of the signal (on
``instances/crowded20.lp`` conflict and enumerate 7 s, retime 16 s,
min-change and replan-all over 30 s; the 16x16 instance before it had
become too easy, retime ending at 2.1 s of a 2.5 s range).  The moments are drawn from a seeded generator,
so a failure can be replayed.
"""
from __future__ import annotations

import random
import signal
import subprocess
import time
from pathlib import Path

import pytest

from dmapf.instance import load
from dmapf.options import STRATEGIES
from dmapf.result import read
from dmapf.validate import validate

ROOT = Path(__file__).resolve().parents[1]
DMAPF = str(ROOT / ".venv" / "bin" / "dmapf")
CROWDED = ROOT / "instances" / "crowded20.lp"
#: seconds from the signal to the exit: generous (the README promises 2 s)
BOUND = 20.0


def check_interrupted(out: Path) -> None:
    """The result of a stopped run: status interrupted, and valid."""
    res = read(str(out))
    assert res.status == "interrupted"
    assert validate(load([str(CROWDED)]), res) == []


@pytest.mark.parametrize("strategy", STRATEGIES)
def test_a_signal_at_a_random_moment_stops_cleanly(strategy: str, tmp_path: Path) -> None:
    rng = random.Random(f"stop-{strategy}")
    for attempt in range(2):
        out = tmp_path / f"r{attempt}.lp"
        moment, sig = rng.uniform(0.0, 2.5), rng.choice([signal.SIGINT, signal.SIGTERM, signal.SIGHUP])
        proc = subprocess.Popen([DMAPF, str(CROWDED), "--strategy", strategy, "--out", str(out), "--trace"],
                                cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        first = proc.stderr.readline()  # the method has started (Python's own start-up is not dmapf's)
        assert first.startswith("[trace"), first
        time.sleep(moment)
        sent = time.monotonic()
        proc.send_signal(sig)
        try:
            _, err = proc.communicate(timeout=BOUND)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.communicate()
            pytest.fail(f"{strategy}: {sig.name} at {moment:.2f} s not honoured within {BOUND} s")
        waited = time.monotonic() - sent
        assert proc.returncode == 1, (strategy, moment, sig.name, waited, err[-2000:])
        assert "Traceback" not in err
        check_interrupted(out)


@pytest.mark.parametrize("strategy", ["conflict", "min-change"])
def test_the_time_limit_stops_cleanly(strategy: str, tmp_path: Path) -> None:
    out = tmp_path / "r.lp"
    proc = subprocess.run([DMAPF, str(CROWDED), "--strategy", strategy, "--time-limit=1.5", "--out", str(out),
                           "--outf=2"], cwd=ROOT, capture_output=True, text=True, timeout=1.5 + BOUND)
    assert proc.returncode == 1, proc.stderr[-2000:]
    check_interrupted(out)
    import json
    doc = json.loads(proc.stdout)
    assert doc["Result"] == "UNKNOWN" and doc["Interrupted"] is True
    assert "status(interrupted)" in doc["Call"][-1]["Witnesses"][-1]["Value"]


def test_a_second_signal_ends_at_once_and_leaves_no_partial_file(tmp_path: Path) -> None:
    out = tmp_path / "r.lp"
    out.write_text("% an earlier result\n")
    proc = subprocess.Popen([DMAPF, str(CROWDED), "--strategy", "min-change", "--out", str(out)],
                            cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    time.sleep(1.0)
    proc.send_signal(signal.SIGINT)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=BOUND)
    assert proc.returncode == 1
    text = out.read_text()  # either the earlier file or a whole new result, never a part
    assert text == "% an earlier result\n" or read(str(out)).status == "interrupted"
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".dmapf-")]


@pytest.mark.parametrize("fmt", ["facts", "json"])
def test_a_signal_while_online_waits_for_a_batch_stops_cleanly(fmt: str, tmp_path: Path) -> None:
    out = tmp_path / "r.lp"
    figure2 = ROOT / "instances" / "figure2.lp"
    proc = subprocess.Popen([DMAPF, str(figure2), "--online", "--format", fmt, "--out", str(out)], cwd=ROOT,
                            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    first = proc.stdout.readline()  # the instance's answer has begun: dmapf now reads batches
    assert first.strip()
    if fmt == "facts":
        while proc.stdout.readline().strip() != "---":
            pass
    time.sleep(0.2)
    proc.send_signal(signal.SIGHUP if fmt == "json" else signal.SIGTERM)
    try:
        _, err = proc.communicate(timeout=BOUND)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.communicate()
        pytest.fail("a signal while waiting for a batch was not honoured")
    assert proc.returncode == 1 and "Traceback" not in err, err
    res = read(str(out))
    assert res.status == "interrupted" and validate(load([str(figure2)]), res) == []


def test_clingo_main_lp_stops_with_exit_1_and_a_valid_result(tmp_path: Path) -> None:
    out = tmp_path / "r.lp"
    proc = subprocess.Popen([str(ROOT / ".venv" / "bin" / "clingo"), "main.lp", str(CROWDED), "-c", f'out="{out}"',
                             "-c", "trace=1"], cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert proc.stderr.readline().startswith("[trace")
    time.sleep(1.0)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=BOUND)
    assert proc.returncode == 1 and "Traceback" not in err, err[-2000:]
    check_interrupted(out)


def test_a_signal_while_reading_a_large_instance_stops_at_once(tmp_path: Path) -> None:
    """issue 19, class 2: reading and checking a 1000x1000 grid takes many
    seconds; a signal then ends the run at once (exit 1, nothing planned, no result)."""
    inst = tmp_path / "big.lp"
    inst.write_text("grid(1000,1000). makespan(3). agent(1). start(1,(0,0)). goal(1,(1,1)).\n")
    out = tmp_path / "r.lp"
    proc = subprocess.Popen([DMAPF, str(inst), "--out", str(out)], cwd=ROOT, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    time.sleep(1.5)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=BOUND)
    assert proc.returncode == 1 and "stopped while reading" in err and "Traceback" not in err, err
    assert not out.exists()


def test_a_stop_during_a_long_grounding_is_not_delayed_by_it() -> None:
    """gringo cannot be interrupted: a part grounds in a worker thread, and a
    stop while it runs raises at once; the Control is then abandoned (every
    later call raises too, and no statistics are read from it)."""
    import threading

    from clingo.symbol import Function, Number

    from dmapf.grounding import Grounder, Stopped, Stopper, graph_facts
    from dmapf.instance import load_text

    stopper = Stopper()
    g = Grounder(graph_facts(load_text("grid(2,1). makespan(1). agent(1). start(1,(0,0)). goal(1,(1,0)).")), stopper)
    threading.Timer(0.05, lambda: setattr(stopper, "flag", True)).start()
    with pytest.raises(Stopped):  # a million atoms: over a second, far longer than the 50 ms
        g.ground("big(X,Y) :- X = 1..1000, Y = 1..1000.", [])
    assert g.abandoned
    with pytest.raises(Stopped):
        g.set(Function("fixed", [Number(0)]), True)
    assert g.statistics() == {}
