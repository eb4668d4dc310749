% ==========================================================================
% lesson3/main.lp -- drive dynamic.lp: one grounding, several solve calls
%
% Purpose: ground dynamic.lp once, then switch the externals joined/1 and
% conflictSet/1 between solve calls, as dmapf's control does with its
% candidate/1 and fixed/1 externals.  Prints one line per solve call.
% Run:  clingo docs/tutorial/lesson3/main.lp instances/figure2.lp --outf=3
% ==========================================================================

#include "dynamic.lp".
#include "conflicts.lp".

#script (python)
from clingo import Function, Number


def call(prg, label):
    """Solve once and print the label, SAT/UNSAT and the changed agents."""
    changed = []

    def on_model(model):
        changed[:] = sorted(str(s.arguments[0]) for s in model.symbols(shown=True))

    result = prg.solve(on_model=on_model)
    outcome = "SAT, changed {" + ",".join(changed) + "}" if result.satisfiable else "UNSAT"
    print(f"{label}: {outcome}")


def main(prg):
    prg.ground([("base", [])])
    new = [Number(a) for a in (5, 6, 7)]
    call(prg, "before the event, C={}")
    for a in new:  # step 1: the new agents join and form C
        prg.assign_external(Function("joined", [a]), True)
        prg.assign_external(Function("conflictSet", [a]), True)
    call(prg, "join {5,6,7}, C={5,6,7}")
    for a in (1, 2, 4):  # the agents their plans collide with join C
        prg.assign_external(Function("conflictSet", [Number(a)]), True)
    call(prg, "C={1,2,4,5,6,7}")
#end.
