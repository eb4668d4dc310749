% ==========================================================================
% lesson6/chains.lp -- why the production encoding links chains, not #count
%
% Purpose: ground agents one part at a time, as dmapf grounds a slot per
% agent when it first may be replanned, and measure how much each new
% part adds to the ground program with two ways of stating the vertex
% conflict (swaps work the same way):
%   count  the seed's #count constraint, stated again in every new part:
%          a #count grounded earlier never sees the atoms of later parts,
%          so each part must count over *all* agents so far;
%   chain  a sequential counter: used(a,V,T) says agent a or an agent
%          before it is at V at T; each part only links to its predecessor.
% Run:  clingo docs/tutorial/lesson6/chains.lp docs/tutorial/lesson6/crowd.lp
%              -c conflict=count --outf=3       (or -c conflict=chain)
% Input:  the instance (grid/2, obstacle/1, start/2, goal/2, makespan/1)
% Output: one line per agent: the body literals of its plan part and of its
%         conflict part, and whether the agents so far can be planned
% ==========================================================================

#defined obstacle/1.
#const conflict = chain.

#program base.
node((X,Y)) :- grid(W,H), X = 0..W-1, Y = 0..H-1, not obstacle((X,Y)).
adj((X,Y),(X+DX,Y+DY)) :- node((X,Y)), node((X+DX,Y+DY)),
                          (DX,DY) = ((1,0);(-1,0);(0,1);(0,-1)).
time(0..M) :- makespan(M).

#program agent(a).
% --- generate ---------------------------------------------------------------
plan(a,0,V) :- start(a,V).
1 { plan(a,T,V) ; plan(a,T,U) : adj(V,U) } 1 :- plan(a,T-1,V), time(T).
% --- test -------------------------------------------------------------------
:- goal(a,G), makespan(M), not plan(a,M,G).

#program count(a).
% --- test: where agent a may be, count every agent so far ----------------
:- plan(a,T,V), #count{ A : plan(A,T,V) } > 1.

#program chain(a,b).
% b is the agent before a on the chain (0: a is the first)
#defined used/3.
% --- define -----------------------------------------------------------------
used(a,V,T) :- plan(a,T,V).
used(a,V,T) :- used(b,V,T).
% --- test -------------------------------------------------------------------
:- plan(a,T,V), used(b,V,T).

#script (python)
from clingo import Number


class Size:
    """A ground program observer: counts the body literals of every rule."""

    def __init__(self):
        self.literals = 0

    def rule(self, choice, head, body):
        self.literals += len(body)

    def weight_rule(self, choice, head, lower_bound, body):
        self.literals += len(body)


def main(prg):
    """Ground the agents one by one; print what each part added."""
    conflict = prg.get_const("conflict").name
    size = Size()
    prg.register_observer(size)
    prg.ground([("base", [])])
    agents = sorted(s.symbol.arguments[0] for s in prg.symbolic_atoms.by_signature("agent", 1))
    print(f"{conflict}: body literals grounded per agent (plan part, conflict part)")
    total = 0
    for i, a in enumerate(agents):
        before = size.literals
        prg.ground([("agent", [a])])
        middle = size.literals
        if conflict == "count":
            prg.ground([("count", [a])])
        else:
            prg.ground([("chain", [a, agents[i - 1] if i else Number(0)])])
        total += size.literals - middle
        sat = "SAT" if prg.solve().satisfiable else "UNSAT"
        print(f"  agent {a}: {middle - before:>5} {size.literals - middle:>5}  {sat}")
    print(f"  conflict parts together: {total} literals")
#end.
