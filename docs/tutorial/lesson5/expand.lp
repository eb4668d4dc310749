% ==========================================================================
% lesson5/expand.lp -- step 3c: grow the conflict set by weak constraints
%
% Purpose: replan every agent of C; collisions inside C are forbidden,
% collisions of a C agent with a plan of NC only cost (a weak constraint
% per colliding pair and time step, the seed's formulation).  In an optimal
% model the NC agents that are still hit must join C (hit/1), and the C
% agents that collide with nobody may leave it.
% Input:  lesson3/dynamic.lp with the externals set (event.lp sets them by
%         facts: every replan/1 agent of C is replanned, see below)
% Output:
%   hit(A)       NC agent A collides with a new plan of a C agent
%   clean(A)     C agent A collides with no NC plan
% ==========================================================================

#include "../lesson3/dynamic.lp".

% --- generate: in step 3c every agent of C is replanned ------------------
replan(A) :- conflictSet(A).

% --- define ------------------------------------------------------------------
inC(A,T,V)  :- conflictSet(A), plan(A,T,V).
inNC(A,T,V) :- nonConflictSet(A), plan(A,T,V).
% collisions of a C agent A1 with an NC agent A2 at time T: vertex, swap
collide(A1,A2,T) :- inC(A1,T,V), inNC(A2,T,V).
collide(A1,A2,T) :- inC(A1,T-1,U), inC(A1,T,V), inNC(A2,T-1,V), inNC(A2,T,U),
                    U != V.
hit(A2)   :- collide(_,A2,_).
clean(A1) :- conflictSet(A1), not collide(A1,_,_).

% --- test: inside C conflicts stay hard -----------------------------------
:- replan(A), goal(A,G), makespan(M), not plan(A,M,G).
:- node(V), time(T), #count{ A : inC(A,T,V) } > 1.
:- adj(U,V), U < V, time(T), T > 0,
   #count{ A : inC(A,T-1,U), inC(A,T,V) ; A : inC(A,T-1,V), inC(A,T,U) } > 1.

% --- optimize: as few collisions with NC as possible ---------------------
:~ collide(A1,A2,T). [1@1,A1,A2,T]

% --- display ---------------------------------------------------------------
#show.
#show hit/1.
#show clean/1.
