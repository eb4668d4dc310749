"""``dmapf-bench``: the paper's Table 1 sweep, measured, validated and compared.

Subcommands:

* ``run`` -- generate (or reuse) the Table-1 instances, run every strategy
  on each of them in its own ``dmapf`` subprocess (wall time and peak RSS
  of the child via :func:`os.wait4`), validate every plan with
  :func:`dmapf.validate.validate`, append one CSV line per (row, strategy)
  and print a markdown report beside the published numbers.  Resumable:
  pairs already in the CSV are skipped unless ``--force``.
* ``report`` -- print the report (and optionally the plot) of an existing CSV.
* ``spec`` -- write the sweep as a potassco-benchmark-tool run script
  (``btool gen``), one setting per strategy over the cached instances.

Rows are the paper's families (n x n grid, E existing agents with plans,
k new corner agents, M = 2(n-1)) plus one beyond the paper: 100x100 with
100 existing agents and 8 new corner and edge agents.  Row ids are
``<n>x<n>-k<k>``; ``--rows`` takes comma-separated globs or regexes.
"""
from __future__ import annotations

import argparse
import math
import os
import platform
import re
import sys
import tempfile
import time
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from typing import TYPE_CHECKING, Dict, Iterable, List, Mapping, Optional, Sequence, Tuple

from dmapf import __version__, extras
from dmapf.bench_runner import KILL_GRACE, append_csv, dmapf_command, progress, provenance, read_csv, run_checked, \
    select_rows, strategy_available, write_csv

if TYPE_CHECKING:  # matplotlib is imported only to plot
    from matplotlib.axes import Axes

# -- the sweep ----------------------------------------------------------------

#: existing agents per grid size; the paper's families (dmapf.generate) plus 100x100
EXISTING = {20: 28, 30: 28, 40: 42, 50: 38, 70: 46, 100: 100}
#: new-agent counts per grid size (the paper: 1-3, 70x70 up to 4; beyond it: 8)
NEW_AGENTS = {20: (1, 2, 3), 30: (1, 2, 3), 40: (1, 2, 3), 50: (1, 2, 3), 70: (1, 2, 3, 4), 100: (8,)}
#: generator seed per grid size (all k of a family share the existing agents
#: unless step 1 happens to fail on an earlier draw for a larger k).  Generation
#: is the slow part (each draw plans the existing agents with dmapf itself), so
#: 20x20 -- the --quick rows -- uses a seed whose first draw already fails step 1.
#: The existing plans are the solver's first plans, so which seeds do changes
#: with the encodings: with the slot encoding without move atoms (2026-12-16)
#: seed 4 is the first of 1-42 whose first draw fails step 1 for k = 1 and 2
#: (conflict 1.9 s, replan-all beyond the quick 20 s limit, like the paper's
#: 1.90 s / 49.4 s row); seed 36, chosen before, needed about 35 draws (4 min).
SEEDS = {20: 4, 30: 30, 40: 40, 50: 50, 70: 70, 100: 100}

#: draws the generator may take per row (it redraws until step 1 fails)
GENERATE_TRIES = 100
#: draws for n >= 30, where a failing step 1 is rare (see generate.table1)
GENERATE_TRIES_LARGE = 3

STRATEGIES = ("conflict", "enumerate", "replan-all", "retime")
#: the extra column of --quality-compare: conflict with ``--quality any``
ANY = "conflict-any"
QUICK_ROWS = ("20x20-k1", "20x20-k2")
QUICK_STRATEGIES = ("conflict", "enumerate", "replan-all")
DEFAULT_LIMIT = 120.0
QUICK_LIMIT = 20.0
#: the CSVs of the full sweep and of --quick: a quick run never writes into the full one
DEFAULT_OUT = "bench-results/table1.csv"
QUICK_OUT = "bench-results/quick.csv"

COLUMNS = ["row", "n", "existing", "new", "makespan", "strategy", "solved", "time_s", "ground_s",
           "solve_s", "conflict_set", "subset", "subsets_tried", "solve_calls", "expansions",
           "changed", "soc", "soc_lb", "wander", "rerouted", "delayed", "rss_mb", "exit_code", "valid",
           # beyond the brief's columns
           "solver_s", "plan_makespan", "moves", "delay_total", "status", "quality", "violations",
           # provenance (issue 15.4): what was measured, under which limit, when
           "dmapf_version", "git_commit", "limit_s", "date", "malloc"]

# -- the published numbers ------------------------------------------------------
#
# Atiq, Patoglu, Erdem: "Dynamic Multi-Agent Path Finding based on Conflict
# Resolution using Answer Set Programming", ICLP 2020 (EPTCS 325), Table 1,
# measured with clingo 4.5.4 on a Xeon E5-2665.  The full table could not be
# found in the reference corpora available to this project (searched the
# docs, pages and code corpora for the title, authors and figures), so only
# the figures quoted in the project's issue text are used, exactly as quoted:
#   * 20x20, 1 new agent: 1.90 s with the subset method, 49.40 s replan-all
#     (also quoted as "replan-all 20x20 (28 agents) 49 s");
#   * 70x70, 4 new agents: 23,408.82 s subset method, no replan-all solution;
#   * 30x30, 1-3 new agents: the subset method took 7-58 s (range only);
#   * replan-all 50x50 (38 agents): 2,766 s (number of new agents not stated).
# Every other cell is shown as "–".

PUBLISHED_LABEL = "published (2020, clingo 4.5.4, Xeon E5-2665)"
#: row -> method -> seconds, or a string for a non-numeric entry
PUBLISHED: Dict[str, Dict[str, object]] = {
    "20x20-k1": {"subset": 1.90, "replan-all": 49.40},
    "70x70-k4": {"subset": 23408.82, "replan-all": "no solution"},
}
#: family (n) -> method -> (low, high) seconds and its footnote mark
PUBLISHED_FAMILY: Dict[int, Dict[str, Tuple[float, float, str]]] = {
    30: {"subset": (7.0, 58.0, "a")},
    50: {"replan-all": (2766.0, 2766.0, "b")},
}
PUBLISHED_NOTES = {
    "a": "range over 1-3 new agents stated for the 30x30 family; per-row values not available",
    "b": "stated for the 50x50 family (38 existing agents); the number of new agents is not given",
}


@dataclass(frozen=True)
class Row:
    """One line of the sweep: a generated instance."""

    id: str
    n: int
    existing: int
    new: int
    makespan: int
    seed: int

    @property
    def beyond(self) -> bool:
        """Not one of the paper's families."""
        return self.n not in (20, 30, 40, 50, 70)


def all_rows() -> List[Row]:
    """Every row of the sweep, in table order."""
    return [Row(f"{n}x{n}-k{k}", n, EXISTING[n], k, 2 * (n - 1), SEEDS[n])
            for n in sorted(NEW_AGENTS) for k in NEW_AGENTS[n]]


# -- instances ------------------------------------------------------------------

def instance_path(directory: str, row: Row) -> str:
    """The cached instance file of a row."""
    return os.path.join(directory, f"{row.id}.lp")


def ensure_instance(row: Row, directory: str, log=None) -> str:
    """The instance of ``row``, generated (deterministically, by seed) if not cached."""
    path = instance_path(directory, row)
    if os.path.exists(path):
        return path
    from dmapf.generate import table1

    os.makedirs(directory, exist_ok=True)
    start = time.monotonic()
    if log:
        log(f"generating {row.id} ({row.n}x{row.n}, {row.existing} existing, {row.new} new, seed {row.seed})")
    text = table1(row.n, row.existing, row.new, row.seed, tries=GENERATE_TRIES if row.n <= 20 else GENERATE_TRIES_LARGE,
                  fallback=True)
    handle, tmp = tempfile.mkstemp(prefix=".gen-", suffix=".lp", dir=directory)
    with os.fdopen(handle, "w") as out:
        out.write(text)
    os.chmod(tmp, 0o644)
    os.replace(tmp, path)
    if log:
        log(f"generated {path} in {time.monotonic() - start:.1f} s")
    return path


def run_strategy(row: Row, instance: str, strategy: str, limit: float, workdir: str,
                 cmd: Sequence[str]) -> Dict[str, str]:
    """Run one strategy on one instance in a subprocess; the CSV record."""
    os.makedirs(workdir, exist_ok=True)
    real, quality = (("conflict", "any") if strategy == ANY else (strategy, "soc"))
    args = list(cmd) + [instance, "--strategy", real] + (["--quality", quality] if quality != "soc" else [])
    rec: Dict[str, str] = {c: "" for c in COLUMNS}
    rec.update(row=row.id, n=str(row.n), existing=str(row.existing), new=str(row.new),
               makespan=str(row.makespan), strategy=strategy, quality=quality, **provenance(limit))
    columns, res = run_checked(args, instance, os.path.join(workdir, f"{row.id}-{strategy}"), limit)
    rec.update(columns)
    if res is None:
        return rec
    m = res.metrics
    for key in ("conflict_set", "subset", "subsets_tried", "solve_calls", "expansions", "changed",
                "soc", "soc_lb", "wander", "rerouted", "delayed", "moves", "delay_total"):
        if key in m:
            rec[key] = str(m[key])
    for key, ms in (("ground_s", "ground_ms"), ("solve_s", "solve_ms"), ("solver_s", "time_ms")):
        if ms in m:
            rec[key] = f"{m[ms] / 1000:.3f}"
    if "makespan" in m:
        rec["plan_makespan"] = str(m["makespan"])
    if "changed" not in m:
        rec["changed"] = str(len(res.changed))
    return rec


# -- which runs are left -----------------------------------------------------------

def plan_runs(rows: Sequence[Row], strategies: Sequence[str], existing: Sequence[Mapping[str, str]],
              force: bool) -> Tuple[List[Tuple[Row, str]], List[Dict[str, str]]]:
    """The (row, strategy) pairs still to run, and the records to keep.

    Without ``force`` a pair already in ``existing`` is skipped; with it, the
    pair's old record is dropped and the pair run again.  Records of other
    rows and strategies are always kept.
    """
    wanted = {(r.id, s) for r in rows for s in strategies}
    keep = [dict(r) for r in existing if not (force and (r.get("row"), r.get("strategy")) in wanted)]
    done = {(r.get("row"), r.get("strategy")) for r in keep}
    todo = [(r, s) for r in rows for s in strategies if (r.id, s) not in done]
    return todo, keep


# -- the report ---------------------------------------------------------------------

def _f(value: Optional[str]) -> Optional[float]:
    try:
        out = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return None
    return out if math.isfinite(out) else None


def _num(value: Optional[float], digits: int = 2) -> str:
    if value is None:
        return "–"
    if abs(value) >= 1000:
        return f"{value:,.{digits}f}"
    return f"{value:.{digits}f}"


def _int(value: Optional[str]) -> str:
    v = _f(value)
    return "–" if v is None else f"{int(v)}"


def index(records: Iterable[Mapping[str, str]]) -> Dict[Tuple[str, str], Mapping[str, str]]:
    """Records by (row, strategy); the last one wins."""
    return {(r.get("row", ""), r.get("strategy", "")): r for r in records}


def rows_in(records: Iterable[Mapping[str, str]], rows: Optional[Sequence[Row]] = None) -> List[Row]:
    """The rows (in table order) that have records; unknown row ids are rebuilt from the CSV."""
    recs = list(records)
    known = {r.id: r for r in all_rows()}
    present = []
    for rec in recs:
        rid = rec.get("row", "")
        if rid and rid not in [p.id for p in present]:
            if rid in known:
                present.append(known[rid])
            else:
                n = int(_f(rec.get("n")) or 0)
                present.append(Row(rid, n, int(_f(rec.get("existing")) or 0), int(_f(rec.get("new")) or 0),
                                   int(_f(rec.get("makespan")) or 0), 0))
    if rows is not None:
        wanted = {r.id for r in rows}
        present = [r for r in present if r.id in wanted]
    order = {r.id: i for i, r in enumerate(all_rows())}
    return sorted(present, key=lambda r: (order.get(r.id, len(order)), r.id))


def strategies_in(records: Iterable[Mapping[str, str]]) -> List[str]:
    """The strategies with records, in the canonical order."""
    seen = {r.get("strategy", "") for r in records}
    order = list(STRATEGIES) + [ANY]
    return [s for s in order if s in seen] + sorted(s for s in seen if s not in order and s)


def published(row: Row, method: str) -> Tuple[str, Optional[Tuple[float, float]]]:
    """The published cell of ``row`` for ``method`` ("subset"/"replan-all"): text and (lo, hi)."""
    value = PUBLISHED.get(row.id, {}).get(method)
    if isinstance(value, (int, float)):
        return _num(float(value)), (float(value), float(value))
    if isinstance(value, str):
        return value, None
    fam = PUBLISHED_FAMILY.get(row.n, {}).get(method)
    if fam:
        lo, hi, mark = fam
        text = _num(lo, 0) if lo == hi else f"{lo:.0f}–{hi:.0f}"
        return f"{text} ({mark})", (lo, hi)
    return "–", None


def _time_cell(rec: Optional[Mapping[str, str]]) -> Tuple[str, str]:
    """(time, found) cells of a record."""
    if rec is None:
        return "–", "–"
    t = _f(rec.get("time_s"))
    text = _num(t)
    if rec.get("exit_code") == "1":
        text += " TL"
    elif rec.get("status") == "killed":
        text += " killed"
    return text, rec.get("solved", "N") or "N"


def speed_targets(row: Row, by: Mapping[Tuple[str, str], Mapping[str, str]], limit: Optional[float] = None) -> str:
    """"met", or the gaps, of the speed targets for one row."""
    con = by.get((row.id, "conflict"))
    if con is None:
        return "– (conflict not run)"
    gaps: List[str] = []
    notes: List[str] = []
    t = _f(con.get("time_s")) or 0.0
    if con.get("solved") != "Y":
        gaps.append("conflict found no valid plan")
    bound = 60.0 if row.beyond else 10.0
    if t >= bound:
        gaps.append(f"conflict {t:.2f} s ≥ {bound:.0f} s (over by {t - bound:.2f} s)")
    rep = by.get((row.id, "replan-all"))
    if row.n >= 40 and rep is not None:
        r = _f(rep.get("time_s")) or 0.0
        if t > 0.1 * r:
            if rep.get("solved") != "Y":
                notes.append(f"vs replan-all undecided (replan-all unsolved after {r:.1f} s)")
            else:
                gaps.append(f"conflict/replan-all {t / r:.3f} > 0.1")
    enu = by.get((row.id, "enumerate"))
    if enu is not None:
        tried = _f(enu.get("subsets_tried"))
        if tried is not None and tried >= 10:
            e = _f(enu.get("time_s")) or 0.0
            if t > 0.2 * e:
                if enu.get("solved") != "Y":
                    notes.append(f"vs enumerate undecided (enumerate unsolved after {e:.1f} s)")
                else:
                    gaps.append(f"conflict/enumerate {t / e:.3f} > 0.2")
    if row.n == 70:
        rss = _f(con.get("rss_mb")) or 0.0
        if rss > 2048:
            gaps.append(f"conflict RSS {rss:.0f} MB > 2048 MB")
    if gaps:
        return "; ".join(gaps + notes)
    return "met" + (f" ({'; '.join(notes)})" if notes else "")


def _ratio(a: Optional[Mapping[str, str]], b: Optional[Mapping[str, str]]) -> str:
    if a is None or b is None:
        return "–"
    x, y = _f(a.get("time_s")), _f(b.get("time_s"))
    if x is None or not y:
        return "–"
    text = f"{x / y:.3f}"
    if b.get("solved") != "Y":
        text = "≤ " + text  # the other one did not finish: its true time is longer
    return text


def _md(header: Sequence[str], lines: Sequence[Sequence[str]]) -> List[str]:
    out = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    out += ["| " + " | ".join(cells) + " |" for cells in lines]
    return out


def format_report(records: Sequence[Mapping[str, str]], rows: Optional[Sequence[Row]] = None) -> str:
    """The markdown report of a results CSV: Table 1, ratios and targets,
    per strategy, and (with ``--quality-compare``) the cost of soc."""
    by = index(records)
    rws = rows_in(records, rows)
    strategies = [s for s in strategies_in(records) if s != ANY]
    if not rws:
        return "(no results)\n"
    out = (_report_table1(by, rws, strategies) + _report_ratios(by, rws)
           + _report_per_strategy(by, rws, strategies) + _report_quality(by, rws))
    return "\n".join(out) + "\n"


def _report_table1(by: Dict, rws: Sequence[Row], strategies: List[str]) -> List[str]:
    """The paper's Table 1: our columns beside the published ones."""
    out: List[str] = []
    header = ["instance", "new agents", "makespan"]
    for s in strategies:
        header += [f"{s} time (s)", f"{s} found"]
    header += ["\\|C\\|", "\\|S\\|", "subsets tried / solve calls", "changed", "peak RSS (MB)",
               f"subset, {PUBLISHED_LABEL} (s)", f"replan-all, {PUBLISHED_LABEL} (s)"]
    lines = []
    marks = set()
    for row in rws:
        con = by.get((row.id, "conflict"))
        enu = by.get((row.id, "enumerate"))
        cells = [f"{row.n}x{row.n} ({row.existing} existing)", str(row.new), str(row.makespan)]
        for s in strategies:
            cells += list(_time_cell(by.get((row.id, s))))
        tried = _int(enu.get("subsets_tried")) if enu else "–"
        calls = _int(con.get("solve_calls")) if con else "–"
        cells += [_int(con.get("conflict_set")) if con else "–", _int(con.get("subset")) if con else "–",
                  f"{tried} / {calls}", _int(con.get("changed")) if con else "–",
                  _num(_f(con.get("rss_mb")), 0) if con else "–"]
        for method in ("subset", "replan-all"):
            text, _ = published(row, method)
            cells.append(text)
            marks.update(re.findall(r"\((\w)\)$", text))
        lines.append(cells)
    out.append("### Table 1: ours vs published")
    out.append("")
    out += _md(header, lines)
    out.append("")
    out.append("Time: wall time of the dmapf child process (incl. start-up); TL = stopped by "
               "--time-limit. Found: status solved and the plan passes dmapf.validate. "
               "|C|, |S|, changed, solve calls, RSS: the conflict strategy; subsets tried: the "
               "enumerate strategy (the paper's subset method). Published: the paper's subset method "
               "and replan-all; cells not available to us are –.")
    for mark in sorted(marks):
        out.append(f"({mark}) {PUBLISHED_NOTES[mark]}.")
    out.append("")
    return out


def _report_ratios(by: Dict, rws: Sequence[Row]) -> List[str]:
    """The ratios of this run and the speed targets."""
    out: List[str] = []
    lines = []
    for row in rws:
        con = by.get((row.id, "conflict"))
        lines.append([row.id, _ratio(con, by.get((row.id, "replan-all"))),
                      _ratio(con, by.get((row.id, "enumerate"))), speed_targets(row, by)])
    out.append("### Ratios (this run) and speed targets")
    out.append("")
    out += _md(["instance", "conflict / replan-all", "conflict / enumerate", "speed targets"], lines)
    out.append("")
    out.append("Targets: conflict < 10 s (100x100: < 60 s); conflict ≤ 0.1 × replan-all for n ≥ 40; "
               "conflict ≤ 0.2 × enumerate where enumerate tried ≥ 10 subsets; conflict RSS ≤ 2 GB on "
               "70x70. \"≤ r\": the other strategy did not finish, so the true ratio is smaller.")
    out.append("")
    return out


def _report_per_strategy(by: Dict, rws: Sequence[Row], strategies: List[str]) -> List[str]:
    """Per strategy: grounding against solving, and plan quality."""
    out: List[str] = []
    lines = []
    for row in rws:
        for s in strategies + ([ANY] if any(k == (row.id, ANY) for k in by) else []):
            rec = by.get((row.id, s))
            if rec is None:
                continue
            g, so = _f(rec.get("ground_s")), _f(rec.get("solve_s"))
            share = f"{100 * g / (g + so):.0f}%" if g is not None and so is not None and g + so > 0 else "–"
            soc, lb = _f(rec.get("soc")), _f(rec.get("soc_lb"))
            q = f"{soc / lb:.3f}" if soc is not None and lb else "–"
            lines.append([row.id, s, _num(_f(rec.get("time_s"))), _num(_f(rec.get("solver_s"))), _num(g),
                          _num(so), share,
                          _int(rec.get("soc")), _int(rec.get("soc_lb")), q, _int(rec.get("wander")),
                          _int(rec.get("changed")), _int(rec.get("rerouted")), _int(rec.get("delayed")),
                          _num(_f(rec.get("rss_mb")), 0), rec.get("exit_code", "–") or "–",
                          rec.get("valid", "–") or "–"])
    out.append("### Per strategy: ground vs solve, plan quality")
    out.append("")
    out.append("time: wall time of the child; solver: dmapf's own time_ms; ground/solve: its grounding "
               "and solving parts; soc_lb: dmapf's lower bound on soc (kept agents as planned, replanned "
               "agents by shortest path); wander: agents that leave their goal after reaching it.")
    out.append("")
    out += _md(["instance", "strategy", "time (s)", "solver (s)", "ground (s)", "solve (s)", "ground share", "soc",
                "soc_lb", "soc/soc_lb", "wander", "changed", "rerouted", "delayed", "RSS (MB)",
                "exit", "valid"], lines)
    out.append("")
    return out


def _report_quality(by: Dict, rws: Sequence[Row]) -> List[str]:
    """``--quality-compare``: the time cost of ``--quality soc`` against ``any``."""
    out: List[str] = []
    lines = []
    for row in rws:
        soc, anyq = by.get((row.id, "conflict")), by.get((row.id, ANY))
        if soc is None or anyq is None:
            continue
        ts, ta = _f(soc.get("time_s")), _f(anyq.get("time_s"))
        extra = f"{ts - ta:+.2f}" if ts is not None and ta is not None else "–"
        ratio = f"{ts / ta:.2f}" if ts is not None and ta else "–"
        lines.append([row.id, _num(ts), _num(ta), extra, ratio, _int(soc.get("soc")), _int(anyq.get("soc")),
                      _int(soc.get("soc_lb")), soc.get("solved", "–"), anyq.get("solved", "–")])
    if lines:
        out.append("### Plan quality: time cost of --quality soc against any (conflict strategy)")
        out.append("")
        out += _md(["instance", "soc time (s)", "any time (s)", "soc − any (s)", "soc / any", "soc (soc)",
                    "soc (any)", "soc_lb", "found (soc)", "found (any)"], lines)
        out.append("")
    return out


def record_problems(rec: Mapping[str, str]) -> List[str]:
    """The solver failures of one record: invalid plan, crash, kill, unexpected exit code."""
    code = rec.get("exit_code", "")
    bad = []
    if rec.get("valid") == "N":
        bad.append(f"invalid plan ({rec.get('violations') or '?'} violations)")
    if code not in ("10", "20", "30", "1"):
        bad.append(f"exit code {code}")
    if rec.get("status") in ("killed", "no-result", "unreadable"):
        bad.append(rec["status"])
    if rec.get("status") == "solved" and code not in ("10", "30", "1"):
        bad.append("status solved but exit code says otherwise")
    return bad


def problems_report(records: Sequence[Mapping[str, str]], instances: str, workdir: str) -> str:
    """Solver failures seen: invalid plans, crashes, kills, unexpected exit codes."""
    lines = []
    for rec in records:
        bad = record_problems(rec)
        if bad:
            base = os.path.join(workdir, f"{rec.get('row')}-{rec.get('strategy')}")
            lines.append(f"- {rec.get('row')} / {rec.get('strategy')}: {', '.join(bad)}; instance "
                         f"{os.path.join(instances, rec.get('row', '') + '.lp')}, result {base}.lp, "
                         f"stderr {base}.stderr" + (f", violations {base}.violations"
                                                    if os.path.exists(base + ".violations") else ""))
    if not lines:
        return ""
    return "### Solver problems\n\n" + "\n".join(lines) + "\n"


# -- the plot --------------------------------------------------------------------------

MARKERS = {"conflict": ("o", "tab:blue"), "enumerate": ("s", "tab:orange"),
           "replan-all": ("^", "tab:red"), "retime": ("D", "tab:green"), ANY: ("v", "tab:purple")}


def plot(records: Sequence[Mapping[str, str]], path: str, rows: Optional[Sequence[Row]] = None,
         limit: Optional[float] = None) -> None:
    """Time per row on a log scale: ours per strategy vs the published figures."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.lines import Line2D

    by = index(records)
    rws = rows_in(records, rows)
    strategies = strategies_in(records)
    fig, ax = plt.subplots(figsize=(max(7.5, 0.6 * len(rws) + 4.5), 5.5))
    width = 0.7
    slots = list(strategies) + ["published"]  # the published figures take the rightmost slot
    offsets = {s: (i - (len(slots) - 1) / 2) * width / len(slots) for i, s in enumerate(slots)}
    ymax = max(_plot_ours(ax, by, rws, strategies, offsets), _plot_published(ax, rws, offsets["published"]))
    if limit:
        ax.axhline(limit, color="gray", linestyle=":", linewidth=1)
        ax.text(-0.55, limit, f"time limit {limit:g} s", va="bottom", ha="left", fontsize=8, color="gray")
    ax.set_yscale("log")
    ax.set_ylim(1e-1 if ymax < 1e4 else 1e-1, ymax * 6)
    ax.set_xticks(range(len(rws)))
    ax.set_xticklabels([f"{r.id}\n({r.existing}+{r.new})" for r in rws], fontsize=8)
    ax.set_xlim(-0.6, len(rws) - 0.4)
    ax.set_ylabel("time (s, log scale)")
    ax.set_xlabel("instance (existing + new agents)")
    ax.grid(True, axis="y", which="major", alpha=0.4)
    ax.grid(True, axis="y", which="minor", alpha=0.12)
    handles = [Line2D([], [], marker=MARKERS.get(s, ("x", "gray"))[0], color=MARKERS.get(s, ("x", "gray"))[1],
                      linestyle="", markersize=8, label=f"ours: {s}") for s in strategies]
    handles.append(Line2D([], [], marker="o", color="gray", markerfacecolor="white", linestyle="",
                          markersize=8, label="hollow: no valid plan / time limit"))
    handles.append(Line2D([], [], marker="*", color="black", linestyle="", markersize=12,
                          label="published subset method"))
    handles.append(Line2D([], [], marker="P", color="dimgray", linestyle="", markersize=9,
                          label="published replan-all"))
    handles.append(Line2D([], [], color="black", alpha=0.5, linewidth=3, label="published range (family)"))
    ax.legend(handles=handles, fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0)
    ax.set_title(f"dmapf Table-1 sweep vs {PUBLISHED_LABEL}", fontsize=10)
    fig.tight_layout()
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    fig.savefig(path, dpi=130)
    plt.close(fig)


def _plot_ours(ax: "Axes", by: Dict, rws: Sequence[Row], strategies: List[str], offsets: Dict[str, float]) -> float:
    """Our times per row and strategy (hollow: no valid plan); the largest."""
    ymax = 1.0
    for s in strategies:
        marker, color = MARKERS.get(s, ("x", "gray"))
        for x, row in enumerate(rws):
            rec = by.get((row.id, s))
            t = _f(rec.get("time_s")) if rec else None
            if t is None:
                continue
            ymax = max(ymax, t)
            solved = rec.get("solved") == "Y"
            ax.scatter([x + offsets[s]], [max(t, 1e-2)], marker=marker, s=60, zorder=3,
                       facecolors=color if solved else "white", edgecolors=color, linewidths=1.6)
    return ymax


def _plot_published(ax: "Axes", rws: Sequence[Row], px: float) -> float:
    """The published figures per row (a range for a family); the largest."""
    ymax = 1.0
    pub_subset = dict(marker="*", color="black", s=150, zorder=4)
    pub_replan = dict(marker="P", color="dimgray", s=90, zorder=4)
    for x, row in enumerate(rws):
        for method, style in (("subset", pub_subset), ("replan-all", pub_replan)):
            text, span = published(row, method)
            if span is None:
                if text not in ("–", ""):
                    ax.annotate(f"published {method}:\n{text}", (x + px, 1.0), xycoords=("data", "axes fraction"),
                                xytext=(0, -4), textcoords="offset points", ha="center", va="top",
                                fontsize=7, color="dimgray")
                continue
            lo, hi = span
            ymax = max(ymax, hi)
            if lo == hi:
                ax.scatter([x + px], [lo], **style)
            else:
                ax.vlines(x + px, lo, hi, colors=style["color"], linewidth=3, alpha=0.5, zorder=2)
                ax.scatter([x + px, x + px], [lo, hi], marker="_", color=style["color"], s=120, zorder=4)
    return ymax


# -- the benchmark-tool run script ---------------------------------------------------------

def _machine() -> Tuple[str, str]:
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as handle:
            models = [ln.split(":", 1)[1].strip() for ln in handle if ln.startswith("model name")]
        if models:
            cpu = f"{len(models)}x{models[0]}"
    except OSError:
        pass
    memory = "unknown"
    try:
        with open("/proc/meminfo") as handle:
            for ln in handle:
                if ln.startswith("MemTotal:"):
                    memory = f"{round(int(ln.split()[1]) / 1024 / 1024)}GB"
    except OSError:
        pass
    return cpu, memory


def runscript_xml(instances: str, strategies: Sequence[str], limit: float, output: str = "output",
                  quality_compare: bool = True, version: str = "") -> str:
    """A potassco-benchmark-tool run script of the sweep.

    One ``dmapf`` system with one setting per strategy (plus conflict with
    ``--quality any``), over the instance folder; a sequential job and a
    Slurm-style distributed job.  ``btool gen`` runs
    ``programs/dmapf-<version>`` (link it to the venv's ``dmapf``).
    """
    version = version or __version__
    cpu, memory = _machine()
    root = ET.Element("runscript", output=output)
    root.append(ET.Comment(
        " dmapf Table-1 sweep (written by dmapf-bench spec). Use: btool init; "
        f"ln -s $(which dmapf) programs/dmapf-{version}; btool gen THIS.xml; then run "
        f"{output}/table1-seq/local/start.py (or {output}/table1-dist/local/start.sh on a Slurm cluster). "
        "Runtime and memory come from runlim (programs/runlim); dmapf's own metrics are in each run's "
        "output. "))
    ET.SubElement(root, "machine", name="local", cpu=cpu, memory=memory)
    ET.SubElement(root, "config", name="seq-generic", template="templates/seq-generic.sh")
    system = ET.SubElement(root, "system", name="dmapf", version=version, measures="clasp",
                           config="seq-generic", cmdline=f"--time-limit {limit:g}")
    for s in strategies:
        ET.SubElement(system, "setting", name=s, cmdline=f"--strategy {s}", tag="table1")
    if quality_compare:
        ET.SubElement(system, "setting", name=ANY, cmdline="--strategy conflict --quality any",
                      tag="quality")
    timeout = f"{int(math.ceil(limit + KILL_GRACE))}s"
    ET.SubElement(root, "seqjob", name="dmapf-seq", timeout=timeout, runs="1", parallel="1")
    ET.SubElement(root, "distjob", name="dmapf-dist", timeout=timeout, runs="1", template_options="--single",
                  script_mode="timeout", walltime="23h 59m 59s", cpt="1")
    bench = ET.SubElement(root, "benchmark", name="table1")
    ET.SubElement(bench, "folder", path=instances)
    for job in ("seq", "dist"):
        project = ET.SubElement(root, "project", name=f"table1-{job}", job=f"dmapf-{job}")
        ET.SubElement(project, "runtag", machine="local", benchmark="table1", tag="*all*")
    ET.indent(root, space="  ")
    return ET.tostring(root, encoding="unicode") + "\n"


# -- the command line --------------------------------------------------------------------------

def _log(message: str) -> None:
    """A progress line on stderr."""
    progress("dmapf-bench", message)


def run_settings(ns: argparse.Namespace) -> Tuple[List[Row], List[str], float, List[str]]:
    """The rows, strategies, time limit and solver command of ``run``.

    Raises :class:`SystemExit` for an unknown row or strategy and
    :class:`dmapf.extras.MissingExtra` for ``--plot`` without matplotlib,
    before anything runs.
    """
    rows = select_rows(all_rows(), ns.rows if ns.rows else (",".join(QUICK_ROWS) if ns.quick else None))
    strategies = list(ns.strategies.split(",")) if ns.strategies else list(
        QUICK_STRATEGIES if ns.quick else STRATEGIES)
    limit = ns.limit if ns.limit is not None else (QUICK_LIMIT if ns.quick else DEFAULT_LIMIT)
    if ns.plot:
        extras.require("dmapf-bench --plot", "bench", "matplotlib")
    cmd = dmapf_command()
    for s in list(strategies):
        if s not in STRATEGIES and s != ANY:
            raise SystemExit(f"dmapf-bench: unknown strategy {s!r} (known: {', '.join(STRATEGIES)})")
        if s != ANY and not strategy_available(cmd, s):
            _log(f"strategy {s} is not accepted by {' '.join(cmd)}; its column is skipped")
            strategies.remove(s)
    if ns.quality_compare and ANY not in strategies:
        strategies.append(ANY)
    return rows, strategies, limit, cmd


def check_limit(records: Iterable[Mapping[str, str]], limit: float, out: str) -> None:
    """Refuse to add runs of one time limit to a CSV that holds another's (a --quick run to the full one)."""
    other = sorted({r["limit_s"] for r in records if r.get("limit_s") and r["limit_s"] != f"{limit:g}"})
    if other:
        raise SystemExit(f"dmapf-bench: {out} holds runs with limit {', '.join(other)} s, not {limit:g} s; "
                         f"write them to another --out (--quick writes {QUICK_OUT})")


def sweep(todo: Sequence[Tuple[Row, str]], limit: float, out: str, instances: str, cmd: Sequence[str]) -> List[str]:
    """Run the pairs, appending one CSV record each; the rows that could not be generated."""
    workdir = os.path.join(os.path.dirname(os.path.abspath(out)), "runs")
    failed_rows: List[str] = []
    for i, (row, s) in enumerate(todo, start=1):
        if row.id in failed_rows:
            continue
        try:
            inst = ensure_instance(row, instances, _log)
        except Exception as err:  # generation failed: report, go on, and fail at the end
            _log(f"cannot generate {row.id}: {type(err).__name__}: {err}")
            failed_rows.append(row.id)
            continue
        _log(f"[{i}/{len(todo)}] {row.id} {s} ...")
        rec = run_strategy(row, inst, s, limit, workdir, cmd)
        append_csv(out, rec, COLUMNS)
        _log(f"[{i}/{len(todo)}] {row.id} {s}: {rec['status']}, found {rec['solved']}, valid {rec['valid']}, "
             f"{float(rec['time_s']):.2f} s, {rec['rss_mb']} MB, exit {rec['exit_code']}")
    return failed_rows


def provenance_note(records: Iterable[Mapping[str, str]]) -> str:
    """One line per (version, commit, limit) of the records, with the dates measured; '' for old CSVs."""
    groups: Dict[Tuple[str, str, str], List[str]] = {}
    for r in records:
        if r.get("dmapf_version"):
            key = (r["dmapf_version"], r.get("git_commit", ""), r.get("limit_s", ""))
            groups.setdefault(key, []).append(r.get("date", ""))
    return "".join(f"measured with dmapf {ver} (commit {commit or 'unknown'}), limit {lim or '?'} s, "
                   f"{min(dates)} .. {max(dates)}\n" for (ver, commit, lim), dates in sorted(groups.items()))


def run_failures(records: Sequence[Mapping[str, str]], rows: Sequence[Row], failed_rows: Sequence[str]) -> List[str]:
    """Why ``run`` must exit non-zero: rows not generated, no record at all, solver problems."""
    mine = [r for r in records if r.get("row") in {x.id for x in rows}]
    out = [f"not generated: {', '.join(failed_rows)}"] if failed_rows else []
    if not mine:
        out.append("no results")
    bad = [f"{r['row']}/{r.get('strategy')}" for r in mine if record_problems(r)]
    if bad:
        out.append(f"solver problems (see the report): {', '.join(bad)}")
    return out


def cmd_run(ns: argparse.Namespace) -> int:
    """``dmapf-bench run``: the sweep; exit 1 if a row could not be generated, nothing was
    measured, or a run shows a solver problem (:func:`record_problems`)."""
    started = time.monotonic()
    rows, strategies, limit, cmd = run_settings(ns)
    out = ns.out or (QUICK_OUT if ns.quick else DEFAULT_OUT)
    todo, keep = plan_runs(rows, strategies, read_csv(out), ns.force)
    check_limit(keep, limit, out)
    write_csv(out, keep, COLUMNS)  # rewrites old headers and drops forced records
    _log(f"{len(rows)} rows x {len(strategies)} strategies, limit {limit:g} s; "
         f"{len(todo)} to run, {len(rows) * len(strategies) - len(todo)} already in {out}")
    failed_rows = sweep(todo, limit, out, ns.instances, cmd)
    records = read_csv(out)
    mine = [r for r in records if r.get("row") in {x.id for x in rows}]
    sys.stdout.write(format_report(records, rows) + "\n" + provenance_note(mine))
    probs = problems_report(mine, ns.instances, os.path.join(os.path.dirname(os.path.abspath(out)), "runs"))
    if probs:
        sys.stdout.write("\n" + probs)
    if ns.plot and mine:
        plot(records, ns.plot, rows, limit)
        _log(f"plot written to {ns.plot}")
    sys.stdout.write(f"\nTotal bench time: {time.monotonic() - started:.1f} s "
                     f"({len(todo)} runs this time, limit {limit:g} s per run)\n")
    failures = run_failures(records, rows, failed_rows)
    for why in failures:
        _log(f"FAILED: {why}")
    return 1 if failures else 0


def record_limit(records: Iterable[Mapping[str, str]]) -> Optional[float]:
    """The one time limit the records were measured with, if they agree on one."""
    limits = {r.get("limit_s") for r in records if r.get("limit_s")}
    return _f(limits.pop()) if len(limits) == 1 else None


def cmd_report(ns: argparse.Namespace) -> int:
    """``dmapf-bench report``: the report (and plot) of an existing CSV."""
    if ns.plot:
        extras.require("dmapf-bench --plot", "bench", "matplotlib")
    records = read_csv(ns.csv)
    rows = select_rows(rows_in(records), ns.rows) if ns.rows else None
    sys.stdout.write(format_report(records, rows) + "\n" + provenance_note(records))
    if ns.plot:
        plot(records, ns.plot, rows, ns.limit if ns.limit is not None else record_limit(records))
    return 0


def cmd_spec(ns: argparse.Namespace) -> int:
    rows = select_rows(all_rows(), ns.rows)
    if ns.generate:
        for row in rows:
            ensure_instance(row, ns.instances, _log)
    strategies = list(ns.strategies.split(",")) if ns.strategies else list(STRATEGIES)
    if not ns.strategies:
        cmd = dmapf_command()
        strategies = [s for s in strategies if strategy_available(cmd, s)]
    text = runscript_xml(os.path.abspath(ns.instances), strategies, ns.limit)
    os.makedirs(os.path.dirname(os.path.abspath(ns.out)), exist_ok=True)
    with open(ns.out, "w") as out:
        out.write(text)
    _log(f"run script written to {ns.out} ({len(strategies)} strategies over {ns.instances})")
    return 0


def parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="dmapf-bench", description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    sub = ap.add_subparsers(dest="command", required=True)
    run = sub.add_parser("run", help="run the sweep", formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    run.add_argument("--out", default=None,
                     help=f"results CSV (resumable; one time limit per file); default {DEFAULT_OUT}, "
                          f"with --quick {QUICK_OUT}")
    run.add_argument("--plot", default=None, help="write a PNG plot here")
    run.add_argument("--rows", default=None, help="comma-separated globs/regexes of row ids, e.g. '20x20-*'")
    run.add_argument("--strategies", default=None,
                     help=f"comma-separated (default: {','.join(STRATEGIES)}; quick: {','.join(QUICK_STRATEGIES)})")
    run.add_argument("--quick", action="store_true",
                     help=f"CI subset: rows {','.join(QUICK_ROWS)}, strategies {','.join(QUICK_STRATEGIES)}, "
                          f"limit {QUICK_LIMIT:g} s")
    run.add_argument("--limit", type=float, default=None,
                     help=f"seconds per run (default {DEFAULT_LIMIT:g}; quick {QUICK_LIMIT:g}); "
                          f"killed at limit + {KILL_GRACE:g}")
    run.add_argument("--force", action="store_true", help="rerun pairs already in --out")
    run.add_argument("--quality-compare", action="store_true",
                     help=f"also run conflict with --quality any (column {ANY})")
    run.add_argument("--instances", default="bench-results/instances", help="instance cache")
    run.set_defaults(func=cmd_run)
    rep = sub.add_parser("report", help="print the report of an existing CSV")
    rep.add_argument("csv", nargs="?", default=DEFAULT_OUT)
    rep.add_argument("--rows", default=None)
    rep.add_argument("--plot", default=None)
    rep.add_argument("--limit", type=float, default=None,
                     help="draw this time limit in the plot (default: the CSV's limit_s)")
    rep.set_defaults(func=cmd_report)
    spec = sub.add_parser("spec", help="write a potassco-benchmark-tool run script",
                          formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    spec.add_argument("--out", default="bench-results/spec.xml")
    spec.add_argument("--instances", default="bench-results/instances")
    spec.add_argument("--limit", type=float, default=DEFAULT_LIMIT)
    spec.add_argument("--strategies", default=None)
    spec.add_argument("--rows", default=None, help="rows to generate with --generate")
    spec.add_argument("--generate", action="store_true", help="generate missing instances first")
    spec.set_defaults(func=cmd_spec)
    return ap


def main(argv: Optional[Sequence[str]] = None) -> None:
    """The ``dmapf-bench`` command; a missing extra is one line on stderr and exit 1."""
    ns = parser().parse_args(argv)
    try:
        code = ns.func(ns)
    except extras.MissingExtra as err:
        print(err, file=sys.stderr)
        code = extras.EXIT_MISSING
    sys.exit(code)


if __name__ == "__main__":
    main()
