"""Plan quality: replanned agents take short paths and do not wander."""
from __future__ import annotations

from collections import deque
from pathlib import Path

from dmapf import app
from dmapf.options import Options
from dmapf.state import arrival as arrival_time
from dmapf.instance import load
from dmapf.validate import validate

ROOT = Path(__file__).resolve().parents[1]

# agent 1 waits in a pocket; agent 2 joins and has exactly one shortest free
# route, around the obstacle wall on the right (x=4), while x<=3 is blocked
# at y=2 except for the gap at (4,2)
SHORTEST = """grid(5,5).
obstacle((0,2)). obstacle((1,2)). obstacle((2,2)). obstacle((3,2)).
makespan(16).
agent(1). start(1,(0,0)). goal(1,(0,0)). path(1,0,(0,0)).
agent(2). start(2,(0,4)). goal(2,(0,1)).
"""


def bfs_length(inst, source, target) -> int:
    """Shortest path length by breadth-first search (independent of dmapf)."""
    dist = {source: 0}
    queue = deque([source])
    while queue:
        u = queue.popleft()
        for v in inst.adj[u]:
            if v not in dist:
                dist[v] = dist[u] + 1
                queue.append(v)
    return dist[target]


def solve(tmp_path: Path, text: str, **opts):
    """Solve, validate, and return the result."""
    path = tmp_path / "inst.lp"
    path.write_text(text)
    inst = load([str(path)])
    res, code = app.solve_text(text, Options(**opts))
    assert code in (10, 30)
    assert validate(inst, res) == []
    return inst, res


def test_the_replanned_agent_takes_the_shortest_path(tmp_path: Path) -> None:
    inst, res = solve(tmp_path, SHORTEST)
    a = inst.agents[1]
    cells = res.plans[a]
    arrival = arrival_time(cells, inst.goal[a])
    assert arrival == bfs_length(inst, inst.start[a], inst.goal[a])
    assert res.metrics["wander"] == 0
    assert res.metrics["soc"] == res.metrics["soc_lb"]


def test_quality_any_gives_valid_plans(tmp_path: Path) -> None:
    text = (ROOT / "instances" / "figure1.lp").read_text()
    _, res = solve(tmp_path, text, quality="any")
    assert res.status == "solved"


def test_examples_do_not_wander(tmp_path: Path) -> None:
    for name in ("figure1.lp", "random20x20.lp"):
        _, res = solve(tmp_path, (ROOT / "instances" / name).read_text())
        assert res.metrics["wander"] == 0, name
        assert res.metrics["soc"] >= res.metrics["soc_lb"]
