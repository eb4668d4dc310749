% ==========================================================================
% conflict.lp -- vertex and swap conflicts, linear in the number of agents
%
% Purpose: no two agents on one vertex at one time, and no two agents
% crossing one edge at one step (two crossings of one edge at one step are
% either a swap or, in the same direction, a vertex conflict).
%
% Slots (replannable agents) and plan versions (fixed plans) are grounded
% lazily, one part at a time, so a per-vertex #count could not see what
% comes later.  Instead each kind keeps a *chain* per vertex and time (a
% sequential counter): used(P,V,T) says that slot P or an earlier slot on
% the chain is at V at T; taken(J,V,T) says the same of fixed plan versions.
% control.py tells every new part its predecessors on both chains, interval
% by interval, so every join below is bound by its first literal and the
% grounding is linear in what may touch (V,T) -- never in the history.
% Whichever of a slot and a plan version comes later checks the other.
%
% A part's chain atoms exist only where it has a predecessor: where it has
% none, it is the first on the chain and the chain's value there is its
% own at/3 (a plan version's hold/3 and fixed/1), or its own crossing, so
% a later part that links to it reads those as well as used/3 and
% crossed/4 (taken/3 and taken_x/4).  Most positions of a slot and most
% cells of a plan version have no predecessor, and a crossing needs atoms
% only where another part may cross the same edge, so no part grounds a
% chain atom per position or per edge (for plan versions measured on a
% recording of warehouse 100: 495 versions grounded in 4.1 s instead of
% 7.0 s, with 31 chain atoms per version instead of 321).
%
% Input (facts written by control.py):
%   prev(P,V,Lo,Hi,Q)        for T in Lo..Hi, Q is the latest earlier slot
%                            that may be at V at T
%   xprev(P,U,Lo,Hi,Q)       the same for crossing an edge {U,V}, U < V
%                            (only at the steps T where P's window has U
%                            at T-1 and V at T, or V at T-1 and U at T)
%   hprev(P,V,Lo,Hi,J)       the latest plan version at V at T
%   hxprev(P,U,Lo,Hi,J)      the latest plan version crossing {U,V} at T
%   hold(J,V,T)              plan version J is at V at T
%   hold_prev(J,V,Lo,Hi,J2)  the plan-version chain, as prev/5
%   hold_xprev(J,U,Lo,Hi,J2) the plan-version chain, as xprev/5
%   hold_sprev(J,V,Lo,Hi,Q)  the latest slot that may be at V at T
%   hold_sxprev(J,U,Lo,Hi,Q) the latest slot that may cross {U,V} at T
%   at/3                     from agent.lp
%   adj/2, lattice, graph    from input.lp (a grid's edges by arithmetic)
% Internal:
%   used(P,V,T)      slot P or a slot before it on the chain is at V at T
%                    (only where prev/5 links P to an earlier slot)
%   xr(P,U,T)        slot P's crossing of an edge {U,V} (U < V) at T may
%                    meet another part's (xprev/5 or hxprev/5 cover T)
%   cross(P,U,V,T)   slot P crosses edge {U,V} (U < V) at step T (only
%                    where xr(P,U,T))
%   crossed(P,U,V,T) slot P or a slot before it crosses {U,V} at T (only
%                    where xr(P,U,T))
%   hcross(J,U,V,T)  plan version J crosses {U,V} (U < V) at step T
%   taken(J,V,T)     a fixed plan version on J's chain is at V at T (only
%                    where hold_prev/5 links J to an earlier version)
%   taken_x(J,U,V,T) a fixed plan version on J's chain crosses {U,V} at T
%                    (only where hold_xprev/5 links J to an earlier version)
% Output (shown: step 3c reads the collisions from the model):
%   hit(P,X,T)       slot P collides with a fixed plan at time T at place X:
%                    a vertex, or swap(U,V) for crossing the edge {U,V}
%   hit_h(J,X,T)     fixed plan J collides with a slot at time T at place X
%                    (whichever of the two parts came later derives it)
%   collides(P,T)    slot P collides with some fixed plan at time T
%   struck(J,T)      fixed plan J collides with some slot at time T
% Externals:
%   fixed(J)         plan version J is the kept plan of an agent outside
%                    the conflict set
%   soft             (input.lp) collisions with fixed plans are weak
%                    constraints (step 3c) instead of hard ones
% ==========================================================================

#program slot(p).
#defined prev/5. #defined xprev/5. #defined hprev/5. #defined hxprev/5.
#defined taken/3. #defined taken_x/4. #defined hold/3. #defined hcross/4.
#defined fixed/1. #defined used/3. #defined crossed/4.

% --- define ---------------------------------------------------------------
% the vertex chain: p itself, or its predecessor Q (Q's chain, or Q alone)
used(p,V,T)      :- prev(p,V,Lo,Hi,_), T = Lo..Hi, at(p,V,T).
used(p,V,T)      :- prev(p,V,Lo,Hi,Q), T = Lo..Hi, used(Q,V,T).
used(p,V,T)      :- prev(p,V,Lo,Hi,Q), T = Lo..Hi, at(Q,V,T).
% the crossing chain, likewise; Q crosses {U,V} in one of two directions.
% On a grid (lattice) the edges {U,V} with U < V that U = (X,Y) names are
% those to (X+1,Y) and (X,Y+1), its larger neighbours in clingo's term
% order: named by arithmetic, as agent.lp's move constraint names them,
% instead of joined through adj/2 and filtered by U < V (a slot's grounding
% 25 % faster, the same atoms: README "Where a run's time goes").
xr(p,U,T)        :- xprev(p,U,Lo,Hi,_), T = Lo..Hi.
xr(p,U,T)        :- hxprev(p,U,Lo,Hi,_), T = Lo..Hi.
cross(p,U,V,T)   :- xr(p,U,T), graph, adj(U,V), U < V, at(p,U,T-1), at(p,V,T).
cross(p,U,V,T)   :- xr(p,U,T), graph, adj(U,V), U < V, at(p,V,T-1), at(p,U,T).
cross(p,(X,Y),(X+1,Y),T) :- xr(p,(X,Y),T), lattice, at(p,(X,Y),T-1), at(p,(X+1,Y),T).
cross(p,(X,Y),(X+1,Y),T) :- xr(p,(X,Y),T), lattice, at(p,(X+1,Y),T-1), at(p,(X,Y),T).
cross(p,(X,Y),(X,Y+1),T) :- xr(p,(X,Y),T), lattice, at(p,(X,Y),T-1), at(p,(X,Y+1),T).
cross(p,(X,Y),(X,Y+1),T) :- xr(p,(X,Y),T), lattice, at(p,(X,Y+1),T-1), at(p,(X,Y),T).
crossed(p,U,V,T) :- cross(p,U,V,T).
% (crossed/4 holds only of edges with U < V: Q's atom names V itself)
crossed(p,U,V,T) :- xprev(p,U,Lo,Hi,Q), T = Lo..Hi, crossed(Q,U,V,T).
crossed(p,U,V,T) :- xprev(p,U,Lo,Hi,Q), T = Lo..Hi, graph, adj(U,V), U < V,
                    at(Q,U,T-1), at(Q,V,T).
crossed(p,U,V,T) :- xprev(p,U,Lo,Hi,Q), T = Lo..Hi, graph, adj(U,V), U < V,
                    at(Q,V,T-1), at(Q,U,T).
crossed(p,(X,Y),(X+1,Y),T) :- xprev(p,(X,Y),Lo,Hi,Q), T = Lo..Hi, lattice,
                    at(Q,(X,Y),T-1), at(Q,(X+1,Y),T).
crossed(p,(X,Y),(X+1,Y),T) :- xprev(p,(X,Y),Lo,Hi,Q), T = Lo..Hi, lattice,
                    at(Q,(X+1,Y),T-1), at(Q,(X,Y),T).
crossed(p,(X,Y),(X,Y+1),T) :- xprev(p,(X,Y),Lo,Hi,Q), T = Lo..Hi, lattice,
                    at(Q,(X,Y),T-1), at(Q,(X,Y+1),T).
crossed(p,(X,Y),(X,Y+1),T) :- xprev(p,(X,Y),Lo,Hi,Q), T = Lo..Hi, lattice,
                    at(Q,(X,Y+1),T-1), at(Q,(X,Y),T).
hit(p,V,T)       :- at(p,V,T), hprev(p,V,Lo,Hi,J), T = Lo..Hi, taken(J,V,T).
hit(p,V,T)       :- at(p,V,T), hprev(p,V,Lo,Hi,J), T = Lo..Hi, hold(J,V,T),
                    fixed(J).
hit(p,swap(U,V),T) :- cross(p,U,V,T), hxprev(p,U,Lo,Hi,J), T = Lo..Hi,
                    taken_x(J,U,V,T).
hit(p,swap(U,V),T) :- cross(p,U,V,T), hxprev(p,U,Lo,Hi,J), T = Lo..Hi,
                    hcross(J,U,V,T), fixed(J).
collides(p,T)    :- hit(p,_,T).

% --- test -----------------------------------------------------------------
:- at(p,V,T), prev(p,V,Lo,Hi,Q), T = Lo..Hi, used(Q,V,T).
:- at(p,V,T), prev(p,V,Lo,Hi,Q), T = Lo..Hi, at(Q,V,T).
:- cross(p,U,V,T), xprev(p,U,Lo,Hi,Q), T = Lo..Hi, crossed(Q,U,V,T).
:- cross(p,U,V,T), xprev(p,U,Lo,Hi,Q), T = Lo..Hi, at(Q,U,T-1), at(Q,V,T).
:- cross(p,U,V,T), xprev(p,U,Lo,Hi,Q), T = Lo..Hi, at(Q,V,T-1), at(Q,U,T).
:- collides(p,T), not soft.

#program hold(j).
% A plan version: the facts hold(j,V,T) and its chain links come with it.
#defined hold_prev/5. #defined hold_xprev/5. #defined hold_sprev/5.
#defined hold_sxprev/5. #defined used/3. #defined crossed/4. #defined at/3.
#external fixed(j).

% --- define ---------------------------------------------------------------
hcross(j,U,V,T)  :- hold(j,U,T-1), hold(j,V,T), U < V.
hcross(j,U,V,T)  :- hold(j,V,T-1), hold(j,U,T), U < V.
taken(j,V,T)     :- hold_prev(j,V,Lo,Hi,_), T = Lo..Hi, hold(j,V,T), fixed(j).
taken(j,V,T)     :- hold_prev(j,V,Lo,Hi,J), T = Lo..Hi, taken(J,V,T).
taken(j,V,T)     :- hold_prev(j,V,Lo,Hi,J), T = Lo..Hi, hold(J,V,T), fixed(J).
taken_x(j,U,V,T) :- hold_xprev(j,U,Lo,Hi,_), T = Lo..Hi, hcross(j,U,V,T),
                    fixed(j).
taken_x(j,U,V,T) :- hold_xprev(j,U,Lo,Hi,J), T = Lo..Hi, taken_x(J,U,V,T).
taken_x(j,U,V,T) :- hold_xprev(j,U,Lo,Hi,J), T = Lo..Hi, hcross(J,U,V,T),
                    fixed(J).
% the slot chains, read as in slot(p): Q's chain atom, or Q alone
hit_h(j,V,T)     :- hold(j,V,T), fixed(j), hold_sprev(j,V,Lo,Hi,Q),
                    T = Lo..Hi, used(Q,V,T).
hit_h(j,V,T)     :- hold(j,V,T), fixed(j), hold_sprev(j,V,Lo,Hi,Q),
                    T = Lo..Hi, at(Q,V,T).
hit_h(j,swap(U,V),T) :- hcross(j,U,V,T), fixed(j), hold_sxprev(j,U,Lo,Hi,Q),
                    T = Lo..Hi, crossed(Q,U,V,T).
hit_h(j,swap(U,V),T) :- hcross(j,U,V,T), fixed(j), hold_sxprev(j,U,Lo,Hi,Q),
                    T = Lo..Hi, at(Q,U,T-1), at(Q,V,T).
hit_h(j,swap(U,V),T) :- hcross(j,U,V,T), fixed(j), hold_sxprev(j,U,Lo,Hi,Q),
                    T = Lo..Hi, at(Q,V,T-1), at(Q,U,T).
struck(j,T)      :- hit_h(j,_,T).

% --- test -----------------------------------------------------------------
:- struck(j,T), not soft.
