"""The optional dependencies (pyproject.toml's extras) and the hint when one is missing.

Solving needs clingo and clingo-dl alone.  Pictures (``dmapf-render --png``
and ``--gif``) need the ``viz`` extra, the benchmark plots the ``bench``
extra.  A command whose extra is not installed prints one line on stderr,
``TOOL needs MODULES: pip install 'dmapf[EXTRA]'``, and exits with
:data:`EXIT_MISSING` -- never a traceback.
"""
from __future__ import annotations

import importlib
from typing import List

#: exit code of a command whose optional dependency is missing
EXIT_MISSING = 1

#: the distribution name of an importable module, where the two differ
DISTRIBUTIONS = {"PIL": "pillow"}


class MissingExtra(RuntimeError):
    """An optional dependency is not installed; ``str(error)`` is the one-line hint."""

    def __init__(self, tool: str, extra: str, missing: List[str], note: str = "") -> None:
        self.tool, self.extra, self.missing = tool, extra, list(missing)
        names = ", ".join(DISTRIBUTIONS.get(m, m) for m in missing)
        super().__init__(f"{tool} needs {names}: pip install 'dmapf[{extra}]'" + (f" ({note})" if note else ""))


def require(tool: str, extra: str, *modules: str, note: str = "") -> None:
    """Import ``modules`` or raise :class:`MissingExtra` naming every one that is missing."""
    missing = []
    for name in modules:
        try:
            importlib.import_module(name)
        except ImportError:
            missing.append(name)
    if missing:
        raise MissingExtra(tool, extra, missing, note)
