"""A rebuilt Control in a process of its own (:mod:`dmapf.worker`).

The child must change nothing but where the memory lives: the same plans as
one process, the same stops, and clear errors when the child fails.  Every
plan goes through the validator (:func:`conftest.solve_and_validate`).
"""
from __future__ import annotations

import os
import signal
import threading
import time

import pytest
from clingo.symbol import Function, Number

from conftest import grid_text, load_text, solve_and_validate
from dmapf import session, worker
from dmapf.grounding import OutOfMemory, Stopped, Stopper, graph_facts
from test_events import random_stream

GRID = graph_facts(load_text("grid(2,1). makespan(1). agent(1). start(1,(0,0)). goal(1,(1,0))."))


def plans(res) -> dict:
    """A result's plans, comparable across runs."""
    return {str(a): sorted((t, str(v)) for t, v in cells.items()) for a, cells in res.plans.items()}


def children(monkeypatch: pytest.MonkeyPatch) -> list:
    """The :class:`~dmapf.worker.ControlProcess` objects made from now on."""
    made = []
    original = worker.ControlProcess.__init__

    def counting(self, *args, **kwargs) -> None:
        made.append(self)
        original(self, *args, **kwargs)

    monkeypatch.setattr(worker.ControlProcess, "__init__", counting)
    return made


@pytest.mark.parametrize("seed,strategy", [(seed, "conflict") for seed in range(4)] + [(0, "retime"), (1, "min-change")])
def test_a_child_process_gives_the_plans_of_one_process(seed: int, strategy: str,
                                                        monkeypatch: pytest.MonkeyPatch) -> None:
    """Rebuilt before every batch and every event, the run in child processes
    gives exactly the plans, statuses and event results of the run in one
    (the retime tier's clingo-dl theory included)."""
    text, on_goal = random_stream(seed)
    monkeypatch.setattr(session, "REBUILD_DEAD_WEIGHT", -1)
    monkeypatch.setattr(session, "REBUILD_DEAD", -10 ** 6)
    made = children(monkeypatch)
    try:
        alone, _ = solve_and_validate(text, on_goal=on_goal, batch=1, strategy=strategy, control_process="no")
    except Exception as err:  # pragma: no cover - an invalid random instance
        pytest.skip(f"instance refused: {err}")
    assert not made
    child, _ = solve_and_validate(text, on_goal=on_goal, batch=1, strategy=strategy, control_process="yes")
    assert len(made) == child.metrics["rebuilds"] > 0
    assert plans(child) == plans(alone)
    assert child.status == alone.status
    assert [e[:3] for e in child.events] == [e[:3] for e in alone.events]


def test_a_child_needs_a_python_interpreter(monkeypatch: pytest.MonkeyPatch) -> None:
    """Embedded in a clingo binary, ``sys.executable`` is no Python: one process then."""
    import sys
    assert worker.available()
    monkeypatch.setattr(sys, "executable", "/usr/bin/clingo")
    assert not worker.available()
    monkeypatch.setattr(sys, "executable", "")
    assert not worker.available()
    monkeypatch.setattr(sys, "executable", "/usr/bin/python3")
    monkeypatch.setattr(os, "name", "nt")
    assert not worker.available()


def test_a_stop_reaches_the_childs_grounding() -> None:
    """gringo cannot be interrupted: the child abandons the part, and the parent
    raises :class:`Stopped` at once and touches that Control no more."""
    stopper = Stopper()
    g = worker.ControlProcess(GRID, stopper)
    g.ground("big(X,Y) :- X = 1..2000, Y = 1..1000.", [])
    threading.Timer(0.1, lambda: setattr(stopper, "flag", True)).start()
    with pytest.raises(Stopped):
        g.solve([], optimize=False)
    assert g.abandoned
    with pytest.raises(Stopped):
        g.ground("a.", [])
    assert g.statistics() == {}
    g.child.proc.kill()


def test_statistics_after_a_stop_in_a_grounding_the_parent_has_not_heard_of(monkeypatch) -> None:
    """A stop that abandons a grounding whose answer is still unread: the
    summary's statistics are empty, not a crash (seen at a KRR-SU time limit)."""
    stopper = Stopper()
    g = worker.ControlProcess(GRID, stopper)
    g.ground("big(X,Y) :- X = 1..2000, Y = 1..1000.", [])
    time.sleep(0.3)  # the child is grounding
    g.child.stop()
    stopper.flag = True
    assert g.statistics() == {}
    assert g.abandoned
    g.child.proc.kill()


def test_an_anytime_solve_in_the_child_returns_its_best_model_at_a_stop() -> None:
    stopper = Stopper()
    g = worker.ControlProcess(GRID, stopper)
    g.ground("{ p(1..60) }. :~ p(X). [-1,X]  #show p/1.", [])
    out = g.solve([], optimize=True)
    assert out.sat and out.proven and len(out.texts) == 60
    # the pigeonhole principle: 12 of 13 pigeons placed at once, the proof that 13 cannot be is hard
    g.ground("pigeon(1..13). hole(1..12). { in(P,H) : hole(H) } <= 1 :- pigeon(P). "
             ":- in(P,H), in(Q,H), P < Q. placed(P) :- in(P,_). :~ pigeon(P), not placed(P). [1,P]", [])
    threading.Timer(0.3, lambda: setattr(stopper, "flag", True)).start()
    out = g.solve([], optimize=True, anytime=True)
    assert out.sat and out.stopped and not out.proven and out.cost[0] <= 1
    g.close()


def test_a_child_that_dies_is_a_clear_error() -> None:
    """The kernel's out-of-memory killer ends a child with SIGKILL: the run
    stops as for clingo running out of memory (exit 33, its result written)."""
    g = worker.ControlProcess(GRID, Stopper())
    os.kill(g.child.proc.pid, signal.SIGKILL)
    with pytest.raises(OutOfMemory, match="process ended"):
        g.solve([], optimize=False)


def test_a_clingo_error_in_the_child_is_raised_in_the_parent() -> None:
    """A grounding is answered later: its error comes with the next call that waits."""
    g = worker.ControlProcess(GRID, Stopper())
    g.ground("p(.", [])
    with pytest.raises(RuntimeError, match="parsing failed"):
        g.solve([], optimize=False)
    g.close()


def test_externals_assumptions_and_cores_cross_the_pipe() -> None:
    """An external assigned in the parent is what the child's solver sees."""
    g = worker.ControlProcess(GRID, Stopper())
    g.ground("#external e(1). #external f(1). p :- e(1). :- f(1), p. #show p/0.", [])
    e, f = Function("e", [Number(1)]), Function("f", [Number(1)])
    g.declare(e)
    g.declare(f)
    assert g.solve([], optimize=False).texts == []
    g.set(e, True)
    assert g.solve([], optimize=False).texts == ["p"]
    g.set(f, True)
    assert g.solve([], optimize=False).sat is False
    assert set(map(str, g.core([], [e, f]).core)) == {"e(1)", "f(1)"}
    g.release(f)
    assert g.solve([], optimize=False).texts == ["p"]
    assert g.solve_calls == 5
    g.close()


def test_the_default_runs_every_rebuilt_control_in_a_child(monkeypatch: pytest.MonkeyPatch) -> None:
    """By default, on an instance with joins: every rebuild in a child, valid plans."""
    made = children(monkeypatch)
    monkeypatch.setattr(session, "REBUILD_DEAD", -10 ** 6)
    agents = {1: ((0, 0), (4, 4)), 2: ((4, 0), (0, 4))}
    extra = "agent(3). start(3,(0,4)). goal(3,(4,0)). join(3,2). agent(4). start(4,(4,4)). goal(4,(0,0)). join(4,3)."
    res, _ = solve_and_validate(grid_text(5, 5, agents, 16, extra=extra), expect="solved")
    assert res.metrics["rebuilds"] == len(made) > 0


def test_a_rebuilt_control_in_a_child_keeps_the_clingo_options(monkeypatch: pytest.MonkeyPatch) -> None:
    """clingo's options reach the child's Control, and ``meta/2`` names them."""
    made = children(monkeypatch)
    monkeypatch.setattr(session, "REBUILD_DEAD", -10 ** 6)
    agents = {1: ((0, 0), (3, 3)), 2: ((3, 0), (0, 3))}
    extra = "agent(3). start(3,(0,3)). goal(3,(3,0)). join(3,2)."
    res, _ = solve_and_validate(grid_text(4, 4, agents, 12, extra=extra), args=["--seed=7", "--rand-freq=0.1"])
    assert made and made[-1].like[("solver", 0, "seed")] == "7"
    assert res.meta["seed"] == "7" and res.meta['clingo("solver.rand_freq")'] == "0.1"


PARENT = """
import sys, time
from dmapf import worker
from dmapf.grounding import Stopper, graph_facts
from dmapf.instance import load_text
g = worker.ControlProcess(graph_facts(load_text(sys.argv[1])), Stopper())
# the pigeonhole principle, 14 into 13: no model, and a long proof
g.ground("p(1..14). h(1..13). 1 { in(P,H) : h(H) } 1 :- p(P). :- in(P,H), in(Q,H), P < Q.", [])
print(g.child.proc.pid, worker._SPARE[0].proc.pid, flush=True)
g.solve([], optimize=False)
"""


def test_the_children_end_with_their_parent(tmp_path) -> None:
    """A parent killed outright (SIGKILL, no cleanup) leaves no child behind,
    not even one in the middle of a long solve call."""
    import subprocess
    import sys
    import time
    text = "grid(2,1). makespan(1). agent(1). start(1,(0,0)). goal(1,(1,0))."
    parent = subprocess.Popen([sys.executable, "-c", PARENT, text], stdout=subprocess.PIPE, text=True)
    pids = [int(p) for p in parent.stdout.readline().split()]
    time.sleep(0.5)  # the solve call is running
    assert all(os.path.exists(f"/proc/{p}") for p in pids)
    parent.kill()
    parent.wait()
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline and any(_alive(p) for p in pids):
        time.sleep(0.05)
    assert not any(_alive(p) for p in pids)


def _alive(pid: int) -> bool:
    """Whether a process runs (a zombie, reparented and not yet reaped, does not)."""
    try:
        with open(f"/proc/{pid}/stat") as stat:
            return stat.read().split(")")[-1].split()[0] != "Z"
    except OSError:
        return False


def stream_text(joins: int = 40, seed: int = 3) -> str:
    """A 10x10 grid, two agents, then one joiner every two steps (it rebuilds three times)."""
    import random
    rng = random.Random(seed)
    cells = [(x, y) for x in range(10) for y in range(10)]
    extra = []
    for k in range(3, 3 + joins):
        s, g = rng.sample(cells, 2)
        extra.append(f"agent({k}). start({k},({s[0]},{s[1]})). goal({k},({g[0]},{g[1]})). join({k},{2 * (k - 2)}).")
    return grid_text(10, 10, {1: ((0, 0), (9, 9)), 2: ((9, 0), (0, 9))}, 30, extra=" ".join(extra))


@pytest.mark.parametrize("group", [False, True])
def test_a_signal_to_an_online_run_with_children_stops_it_and_them(group: bool, tmp_path) -> None:
    """Online, after rebuilds (children running, a spare waiting): SIGTERM to the
    parent, or SIGINT to its whole process group as a terminal's Ctrl-C, stops
    the run with exit 1 and a valid result, and no child outlives it."""
    import subprocess
    from conftest import BIN, ROOT
    from dmapf.bench_runner import _descendants
    from dmapf.instance import load
    from dmapf.result import read
    from dmapf.validate import validate
    inst = tmp_path / "stream.lp"
    inst.write_text(stream_text())
    out = tmp_path / "r.lp"
    proc = subprocess.Popen([str(BIN / "dmapf"), str(inst), "--online", "--on-goal", "vanish", "--horizon",
                             "relative", "--out", str(out), "--trace"], cwd=ROOT, stdin=subprocess.PIPE,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
    while proc.stdout.readline().strip() != "---":  # the instance is answered: dmapf now reads batches
        pass
    children = _descendants(proc.pid)
    assert children, "no Control process after the rebuilds"
    if group:
        os.killpg(proc.pid, signal.SIGINT)
    else:
        proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=20)
    assert proc.returncode == 1 and "Traceback" not in err, err[-2000:]
    assert "rebuilt the Control" in err
    res = read(str(out))
    assert res.status == "interrupted"
    assert validate(load([str(inst)]), res, on_goal="vanish", horizon="relative") == []
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline and any(_alive(p) for p in children):
        time.sleep(0.05)
    assert not any(_alive(p) for p in children)


def test_stats_print_the_memory_of_the_control_processes(tmp_path) -> None:
    """``--stats``: this process's peak and the largest Control process's."""
    import re
    import subprocess
    from conftest import BIN, ROOT
    inst = tmp_path / "stream.lp"
    inst.write_text(stream_text())
    out = tmp_path / "r.lp"
    args = [str(BIN / "dmapf"), str(inst), "--on-goal", "vanish", "--horizon", "relative", "-q", "--stats",
            "--out", str(out)]
    proc = subprocess.run(args, cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert re.search(r"Memory       : \d+ MB peak \(and \d+ MB in the largest Control process\)", proc.stdout)
    alone = subprocess.run(args + ["--control-process", "no"], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert re.search(r"Memory       : \d+ MB peak\n", alone.stdout)
    from dmapf.instance import load
    from dmapf.result import read
    from dmapf.validate import validate
    assert validate(load([str(inst)]), read(str(out)), on_goal="vanish", horizon="relative") == []


def test_no_process_to_be_had_keeps_the_control_in_this_one(monkeypatch: pytest.MonkeyPatch) -> None:
    """A process limit (fork fails): the rebuilt Control stays in this process, and the run goes on."""
    import subprocess

    def refuse(*args, **kwargs):
        raise BlockingIOError(11, "Resource temporarily unavailable")

    monkeypatch.setattr(subprocess, "Popen", refuse)
    monkeypatch.setattr(worker, "_SPARE", [])
    monkeypatch.setattr(session, "REBUILD_DEAD", -10 ** 6)
    agents = {1: ((0, 0), (4, 4)), 2: ((4, 0), (0, 4))}
    extra = "agent(3). start(3,(0,4)). goal(3,(4,0)). join(3,2)."
    from dmapf.report import EventLog
    events = EventLog(None)
    res, _ = solve_and_validate(grid_text(5, 5, agents, 16, extra=extra), expect="solved", log=events)
    assert res.metrics["rebuilds"] > 0
    assert any("no process for the Control" in step.text for step in events.steps)


def test_a_child_killed_mid_event_stops_the_run_like_out_of_memory(monkeypatch: pytest.MonkeyPatch) -> None:
    """The kernel kills a rebuilt Control's process in the middle of an event:
    the event is undone, the result is the valid partial form of a stop, and
    the code is clasp's 33 (as for clingo's own allocation failure)."""
    from dmapf import app
    from dmapf.options import Options
    from dmapf.validate import validate
    monkeypatch.setattr(session, "REBUILD_DEAD", -10 ** 6)
    real = worker.ControlProcess.solve
    calls = {"n": 0}

    def killing(self, *args, **kwargs):
        calls["n"] += 1
        if calls["n"] == 3:
            os.kill(self.child.proc.pid, signal.SIGKILL)
            self.child.proc.wait()
        return real(self, *args, **kwargs)

    monkeypatch.setattr(worker.ControlProcess, "solve", killing)
    text = stream_text(joins=12)
    res, code = app.solve_text(text, Options(on_goal="vanish", horizon="relative"))
    assert calls["n"] >= 3
    assert code == 33 and res.status == "interrupted"
    assert validate(load_text(text), res, on_goal="vanish", horizon="relative") == []
