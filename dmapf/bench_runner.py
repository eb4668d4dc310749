"""What every benchmark shares (``dmapf-bench``, ``dmapf-bench-scale``,
``dmapf-bench-crowded``): choosing rows, provenance, the ``dmapf`` command,
one child run with its wall time and peak RSS, the validation of its result,
and resumable CSVs.  Each benchmark's own rows, columns and report are in
its module (:mod:`dmapf.bench`, :mod:`dmapf.bench_scale`, :mod:`dmapf.bench_crowded`).
"""
from __future__ import annotations

import csv
import datetime
import fnmatch
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from typing import Any, Dict, Iterable, List, Mapping, Optional, Sequence, Tuple, TypeVar

from dmapf import __version__, allocator

#: the project root in a checkout (this file is dmapf/bench_runner.py); site-packages in an install
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
#: the child is killed this long after its own --time-limit
KILL_GRACE = 30.0

R = TypeVar("R")


# -- progress ----------------------------------------------------------------------

def progress(tool: str, message: str) -> None:
    """A benchmark's progress line on stderr, stamped with its command's name and the time."""
    print(f"[{tool} {time.strftime('%H:%M:%S')}] {message}", file=sys.stderr, flush=True)


# -- rows --------------------------------------------------------------------------

def select_rows(rows: Sequence[R], spec: Optional[str], tool: str = "dmapf-bench") -> List[R]:
    """The rows (anything with an ``id``) matching any comma-separated glob or
    regex of ``spec`` (all if empty); a pattern that matches none ends ``tool``."""
    if not spec:
        return list(rows)
    patterns = [p.strip() for p in spec.split(",") if p.strip()]
    chosen = []
    for row in rows:
        for pat in patterns:
            if fnmatch.fnmatchcase(row.id, pat) or _regex_match(pat, row.id):
                chosen.append(row)
                break
    unmatched = [p for p in patterns
                 if not any(fnmatch.fnmatchcase(r.id, p) or _regex_match(p, r.id) for r in rows)]
    if unmatched:
        raise SystemExit(f"{tool}: no row matches {', '.join(unmatched)} "
                         f"(rows: {', '.join(r.id for r in rows)})")
    return chosen


def _regex_match(pattern: str, text: str) -> bool:
    try:
        return re.fullmatch(pattern, text) is not None
    except re.error:
        return False



# -- provenance --------------------------------------------------------------------

def _git(root: str, *args: str) -> Optional[str]:
    """The stripped output of ``git -C root ARGS``, or None if git fails or is missing."""
    try:
        proc = subprocess.run(["git", "-C", root, *args], capture_output=True, text=True, timeout=30)
    except (OSError, subprocess.SubprocessError):
        return None
    return proc.stdout.strip() if proc.returncode == 0 else None


def installed_commit() -> Optional[str]:
    """The commit pip recorded for an install from a git URL (PEP 610 ``direct_url.json``), if any."""
    try:
        from importlib.metadata import PackageNotFoundError, distribution
        text = distribution("dmapf").read_text("direct_url.json")
        commit = json.loads(text or "{}").get("vcs_info", {}).get("commit_id")
    except (PackageNotFoundError, ValueError, AttributeError):
        return None
    return commit[:12] if isinstance(commit, str) and commit else None


def git_commit(root: str = ROOT) -> str:
    """The commit of the dmapf source that runs, or ``unknown``.

    In a git checkout of dmapf (``root`` is the top of the work tree, so an
    installed copy inside some other repository does not count) its HEAD,
    ``+dirty`` with uncommitted tracked changes; else the commit of an
    install from a git URL.
    """
    top = _git(root, "rev-parse", "--show-toplevel")
    if top and os.path.realpath(top) == os.path.realpath(root):
        head = _git(root, "rev-parse", "--short=12", "HEAD")
        if head:
            return head + ("+dirty" if _git(root, "status", "--porcelain", "--untracked-files=no") else "")
    return installed_commit() or "unknown"


def provenance(limit: float) -> Dict[str, str]:
    """The provenance columns of a CSV row: dmapf version, git commit, time limit,
    date (UTC), and the heap allocator the solver runs with (:mod:`dmapf.allocator`)."""
    date = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")
    return {"dmapf_version": __version__, "git_commit": git_commit(), "limit_s": f"{limit:g}", "date": date,
            "malloc": allocator.chosen()}



# -- one child run -------------------------------------------------------------------

def dmapf_command() -> List[str]:
    """How to start the solver: the venv's ``dmapf`` script next to this Python."""
    exe = os.path.join(os.path.dirname(sys.executable), "dmapf")
    if os.access(exe, os.X_OK):
        return [exe]
    found = shutil.which("dmapf")
    if found:
        return [found]
    return [sys.executable, "-c", f"import sys; sys.path.insert(0, {ROOT!r}); from dmapf.__main__ import main; main()"]


def strategy_available(cmd: Sequence[str], strategy: str) -> bool:
    """Whether the solver's command line accepts ``--strategy strategy``."""
    proc = subprocess.run(list(cmd) + ["--strategy", strategy, "--help"], stdout=subprocess.DEVNULL,
                          stderr=subprocess.PIPE, text=True, timeout=120)
    return not (proc.returncode == 2 and "invalid choice" in proc.stderr)


@dataclass
class Outcome:
    """What the parent saw of one child."""

    exit_code: int
    wall_s: float
    rss_kb: int
    killed: bool


#: A minimal launcher (``python -S``, a few MB) that forks and execs the solver
#: and reports the solver's own :func:`os.wait4` numbers.  Needed because on
#: Linux a child's ``ru_maxrss`` includes the address space it was forked from
#: (``exec`` keeps the old high-water mark): forked straight from this process
#: -- which holds clingo and the generator's state -- every child would report
#: at least our own size.
LAUNCHER = r"""
import os, sys, time
report, cmd = sys.argv[1], sys.argv[2:]
start = time.monotonic()
pid = os.fork()
if pid == 0:
    try:
        os.execvp(cmd[0], cmd)
    finally:
        os._exit(127)
_, status, usage = os.wait4(pid, 0)
wall = time.monotonic() - start
code = os.waitstatus_to_exitcode(status)
with open(report, "w") as out:
    out.write(f"{code} {wall:.6f} {usage.ru_maxrss}\n")
sys.exit(code if code >= 0 else 128 - code)
"""


def _descendants(pid: int) -> List[int]:
    """The processes below ``pid`` (Linux ``/proc``; empty elsewhere)."""
    found: List[int] = []
    try:
        with open(f"/proc/{pid}/task/{pid}/children") as handle:
            children = [int(c) for c in handle.read().split()]
    except (OSError, ValueError):
        return found
    for child in children:
        found += [child] + _descendants(child)
    return found


def tree_rss_kb(pid: int) -> int:
    """The summed resident set of the processes below ``pid`` (the solver and
    its Controls' processes, :mod:`dmapf.worker`), KB."""
    return sum(allocator.status_kb(p, "VmRSS") for p in _descendants(pid))


def run_child(cmd: Sequence[str], kill_after: float, stdout_path: str, stderr_path: str) -> Outcome:
    """Run ``cmd``; exit code, wall time and peak RSS (KB).

    The peak RSS is the larger of :func:`os.wait4`'s (the largest single
    process of the tree) and the summed RSS of the whole tree, sampled every
    0.1 s: dmapf runs a rebuilt Control in a child process.

    The command runs under :data:`LAUNCHER` in a new session; the whole group
    is killed after ``kill_after`` s.  Polls with ``WNOHANG`` so the group is
    only signalled while the launcher is not yet reaped (its pid, the group
    id, cannot have been reused).
    """
    import signal

    report = stderr_path + ".rusage"
    if os.path.exists(report):
        os.unlink(report)
    with open(stdout_path, "w") as out, open(stderr_path, "w") as err:
        start = time.monotonic()
        proc = subprocess.Popen([sys.executable, "-S", "-c", LAUNCHER, report] + list(cmd), stdout=out,
                                stderr=err, stdin=subprocess.DEVNULL, start_new_session=True)
        killed = False
        tree_peak, sampled = 0, 0.0
        while True:
            pid, status, usage = os.wait4(proc.pid, os.WNOHANG)
            if pid == proc.pid:
                break
            if time.monotonic() - sampled >= 0.1:
                tree_peak, sampled = max(tree_peak, tree_rss_kb(proc.pid)), time.monotonic()
            if not killed and time.monotonic() - start > kill_after:
                killed = True
                try:
                    os.killpg(proc.pid, signal.SIGKILL)
                except ProcessLookupError:  # pragma: no cover
                    pass
            time.sleep(0.01)
        wall = time.monotonic() - start
    code = os.waitstatus_to_exitcode(status)
    proc.returncode = code  # reaped here, so Popen must not wait again
    rss = int(usage.ru_maxrss)  # fallback (killed): an upper bound, see LAUNCHER
    try:
        with open(report) as handle:
            child_code, child_wall, child_rss = handle.read().split()
        code, wall, rss = int(child_code), float(child_wall), int(child_rss)
        os.unlink(report)
    except (OSError, ValueError):
        pass
    return Outcome(code, wall, max(rss, tree_peak), killed)


def validate_files(instance: str, result_path: str, on_goal: str = "stay",
                   horizon: str = "absolute") -> Tuple[object, List[str]]:
    """Read a result and validate it against its instance (as dmapf-validate does)."""
    from dmapf.result import read
    from dmapf.validate import load_instance, validate

    inst = load_instance([instance], on_goal, horizon)
    res = read(result_path)
    return res, validate(inst, res, on_goal=on_goal, horizon=horizon)


def checked_result(instance: str, result_path: str, base: str, on_goal: str = "stay",
                   horizon: str = "absolute") -> Tuple[Optional[Any], Dict[str, str]]:
    """Validate a child's result file: the result (None if unreadable) and the
    columns status, valid, violations and solved; problems go to ``base.violations``.

    The one reading of a result that every benchmark (Table 1, scale, crowded) shares.
    """
    try:
        res, problems = validate_files(instance, result_path, on_goal=on_goal, horizon=horizon)
    except Exception as err:  # an unreadable result or instance counts as invalid
        with open(base + ".violations", "w") as out:
            out.write(f"{type(err).__name__}: {err}\n")
        return None, {"status": "unreadable", "valid": "N", "violations": "1", "solved": "N"}
    if problems:
        with open(base + ".violations", "w") as out:
            out.write("\n".join(problems) + "\n")
    status = res.status  # type: ignore[attr-defined]
    return res, {"status": status, "valid": "N" if problems else "Y", "violations": str(len(problems)),
                 "solved": "Y" if status == "solved" and not problems else "N"}


def run_checked(args: Sequence[str], instance: str, base: str, limit: float) -> Tuple[Dict[str, str], Optional[Any]]:
    """Run a dmapf child (``args`` without ``--out``) that writes ``base.lp`` under
    ``--time-limit``, then read and validate its result (:func:`checked_result`).

    The columns time_s, rss_mb, exit_code, status, valid, violations, solved,
    and the result (None where there is none or it is unreadable).  The one
    child run of the Table-1 and crowded benchmarks.
    """
    result = base + ".lp"
    if os.path.exists(result):
        os.unlink(result)
    outcome = run_child(list(args) + ["--out", result, "--time-limit", f"{limit:g}"], limit + KILL_GRACE,
                        base + ".stdout", base + ".stderr")
    columns = {"time_s": f"{outcome.wall_s:.3f}", "rss_mb": f"{outcome.rss_kb / 1024:.1f}",
               "exit_code": str(outcome.exit_code), "solved": "N", "valid": "-"}
    if not os.path.exists(result):
        columns["status"] = "killed" if outcome.killed else "no-result"
        return columns, None
    res, checked = checked_result(instance, result, base)
    columns.update(checked)
    return columns, res


# -- the CSVs ------------------------------------------------------------------------

def read_csv(path: str) -> List[Dict[str, str]]:
    """The records of a results CSV (empty if there is none)."""
    if not os.path.exists(path):
        return []
    with open(path, newline="") as handle:
        return [dict(r) for r in csv.DictReader(handle)]


def write_csv(path: str, records: Iterable[Mapping[str, str]], columns: Sequence[str]) -> None:
    """(Re)write a results CSV with the current columns, atomically."""
    directory = os.path.dirname(os.path.abspath(path))
    os.makedirs(directory, exist_ok=True)
    handle, tmp = tempfile.mkstemp(prefix=".bench-", suffix=".csv", dir=directory)
    with os.fdopen(handle, "w", newline="") as out:
        writer = csv.DictWriter(out, fieldnames=list(columns), extrasaction="ignore", restval="")
        writer.writeheader()
        for rec in records:
            writer.writerow(rec)
    os.chmod(tmp, 0o644)
    os.replace(tmp, path)


def append_csv(path: str, rec: Mapping[str, str], columns: Sequence[str]) -> None:
    """Append one record (the file exists with the current header)."""
    with open(path, "a", newline="") as out:
        csv.DictWriter(out, fieldnames=list(columns), extrasaction="ignore", restval="").writerow(rec)
        out.flush()
        os.fsync(out.fileno())
