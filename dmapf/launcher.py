"""A real ``clingo`` executable over the PyPI wheel.

PyPI's clingo wheel ships no ``clingo`` binary and ``python -m clingo``
ignores a program's ``main`` function.  This launcher runs
:func:`clingo.application.clingo_main` with Python scripting enabled, so
``dmapf-clingo main.lp instance.lp`` behaves like the conda binary.  It is
not installed as ``clingo`` (that would replace a conda clingo in the same
environment); ``make setup`` links ``.venv/bin/clingo`` to it for the
repository's own venv.
"""
from __future__ import annotations

import sys

from .allocator import preload


def main() -> None:
    """Entry point of ``dmapf-clingo`` (and of ``.venv/bin/clingo``, a link made by ``make setup``).

    jemalloc is preloaded first where the system has it (:mod:`dmapf.allocator`),
    so clingo is imported only here.
    """
    preload()
    import clingo
    import clingo.script
    from clingo.application import Application, clingo_main

    from .grounding import exit_if_left_running

    class _Clingo(Application):
        """Plain clingo: the default main (or a program's own ``main``)."""

        program_name = "clingo"
        version = clingo.__version__

    clingo.script.enable_python()
    code = clingo_main(_Clingo(), sys.argv[1:])
    exit_if_left_running(code)  # a stop left gringo grounding in the method's Control: do not free it
    sys.exit(code)


if __name__ == "__main__":
    main()
