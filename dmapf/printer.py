"""What ``dmapf`` prints: clingo's output formats for the final result.

The method runs many solve calls whose models are intermediate, so clingo
itself prints nothing (``--outf=3`` internally); this module prints the
one final answer in the format the user asked for, the way clingo would:

- ``--outf=0`` (text): clingo's frame (version, input, ``Answer: 1``,
  result, models, calls, time) around a time-indexed plan table in which a
  run of waits is one entry ``t1-t2:cell``; ``-q`` leaves the table out;
- ``--outf=2`` (JSON): clingo's JSON object; its last witness holds every
  fact of the result contract (plans, status, changes, metrics, meta), and
  the human summary goes to stderr;
- ``--outf=3``: nothing on stdout, the summary on stderr.

``--stats`` adds clasp's statistics summed over every solve call.
"""
from __future__ import annotations

import json
import sys
from typing import Any, Dict, List, Sequence, TextIO

import clingo

from . import __version__, allocator, worker
from .result import Result
from .report import summary, table

#: clingo's words for the status of the result contract
RESULT = {"solved": "SATISFIABLE", "unsolved": "UNSATISFIABLE", "interrupted": "UNKNOWN"}


def memory() -> str:
    """The peak resident sets for ``--stats``: this process, and the largest
    child process that served a rebuilt Control (:mod:`dmapf.worker`)."""
    import resource
    own = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss // 1024  # KB on Linux
    child = worker.peak_kb() // 1024
    return f"{own} MB peak" + (f" (and {child} MB in the largest Control process)" if child else "")


def _seconds(ms: Any) -> float:
    return round(float(ms or 0) / 1000, 3)


def stats_lines(stats: Dict[str, Any]) -> List[str]:
    """clasp's summed statistics in clingo's text layout (``--stats``)."""
    solvers = stats.get("accu", {}).get("solving", {}).get("solvers", {})
    lp = stats.get("problem", {})
    rows = [("Choices", solvers.get("choices")), ("Conflicts", solvers.get("conflicts")),
            ("Restarts", solvers.get("restarts")), ("Atoms", lp.get("atoms")),
            ("Rules", lp.get("rules")), ("Bodies", lp.get("bodies"))]
    return [""] + [f"{name:<13}: {int(value)}" for name, value in rows if value is not None]


class Printer:
    """Prints the final result in one of clingo's output formats."""

    def __init__(self, outf: int = 0, quiet: bool = False, stats: bool = False,
                 out: TextIO = sys.stdout, err: TextIO = sys.stderr) -> None:
        self.outf, self.quiet, self.stats, self.out, self.err = outf, quiet, stats, out, err

    def final(self, res: Result, files: Sequence[str], stats: Dict[str, Any], proven: bool = False) -> None:
        """Print the result of a run on ``files`` (``proven``: exit 30, every optimisation proven)."""
        word = "OPTIMUM FOUND" if proven and res.status == "solved" else RESULT.get(res.status, "UNKNOWN")
        if self.outf == 2:
            print(json.dumps(self.document(res, files, stats, word), indent=2), file=self.out, flush=True)
            print(summary(res), file=self.err, flush=True)
        elif self.outf == 3:
            print(summary(res), file=self.err, flush=True)
        else:
            print("\n".join(self.text(res, files, stats, word)), file=self.out, flush=True)

    def header(self) -> str:
        """The first line, as clingo prints its own."""
        return f"dmapf version {__version__} (clingo version {clingo.__version__})"

    def text(self, res: Result, files: Sequence[str], stats: Dict[str, Any], word: str) -> List[str]:
        """clingo's text frame around the plan table."""
        m = res.metrics
        lines = [self.header(), f"Reading from {files[0] if files else 'stdin'}{' ...' if len(files) > 1 else ''}",
                 "Solving..."]
        if not self.quiet:
            lines += ["Answer: 1"] + table(res)
        lines += [summary(res), word, "",
                  f"Models       : {1 if res.plans else 0}",
                  f"Calls        : {m.get('solve_calls', 0)}",
                  f"Time         : {_seconds(m.get('time_ms')):.3f}s (Grounding: {_seconds(m.get('ground_ms')):.3f}s"
                  f" Solving: {_seconds(m.get('solve_ms')):.3f}s)"]
        if self.stats and stats:
            lines += [f"Heap         : {allocator.in_use()}", f"Memory       : {memory()}"] + stats_lines(stats)
        return lines

    def document(self, res: Result, files: Sequence[str], stats: Dict[str, Any], word: str) -> Dict[str, Any]:
        """clingo's JSON object; the last witness is the whole result contract."""
        m = res.metrics
        witness: Dict[str, Any] = {} if self.quiet else {"Value": [str(s) for s in res.symbols()]}
        doc: Dict[str, Any] = {
            "Solver": self.header(), "Input": list(files), "Call": [{"Witnesses": [witness]}],
            "Result": word,
            "Models": {"Number": 1 if res.plans else 0, "More": "no"},
            "Calls": m.get("solve_calls", 0),
            "Time": {"Total": _seconds(m.get("time_ms")), "Grounding": _seconds(m.get("ground_ms")),
                     "Solve": _seconds(m.get("solve_ms"))},
        }
        if res.status == "interrupted":
            doc["Interrupted"] = True
        if self.stats and stats:
            doc["Stats"] = stats
        return doc
