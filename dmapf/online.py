"""Online mode (``dmapf INSTANCE --online``): plan the instance, then answer event batches.

:func:`online_session` plans the instance and prints its plans; :func:`online`
then reads event batches on stdin and answers each on stdout (README
"Online mode"), in one of two protocols: fact batches ended by ``---``
(``--format facts``) or one JSON object per line (``--format json``), whose
answers carry only what changed from the batch's time on.  A batch that is
refused changes nothing, and the answer says so.  The front end is
:class:`dmapf.app.DmapfApp`.
"""
from __future__ import annotations

import json
from typing import Dict, Iterable, Iterator, List, Optional, Tuple

import clingo
from clingo.symbol import String, Symbol

from .events import Event, of_batch
from .grounding import Stopped, Stopper
from .instance import InputError, Instance, read_texts
from .instance import EXIT_INVALID
from .method import Method
from .options import EXIT_INTERRUPTED, EXIT_SOLVED, EXIT_UNSAT, Options
from .report import EventLog, add_meta, stderr
from .state import Cells
from .result import write as write_result

ONLINE_MARKER = "---"


def online_session(inst: Instance, opts: Options, stopper: Stopper, ctl: Optional[clingo.Control],
                   stdin: Iterable[str], stdout: object) -> int:
    """``--online``: plan the instance, print its plans, then answer batches; the exit code."""
    log = EventLog(stderr if opts.trace else None)
    method = Method(inst, opts, stopper, log, ctl=ctl)
    try:
        method.run()
    except InputError as err:  # a delay or position of the instance that cannot happen
        stderr(f"dmapf: invalid input: {err}")
        return EXIT_INVALID
    except Stopped:
        pass  # the answers below say so; no batch is read
    first = method.result()
    if opts.format == "json":
        print(json.dumps(answer(method, 0, {}, first_totals(), sorted(t for t, *_ in method.record.events))),
              file=stdout, flush=True)
        if not stopper.requested():
            online_json(method, stdin, stdout)
    else:
        print("\n".join(f"{sym}." for sym in first.symbols()
                        if sym.name in ("plan", "entered", "event_result", "unplaced", "unreachable")), file=stdout)
        print(ONLINE_MARKER, file=stdout, flush=True)
        if not stopper.requested():
            online(method, stdin, stdout)
    if stopper.requested():
        method.stopped()
    res = method.result()
    add_meta(res, inst, opts)
    if opts.out:
        write_result(opts.out, res)
    if res.status == "interrupted":
        return EXIT_INTERRUPTED
    return EXIT_SOLVED if res.status == "solved" else EXIT_UNSAT


def first_totals() -> Dict[str, int]:
    """The counters before anything was solved."""
    return {"solve_calls": 0, "ground_ms": 0, "solve_ms": 0, "unplaced": 0, "unreachable": 0}


def totals(method: "Method") -> Dict[str, int]:
    """The counters an answer reports the growth of."""
    timing = method.timing()
    rec = method.record
    return {"solve_calls": timing["solve_calls"], "ground_ms": timing["ground_ms"],
            "solve_ms": timing["solve_ms"], "unplaced": len(rec.unplaced), "unreachable": len(rec.unreachable)}


def process_batch(method: "Method", text: str, at: Optional[int] = None) -> List[int]:
    """Parse, check and process one batch; its event times.

    Raises :class:`InputError` with nothing changed: the facts, the batch's
    events (``at``: all at that time) and, against the plans as they are, the
    delays and positions of its first event time are checked before the
    first change.
    """
    symbols, _origin = read_texts([("batch", text)])
    fresh, events = of_batch(symbols, method.inst, method.last_event(), method.opts.horizon)
    if at is not None:
        if at < method.last_event():
            raise InputError(f"time {at} is before the last event time {method.last_event()}")
        wrong = sorted(t for t in events if t != at)
        if wrong:
            raise InputError(f"the batch is at t={at}, but it has events at t={wrong[0]}")
    if events:
        first = events[min(events)]
        method.deviations(Event(first.time, delays=first.delays, positions=first.positions))
    return method.batch(fresh, events)


def line_of(text: str, err: Exception) -> Tuple[int, str]:
    """The line of ``text`` an error names (``batch:L:...`` or the fact it quotes): its number and text."""
    lines = text.splitlines()
    message = str(err)
    for prefix in ("batch: cannot parse: batch:", "batch:"):
        if message.startswith(prefix):
            number = message[len(prefix):].split(":", 1)[0].split("-", 1)[0]
            if number.isdigit() and 0 < int(number) <= len(lines):
                return int(number), lines[int(number) - 1]
    fact = message.split(": ", 1)[0].replace(" ", "")
    for number, line in enumerate(lines, 1):
        if fact and fact in line.replace(" ", ""):
            return number, line
    return 0, ""


def waiting(stdin: Iterable[str], stopper: Stopper) -> Iterator[str]:
    """The lines of ``stdin``; a stop while waiting for one ends them (the
    signal handler raises :class:`Stopped` only while :attr:`Stopper.idle`)."""
    lines = iter(stdin)
    while True:
        stopper.idle = True
        try:
            line = next(lines)
        except (StopIteration, Stopped):
            return
        finally:
            stopper.idle = False
        yield line


def online(method: "Method", stdin: Iterable[str], stdout: object) -> None:
    """The facts protocol: fact batches on stdin, answers on stdout.

    Each batch is event facts ended by a line ``---``; the answer is the
    plans of the agents the batch changed or added, their ``entered/2``,
    the batch's ``event_result/4`` facts, then ``---``.  A refused batch is
    answered ``error("message")``, ``error_line(N,"text")`` (its offending
    line, if known) and ``state(unchanged)``.
    """
    lines: List[str] = []
    for line in waiting(stdin, method.stopper):
        if line.strip() != ONLINE_MARKER:
            lines.append(line)
            continue
        text, lines = "".join(lines), []
        before = {a: dict(c) for a, c in method.state.plan.items()}
        done = len(method.record.events)
        out: List[str] = []
        try:
            times = process_batch(method, text)
            for a in sorted(method.state.plan):
                if method.state.plan[a] != before.get(a):
                    cells = method.state.plan[a]
                    out.extend(f"plan({a},{t},{cells[t]})." for t in sorted(cells))
                    if a not in before and a in method.inst.joins:
                        out.append(f"entered({a},{min(cells)}).")
            out.extend(f"event_result({t},{st},{ch},{ms})." for t, st, ch, ms in method.record.events if t in times)
        except (InputError, RuntimeError) as err:
            number, bad = line_of(text, err)
            out.append(f"error({String(str(err))}).")
            if number:
                out.append(f"error_line({number},{String(bad.strip())}).")
            # a later event time of the batch is checked when it happens: the earlier ones stand
            out.append("state(unchanged)." if len(method.record.events) == done else
                       "state(changed).")
            out.extend(f"event_result({t},{st},{ch},{ms})." for t, st, ch, ms in method.record.events[done:])
        except Stopped:  # the stopped event was undone; earlier ones of the batch stand
            out += ['error("stopped").', "state(unchanged)." if len(method.record.events) == done
                    else "state(changed)."]
        print("\n".join(out + [ONLINE_MARKER]), file=stdout, flush=True)
        if method.stopper.requested():
            return
    if "".join(lines).strip():  # the input ended inside a batch: say so, change nothing
        print("\n".join([f"error({String('the input ended inside a batch (no line ---): it was not processed')}).",
                          "state(unchanged).", ONLINE_MARKER]), file=stdout, flush=True)


def online_json(method: "Method", stdin: Iterable[str], stdout: object) -> None:
    """The JSON protocol: one object per line in, one per line out (README "Online mode")."""
    for number, line in enumerate(waiting(stdin, method.stopper), 1):
        if not line.strip():
            continue
        before = {a: dict(c) for a, c in method.state.plan.items()}
        counters = totals(method)
        try:
            request = json.loads(line)
            if not isinstance(request, dict) or not isinstance(request.get("time"), int) \
                    or isinstance(request.get("time"), bool):
                raise InputError('a batch is an object {"time": T, "facts": "..."} with an integer time T')
            facts = request.get("facts", "")
            text = " ".join(facts) if isinstance(facts, list) else str(facts)
            t = request["time"]
            times = process_batch(method, text, at=t)
            reply = answer(method, t, before, counters, times)
        except (InputError, RuntimeError, ValueError) as err:
            reply = {"ok": False, "error": str(err), "line": number, "input": line.rstrip("\n"),
                     "state": "unchanged"}
        except Stopped:  # the stopped event was undone; earlier ones of the request stand
            reply = {"ok": False, "error": "stopped", "line": number, "input": line.rstrip("\n"),
                     "state": "unchanged" if totals(method) == counters else "changed"}
        print(json.dumps(reply), file=stdout, flush=True)
        if method.stopper.requested():
            return


def answer(method: "Method", t: int, before: Dict[Symbol, Cells], counters: Dict[str, int],
           times: List[int]) -> Dict[str, object]:
    """A JSON answer: status, changed and new agents, the plan deltas from ``t`` on, metrics."""
    state, rec, inst = method.state, method.record, method.inst
    plans: Dict[str, object] = {}
    changed: List[Symbol] = []
    new: List[Symbol] = []
    for a in sorted(state.plan):
        now = {tt: v for tt, v in state.plan[a].items() if tt >= t}
        if a in before and now == {tt: v for tt, v in before[a].items() if tt >= t}:
            continue
        (changed if a in before else new).append(a)
        plans[str(a)] = {"from": min(now) if now else t, "path": [str(now[tt]) for tt in sorted(now)]}
    events = [e for e in rec.events if e[0] in times]
    now_totals = totals(method)
    entered = {a: min(state.plan[a]) for a in new if a in inst.joins and state.plan[a]}
    metrics = {name: now_totals[name] - counters[name] for name in ("solve_calls", "ground_ms", "solve_ms")}
    metrics.update(time_ms=sum(e[3] for e in events), changed=len(changed),
                   entry_wait=sum(e - inst.join_time(a) for a, e in entered.items()))
    return {"ok": True, "time": t,
            "status": "unsolved" if any(e[1] != "solved" for e in events) else "solved",
            "changed": [str(a) for a in changed], "new": [str(a) for a in new], "plans": plans,
            "entered": {str(a): e for a, e in entered.items()},
            "unplaced": [str(a) for a in rec.unplaced[counters["unplaced"]:]],
            "unreachable": [str(a) for a in rec.unreachable[counters["unreachable"]:]],
            "events": [{"time": et, "status": st, "changed": ch, "time_ms": ms} for et, st, ch, ms in events],
            "metrics": metrics}
