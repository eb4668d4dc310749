"""dmapf's own options, shared by the method, the grounding and the application.

clingo's options (``-t``, ``--stats``, ``--rand-freq``, ...) go to the
Control; these are the method's.  :class:`Options` is a plain dataclass so
that the library API, the command line and ``clingo main.lp`` build it alike.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

#: the strategies of :mod:`control`
STRATEGIES = ("conflict", "enumerate", "replan-all", "min-change", "retime")
#: how the initial team of a plain instance is planned
INITIAL = ("batches", "joint")
#: the order in which ``--initial batches`` inserts the team
ORDER = ("near", "given")
#: what a joiner does when its start is occupied at its join time
ON_OCCUPIED = ("wait", "refuse")
#: the online protocol's formats
FORMATS = ("facts", "json")
#: step 3c's preference below the collision count: each existing agent's plan
#: before the event (``current``), or none, as in the paper (``none``)
KEEP = ("current", "none")

#: where a rebuilt Control runs (:mod:`dmapf.worker`)
CONTROL_PROCESS = ("yes", "no")

#: the options with a fixed set of values (the command line's and the library's)
CHOICES = {"strategy": STRATEGIES, "on_goal": ("stay", "vanish"), "horizon": ("absolute", "relative"),
           "quality": ("soc", "any"), "initial": INITIAL, "order": ORDER, "on_occupied": ON_OCCUPIED, "format": FORMATS,
           "keep": KEEP, "control_process": CONTROL_PROCESS}

#: the largest count option (budgets, batch, bounds): clasp's solve limits are 32-bit
MAX_COUNT = 2 ** 32 - 1

#: exit codes (clingo's 10/20/30, plus 1 for a stop and 65 for invalid input)
EXIT_SOLVED, EXIT_UNSAT, EXIT_OPTIMAL, EXIT_INTERRUPTED = 10, 20, 30, 1
#: out of memory (clasp's code): the result is written as for a stop, ``status(interrupted)``
EXIT_MEMORY = 33
#: an internal error (a bug in dmapf; EX_SOFTWARE of sysexits.h): never 65, which says the input is wrong
EXIT_INTERNAL = 70


@dataclass
class Options:
    """The method's options; the README's option table documents each."""

    strategy: str = "conflict"
    out: Optional[str] = None
    trace: bool = False
    on_goal: str = "stay"
    horizon: str = "absolute"
    quality: str = "soc"
    #: the detour bound: steps beyond the shortest arrival (None: no bound)
    slack: Optional[int] = 4
    #: the corridor: cells within this distance of one shortest route
    #: (None: every cell the detour bound allows); grows with the bound
    corridor: Optional[int] = 2
    soc_budget: int = 20000
    expand_budget: int = 200000
    repair: bool = False
    time_limit: Optional[float] = None
    online: bool = False
    #: a joiner whose start is occupied waits at the entrance until it is
    #: free (``wait``), or is ``unplaced`` at once (``refuse``)
    on_occupied: str = "wait"
    #: the online protocol: fact batches ended by ``---``, or JSON lines
    format: str = "facts"
    #: plain MAPF: ``batches`` inserts the team batch by batch with the
    #: method itself; ``joint`` plans everyone together (smallest horizon)
    initial: str = "batches"
    #: step 3c: among the plans with the fewest collisions, keep each
    #: existing agent's plan from before the event where possible
    #: (``current``), or prefer nothing (``none``, the paper's step 3c)
    keep: str = "current"
    #: agents per batch of ``--initial batches``
    batch: int = 8
    #: ``--initial batches`` inserts the agents with the nearest goals first
    #: (``near``), or in the instance's order (``given``)
    order: str = "near"
    #: a rebuilt Control runs in a child process (``yes``) or in this one (``no``)
    control_process: str = "yes"
    #: ``joint``: find the smallest horizon (True) or plan to the makespan
    #: directly, like the seed's first answer set (the Table-1 generator)
    smallest_horizon: bool = True
    #: keep a copy of every plan at each step 3a in the event log (tests)
    snapshots: bool = False
