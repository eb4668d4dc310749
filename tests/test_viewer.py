"""Tests of the interactive HTML viewer (:mod:`dmapf.viewer`, ``dmapf-render --html``).

The data tests decode the embedded plans the way the page does and compare
them with the result.  The browser tests open the page in a real headless
Chromium (``--dump-dom``): the URL fragment sets the time (``#t=5``) and
presses the step buttons (``&step=2``); the page mirrors the positions it
drew in ``<pre id="dmapf-state">``, which is compared with the plans.
They are skipped when no Chromium binary is installed.  The solved
instance goes through the validator (``solve_and_validate``).
"""
from __future__ import annotations

import html
import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path
from typing import Dict, List, Optional, Tuple

import pytest
from clingo.symbol import Number, Symbol

from conftest import ROOT, load_text, solve_and_validate
from dmapf import render, viewer
from dmapf.instance import Instance
from dmapf.result import Result, write

Stream = Tuple[Instance, Result, Path]

#: join at 2, a block at 5 on agent 1's route, agent 3 leaves after 9
STREAM = """\
grid(5,5).
obstacle((1,1)). obstacle((3,1)). obstacle((1,3)). obstacle((3,3)).
agent(1..3).
start(1,(0,0)). goal(1,(4,4)).
start(2,(4,0)). goal(2,(0,4)).
start(3,(2,4)). goal(3,(4,2)). join(3,2). leave(3,9).
block((4,3),5).
makespan(14).
"""

CHROMIUM_NAMES = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable", "chrome")


def chromium() -> Optional[str]:
    """A Chromium (or Chrome) binary on PATH, or ``None``."""
    for name in CHROMIUM_NAMES:
        found = shutil.which(name)
        if found:
            return found
    return None


needs_chromium = pytest.mark.skipif(chromium() is None, reason="no chromium binary found (apt-get install chromium)")


@pytest.fixture(scope="module")
def stream(tmp_path_factory: pytest.TempPathFactory) -> Stream:
    """The solved (and validated) stream, and its viewer page."""
    res, _code = solve_and_validate(STREAM, expect="solved")
    inst = load_text(STREAM)
    out = tmp_path_factory.mktemp("viewer") / "stream.html"
    viewer.write_html(inst, res, str(out), title="stream")
    return inst, res, out


def expected(inst: Instance, res: Result, t: int) -> Dict[str, Optional[List[int]]]:
    """Where each agent must be drawn at time ``t``, straight from the plans."""
    out: Dict[str, Optional[List[int]]] = {}
    for a in inst.agents:
        plan = res.plans.get(a, {})
        leave = inst.leaves.get(a)
        if not plan or t < min(plan) or (t > max(plan) and leave is not None and t >= leave):
            out[str(a)] = None
        else:
            v = plan.get(t, plan[max(plan)])
            out[str(a)] = [v.arguments[0].number, v.arguments[1].number]
    return out


def decode(runs: List[int], length: int) -> List[int]:
    """The page's run-length decoding of an agent's cells."""
    out: List[int] = []
    for i in range(0, len(runs), 2):
        out += [runs[i]] * runs[i + 1]
    return out[:length]


# -- data ---------------------------------------------------------------------------

def test_embedded_plans(stream: Stream) -> None:
    """The run-length encoded cells decode to the plans, absences included."""
    inst, res, _page = stream
    data = viewer.viewer_data(inst, res)
    width, horizon = data["w"], data["T"]
    for a in data["agents"]:
        cells = decode(a["p"], horizon + 1)
        assert len(cells) == horizon + 1
        for t, c in enumerate(cells):
            want = expected(inst, res, t)[a["id"]]
            assert (None if c < 0 else [c % width, c // width]) == want, (a["id"], t)


def test_free_cells_and_events(stream: Stream) -> None:
    """The map's run lengths, the timeline's events and the blocks."""
    inst, res, _page = stream
    data = viewer.viewer_data(inst, res)
    runs, free = data["free"], []
    for i, n in enumerate(runs):
        free += [i % 2 == 1] * n
    assert len(free) == 25 and free.count(False) == 4 and not free[1 * 5 + 1]
    kinds = {(e["kind"], e["t"]) for e in data["events"]}
    assert {("join", 2), ("block", 5), ("leave", 9)} <= kinds
    assert {("result", t) for t, *_rest in res.events} <= kinds
    assert data["blocks"] == [[3 * 5 + 4, 5]]


def test_frozen_prefix_and_delay() -> None:
    """With path/3: frozen up to the last event before the plan departs; same route = delay."""
    text = ("grid(4,1). makespan(6). agent(1;2). start(1,(0,0)). goal(1,(3,0)). start(2,(3,0)). goal(2,(3,0)).\n"
            "path(1,0,(0,0)). path(1,1,(1,0)). path(1,2,(2,0)). path(1,3,(3,0)). join(2,2).\n")
    inst = load_text(text)
    cell = {v.arguments[0].number: v for v in inst.vertices}
    waits = {0: cell[0], 1: cell[1], 2: cell[1], 3: cell[2], 4: cell[3], 5: cell[3], 6: cell[3]}
    res = Result(status="solved", plans={Number(1): waits}, changed={Number(1)})
    assert viewer.event_times(inst, res) == [2]
    assert viewer.departure(inst.paths[Number(1)], waits) == 2
    # no event before the departure at 2: frozen up to the step before it
    assert viewer.frozen_until(inst, res, Number(1), [2]) == 1
    # with an event at 1 (say a block elsewhere) the prefix ends there
    assert viewer.frozen_until(inst, res, Number(1), [1, 2]) == 1
    assert viewer.frozen_until(inst, res, Number(1), [0, 2]) == 0
    assert viewer.route(inst.paths[Number(1)], 0) == viewer.route(waits, 0)
    delays = [e for e in viewer.timeline(inst, res, _layout(inst)) if e["kind"] == "delay"]
    assert [(e["t"], e["text"]) for e in delays] == [(1, "agent 1 delayed (same route)")]


def _layout(inst: Instance) -> render.Layout:
    """The drawing layout of an instance."""
    return render.layout(inst)


def test_stream_frozen_prefix(stream: Stream) -> None:
    """Agents replanned at a later event have a frozen prefix up to that event."""
    inst, res, _page = stream
    data = viewer.viewer_data(inst, res)
    changing = [t for t, _s, changed, _ms in res.events if changed > 0]
    for a in data["agents"]:
        if a["x"]:
            assert a["f"] in changing, a
        else:
            assert a["f"] == -1


def test_page_is_self_contained(stream: Stream) -> None:
    """No network: nothing is loaded from elsewhere; the data parses."""
    _inst, _res, page = stream
    text = page.read_text()
    assert text.startswith("<!DOCTYPE html>") and "<canvas" in text
    assert not re.search(r"""(src|href)\s*=\s*["']?(https?:)?//""", text), "the page loads something"
    assert "http://" not in text and "https://" not in text
    payload = re.search(r'<script type="application/json" id="dmapf-data">(.*?)</script>', text, re.S)
    assert payload and "</" not in payload.group(1)
    assert json.loads(payload.group(1))["T"] >= 9


def test_html_without_matplotlib(stream: Stream, tmp_path: Path) -> None:
    """``dmapf-render --html`` works where matplotlib cannot be imported; ``--png`` says why not."""
    _inst, res, _page = stream
    (tmp_path / "inst.lp").write_text(STREAM)
    write(str(tmp_path / "res.lp"), res)

    def run(option: str, name: str) -> subprocess.CompletedProcess:
        code = ("import sys; sys.modules['matplotlib'] = None\n"
                "from dmapf import render\n"
                f"sys.exit(render.main([{str(tmp_path / 'inst.lp')!r}, {str(tmp_path / 'res.lp')!r},"
                f" {option!r}, {str(tmp_path / name)!r}]))\n")
        return subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=120)

    proc = run("--html", "v.html")
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / "v.html").read_text().startswith("<!DOCTYPE html>")
    proc = run("--png", "v.png")
    assert proc.returncode == 1, proc.stderr
    assert proc.stderr.splitlines() == [
        "dmapf-render --png/--gif needs matplotlib: pip install 'dmapf[viz]' (--html and --svg need neither)"]


# -- in a real browser --------------------------------------------------------------------

def drawn(page: Path, fragment: str, tmp_path: Path) -> dict:
    """Open the page at ``#fragment`` in headless Chromium; the state it published."""
    cmd = [chromium(), "--headless", "--no-sandbox", "--disable-gpu", "--no-first-run",
           f"--user-data-dir={tmp_path / 'profile'}", "--window-size=900,700", "--dump-dom",
           f"{page.as_uri()}#{fragment}"]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    found = re.search(r'<pre id="dmapf-state"[^>]*>(.*?)</pre>', proc.stdout, re.S)
    assert found, f"no state in the page (exit {proc.returncode}):\n{proc.stderr[-2000:]}"
    return json.loads(html.unescape(found.group(1)))


@needs_chromium
def test_browser_positions(stream: Stream, tmp_path: Path) -> None:
    """At t=6 (after the join, during the block) every agent is drawn where its plan says."""
    inst, res, page = stream
    state = drawn(page, "t=6", tmp_path)
    assert state["t"] == 6
    assert state["positions"] == expected(inst, res, 6)


@needs_chromium
def test_browser_steps(stream: Stream, tmp_path: Path) -> None:
    """The step buttons: from t=8 two steps forward is t=10 (agent 3 has left)."""
    inst, res, page = stream
    state = drawn(page, "t=8&step=2", tmp_path)
    assert state["t"] == 10
    assert state["positions"] == expected(inst, res, 10)
    assert state["positions"]["3"] is None
