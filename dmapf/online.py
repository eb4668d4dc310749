"""Online mode (``dmapf INSTANCE --online``): plan the instance, then answer event batches.

:func:`online_session` plans the instance and prints its plans; :func:`online`
then reads event batches on stdin and answers each on stdout (README
"Online mode").  The front end is :class:`dmapf.app.DmapfApp`.
"""
from __future__ import annotations

from typing import Iterable, List, Optional

import clingo
from clingo.symbol import String

import control
from .events import of_batch
from .grounding import Stopped, Stopper
from .instance import InputError, Instance, read_texts
from .options import EXIT_SOLVED, EXIT_UNSAT, Options
from .report import EventLog
from .result import write as write_result

ONLINE_MARKER = "---"


def online_session(inst: Instance, opts: Options, stopper: Stopper, ctl: Optional[clingo.Control],
                   stdin: Iterable[str], stdout: object) -> int:
    """``--online``: plan the instance, print its plans, then answer batches; the exit code."""
    from .app import add_meta, stderr  # the front end's helpers (app imports this module)
    log = EventLog(stderr if opts.trace else None)
    method = control.Method(inst, opts, stopper, log, ctl=ctl)
    method.run()
    first = method.result()
    print("\n".join(f"{sym}." for sym in first.symbols()
                    if sym.name in ("plan", "event_result", "unplaced", "unreachable")))
    print(ONLINE_MARKER, flush=True)
    online(method, stdin, stdout)
    res = method.result()
    add_meta(res, inst, opts)
    if opts.out:
        write_result(opts.out, res)
    return EXIT_SOLVED if res.status == "solved" else EXIT_UNSAT


def online(method: "control.Method", stdin: Iterable[str], stdout: object) -> None:
    """The ``--online`` protocol: fact batches on stdin, answers on stdout.

    Each batch is event facts ended by a line ``---``; the answer is the
    plans of the agents the batch changed or added, the batch's
    ``event_result/4`` facts (or ``error("...")``), then ``---``.
    """
    lines: List[str] = []
    for line in stdin:
        if line.strip() != ONLINE_MARKER:
            lines.append(line)
            continue
        text, lines = "".join(lines), []
        before = {a: dict(c) for a, c in method.state.plan.items()}
        out: List[str] = []
        try:
            symbols, _origin = read_texts([("batch", text)])
            fresh, events = of_batch(symbols, method.inst, method.last_event())
            times = method.batch(fresh, events)
            for a in sorted(method.state.plan):
                if method.state.plan[a] != before.get(a):
                    cells = method.state.plan[a]
                    out.extend(f"plan({a},{t},{cells[t]})." for t in sorted(cells))
            out.extend(f"event_result({t},{st},{ch},{ms})." for t, st, ch, ms in method.record.events if t in times)
        except (InputError, RuntimeError) as err:
            out.append(f"error({String(str(err))}).")
        except Stopped:
            out.append('error("stopped").')
        print("\n".join(out + [ONLINE_MARKER]), file=stdout, flush=True)
