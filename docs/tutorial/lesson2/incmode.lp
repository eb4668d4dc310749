% ==========================================================================
% lesson2/incmode.lp -- MAPF with the horizon grown step by step (incmode)
%
% Purpose: find the smallest horizon with a collision-free plan without
% guessing a makespan: clingo's built-in incremental mode grounds base
% once, then step(1), check(1), solves, step(2), check(2), solves, ...
% until a model exists.  The goal test lives in check(t) behind the
% external query(t), which incmode makes true only while t is the current
% horizon, so the test of an old horizon never blocks a later one.
% Plain ASP (no Python needed):
%     clingo docs/tutorial/lesson2/incmode.lp INSTANCE.lp
% Input:  grid/2, obstacle/1, agent/1, start/2, goal/2 (makespan/1 is not
%         read: the horizon is what we are looking for)
% Output: plan(A,T,V)  agent A is at V at time T, T = 0..horizon
% Constants (incmode): -c imax=N stops after horizon N
% ==========================================================================

#include <incmode>.

#program base.
#defined obstacle/1.
% --- define: the graph ------------------------------------------------------
node((X,Y)) :- grid(W,H), X = 0..W-1, Y = 0..H-1, not obstacle((X,Y)).
adj((X,Y),(X+DX,Y+DY)) :- node((X,Y)), node((X+DX,Y+DY)),
                          (DX,DY) = ((1,0);(-1,0);(0,1);(0,-1)).
% --- generate: time 0 --------------------------------------------------------
plan(A,0,V) :- agent(A), start(A,V).

#program step(t).
% --- generate: one more time step -------------------------------------------
1 { plan(A,t,V) ; plan(A,t,U) : adj(V,U) } 1 :- plan(A,t-1,V).
% --- test: the conflicts of step t ------------------------------------------
:- node(V), #count{ A : plan(A,t,V) } > 1.
:- adj(U,V), U < V,
   #count{ A : plan(A,t-1,U), plan(A,t,V) ; A : plan(A,t-1,V), plan(A,t,U) } > 1.

#program check(t).
% --- test: at the horizon t every agent is at its goal ----------------------
#external query(t).
:- query(t), goal(A,G), not plan(A,t,G).

#show plan/3.
