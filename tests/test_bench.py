"""Tests of dmapf-bench (dmapf/bench.py): no real benchmark runs here.

``make bench-quick`` runs the real (small) sweep; these only check the run
script against potassco-benchmark-tool's own parser, the resume logic of
the CSV and the report/plot formatting, on fake records.
"""
from __future__ import annotations



import sys
from pathlib import Path
from typing import Dict, List

import pytest

from dmapf import bench, bench_runner

ROOT = Path(__file__).resolve().parents[1]


def record(row: str, strategy: str, **fields: str) -> Dict[str, str]:
    """A fake CSV record of a known row."""
    r = {r.id: r for r in bench.all_rows()}[row]
    rec = {c: "" for c in bench.COLUMNS}
    rec.update(row=row, n=str(r.n), existing=str(r.existing), new=str(r.new), makespan=str(r.makespan),
               strategy=strategy, solved="Y", valid="Y", exit_code="10", status="solved", quality="soc",
               time_s="1.000", solver_s="0.700", ground_s="0.400", solve_s="0.300", rss_mb="150.0", conflict_set="3",
               subset="1", subsets_tried="4", solve_calls="5", expansions="1", changed="1", soc="60",
               soc_lb="58", wander="2")
    rec.update(fields)
    return rec


def fake_records() -> List[Dict[str, str]]:
    return [
        record("20x20-k1", "conflict", time_s="0.800"),
        record("20x20-k1", "enumerate", time_s="5.000", subsets_tried="12"),
        record("20x20-k1", "replan-all", time_s="40.000", solved="N", exit_code="1", status="unsolved",
               changed="28"),
        record("40x40-k1", "conflict", time_s="12.500", rss_mb="900.0"),
        record("40x40-k1", "replan-all", time_s="50.000"),
        record("40x40-k1", "enumerate", time_s="30.000", subsets_tried="3"),
        record("20x20-k1", bench.ANY, time_s="0.500", soc="64", quality="any"),
    ]


# -- the benchmark-tool run script -------------------------------------------------------

def test_spec_is_accepted_by_benchmark_tool_parser(tmp_path: Path) -> None:
    from benchmarktool.runscript.parser import Parser

    instances = tmp_path / "instances"
    instances.mkdir()
    (instances / "20x20-k1.lp").write_text("grid(2,2).\n")
    spec = tmp_path / "spec.xml"
    with pytest.raises(SystemExit) as done:
        bench.main(["spec", "--out", str(spec), "--instances", str(instances),
                    "--strategies", "conflict,enumerate,replan-all,retime", "--limit", "60"])
    assert done.value.code == 0
    run = Parser().parse(str(spec))
    (system,) = run.systems.values()
    assert system.name == "dmapf"
    settings = {s.name: s for s in system.settings.values()}
    assert set(settings) == {"conflict", "enumerate", "replan-all", "retime", bench.ANY}
    assert settings["replan-all"].cmdline["pre"] == "--strategy replan-all"
    assert "--quality any" in settings[bench.ANY].cmdline["pre"]
    assert "--time-limit 60" in system.cmdline["pre"]
    assert {j.name for j in run.jobs.values()} == {"dmapf-seq", "dmapf-dist"}
    job = run.jobs["dmapf-seq"]
    assert job.timeout == 60 + bench_runner.KILL_GRACE
    assert set(run.projects) == {"table1-seq", "table1-dist"}
    project = run.projects["table1-seq"]
    specs = [rs for per_machine in project.runspecs.values() for rs in per_machine]
    assert len(specs) == 5  # every setting on the one benchmark
    (benchmark,) = run.benchmarks.values()
    (folder,) = benchmark.elements
    assert folder.path == str(instances)


# -- resume logic --------------------------------------------------------------------------

def rows(*ids: str) -> List[bench.Row]:
    return [r for r in bench.all_rows() if r.id in ids]


def test_resume_skips_pairs_in_csv(tmp_path: Path) -> None:
    out = tmp_path / "t.csv"
    bench_runner.write_csv(str(out), fake_records(), bench.COLUMNS)
    existing = bench_runner.read_csv(str(out))
    assert len(existing) == 7
    todo, keep = bench.plan_runs(rows("20x20-k1", "20x20-k2"), ["conflict", "enumerate", "replan-all"],
                                 existing, force=False)
    assert [(r.id, s) for r, s in todo] == [("20x20-k2", "conflict"), ("20x20-k2", "enumerate"),
                                            ("20x20-k2", "replan-all")]
    assert len(keep) == 7  # nothing dropped


def test_resume_force_reruns_only_selected(tmp_path: Path) -> None:
    out = tmp_path / "t.csv"
    bench_runner.write_csv(str(out), fake_records(), bench.COLUMNS)
    existing = bench_runner.read_csv(str(out))
    todo, keep = bench.plan_runs(rows("20x20-k1"), ["conflict", "replan-all"], existing, force=True)
    assert [(r.id, s) for r, s in todo] == [("20x20-k1", "conflict"), ("20x20-k1", "replan-all")]
    kept = {(r["row"], r["strategy"]) for r in keep}
    assert ("20x20-k1", "conflict") not in kept and ("20x20-k1", "enumerate") in kept
    assert ("40x40-k1", "conflict") in kept and ("20x20-k1", bench.ANY) in kept


def test_csv_append_and_old_header_rewrite(tmp_path: Path) -> None:
    out = tmp_path / "t.csv"
    out.write_text("row,strategy,time_s\n20x20-k1,conflict,1.5\n")  # an older, narrower CSV
    existing = bench_runner.read_csv(str(out))
    _todo, keep = bench.plan_runs(rows("20x20-k1"), ["conflict"], existing, force=False)
    bench_runner.write_csv(str(out), keep, bench.COLUMNS)
    bench_runner.append_csv(str(out), record("20x20-k2", "conflict"), bench.COLUMNS)
    again = bench_runner.read_csv(str(out))
    assert list(again[0]) == bench.COLUMNS
    assert [(r["row"], r["strategy"], r["time_s"]) for r in again] == [
        ("20x20-k1", "conflict", "1.5"), ("20x20-k2", "conflict", "1.000")]


def test_row_selection() -> None:
    ids = [r.id for r in bench_runner.select_rows(bench.all_rows(), "20x20-*,30x30-k1")]
    assert ids == ["20x20-k1", "20x20-k2", "20x20-k3", "30x30-k1"]
    assert [r.id for r in bench_runner.select_rows(bench.all_rows(), r"70x70-k[34]")] == ["70x70-k3", "70x70-k4"]
    assert [r.id for r in bench_runner.select_rows(bench.all_rows(), r"(40|50)x\d+-k1")] == ["40x40-k1", "50x50-k1"]
    with pytest.raises(SystemExit):
        bench_runner.select_rows(bench.all_rows(), "nosuchrow")
    everything = bench.all_rows()
    assert "70x70-k4" in [r.id for r in everything]
    (big,) = [r for r in everything if r.n == 100]
    assert (big.id, big.existing, big.new, big.makespan) == ("100x100-k8", 100, 8, 198)


# -- report and plot -------------------------------------------------------------------------

def test_report_from_fake_csv(tmp_path: Path) -> None:
    out = tmp_path / "t.csv"
    bench_runner.write_csv(str(out), fake_records(), bench.COLUMNS)
    text = bench.format_report(bench_runner.read_csv(str(out)))
    lines = text.splitlines()
    assert bench.PUBLISHED_LABEL in text
    row20 = next(ln for ln in lines if ln.startswith("| 20x20 (28 existing) | 1 |"))
    cells = [c.strip() for c in row20.strip("|").split("|")]
    # instance, new, M, conflict time/found, enumerate time/found, replan-all time/found, ...
    assert cells[:9] == ["20x20 (28 existing)", "1", "38", "0.80", "Y", "5.00", "Y", "40.00 TL", "N"]
    assert cells[-2:] == ["1.90", "49.40"]
    row40 = next(ln for ln in lines if ln.startswith("| 20x20") is False and ln.startswith("| 40x40 ("))
    assert row40.rstrip().endswith("| – | – |")
    # ratios and targets
    r20 = next(ln for ln in lines if ln.startswith("| 20x20-k1 | "))
    assert "≤ 0.020" in r20 and "0.160" in r20 and "| met" in r20
    slow = bench.index([record("20x20-k1", "conflict", time_s="2.0"),
                        record("20x20-k1", "enumerate", time_s="5.0", subsets_tried="12")])
    assert bench.speed_targets(rows("20x20-k1")[0], slow) == "conflict/enumerate 0.400 > 0.2"
    r40 = next(ln for ln in lines if ln.startswith("| 40x40-k1 | "))
    assert "conflict 12.50 s ≥ 10 s" in r40 and "conflict/replan-all 0.250 > 0.1" in r40
    assert "enumerate" not in r40.split("|")[-2]  # enumerate tried < 10 subsets: no target
    # quality comparison
    assert "time cost of --quality soc against any" in text
    q = [ln for ln in lines if ln.startswith("| 20x20-k1 | 0.80 | 0.50 |")]
    assert q and "+0.30" in q[0] and "1.60" in q[0]
    # per-strategy breakdown
    assert any(ln.startswith("| 20x20-k1 | conflict | 0.80 | 0.70 | 0.40 | 0.30 | 57% | 60 | 58 | 1.034 | 2 |")
               for ln in lines)


def test_report_published_family_notes() -> None:
    recs = [record("30x30-k2", "conflict"), record("50x50-k3", "replan-all"), record("70x70-k4", "conflict")]
    text = bench.format_report(recs)
    assert "7–58 (a)" in text and "2,766 (b)" in text and "23,408.82" in text and "no solution" in text
    assert "(a) range over 1-3 new agents" in text and "(b) stated for the 50x50 family" in text


def test_speed_target_rss_and_100x100() -> None:
    by = bench.index([record("70x70-k4", "conflict", rss_mb="3000.0", time_s="5.0"),
                      record("100x100-k8", "conflict", time_s="30.0")])
    row70, row100 = rows("70x70-k4")[0], rows("100x100-k8")[0]
    assert "RSS 3000 MB > 2048 MB" in bench.speed_targets(row70, by)
    assert bench.speed_targets(row100, by) == "met"


def test_problems_report_lists_invalid_and_crashes(tmp_path: Path) -> None:
    recs = [record("20x20-k1", "conflict", valid="N", violations="2", solved="N"),
            record("20x20-k2", "enumerate", exit_code="-9", status="killed", valid="-", solved="N"),
            record("20x20-k3", "conflict")]
    text = bench.problems_report(recs, "inst", str(tmp_path))
    assert "20x20-k1 / conflict: invalid plan (2 violations)" in text
    assert "inst/20x20-k1.lp" in text and "exit code -9" in text and "20x20-k3" not in text


def test_plot_writes_png(tmp_path: Path) -> None:
    pytest.importorskip("matplotlib")
    path = tmp_path / "p.png"
    bench.plot(fake_records() + [record("70x70-k4", "conflict")], str(path), limit=120)
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


# -- the child runner (tiny commands, not the solver) ------------------------------------------

def test_run_child_measures_the_child_not_the_parent(tmp_path: Path) -> None:
    ballast = bytearray(300 * 1024 * 1024)  # the parent is big ...
    ballast[::4096] = b"x" * len(ballast[::4096])
    code = "import sys; b = bytearray(60 * 1024 * 1024); b[::4096] = b'x' * len(b[::4096]); sys.exit(10)"
    out = bench_runner.run_child([sys.executable, "-c", code], 30, str(tmp_path / "o"), str(tmp_path / "e"))
    del ballast
    assert out.exit_code == 10 and not out.killed
    assert 60 * 1024 <= out.rss_kb < 200 * 1024  # ... the child's own peak is reported
    assert 0 < out.wall_s < 30


def test_run_child_sums_the_tree_of_a_solver_with_a_control_process(tmp_path: Path) -> None:
    """dmapf runs a rebuilt Control in a child: the peak is the tree's sum, not
    the largest process (120 + 120 MB at the same time, measured as >= 200 MB)."""
    hold = "b = bytearray(120 * 1024 * 1024); b[::4096] = b'x' * len(b[::4096]); import time; time.sleep(1.5)"
    code = (f"import subprocess, sys; p = subprocess.Popen([sys.executable, '-c', {hold!r}]); {hold}; "
            "p.wait(); sys.exit(10)")
    out = bench_runner.run_child([sys.executable, "-c", code], 30, str(tmp_path / "o"), str(tmp_path / "e"))
    assert out.exit_code == 10
    assert out.rss_kb >= 200 * 1024


def test_run_child_kills_at_the_safety_limit(tmp_path: Path) -> None:
    out = bench_runner.run_child([sys.executable, "-c", "import time; time.sleep(20)"], 0.5,
                          str(tmp_path / "o"), str(tmp_path / "e"))
    assert out.killed and out.exit_code == -9 and out.wall_s < 10


# -- provenance and the --quick file (issue 15.4) ---------------------------------------------

def test_provenance_names_version_commit_limit_and_date() -> None:
    import re

    import dmapf

    prov = bench_runner.provenance(20)
    assert set(prov) <= set(bench.COLUMNS)
    assert prov["dmapf_version"] == dmapf.__version__ and prov["limit_s"] == "20"
    assert re.fullmatch(r"\d{4}-\d\d-\d\dT\d\d:\d\d:\d\dZ", prov["date"])
    if (ROOT / ".git").exists():  # a checkout (CI's clone too): its HEAD, maybe +dirty
        assert re.fullmatch(r"[0-9a-f]{12}(\+dirty)?", prov["git_commit"]), prov["git_commit"]


def test_git_commit_is_only_the_checkout_of_dmapf(tmp_path: Path) -> None:
    """A copy of dmapf inside some other repository (a venv in a project) does not report that repository."""
    import shutil
    import subprocess

    if shutil.which("git") is None:
        pytest.skip("no git")
    repo, inner = tmp_path / "other", tmp_path / "other" / "venv" / "site-packages"
    inner.mkdir(parents=True)
    env = ["-c", "user.name=t", "-c", "user.email=t@t"]
    subprocess.run(["git", "init", "-q", str(repo)], check=True)
    (repo / "f").write_text("x")
    subprocess.run(["git", "-C", str(repo), "add", "f"], check=True)
    subprocess.run(["git", *env, "-C", str(repo), "commit", "-q", "-m", "c"], check=True)
    head = subprocess.run(["git", "-C", str(repo), "rev-parse", "--short=12", "HEAD"], capture_output=True,
                          text=True, check=True).stdout.strip()
    assert bench_runner.git_commit(str(repo)) == head
    assert bench_runner.git_commit(str(inner)) == (bench_runner.installed_commit() or "unknown")
    (repo / "f").write_text("y")
    assert bench_runner.git_commit(str(repo)) == head + "+dirty"


def test_csv_readers_understand_the_provenance(tmp_path: Path) -> None:
    out = tmp_path / "t.csv"
    recs = [record("20x20-k1", "conflict", dmapf_version="0.1.0", git_commit="abc", limit_s="20",
                   date="2026-01-02T00:00:00Z"),
            record("20x20-k2", "conflict", dmapf_version="0.1.0", git_commit="abc", limit_s="20",
                   date="2026-01-01T00:00:00Z")]
    bench_runner.write_csv(str(out), recs, bench.COLUMNS)
    again = bench_runner.read_csv(str(out))
    assert bench.record_limit(again) == 20.0
    assert bench.provenance_note(again) == ("measured with dmapf 0.1.0 (commit abc), limit 20 s, "
                                            "2026-01-01T00:00:00Z .. 2026-01-02T00:00:00Z\n")
    assert bench.record_limit(again + [record("20x20-k3", "conflict", limit_s="120")]) is None
    assert bench.provenance_note(fake_records()) == ""  # a CSV from before the columns


def test_quick_run_refuses_the_full_runs_csv(tmp_path: Path) -> None:
    """--quick (limit 20 s) never adds its rows to a CSV of the full sweep (limit 120 s)."""
    full = tmp_path / "table1.csv"
    bench_runner.write_csv(str(full), [record("40x40-k1", "conflict", limit_s="120")], bench.COLUMNS)
    before = full.read_text()
    with pytest.raises(SystemExit) as done:
        bench.main(["run", "--quick", "--out", str(full), "--strategies", "conflict"])
    assert "holds runs with limit 120 s, not 20 s" in str(done.value.code)
    assert full.read_text() == before
    ns = bench.parser().parse_args(["run", "--quick"])
    assert ns.out is None and bench.QUICK_OUT != bench.DEFAULT_OUT  # the default of --quick is its own file


def test_run_fails_without_results_or_with_solver_problems() -> None:
    rws = rows("20x20-k1", "20x20-k2")
    assert bench.run_failures([], rws, []) == ["no results"]
    ok = [record("20x20-k1", "conflict"), record("20x20-k2", "conflict", exit_code="1", solved="N")]
    assert bench.run_failures(ok, rws, []) == []
    assert bench.run_failures(ok, rws, ["20x20-k2"]) == ["not generated: 20x20-k2"]
    killed = ok + [record("20x20-k1", "enumerate", exit_code="-9", status="killed", valid="-")]
    assert bench.run_failures(killed, rws, []) == ["solver problems (see the report): 20x20-k1/enumerate"]


def test_plot_without_matplotlib_is_one_line_and_exit_1(tmp_path: Path) -> None:
    """A missing [bench] extra stops the run before anything is measured or written."""
    import subprocess

    code = ("import sys; sys.modules['matplotlib'] = None\nfrom dmapf import bench\n"
            f"bench.main(['run', '--quick', '--out', {str(tmp_path / 'q.csv')!r}, '--plot', "
            f"{str(tmp_path / 'q.png')!r}])\n")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 1
    assert proc.stderr.splitlines() == ["dmapf-bench --plot needs matplotlib: pip install 'dmapf[bench]'"]
    assert not (tmp_path / "q.csv").exists()


def test_step1_check_of_the_generator_stops_at_the_first_failure() -> None:
    """Figure 1's step 1 fails (the check stops there); on three agents on an
    empty 8x8 grid (one batch at t=0) it does not."""
    from conftest import solve_and_validate
    from dmapf import generate
    from dmapf.report import EventLog

    text = (ROOT / "instances" / "figure1.lp").read_text()
    log = EventLog()
    solve_and_validate(text, log=log)
    assert not all(s.sat for s in log.of_kind("step1"))
    assert generate.step1_fails(text)
    assert not generate.step1_fails(generate.plain(8, 3, seed=1))
