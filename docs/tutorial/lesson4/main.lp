% ==========================================================================
% lesson4/main.lp -- one solve call per subset size, versus every subset
%
% Purpose: with C = {1,2,4,5,6,7} (lesson 3) find the smallest k for which
% some k existing agents of C can be replanned.  "assumptions": one call
% per k with the assumption limit(k); "enumeration": one call per subset
% S of size k, with the assumptions replan(A) for A in S and not replan(A)
% for the others (as dmapf --strategy enumerate and the paper's "Subset
% Number" column).  Prints the calls of each method.
% Run:  clingo docs/tutorial/lesson4/main.lp instances/figure2.lp --outf=3
% ==========================================================================

#include "subset.lp".

#script (python)
import itertools
from clingo import Function, Number

NEW, EXISTING = (5, 6, 7), (1, 2, 4)


def solve(prg, assumptions):
    """One solve call; the replanned existing agents, or None if UNSAT."""
    found = []

    def on_model(model):
        found[:] = sorted(s.arguments[0].number for s in model.symbols(atoms=True)
                          if s.match("replan", 1) and s.arguments[0].number in EXISTING)

    return found if prg.solve(assumptions=assumptions, on_model=on_model).satisfiable else None


def by_assumptions(prg):
    """k = 0, 1, ...: one call each with the assumption limit(k)."""
    for k in range(len(EXISTING) + 1):
        limit = Function("limit", [Number(k)])
        prg.assign_external(limit, None)  # free: only an assumption makes it true
        found = solve(prg, [(limit, True)])
        print(f"  k={k}: " + ("UNSAT" if found is None else f"SAT, S={{{','.join(map(str, found))}}}"))
        if found is not None:
            return k + 1


def by_enumeration(prg):
    """k = 0, 1, ...: one call per subset of size k."""
    calls = 0
    for k in range(len(EXISTING) + 1):
        for subset in itertools.combinations(EXISTING, k):
            calls += 1
            replan = [(Function("replan", [Number(a)]), a in subset) for a in EXISTING]
            if solve(prg, replan) is not None:
                print(f"  k={k}: S={{{','.join(map(str, subset))}}} after {calls} calls")
                return calls
        print(f"  k={k}: all subsets UNSAT")


def main(prg):
    prg.ground([("base", [])])
    for a in NEW + EXISTING:
        if a in NEW:
            prg.assign_external(Function("joined", [Number(a)]), True)
        prg.assign_external(Function("conflictSet", [Number(a)]), True)
    print("assumptions:")
    print(f"  {by_assumptions(prg)} solve calls")
    print("enumeration:")
    print(f"  {by_enumeration(prg)} solve calls")
#end.
