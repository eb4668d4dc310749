% ==========================================================================
% lesson3/conflicts.lp -- the plans of dynamic.lp are complete and collision-free
%
% Purpose: the tests of dynamic.lp: every replanned agent reaches its goal
% by the makespan; no two present agents on one vertex at one time, none
% crossing one edge at one step (#count, as in encodings/reference/mapf.lp).
% Input:  replan/1, plan/3, node/1, adj/2, time/1 from dynamic.lp
% ==========================================================================

% --- test ------------------------------------------------------------------
:- replan(A), goal(A,G), makespan(M), not plan(A,M,G).
:- node(V), time(T), #count{ A : plan(A,T,V) } > 1.
:- adj(U,V), U < V, time(T), T > 0,
   #count{ A : plan(A,T-1,U), plan(A,T,V) ; A : plan(A,T-1,V), plan(A,T,U) } > 1.
