#!/usr/bin/env python3
"""Simulate a robot fleet on an online MovingAI stream, with dmapf as its planner.

A thin front end of :mod:`dmapf.simulate` (where the client lives, so that
the tests and other tools can use it): it starts ``dmapf --online --format
json`` as a subprocess, sends the arrivals and random delays step by step,
executes the returned plans, checks every executed step for collisions and
validates the whole run at the end.  For example, from the repository::

    .venv/bin/python examples/simulate.py \\
        ../shared/benchmarks/online/random-32-32-20.map \\
        ../shared/benchmarks/online/random-32-32-20-even-1-d1-poisson-1.scen \\
        --steps 200 --delay-prob 0.05 --seed 1

``--help`` lists the options; options after ``--`` go to dmapf.
"""
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))  # the checkout's dmapf

from dmapf.simulate import main  # noqa: E402

if __name__ == "__main__":
    sys.exit(main())
