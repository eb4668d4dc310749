"""A Control in a process of its own, so that a rebuild gives back all its memory.

clingo keeps every symbol a grounding creates until the process ends
(potassco/clingo#203), and the heap pages those symbols share with a freed
Control stay resident.  A long stream therefore grew by some 0.4 MB per
event however often its Control was rebuilt.  So every Control from the
first rebuild on lives in a child process (``python -m dmapf.worker``;
``--control-process no`` keeps it in this one), and a rebuild ends that
process: the memory of the parts nobody can touch any more goes with it.

:class:`ControlProcess` has :class:`~dmapf.grounding.Grounder`'s interface.
The child runs a real Grounder and answers one request at a time, in order;
assignments and groundings are sent without waiting (their answers are read
before the next call that returns something), so the two processes work in
parallel.  Symbols cross the pipe as text, and models come back as the text
of their atoms (:class:`~dmapf.grounding.Outcome` ``texts``): the parent
never interns the child's atoms.  A stop (time limit, signal) seen by the
parent while it waits is passed on as one byte on a third pipe; the child's
:class:`_PipeStopper` sees it and ends its solve call (an anytime call
returns its best model) or abandons its grounding, as in one process.  The
child runs in a session of its own, so the signals of a terminal or a
process group reach only the parent, which decides; if the parent dies, the
stop pipe's end of file stops the child's call and the request pipe's ends
its loop.  A spare child is started ahead of need, so that a rebuild does
not wait for Python and clingo to load.
"""
from __future__ import annotations

import os
import select
import signal
import subprocess
import sys
from multiprocessing.connection import Connection
from typing import Any, Dict, List, Optional, Sequence, Tuple

from clingo.symbol import Symbol, parse_term

from . import allocator
from .grounding import Externals, Grounder, OutOfMemory, Outcome, Settings, Stopped, Stopper, provenance

#: how often the parent checks its stopper while it waits for an answer (s)
POLL = 0.05
#: answers the child may owe before the parent reads them: far fewer than a
#: pipe's buffer holds (64 KB; an answer is some 40 bytes), so that neither
#: process ever blocks writing while the other does
MAX_WAITING = 256
#: the spare child, started ahead of the next rebuild
_SPARE: List["_Child"] = []
#: the children serving a Control now, and the highest peak RSS (KB) of those ended
_SERVING: List["_Child"] = []
_ENDED_PEAK = [0]


def available() -> bool:
    """Whether a child can be started: on a POSIX system (the pipes are passed
    as file descriptors), from a Python interpreter (not, say, a clingo binary
    with Python embedded, whose ``sys.executable`` is clingo itself or empty);
    if not, a rebuilt Control stays in this process."""
    return os.name == "posix" and os.path.basename(sys.executable or "").lower().startswith("python")


class _Child:
    """A started ``python -m dmapf.worker`` and the parent's ends of its three
    pipes: requests, answers, and stops."""

    def __init__(self) -> None:
        to_child_r, to_child_w = os.pipe()
        from_child_r, from_child_w = os.pipe()
        stop_r, self.stop_w = os.pipe()
        # the child imports this package as the parent does (PYTHONPATH, a checkout, clingo main.lp)
        root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
        env = dict(os.environ, PYTHONPATH=os.pathsep.join([root] + sys.path))
        fds = (to_child_r, from_child_w, stop_r)
        self.proc = subprocess.Popen([sys.executable, "-m", "dmapf.worker", *map(str, fds)], pass_fds=fds,
                                     env=env, stdin=subprocess.DEVNULL, start_new_session=True)
        for fd in fds:
            os.close(fd)
        self.send = Connection(to_child_w, readable=False)
        self.recv = Connection(from_child_r, writable=False)

    def stop(self) -> None:
        """Tell the child to stop its current call (and every later one)."""
        try:
            os.write(self.stop_w, b"!")
        except OSError:  # the child is gone: its answer says so
            pass

    def peak_kb(self) -> int:
        """The child's peak resident set so far (``VmHWM``, KB), 0 where unknown."""
        return allocator.status_kb(self.proc.pid, "VmHWM")

    def close(self) -> None:
        """End the child: its pipe closes, and it exits (even in an abandoned grounding)."""
        self.send.close()  # the child exits at once (its exit is not waited for)
        self.recv.close()
        os.close(self.stop_w)


def _take_child() -> _Child:
    """The spare child if there is one, else a new one; a new spare is started."""
    child = _SPARE.pop() if _SPARE and _SPARE[0].proc.poll() is None else _Child()
    _SPARE[:] = [_Child()]
    _SERVING.append(child)
    return child


def peak_kb() -> int:
    """The highest peak resident set (KB) of any child that served a Control
    in this run (``--stats``); 0 if none did."""
    return max([_ENDED_PEAK[0]] + [child.peak_kb() for child in _SERVING])


class ControlProcess(Externals):
    """:class:`~dmapf.grounding.Grounder`'s interface, served by a child process."""

    def __init__(self, base: str, stopper: Stopper, retime: bool = False, args: Sequence[str] = (),
                 like: Optional[Settings] = None) -> None:
        self.stopper = stopper
        self.child = _take_child()
        Externals.__init__(self)
        self.nparts = 0
        self.ground_ms = self.solve_ms = self.solve_calls = 0
        self.busy = False
        self._waiting = 0
        self._failure: Optional[Tuple[str, str]] = None
        #: the clingo settings the child's Control is given (and so has)
        self.like: Settings = dict(like or {})
        self._post(("init", base, retime, list(args), self.like))

    # -- the pipe -------------------------------------------------------------
    def _post(self, request: Tuple[Any, ...]) -> None:
        """Send a request whose answer is read later (:meth:`call`)."""
        if self.busy:
            raise Stopped()
        while self._waiting >= MAX_WAITING:
            self._answer()
        try:
            self.child.send.send(request)
        except (BrokenPipeError, OSError):
            self._lost()
        self._waiting += 1

    def call(self, *request: Any) -> Any:
        """Send a request and return its answer (after those of the earlier ones)."""
        self._post(request)
        value = None
        while self._waiting:
            value = self._answer()
        if self._failure is not None:
            kind, message = self._failure
            self._failure = None
            raise _error(kind, message)
        return value

    def _answer(self) -> Any:
        """Wait for the next answer, passing a stop on to the child."""
        told = False
        while not self.child.recv.poll(POLL):
            if self.child.proc.poll() is not None:
                self._lost()
            if not told and self.stopper.requested():
                self.child.stop()
                told = True
        try:
            kind, value, counters = self.child.recv.recv()
        except (EOFError, OSError):
            self._lost()
        self._waiting -= 1
        self.ground_ms, self.solve_ms, self.solve_calls = counters
        if kind == "stopped":
            self.busy = self.busy or value == "abandoned"
            self._failure = self._failure or ("Stopped", "")
        elif kind != "ok":
            self._failure = self._failure or (kind, value)
        return value

    def _lost(self) -> None:
        """The child died (the kernel's out-of-memory killer, or a crash)."""
        code = self.child.proc.wait()
        self.busy = True
        if code in (-signal.SIGKILL, 33):
            raise OutOfMemory(f"the Control's process ended (exit {code})")
        raise RuntimeError(f"the Control's process ended unexpectedly (exit {code})")

    # -- Grounder's interface ---------------------------------------------------
    @property
    def abandoned(self) -> bool:
        """Whether a stop left a grounding running in the child."""
        return self.busy

    def ground(self, facts: str, parts: List[Tuple[str, Sequence[Symbol]]], check: bool = True) -> int:
        """Ground ``facts`` with ``parts`` in the child (answered later); the part's number."""
        if check:
            self.stopper.check()
        self._post(("ground", facts, [(name, [str(arg) for arg in args]) for name, args in parts]))
        number = self.nparts
        self.nparts += 1
        return number

    def _declared(self, sym: Symbol) -> None:
        self._post(("declare", str(sym)))

    def _assign(self, sym: Symbol, value: bool) -> None:
        self._post(("set", str(sym), value))

    def free(self, sym: Symbol) -> None:
        """Make an external free (see :meth:`Grounder.free`)."""
        self._post(("free", str(sym)))

    def _release(self, sym: Symbol) -> None:
        self._post(("release", str(sym)))

    def solve(self, assumptions: Sequence[Tuple[Symbol, bool]], optimize: bool,
              budget: Optional[int] = None, core: bool = False, anytime: bool = False) -> Outcome:
        """One solve call in the child (see :meth:`Grounder.solve`)."""
        self.stopper.check()
        return _outcome(self.call("solve", _texts(assumptions), optimize, budget, core, anytime))

    def core(self, assumptions: Sequence[Tuple[Symbol, bool]], assumed: Sequence[Symbol]) -> Outcome:
        """A satisfiability call naming an unsatisfiable core (see :meth:`Grounder.core`)."""
        self.stopper.check()
        return _outcome(self.call("core", _texts(assumptions), [str(sym) for sym in assumed]))

    def statistics(self) -> Dict[str, Any]:
        """clasp's statistics of the child's Control (see :meth:`Grounder.statistics`);
        none if a stop left it grounding (its answers to the requests before
        this one may only now say so)."""
        if not self.busy:
            try:
                return self.call("statistics")
            except Stopped:
                pass
        return {}

    def settings(self) -> Settings:
        """The child's clingo settings that differ from the defaults: those it was given."""
        return dict(self.like)

    def provenance(self) -> Tuple[str, Dict[str, str]]:
        """The solver's seed and the changed clingo options, for ``meta/2``."""
        return provenance(self.like)

    def close(self) -> None:
        """End the child process (a rebuild): all its memory goes back to the system."""
        _ENDED_PEAK[0] = max(_ENDED_PEAK[0], self.child.peak_kb())
        if self.child in _SERVING:
            _SERVING.remove(self.child)
        if not self.busy:
            self.child.close()


def _texts(assumptions: Sequence[Tuple[Symbol, bool]]) -> List[Tuple[str, bool]]:
    return [(str(sym), value) for sym, value in assumptions]


def _outcome(wire: Dict[str, Any]) -> Outcome:
    """An :class:`Outcome` from the child's answer: atoms as text only."""
    outcome = Outcome(sat=wire["sat"], proven=wire["proven"], cost=wire["cost"], dl=wire["dl"],
                      lower=wire["lower"], stopped=wire["stopped"],
                      core=[parse_term(text) for text in wire["core"]])
    outcome.set_texts(wire["texts"])
    return outcome


def _error(kind: str, message: str) -> BaseException:
    """The parent's exception for a failure the child answered."""
    if kind == "Stopped":
        return Stopped()
    if kind == "OutOfMemory":
        return OutOfMemory(message)
    return RuntimeError(message)


# -- the child ------------------------------------------------------------------
def _wire(outcome: Outcome) -> Dict[str, Any]:
    """What the parent needs of an :class:`Outcome`, as plain data."""
    return {"sat": outcome.sat, "texts": outcome.texts, "proven": outcome.proven, "cost": outcome.cost,
            "dl": outcome.dl, "lower": outcome.lower, "stopped": outcome.stopped,
            "core": [str(sym) for sym in outcome.core]}


def _symbols(texts: Sequence[Tuple[str, bool]]) -> List[Tuple[Symbol, bool]]:
    return [(parse_term(text), value) for text, value in texts]


def _serve(g: Grounder, request: Tuple[Any, ...]) -> Any:
    """Carry out one request on the child's Grounder; its answer."""
    op, args = request[0], request[1:]
    if op == "ground":
        facts, parts = args
        return g.ground(facts, [(name, [parse_term(a) for a in params]) for name, params in parts], check=False)
    if op in ("declare", "set", "free", "release"):
        sym = parse_term(args[0])
        return g.set(sym, args[1]) if op == "set" else getattr(g, op)(sym)
    if op == "solve":
        assumptions, optimize, budget, core, anytime = args
        return _wire(g.solve(_symbols(assumptions), optimize, budget, core, anytime))
    if op == "core":
        return _wire(g.core(_symbols(args[0]), [parse_term(text) for text in args[1]]))
    if op == "statistics":
        return g.statistics()
    raise ValueError(f"unknown request {op!r}")


class _PipeStopper(Stopper):
    """The child's stopper: stopped once the parent writes to (or closes) the stop pipe."""

    def __init__(self, fd: int) -> None:
        super().__init__()
        self.fd = fd

    def requested(self) -> bool:
        """Whether the parent asked for a stop (or died); checked every 50 ms in a call."""
        if not self.flag and select.select([self.fd], [], [], 0)[0]:
            self.flag = True
        return self.flag


def serve(requests: Connection, answers: Connection, stopper: Stopper) -> None:
    """The child's loop: make the Grounder, then answer every request in order."""
    g: Optional[Grounder] = None
    while True:
        try:
            request = requests.recv()
        except (EOFError, OSError):
            return
        try:
            if g is None:
                _op, base, retime, args, like = request
                g = Grounder(base, stopper, retime=retime, args=args, like=like)
                answer: Tuple[str, Any] = ("ok", None)
            else:
                answer = ("ok", _serve(g, request))
        except OutOfMemory as err:
            answer = ("OutOfMemory", str(err))
        except Stopped:
            answer = ("stopped", "abandoned" if g is not None and g.abandoned else "")
        except MemoryError as err:
            answer = ("OutOfMemory", str(err))
        except Exception as err:  # pylint: disable=broad-except  # the parent raises it
            answer = (type(err).__name__, str(err))
        counters = (g.ground_ms, g.solve_ms, g.solve_calls) if g is not None else (0, 0, 0)
        try:
            answers.send((answer[0], answer[1], counters))
        except (BrokenPipeError, OSError):
            return


def main() -> None:
    """``python -m dmapf.worker IN OUT STOP``: serve requests on the pipes' file descriptors."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # sent to this process alone: the parent decides
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    requests, answers = Connection(int(sys.argv[1]), writable=False), Connection(int(sys.argv[2]), readable=False)
    serve(requests, answers, _PipeStopper(int(sys.argv[3])))
    sys.stdout.flush()
    os._exit(0)  # an abandoned grounding may still run: freeing its Control would crash


if __name__ == "__main__":
    main()
