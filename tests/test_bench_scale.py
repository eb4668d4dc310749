"""``dmapf-bench-scale`` on its tiny test rows: CSV columns, validity, resume, LaCAM3 columns, PNG.

Reads ``../shared/benchmarks`` by path and skips where it is absent (a
user's clone).  LaCAM3 is replaced by a fake executable that writes a
LaCAM3-style output file, so the test needs no LaCAM3 build.  No timings
are asserted.
"""
from __future__ import annotations

import csv
import os
import subprocess
import sys
from pathlib import Path
from typing import Dict, List, Optional

import pytest

from dmapf import bench_scale
from dmapf.bench_runner import validate_files

SHARED = Path(__file__).resolve().parents[2] / "shared" / "benchmarks"
needs_shared = pytest.mark.skipif(not SHARED.is_dir(), reason="../shared/benchmarks not present (user clone)")

ROWS = "tiny-random-32-32-10-5,tiny-online-random-32-32-20-5"

FAKE_LACAM3 = r'''#!{python}
import sys
if "--help" in sys.argv:
    print("Usage: lacam3 --map VAR --num VAR [--output VAR] [--no-star]")
    sys.exit(0)
out = sys.argv[sys.argv.index("-o") + 1]
with open(out, "w") as handle:
    handle.write("agents=5\nsolved=1\nsoc=100\nsoc_lb=100\ncomp_time=7\n")
with open(out + ".argv", "w") as handle:
    handle.write(" ".join(sys.argv[1:]))
'''


def run_tool(tmp_path: Path, *extra: str, lacam3: Optional[str] = None) -> subprocess.CompletedProcess:
    """Run the tool on the tiny rows in ``tmp_path`` (``$LACAM3`` set only if given)."""
    env = {k: v for k, v in os.environ.items() if k != "LACAM3"}
    if lacam3:
        env["LACAM3"] = lacam3
    cmd = [sys.executable, "-m", "dmapf.bench_scale", "--out", str(tmp_path / "scale.csv"), "--rows", ROWS,
           "--limit", "60", "--data", str(SHARED), *extra]
    return subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=300)


def records(path: Path) -> List[Dict[str, str]]:
    """The CSV records."""
    with open(path, newline="") as handle:
        return list(csv.DictReader(handle))


def fake_lacam3(tmp_path: Path) -> str:
    """A stand-in LaCAM3 executable."""
    exe = tmp_path / "fake-lacam3"
    exe.write_text(FAKE_LACAM3.format(python=sys.executable))
    exe.chmod(0o755)
    return str(exe)


@needs_shared
def test_tiny_rows_are_valid_and_resume_skips_them(tmp_path: Path) -> None:
    """One plain and one stream row: columns, validator, LaCAM3 columns, PNG; a second run skips both."""
    proc = run_tool(tmp_path, lacam3=fake_lacam3(tmp_path))
    assert proc.returncode == 0, proc.stderr
    with open(tmp_path / "scale.csv", newline="") as handle:
        assert next(csv.reader(handle)) == bench_scale.COLUMNS
    recs = {r["row"]: r for r in records(tmp_path / "scale.csv")}
    assert set(recs) == set(ROWS.split(","))
    for row in bench_scale.choose_rows(ROWS):
        rec = recs[row.id]
        assert (rec["valid"], rec["status"], rec["exit"]) in {("Y", "solved", "10"), ("Y", "solved", "30")}
        assert int(rec["events"]) >= 1 and rec["event_median_ms"] and rec["soc"] and rec["git_commit"]
        instance = tmp_path / "scale-instances" / f"{row.id}.lp"
        result = tmp_path / "scale-runs" / f"{row.id}.lp"
        _, problems = validate_files(str(instance), str(result), on_goal=row.on_goal, horizon=row.horizon)
        assert problems == []
    plain, stream = recs["tiny-random-32-32-10-5"], recs["tiny-online-random-32-32-20-5"]
    assert (plain["lacam3_soc"], plain["lacam3_comp_s"], plain["lacam3_status"]) == ("100", "0.007", "solved")
    wall = float(plain["lacam3_time_s"])  # the fake's process: a Python start, far above its 7 ms
    assert wall > 0.007 and float(plain["ratio"]) == pytest.approx(float(plain["time_s"]) / wall, rel=0.01)
    assert float(plain["ratio_comp"]) == pytest.approx(float(plain["time_s"]) / 0.007, rel=0.01)
    assert stream["lacam3_soc"] == stream["ratio"] == "" and stream["joining"] == "5"
    assert plain["entry_wait"] == "0" and stream["entry_wait"].isdigit()
    argv = (tmp_path / "scale-runs" / "tiny-random-32-32-10-5.lacam3.txt.argv").read_text().split()
    assert argv[argv.index("-N") + 1] == "5" and "--no-star" in argv
    assert (tmp_path / "scale.png").stat().st_size > 0
    again = run_tool(tmp_path)
    assert again.returncode == 0, again.stderr
    assert "0 to run, 2 already in" in again.stderr
    assert {r["row"]: r for r in records(tmp_path / "scale.csv")} == recs


def test_missing_data_is_a_clear_error(tmp_path: Path) -> None:
    """Without the benchmark folder the tool says so and exits 66, writing nothing."""
    proc = subprocess.run([sys.executable, "-m", "dmapf.bench_scale", "--out", str(tmp_path / "s.csv"),
                           "--data", str(tmp_path / "nothing")], capture_output=True, text=True, timeout=60)
    assert proc.returncode == bench_scale.EXIT_NO_DATA
    assert "benchmark data folder" in proc.stderr and not (tmp_path / "s.csv").exists()


def test_row_selection_keeps_test_rows_out_of_the_default() -> None:
    """The 14 rows of issue 14 by default; tiny-* rows only by a pattern starting with tiny."""
    default = [r.id for r in bench_scale.choose_rows(None)]
    assert len(default) == 14 and not any(r.startswith("tiny") for r in default)
    assert [r.id for r in bench_scale.choose_rows("*-100")] == ["warehouse-100", "random-32-32-10-100"]
    assert [r.id for r in bench_scale.choose_rows("tiny-random-*")] == ["tiny-random-32-32-10-5",
                                                                         "tiny-random-32-32-10-5+2"]


def test_a_queue_at_the_entrance_is_validated_like_dmapf_validate(tmp_path: Path) -> None:
    """The online streams repeat a start cell at one time: the later joiner waits
    at the entrance, and the benchmarks' validation accepts that queue (the
    result of an earlier stop was refused as 'unreadable')."""
    instance = tmp_path / "queue.lp"
    instance.write_text("#program base.\ngrid(4,3).\nagent(1..3).\n"
                        "start(1,(0,0)). goal(1,(3,0)).\nstart(2,(0,1)). goal(2,(3,1)). join(2,2).\n"
                        "start(3,(0,1)). goal(3,(3,2)). join(3,2).\nmakespan(12).\n")
    result = tmp_path / "queue.out.lp"
    proc = subprocess.run([sys.executable, "-c", "from dmapf import app; app.cli()", str(instance),
                           "--out", str(result), "-q"], capture_output=True, text=True, timeout=120)
    assert proc.returncode in (10, 30), proc.stderr
    res, problems = validate_files(str(instance), str(result))
    assert problems == [] and res.status == "solved"
    assert res.metrics["entry_wait"] >= 1
