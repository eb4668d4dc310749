% ==========================================================================
% main.lp -- entry point:  clingo main.lp INSTANCE.lp [-c out="FILE"]
%
% Purpose: load the encodings and hand the control to control.py, which
% runs the conflict-resolution loop of Atiq, Patoglu and Erdem (ICLP 2020).
% Input:  an instance (README "Instance contract").
% Output: the last model shows the final plans plan(A,T,V), status/1,
%         changed/1 and metric/2; a summary follows on stdout.
% Constants (-c NAME=VALUE):
%   strategy  conflict (default), enumerate, replan_all, min_change, retime
%   out       a file name (string) for the result file, "" for none
%   trace     1 to print the conflict-set walk-through on stderr
% ==========================================================================

#include "encodings/input.lp".
#include "encodings/agent.lp".
#include "encodings/conflict.lp".
#include "encodings/strategy.lp".
#include "encodings/output.lp".

#const strategy = conflict.
#const out = "".
#const trace = 0.

#script (python)
import os
import sys


def _find_control():
    """Locate control.py: beside main.lp (by argv), $DMAPF_HOME, or cwd."""
    candidates = [os.environ.get("DMAPF_HOME", "")]
    candidates += [os.path.dirname(os.path.abspath(arg))
                   for arg in getattr(sys, "argv", []) if arg.endswith("main.lp")]
    candidates.append(os.getcwd())
    for folder in candidates:
        if folder and os.path.exists(os.path.join(folder, "control.py")):
            return folder
    raise RuntimeError("dmapf: cannot find control.py; set DMAPF_HOME")


sys.path.insert(0, _find_control())
from dmapf import app  # noqa: E402


def main(prg):
    app.clingo_main_entry(prg)
#end.
