"""The application: the ``dmapf`` command, ``clingo main.lp``, online mode, the library entry.

All three front ends read and check the instance once (:func:`load_checked`
or :func:`dmapf.instance.load_text`), run :func:`control.solve`, and attach
the provenance (``meta/2``).  A :class:`~dmapf.grounding.Stopper` carries
the time limit and the signals into every solve call.
"""
from __future__ import annotations

import argparse
import os
import signal
import sys
from typing import Callable, Optional, Sequence, Tuple

import clingo
import clingo.application

import control
from . import __version__, checks
from .grounding import Stopper
from .instance import EXIT_INVALID, InputError, Instance, from_symbols, load, load_text
from .online import ONLINE_MARKER, online, online_session  # noqa: F401 (moved; app is their front end)
from .options import FORMATS, INITIAL, ON_OCCUPIED, STRATEGIES, Options
from .report import EventLog, summary
from .result import Result, write as write_result

def stderr(text: str) -> None:
    """Progress and the trace go to stderr."""
    print(text, file=sys.stderr, flush=True)


def check(inst: Instance, opts: Options) -> Instance:
    """The semantic checks of an instance under the options (raises :class:`InputError`)."""
    checks.check(inst, on_goal=opts.on_goal, horizon=opts.horizon, repair=opts.repair)
    return inst


def load_checked(paths: Sequence[str], opts: Options) -> Instance:
    """Read and check instance files, and the result path (raises :class:`InputError`)."""
    if opts.out:
        check_out(opts.out, paths)
    return check(load(paths), opts)


def check_out(out: str, inputs: Sequence[str]) -> None:
    """Refuse a result path that would destroy an input or cannot be written."""
    real = os.path.realpath(out)
    if any(os.path.exists(p) and os.path.isfile(p) and os.path.realpath(p) == real for p in inputs):
        raise InputError(f"--out {out}: is an input file; it would be overwritten")
    if os.path.isdir(out):
        raise InputError(f"--out {out}: is a directory")
    parent = os.path.dirname(os.path.abspath(out))
    if not os.path.isdir(parent):
        raise InputError(f"--out {out}: the directory {parent} does not exist")
    if not os.path.exists(out) and not os.access(parent, os.W_OK):
        raise InputError(f"--out {out}: the directory {parent} is not writable")


def run(inst: Instance, opts: Options, stopper: Optional[Stopper] = None, log: Optional[EventLog] = None,
        args: Sequence[str] = (), ctl: Optional[clingo.Control] = None) -> Tuple[Result, int]:
    """Run the method on a checked instance: the result (with meta) and the exit code."""
    stopper = stopper or Stopper(opts.time_limit)
    log = log if log is not None else EventLog(stderr if opts.trace else None)
    res, code, _method = control.solve(inst, opts, stopper, log, args, ctl)
    add_meta(res, inst, opts)
    return res, code


def add_meta(res: Result, inst: Instance, opts: Options) -> None:
    """Provenance: version, strategy, options, instance hash."""
    res.meta.update(version=__version__, strategy=opts.strategy,
                    options=" ".join(f"{k}={v}" for k, v in sorted(vars(opts).items())
                                     if k not in ("out", "trace", "snapshots")),
                    instance_sha256=inst.sha256)


def solve_text(text: str, opts: Options, args: Sequence[str] = (),
               log: Optional[EventLog] = None) -> Tuple[Result, int]:
    """Library entry: solve the instance given as facts text (no file I/O).

    Raises :class:`InputError` for invalid input; ``log`` receives every step.
    """
    inst = check(load_text(text), opts)
    return run(inst, opts, log=log, args=args)


# -- the command line -------------------------------------------------------------

def parser() -> argparse.ArgumentParser:
    """dmapf's own options; every other option goes to clingo."""
    ap = argparse.ArgumentParser(
        prog="dmapf", add_help=False,
        description="Dynamic MAPF by conflict resolution (Atiq, Patoglu, Erdem, ICLP 2020).",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    ap.add_argument("--strategy", choices=STRATEGIES, default="conflict",
                    help="conflict resolution, the paper's subset enumeration, the replan-all "
                         "baseline, the global min-change optimum, or retime-then-conflict")
    ap.add_argument("--out", default=None, help="write the result facts to this file (atomically)")
    ap.add_argument("--trace", action="store_true", help="print the conflict-set walk-through on stderr")
    ap.add_argument("--on-goal", choices=("stay", "vanish"), default="stay",
                    help="agents wait at their goal, or leave the map there (online MAPF)")
    ap.add_argument("--horizon", choices=("absolute", "relative"), default="absolute",
                    help="every agent done by M, or by its join time + M")
    ap.add_argument("--quality", choices=("soc", "any"), default="soc",
                    help="optimise the sum of costs of replanned agents, or take the first plan")
    ap.add_argument("--slack", default="4",
                    help="detour bound of a replanned agent beyond its shortest path "
                         "(an integer, or 'full'); grown when no plan exists")
    ap.add_argument("--corridor", default="2",
                    help="cells within this distance of one shortest route (an integer, or 'full'); "
                         "grows with the detour bound")
    ap.add_argument("--initial", choices=INITIAL, default="batches",
                    help="plain MAPF: insert the team batch by batch with the method, or plan it "
                         "jointly with proofs of the smallest horizon and the optimal sum of costs")
    ap.add_argument("--batch", type=int, default=8, help="agents per batch of --initial batches")
    ap.add_argument("--soc-budget", type=int, default=20000,
                    help="conflicts for the sum-of-costs phase (deterministic bound)")
    ap.add_argument("--expand-budget", type=int, default=200000,
                    help="conflicts for the expansion step 3c")
    ap.add_argument("--repair", action="store_true",
                    help="accept existing paths that conflict with each other and resolve them")
    ap.add_argument("--time-limit", type=float, default=None,
                    help="seconds; stop cleanly with the plans found so far")
    ap.add_argument("--online", action="store_true",
                    help="after planning the instance, read event batches on stdin, each ended by a "
                         "line '---', and answer each on stdout (README 'Online mode')")
    ap.add_argument("--on-occupied", choices=ON_OCCUPIED, default="wait",
                    help="a joiner whose start is occupied waits at the entrance until it is free, "
                         "or is refused (unplaced)")
    ap.add_argument("--format", choices=FORMATS, default="facts",
                    help="the --online protocol: fact batches ended by '---', or one JSON object per line")
    ap.add_argument("--help", "-h", action="store_true", help="show this help and clingo's")
    return ap


def _bound(value: str, name: str) -> Optional[int]:
    """An integer option that may be ``full``."""
    if str(value) == "full":
        return None
    try:
        return int(value)
    except ValueError:
        raise InputError(f"--{name} must be an integer or 'full', not {value!r}") from None


def options_from(ns: argparse.Namespace) -> Options:
    """Options from parsed arguments (raises :class:`InputError`)."""
    return Options(strategy=ns.strategy, out=ns.out, trace=ns.trace, on_goal=ns.on_goal,
                   horizon=ns.horizon, quality=ns.quality, slack=_bound(ns.slack, "slack"),
                   corridor=_bound(ns.corridor, "corridor"), initial=ns.initial, batch=ns.batch,
                   soc_budget=ns.soc_budget, expand_budget=ns.expand_budget, repair=ns.repair,
                   time_limit=ns.time_limit, online=ns.online, on_occupied=ns.on_occupied,
                   format=ns.format)


def install_signals(stopper: Stopper) -> None:
    """SIGINT/SIGTERM request a clean stop (result written, plans kept)."""
    def handler(_sig: int, _frame: object) -> None:
        stopper.flag = True

    signal.signal(signal.SIGINT, handler)
    signal.signal(signal.SIGTERM, handler)


class DmapfApp(clingo.application.Application):
    """``dmapf`` as a clingo application: clingo's options plus ours."""

    program_name = "dmapf"
    version = __version__

    def __init__(self, opts: Options) -> None:
        self.opts = opts
        self.code = 0

    def print_model(self, model: clingo.Model, printer: Callable[[], None]) -> None:
        """Models of intermediate solve calls are not printed."""

    def main(self, ctl: clingo.Control, files: Sequence[str]) -> None:
        """Check the input, run the method, write the result."""
        if not files:
            stderr("dmapf: invalid input: no instance file given")
            self.code = EXIT_INVALID
            return
        try:
            inst = load_checked(files, self.opts)
        except InputError as err:
            stderr(f"dmapf: invalid input: {err}")
            self.code = EXIT_INVALID
            return
        stopper = Stopper(self.opts.time_limit)
        install_signals(stopper)
        if self.opts.online:
            self.code = online_session(inst, self.opts, stopper, ctl, sys.stdin, sys.stdout)
            return
        try:
            res, self.code = run(inst, self.opts, stopper, ctl=ctl)
        except InputError as err:  # a delay or position that cannot happen where the plans are
            stderr(f"dmapf: invalid input: {err}")
            self.code = EXIT_INVALID
            return
        if self.opts.out:
            write_result(self.opts.out, res)
        print(summary(res))


def cli(argv: Optional[Sequence[str]] = None) -> None:
    """The ``dmapf`` command: ``dmapf INSTANCE.lp... [options] [clingo options]``."""
    argv = list(sys.argv[1:] if argv is None else argv)
    ns, rest = parser().parse_known_args(argv)
    if ns.help:
        parser().print_help()
        print("\nclingo's options follow:\n", flush=True)
        rest = ["--help"]
    try:
        opts = options_from(ns)
    except InputError as err:
        stderr(f"dmapf: invalid input: {err}")
        sys.exit(EXIT_INVALID)
    app = DmapfApp(opts)
    clingo_code = clingo.application.clingo_main(app, ["--outf=3"] + rest if "--help" not in rest else rest)
    if ns.help:
        sys.exit(0)
    sys.exit(app.code if app.code else clingo_code)


# -- clingo main.lp ------------------------------------------------------------------

def clingo_main_entry(prg: clingo.Control) -> None:
    """``clingo main.lp INSTANCE.lp``: the method in its own Control.

    ``prg`` already holds the instance and the encodings; its ``base`` is
    grounded to read the instance facts.  The work runs in a Control of its
    own so that intermediate models are not printed; the final plans are
    then added to ``prg`` as facts and its one model shows them.
    """
    prg.ground([("base", [])])
    from .instance import SIGNATURES
    symbols = [a.symbol for a in prg.symbolic_atoms
               if a.is_fact and a.symbol.type == clingo.SymbolType.Function
               and SIGNATURES.get(a.symbol.name) == len(a.symbol.arguments)]
    const = {name: prg.get_const(name) for name in ("strategy", "out", "trace")}
    strategy = str(const["strategy"]).replace("_", "-") if const["strategy"] is not None else "conflict"
    out = const["out"].string if const["out"] is not None and const["out"].type == clingo.SymbolType.String else ""
    opts = Options(strategy=strategy, out=out or None, trace=str(const["trace"]) == "1")
    import hashlib
    text = "".join(f"{s}.\n" for s in symbols)
    try:
        if opts.out:
            check_out(opts.out, [])
        inst = check(from_symbols(symbols, hashlib.sha256(text.encode()).hexdigest()), opts)
    except InputError as err:
        stderr(f"dmapf: invalid input: {err}")
        sys.stdout.flush()
        os._exit(EXIT_INVALID)
    res, _code = run(inst, opts)
    if opts.out:
        write_result(opts.out, res)
    final = "".join(f"{s}." for s in res.symbols() if s.name in ("plan", "status", "changed", "unplaced", "metric"))
    prg.add("final", [], final)
    prg.ground([("final", [])])
    prg.solve()
    print(summary(res), flush=True)
