"""The heap allocator of a ``dmapf`` process: jemalloc when the system has it.

clingo grounds and solves in C++, and a large run spends much of its time
in ``malloc`` and ``free``: on warehouse 100 they took 23 % of all samples
(README, "Where a run's time goes inside clingo").  glibc's allocator
handles that churn badly; jemalloc does not.  Measured side by side, with
the same plans and solve calls (README, "The heap allocator"):

* warehouse 100: 28.7 s and 628 MB with glibc, 20.6 s and 478 MB with jemalloc;
* random-32-32-10 with 100 agents: 12.0 s against 9.1 s.

An allocator can only be chosen before a process starts, so the commands
``dmapf`` and ``dmapf-clingo`` start themselves once more with jemalloc in
``LD_PRELOAD`` (:func:`preload`), before they import clingo.  It is not a
package dependency: PyPI has no jemalloc, and the system's (Debian and
Ubuntu: ``apt install libjemalloc2``; Fedora: ``dnf install jemalloc``;
conda: ``conda install jemalloc``) is found where those put it.  Without
one, nothing changes.  The environment variable ``DMAPF_MALLOC`` decides:

* unset or ``auto``: jemalloc if found, else the system's allocator;
* ``system``: never start again (glibc's allocator, or whatever
  ``LD_PRELOAD`` already holds);
* a path: that library (tcmalloc, mimalloc, ...), if the file exists.

Only on Linux, and only where Python records its own command line
(``sys.orig_argv``, Python 3.10 and later).  A library called as a module
(:mod:`dmapf.api`) keeps the allocator of its host process.
"""
from __future__ import annotations

import os
import sys
from typing import Dict, List, Mapping, Optional, Sequence

#: the variable that chooses (see the module docstring)
CHOICE = "DMAPF_MALLOC"
#: set in the process that was started again: the library it preloads
MARK = "DMAPF_MALLOC_PRELOADED"
#: where distributions and conda put jemalloc's shared library
JEMALLOC = ("libjemalloc.so.2", "libjemalloc.so")
LIBDIRS = ("/usr/lib/x86_64-linux-gnu", "/usr/lib/aarch64-linux-gnu", "/usr/lib64", "/usr/lib",
           "/usr/local/lib", "/lib/x86_64-linux-gnu", "/lib64")
#: allocators known by name in a library path (a preload of one is the caller's choice)
ALLOCATORS = ("jemalloc", "tcmalloc", "mimalloc")


def find_jemalloc(prefixes: Sequence[str] = ()) -> Optional[str]:
    """The path of jemalloc's shared library: in the environment's own ``lib``
    (conda, a venv's base) first, then in the system's directories."""
    dirs = [os.path.join(p, "lib") for p in prefixes] + list(LIBDIRS)
    for d in dirs:
        for name in JEMALLOC:
            path = os.path.join(d, name)
            if os.path.isfile(path):
                return path
    return None


def command(env: Mapping[str, str], argv: Sequence[str], platform: str,
            found: Optional[str]) -> Optional[Dict[str, str]]:
    """The environment to start the process again with, or ``None`` to go on.

    ``argv`` is the process's own command line (``sys.orig_argv``), ``found``
    jemalloc's path if any.  Pure, so that the choice is testable.
    """
    choice = env.get(CHOICE, "auto").strip() or "auto"
    if not platform.startswith("linux") or not argv or MARK in env or choice == "system":
        return None
    library = found if choice == "auto" else choice
    if library is None or not os.path.isfile(library):
        return None
    preloaded = env.get("LD_PRELOAD", "")
    if any(name in preloaded for name in ALLOCATORS) or \
            library in preloaded.replace(":", " ").split():
        return None  # an allocator is preloaded already: the caller's choice
    out = dict(env)
    out["LD_PRELOAD"] = f"{library} {preloaded}".strip()
    out[MARK] = library
    return out


def _restart(argv: List[str]) -> Optional[Dict[str, str]]:
    """:func:`command` for this process: its environment, platform and the jemalloc found."""
    return command(os.environ, argv, sys.platform, find_jemalloc([sys.base_prefix, sys.prefix]))


def preload() -> None:
    """Start this command again with jemalloc preloaded, where :func:`command` says so.

    Called first by the ``dmapf`` and ``dmapf-clingo`` entry points, before
    anything is read or imported; ``os.execve`` keeps the process, its
    standard streams and its signals' defaults, so a caller sees no difference.
    """
    argv: List[str] = list(getattr(sys, "orig_argv", []))
    env = _restart(argv)
    if env is None:
        return
    sys.stdout.flush()
    sys.stderr.flush()
    try:
        os.execve(sys.executable, argv, env)
    except OSError:  # cannot start again: go on with the allocator we have
        return


def in_use() -> str:
    """The heap allocator of this process, for ``--stats`` and the benchmarks'
    records: the preloaded library's file name, or ``system``."""
    try:
        with open("/proc/self/maps", encoding="utf-8") as maps:
            for line in maps:
                for name in ALLOCATORS:
                    if name in line:
                        return os.path.basename(line.split()[-1])
    except OSError:
        pass
    return "system"


def status_kb(pid: int, field: str) -> int:
    """A memory figure of a process from ``/proc/PID/status`` (``VmRSS``,
    ``VmHWM``, ...; KB), 0 where the process or the field is gone (the
    benchmarks' summed RSS, ``--stats``' Control processes)."""
    try:
        with open(f"/proc/{pid}/status") as status:
            return next((int(line.split()[1]) for line in status if line.startswith(field + ":")), 0)
    except (OSError, ValueError):
        return 0


def chosen() -> str:
    """The heap allocator a ``dmapf`` started from this process runs with
    (the benchmarks' provenance): the library :func:`preload` would choose,
    or this process's own (inherited through ``LD_PRELOAD``)."""
    env = _restart(["dmapf"])
    return os.path.basename(env[MARK]) if env else in_use()
