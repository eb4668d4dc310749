"""``dmapf-bench-scale``: dmapf on MovingAI maps with hundreds of agents (issue 14).

Each row imports a MovingAI / Online-MAPF instance (``dmapf-import
movingai``, cached beside the CSV), runs ``dmapf INSTANCE --out RESULT``
in its own child process (wall time and peak RSS of the child through
:func:`dmapf.bench_runner.run_child`, killed ``--limit`` + a grace period after its
start; dmapf itself gets ``--time-limit``), validates the result with
:func:`dmapf.validate.validate` (same ``--on-goal``/``--horizon`` options)
and appends one CSV line: per-event time and changed agents (median, max)
from ``event_result/4``, ``soc``/``soc_lb`` from ``metric/2``, exit code,
status and provenance (dmapf version, git commit, limit, date).  Where
``$LACAM3`` names an executable, the plain rows also run LaCAM3 on the same
map and first N scenario rows (``$LACAM3 -m MAP -i SCEN -N N -t LIMIT -o
OUT -l -v 0 --no-star``) and report its SOC, its wall time and its own
``comp_time``, and the ratios dmapf wall time / LaCAM3 wall time (``ratio``:
like for like, both processes from start to exit) and dmapf wall time /
LaCAM3 ``comp_time`` (``ratio_comp``: LaCAM3's own timer leaves out its start
and map loading, which dmapf's wall time includes).

The CSV is resumable: rows already in it are skipped unless ``--force``.
The PNG has two panels: time per event against event index for the stream
rows, time against team size for the plain rows.  The rows need the
third-party data of ``../shared/benchmarks`` (``--data``); without it the
tool says so and exits 66.  Rows ``tiny-*`` are small test rows, selected
only by a ``--rows`` pattern that starts with ``tiny``.

Each dmapf child runs under ``ulimit -v`` (``--memory-limit``, default 8 GB;
status ``memory-limit``).  The Online-MAPF streams repeat tasks, so two
agents may appear on one cell at one time: the later one waits at the
entrance (``--on-occupied wait``, the default), and the column
``entry_wait`` sums those waits.  Besides the CSV, the run writes a markdown
table (``.md``) and, per row, the instance (``scale-instances/``), the
result, its per-event times and the child's output (``scale-runs/``).
"""
from __future__ import annotations

import argparse
import csv
import math
import os
import statistics
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from typing import Dict, List, Mapping, Optional, Sequence, Tuple

from dmapf import extras
from dmapf.bench_runner import KILL_GRACE, append_csv, checked_result, dmapf_command, progress, provenance, read_csv, \
    run_child, select_rows, write_csv

DEFAULT_LIMIT = 600.0
#: address-space cap of a dmapf child (MB; ``ulimit -v``), so that one row cannot exhaust a shared machine
DEFAULT_MEMORY_MB = 8192
#: exit code when the benchmark data is missing (EX_NOINPUT)
EXIT_NO_DATA = 66
DEFAULT_DATA = os.path.join("..", "shared", "benchmarks")

COLUMNS = ["row", "agents", "joining", "time_s", "peak_rss_mb", "events", "event_median_ms", "event_max_ms",
           "changed_median", "changed_max", "soc", "soc_lb", "soc_ratio", "status", "exit", "valid",
           "lacam3_time_s", "lacam3_soc", "ratio",
           # beyond the brief's columns
           "kind", "solver_s", "unplaced", "violations", "entry_wait", "lacam3_soc_lb", "lacam3_rss_mb",
           "lacam3_status", "lacam3_comp_s", "ratio_comp",
           # provenance
           "dmapf_version", "git_commit", "limit_s", "memory_limit_mb", "date", "malloc"]

WAREHOUSE = ("movingai/warehouse-10-20-10-2-1.map", "movingai/warehouse-10-20-10-2-1-random-1.scen")
RANDOM10 = ("movingai/random-32-32-10.map", "movingai/random-32-32-10-random-1.scen")
ONLINE_WH = "online/warehouse-10-20-10-2-1.map"
ONLINE_R20 = ("online/random-32-32-20.map", "online/random-32-32-20-even-1-d1-poisson-1.scen")


@dataclass(frozen=True)
class ScaleRow:
    """One benchmark row: an imported instance and how dmapf runs it.

    ``kind`` is ``plain`` (the team at t=0), ``join`` (``new`` agents join
    at ``join_time``) or ``stream`` (an online stream: every agent arrives
    at its scenario time; run with ``--on-goal vanish --horizon relative``).
    ``map``/``scen`` are relative to the benchmark data folder.
    """

    id: str
    kind: str
    map: str
    scen: str
    agents: int
    new: int = 0
    join_time: int = 0
    hidden: bool = False

    @property
    def on_goal(self) -> str:
        """The ``--on-goal`` option of the row."""
        return "vanish" if self.kind == "stream" else "stay"

    @property
    def horizon(self) -> str:
        """The ``--horizon`` option of the row."""
        return "relative" if self.kind == "stream" else "absolute"

    def dmapf_options(self) -> List[str]:
        """Extra ``dmapf`` options of the row."""
        return ["--on-goal", "vanish", "--horizon", "relative"] if self.kind == "stream" else []


def _stream(name: str, scen: str, count: int) -> ScaleRow:
    """An online warehouse stream row: the first ``count`` arrivals of ``scen``."""
    return ScaleRow(f"online-warehouse-{name}-{count}", "stream", ONLINE_WH, scen, count)


def all_rows() -> List[ScaleRow]:
    """Every row, in table order (the ``tiny-*`` test rows last)."""
    rows = [ScaleRow(f"warehouse-{n}", "plain", *WAREHOUSE, n) for n in (100, 200, 500)]
    rows += [ScaleRow(f"random-32-32-10-{n}", "plain", *RANDOM10, n) for n in (100, 200)]
    rows.append(ScaleRow("random-32-32-10-100+20", "join", *RANDOM10, 100, 20, 10))
    rows.append(ScaleRow("warehouse-200+20", "join", *WAREHOUSE, 200, 20, 10))
    for rate in ("0.05", "1"):
        scen = f"online/warehouse-10-20-10-2-1-even-1-poisson-{rate}.scen"
        rows += [_stream(f"p{rate}", scen, k) for k in (50, 200, 1000)]
    rows.append(ScaleRow("online-random-32-32-20-p1-1000", "stream", *ONLINE_R20, 1000))
    rows.append(ScaleRow("tiny-random-32-32-10-5", "plain", *RANDOM10, 5, hidden=True))
    rows.append(ScaleRow("tiny-random-32-32-10-5+2", "join", *RANDOM10, 5, 2, 3, hidden=True))
    rows.append(ScaleRow("tiny-online-random-32-32-20-5", "stream", *ONLINE_R20, 5, hidden=True))
    return rows


def choose_rows(spec: Optional[str]) -> List[ScaleRow]:
    """The rows of ``--rows`` (comma-separated globs/regexes); all but ``tiny-*`` without it."""
    if not spec:
        return [r for r in all_rows() if not r.hidden]
    tiny = any(p.strip().startswith("tiny") for p in spec.split(","))
    chosen = select_rows(all_rows(), spec, "dmapf-bench-scale")
    return [r for r in chosen if tiny or not r.hidden]  # type: ignore[attr-defined]


def data_problem(data: str, rows: Sequence[ScaleRow]) -> Optional[str]:
    """Why the rows cannot run on the benchmark folder ``data`` (None: every file they need is there)."""
    where = os.path.abspath(data)
    if not os.path.isdir(data):
        return (f"the benchmark data folder {where} does not exist; the rows need the MovingAI and Online-MAPF "
                f"files of ../shared/benchmarks (pass --data DIR)")
    need = sorted({p for r in rows for p in (r.map, r.scen)})
    missing = [p for p in need if not os.path.isfile(os.path.join(data, p))]
    if missing:
        return f"the benchmark data is incomplete: {', '.join(missing)} not found under {where} (pass --data DIR)"
    return None


# -- instances ---------------------------------------------------------------------

def ensure_instance(row: ScaleRow, data: str, directory: str) -> str:
    """The row's instance, imported with :func:`dmapf.importers.movingai_instance` if not cached."""
    path = os.path.join(directory, f"{row.id}.lp")
    if os.path.exists(path):
        return path
    from dmapf.importers import movingai_instance

    os.makedirs(directory, exist_ok=True)
    text = movingai_instance(os.path.join(data, row.map), os.path.join(data, row.scen), row.agents,
                             new=row.new, join_time=row.join_time)
    handle, tmp = tempfile.mkstemp(prefix=".import-", suffix=".lp", dir=directory)
    with os.fdopen(handle, "w") as out:
        out.write(text)
    os.chmod(tmp, 0o644)
    os.replace(tmp, path)
    return path


def count_joins(instance: str) -> int:
    """The ``join/2`` facts of an imported instance (one per line, as the importer writes them)."""
    with open(instance) as handle:
        return sum(1 for line in handle if line.startswith("join("))


# -- one dmapf run -------------------------------------------------------------------

def _median(values: Sequence[float]) -> str:
    """The median as a CSV cell (empty for no values)."""
    return "" if not values else f"{statistics.median(values):g}"


def event_columns(events: Sequence[Tuple[int, str, int, int]]) -> Dict[str, str]:
    """Per-event statistics of ``event_result(T,Status,Changed,TimeMs)`` tuples."""
    ms = [e[3] for e in events]
    changed = [e[2] for e in events]
    return {"events": str(len(events)), "event_median_ms": _median(ms),
            "event_max_ms": str(max(ms)) if ms else "", "changed_median": _median(changed),
            "changed_max": str(max(changed)) if changed else ""}


def write_events(path: str, events: Sequence[Tuple[int, str, int, int]]) -> None:
    """The per-event sidecar CSV (event order): time, status, changed, time_ms."""
    with open(path, "w", newline="") as out:
        writer = csv.writer(out)
        writer.writerow(["time", "status", "changed", "time_ms"])
        writer.writerows(events)


def read_events(path: str) -> List[int]:
    """The per-event times (ms, event order) of a sidecar written by :func:`write_events`."""
    if not os.path.exists(path):
        return []
    with open(path, newline="") as handle:
        return [int(r["time_ms"]) for r in csv.DictReader(handle)]


def result_columns(row: ScaleRow, instance: str, result: str, base: str) -> Dict[str, str]:
    """Validate a result; its status, validity, metrics and per-event columns."""
    res, rec = checked_result(instance, result, base, on_goal=row.on_goal, horizon=row.horizon)
    if res is None:
        return rec
    m = res.metrics  # type: ignore[attr-defined]
    events = list(res.events)  # type: ignore[attr-defined]
    write_events(base + ".events.csv", events)
    rec.update(event_columns(events))
    for key in ("soc", "soc_lb", "unplaced", "entry_wait"):
        if key in m:
            rec[key] = str(m[key])
    if m.get("soc_lb"):
        rec["soc_ratio"] = f"{m.get('soc', 0) / m['soc_lb']:.4f}"
    if "time_ms" in m:
        rec["solver_s"] = f"{m['time_ms'] / 1000:.3f}"
    return rec


def with_memory_limit(cmd: Sequence[str], memory_mb: int) -> List[str]:
    """``cmd`` under ``ulimit -v`` (address space, MB) through ``/bin/sh``, which execs it (0: no cap)."""
    if memory_mb <= 0:
        return list(cmd)
    return ["/bin/sh", "-c", 'ulimit -v "$1" && shift && exec "$@"', "sh", str(memory_mb * 1024)] + list(cmd)


def out_of_memory(stderr_path: str) -> bool:
    """Whether a child's stderr shows an allocation failure."""
    try:
        with open(stderr_path, errors="replace") as handle:
            text = handle.read()[-20000:]
    except OSError:
        return False
    return any(word in text for word in ("MemoryError", "bad_alloc", "Cannot allocate memory",
                                         "Resource temporarily unavailable"))


def run_dmapf(row: ScaleRow, instance: str, limit: float, workdir: str, cmd: Sequence[str],
              memory_mb: int = DEFAULT_MEMORY_MB) -> Dict[str, str]:
    """Run dmapf on one row in a child process; the dmapf columns of its record."""
    base = os.path.join(workdir, row.id)
    result = base + ".lp"
    for stale in (result, base + ".violations", base + ".events.csv"):
        if os.path.exists(stale):
            os.unlink(stale)
    args = list(cmd) + [instance, "--out", result, "--time-limit", f"{limit:g}"] + row.dmapf_options()
    outcome = run_child(with_memory_limit(args, memory_mb), limit + KILL_GRACE, base + ".stdout", base + ".stderr")
    rec = {"time_s": f"{outcome.wall_s:.3f}", "peak_rss_mb": f"{outcome.rss_kb / 1024:.1f}",
           "exit": str(outcome.exit_code), "valid": "-", "memory_limit_mb": str(memory_mb or "")}
    if not os.path.exists(result):
        rec["status"] = "killed" if outcome.killed else "memory-limit" if memory_mb and out_of_memory(
            base + ".stderr") else "invalid-input" if outcome.exit_code == 65 else "no-result"
        return rec
    rec.update(result_columns(row, instance, result, base))
    if outcome.exit_code == 1:
        rec["status"] = f"limit ({rec['status']})"
    return rec


# -- LaCAM3 --------------------------------------------------------------------------

def lacam3_executable() -> Optional[str]:
    """``$LACAM3`` if it names an executable file, else None."""
    exe = os.environ.get("LACAM3", "")
    return exe if exe and os.path.isfile(exe) and os.access(exe, os.X_OK) else None


def lacam3_command(exe: str, row: ScaleRow, data: str, limit: float, output: str) -> List[str]:
    """``$LACAM3 -m MAP -i SCEN -N N -t LIMIT -o OUT -l -v 0 [--no-star]`` for a plain row.

    ``-t`` takes whole seconds; ``-l`` leaves the solution out of the output
    file; ``--no-star`` (plain LaCAM, no anytime refinement) is added when
    ``$LACAM3 --help`` lists it.
    """
    args = [exe, "-m", os.path.join(data, row.map), "-i", os.path.join(data, row.scen), "-N", str(row.agents),
            "-t", str(max(1, int(limit))), "-o", output, "-l", "-v", "0"]
    try:
        helptext = subprocess.run([exe, "--help"], capture_output=True, text=True, timeout=30).stdout
    except (OSError, subprocess.SubprocessError):
        helptext = ""
    return args + (["--no-star"] if "--no-star" in helptext else [])


def parse_lacam3(path: str) -> Dict[str, str]:
    """The ``key=value`` lines of a LaCAM3 output file (``solved``, ``soc``, ``soc_lb``, ``comp_time`` ms)."""
    out: Dict[str, str] = {}
    with open(path) as handle:
        for line in handle:
            key, sep, value = line.strip().partition("=")
            if sep and key not in out:
                out[key] = value
    return out


def run_lacam3(exe: str, row: ScaleRow, data: str, limit: float, workdir: str) -> Dict[str, str]:
    """Run LaCAM3 on a plain row; its columns (time: the process's wall time,
    as dmapf's; comp: its own ``comp_time``)."""
    base = os.path.join(workdir, f"{row.id}.lacam3")
    output = base + ".txt"
    if os.path.exists(output):
        os.unlink(output)
    outcome = run_child(lacam3_command(exe, row, data, limit, output), limit + KILL_GRACE,
                        base + ".stdout", base + ".stderr")
    rec = {"lacam3_rss_mb": f"{outcome.rss_kb / 1024:.1f}", "lacam3_time_s": f"{outcome.wall_s:.3f}"}
    if not os.path.exists(output):
        rec["lacam3_status"] = "killed" if outcome.killed else f"failed (exit {outcome.exit_code})"
        return rec
    info = parse_lacam3(output)
    rec["lacam3_status"] = "solved" if info.get("solved") == "1" else "unsolved"
    rec["lacam3_soc"] = info.get("soc", "")
    rec["lacam3_soc_lb"] = info.get("soc_lb", "")
    if info.get("comp_time", "").isdigit():
        rec["lacam3_comp_s"] = f"{int(info['comp_time']) / 1000:.3f}"
    return rec


def add_ratio(rec: Dict[str, str]) -> None:
    """``ratio`` = dmapf wall time / LaCAM3 wall time, ``ratio_comp`` = dmapf
    wall time / LaCAM3's ``comp_time`` (LaCAM3's time taken as at least 1 ms),
    where LaCAM3 solved the row."""
    if rec.get("lacam3_status") != "solved":
        return
    for key, theirs_key in (("ratio", "lacam3_time_s"), ("ratio_comp", "lacam3_comp_s")):
        try:
            ours, theirs = float(rec["time_s"]), float(rec[theirs_key])
        except (KeyError, ValueError):
            continue
        rec[key] = f"{ours / max(theirs, 0.001):.1f}"


# -- the sweep -----------------------------------------------------------------------

def _log(message: str) -> None:
    """A progress line on stderr."""
    progress("dmapf-bench-scale", message)


def run_row(row: ScaleRow, data: str, limit: float, out_dir: str, cmd: Sequence[str],
            lacam3: Optional[str], memory_mb: int = DEFAULT_MEMORY_MB) -> Dict[str, str]:
    """Import, run, validate (and LaCAM3 for a plain row): the row's CSV record."""
    instance = ensure_instance(row, data, os.path.join(out_dir, "scale-instances"))
    workdir = os.path.join(out_dir, "scale-runs")
    os.makedirs(workdir, exist_ok=True)
    rec: Dict[str, str] = {c: "" for c in COLUMNS}
    rec.update(row=row.id, kind=row.kind, agents=str(row.agents), joining=str(count_joins(instance)))
    rec.update(provenance(limit))
    rec.update(run_dmapf(row, instance, limit, workdir, cmd, memory_mb))
    if lacam3 and row.kind == "plain":
        rec.update(run_lacam3(lacam3, row, data, limit, workdir))
        add_ratio(rec)
    return rec


def error_line(path: str) -> str:
    """The child's error message: its first ``dmapf:``/``*** ERROR`` line, else its last line."""
    try:
        with open(path, errors="replace") as handle:
            lines = [line.strip() for line in handle if line.strip()]
    except OSError:
        return ""
    marked = [line for line in lines if line.startswith(("dmapf:", "*** ERROR"))]
    return (marked or lines or [""])[0 if marked else -1][:300]


def plan_rows(rows: Sequence[ScaleRow], existing: Sequence[Mapping[str, str]],
              force: bool) -> Tuple[List[ScaleRow], List[Dict[str, str]]]:
    """The rows still to run and the records to keep (``force`` drops the selected rows' records)."""
    wanted = {r.id for r in rows}
    keep = [dict(r) for r in existing if not (force and r.get("row") in wanted)]
    done = {r.get("row") for r in keep}
    return [r for r in rows if r.id not in done], keep


def sweep(rows: Sequence[ScaleRow], ns: argparse.Namespace) -> List[str]:
    """Run the rows not yet in ``ns.out``; the ids of rows that could not be imported."""
    out_dir = os.path.dirname(os.path.abspath(ns.out))
    todo, keep = plan_rows(rows, read_csv(ns.out), ns.force)
    write_csv(ns.out, keep, COLUMNS)  # rewrites an old header, drops forced records
    lacam3 = lacam3_executable()
    _log(f"{len(rows)} rows, limit {ns.limit:g} s; {len(todo)} to run, {len(rows) - len(todo)} already in "
         f"{ns.out}; LaCAM3: {lacam3 or 'not used ($LACAM3 is not an executable)'}")
    cmd = dmapf_command()
    failed = []
    for i, row in enumerate(todo, start=1):
        _log(f"[{i}/{len(todo)}] {row.id} ...")
        try:
            rec = run_row(row, ns.data, ns.limit, out_dir, cmd, lacam3, ns.memory_limit)
        except Exception as err:  # an import that fails: report it and go on
            _log(f"[{i}/{len(todo)}] {row.id}: cannot import: {type(err).__name__}: {err}")
            failed.append(row.id)
            continue
        append_csv(ns.out, rec, COLUMNS)
        extra = (f", LaCAM3 {rec['lacam3_time_s']} s, its own {rec['lacam3_comp_s'] or '-'} s (ratio "
                 f"{rec['ratio'] or '-'}, {rec['ratio_comp'] or '-'} to its own)") if rec.get("lacam3_status") else ""
        _log(f"[{i}/{len(todo)}] {row.id}: {rec['status']}, valid {rec['valid']}, {rec['time_s']} s, "
             f"{rec['peak_rss_mb']} MB, exit {rec['exit']}, events {rec['events'] or '-'} "
             f"(median {rec['event_median_ms'] or '-'} ms){extra}")
        if rec["status"] in ("invalid-input", "memory-limit", "no-result"):
            _log(f"[{i}/{len(todo)}] {row.id}: {error_line(os.path.join(out_dir, 'scale-runs', row.id + '.stderr'))}")
    return failed


# -- the report -------------------------------------------------------------------------

REPORT_COLUMNS = ["row", "agents", "joining", "time_s", "peak_rss_mb", "events", "event_median_ms", "event_max_ms",
                  "changed_median", "changed_max", "soc", "soc_lb", "soc_ratio", "status", "exit", "valid",
                  "lacam3_time_s", "lacam3_soc", "ratio", "ratio_comp", "unplaced", "entry_wait", "git_commit"]


def format_table(records: Sequence[Mapping[str, str]], rows: Optional[Sequence[ScaleRow]] = None) -> str:
    """A markdown table of the records (of ``rows``, in table order), with their provenance."""
    order = {r.id: i for i, r in enumerate(all_rows())}
    wanted = None if rows is None else {r.id for r in rows}
    recs = sorted((r for r in records if wanted is None or r.get("row") in wanted),
                  key=lambda r: order.get(r.get("row", ""), len(order)))
    lines = ["| " + " | ".join(REPORT_COLUMNS) + " |", "|" + "---|" * len(REPORT_COLUMNS)]
    for rec in recs:
        lines.append("| " + " | ".join((rec.get(c) or "–").replace("|", "/") for c in REPORT_COLUMNS) + " |")
    prov = sorted({(r.get("dmapf_version", ""), r.get("limit_s", ""), r.get("memory_limit_mb", ""),
                    r.get("malloc") or "not recorded") for r in recs})
    dates = sorted(r.get("date", "") for r in recs if r.get("date"))
    lines.append("")
    lines += [f"dmapf {ver}, limit {limit} s, memory cap {mem or 'none'} MB, heap {heap}"
              for ver, limit, mem, heap in prov]
    if dates:
        lines.append(f"measured {dates[0]} .. {dates[-1]}; +dirty: the commit plus uncommitted tracked changes")
    return "\n".join(lines) + "\n"


def _ok(rec: Mapping[str, str]) -> bool:
    """Solved, valid and within the limit."""
    return rec.get("valid") == "Y" and rec.get("status") == "solved" and rec.get("exit") in ("10", "30")


def _num(value: Optional[str]) -> Optional[float]:
    """A CSV cell as a finite float, or None."""
    try:
        out = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return None
    return out if math.isfinite(out) else None


def _plot_streams(ax, records: Sequence[Mapping[str, str]], workdir: str) -> None:
    """Time per event (ms, log) against event index, one line per stream row."""
    drawn = 0
    for rec in records:
        times = read_events(os.path.join(workdir, f"{rec['row']}.events.csv"))
        if rec.get("kind") != "stream" or not times:
            continue
        label = f"{rec['row']} (median {rec.get('event_median_ms') or '-'} ms{'' if _ok(rec) else ', not solved'})"
        ax.plot(range(len(times)), [max(t, 0.5) for t in times], linewidth=0.8, label=label)
        drawn += 1
    ax.axhline(100, color="gray", linestyle=":", linewidth=1)
    ax.text(0, 100, "target median 100 ms (issue 14)", va="bottom", fontsize=7, color="gray")
    if not drawn:
        ax.text(0.5, 0.5, "no stream rows yet", transform=ax.transAxes, ha="center")
    ax.set_yscale("log")
    ax.set_xlabel("event index (event order)")
    ax.set_ylabel("time per event (ms, log scale)")
    ax.set_title("online streams: time per event", fontsize=10)
    ax.grid(True, which="major", alpha=0.4)
    if drawn:
        ax.legend(fontsize=7)


def _plot_plain(ax, records: Sequence[Mapping[str, str]]) -> None:
    """Wall time against team size (log-log), one line per map, LaCAM3 dashed; hollow = not solved."""
    plain = [r for r in records if r.get("kind") == "plain" and _num(r.get("time_s")) is not None]
    maps = sorted({r["row"].rsplit("-", 1)[0] for r in plain})
    for index, name in enumerate(maps):
        color = f"C{index}"
        recs = sorted((r for r in plain if r["row"].rsplit("-", 1)[0] == name), key=lambda r: int(r["agents"]))
        xs = [int(r["agents"]) for r in recs]
        ax.plot(xs, [float(r["time_s"]) for r in recs], color=color, marker="o", label=f"dmapf {name}")
        bad = [(int(r["agents"]), float(r["time_s"])) for r in recs if not _ok(r)]
        if bad:
            ax.scatter(*zip(*bad), s=90, facecolors="white", edgecolors=color, zorder=3)
        lac = [(int(r["agents"]), _num(r.get("lacam3_time_s"))) for r in recs]
        lac = [(x, max(y, 0.001)) for x, y in lac if y is not None]
        if lac:
            ax.plot(*zip(*lac), color=color, marker="s", linestyle="--", label=f"LaCAM3 {name} (--no-star)")
    for limit in sorted({v for v in (_num(r.get("limit_s")) for r in plain) if v}):
        ax.axhline(limit, color="gray", linestyle=":", linewidth=1)
        ax.text(0.01, limit, f"limit {limit:g} s", transform=ax.get_yaxis_transform(), va="bottom", fontsize=7,
                color="gray")
    if not plain:
        ax.text(0.5, 0.5, "no plain rows yet", transform=ax.transAxes, ha="center")
    else:
        sizes = sorted({int(r["agents"]) for r in plain})
        ax.set_xscale("log")
        ax.set_xticks(sizes)
        ax.set_xticklabels([str(n) for n in sizes])
        ax.minorticks_off()
        ax.legend(fontsize=7)
    ax.set_yscale("log")
    ax.set_xlabel("team size (agents, log scale)")
    ax.set_ylabel("wall time (s, log scale)")
    ax.set_title("plain MAPF: time vs team size (hollow: not solved / invalid / limit)", fontsize=10)
    ax.grid(True, which="major", alpha=0.4)


def plot(records: Sequence[Mapping[str, str]], path: str, workdir: str) -> None:
    """The two-panel PNG (matplotlib, Agg)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (left, right) = plt.subplots(1, 2, figsize=(14, 5.5))
    _plot_streams(left, records, workdir)
    _plot_plain(right, records)
    commits = sorted({r.get("git_commit", "") for r in records})
    what = ", ".join(commits) if len(commits) <= 2 else f"{len(commits)} commits, per row in the CSV"
    fig.suptitle(f"dmapf bench-scale (commit {what or '-'})", fontsize=10)
    fig.tight_layout()
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)


# -- the command line ----------------------------------------------------------------------

def parser() -> argparse.ArgumentParser:
    """The ``dmapf-bench-scale`` command line."""
    ap = argparse.ArgumentParser(prog="dmapf-bench-scale", description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    ap.add_argument("--out", default="bench-results/scale.csv", help="results CSV (resumable)")
    ap.add_argument("--plot", default=None, help="write the PNG here (default: the CSV's name with .png)")
    ap.add_argument("--rows", default=None, help="comma-separated globs/regexes of row ids (see --list)")
    ap.add_argument("--limit", type=float, default=DEFAULT_LIMIT,
                    help=f"seconds per run (dmapf --time-limit; killed at limit + {KILL_GRACE:g})")
    ap.add_argument("--memory-limit", type=int, default=DEFAULT_MEMORY_MB, metavar="MB",
                    help="address-space cap of each dmapf child (ulimit -v; 0: none); status memory-limit")
    ap.add_argument("--force", action="store_true", help="rerun rows already in --out")
    ap.add_argument("--data", default=DEFAULT_DATA, help="the third-party benchmark folder (movingai/, online/)")
    ap.add_argument("--list", action="store_true", help="list the rows and exit")
    return ap


def main(argv: Optional[Sequence[str]] = None) -> None:
    """Run the selected rows, write the CSV, the markdown table (.md) and the PNG."""
    ns = parser().parse_args(argv)
    rows = choose_rows(ns.rows)
    if ns.list:
        for r in all_rows():
            print(f"{r.id}\t{r.kind}\t{r.agents}+{r.new}\t{r.scen}" + ("\t(test row)" if r.hidden else ""))
        sys.exit(0)
    try:
        extras.require("dmapf-bench-scale", "bench", "matplotlib", note="for its plot")
    except extras.MissingExtra as err:
        print(err, file=sys.stderr)
        sys.exit(extras.EXIT_MISSING)
    problem = data_problem(ns.data, rows)
    if problem:
        print(f"dmapf-bench-scale: {problem}", file=sys.stderr)
        sys.exit(EXIT_NO_DATA)
    failed = sweep(rows, ns)
    records = read_csv(ns.out)
    table = format_table(records, rows)
    with open(os.path.splitext(ns.out)[0] + ".md", "w") as out:
        out.write(table)
    sys.stdout.write(table)
    png = ns.plot or os.path.splitext(ns.out)[0] + ".png"
    plot(records, png, os.path.join(os.path.dirname(os.path.abspath(ns.out)), "scale-runs"))
    _log(f"CSV {ns.out}, table {os.path.splitext(ns.out)[0]}.md, plot {png}")
    if failed:
        _log(f"not imported: {', '.join(failed)}")
    invalid = [r["row"] for r in records if r.get("row") in {x.id for x in rows} and r.get("valid") == "N"]
    if invalid:
        _log(f"INVALID results: {', '.join(invalid)}")
    sys.exit(1 if failed or invalid else 0)


if __name__ == "__main__":
    main()
