"""The application: the ``dmapf`` command, ``clingo main.lp``, online mode, the library entry.

All three front ends read and check the instance once (:func:`load_checked`
or :func:`dmapf.instance.load_text`), run :func:`dmapf.method.solve`, and attach
the provenance (``meta/2``).  A :class:`~dmapf.grounding.Stopper` carries
the time limit and the signals into every solve call.
"""
from __future__ import annotations

import math
import os
import signal
import sys
import traceback
from typing import Callable, Dict, List, Optional, Sequence, Tuple

import clingo
import clingo.application

from . import __version__, checks
from .grounding import Stopped, Stopper, exit_if_left_running
from .instance import EXIT_INVALID, InputError, Instance, from_symbols, load, load_text
from .method import Method, solve
from .online import online_session
from .options import CHOICES, EXIT_INTERNAL, EXIT_INTERRUPTED, EXIT_OPTIMAL, MAX_COUNT, STRATEGIES, Options
from .printer import Printer
from .report import EventLog, add_meta, stderr, summary
from .result import Result, write as write_result

def check(inst: Instance, opts: Options) -> Instance:
    """The semantic checks of an instance under the options (raises :class:`InputError`)."""
    checks.check(inst, on_goal=opts.on_goal, horizon=opts.horizon, repair=opts.repair,
                 on_occupied=opts.on_occupied)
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
    res, code, _method = execute(inst, opts, stopper, log, args, ctl)
    return res, code


def execute(inst: Instance, opts: Options, stopper: Optional[Stopper] = None, log: Optional[EventLog] = None,
            args: Sequence[str] = (), ctl: Optional[clingo.Control] = None
            ) -> Tuple[Result, int, "Method"]:
    """:func:`run`, also returning the run itself (its statistics, its state)."""
    stopper = stopper or Stopper(opts.time_limit)
    log = log if log is not None else EventLog(stderr if opts.trace else None)
    res, code, method = solve(inst, opts, stopper, log, args, ctl)
    add_meta(res, inst, opts, method.parts.g.provenance())
    return res, code, method


def solve_text(text: str, opts: Options, args: Sequence[str] = (),
               log: Optional[EventLog] = None) -> Tuple[Result, int]:
    """Library entry: solve the instance given as facts text (no file I/O).

    Raises :class:`InputError` for invalid input; ``log`` receives every step.
    """
    inst = check(load_text(text), opts)
    return run(inst, opts, log=log, args=args)


# -- the command line -------------------------------------------------------------

GROUP = "dmapf Options"

#: dmapf's options with an argument: (name, argument, help); the defaults come
#: from :class:`Options`, the values are checked by :func:`options_from`
OPTIONS: List[Tuple[str, str, str]] = [
    ("strategy", "<name>", "Resolve conflicts by {" + "|".join(STRATEGIES) + "}:\n"
     "      conflict  : the conflict-set method, one call per subset size\n"
     "      enumerate : the paper's enumeration of subsets\n"
     "      replan-all: replan the whole team (baseline)\n"
     "      min-change: the fewest changed agents (global optimum)\n"
     "      retime    : retime along the old routes, then conflict"),
    ("out", "<file>", "Write the result facts to <file> (atomically)"),
    ("on-goal", "<mode>", "Agents {stay|vanish} at their goal"),
    ("horizon", "<mode>", "Every agent done by {absolute: the makespan|relative: join time + makespan}"),
    ("quality", "<q>", "{soc: optimise the sum of costs of replanned agents|any: first plan}"),
    ("slack", "<n>", "Detour bound beyond the shortest path, an integer or 'full'; grown when no plan exists"),
    ("corridor", "<n>", "Cells within <n> of one shortest route, an integer or 'full'; grows with the bound"),
    ("initial", "<mode>", "Plain MAPF: {batches: insert the team batch by batch|joint: plan it jointly}"),
    ("batch", "<n>", "Agents per batch of --initial=batches"),
    ("order", "<o>", "--initial=batches inserts the team {near: nearest goals first|given: in the instance's order}"),
    ("soc-budget", "<n>", "Conflicts for the sum-of-costs phase (deterministic bound)"),
    ("expand-budget", "<n>", "Conflicts for the expansion step 3c"),
    ("on-occupied", "<mode>", "A joiner whose start is occupied {wait: waits at the entrance until it is free|"
     "refuse: is unplaced}"),
    ("keep", "<plan>", "Step 3c, below the collisions: {current: keep each existing agent's plan before the "
     "event where possible|none: no preference (the paper)}"),
    ("format", "<f>", "The --online protocol: {facts: fact batches ended by '---'|json: one JSON object per line}"),
    ("control-process", "<m>", "A rebuilt Control runs {yes: in a child process, which a rebuild ends|"
     "no: in this process} (README 'Long streams')"),
]
#: dmapf's flags: (name, help)
FLAGS: List[Tuple[str, str]] = [
    ("trace", "Print the conflict-set walk-through on stderr"),
    ("repair", "Accept existing paths that conflict with each other and resolve them"),
    ("online", "After the instance, answer event batches on stdin (README 'Online mode')"),
]
#: solve settings the method sets per call: a user's value would be ignored
REFUSED = {"models": ("-1", "--models/-n"), "enum_mode": ("auto", "--enum-mode/-e"),
           "project": ("no", "--project"), "opt_mode": ("opt", "--opt-mode"),
           "solve_limit": ("umax,umax", "--solve-limit")}
#: clingo options that bypass the method (print the ground program, ...)
REFUSED_ARGS = ("--mode", "--text", "--pre", "--output", "--lemma-in")


def _count(value: str, name: str, least: int) -> int:
    """An integer option from ``least`` to :data:`MAX_COUNT` (clasp's limits are 32-bit)."""
    try:
        number = int(value)
    except ValueError:
        raise InputError(f"--{name} must be an integer, not {value!r}") from None
    if not least <= number <= MAX_COUNT:
        raise InputError(f"--{name} must be from {least} to {MAX_COUNT}, not {number}")
    return number


def _bound(value: str, name: str) -> Optional[int]:
    """A bound that may be ``full``."""
    return None if value == "full" else _count(value, name, 0)


def _choice(value: str, name: str) -> str:
    """A value of one of :data:`CHOICES`."""
    choices = CHOICES[name.replace("-", "_")]
    if value not in choices:
        raise InputError(f"--{name} must be one of {', '.join(choices)}, not {value!r}")
    return value


def time_limit(value: Optional[str]) -> Optional[float]:
    """``--time-limit``: seconds, a finite number; 0 means none (as in clingo)."""
    if value is None:
        return None
    try:
        seconds = float(value)
    except ValueError:
        raise InputError(f"--time-limit must be a number of seconds, not {value!r}") from None
    if not math.isfinite(seconds) or seconds < 0:
        raise InputError(f"--time-limit must be a finite number of seconds >= 0, not {value!r}")
    return seconds or None


def options_from(values: Dict[str, str], flags: Dict[str, bool], limit: Optional[float] = None) -> Options:
    """Options from the command line's raw values (raises :class:`InputError`)."""
    d = Options()
    get = values.get
    return Options(
        strategy=_choice(get("strategy", d.strategy), "strategy"),
        out=get("out"), trace=flags.get("trace", False), repair=flags.get("repair", False),
        online=flags.get("online", False),
        on_goal=_choice(get("on-goal", d.on_goal), "on-goal"),
        horizon=_choice(get("horizon", d.horizon), "horizon"),
        quality=_choice(get("quality", d.quality), "quality"),
        slack=_bound(get("slack", str(d.slack)), "slack"),
        corridor=_bound(get("corridor", str(d.corridor)), "corridor"),
        initial=_choice(get("initial", d.initial), "initial"),
        batch=_count(get("batch", str(d.batch)), "batch", 1),
        order=_choice(get("order", d.order), "order"),
        soc_budget=_count(get("soc-budget", str(d.soc_budget)), "soc-budget", 1),
        expand_budget=_count(get("expand-budget", str(d.expand_budget)), "expand-budget", 1),
        on_occupied=_choice(get("on-occupied", d.on_occupied), "on-occupied"),
        keep=_choice(get("keep", d.keep), "keep"),
        control_process=_choice(get("control-process", d.control_process), "control-process"),
        format=_choice(get("format", d.format), "format"), time_limit=limit)


def refuse(ctl: clingo.Control) -> None:
    """Refuse clingo options that make no sense for one final plan set."""
    solve = ctl.configuration.solve
    for key, (default, option) in REFUSED.items():
        if getattr(solve, key) != default:
            raise InputError(f"{option} is not supported: dmapf computes one final set of plans "
                             f"and sets this itself for each of its solve calls")


def take(argv: List[str], name: str, short: str = "") -> Tuple[List[str], Optional[str]]:
    """Remove ``--name=V``/``--name V`` (or ``-sV``) from ``argv``; its last value."""
    rest: List[str] = []
    value: Optional[str] = None
    i = 0
    while i < len(argv):
        arg = argv[i]
        if arg == f"--{name}" and i + 1 < len(argv):
            value, i = argv[i + 1], i + 2
            continue
        if arg.startswith(f"--{name}="):
            value = arg.split("=", 1)[1]
        elif short and arg.startswith(short):
            value = arg[len(short):].lstrip("=") or ""
        else:
            rest.append(arg)
        i += 1
    return rest, value


def printer_from(argv: List[str]) -> Tuple[List[str], Printer]:
    """Take clingo's ``--outf`` and ``-q`` from ``argv``: dmapf prints the one
    final answer itself, in that format (:mod:`dmapf.printer`)."""
    argv, outf = take(argv, "outf")
    argv, quiet = take(argv, "quiet", "-q")
    if outf not in (None, "0", "1", "2", "3"):
        raise InputError(f"--outf must be 0, 1, 2 or 3, not {outf!r}")
    if quiet is not None and quiet.split(",")[0] not in ("", "0", "1", "2"):
        raise InputError(f"--quiet must be 0, 1 or 2, not {quiet!r}")
    for arg in argv:
        if arg.split("=", 1)[0] in REFUSED_ARGS:
            raise InputError(f"{arg.split('=', 1)[0]} is not supported: it bypasses the method "
                             f"(use clingo main.lp to see the ground program)")
    silent = quiet is not None and quiet.split(",")[0] in ("", "2")
    return argv, Printer(int(outf or 0), quiet=silent)


def install_signals(stopper: Stopper) -> None:
    """SIGINT, SIGTERM, SIGHUP and SIGALRM (clingo's ``--time-limit``) request a
    clean stop: the running solve call is cancelled, the result written.  A
    second signal other than SIGALRM ends the process at once (a result file is
    never partial)."""
    def stop(_sig: int, _frame: object) -> None:
        stopper.flag = True
        if stopper.idle:  # blocked reading the next online batch
            raise Stopped()

    def again(sig: int, frame: object) -> None:
        if stopper.flag and sig != signal.SIGALRM:
            stderr("dmapf: stopped again: exiting without writing the result")
            os._exit(EXIT_INTERRUPTED)
        stop(sig, frame)

    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP, signal.SIGALRM):
        signal.signal(sig, again)


class DmapfApp(clingo.application.Application):
    """``dmapf`` as a clingo application: clingo's options plus ours."""

    program_name = "dmapf"
    version = __version__

    def __init__(self, printer: Printer, limit: Optional[float] = None,
                 stopper: Optional[Stopper] = None) -> None:
        self.printer, self.limit = printer, limit
        #: set by the signals from the very start (see :func:`cli`)
        self.stopper = stopper or Stopper()
        self.values: Dict[str, str] = {}
        self.flags = {name: clingo.application.Flag(False) for name, _ in FLAGS}
        self.code = EXIT_INVALID
        self.started = False

    def register_options(self, options: clingo.application.ApplicationOptions) -> None:
        """dmapf's options, with their defaults, in clingo's help."""
        defaults = vars(Options())
        for name, argument, text in OPTIONS:
            default = defaults.get(name.replace("-", "_"))
            shown = "none" if default is None else default
            options.add(GROUP, name, f"{text} [{shown}]", self._setter(name), argument=argument)
        for name, text in FLAGS:
            options.add_flag(GROUP, name, text, self.flags[name])

    def _setter(self, name: str) -> Callable[[str], bool]:
        def parse(value: str) -> bool:
            self.values[name] = value  # checked in main, to exit 65 with a clear message
            return True
        return parse

    def print_model(self, model: clingo.Model, printer: Callable[[], None]) -> None:
        """Models of intermediate solve calls are not printed."""

    def main(self, ctl: clingo.Control, files: Sequence[str]) -> None:
        """Check the options and the input, run the method, print and write the result."""
        self.started = True
        install_signals(self.stopper)  # again: clingo_main installed its own handlers
        self.stopper.idle = True  # reading and checking: nothing to keep, a signal stops at once
        try:
            refuse(ctl)
            opts = options_from(self.values, {k: f.flag for k, f in self.flags.items()}, self.limit)
            if not files:
                raise InputError("no instance file given")
            inst = load_checked(files, opts)
        except InputError as err:
            stderr(f"dmapf: invalid input: {err}")
            return
        except Stopped:
            stderr("dmapf: stopped while reading and checking the instance: nothing was planned, "
                   "no result written")
            self.code = EXIT_INTERRUPTED
            return
        finally:
            self.stopper.idle = False
        stopper = self.stopper
        stopper.limit(opts.time_limit)
        # read now: after a stop, gringo may still be grounding in this Control
        self.printer.stats = ctl.configuration.stats != "0"
        if opts.online:
            self.code = online_session(inst, opts, stopper, ctl, sys.stdin, sys.stdout)
            exit_if_left_running(self.code)
            return
        try:
            res, self.code, method = execute(inst, opts, stopper, ctl=ctl)
        except InputError as err:  # a delay or position that cannot happen where the plans are
            stderr(f"dmapf: invalid input: {err}")
            self.code = EXIT_INVALID
            return
        except Exception:  # a bug: say so (exit 70), never "invalid input"
            stderr(f"dmapf: internal error, please report it with the instance:\n{traceback.format_exc()}")
            self.code = EXIT_INTERNAL
            return
        if opts.out:
            write_result(opts.out, res)
        self.printer.final(res, files, method.statistics(), proven=self.code == EXIT_OPTIMAL)
        exit_if_left_running(self.code)


def cli(argv: Optional[Sequence[str]] = None) -> None:
    """The ``dmapf`` command: ``dmapf INSTANCE.lp... [options] [clingo options]``."""
    stopper = Stopper()
    install_signals(stopper)  # a signal while reading or grounding is honoured too
    args = list(sys.argv[1:] if argv is None else argv)
    try:
        args, limit = take(args, "time-limit")
        args, printer = printer_from(args)
        app = DmapfApp(printer, time_limit(limit), stopper)
    except InputError as err:
        stderr(f"dmapf: invalid input: {err}")
        sys.exit(EXIT_INVALID)
    code = clingo.application.clingo_main(app, ["--outf=3", *args])
    if not app.started:  # --help, --version, or an option clingo refused (its exit 1)
        code = 0 if code == 0 else EXIT_INVALID
    else:
        code = app.code
    # everything is printed and written: skip freeing the Controls (up to
    # seconds on a large map), as clingo's --fast-exit does
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)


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
    if strategy not in STRATEGIES:
        stderr(f"dmapf: invalid input: -c strategy={const['strategy']}: not one of "
               f"{', '.join(s.replace('-', '_') for s in STRATEGIES)}")
        sys.stdout.flush()
        os._exit(EXIT_INVALID)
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
    stopper = Stopper()
    install_signals(stopper)  # SIGINT, SIGTERM and clingo's --time-limit (SIGALRM)
    res, _code = run(inst, opts, stopper)
    if opts.out:
        write_result(opts.out, res)
    prg.add("final", [], res.text())
    prg.ground([("final", [])])
    prg.solve()
    closing_call(prg, res.status)
    stderr(summary(res))  # stdout is clingo's (its --outf=2 JSON stays valid)


#: a program without a model that clasp cannot refute quickly (14 pigeons, 13 holes)
NO_MODEL_SOON = ("dmapf_hole(1..13). dmapf_pigeon(1..14). 1 { dmapf_in(P,H): dmapf_hole(H) } 1 :- dmapf_pigeon(P). "
                 ":- dmapf_in(P,H), dmapf_in(Q,H), P < Q.")


def closing_call(prg: clingo.Control, status: str) -> None:
    """clingo's exit code follows its last solve call: after the model with the
    result, an unsolvable result ends with an unsatisfiable call (exit 20) and
    a stopped one with an interrupted call (exit 1); a solved one ends there."""
    if status == "unsolved":
        prg.add("dmapf_unsolved", [], ":- status(unsolved).")
        prg.ground([("dmapf_unsolved", [])])
        prg.solve()
    elif status == "interrupted":
        prg.add("dmapf_interrupted", [], NO_MODEL_SOON)
        prg.ground([("dmapf_interrupted", [])])
        with prg.solve(async_=True) as handle:
            handle.cancel()
            handle.get()
