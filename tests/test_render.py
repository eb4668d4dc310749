"""Tests of :mod:`dmapf.render` and :mod:`dmapf.visualizer` on hand-made results."""
from __future__ import annotations

import gc
import weakref
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Dict, Iterator, Tuple

import pytest
from clingo.symbol import Number

from dmapf import render, visualizer
from dmapf.importers import read_map
from dmapf.instance import EXIT_INVALID, InputError, Instance, load, xy
from dmapf.result import Result, write

PNG = b"\x89PNG\r\n\x1a\n"

# 6x4, agent 3 joins at 2, agent 2 is replanned, (5,1) is blocked from t=3
INSTANCE = """\
% hand-made render example
#program base.
grid(6,4).
obstacle((1,1);(2,1);(4,1)). obstacle((4,2)). obstacle((1,3)).
agent(1..4).
start(1,(0,0)). goal(1,(5,0)).
start(2,(5,3)). goal(2,(0,2)).
start(3,(3,1)). goal(3,(3,3)). join(3,2).
start(4,(0,1)). goal(4,(0,3)).
path(1,0,(0,0)). path(1,1,(1,0)). path(1,2,(2,0)). path(1,3,(3,0)). path(1,4,(4,0)). path(1,5,(5,0)).
path(2,0,(5,3)). path(2,1,(4,3)). path(2,2,(3,3)). path(2,3,(3,2)). path(2,4,(2,2)). path(2,5,(1,2)). path(2,6,(0,2)).
path(4,0,(0,1)). path(4,1,(0,2)). path(4,2,(0,3)).
block((5,1),3).
makespan(8).
"""

PLANS: Dict[int, Dict[int, Tuple[int, int]]] = {
    1: {0: (0, 0), 1: (1, 0), 2: (2, 0), 3: (3, 0), 4: (4, 0), 5: (5, 0), 6: (5, 0)},
    2: {0: (5, 3), 1: (4, 3), 2: (3, 3), 3: (2, 3), 4: (2, 2), 5: (1, 2), 6: (0, 2)},
    3: {2: (3, 1), 3: (3, 2), 4: (3, 3), 5: (3, 3), 6: (3, 3)},
    4: {0: (0, 1), 1: (0, 2), 2: (0, 3), 3: (0, 3), 4: (0, 3), 5: (0, 3), 6: (0, 3)},
}


@pytest.fixture
def example(tmp_path: Path) -> Tuple[Instance, Result, Path, Path]:
    """The instance, a valid hand-written result, and their files."""
    inst_file = tmp_path / "inst.lp"
    inst_file.write_text(INSTANCE)
    res = Result(status="solved", metrics={"time_ms": 42})
    res.plans = {Number(a): {t: xy(*c) for t, c in plan.items()} for a, plan in PLANS.items()}
    res.changed = {Number(2), Number(3)}
    res_file = tmp_path / "res.lp"
    write(str(res_file), res)
    return load([str(inst_file)]), res, inst_file, res_file


# -- mapf-visualizer export ---------------------------------------------------

def test_export_round_trip(example) -> None:
    inst, res, _i, _r = example
    text = visualizer.export(inst, res, "tiny.map")
    lines = text.splitlines()
    assert lines[:7] == ["agents=4", "map_file=tiny.map", "solver=dmapf", "solved=1",
                         "soc=15", "makespan=6", "comp_time=42"]
    assert lines[9] == "solution="
    assert lines[10] == "0:(0,0),(5,3),(3,1),(0,1),"  # agent 3 joins at 2: shown at its first position
    assert all(line.endswith(",") for line in lines[10:])
    data = visualizer.parse(text)
    assert data["agents"] == 4 and data["soc"] == 15 and data["makespan"] == 6 and data["comp_time"] == 42
    assert data["starts"] == [(0, 0), (5, 3), (3, 1), (0, 1)]
    assert data["goals"] == [(5, 0), (0, 2), (3, 3), (0, 3)]
    assert len(data["solution"]) == 7
    for t, row in enumerate(data["solution"]):
        for i, a in enumerate((1, 2, 3, 4)):
            plan = PLANS[a]
            assert row[i] == plan.get(t, plan[min(plan)])


def test_export_metrics_and_status(example) -> None:
    inst, res, _i, _r = example
    res.metrics.update(soc=99, makespan=7)
    res.status = "unsatisfiable"
    data = visualizer.parse(visualizer.export(inst, res, "m.map", solver="other"))
    assert (data["soc"], data["makespan"], data["solved"], data["solver"]) == (99, 7, 0, "other")


def test_export_last_position_after_plan(example) -> None:
    inst, res, _i, _r = example
    del res.plans[Number(1)][6]  # agent 1's plan ends at 5
    res.plans[Number(2)][7] = xy(0, 2)
    data = visualizer.parse(visualizer.export(inst, res, "m.map"))
    assert len(data["solution"]) == 8
    assert data["solution"][7][0] == (5, 0)


def test_parse_refuses_garbage() -> None:
    with pytest.raises(ValueError, match="expected 'key=value'"):
        visualizer.parse("agents=1\nnonsense\n")
    with pytest.raises(ValueError, match="time step 2, expected 1"):
        visualizer.parse("agents=1\nsolution=\n0:(1,1),\n2:(1,1),\n")
    with pytest.raises(ValueError, match="has 2 positions for agents=1"):
        visualizer.parse("agents=1\nsolution=\n0:(1,1),(2,2),\n")


def test_write_map_round_trip(example, tmp_path: Path) -> None:
    inst, _res, _i, _r = example
    text = visualizer.write_map(inst)
    assert text.splitlines()[:5] == ["type octile", "height 4", "width 6", "map", "......"]
    path = tmp_path / "out.map"
    path.write_text(text)
    grid = read_map(str(path))
    assert {(x, y) for y, row in enumerate(grid.blocked) for x, b in enumerate(row) if b} \
        == {(1, 1), (2, 1), (4, 1), (4, 2), (1, 3)}


def graph_instance(tmp_path: Path, vertices: str, edges: str) -> Tuple[Instance, Result]:
    path = tmp_path / "graph.lp"
    path.write_text(f"{vertices}\n{edges}\nagent(1). start(1,1). goal(1,4). makespan(3).\n")
    res = Result(plans={Number(1): {0: Number(1), 1: Number(2), 2: Number(4)}})
    return load([str(path)]), res


def test_export_needs_grid_vertices(tmp_path: Path) -> None:
    inst, res = graph_instance(tmp_path, "vertex(1..4).", "edge(1,2). edge(2,1). edge(2,4). edge(4,2).")
    with pytest.raises(InputError, match=r"needs grid vertices \(X,Y\)"):
        visualizer.export(inst, res, "x.map")
    with pytest.raises(InputError, match="only for an instance with grid/2"):
        visualizer.write_map(inst)


# -- pictures -----------------------------------------------------------------

def test_render_static_png(example, tmp_path: Path) -> None:
    inst, res, _i, _r = example
    out = tmp_path / "paths.png"
    render.render_static(inst, res, str(out))
    data = out.read_bytes()
    assert data.startswith(PNG) and len(data) > 5000


def test_render_gif(example, tmp_path: Path) -> None:
    inst, res, _i, _r = example
    out = tmp_path / "anim.gif"
    render.render_animation(inst, res, str(out), frames_per_step=2)
    data = out.read_bytes()
    assert data[:6] == b"GIF89a" and len(data) > 1000
    from PIL import Image
    with Image.open(out) as im:
        assert im.n_frames == 6 * 2 + 1


def test_render_svg(example, tmp_path: Path) -> None:
    inst, res, _i, _r = example
    out = tmp_path / "anim.svg"
    render.render_animation(inst, res, str(out))
    root = ET.parse(out).getroot()
    assert root.tag == "{http://www.w3.org/2000/svg}svg"
    animates = root.findall(".//{http://www.w3.org/2000/svg}animate")
    assert len(animates) > 4 * 3
    text = out.read_text()
    assert render.NEW_RING in text and render.CHANGED_RING in text  # agents 3 (new) and 2 (changed)


def test_new_and_changed(example) -> None:
    inst, res, _i, _r = example
    assert render.new_agents(inst) == {Number(3)}
    # without any path/3 facts only joining agents are new
    inst.paths.clear()
    inst.joins.clear()
    assert render.new_agents(inst) == set()


def test_integer_layout(tmp_path: Path) -> None:
    # vertices 1..4 row-major on a 2x2 grid, vertex 3 missing (an obstacle)
    inst, res = graph_instance(tmp_path, "vertex(1;2;4).", "edge(1,2). edge(2,1). edge(2,4). edge(4,2).")
    lay = render.layout(inst)
    assert (lay.width, lay.height) == (2, 2)
    assert lay.pos[Number(4)] == (1, 1)
    assert lay.free() == {(0, 0), (1, 0), (1, 1)}
    out = tmp_path / "graph.png"
    render.render_static(inst, res, str(out))
    assert out.read_bytes().startswith(PNG)


def test_layout_errors(tmp_path: Path) -> None:
    inst, _res = graph_instance(tmp_path, "vertex(1..4).", "edge(1,4). edge(4,1).")
    with pytest.raises(InputError, match=r"edge\(1,4\) does not join neighbouring cells"):
        render.layout(inst)
    path = tmp_path / "named.lp"
    path.write_text("vertex(a;b). edge(a,b). edge(b,a). agent(1). start(1,a). goal(1,b). makespan(2).\n")
    with pytest.raises(InputError, match="cannot lay out vertex a"):
        render.layout(load([str(path)]))


def test_plan_outside_the_graph(example, tmp_path: Path) -> None:
    inst, res, _i, _r = example
    res.plans[Number(1)][3] = xy(1, 1)  # an obstacle
    with pytest.raises(InputError, match=r"plan\(1,3,\(1,1\)\): \(1,1\) is not a vertex"):
        render.render_static(inst, res, str(tmp_path / "x.png"))


def test_cli(example, tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    _inst, _res, inst_file, res_file = example
    png, svg = tmp_path / "c.png", tmp_path / "c.svg"
    vis, mp = tmp_path / "c.txt", tmp_path / "c.map"
    code = render.main([str(inst_file), str(res_file), "--png", str(png), "--svg", str(svg),
                        "--mapf-visualizer", str(vis), "--map-out", str(mp)])
    assert code == 0
    assert png.read_bytes().startswith(PNG)
    assert svg.read_text().startswith("<svg")
    assert visualizer.parse(vis.read_text())["map_file"] == str(mp)
    assert mp.read_text().startswith("type octile\nheight 4\nwidth 6\nmap\n")
    assert str(png.resolve()) in capsys.readouterr().out
    gif = tmp_path / "c.gif"
    assert render.main([str(inst_file), str(res_file), "--gif", str(gif), "--frames-per-step", "1"]) == 0
    assert gif.read_bytes()[:6] == b"GIF89a"


def test_cli_errors(example, tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    _inst, _res, inst_file, res_file = example
    with pytest.raises(SystemExit):
        render.main([str(inst_file), str(res_file)])  # nothing to do
    with pytest.raises(SystemExit):
        render.main([str(inst_file), str(res_file), "--mapf-visualizer", str(tmp_path / "v.txt")])
    with pytest.raises(SystemExit):
        render.main([str(res_file), "--png", str(tmp_path / "x.png")])  # no instance
    capsys.readouterr()
    assert render.main([str(inst_file), str(tmp_path / "missing.lp"), "--png", str(tmp_path / "x.png")]) \
        == EXIT_INVALID
    assert "dmapf: invalid input: cannot read result file" in capsys.readouterr().err
    assert render.main([str(inst_file), str(res_file), "--gif", str(tmp_path / "x.png")]) == EXIT_INVALID
    assert "must end in .gif" in capsys.readouterr().err


# -- the GIF, frame by frame --------------------------------------------------------

def _frames(count: int, alive: list, seen: list) -> Iterator[Tuple["Image.Image", int]]:
    """``count`` 'P' frames (a moving square, some repeated), recording how many
    earlier frames are still alive when each new one is made."""
    from PIL import Image
    palette = Image.new("P", (1, 1))
    palette.putpalette([0, 0, 0, 255, 255, 255, 200, 30, 30] + [0] * (3 * 252))
    for i in range(count):
        gc.collect()
        seen.append(sum(ref() is not None for ref in alive))
        im = Image.new("P", (40, 30), 1)
        im.putpalette(palette.getpalette())
        x = 3 * (i // 2)  # every frame is shown twice: the writer merges the repeats
        im.paste(2, (x, 10, x + 6, 16))
        alive.append(weakref.ref(im))
        yield im, 50


def test_write_gif_streams_frames(tmp_path: Path) -> None:
    """write_gif holds at most the previous frame; the file decodes to the frames."""
    from PIL import Image
    alive: list = []  # weak references to every frame made
    seen: list = []
    palette = Image.new("P", (1, 1))
    palette.putpalette([0, 0, 0, 255, 255, 255, 200, 30, 30] + [0] * (3 * 252))
    out = tmp_path / "stream.gif"
    render.write_gif(str(out), palette, _frames(20, alive, seen))
    assert max(seen) <= 2, seen
    with Image.open(out) as gif:
        assert gif.n_frames == 10  # repeated frames merged
        for i in range(gif.n_frames):
            gif.seek(i)
            rgb = gif.convert("RGB")
            assert rgb.getpixel((3 * i + 2, 12)) == (200, 30, 30)
            assert rgb.getpixel((0, 0)) == (255, 255, 255)
            if i:
                assert rgb.getpixel((3 * i - 1, 12)) == (255, 255, 255)  # the square moved on
            assert gif.info.get("duration") == 100


def test_svg_clock_and_legend_apart(tmp_path: Path) -> None:
    """On a narrow map the clock and the legend have rows of their own."""
    path = tmp_path / "narrow.lp"
    path.write_text("grid(2,2). makespan(2). agent(1). start(1,(0,0)). goal(1,(1,1)).\n")
    res = Result(status="solved", plans={Number(1): {0: xy(0, 0), 1: xy(1, 0), 2: xy(1, 1)}})
    root = ET.fromstring(render.animation_svg(load([str(path)]), res))
    texts = root.findall("{http://www.w3.org/2000/svg}text")
    clock = [float(t.get("y")) for t in texts if (t.text or "").startswith("t = ")]
    legend = [float(t.get("y")) for t in texts if "halo" in (t.text or "")]
    assert clock and legend and min(legend) - max(clock) >= 14


def test_cli_html(example: Tuple[Instance, Result, Path, Path], tmp_path: Path,
                  capsys: pytest.CaptureFixture) -> None:
    """``--html`` writes the viewer page and prints its path."""
    _inst, _res, inst_file, res_file = example
    page = tmp_path / "v.html"
    assert render.main([str(inst_file), str(res_file), "--html", str(page)]) == 0
    assert page.read_text().startswith("<!DOCTYPE html>")
    assert str(page.resolve()) in capsys.readouterr().out
