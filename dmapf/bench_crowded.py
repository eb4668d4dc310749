"""``dmapf-bench-crowded``: the crowded regime (issue 16), where the conflict set really grows.

Families (instances generated deterministically by :mod:`dmapf.generate`, by
seed, and cached in ``bench-results/crowded-instances/``):

* ``dense`` -- 16x16 and 20x20 grids with 60-100 existing agents whose plans
  are optimised (sum of costs) and 4-16 new agents with random tasks;
* ``seed`` -- the seed-like Table-1 family (:func:`dmapf.generate.table1`):
  the existing plans are first answer sets that wander, the new agents go
  corner to corner;
* ``warehouse`` -- the MovingAI warehouse map (../shared/benchmarks) with
  100-200 existing agents whose plans execute and 10-20 joining at t=10;
* ``aisles`` -- robots parked in narrow aisles and one new robot per aisle
  passing them all (:func:`dmapf.generate.aisles`): the minimum subset is
  every parked robot, so ``enumerate`` tries thousands of subsets; run with
  ``--slack 16``, so that a parked robot may wait in its pocket.

Every strategy runs in its own ``dmapf`` child (:func:`dmapf.bench_runner.run_child`),
every plan is validated, one CSV line per (row, strategy) is appended
(resumable: pairs already in the CSV are skipped unless ``--force``).
``conflict-paper`` is ``conflict --keep none``, the paper's step 3c.  After
the sweep the CSV is rewritten with the columns that compare a run with the
row's ``min-change`` (its changed agents, proof status and bound, the
ratio); the report prints the medians per family against the issue's
targets, and ``--plot`` draws changed agents against new agents and time
against the final |C|.
"""
from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time
from dataclasses import dataclass
from typing import Dict, List, Mapping, Optional, Sequence, Tuple

from dmapf import extras
from dmapf.bench_runner import (append_csv, dmapf_command, progress, provenance, read_csv, run_checked, select_rows,
                                write_csv)

DATA = os.path.join("..", "shared", "benchmarks")
WAREHOUSE = ("movingai/warehouse-10-20-10-2-1.map", "movingai/warehouse-10-20-10-2-1-random-1.scen")
DEFAULT_OUT = "bench-results/crowded.csv"
DEFAULT_PLOT = "bench-results/crowded.png"
INSTANCES = "bench-results/crowded-instances"
RUNS = "bench-results/crowded-runs"
DEFAULT_LIMIT = 60.0
STRATEGIES = ("conflict", "conflict-paper", "enumerate", "enumerate-paper", "replan-all", "min-change")
#: a bench strategy -> the dmapf options it runs with (``-paper``: the paper's step 3c)
ARGS = {"conflict-paper": ["--strategy", "conflict", "--keep", "none"],
        "enumerate-paper": ["--strategy", "enumerate", "--keep", "none"]}

COLUMNS = ["row", "family", "n", "existing", "new", "seed", "strategy", "solved", "status", "exit_code", "valid",
           "time_s", "ground_s", "solve_s", "expansions", "conflict_set", "subset", "subsets_tried", "changed",
           "changed_lb", "changed_proven", "min_change_changed", "min_change_proven", "min_change_lb",
           "changed_ratio", "soc", "rss_mb", "violations",
           "dmapf_version", "git_commit", "limit_s", "date"]


@dataclass(frozen=True)
class Row:
    """One instance of the sweep."""

    id: str
    family: str
    n: int
    existing: int
    new: int
    seed: int
    #: dmapf options every strategy of the row runs with
    options: Tuple[str, ...] = ()

    @property
    def group(self) -> str:
        """The rows a median is taken over (one family, size and team)."""
        return self.id.rsplit("-s", 1)[0]


def _log(message: str) -> None:
    """A progress line on stderr."""
    progress("dmapf-bench-crowded", message)


def all_rows() -> List[Row]:
    """Every row, in table order."""
    rows: List[Row] = []
    for family, n, e, k, seeds in (("dense", 16, 70, 8, (1, 2, 3)), ("dense", 16, 60, 4, (1,)),
                                   ("dense", 20, 100, 16, (1,)), ("seed", 16, 70, 8, (1, 2, 3)),
                                   ("seed", 20, 80, 8, (3,)), ("warehouse", 0, 100, 10, (1,)),
                                   ("warehouse", 0, 200, 20, (1,))):
        size = "wh" if family == "warehouse" else f"{n}x{n}"
        rows += [Row(f"{family}-{size}-{e}+{k}-s{s}", family, n, e, k, s) for s in seeds]
    for count, parked in ((2, 3), (2, 4), (3, 3)):  # aisles of 16 cells
        rows += [Row(f"aisles-{count}x16-{count * parked}+{count}-s{s}", "aisles", 16, count * parked, count, s,
                     ("--slack", "16")) for s in (1, 2, 3)]
    return rows


def instance_text(row: Row, data: str) -> str:
    """Generate the row's instance (deterministic by seed)."""
    from dmapf import generate

    if row.family == "dense":
        return generate.dense(row.n, row.existing, row.new, row.seed)
    if row.family == "seed":
        return generate.table1(row.n, row.existing, row.new, row.seed, tries=20)
    if row.family == "aisles":
        return generate.aisles(row.new, row.existing // row.new, row.n, row.seed)
    return generate.warehouse(os.path.join(data, WAREHOUSE[0]), os.path.join(data, WAREHOUSE[1]),
                              row.existing, row.new, row.seed)


def ensure_instance(row: Row, directory: str, data: str) -> str:
    """The cached instance of ``row``, generated if missing (written atomically)."""
    path = os.path.join(directory, f"{row.id}.lp")
    if os.path.exists(path):
        return path
    os.makedirs(directory, exist_ok=True)
    started = time.monotonic()
    text = instance_text(row, data)
    handle, tmp = tempfile.mkstemp(prefix=".gen-", suffix=".lp", dir=directory)
    with os.fdopen(handle, "w") as out:
        out.write(text)
    os.replace(tmp, path)
    _log(f"generated {path} in {time.monotonic() - started:.1f} s")
    return path


def run_strategy(row: Row, instance: str, strategy: str, limit: float, workdir: str,
                 cmd: Sequence[str]) -> Dict[str, str]:
    """One strategy on one instance in a child process; its CSV record."""
    os.makedirs(workdir, exist_ok=True)
    args = list(cmd) + [instance] + ARGS.get(strategy, ["--strategy", strategy]) + list(row.options)
    rec = {c: "" for c in COLUMNS}
    rec.update(row=row.id, family=row.family, n=str(row.n), existing=str(row.existing), new=str(row.new),
               seed=str(row.seed), strategy=strategy, **provenance(limit))
    columns, res = run_checked(args, instance, os.path.join(workdir, f"{row.id}-{strategy}"), limit)
    rec.update(columns)
    if res is None:
        return rec
    m = res.metrics  # type: ignore[attr-defined]
    for key in ("expansions", "conflict_set", "subset", "subsets_tried", "changed", "changed_lb",
                "changed_proven", "soc"):
        if key in m:
            rec[key] = str(m[key])
    for key, ms in (("ground_s", "ground_ms"), ("solve_s", "solve_ms")):
        if ms in m:
            rec[key] = f"{m[ms] / 1000:.3f}"
    return rec


def compare(records: Sequence[Dict[str, str]]) -> None:
    """Fill the columns that compare each run with its row's min-change run."""
    # a reference is a valid min-change result with its bound (also one stopped with its best plan)
    ref = {r["row"]: r for r in records if r["strategy"] == "min-change" and r.get("valid") == "Y"
           and r.get("changed") and r.get("changed_lb")}
    for rec in records:
        mc = ref.get(rec["row"])
        if mc is None:
            continue
        rec["min_change_changed"] = mc["changed"]
        rec["min_change_proven"] = mc.get("changed_proven", "")
        rec["min_change_lb"] = mc.get("changed_lb", "")
        if rec.get("changed") and int(mc["changed"]):
            rec["changed_ratio"] = f"{int(rec['changed']) / int(mc['changed']):.2f}"


def _f(value: Optional[str]) -> Optional[float]:
    try:
        return float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return None


def _median(values: Sequence[Optional[float]]) -> Optional[float]:
    got = [v for v in values if v is not None]
    return statistics.median(got) if got else None


def _cell(value: Optional[float], digits: int = 1) -> str:
    return "–" if value is None else f"{value:.{digits}f}"


# -- the report ----------------------------------------------------------------------

def groups(records: Sequence[Mapping[str, str]]) -> Dict[Tuple[str, str], List[Mapping[str, str]]]:
    """Records by (row group, strategy)."""
    out: Dict[Tuple[str, str], List[Mapping[str, str]]] = {}
    for rec in records:
        out.setdefault((rec["row"].rsplit("-s", 1)[0], rec["strategy"]), []).append(rec)
    return out


def medians(recs: Sequence[Mapping[str, str]]) -> Dict[str, Optional[float]]:
    """The median of each numeric column over a group's runs (solved runs only for changed)."""
    keys = ("time_s", "ground_s", "solve_s", "expansions", "conflict_set", "subset", "subsets_tried")
    out = {k: _median([_f(r.get(k)) for r in recs]) for k in keys}
    out["changed"] = _median([_f(r.get("changed")) for r in recs if r.get("valid") == "Y"
                              and (r.get("solved") == "Y" or r.get("changed_lb"))])
    out["solved"] = float(sum(1 for r in recs if r.get("solved") == "Y"))
    return out


def paired_ratio(records: Sequence[Mapping[str, str]], group: str, a: str, b: str, key: str = "time_s") -> Optional[float]:
    """The median over a group's instances of ``key`` of strategy a / strategy b in the same run."""
    by = {(r["row"], r["strategy"]): r for r in records if r["row"].rsplit("-s", 1)[0] == group}
    ratios = []
    for (row, strategy), rec in by.items():
        other = by.get((row, b))
        if strategy == a and other and _f(rec.get(key)) is not None and _f(other.get(key)):
            ratios.append(_f(rec.get(key)) / _f(other.get(key)))  # type: ignore[operator]
    return _median(ratios)


def format_report(records: Sequence[Mapping[str, str]]) -> str:
    """Medians per family and strategy, and the issue's targets."""
    lines = ["| rows | strategy | solved | time s | ground s | solve s | expansions | final C | S | subsets tried "
             "| changed | min-change changed (proven, lb) |", "|" + "---|" * 12]
    grouped = groups(records)
    for (group, strategy), recs in grouped.items():
        m = medians(recs)
        mc = [(r.get("min_change_changed"), r.get("min_change_proven"), r.get("min_change_lb")) for r in recs]
        ref = ", ".join(f"{c} ({'yes' if p == '1' else 'no'}, {lb})" for c, p, lb in mc if c)
        lines.append(f"| {group} (n={len(recs)}) | {strategy} | {m['solved']:.0f} | {_cell(m['time_s'])} | "
                     f"{_cell(m['ground_s'])} | {_cell(m['solve_s'])} | {_cell(m['expansions'], 0)} | "
                     f"{_cell(m['conflict_set'], 0)} | {_cell(m['subset'], 0)} | {_cell(m['subsets_tried'], 0)} | "
                     f"{_cell(m['changed'], 0)} | {ref or '–'} |")
    return "\n".join(lines + [""] + targets(records, grouped))


def targets(records: Sequence[Mapping[str, str]],
            grouped: Mapping[Tuple[str, str], Sequence[Mapping[str, str]]]) -> List[str]:
    """The issue's targets, each met or missed, from the medians."""
    out = ["Targets (medians):"]
    for group in sorted({g for g, _ in grouped}):
        for conflict_s, enumerate_s in (("conflict", "enumerate"), ("conflict-paper", "enumerate-paper")):
            tried = medians(grouped.get((group, enumerate_s), [])).get("subsets_tried")
            if tried is not None and tried >= 10:
                ratio = paired_ratio(records, group, conflict_s, enumerate_s)
                out.append(f"- {group}: {enumerate_s} tries {tried:.0f} subsets; {conflict_s}/{enumerate_s} time "
                           f"{_cell(ratio, 2)} (target <= 0.2: {'met' if ratio is not None and ratio <= 0.2 else 'missed'})")
        conflict = medians(grouped.get((group, "conflict"), []))
        if group.startswith("dense-16x16-70+8"):
            ratio = paired_ratio(records, group, "conflict", "min-change", "changed")
            ok = conflict["time_s"] is not None and conflict["time_s"] <= 10 and ratio is not None and ratio <= 1.2
            out.append(f"- {group}: conflict {_cell(conflict['time_s'])} s (target <= 10), changed / min-change's "
                       f"changed {_cell(ratio, 2)} (target <= 1.2): {'met' if ok else 'missed'}")
        if group.startswith("warehouse"):
            ratio = paired_ratio(records, group, "conflict", "replan-all")
            team = sum(int(x) for x in group.split("-")[-1].split("+"))
            share = None if conflict["changed"] is None else conflict["changed"] / team
            ok = ratio is not None and ratio <= 0.1 and share is not None and share <= 0.1
            out.append(f"- {group}: conflict/replan-all time {_cell(ratio, 2)} (target <= 0.1), changed "
                       f"{_cell(share and 100 * share)}% of the team (target <= 10%): {'met' if ok else 'missed'}"
                       " (replan-all's time is the limit when it did not finish: the ratio is then an upper bound)")
    invalid = [f"{r['row']}/{r['strategy']}" for r in records if r.get("valid") == "N"]
    out.append(f"- every result valid: {'yes' if not invalid else 'no: ' + ', '.join(invalid)}")
    return out


MARKERS = {"conflict": ("o", "tab:blue"), "conflict-paper": ("x", "tab:cyan"), "enumerate": ("s", "tab:orange"),
           "enumerate-paper": ("+", "tab:brown"),
           "replan-all": ("^", "tab:red"), "min-change": ("D", "tab:green")}


def plot(records: Sequence[Mapping[str, str]], path: str) -> None:
    """Changed agents against new agents, and time against the final |C|."""
    extras.require("dmapf-bench-crowded --plot", "bench", "matplotlib")
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (left, right) = plt.subplots(1, 2, figsize=(12, 5))
    for strategy, (marker, color) in MARKERS.items():
        recs = [r for r in records if r["strategy"] == strategy and r.get("valid") == "Y" and r.get("changed")]
        left.scatter([int(r["new"]) for r in recs], [int(r["changed"]) for r in recs], marker=marker,
                     color=color, label=strategy, alpha=0.7)
        timed = [r for r in recs if r.get("conflict_set") and _f(r.get("time_s"))]
        right.scatter([int(r["conflict_set"]) for r in timed], [_f(r["time_s"]) for r in timed], marker=marker,
                      color=color, label=strategy, alpha=0.7)
    left.set(xlabel="new agents", ylabel="changed existing agents", title="changed agents")
    right.set(xlabel="final |C|", ylabel="time (s)", yscale="log", title="time against the final conflict set")
    left.legend()
    fig.tight_layout()
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    fig.savefig(path, dpi=110)


# -- the command ------------------------------------------------------------------------

def sweep(rows: Sequence[Row], strategies: Sequence[str], ns: argparse.Namespace) -> List[Dict[str, str]]:
    """Run every (row, strategy) pair not yet in the CSV; all records."""
    records = read_csv(ns.out)
    if ns.force:
        wanted = {(r.id, s) for r in rows for s in strategies}
        records = [r for r in records if (r["row"], r["strategy"]) not in wanted]
    done = {(r["row"], r["strategy"]) for r in records}
    write_csv(ns.out, records, COLUMNS)
    cmd = dmapf_command()
    for row in rows:
        todo = [s for s in strategies if (row.id, s) not in done]
        if not todo:
            continue
        instance = ensure_instance(row, ns.instances, ns.data)
        for strategy in todo:
            rec = run_strategy(row, instance, strategy, ns.limit, ns.workdir, cmd)
            _log(f"{row.id} {strategy}: {rec['status']} in {rec['time_s']} s, changed {rec['changed'] or '–'}, "
                 f"|C| {rec['conflict_set'] or '–'}, subsets tried {rec['subsets_tried'] or '–'}")
            append_csv(ns.out, rec, COLUMNS)
            records.append(rec)
    compare(records)
    write_csv(ns.out, records, COLUMNS)
    return records


def parser() -> argparse.ArgumentParser:
    """The command line."""
    ap = argparse.ArgumentParser(prog="dmapf-bench-crowded", description=__doc__.split("\n\n")[0])
    ap.add_argument("--rows", help="comma-separated globs or regexes of row ids (default: all)")
    ap.add_argument("--strategies", default=",".join(STRATEGIES))
    ap.add_argument("--limit", type=float, default=DEFAULT_LIMIT, help="seconds per run")
    ap.add_argument("--out", default=DEFAULT_OUT)
    ap.add_argument("--plot", default=None, help="write the PNG here")
    ap.add_argument("--instances", default=INSTANCES)
    ap.add_argument("--workdir", default=RUNS)
    ap.add_argument("--data", default=DATA, help="the benchmark data folder (the warehouse map)")
    ap.add_argument("--force", action="store_true", help="rerun pairs already in the CSV")
    ap.add_argument("--report-only", action="store_true", help="print the report of the CSV, run nothing")
    return ap


def main(argv: Optional[Sequence[str]] = None) -> None:
    """``dmapf-bench-crowded``."""
    ns = parser().parse_args(argv)
    rows = select_rows(all_rows(), ns.rows, "dmapf-bench-crowded")  # type: ignore[arg-type]
    strategies = [s for s in ns.strategies.split(",") if s]
    unknown = [s for s in strategies if s not in STRATEGIES]
    if unknown:
        raise SystemExit(f"dmapf-bench-crowded: unknown strategies {', '.join(unknown)}")
    records = read_csv(ns.out) if ns.report_only else sweep(rows, strategies, ns)
    if ns.report_only:
        compare(records)
    print(format_report(records))
    if ns.plot:
        plot(records, ns.plot)


if __name__ == "__main__":
    main(sys.argv[1:])
