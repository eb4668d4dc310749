"""dmapf: Dynamic Multi-Agent Path Finding by conflict resolution, in multi-shot ASP.

The library API (:mod:`dmapf.api`)::

    import dmapf
    result = dmapf.solve("instances/figure2.lp")          # or facts text, or dmapf.Grid(...)
    stream = dmapf.Stream(dmapf.Grid(5, 5, agents={1: ((0, 0), (4, 4))}, makespan=12))
    update = stream.apply("agent(2). start(2,(4,4)). goal(2,(0,0)). join(2,3).")

The solving itself lives in the ASP encodings and in ``control.py``
(:mod:`dmapf.control`); the tools (validator, importers, renderer,
benchmark) are modules of this package.  The API names are imported on
first use, so ``import dmapf.validate`` stays free of the solver.
"""
from typing import TYPE_CHECKING, Any

__version__ = "0.1.0"

__all__ = ["solve", "Stream", "Grid", "Result", "EventResult", "InputError", "Stopped", "__version__"]

if TYPE_CHECKING:  # pragma: no cover - for type checkers; at run time see __getattr__
    from dmapf.api import EventResult, Grid, Result, Stream, solve
    from dmapf.grounding import Stopped
    from dmapf.instance import InputError

#: where each API name lives
_EXPORTS = {"solve": "dmapf.api", "Stream": "dmapf.api", "Grid": "dmapf.api", "Result": "dmapf.api",
            "EventResult": "dmapf.api", "InputError": "dmapf.instance", "Stopped": "dmapf.grounding"}


def __getattr__(name: str) -> Any:
    """The API names, imported from their modules on first use (PEP 562)."""
    if name not in _EXPORTS:
        raise AttributeError(f"module 'dmapf' has no attribute {name!r}")
    import importlib
    return getattr(importlib.import_module(_EXPORTS[name]), name)


def __dir__() -> list:
    """The module's names, the lazily imported API included."""
    return sorted(set(globals()) | set(__all__))
