% ==========================================================================
% agent.lp -- moving one agent: where it may be and how it may move
%
% Purpose: the planning part of one *slot*.  A slot replans one agent from
% the time T0 it stands at a known vertex up to the end TE of its presence.
% control.py grounds slot(p) the first time agent p's plan may change
% (lazily, at most once per slot), together with the slot's facts below.
%
% Input (facts written by control.py for slot p):
%   slot(P,A,T0,TE)    slot P replans agent A over the times T0..TE
%   reach(P,V,Lo,Hi)   reachability window: slot P may be at V at Lo..Hi,
%                      i.e. dist(start,V) <= T-T0 and dist(V,goal) <= TE-T
%                      (and a detour bound, see README "Windows")
%   slot_goal(P,G)     the goal of slot P (absent if the agent leaves)
%   vanish(P)          the agent leaves the map when it reaches its goal
%   adj(U,V)           from input.lp, and lattice or graph: how to read it
% Internal:
%   pos(P,V,T)         V is in slot P's window at time T
%   next(P,V,T)        (graphs) slot P is at a neighbour of V at T-1
% Output:
%   at(P,V,T)          slot P is at V at time T (a move from U to V at T is
%                      at(P,U,T-1), at(P,V,T): no atom per edge, see below)
%   gone(P,T)          (vanish) slot P has left the map by time T
%   done(P,T)          slot P is at its goal at T and stays (or is gone)
% Externals:
%   candidate(P)       slot P takes part in the current solve call
% ==========================================================================

#program slot(p).

% facts from control.py (a slot may lack some of them)
#defined slot/4. #defined reach/4. #defined slot_goal/2. #defined vanish/1.

#external candidate(p).

% --- generate -------------------------------------------------------------
% (pos/3 costs a symbol per position; reading the intervals in the choice's
% condition instead saved it, but KRR-SU's crowded 20x20_v4 Instance 4 then
% stopped at 120 s under three seeds, against 57 s with pos/3: measured)
pos(p,V,T) :- reach(p,V,Lo,Hi), T = Lo..Hi.

{ at(p,V,T) : pos(p,V,T) } = 1 :- candidate(p), slot(p,_,T0,TE),
                                  T = T0..TE, not gone(p,T).

% --- define ---------------------------------------------------------------
gone(p,T+1)  :- vanish(p), slot_goal(p,G), at(p,G,T).
gone(p,T+1)  :- gone(p,T), slot(p,_,_,TE), T <= TE.

done(p,TE)   :- slot(p,_,_,TE), slot_goal(p,G), at(p,G,TE).
done(p,T)    :- slot_goal(p,G), at(p,G,T), done(p,T+1).
done(p,T)    :- gone(p,T+1), slot(p,_,T0,TE), T0 <= T, T <= TE.

% --- test -----------------------------------------------------------------
% waiting, or moving along an edge.  On a grid (input.lp's lattice) the
% neighbours of (X,Y) are arithmetic, so the constraint names them: a
% neighbour outside the window or on an obstacle has no at/3 atom, and
% gringo drops its literal.  No atom per neighbour: next/3 was 28 % of a
% slot's rules and 40 % of the symbolic atoms of warehouse 200 + 20
% (README "Where a run's time goes inside clingo").
:- at(p,(X,Y),T), lattice, slot(p,_,T0,_), T > T0, not at(p,(X,Y),T-1),
   not at(p,(X+1,Y),T-1), not at(p,(X-1,Y),T-1),
   not at(p,(X,Y+1),T-1), not at(p,(X,Y-1),T-1).
% On a graph, next(P,V,T) says that slot P is next to V at T-1.  Not a
% condition "not at(p,U,T-1) : adj(U,V)" in the constraint: gringo names
% every instance of a body condition by a symbol, and clingo keeps every
% symbol until the process ends (potassco/clingo#203); over a stream of 200
% arrivals those names kept 110 MB of 205 MB, and grounding took 13% longer
% (measured).  The join goes from at/3 through adj/2: guarded by pos/3 as
% well, gringo's join order made a slot of 122,400 positions take 54 s
% instead of 1.1 s (measured)
next(p,V,T+1) :- graph, at(p,U,T), adj(U,V).
:- at(p,V,T), graph, slot(p,_,T0,_), T > T0, not at(p,V,T-1), not next(p,V,T).
% an agent ends at its goal (pruning implies it, except on a kept plan
% that does not reach the goal), or, vanishing, has reached it by TE
:- candidate(p), slot_goal(p,G), not vanish(p), slot(p,_,_,TE), not at(p,G,TE).
:- candidate(p), vanish(p), slot(p,_,_,TE), not gone(p,TE+1).
